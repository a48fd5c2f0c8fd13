//! Discount factors where an optimal-policy verdict changes ("bias thresholds").
//!
//! Given any function `f(gamma)` (in practice: solve the real MDPs exactly at `gamma` and
//! return the weighted `(success_min, success_max)`), [`find_thresholds`] evaluates `f` on a
//! grid of rationals in `(0, 1)` and bisects every grid interval whose ends disagree, with
//! exact rational midpoints, until the interval is at most `tol` wide. Each returned interval
//! is certified in the sense that `f` was evaluated (exactly, if `f` is exact) at both ends
//! and the values differ, so a change point lies inside.
//!
//! **Limitation.** A grid interval whose ends agree is not searched, so two changes between
//! neighbouring grid points that cancel (e.g. success lost and regained) are missed. The
//! default grid mitigates this where changes are expected: 64 uniform points, 32 more around
//! the golden threshold `(sqrt 5 - 1)/2 ~ 0.618` of the positive reward, and the points
//! `1 - 2^-k` and `1 - 10^-k` crowding towards 1, where long loops start to pay.
//!
//! # Complexity
//! `(grid points + changes * log2(grid spacing / tol))` evaluations of `f`; grid evaluations
//! run in parallel (rayon).

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use rayon::prelude::*;

/// `(sqrt(5) - 1) / 2`, the paper's threshold for the positive reward: the loop "expert for
/// `p - 1` steps, then alternate non-expert / expert" beats the expert iff
/// `gamma^2 + gamma - 1 >= 0`, i.e. `gamma >= golden_threshold()`.
pub fn golden_threshold() -> f64 {
    (5f64.sqrt() - 1.0) / 2.0
}

/// The exact form of the paper's condition: `gamma^2 + gamma - 1 >= 0`.
pub fn beats_golden(gamma: &BigRational) -> bool {
    gamma * gamma + gamma - BigRational::one() >= BigRational::zero()
}

/// Settings of [`find_thresholds`].
#[derive(Clone, Debug)]
pub struct ThresholdConfig {
    /// Uniform grid points `k / (grid + 1)`, `k = 1..=grid`.
    pub grid: usize,
    /// Extra points around the golden threshold (within ±0.05).
    pub golden_points: usize,
    /// Points `1 - 2^-k` and `1 - 10^-k` for `k = 1..=near_one` (capped so they stay above
    /// `tol` from 1).
    pub near_one: usize,
    /// Stop bisecting when `hi - lo <= tol`.
    pub tol: BigRational,
}

impl Default for ThresholdConfig {
    fn default() -> Self {
        ThresholdConfig {
            grid: 64,
            golden_points: 32,
            near_one: 12,
            tol: crate::rational::q(1, 1_000_000),
        }
    }
}

/// An interval `(lo, hi)` of discount factors containing a change of `f`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChangePoint<T> {
    /// Lower end (`f(lo) == success_below`).
    pub lo: BigRational,
    /// Upper end (`f(hi) == success_above`), `hi - lo <= tol`.
    pub hi: BigRational,
    /// `f(lo)`.
    pub success_below: T,
    /// `f(hi)`.
    pub success_above: T,
}

impl ThresholdConfig {
    /// The sorted, deduplicated grid in `(0, 1)`.
    pub fn points(&self) -> Vec<BigRational> {
        let q = crate::rational::q;
        let mut pts: Vec<BigRational> = (1..=self.grid as i64)
            .map(|k| q(k, self.grid as i64 + 1))
            .collect();
        // 0.568 .. 0.668 in steps, on a denominator of 1000 * points to stay small.
        let m = self.golden_points as i64;
        for k in 0..m {
            pts.push(q(568 * m + 100 * k, 1000 * m));
        }
        let one = BigRational::one();
        for k in 1..=self.near_one as u32 {
            for base in [2u32, 10] {
                let p = &one - BigRational::new(1.into(), BigInt::from(base).pow(k));
                if &one - &p > self.tol {
                    pts.push(p);
                }
            }
        }
        pts.retain(|p| p > &BigRational::zero() && p < &one);
        pts.sort();
        pts.dedup();
        pts
    }
}

/// Every change of `f` over the grid of `cfg`, each narrowed to width `<= cfg.tol`.
///
/// # Returns
/// The change intervals in increasing order of `gamma`.
///
/// # Complexity
/// See the module docs.
pub fn find_thresholds<T, F>(f: F, cfg: &ThresholdConfig) -> Vec<ChangePoint<T>>
where
    T: PartialEq + Clone + Send + Sync,
    F: Fn(&BigRational) -> T + Sync,
{
    find_changes(&cfg.points(), f, &cfg.tol)
}

/// Every change of `f` between consecutive `points` (sorted ascending), narrowed by exact
/// bisection to width `<= tol`.
///
/// The same search as [`find_thresholds`] on any parameter, e.g. DAC's absorbing reward per
/// step (an unbounded range: pass a grid such as `-8..=8` in steps of 1/16).
///
/// # Complexity
/// `points.len() + changes * log2(spacing / tol)` evaluations of `f`.
pub fn find_changes<T, F>(points: &[BigRational], f: F, tol: &BigRational) -> Vec<ChangePoint<T>>
where
    T: PartialEq + Clone + Send + Sync,
    F: Fn(&BigRational) -> T + Sync,
{
    let pts = points;
    let vals: Vec<T> = pts.par_iter().map(&f).collect();
    let spans: Vec<usize> = (1..pts.len()).filter(|&i| vals[i - 1] != vals[i]).collect();
    let found: Vec<Vec<ChangePoint<T>>> = spans
        .par_iter()
        .map(|&i| {
            let mut out = Vec::new();
            bisect(
                &f,
                tol,
                (pts[i - 1].clone(), vals[i - 1].clone()),
                (pts[i].clone(), vals[i].clone()),
                &mut out,
            );
            out
        })
        .collect();
    found.into_iter().flatten().collect()
}

/// Every change of `f_exact` over `points`, located by the fast `f_float`: the grid is evaluated
/// with `f_float`, and
/// each neighbouring pair where it changes is re-solved exactly at both ends and bisected
/// exactly to width `tol`, so every reported interval is certified. A change the float grid
/// does not see (a near-tie the float solver breaks the wrong way at both neighbours) is missed,
/// the same limitation as two changes between neighbouring grid points.
pub fn certified_changes<T, F, G>(
    points: &[BigRational],
    f_float: F,
    f_exact: G,
    tol: &BigRational,
) -> Vec<ChangePoint<T>>
where
    T: PartialEq + Clone + Send + Sync,
    F: Fn(&BigRational) -> T + Sync,
    G: Fn(&BigRational) -> T + Sync,
{
    let vals: Vec<T> = points.par_iter().map(&f_float).collect();
    let spans: Vec<usize> = (1..points.len())
        .filter(|&i| vals[i - 1] != vals[i])
        .collect();
    spans
        .par_iter()
        .map(|&i| find_changes(&points[i - 1..=i], &f_exact, tol))
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect()
}

/// Narrows `(lo, hi)` with `f(lo) != f(hi)`; if the midpoint differs from both ends, both
/// halves hold a change and both are searched.
fn bisect<T, F>(
    f: &F,
    tol: &BigRational,
    lo: (BigRational, T),
    hi: (BigRational, T),
    out: &mut Vec<ChangePoint<T>>,
) where
    T: PartialEq + Clone,
    F: Fn(&BigRational) -> T,
{
    if &hi.0 - &lo.0 <= *tol {
        out.push(ChangePoint {
            lo: lo.0,
            hi: hi.0,
            success_below: lo.1,
            success_above: hi.1,
        });
        return;
    }
    let mid = (&lo.0 + &hi.0) / BigRational::from_integer(2.into());
    let fm = f(&mid);
    let left = fm != lo.1;
    let right = fm != hi.1;
    if left {
        bisect(f, tol, lo, (mid.clone(), fm.clone()), out);
    }
    if right {
        bisect(f, tol, (mid, fm), hi, out);
    }
}
