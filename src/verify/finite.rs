//! The finite horizon: time is part of the state and the episode is cut after `T` steps.
//!
//! Backward induction in f64: `V_T = 0`, `V_t(s) = max_a r(s,a) + gamma * W_{t+1}(s,a)`,
//! where `W` is `V_{t+1}(next)` for a state, the terminal's value for a terminal (DAC's
//! absorbing state pays until the step limit), and 0 after the last step (a time-out).
//! Actions within a relative 1e-12 of the best count as optimal; results are `float`.
//!
//! # Complexity
//! O(T · |S| · |A|) time per component, O(T · |S|) space for the stored policy.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::evaluate::{Evaluation, Mix};
use super::prepare::Prepared;
use crate::rational::to_f64;
use crate::rewards::RewardPair;
use crate::solve::{Guarantee, Next, TerminalKind};

/// Per-component result: (mix, success_min, success_max) weighted by initial probability.
fn component(
    d: &crate::solve::DetMdp,
    initial: &[(u32, BigRational)],
    r: [f64; 2],
    absorbing: f64,
    gamma: f64,
    horizon: u32,
) -> (Mix, BigRational, BigRational, f64) {
    let n = d.n_states;
    let t_max = horizon as usize;
    let mut v_next = vec![0.0f64; n];
    let mut v = vec![0.0f64; n];
    // optimal[t * n + s]: near-optimal action mask at time t.
    let mut optimal = vec![0u8; t_max * n];
    let mut q = [0.0f64; 7];
    for t in (0..t_max).rev() {
        // Absorbing steps left after a terminal entered at step t + 1; the backup below
        // multiplies by gamma once more.
        let left = (t_max - t - 1) as i32;
        let term = if absorbing == 0.0 {
            0.0
        } else {
            absorbing * (1.0 - gamma.powi(left)) / (1.0 - gamma)
        };
        for s in 0..n {
            let mut best = f64::NEG_INFINITY;
            for (a, qa) in q.iter_mut().enumerate().take(d.n_actions) {
                let w = match d.next(s, a) {
                    Next::State(j) => v_next[j as usize],
                    Next::Terminal(_) => term,
                };
                *qa = r[d.reward_index(s, a) as usize] + gamma * w;
                best = best.max(*qa);
            }
            let tol = 1e-12 * (1.0 + best.abs());
            let mut m = 0u8;
            for (a, qa) in q.iter().enumerate().take(d.n_actions) {
                if *qa >= best - tol {
                    m |= 1 << a;
                }
            }
            optimal[t * n + s] = m;
            v[s] = best;
        }
        std::mem::swap(&mut v, &mut v_next);
    }
    // Success ranges over near-optimal policies, backwards in time.
    let mut smin_next = vec![false; n];
    let mut smax_next = vec![false; n];
    let (mut smin, mut smax) = (vec![false; n], vec![false; n]);
    for t in (0..t_max).rev() {
        for s in 0..n {
            let m = optimal[t * n + s];
            let (mut all, mut any) = (true, false);
            for a in 0..d.n_actions {
                if m >> a & 1 == 0 {
                    continue;
                }
                let ok_min = match d.next(s, a) {
                    Next::Terminal(k) => (k == TerminalKind::Success, k == TerminalKind::Success),
                    Next::State(j) => (smin_next[j as usize], smax_next[j as usize]),
                };
                all &= ok_min.0;
                any |= ok_min.1;
            }
            smin[s] = all;
            smax[s] = any;
        }
        std::mem::swap(&mut smin, &mut smin_next);
        std::mem::swap(&mut smax, &mut smax_next);
    }
    // After the last swap, `v_next` holds V_0.
    let v0 = v_next;
    let mut mix = Mix::default();
    let (mut wmin, mut wmax) = (BigRational::zero(), BigRational::zero());
    let mut value = 0.0;
    for (s0, p) in initial {
        let s0 = *s0 as usize;
        value += to_f64(p) * v0[s0];
        if smin_next[s0] {
            wmin += p;
        }
        if smax_next[s0] {
            wmax += p;
        }
        let mut s = s0;
        let mut end = None;
        for t in 0..t_max {
            let a = optimal[t * n + s].trailing_zeros() as usize;
            match d.next(s, a) {
                Next::Terminal(k) => {
                    end = Some(k);
                    break;
                }
                Next::State(j) => s = j as usize,
            }
        }
        match end {
            Some(TerminalKind::Success) => mix.success += p,
            Some(TerminalKind::Failure) => mix.failure += p,
            _ => mix.timeout += p,
        }
    }
    (mix, wmin, wmax, value)
}

/// The finite-horizon evaluation of every component (guarantee: float).
pub fn evaluate(
    prep: &Prepared,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gamma: &BigRational,
    horizon: u32,
) -> Evaluation {
    let r = [to_f64(&pair.other), to_f64(&pair.expert)];
    let (g, abs) = (to_f64(gamma), to_f64(absorbing));
    let parts: Vec<_> = prep
        .dets
        .par_iter()
        .zip(prep.mdp.components.par_iter())
        .map(|(d, c)| component(d, &c.initial, r, abs, g, horizon))
        .collect();
    let mut ev = Evaluation {
        success_min: BigRational::zero(),
        success_max: BigRational::zero(),
        mix: Mix::default(),
        guarantee: Guarantee::Float,
        witness: None,
        value: BigRational::zero(),
    };
    let mut value = 0.0;
    for (mix, a, b, v) in parts {
        value += v;
        ev.success_min += a;
        ev.success_max += b;
        ev.mix.success += mix.success;
        ev.mix.failure += mix.failure;
        ev.mix.timeout += mix.timeout;
    }
    ev.value = BigRational::from_float(value).unwrap_or_else(BigRational::zero);
    ev
}
