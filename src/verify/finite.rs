//! The finite horizon: time is part of the state and the episode is cut after `T` steps,
//! solved exactly by [`crate::solve::finite_exact`] (values differ there by as little as
//! `gamma^T`, far below f64 resolution, so ties and near-ties are decided exactly).
//!
//! The initial value is summed over a common denominator: every exact value at time 0 is a
//! fraction whose denominator divides `D q^T` (`D` the rewards' common denominator, `gamma =
//! p / q`), a number of `T log2 q` bits, so each initial state adds one exact division and a
//! product to an integer, and one gcd at the end reduces the sum. Adding the rationals one by
//! one would take two gcds of such numbers per initial state, which cost more than the solve.
//!
//! # Complexity
//! See [`crate::solve::finite_exact`]; components in parallel. The sums: O(initial states)
//! big-integer products of O(T log q) bits.

use std::collections::BTreeMap;

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Zero};
use rayon::prelude::*;

use super::evaluate::{Evaluation, Mix};
use super::solvable::Solvable;
use crate::error::{Error, Result};
use crate::rational::Gamma;
use crate::rewards::RewardPair;
use crate::solve::finite_exact::solve_finite;
use crate::solve::{Guarantee, TerminalKind};

/// A component's share: the exact probabilities, and the numerator of its value sum over
/// `m` (the common multiple of the values' denominators) per denominator of the initial
/// probabilities.
struct Part {
    sums: [BigRational; 5],
    value: BTreeMap<BigInt, BigInt>,
}

/// The finite-horizon evaluation of every component, exact for the given rewards
/// (`guarantee` is the rewards' own: exact, or float for f64-valued rewards).
///
/// # Errors
/// Only for a malformed MDP (a bug).
pub fn evaluate<P: Solvable + ?Sized>(
    prep: &P,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gamma: &Gamma,
    horizon: u32,
    guarantee: Guarantee,
) -> Result<Evaluation> {
    let values = vec![pair.other.clone(), pair.expert.clone()];
    // m = D q^T: every value's denominator divides it (see the module docs).
    let den = values
        .iter()
        .chain(std::iter::once(absorbing))
        .fold(BigInt::one(), |d, v| d.lcm(v.denom()));
    let m = den * num_traits::pow(gamma.denom().clone(), horizon as usize);
    let parts: Vec<Result<Part>> = prep
        .dets()
        .par_iter()
        .enumerate()
        .map(|(c, d)| {
            let mut d = d.clone();
            d.reward_values = values.clone();
            let sol = solve_finite(&d, gamma, absorbing, horizon)
                .map_err(|e| Error::Other(format!("finite-horizon solver: {e}")))?;
            // [success_min, success_max, success, failure, timeout]
            let mut sums: [BigRational; 5] = Default::default();
            let mut value: BTreeMap<BigInt, BigInt> = BTreeMap::new();
            for (s, p) in prep.initial(c) {
                let s = *s as usize;
                let v = &sol.values[s];
                let (scale, rem) = m.div_rem(v.denom());
                debug_assert!(rem.is_zero(), "a value's denominator divides D q^T");
                *value.entry(p.denom().clone()).or_default() += p.numer() * v.numer() * scale;
                if sol.success_min[s] {
                    sums[0] += p;
                }
                if sol.success_max[s] {
                    sums[1] += p;
                }
                let k = match sol.canonical_end[s] {
                    Some(TerminalKind::Success) => 2,
                    Some(TerminalKind::Failure) => 3,
                    _ => 4,
                };
                sums[k] += p;
            }
            Ok(Part { sums, value })
        })
        .collect();
    let mut sums: [BigRational; 5] = Default::default();
    let mut value: BTreeMap<BigInt, BigInt> = BTreeMap::new();
    for part in parts {
        let part = part?;
        for (a, b) in sums.iter_mut().zip(part.sums) {
            *a += b;
        }
        for (d, n) in part.value {
            *value.entry(d).or_default() += n;
        }
    }
    // One common denominator P m for the few denominators P_i of the probabilities.
    let p_lcm = value.keys().fold(BigInt::one(), |l, d| l.lcm(d));
    let numer = value
        .into_iter()
        .fold(BigInt::zero(), |acc, (d, n)| acc + n * (&p_lcm / d));
    let [success_min, success_max, success, failure, timeout] = sums;
    Ok(Evaluation {
        success_min,
        success_max,
        mix: Mix {
            success,
            failure,
            timeout,
            ..Mix::default()
        },
        guarantee,
        witness: None,
        value: BigRational::new(numer, p_lcm * m),
    })
}
