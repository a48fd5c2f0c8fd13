//! Exact sums over initial states: what a row reports ([`Tally`]), without a gcd per term.

use std::collections::HashMap;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;

use super::OutcomeMix;
use crate::solve::{outcomes, ExactValues, Outcome, Solution, TerminalKind};

/// What a row reports, summed over initial states: the success of the worst and the best
/// optimal policy, the canonical policy's outcome mix and the optimal value, each weighted by
/// the state's exact initial probability. Shared by `verify`'s oracle rows and [`super::evaluate`].
#[derive(Default)]
pub struct Tally {
    sums: [ExactSum; 7],
}

impl Tally {
    /// Adds initial state `s` of probability `p`; returns whether its canonical optimal policy
    /// does not succeed (a witness candidate).
    pub fn add(
        &mut self,
        out: &outcomes::Outcomes,
        sol: &Solution,
        s: usize,
        p: &BigRational,
    ) -> bool {
        match &sol.exact {
            Some(e) => self.add_exact(out, e, s, p),
            None => self.add_outcome(out, s, p),
        }
    }

    /// [`Tally::add`] with the exact values of an optimal solution given alone.
    pub fn add_exact(
        &mut self,
        out: &outcomes::Outcomes,
        values: &ExactValues,
        s: usize,
        p: &BigRational,
    ) -> bool {
        let fails = self.add_outcome(out, s, p);
        // Unnormalised product: a gcd per initial state would dominate a learned-D solve.
        let v = values.get_raw(s);
        self.sums[6].add(&BigRational::new_raw(
            p.numer() * v.numer(),
            p.denom() * v.denom(),
        ));
        fails
    }

    /// Adds `v` to the value (an initial probability times an optimal value, or a sum of such).
    pub fn add_value(&mut self, v: &BigRational) {
        self.sums[6].add(v);
    }

    /// [`Tally::add`] without the value (which then stays 0).
    pub fn add_outcome(&mut self, out: &outcomes::Outcomes, s: usize, p: &BigRational) -> bool {
        if out.success_min[s] {
            self.sums[0].add(p);
        }
        if out.success_max[s] {
            self.sums[1].add(p);
        }
        let k = match out.canonical[s] {
            Outcome::Terminal(TerminalKind::Success) => 2,
            Outcome::Terminal(TerminalKind::Failure) => 3,
            Outcome::Loop { .. } => 4,
            Outcome::Terminal(TerminalKind::Timeout) => 5,
        };
        self.sums[k].add(p);
        k != 2
    }

    /// Merges another tally (of other initial states) into this one.
    pub fn merge(&mut self, other: Tally) {
        for (a, b) in self.sums.iter_mut().zip(other.sums) {
            a.merge(b);
        }
    }

    /// `(mix, success_min, success_max, value)`.
    pub fn finish(self) -> (OutcomeMix, BigRational, BigRational, BigRational) {
        let [smin, smax, success, failure, looping, timeout, value] =
            self.sums.map(ExactSum::total);
        (
            OutcomeMix {
                success,
                failure,
                looping,
                timeout,
            },
            smin,
            smax,
            value,
        )
    }
}

/// An exact sum of many probabilities, added without a gcd each time: numerators are summed
/// per denominator and combined once at the end.
///
/// The probabilities of a task's initial states have a handful of denominators, mostly one
/// after another: the denominator of the last addition is compared first, so most additions
/// are one comparison and one small in-place addition, without hashing a big integer.
#[derive(Default)]
pub(super) struct ExactSum {
    /// `(denominator, numerator sum)`, one per denominator seen.
    parts: Vec<(BigInt, BigInt)>,
    /// Index in `parts` of each denominator.
    index: HashMap<BigInt, usize>,
    /// The part of the last addition.
    last: usize,
}

impl ExactSum {
    pub(super) fn add(&mut self, p: &BigRational) {
        self.add_parts(p.denom(), p.numer());
    }

    fn add_parts(&mut self, d: &BigInt, n: &BigInt) {
        if let Some((ld, ln)) = self.parts.get_mut(self.last) {
            if ld == d {
                *ln += n;
                return;
            }
        }
        // Most denominators repeat: look up before cloning one as a key.
        match self.index.get(d) {
            Some(&i) => {
                self.parts[i].1 += n;
                self.last = i;
            }
            None => {
                self.index.insert(d.clone(), self.parts.len());
                self.last = self.parts.len();
                self.parts.push((d.clone(), n.clone()));
            }
        }
    }

    /// Adds every part of `other`.
    fn merge(&mut self, other: ExactSum) {
        for (d, n) in &other.parts {
            self.add_parts(d, n);
        }
    }

    pub(super) fn total(self) -> BigRational {
        let mut parts = self.parts;
        // Sum in a fixed order (the result is exact either way; this keeps work reproducible).
        parts.sort();
        parts
            .into_iter()
            .fold(BigRational::zero(), |s, (d, n)| s + BigRational::new(n, d))
    }
}
