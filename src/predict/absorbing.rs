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
//! # Complexity
//! O(T · |pairs|) time as the joined block's pass, O(T · (largest part + success pairs))
//! scratch instead of O(T · |block|).

use super::kernels;
use super::mdp::{AbsorbingSplit, BlockTables, GameMdp};
use super::occupancy::{backward, local_tables, BlockOut, Local, FLUSH, MASSES};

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
    let a = mdp.n_actions;
    let t_max = mdp.horizon as usize;
    let nb = states.len();
    let abs_l = nb - 1;
    let abs = states[abs_l] as usize;
    let pi_abs = &policy[abs * a..(abs + 1) * a];
    let simd = kernels::avx2();
    // The absorbing state's values V_t (V_T = 0), as the joined block's backward pass sums
    // them: it only leads to itself.
    let v_abs: Option<Vec<f64>> = rewards.map(|rw| {
        let r_abs = &rw[abs * a..(abs + 1) * a];
        let mut v = vec![0.0; t_max + 1];
        for t in (1..t_max).rev() {
            let mut vc = 0.0;
            for x in 0..a {
                let q = r_abs[x] + gamma * v[t + 1];
                vc += pi_abs[x] * q;
            }
            v[t] = vc;
        }
        v
    });
    let n_succ: usize = sp.parts.iter().map(|(_, tb, _)| tb.succ.len()).sum();
    let mut succ_prod = vec![0.0; t_max * n_succ];
    let mut inflow = vec![0.0; t_max];
    let mut visits = vec![0.0; nb * a];
    let mut qbar = if rewards.is_some() {
        vec![0.0; nb * a]
    } else {
        Vec::new()
    };
    let mut off = 0;
    MASSES.with(|cell| {
        // No pass runs inside another on one thread (nothing below yields to rayon).
        let mut buf = cell.borrow_mut();
        for (start, tb, into) in &sp.parts {
            let np = tb.next.len() / a;
            let start = *start as usize;
            let ps = &states[start..start + np];
            if buf.len() < t_max * np {
                buf.resize(t_max * np, 0.0);
            }
            let m = &mut buf[..t_max * np];
            let loc = local_tables(mdp, tb, ps, policy);
            let sink = Sink {
                succ_prod: &mut succ_prod,
                off,
                n_succ,
                into,
                inflow: &mut inflow,
            };
            forward_part(mdp, ps, tb, &loc, m, t_max, simd, sink);
            off += tb.succ.len();
            let m = &*m;
            let mut mass = vec![0.0; np];
            for t in 0..t_max {
                for (acc, &x) in mass.iter_mut().zip(&m[t * np..(t + 1) * np]) {
                    *acc += x;
                }
            }
            for l in 0..np {
                for x in 0..a {
                    visits[(start + l) * a + x] = mass[l] * loc.pi[x * np + l];
                }
            }
            if let (Some(rw), Some(v)) = (rewards, &v_abs) {
                let mut r = vec![0.0; np * a];
                for (l, &s) in ps.iter().enumerate() {
                    for x in 0..a {
                        r[x * np + l] = rw[s as usize * a + x];
                    }
                }
                let q = backward(mdp, tb, &loc, m, &mass, &r, gamma, t_max, simd, Some(v));
                qbar[start * a..(start + np) * a].copy_from_slice(&q);
            }
        }
    });
    // The absorbing state: the parts' inflow, then its own pairs (its last predecessors).
    let mut m_abs = vec![0.0; t_max];
    m_abs[0] = mdp.initial[abs];
    for t in 0..t_max.saturating_sub(1) {
        let mut v = inflow[t];
        for &p in pi_abs {
            v += m_abs[t] * p;
        }
        m_abs[t + 1] = if v < FLUSH { 0.0 } else { v };
    }
    let mut mass_abs = 0.0;
    for &x in &m_abs {
        mass_abs += x;
    }
    for x in 0..a {
        visits[abs_l * a + x] = mass_abs * pi_abs[x];
    }
    if let (Some(rw), Some(v)) = (rewards, &v_abs) {
        let r_abs = &rw[abs * a..(abs + 1) * a];
        for x in 0..a {
            let mut acc = 0.0;
            for t in (1..t_max).rev() {
                let q = r_abs[x] + gamma * v[t + 1];
                acc += m_abs[t] * q;
            }
            let q = r_abs[x] + gamma * v[1];
            qbar[abs_l * a + x] = if mass_abs > 0.0 {
                (acc + m_abs[0] * q) / mass_abs
            } else {
                q
            };
        }
    }
    let mut success = 0.0;
    for &p in &succ_prod {
        success += p;
    }
    BlockOut {
        visits,
        qbar,
        success,
    }
}

/// Where a part's forward pass puts what leaves it: its success products (step-major, at
/// `off` among the `n_succ` of a step) and its pairs into the absorbing state's inflow.
struct Sink<'a> {
    succ_prod: &'a mut [f64],
    off: usize,
    n_succ: usize,
    into: &'a [(u32, u32)],
    inflow: &'a mut [f64],
}

/// `occupancy::forward` on a part, its successes and its steps into the absorbing state
/// written to `sink` instead of summed.
#[allow(clippy::too_many_arguments)]
fn forward_part(
    mdp: &GameMdp,
    states: &[u32],
    tb: &BlockTables,
    loc: &Local,
    m: &mut [f64],
    t_max: usize,
    simd: bool,
    sink: Sink,
) {
    let nb = loc.nb;
    for (l, &s) in states.iter().enumerate() {
        m[l] = mdp.initial[s as usize];
    }
    for t in 0..t_max {
        let (head, rest) = m[t * nb..].split_at_mut(nb);
        let cur = &*head;
        let row = &mut sink.succ_prod[t * sink.n_succ + sink.off..];
        for ((&l, &p), out) in loc.succ_l.iter().zip(&loc.pi_succ).zip(row.iter_mut()) {
            *out = cur[l as usize] * p;
        }
        if t + 1 < t_max {
            let v = &mut sink.inflow[t];
            for &(l, k) in sink.into {
                *v += cur[l as usize] * loc.pi[k as usize];
            }
            let nxt = &mut rest[..nb];
            kernels::gather_sum(cur, &tb.slot_l, &loc.slot_pi, tb.width, nxt, simd);
            for (&(j, l, _), &p) in tb.overflow.iter().zip(&loc.over_pi) {
                nxt[j as usize] += cur[l as usize] * p;
            }
            for v in nxt.iter_mut() {
                if *v < FLUSH {
                    *v = 0.0;
                }
            }
        }
    }
}
