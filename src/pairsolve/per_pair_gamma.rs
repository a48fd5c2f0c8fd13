//! Per-pair rewards (a user's table, a learned `D`) analysed over every discount factor in
//! (0, 1): the weighted success range of the optimal policies as an exact step function of
//! gamma, whose breakpoints are the row's thresholds.
//!
//! The problems are [`super::per_pair`]'s (one per distinct (component, reward vector), the
//! colour-equivalent layouts with equal rewards sharing one), each analysed by
//! [`crate::solve::parametric`] and weighted by the initial probabilities of the layouts that map to it;
//! the sum over problems is [`StepFn::sum`]. Complete by construction, like the oracle rows'
//! analysis: it is the same analysis, on more distinct reward values.
//!
//! # Complexity
//! One parametric analysis per distinct problem (problems in parallel, advantage polynomials'
//! root structures shared through one [`RootCache`]). Rewards that are all distinct (a learned
//! `D`) give up to one distinct advantage polynomial per pair and policy round, each with
//! coefficients as long as the rewards' common denominator: far more work than an oracle row,
//! which has two values.

use std::collections::BTreeMap;

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::per_pair::{check_length, distinct_problems, problem_mdp, PairSolveError};
use crate::mdp::pairs::Pairs;
use crate::rewards::table::PairRewards;
use crate::solve::parametric::{analyse_gamma_with, RootCache};
use crate::solve::step_fn::{success_step, StepFn, SuccessRange};

/// The initial-probability-weighted success range of the optimal policies under `rewards`, as
/// a function of gamma on (0, 1); `absorbing` is DAC's per-step reward after any terminal.
///
/// # Errors
/// As [`super::per_pair::evaluate`].
pub fn success_in_gamma(
    pairs: &Pairs,
    rewards: &PairRewards,
    absorbing: Option<&BigRational>,
) -> Result<StepFn<SuccessRange>, PairSolveError> {
    check_length(pairs, rewards)?;
    let zero = BigRational::zero();
    let absorbing = absorbing.unwrap_or(&zero);
    let (layout_problem, problems) = distinct_problems(pairs, rewards);
    // Each problem's starts: colour-equivalent layouts sharing it add their probabilities.
    let mut starts: Vec<BTreeMap<u32, BigRational>> = vec![BTreeMap::new(); problems.len()];
    for (lay, &p) in pairs.layouts.iter().zip(&layout_problem) {
        for (l, prob) in &lay.initial {
            *starts[p].entry(*l).or_insert_with(BigRational::zero) += prob;
        }
    }
    let roots = RootCache::new();
    let parts: Vec<Result<StepFn<SuccessRange>, PairSolveError>> = problems
        .par_iter()
        .zip(starts.into_par_iter())
        .map(|((c, idx), start)| {
            let det = problem_mdp(pairs, *c, idx, rewards)?;
            let an = analyse_gamma_with(&det, absorbing, &roots)?;
            let initial: Vec<(u32, BigRational)> = start.into_iter().collect();
            Ok(success_step(&det, &an, &initial))
        })
        .collect();
    let parts = parts.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(StepFn::sum(&parts))
}
