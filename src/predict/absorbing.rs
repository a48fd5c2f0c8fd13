//! The exact passes of [`super::occupancy`] on the DAC absorbing state's block, part by part
//! ([`AbsorbingSplit`]): with the absorbing state, every step that ends an episode leads to
//! one state, which joins all of a task's blocks into one (GoToDoor: 245,761 states, whose
//! forward masses alone are `T x 245,761` doubles, in one thread). The absorbing state only
//! leads to itself, so every other state's masses and values are those of its own part (the
//! MDP's block without the absorbing state), with the absorbing state's value `V_t` at the
//! part's sink slot; the absorbing state's mass at `t + 1` is its inflow from the parts'
//! pairs in increasing `(state, action)` of the joined block, then its own pairs; and the
//! success is summed over `t`, then the joined block's success pairs in order.
//!
//! **The same doubles as the joined block's pass**: each sum above is the joined block's
//! own, term for term in its order (the parts run in order, each adding its pairs into the
//! absorbing state to that step's running inflow; the successes are kept per step and pair
//! and summed at the end in the joined block's order). The test
//! `predict_exact::the_gathered_pass_gives_the_bits_of_the_plain_scatter_pass` compares
//! absorbing MDPs with the plain scatter pass bit for bit.
//!
//! **Twin parts** (`AbsorbingSplit::twin`: the same moves, pairs into the absorbing state and
//! initial probabilities) whose policy and rewards agree bit for bit take the first twin's
//! masses, visits and values instead of recomputing them, and add their own successes and
//! inflow from those masses in their own place in the order: the same doubles.
//!
//! # Complexity
//! O(T · |pairs|) time as the joined block's pass, O(T · (largest part + success pairs))
//! scratch instead of O(T · |block|), plus `T x part` for each first twin whose twins are still
//! to come.

use std::collections::HashMap;

use super::kernels;
use super::mdp::{AbsorbingSplit, GameMdp};
use super::occupancy::{
    backward, inputs_key, local_rewards, local_tables, propagate, same_inputs, totals, BlockOut,
    Local, FLUSH, MASSES,
};

/// The joined block's pass (module docs): `states` the joined block's, the absorbing state
/// last.
pub(crate) fn pass(
    mdp: &GameMdp,
    states: &[u32],
    sp: &AbsorbingSplit,
    policy: &[f64],
    rewards: Option<&[f64]>,
    gamma: f64,
) -> BlockOut {
    let (a, t_max, nb) = (mdp.n_actions, mdp.horizon as usize, states.len());
    let abs = states[nb - 1] as usize;
    let pi_abs = &policy[abs * a..(abs + 1) * a];
    let r_abs = rewards.map(|rw| &rw[abs * a..(abs + 1) * a]);
    let v_abs = r_abs.map(|r| absorbing_values(r, pi_abs, gamma, t_max));
    let n_succ: usize = sp.parts.iter().map(|(_, tb, _)| tb.succ.len()).sum();
    let mut acc = Joined {
        succ_prod: vec![0.0; t_max * n_succ],
        n_succ,
        inflow: vec![0.0; t_max],
        visits: vec![0.0; nb * a],
        qbar: if rewards.is_some() {
            vec![0.0; nb * a]
        } else {
            Vec::new()
        },
    };
    let input = Input {
        mdp,
        states,
        policy,
        rewards,
        gamma,
        v_abs: v_abs.as_deref(),
    };
    pass_parts(&input, sp, &mut acc);
    let m_abs = absorbing_masses(mdp.initial[abs], &acc.inflow, pi_abs, t_max);
    let mass_abs = m_abs.iter().fold(0.0, |s, &x| s + x);
    let (abs_l, visits, qbar) = (nb - 1, &mut acc.visits, &mut acc.qbar);
    for x in 0..a {
        visits[abs_l * a + x] = mass_abs * pi_abs[x];
    }
    if let (Some(r_abs), Some(v)) = (r_abs, &v_abs) {
        let q = absorbing_qbar(r_abs, v, &m_abs, mass_abs, gamma);
        qbar[abs_l * a..(abs_l + 1) * a].copy_from_slice(&q);
    }
    let success = acc.succ_prod.iter().fold(0.0, |s, &p| s + p);
    BlockOut {
        visits: acc.visits,
        qbar: acc.qbar,
        success,
    }
}

/// What every part's pass reads.
struct Input<'a> {
    mdp: &'a GameMdp,
    states: &'a [u32],
    policy: &'a [f64],
    rewards: Option<&'a [f64]>,
    gamma: f64,
    /// The absorbing state's values `V_t` (with `rewards`).
    v_abs: Option<&'a [f64]>,
}

/// What the parts' passes write: the successes (step-major, `n_succ` a step, the joined
/// block's order), the absorbing state's inflow per step, and every pair's visits and values
/// in the joined block's local order.
struct Joined {
    succ_prod: Vec<f64>,
    n_succ: usize,
    inflow: Vec<f64>,
    visits: Vec<f64>,
    qbar: Vec<f64>,
}

/// The absorbing state's values `V_t` (`V_T = 0`), as the joined block's backward pass sums
/// them: it only leads to itself.
fn absorbing_values(r_abs: &[f64], pi_abs: &[f64], gamma: f64, t_max: usize) -> Vec<f64> {
    let mut v = vec![0.0; t_max + 1];
    for t in (1..t_max).rev() {
        let mut vc = 0.0;
        for (&r, &p) in r_abs.iter().zip(pi_abs) {
            let q = r + gamma * v[t + 1];
            vc += p * q;
        }
        v[t] = vc;
    }
    v
}

/// The parts in order (module docs): each its own pass, or its first twin's masses, visits
/// and values where the twin's inputs agree.
fn pass_parts(input: &Input, sp: &AbsorbingSplit, acc: &mut Joined) {
    let (mdp, a, t_max) = (input.mdp, input.mdp.n_actions, input.mdp.horizon as usize);
    let simd = kernels::avx2();
    // Each part's first twin with inputs that hash alike, and the last part of each such
    // run, after which its masses are dropped.
    let mut first_of: HashMap<(u32, u64), usize> = HashMap::new();
    let first: Vec<usize> = (0..sp.parts.len())
        .map(|i| {
            let (start, tb, _) = &sp.parts[i];
            let ps = &input.states[*start as usize..*start as usize + tb.next.len() / a];
            let key = inputs_key(a, ps, input.policy, input.rewards);
            *first_of.entry((sp.twin[i], key)).or_insert(i)
        })
        .collect();
    let mut last = vec![0usize; sp.parts.len()];
    for (i, &r) in first.iter().enumerate() {
        last[r] = i;
    }
    let mut kept: HashMap<usize, Vec<f64>> = HashMap::new();
    let mut off = 0;
    MASSES.with(|cell| {
        // No pass runs inside another on one thread (nothing below yields to rayon).
        let mut buf = cell.borrow_mut();
        for (i, (start, tb, into)) in sp.parts.iter().enumerate() {
            let (np, start) = (tb.next.len() / a, *start as usize);
            let ps = &input.states[start..start + np];
            let loc = local_tables(mdp, tb, ps, input.policy);
            let r = first[i];
            let rs = sp.parts[r].0 as usize;
            let twin = kept.get(&r).filter(|_| {
                let first = &input.states[rs..rs + np];
                same_inputs(a, first, ps, input.policy)
                    && input.rewards.is_none_or(|rw| same_inputs(a, first, ps, rw))
            });
            if let Some(m) = twin {
                drain(&loc, m, into, off, t_max, acc);
                acc.visits.copy_within(rs * a..(rs + np) * a, start * a);
                if input.rewards.is_some() {
                    acc.qbar.copy_within(rs * a..(rs + np) * a, start * a);
                }
            } else {
                if buf.len() < t_max * np {
                    buf.resize(t_max * np, 0.0);
                }
                let m = &mut buf[..t_max * np];
                propagate(mdp, ps, tb, &loc, m, t_max, simd);
                drain(&loc, m, into, off, t_max, acc);
                part_values(input, (start, ps, tb), &loc, m, acc);
                if r == i && last[i] > i {
                    kept.insert(i, m.to_vec());
                }
            }
            if last[r] == i {
                kept.remove(&r);
            }
            off += tb.succ.len();
        }
    });
}

/// A part's visits and values from its masses `m`, into the joined block's order.
fn part_values(
    input: &Input,
    (start, ps, tb): (usize, &[u32], &super::mdp::BlockTables),
    loc: &Local,
    m: &[f64],
    acc: &mut Joined,
) {
    let (mdp, a, t_max) = (input.mdp, input.mdp.n_actions, input.mdp.horizon as usize);
    let np = ps.len();
    let mass = totals(m, np, t_max);
    for (l, &ms) in mass.iter().enumerate() {
        for x in 0..a {
            acc.visits[(start + l) * a + x] = ms * loc.pi[x * np + l];
        }
    }
    if let (Some(rw), Some(v)) = (input.rewards, input.v_abs) {
        let r = local_rewards(a, ps, rw);
        let simd = kernels::avx2();
        let q = backward(
            mdp,
            tb,
            loc,
            m,
            &mass,
            &r,
            input.gamma,
            t_max,
            simd,
            Some(v),
        );
        acc.qbar[start * a..(start + np) * a].copy_from_slice(&q);
    }
}

/// What leaves a part with masses `m`: its success products (at `off` among a step's) and
/// its pairs `into` the absorbing state, added to each step's running inflow.
fn drain(loc: &Local, m: &[f64], into: &[(u32, u32)], off: usize, t_max: usize, acc: &mut Joined) {
    let nb = loc.nb;
    for t in 0..t_max {
        let cur = &m[t * nb..(t + 1) * nb];
        let row = &mut acc.succ_prod[t * acc.n_succ + off..];
        for ((&l, &p), out) in loc.succ_l.iter().zip(&loc.pi_succ).zip(row.iter_mut()) {
            *out = cur[l as usize] * p;
        }
        if t + 1 < t_max {
            let v = &mut acc.inflow[t];
            for &(l, k) in into {
                *v += cur[l as usize] * loc.pi[k as usize];
            }
        }
    }
}

/// The absorbing state's masses: the parts' inflow, then its own pairs (its last
/// predecessors).
fn absorbing_masses(initial: f64, inflow: &[f64], pi_abs: &[f64], t_max: usize) -> Vec<f64> {
    let mut m_abs = vec![0.0; t_max];
    m_abs[0] = initial;
    for t in 0..t_max.saturating_sub(1) {
        let mut v = inflow[t];
        for &p in pi_abs {
            v += m_abs[t] * p;
        }
        m_abs[t + 1] = if v < FLUSH { 0.0 } else { v };
    }
    m_abs
}

/// The absorbing state's time-averaged action values, as the joined block's backward pass.
fn absorbing_qbar(r_abs: &[f64], v: &[f64], m_abs: &[f64], mass_abs: f64, gamma: f64) -> Vec<f64> {
    let t_max = m_abs.len();
    r_abs
        .iter()
        .map(|&r| {
            let mut acc = 0.0;
            for t in (1..t_max).rev() {
                let q = r + gamma * v[t + 1];
                acc += m_abs[t] * q;
            }
            let q = r + gamma * v[1];
            if mass_abs > 0.0 {
                (acc + m_abs[0] * q) / mass_abs
            } else {
                q
            }
        })
        .collect()
}
