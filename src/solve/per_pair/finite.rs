//! [`evaluate_finite`]: the optimum under per-pair rewards within the episode's step limit.
//!
//! Each distinct (component, rewards) problem is solved by [`finite_exact`]. Problems with
//! many distinct rewards (a learned discriminator) share their component's transitions with
//! the other layouts of that component, so they go through the filtered path side by side
//! ([`finite_exact::solve_finite_lanes`]); problems with few distinct rewards (an oracle or a
//! frozen row), and any lane the filtered path gives up on, take the one-problem path, where
//! the sequence path usually applies. Every path gives the same exact answer, so this choice
//! only moves time.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::tally::ExactSum;
use super::{
    check_length, component_shape, distinct_problems, problem_mdp, OutcomeMix, PairSolveError,
};
use crate::mdp::pairs::Pairs;
use crate::rational::Gamma;
use crate::rewards::table::PairRewards;
use crate::solve::finite_exact::{self, FiniteSolution, Lanes, Values};
use crate::solve::TerminalKind;

/// Problems with at most this many distinct rewards take the one-problem path.
const FEW_VALUES: usize = 32;
/// Problems solved side by side at most (the sweep's floats: 16 bytes per lane per state).
const MAX_LANES: usize = 64;

/// The optimum under per-pair rewards within a finite horizon (time in the state).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FiniteEvaluation {
    /// Initial-probability-weighted success of the worst optimal (time-dependent) policy.
    pub success_min: BigRational,
    /// ... of the best.
    pub success_max: BigRational,
    /// Outcome mix of the canonical optimal policy (lowest optimal action at every step);
    /// `looping` is 0: an episode that does not end is cut at the horizon (`timeout`).
    pub mix: OutcomeMix,
    /// How many distinct (component, rewards) problems were solved.
    pub solves: usize,
}

/// [`super::evaluate`] within `horizon` steps: the exact finite-horizon optimum
/// ([`finite_exact::solve_finite`]) of every distinct (component, rewards) problem,
/// tallied over the initial states. `absorbing` is DAC's per-step reward after a terminal.
///
/// # Errors
/// As [`super::evaluate`].
///
/// # Complexity
/// One finite-horizon solve per distinct problem, O(horizon · (pairs + K log K)) each for
/// `K` distinct Q-keys per step; the problems of a component with many distinct rewards side
/// by side ([`solve_problems`]); in parallel.
pub fn evaluate_finite(
    pairs: &Pairs,
    rewards: &PairRewards,
    gamma: &Gamma,
    absorbing: Option<&BigRational>,
    horizon: u32,
) -> Result<FiniteEvaluation, PairSolveError> {
    check_length(pairs, rewards)?;
    let zero = BigRational::zero();
    let r_abs = absorbing.unwrap_or(&zero);
    let (layout_problem, problems) = distinct_problems(pairs, rewards);
    let solved = solve_problems(pairs, rewards, &problems, gamma, r_abs, horizon)?;
    // [success_min, success_max, success, failure, timeout]
    let mut sums: [ExactSum; 5] = Default::default();
    for (lay, &p) in pairs.layouts.iter().zip(&layout_problem) {
        let sol = &solved[p];
        for (l, prob) in &lay.initial {
            let l = *l as usize;
            if sol.success_min[l] {
                sums[0].add(prob);
            }
            if sol.success_max[l] {
                sums[1].add(prob);
            }
            let k = match sol.canonical_end[l] {
                Some(TerminalKind::Success) => 2,
                Some(TerminalKind::Failure) => 3,
                Some(TerminalKind::Timeout) | None => 4,
            };
            sums[k].add(prob);
        }
    }
    let [success_min, success_max, success, failure, timeout] = sums.map(ExactSum::total);
    Ok(FiniteEvaluation {
        success_min,
        success_max,
        mix: OutcomeMix {
            success,
            failure,
            looping: BigRational::zero(),
            timeout,
        },
        solves: problems.len(),
    })
}

/// Every problem of `problems` (component, reward ids per pair) solved exactly within
/// `horizon` steps, exact values skipped, in the order given.
fn solve_problems(
    pairs: &Pairs,
    rewards: &PairRewards,
    problems: &[(usize, Vec<u32>)],
    gamma: &Gamma,
    r_abs: &BigRational,
    horizon: u32,
) -> Result<Vec<FiniteSolution>, PairSolveError> {
    let one = |p: usize| -> Result<FiniteSolution, PairSolveError> {
        let (c, idx) = &problems[p];
        let det = problem_mdp(pairs, *c, idx, rewards)?;
        Ok(finite_exact::solve_finite_with(
            &det,
            gamma,
            r_abs,
            horizon,
            Values::Skip,
        )?)
    };
    // Side by side: per component, the problems with many distinct rewards, in chunks.
    let many = |idx: &[u32]| {
        let mut ids = idx.to_vec();
        ids.sort_unstable();
        ids.dedup();
        ids.len() > FEW_VALUES && ids.len() <= usize::from(u16::MAX)
    };
    let wide: Vec<bool> = problems.par_iter().map(|(_, idx)| many(idx)).collect();
    let mut by_component: Vec<Vec<usize>> = vec![Vec::new(); pairs.mdp.components.len()];
    for (p, (c, _)) in problems.iter().enumerate() {
        if wide[p] {
            by_component[*c].push(p);
        }
    }
    // A component with one such problem gains nothing from lanes.
    let chunks: Vec<(usize, &[usize])> = by_component
        .iter()
        .enumerate()
        .filter(|(_, ps)| ps.len() > 1)
        .flat_map(|(c, ps)| ps.chunks(MAX_LANES).map(move |ch| (c, ch)))
        .collect();
    let mut out: Vec<Option<FiniteSolution>> = (0..problems.len()).map(|_| None).collect();
    let laned: Vec<Vec<(usize, Option<FiniteSolution>)>> = chunks
        .par_iter()
        .map(|&(c, ps)| {
            let shape = component_shape(pairs, c);
            let exact = |l: usize| {
                let (c, idx) = &problems[ps[l]];
                problem_mdp(pairs, *c, idx, rewards)
                    .expect("a problem with at most u16::MAX distinct rewards")
            };
            let lanes = Lanes {
                reward: ps.iter().map(|&p| problems[p].1.as_slice()).collect(),
                floats: &rewards.floats,
                exact: &exact,
            };
            let solved = finite_exact::solve_finite_lanes(&shape, &lanes, gamma, r_abs, horizon)?;
            Ok(ps.iter().copied().zip(solved).collect())
        })
        .collect::<Result<_, PairSolveError>>()?;
    for (p, sol) in laned.into_iter().flatten() {
        out[p] = sol;
    }
    // The rest, and the lanes the filtered path gave up on, one problem at a time.
    let rest: Vec<usize> = (0..problems.len()).filter(|&p| out[p].is_none()).collect();
    let solved: Vec<FiniteSolution> = rest.par_iter().map(|&p| one(p)).collect::<Result<_, _>>()?;
    for (p, sol) in rest.into_iter().zip(solved) {
        out[p] = Some(sol);
    }
    Ok(out
        .into_iter()
        .map(|s| s.expect("every problem solved"))
        .collect())
}
