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

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;

use super::outcomes::{success_max, success_min};
use super::parametric::{cmp_roots, ParamAnalysis};
use super::poly::Root;
use super::{DetMdp, Next, TerminalKind};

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
    SuccessRange {
        min: sum_weights(initial, |s| lo[s as usize]),
        max: sum_weights(initial, |s| hi[s as usize]),
    }
}

/// The exact sum of the weights of the initial states `keep` selects: numerators are added
/// while the denominators agree (a component's initial probabilities mostly share one), with
/// one reduction per change of denominator instead of one per addition.
fn sum_weights(initial: &[(u32, BigRational)], keep: impl Fn(u32) -> bool) -> BigRational {
    let mut total = BigRational::zero();
    let mut run: Option<(BigInt, &BigInt)> = None;
    for (s, p) in initial {
        if !keep(*s) {
            continue;
        }
        match &mut run {
            Some((n, d)) if *d == p.denom() => *n += p.numer(),
            _ => {
                if let Some((n, d)) = run.take() {
                    total += BigRational::new(n, d.clone());
                }
                run = Some((p.numer().clone(), p.denom()));
            }
        }
    }
    if let Some((n, d)) = run {
        total += BigRational::new(n, d.clone());
    }
    total
}

/// The success range of a component as a function of gamma (compressed).
///
/// # Complexity
/// Per optimal set (in order: each piece and each breakpoint), O(|R|) to see whether it
/// agrees with the previous one on `R`, the states reachable from the initial states through
/// the previous set's optimal actions (then the range is the same: the same states are
/// reached through the same actions); otherwise O(|R'| * n_actions) for the new reachable
/// states `R'` (both success fixed points depend on nothing else), usually a few short paths.
/// Plus O(n_states) once.
pub fn success_step(
    mdp: &DetMdp,
    analysis: &ParamAnalysis,
    initial: &[(u32, BigRational)],
) -> StepFn<SuccessRange> {
    let mut local = vec![u32::MAX; mdp.n_states];
    let mut last: Option<(&[u8], Vec<u32>, SuccessRange)> = None;
    let mut at = Vec::with_capacity(analysis.breakpoints.len());
    let mut between = Vec::with_capacity(analysis.pieces.len());
    let sets = analysis.pieces.iter().enumerate().flat_map(|(i, piece)| {
        std::iter::once((true, piece.as_slice())).chain(
            analysis
                .breakpoints
                .get(i)
                .map(|b| (false, b.optimal.as_slice())),
        )
    });
    for (is_piece, optimal) in sets {
        let same = last.as_ref().is_some_and(|(prev, reached, _)| {
            reached
                .iter()
                .all(|&s| prev[s as usize] == optimal[s as usize])
        });
        if !same {
            let (r, reached) = initial_range(mdp, optimal, initial, &mut local);
            last = Some((optimal, reached, r));
        }
        let r = last.as_ref().expect("a range").2.clone();
        if is_piece {
            between.push(r);
        } else {
            at.push(r);
        }
    }
    StepFn {
        points: analysis
            .breakpoints
            .iter()
            .map(|b| b.root.clone())
            .collect(),
        at,
        between,
    }
    .compress()
}

/// [`success_range`] computed on the states reachable from `initial` through optimal actions
/// only, with the same two fixed points as [`success_max`] and [`success_min`], and those
/// states. `local` is all `u32::MAX` on entry and on return (scratch: the local index of each
/// state).
fn initial_range(
    mdp: &DetMdp,
    optimal: &[u8],
    initial: &[(u32, BigRational)],
    local: &mut [u32],
) -> (SuccessRange, Vec<u32>) {
    let mut states: Vec<u32> = Vec::new();
    // Optimal edges: (source, local target or u32::MAX for a terminal, into success).
    let mut edges: Vec<(u32, u32, bool)> = Vec::new();
    for (s, _) in initial {
        if local[*s as usize] == u32::MAX {
            local[*s as usize] = states.len() as u32;
            states.push(*s);
        }
    }
    let mut i = 0;
    while i < states.len() {
        let s = states[i] as usize;
        for a in 0..mdp.n_actions {
            if optimal[s] >> a & 1 == 0 {
                continue;
            }
            match mdp.next(s, a) {
                Next::Terminal(k) => edges.push((i as u32, u32::MAX, k == TerminalKind::Success)),
                Next::State(t) => {
                    if local[t as usize] == u32::MAX {
                        local[t as usize] = states.len() as u32;
                        states.push(t);
                    }
                    edges.push((i as u32, local[t as usize], false));
                }
            }
        }
        i += 1;
    }
    let m = states.len();
    // Reverse edges in CSR form.
    let mut offsets = vec![0u32; m + 1];
    for &(_, t, _) in &edges {
        if t != u32::MAX {
            offsets[t as usize + 1] += 1;
        }
    }
    for j in 0..m {
        offsets[j + 1] += offsets[j];
    }
    let mut fill = offsets.clone();
    let mut preds = vec![0u32; offsets[m] as usize];
    let mut remaining = vec![0u32; m];
    let mut reach = vec![false; m];
    for &(src, t, success) in &edges {
        if t != u32::MAX {
            preds[fill[t as usize] as usize] = src;
            fill[t as usize] += 1;
        }
        if success {
            reach[src as usize] = true;
        } else {
            remaining[src as usize] += 1;
        }
    }
    super::outcomes::close_backward(&offsets, &preds, &mut reach);
    let must = super::outcomes::close_forced(&offsets, &preds, &mut remaining);
    let r = SuccessRange {
        min: sum_weights(initial, |s| must[local[s as usize] as usize]),
        max: sum_weights(initial, |s| reach[local[s as usize] as usize]),
    };
    for &s in &states {
        local[s as usize] = u32::MAX;
    }
    (r, states)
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
