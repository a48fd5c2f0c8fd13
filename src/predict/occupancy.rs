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

use super::mdp::{GameMdp, END};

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

struct BlockOut {
    visits: Vec<f64>,
    qbar: Vec<f64>,
    success: f64,
}

/// Runs `policy` (`π(a|s)` per pair) on `mdp` within its step limit; with `rewards` (per
/// pair) also the time-averaged action values at discount `gamma`.
pub fn pass(mdp: &GameMdp, policy: &[f64], rewards: Option<&[f64]>, gamma: f64) -> Pass {
    let outs: Vec<BlockOut> = mdp
        .blocks
        .par_iter()
        .map(|b| block_pass(mdp, b, policy, rewards, gamma))
        .collect();
    let np = mdp.n_pairs();
    let a = mdp.n_actions;
    let mut visits = vec![0.0; np];
    let mut qbar = if rewards.is_some() {
        vec![0.0; np]
    } else {
        Vec::new()
    };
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
    let length = visits.iter().sum();
    Pass {
        visits,
        qbar,
        success,
        length,
    }
}

/// One block's tables in local indices, stored action-major (`[x * nb + l]`) so the
/// backward pass runs over states with the actions outside: each state's value is still
/// summed in action order (the same doubles), but the states' sums are independent, which
/// the processor overlaps.
struct Local {
    nb: usize,
    /// Local successor per action and state; an ended episode goes to slot `nb`, a sink
    /// whose mass is dropped and whose value is 0 (so the loops have no branch on it).
    next: Vec<u32>,
    succ: Vec<bool>,
    pi: Vec<f64>,
}

fn local_tables(mdp: &GameMdp, states: &[u32], policy: &[f64]) -> Local {
    let a = mdp.n_actions;
    let nb = states.len();
    let mut next = vec![nb as u32; nb * a];
    let mut succ = vec![false; nb * a];
    let mut pi = vec![0.0; nb * a];
    for (l, &s) in states.iter().enumerate() {
        for x in 0..a {
            let k = s as usize * a + x;
            let t = mdp.next[k];
            if t != END {
                next[x * nb + l] = mdp.local[t as usize];
            }
            succ[x * nb + l] = mdp.success[k];
            pi[x * nb + l] = policy[k];
        }
    }
    Local { nb, next, succ, pi }
}

/// The forward masses `m[t * nb + l]` for `t < T` and the success within the limit. Each
/// target's mass is summed over `(state, action)` in increasing order.
fn forward(mdp: &GameMdp, states: &[u32], loc: &Local, t_max: usize) -> (Vec<f64>, f64) {
    let (a, nb) = (mdp.n_actions, loc.nb);
    let mut m = vec![0.0; t_max * nb];
    for (l, &s) in states.iter().enumerate() {
        m[l] = mdp.initial[s as usize];
    }
    let mut success = 0.0;
    let mut nxt = vec![0.0; nb + 1];
    for t in 0..t_max {
        nxt.fill(0.0);
        let cur = &m[t * nb..(t + 1) * nb];
        for (l, &ms) in cur.iter().enumerate() {
            if ms == 0.0 {
                continue;
            }
            for x in 0..a {
                let k = x * nb + l;
                let p = ms * loc.pi[k];
                // Success is the step's own (with DAC it leads on to the absorbing state).
                if loc.succ[k] {
                    success += p;
                }
                nxt[loc.next[k] as usize] += p;
            }
        }
        if t + 1 < t_max {
            for (dst, &v) in m[(t + 1) * nb..(t + 2) * nb].iter_mut().zip(&nxt[..nb]) {
                *dst = if v < FLUSH { 0.0 } else { v };
            }
        }
    }
    (m, success)
}

/// The time-averaged action values (module docs) in the block's local, action-major order,
/// from the forward masses `m` and their totals `mass` over `t`.
fn backward(
    mdp: &GameMdp,
    loc: &Local,
    m: &[f64],
    mass: &[f64],
    r: &[f64],
    gamma: f64,
    t_max: usize,
) -> Vec<f64> {
    let (a, nb) = (mdp.n_actions, loc.nb);
    let mut acc = vec![0.0; nb * a];
    // Values with the sink slot `nb` at 0.
    let (mut v_next, mut v_cur) = (vec![0.0; nb + 1], vec![0.0; nb + 1]);
    for t in (1..t_max).rev() {
        let mt = &m[t * nb..(t + 1) * nb];
        let vc = &mut v_cur[..nb];
        vc.fill(0.0);
        for x in 0..a {
            let o = x * nb..(x + 1) * nb;
            let it = acc[o.clone()]
                .iter_mut()
                .zip(&r[o.clone()])
                .zip(&loc.pi[o.clone()])
                .zip(&loc.next[o])
                .zip(mt.iter().zip(vc.iter_mut()));
            for ((((ac, &rk), &pk), &nk), (&ml, vs)) in it {
                let q = rk + gamma * v_next[nk as usize];
                *ac += ml * q;
                *vs += pk * q;
            }
        }
        std::mem::swap(&mut v_next, &mut v_cur);
    }
    // t = 0, where Q_0 also stands in for never-visited states.
    let mut out = vec![0.0; nb * a];
    for l in 0..nb {
        for x in 0..a {
            let k = x * nb + l;
            let q = r[k] + gamma * v_next[loc.next[k] as usize];
            let w = mass[l];
            out[l * a + x] = if w > 0.0 { (acc[k] + m[l] * q) / w } else { q };
        }
    }
    out
}

fn block_pass(
    mdp: &GameMdp,
    states: &[u32],
    policy: &[f64],
    rewards: Option<&[f64]>,
    gamma: f64,
) -> BlockOut {
    let a = mdp.n_actions;
    let t_max = mdp.horizon as usize;
    let loc = local_tables(mdp, states, policy);
    let nb = loc.nb;
    let (m, success) = forward(mdp, states, &loc, t_max);
    let mut mass = vec![0.0; nb];
    for t in 0..t_max {
        for (acc, &x) in mass.iter_mut().zip(&m[t * nb..(t + 1) * nb]) {
            *acc += x;
        }
    }
    let visits: Vec<f64> = (0..nb * a)
        .map(|k| mass[k / a] * loc.pi[(k % a) * nb + k / a])
        .collect();
    let qbar = match rewards {
        None => Vec::new(),
        Some(rw) => {
            let mut r = vec![0.0; nb * a];
            for (l, &s) in states.iter().enumerate() {
                for x in 0..a {
                    r[x * nb + l] = rw[s as usize * a + x];
                }
            }
            backward(mdp, &loc, &m, &mass, &r, gamma, t_max)
        }
    };
    BlockOut {
        visits,
        qbar,
        success,
    }
}
