//! The finite horizon: time is part of the state and the episode is cut after `T` steps,
//! solved exactly by [`crate::solve::finite_exact`] (values differ there by as little as
//! `gamma^T`, far below f64 resolution, so ties and near-ties are decided exactly).
//!
//! # Complexity
//! See [`crate::solve::finite_exact`]; components in parallel.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::evaluate::{Evaluation, Mix};
use super::prepare::Prepared;
use crate::error::{Error, Result};
use crate::rational::Gamma;
use crate::rewards::RewardPair;
use crate::solve::finite_exact::solve_finite;
use crate::solve::{Guarantee, TerminalKind};

/// The finite-horizon evaluation of every component, exact for the given rewards
/// (`guarantee` is the rewards' own: exact, or float for f64-valued rewards).
///
/// # Errors
/// Only for a malformed MDP (a bug).
pub fn evaluate(
    prep: &Prepared,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gamma: &Gamma,
    horizon: u32,
    guarantee: Guarantee,
) -> Result<Evaluation> {
    let values = vec![pair.other.clone(), pair.expert.clone()];
    let parts: Vec<Result<Evaluation>> = prep
        .dets
        .par_iter()
        .zip(prep.mdp.components.par_iter())
        .map(|(d, c)| {
            let mut d = d.clone();
            d.reward_values = values.clone();
            let sol = solve_finite(&d, gamma, absorbing, horizon)
                .map_err(|e| Error::Other(format!("finite-horizon solver: {e}")))?;
            let mut ev = empty(guarantee);
            for (s, p) in &c.initial {
                let s = *s as usize;
                ev.value += p * &sol.values[s];
                if sol.success_min[s] {
                    ev.success_min += p;
                }
                if sol.success_max[s] {
                    ev.success_max += p;
                }
                match sol.canonical_end[s] {
                    Some(TerminalKind::Success) => ev.mix.success += p,
                    Some(TerminalKind::Failure) => ev.mix.failure += p,
                    _ => ev.mix.timeout += p,
                }
            }
            Ok(ev)
        })
        .collect();
    let mut total = empty(guarantee);
    for ev in parts {
        let ev = ev?;
        total.value += ev.value;
        total.success_min += ev.success_min;
        total.success_max += ev.success_max;
        total.mix.success += ev.mix.success;
        total.mix.failure += ev.mix.failure;
        total.mix.timeout += ev.mix.timeout;
    }
    Ok(total)
}

fn empty(guarantee: Guarantee) -> Evaluation {
    Evaluation {
        success_min: BigRational::zero(),
        success_max: BigRational::zero(),
        mix: Mix::default(),
        guarantee,
        witness: None,
        value: BigRational::zero(),
    }
}
