//! Piecewise-constant functions of the discount factor with algebraic breakpoints: the
//! success of optimal agents as a function of gamma, per component and summed over a task.
//!
//! A [`StepFn`] has breakpoints `p_0 < ... < p_{m-1}` in `(0, 1)`, a value on each open gap
//! (`between`, `m + 1` entries) and a value at each breakpoint (`at`). [`success_step`] builds
//! one from a component's [`ParamAnalysis`] with the outcome code ([`super::outcomes`]);
//! [`StepFn::sum`] adds many by one exact merge of their breakpoints (equal algebraic numbers
//! found exactly, see [`super::poly::Root::cmp`]), and [`StepFn::compress`] drops breakpoints
//! where nothing changes, so the result's breakpoints are exactly the thresholds.
//!
//! # Complexity
//! [`success_step`]: O((m + 1) * n_states * n_actions) for m breakpoints. [`StepFn::sum`]:
//! O(M log M) exact comparisons for M breakpoints in total (most decided by disjoint
//! intervals), plus O(M * k) value additions for k functions' changes.

use std::cmp::Ordering;
use std::ops::{Add, Sub};

use num_rational::BigRational;
use num_traits::Zero;

use super::outcomes::{success_max, success_min};
use super::parametric::{cmp_roots, ParamAnalysis};
use super::poly::Root;
use super::DetMdp;

/// A piecewise-constant function on `(0, 1)` with breakpoints at algebraic numbers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StepFn<T> {
    /// Breakpoints, increasing.
    pub points: Vec<Root>,
    /// Value at each breakpoint.
    pub at: Vec<T>,
    /// Value on each open gap: before the first point, between points, after the last.
    pub between: Vec<T>,
}

/// The initial-probability-weighted success over all optimal policies: (worst, best).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct SuccessRange {
    /// Weighted success of the worst optimal policy.
    pub min: BigRational,
    /// Weighted success of the best optimal policy.
    pub max: BigRational,
}

impl Add for SuccessRange {
    type Output = SuccessRange;
    fn add(self, o: SuccessRange) -> SuccessRange {
        SuccessRange {
            min: self.min + o.min,
            max: self.max + o.max,
        }
    }
}

impl Sub for SuccessRange {
    type Output = SuccessRange;
    fn sub(self, o: SuccessRange) -> SuccessRange {
        SuccessRange {
            min: self.min - o.min,
            max: self.max - o.max,
        }
    }
}

/// The success range of the optimal sets `optimal` from the weighted initial states.
pub fn success_range(mdp: &DetMdp, optimal: &[u8], initial: &[(u32, BigRational)]) -> SuccessRange {
    let (lo, hi) = (success_min(mdp, optimal), success_max(mdp, optimal));
    let mut r = SuccessRange::default();
    for (s, p) in initial {
        if lo[*s as usize] {
            r.min += p;
        }
        if hi[*s as usize] {
            r.max += p;
        }
    }
    r
}

/// The success range of a component as a function of gamma (compressed).
pub fn success_step(
    mdp: &DetMdp,
    analysis: &ParamAnalysis,
    initial: &[(u32, BigRational)],
) -> StepFn<SuccessRange> {
    StepFn {
        points: analysis
            .breakpoints
            .iter()
            .map(|b| b.root.clone())
            .collect(),
        at: analysis
            .breakpoints
            .iter()
            .map(|b| success_range(mdp, &b.optimal, initial))
            .collect(),
        between: analysis
            .pieces
            .iter()
            .map(|p| success_range(mdp, p, initial))
            .collect(),
    }
    .compress()
}

impl<T: Clone + PartialEq> StepFn<T> {
    /// The constant function.
    pub fn constant(v: T) -> StepFn<T> {
        StepFn {
            points: Vec::new(),
            at: Vec::new(),
            between: vec![v],
        }
    }

    /// Drops the breakpoints where the value is the same before, at and after.
    pub fn compress(self) -> StepFn<T> {
        let mut out = StepFn {
            points: Vec::new(),
            at: Vec::new(),
            between: vec![self.between[0].clone()],
        };
        for (i, p) in self.points.into_iter().enumerate() {
            let before = out.between.last().expect("nonempty");
            let (at, after) = (&self.at[i], &self.between[i + 1]);
            if before == at && at == after {
                continue;
            }
            out.points.push(p);
            out.at.push(at.clone());
            out.between.push(after.clone());
        }
        out
    }

    /// The value at a rational gamma in `(0, 1)`.
    pub fn value_at(&self, x: &BigRational) -> &T {
        for (i, p) in self.points.iter().enumerate() {
            match p.cmp_rational(x) {
                Ordering::Greater => return &self.between[i],
                Ordering::Equal => return &self.at[i],
                Ordering::Less => {}
            }
        }
        self.between.last().expect("nonempty")
    }
}

impl<T> StepFn<T>
where
    T: Clone + PartialEq + Zero + Add<Output = T> + Sub<Output = T>,
{
    /// The pointwise sum, compressed.
    pub fn sum(parts: &[StepFn<T>]) -> StepFn<T> {
        let mut events: Vec<(&Root, usize, usize)> = Vec::new();
        for (f, part) in parts.iter().enumerate() {
            for (i, p) in part.points.iter().enumerate() {
                events.push((p, f, i));
            }
        }
        events.sort_by(|a, b| cmp_roots(a.0, b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        let mut total = parts
            .iter()
            .fold(T::zero(), |acc, p| acc + p.between[0].clone());
        let mut out = StepFn {
            points: Vec::new(),
            at: Vec::new(),
            between: vec![total.clone()],
        };
        let mut i = 0;
        while i < events.len() {
            let mut j = i + 1;
            while j < events.len() && cmp_roots(events[i].0, events[j].0) == Ordering::Equal {
                j += 1;
            }
            let mut at = total.clone();
            let mut after = total.clone();
            for &(_, f, k) in &events[i..j] {
                let part = &parts[f];
                at = at - part.between[k].clone() + part.at[k].clone();
                after = after - part.between[k].clone() + part.between[k + 1].clone();
            }
            // The smallest polynomial at hand for this number: the gcd over the group.
            let mut root = events[i].0.clone();
            for e in &events[i + 1..j] {
                if e.0.poly() != root.poly() {
                    root = root.shrink_to_gcd(e.0.poly());
                }
            }
            out.points.push(root);
            out.at.push(at);
            out.between.push(after.clone());
            total = after;
            i = j;
        }
        out.compress()
    }
}

impl Zero for SuccessRange {
    fn zero() -> Self {
        SuccessRange::default()
    }
    fn is_zero(&self) -> bool {
        self.min.is_zero() && self.max.is_zero()
    }
}
