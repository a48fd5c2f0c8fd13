//! [`evaluate_finite`]: the optimum under per-pair rewards within the episode's step limit.
//!
//! Each distinct (component, rewards) problem is solved by [`finite_exact`]. Problems with
//! many distinct rewards (a learned discriminator) share their component's transitions with
//! the other layouts of that component, so they go through the filtered path side by side
//! ([`finite_exact::solve_finite_lanes`]); problems with few distinct rewards (an oracle or a
//! frozen row), and any lane the filtered path gives up on, take the one-problem path, where
//! the sequence path usually applies. Every path gives the same exact answer, so this choice
//! only moves time. Where the layouts' components repeat the states that several layouts
//! reach (DoorKey: six times over), the task's real pairs are solved as one problem instead
//! ([`global_mdp`]), again with the same answer.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::tally::ExactSum;
use super::{
    check_length, component_shape, distinct_problems, problem_mdp, solver_next, OutcomeMix,
    PairSolveError,
};
use crate::mdp::pairs::Pairs;
use crate::rational::Gamma;
use crate::rewards::table::PairRewards;
use crate::solve::finite_exact::{self, FiniteSolution, Lanes, Values};
use crate::solve::{DetMdp, TerminalKind};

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
    /// How many distinct (component, rewards) problems were solved (1: the task's pairs as
    /// one problem).
    pub solves: usize,
}

/// [`super::evaluate`] within `horizon` steps: the exact finite-horizon optimum
/// ([`finite_exact::solve_finite`]) of every distinct (component, rewards) problem, or of
/// the task's pairs as one problem where the layouts' components repeat states
/// ([`global_mdp`]), tallied over the initial states. `absorbing` is DAC's per-step reward after a terminal.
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
    evaluate_finite_with(pairs, rewards, gamma, absorbing, horizon, false)
}

/// [`evaluate_finite`] by the layout problems always (never the task's pairs as one problem,
/// [`global_mdp`]); the same answer, for cross-checks.
///
/// # Errors
/// As [`evaluate_finite`].
pub fn evaluate_finite_by_layout(
    pairs: &Pairs,
    rewards: &PairRewards,
    gamma: &Gamma,
    absorbing: Option<&BigRational>,
    horizon: u32,
) -> Result<FiniteEvaluation, PairSolveError> {
    evaluate_finite_with(pairs, rewards, gamma, absorbing, horizon, true)
}

fn evaluate_finite_with(
    pairs: &Pairs,
    rewards: &PairRewards,
    gamma: &Gamma,
    absorbing: Option<&BigRational>,
    horizon: u32,
    by_layout: bool,
) -> Result<FiniteEvaluation, PairSolveError> {
    check_length(pairs, rewards)?;
    let zero = BigRational::zero();
    let r_abs = absorbing.unwrap_or(&zero);
    let (layout_problem, problems) = distinct_problems(pairs, rewards);
    // [success_min, success_max, success, failure, timeout]
    let mut sums: [ExactSum; 5] = Default::default();
    let mut add = |sol: &FiniteSolution, s: usize, prob: &BigRational| {
        if sol.success_min[s] {
            sums[0].add(prob);
        }
        if sol.success_max[s] {
            sums[1].add(prob);
        }
        let k = match sol.canonical_end[s] {
            Some(TerminalKind::Success) => 2,
            Some(TerminalKind::Failure) => 3,
            Some(TerminalKind::Timeout) | None => 4,
        };
        sums[k].add(prob);
    };
    let global = (!by_layout)
        .then(|| global_mdp(pairs, rewards, &problems))
        .flatten();
    let solves = match global {
        Some(global) => {
            let sol =
                finite_exact::solve_finite_with(&global, gamma, r_abs, horizon, Values::Skip)?;
            for lay in &pairs.layouts {
                for (l, prob) in &lay.initial {
                    add(&sol, lay.global[*l as usize] as usize, prob);
                }
            }
            1
        }
        None => {
            let solved = solve_problems(pairs, rewards, &problems, gamma, r_abs, horizon)?;
            for (lay, &p) in pairs.layouts.iter().zip(&layout_problem) {
                for (l, prob) in &lay.initial {
                    add(&solved[p], *l as usize, prob);
                }
            }
            problems.len()
        }
    };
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
        solves,
    })
}

/// The task's un-merged pairs as one problem, when that is less work than the layout problems:
/// the layouts' components repeat every state that several layouts reach (DoorKey: the states
/// after the key is picked up are shared by the layouts that differ only in where it lay, so
/// its 36 layout problems hold 43,488 states for 7,056 real ones). A state's finite-horizon
/// answer depends only on the pairs reachable from it, which are the same pairs with the same
/// rewards in either form, so the answer is the same; `None` (solve by layout) when the layout
/// problems hold fewer than twice the real states (then they run side by side in lanes, or
/// colour-blind rewards merge them) or the table has more distinct rewards than a problem
/// indexes.
fn global_mdp(
    pairs: &Pairs,
    rewards: &PairRewards,
    problems: &[(usize, Vec<u32>)],
) -> Option<DetMdp> {
    let by_layout: usize = problems.iter().map(|(_, idx)| idx.len()).sum();
    if by_layout < 2 * pairs.n_pairs() {
        return None;
    }
    let reward: Vec<u16> = rewards
        .index
        .iter()
        .map(|&i| u16::try_from(i).ok())
        .collect::<Option<_>>()?;
    Some(DetMdp {
        n_states: pairs.n_states(),
        n_actions: 7,
        next: pairs.next.iter().map(|&t| solver_next(t)).collect(),
        reward,
        reward_values: rewards.values.clone(),
        // Not read by the finite-horizon solve.
        expert: vec![0; pairs.n_states()],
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
