//! Exact finite-horizon passes of a stationary stochastic policy over a [`GameMdp`]: the
//! expected visits of every pair within the step limit (what a rollout's samples are drawn
//! from), the probability of success within the limit, and the time-averaged action values
//! the learner's advantages estimate. No sampling.
//!
//! With `m_t(s)` the probability of being in `s` after `t` steps (`m_0` the initial
//! distribution) and `m_{t+1}(s') = Σ_{(s,a) -> s'} m_t(s) π(a|s)`:
//! - visits `n(s, a) = π(a|s) Σ_{t<T} m_t(s)`: the learner's rollout holds pairs in these
//!   proportions (a rollout is a sequence of whole episodes, so by renewal the share of a pair
//!   is its expected visits per episode over the expected episode length `Σ n`);
//! - success `Σ_{t<T} Σ_s m_t(s) π(success actions | s)`;
//! - action values with time-outs treated as terminal, as the learner treats them (no
//!   bootstrap at the limit): `Q_t(s, a) = r(s, a) + γ V_{t+1}(s')`, `V_T = 0`, `V` of an
//!   ended episode 0; the learner's policy cannot see `t`, so the value its samples of `(s,
//!   a)` estimate is the visit-weighted average `Q̄(s, a) = Σ_t m_t(s) Q_t(s, a) / Σ_t m_t(s)`
//!   (`Q_0` where `s` is never visited).
//!
//! Masses below [`FLUSH`] are set to 0 so that the passes never run on subnormal doubles
//! (which cost ~100x); that changes every output by less than `T · |S| · FLUSH`.
//!
//! # Complexity
//! O(T · |pairs|) time per pass, O(T · |block|) scratch per block in flight (the forward
//! masses are kept for the backward pass), blocks in parallel; sums in a fixed order, so the
//! doubles do not depend on the thread count.

use rayon::prelude::*;

use super::kernels;
use super::mdp::{BlockTables, GameMdp, NO_PAIR};

/// Masses below this are flushed to 0 (module docs).
pub const FLUSH: f64 = 1e-280;

/// The outcome of [`pass`].
#[derive(Clone, Debug, PartialEq)]
pub struct Pass {
    /// Expected visits per pair within the step limit.
    pub visits: Vec<f64>,
    /// Time-averaged action value per pair (empty without rewards).
    pub qbar: Vec<f64>,
    /// Probability of success within the step limit.
    pub success: f64,
    /// Expected episode length (`Σ visits`).
    pub length: f64,
}

pub(crate) struct BlockOut {
    pub(crate) visits: Vec<f64>,
    pub(crate) qbar: Vec<f64>,
    pub(crate) success: f64,
}

/// Runs `policy` (`π(a|s)` per pair) on `mdp` within its step limit; with `rewards` (per
/// pair) also the time-averaged action values at discount `gamma`.
pub fn pass(mdp: &GameMdp, policy: &[f64], rewards: Option<&[f64]>, gamma: f64) -> Pass {
    let mut out = Pass {
        visits: Vec::new(),
        qbar: Vec::new(),
        success: 0.0,
        length: 0.0,
    };
    pass_into(mdp, policy, rewards, gamma, &mut out);
    out
}

/// [`pass`] into `out`, whose vectors are kept across game steps (fresh ones of |pairs|
/// doubles are fresh pages every step); every field is overwritten.
pub fn pass_into(
    mdp: &GameMdp,
    policy: &[f64],
    rewards: Option<&[f64]>,
    gamma: f64,
    out: &mut Pass,
) {
    let mut outs: Vec<Option<BlockOut>> = (0..mdp.n_blocks()).map(|_| None).collect();
    let runs: Vec<Vec<u32>> = mdp
        .groups
        .par_iter()
        .flat_map_iter(|g| same_input_runs(mdp, g, policy, rewards))
        .collect();
    let done: Vec<Vec<(u32, BlockOut)>> = runs
        .par_iter()
        .map(|g| group_pass(mdp, g, policy, rewards, gamma))
        .collect();
    for (i, o) in done.into_iter().flatten() {
        outs[i as usize] = Some(o);
    }
    let outs = outs
        .into_iter()
        .map(|o| o.expect("every block is in one group"));
    let np = mdp.n_pairs();
    let a = mdp.n_actions;
    let (visits, qbar) = (&mut out.visits, &mut out.qbar);
    visits.clear();
    visits.resize(np, 0.0);
    qbar.clear();
    if rewards.is_some() {
        qbar.resize(np, 0.0);
    }
    let mut success = 0.0;
    for (b, o) in mdp.blocks.iter().zip(outs) {
        for (l, &s) in b.iter().enumerate() {
            let (g, l) = (s as usize * a, l * a);
            visits[g..g + a].copy_from_slice(&o.visits[l..l + a]);
            if rewards.is_some() {
                qbar[g..g + a].copy_from_slice(&o.qbar[l..l + a]);
            }
        }
        success += o.success;
    }
    out.length = visits.iter().sum();
    out.success = success;
}

/// A group of twin blocks ([`GameMdp::groups`]) cut into runs whose policy and rewards
/// hash alike ([`inputs_key`]), each run increasing.
fn same_input_runs(
    mdp: &GameMdp,
    group: &[u32],
    policy: &[f64],
    rewards: Option<&[f64]>,
) -> Vec<Vec<u32>> {
    let a = mdp.n_actions;
    let mut keyed: Vec<(u64, u32)> = group
        .iter()
        .map(|&b| (inputs_key(a, &mdp.blocks[b as usize], policy, rewards), b))
        .collect();
    keyed.sort_unstable();
    keyed
        .chunk_by(|x, y| x.0 == y.0)
        .map(|run| run.iter().map(|&(_, b)| b).collect())
        .collect()
}

/// A hash of the policy's and the rewards' bits on `states`, in order.
pub(crate) fn inputs_key(
    n_actions: usize,
    states: &[u32],
    policy: &[f64],
    rewards: Option<&[f64]>,
) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for &s in states {
        let r = s as usize * n_actions..(s as usize + 1) * n_actions;
        for &p in &policy[r.clone()] {
            p.to_bits().hash(&mut h);
        }
        if let Some(rw) = rewards {
            for &x in &rw[r] {
                x.to_bits().hash(&mut h);
            }
        }
    }
    h.finish()
}

/// The passes of a run of twin blocks ([`same_input_runs`]): the first block's pass,
/// then each twin whose policy and rewards agree with the first's bit for bit, state by
/// state, takes its visits and values and sums its own successes over the first's masses
/// (the same computation on the same doubles as its own pass: twins have the same moves and
/// initial probabilities); any other block runs its own pass.
fn group_pass(
    mdp: &GameMdp,
    group: &[u32],
    policy: &[f64],
    rewards: Option<&[f64]>,
    gamma: f64,
) -> Vec<(u32, BlockOut)> {
    if let Some(sp) = mdp.split.as_ref().filter(|sp| group == [sp.block as u32]) {
        let states = &mdp.blocks[sp.block];
        return vec![(
            group[0],
            super::absorbing::pass(mdp, states, sp, policy, rewards, gamma),
        )];
    }
    let mut out = Vec::with_capacity(group.len());
    MASSES.with(|cell| {
        // No pass runs inside another on one thread (nothing below yields to rayon).
        let mut m = cell.borrow_mut();
        let rep = group[0] as usize;
        let mut shared = None;
        for &i in group {
            let b = i as usize;
            let (states, tb) = (&mdp.blocks[b][..], &mdp.tables[b]);
            let need = mdp.horizon as usize * states.len();
            if b == rep {
                if m.len() < need {
                    m.resize(need, 0.0);
                }
                let o = block_pass_in(mdp, states, tb, policy, rewards, gamma, &mut m[..need]);
                out.push((i, o));
                shared = Some(out.len() - 1);
                continue;
            }
            let twin = shared.filter(|_| {
                same_inputs(mdp.n_actions, &mdp.blocks[rep], states, policy)
                    && rewards
                        .is_none_or(|r| same_inputs(mdp.n_actions, &mdp.blocks[rep], states, r))
            });
            let o = match twin {
                Some(at) => {
                    let loc = local_tables(mdp, tb, states, policy);
                    let success = successes(&loc, &m[..need], mdp.horizon as usize);
                    let first = &out[at].1;
                    BlockOut {
                        visits: first.visits.clone(),
                        qbar: first.qbar.clone(),
                        success,
                    }
                }
                None => {
                    let mut own = vec![0.0; need];
                    block_pass_in(mdp, states, tb, policy, rewards, gamma, &mut own)
                }
            };
            out.push((i, o));
        }
    });
    out
}

/// Whether the per-pair values `v` of the states `a` and `b` (`n_actions` each) agree bit
/// for bit, state by state.
pub(crate) fn same_inputs(n_actions: usize, a: &[u32], b: &[u32], v: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(&x, &y)| {
            let (x, y) = (x as usize * n_actions, y as usize * n_actions);
            v[x..x + n_actions]
                .iter()
                .zip(&v[y..y + n_actions])
                .all(|(p, q)| p.to_bits() == q.to_bits())
        })
}

/// The success within the limit from the forward masses `m`: per step, then per success
/// pair in order (with DAC a success step leads on to the absorbing state).
pub(crate) fn successes(loc: &Local, m: &[f64], t_max: usize) -> f64 {
    let nb = loc.nb;
    let mut success = 0.0;
    for t in 0..t_max {
        let cur = &m[t * nb..(t + 1) * nb];
        for (&l, &p) in loc.succ_l.iter().zip(&loc.pi_succ) {
            success += cur[l as usize] * p;
        }
    }
    success
}

/// The per-pass tables of one block: the policy in the block's action-major order, and
/// gathered in the order of the block's predecessor slots, overflow and success lists
/// ([`super::mdp::BlockTables`]).
pub(crate) struct Local {
    pub(crate) nb: usize,
    pub(crate) pi: Vec<f64>,
    pub(crate) slot_pi: Vec<f64>,
    pub(crate) over_pi: Vec<f64>,
    pub(crate) pi_succ: Vec<f64>,
    pub(crate) succ_l: Vec<u32>,
}

pub(crate) fn local_tables(
    mdp: &GameMdp,
    tb: &BlockTables,
    states: &[u32],
    policy: &[f64],
) -> Local {
    let a = mdp.n_actions;
    let nb = states.len();
    let mut pi = vec![0.0; nb * a];
    for (l, &s) in states.iter().enumerate() {
        for x in 0..a {
            pi[x * nb + l] = policy[s as usize * a + x];
        }
    }
    let slot_pi = tb
        .slot_k
        .iter()
        .map(|&k| if k == NO_PAIR { 0.0 } else { pi[k as usize] })
        .collect();
    let over_pi = tb
        .overflow
        .iter()
        .map(|&(_, _, k)| pi[k as usize])
        .collect();
    let pi_succ = tb.succ.iter().map(|&k| pi[k as usize]).collect();
    let succ_l = tb.succ.iter().map(|&k| k % nb as u32).collect();
    Local {
        nb,
        pi,
        slot_pi,
        over_pi,
        pi_succ,
        succ_l,
    }
}

/// Writes the forward masses `m[t * nb + l]` for `t < T` of the block's `states`. Each
/// target's mass is gathered from its predecessor pairs in increasing `(state, action)`, the
/// order in which a scatter over the states and then the actions adds them, from 0: the same
/// doubles. (A pair of a massless state, or a padding slot, adds `+0`, which changes no sum
/// of non-negative terms, as the policy is finite.)
pub(crate) fn propagate(
    mdp: &GameMdp,
    states: &[u32],
    tb: &BlockTables,
    loc: &Local,
    m: &mut [f64],
    t_max: usize,
    simd: bool,
) {
    let nb = loc.nb;
    for (l, &s) in states.iter().enumerate() {
        m[l] = mdp.initial[s as usize];
    }
    for t in 0..t_max.saturating_sub(1) {
        let (head, rest) = m[t * nb..].split_at_mut(nb);
        let (cur, nxt) = (&*head, &mut rest[..nb]);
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

/// The time-averaged action values (module docs) in the block's local, action-major order,
/// from the forward masses `m` and their totals `mass` over `t`.
/// `sink`: the sink slot's value `V_t` per `t` (`t_max + 1` of them; the absorbing state's,
/// `super::absorbing`), else 0.
#[allow(clippy::too_many_arguments)]
pub(crate) fn backward(
    mdp: &GameMdp,
    tb: &BlockTables,
    loc: &Local,
    m: &[f64],
    mass: &[f64],
    r: &[f64],
    gamma: f64,
    t_max: usize,
    simd: bool,
    sink: Option<&[f64]>,
) -> Vec<f64> {
    let (a, nb) = (mdp.n_actions, loc.nb);
    let mut acc = vec![0.0; nb * a];
    // Values with the sink slot `nb` at 0 (or `sink`'s).
    let (mut v_next, mut v_cur) = (vec![0.0; nb + 1], vec![0.0; nb + 1]);
    for t in (1..t_max).rev() {
        if let Some(v) = sink {
            v_next[nb] = v[t + 1];
        }
        let mt = &m[t * nb..(t + 1) * nb];
        let vc = &mut v_cur[..nb];
        vc.fill(0.0);
        for x in 0..a {
            let o = x * nb..(x + 1) * nb;
            kernels::backward_row(
                &mut acc[o.clone()],
                &r[o.clone()],
                &loc.pi[o.clone()],
                &tb.next[o],
                mt,
                vc,
                &v_next,
                gamma,
                simd,
            );
        }
        std::mem::swap(&mut v_next, &mut v_cur);
    }
    // t = 0, where Q_0 also stands in for never-visited states.
    if let Some(v) = sink {
        v_next[nb] = v[1];
    }
    let mut out = vec![0.0; nb * a];
    for l in 0..nb {
        for x in 0..a {
            let k = x * nb + l;
            let q = r[k] + gamma * v_next[tb.next[k] as usize];
            let w = mass[l];
            out[l * a + x] = if w > 0.0 { (acc[k] + m[l] * q) / w } else { q };
        }
    }
    out
}

thread_local! {
    /// Each thread's forward masses, reused across passes (a block's `T x nb` doubles would
    /// otherwise be fresh pages every pass).
    pub(crate) static MASSES: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

fn block_pass_in(
    mdp: &GameMdp,
    states: &[u32],
    tb: &BlockTables,
    policy: &[f64],
    rewards: Option<&[f64]>,
    gamma: f64,
    m: &mut [f64],
) -> BlockOut {
    let a = mdp.n_actions;
    let t_max = mdp.horizon as usize;
    let loc = local_tables(mdp, tb, states, policy);
    let nb = loc.nb;
    let simd = kernels::avx2();
    propagate(mdp, states, tb, &loc, m, t_max, simd);
    let m = &*m;
    let success = successes(&loc, m, t_max);
    let mass = totals(m, nb, t_max);
    let visits: Vec<f64> = (0..nb * a)
        .map(|k| mass[k / a] * loc.pi[(k % a) * nb + k / a])
        .collect();
    let qbar = match rewards {
        None => Vec::new(),
        Some(rw) => {
            let r = local_rewards(a, states, rw);
            backward(mdp, tb, &loc, m, &mass, &r, gamma, t_max, simd, None)
        }
    };
    BlockOut {
        visits,
        qbar,
        success,
    }
}

/// Each state's forward masses `m` (`t_max` steps of `nb`) summed over `t`, in order.
pub(crate) fn totals(m: &[f64], nb: usize, t_max: usize) -> Vec<f64> {
    let mut mass = vec![0.0; nb];
    for t in 0..t_max {
        for (acc, &x) in mass.iter_mut().zip(&m[t * nb..(t + 1) * nb]) {
            *acc += x;
        }
    }
    mass
}

/// The rewards of `states` (per pair of `n_actions`) in the block's action-major order.
pub(crate) fn local_rewards(n_actions: usize, states: &[u32], rw: &[f64]) -> Vec<f64> {
    let nb = states.len();
    let mut r = vec![0.0; nb * n_actions];
    for (l, &s) in states.iter().enumerate() {
        for x in 0..n_actions {
            r[x * nb + l] = rw[s as usize * n_actions + x];
        }
    }
    r
}
