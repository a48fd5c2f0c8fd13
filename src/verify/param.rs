//! A row's whole picture over a parameter, exactly and completely: every discount factor in
//! (0, 1) where its success changes ([`solve::parametric`], summed over components by
//! [`solve::step_fn`]), the Blackwell verdict above the last one, and DAC's success as a
//! function of its absorbing reward ([`solve::absorbing_window`]).
//!
//! Nothing here samples: each component's optimal policy set is known on all of (0, 1) (or all
//! real absorbing rewards), so a change between two sample points cannot be missed.
//!
//! # Complexity
//! One parametric analysis per component (see [`solve::parametric`]), components in parallel
//! with their root structures shared; the sum is one merge of the breakpoints.

use num_rational::BigRational;
use num_traits::{One, Zero};
use serde::Serialize;

use super::solvable::Solvable;
use crate::error::{Error, Result};
use crate::rational::{format, to_f64, Gamma};
use crate::rewards::RewardPair;
use crate::solve::absorbing_window::{full_success_windows, AffineSweeper, Window};
use crate::solve::parametric::ParamAnalysis;
use crate::solve::parametric::{GammaSweeper, RootCache};
use crate::solve::poly::{Poly, Root};
use crate::solve::step_fn::{success_step, StepFn, SuccessRange};

/// Digits of a threshold's decimal.
const DIGITS: u32 = 12;

/// A success range, as f64 and exactly.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Success {
    /// Weighted success of the worst optimal policy.
    pub min: f64,
    /// Weighted success of the best optimal policy.
    pub max: f64,
    /// `min`, exactly.
    pub min_exact: String,
    /// `max`, exactly.
    pub max_exact: String,
}

impl Success {
    /// The range as f64 and exactly.
    pub fn of(r: &SuccessRange) -> Success {
        Success {
            min: to_f64(&r.min),
            max: to_f64(&r.max),
            min_exact: format(&r.min),
            max_exact: format(&r.max),
        }
    }
}

/// One discount factor where the row's success range changes: an algebraic number given by an
/// integer polynomial and an isolating interval holding no other root of it.
#[derive(Clone, Debug, Serialize)]
pub struct Threshold {
    /// Integer coefficients, lowest degree first, of a polynomial with this root.
    pub polynomial: Vec<String>,
    /// `[lo, hi]`, exact rationals: the polynomial's only root in it is the threshold.
    pub interval: [String; 2],
    /// The threshold correctly rounded to 12 decimals.
    pub decimal: String,
    /// The same as f64.
    pub value: f64,
    /// Success on the open interval just below it.
    pub success_below: Success,
    /// Success at exactly this discount factor.
    pub success_at: Success,
    /// Success on the open interval just above it.
    pub success_above: Success,
    /// Whether this is the root (sqrt 5 - 1) / 2 of the paper's gamma^2 + gamma - 1 (exactly).
    pub is_paper_threshold: bool,
}

/// The success range of the policies optimal for every gamma close enough to 1.
#[derive(Clone, Debug, Serialize)]
pub struct Blackwell {
    /// Worst optimal policy.
    pub success_min: f64,
    /// Best optimal policy.
    pub success_max: f64,
    /// `success_min`, exactly.
    pub success_min_exact: String,
    /// `success_max`, exactly.
    pub success_max_exact: String,
    /// The last threshold's decimal: the range holds for every gamma above it (`None`: for
    /// every gamma in (0, 1)).
    pub above: Option<String>,
}

/// A row's success as a function of gamma on (0, 1).
#[derive(Clone, Debug)]
pub struct GammaPicture {
    /// Every change, in increasing order.
    pub thresholds: Vec<Threshold>,
    /// The verdict as gamma -> 1.
    pub blackwell: Blackwell,
    /// The function itself.
    pub step: StepFn<SuccessRange>,
}

/// The paper's threshold (sqrt 5 - 1) / 2, as a root of gamma^2 + gamma - 1.
pub fn paper_root() -> Root {
    let p = Poly::from_i64(&[-1, 1, 1]);
    let mut r = p.roots_unit();
    assert_eq!(r.len(), 1, "gamma^2 + gamma - 1 has one root in (0, 1)");
    r.remove(0)
}

fn sum_steps(parts: Vec<Result<StepFn<SuccessRange>>>) -> Result<StepFn<SuccessRange>> {
    let parts = parts.into_iter().collect::<Result<Vec<_>>>()?;
    Ok(StepFn::sum(&parts))
}

/// Every gamma in (0, 1) where the row's weighted success range changes, exactly.
///
/// # Errors
/// Only for a malformed MDP (a bug).
pub fn gamma_picture<P: Solvable + ?Sized>(
    prep: &P,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
) -> Result<GammaPicture> {
    gamma_picture_with(prep, pair, absorbing, &RootCache::new())
}

/// [`gamma_picture`] with the advantage polynomials' root structures shared through `roots`
/// (many rows of a run meet the same polynomials; sharing never changes a result).
///
/// # Errors
/// Only for a malformed MDP (a bug).
pub fn gamma_picture_with<P: Solvable + ?Sized>(
    prep: &P,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    roots: &RootCache,
) -> Result<GammaPicture> {
    let values = vec![pair.other.clone(), pair.expert.clone()];
    // One sweeper for every component: their value classes and advantage polynomials are
    // the rewards' alone, so each is computed once per task rather than once per component.
    let mut sweeper = GammaSweeper::new(&values, absorbing, roots);
    let parts: Vec<Result<StepFn<SuccessRange>>> = prep
        .dets()
        .iter()
        .enumerate()
        .map(|(c, d)| {
            let mut d = d.clone();
            d.reward_values = values.clone();
            let an = sweeper
                .analyse(&d)
                .map_err(|e| Error::Other(format!("parametric solver: {e}")))?;
            Ok(success_step(&d, &an, prep.initial(c)))
        })
        .collect();
    Ok(picture_of(sum_steps(parts)?))
}

/// The thresholds and the Blackwell verdict of a success step function over (0, 1) (the
/// oracle rows' [`gamma_picture_with`], a table's [`crate::pairsolve::per_pair_gamma`]).
pub fn picture_of(step: StepFn<SuccessRange>) -> GammaPicture {
    let mut paper = paper_root();
    let thresholds = step
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut r = p.clone();
            let decimal = r.decimal(DIGITS);
            let mut other = r.clone();
            Threshold {
                polynomial: r.poly().coeff_strings(),
                interval: [format(r.lo()), format(r.hi())],
                decimal,
                value: r.to_f64(),
                success_below: Success::of(&step.between[i]),
                success_at: Success::of(&step.at[i]),
                success_above: Success::of(&step.between[i + 1]),
                is_paper_threshold: other.cmp(&mut paper) == std::cmp::Ordering::Equal,
            }
        })
        .collect::<Vec<_>>();
    let last = step
        .between
        .last()
        .expect("a step function has a last piece");
    let blackwell = Blackwell {
        success_min: to_f64(&last.min),
        success_max: to_f64(&last.max),
        success_min_exact: format(&last.min),
        success_max_exact: format(&last.max),
        above: thresholds.last().map(|t| t.decimal.clone()),
    };
    GammaPicture {
        thresholds,
        blackwell,
        step,
    }
}

/// One maximal interval of absorbing rewards over which every optimal policy succeeds from
/// every start; ends are exact rationals (`None`: infinite).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DacWindow {
    /// Lower end, exactly (JSON `lo_exact`).
    #[serde(rename = "lo_exact")]
    pub lo: Option<String>,
    /// Whether `lo` belongs to the window.
    pub lo_closed: bool,
    /// Upper end, exactly (JSON `hi_exact`).
    #[serde(rename = "hi_exact")]
    pub hi: Option<String>,
    /// Whether `hi` belongs to the window.
    pub hi_closed: bool,
    /// `lo` as f64.
    pub lo_f64: Option<f64>,
    /// `hi` as f64.
    pub hi_f64: Option<f64>,
}

impl DacWindow {
    fn of(w: &Window) -> DacWindow {
        DacWindow {
            lo: w.lo.as_ref().map(format),
            lo_closed: w.lo_closed,
            hi: w.hi.as_ref().map(format),
            hi_closed: w.hi_closed,
            lo_f64: w.lo.as_ref().map(to_f64),
            hi_f64: w.hi.as_ref().map(to_f64),
        }
    }

    /// `[a, b]`, `(a, b)`, `(-inf, b]` ..., exactly or with `digits` decimals.
    pub fn text(&self, digits: Option<usize>) -> String {
        let end = |e: &Option<String>, f: Option<f64>, inf: &str| match (e, digits) {
            (None, _) => inf.to_string(),
            (Some(s), None) => s.clone(),
            (Some(_), Some(d)) => format!("{:.d$}", f.unwrap_or(f64::NAN)),
        };
        format!(
            "{}{}, {}{}",
            if self.lo_closed { "[" } else { "(" },
            end(&self.lo, self.lo_f64, "-inf"),
            end(&self.hi, self.hi_f64, "inf"),
            if self.hi_closed { "]" } else { ")" }
        )
    }
}

/// DAC's success as a function of its absorbing reward per step, at the run's gamma, exactly.
#[derive(Clone, Debug, Serialize)]
pub struct DacScan {
    /// What was analysed, in words.
    pub scanned: String,
    /// Maximal windows of absorbing rewards where every start succeeds.
    pub success_windows: Vec<DacWindow>,
    /// `exact`: the ends are breakpoints of the optimal set, not bracketed estimates.
    pub guarantee: &'static str,
    /// The windows as solver types (for the claims).
    #[serde(skip)]
    pub windows: Vec<Window>,
}

/// DAC's exact full-success windows over every real absorbing reward at `gamma`.
///
/// # Errors
/// Only for a malformed MDP (a bug).
pub fn dac_windows<P: Solvable + ?Sized>(
    prep: &P,
    pair: &RewardPair<BigRational>,
    gamma: &Gamma,
) -> Result<DacScan> {
    let values = vec![pair.other.clone(), pair.expert.clone()];
    // One sweeper for every component: the exact values and advantages are the rewards'.
    let mut sweeper = AffineSweeper::absorbing(gamma, &values);
    let parts: Vec<Result<StepFn<SuccessRange>>> = prep
        .dets()
        .iter()
        .enumerate()
        .map(|(c, d)| {
            let mut d = d.clone();
            d.reward_values = values.clone();
            let an: ParamAnalysis = sweeper
                .analyse(&d)
                .map_err(|e| Error::Other(format!("absorbing-reward solver: {e}")))?;
            Ok(success_step(&d, &an, prep.initial(c)))
        })
        .collect();
    let step = sum_steps(parts)?;
    let total: BigRational = (0..prep.dets().len())
        .flat_map(|c| prep.initial(c).iter().map(|(_, p)| p.clone()))
        .fold(BigRational::zero(), |a, b| a + b);
    debug_assert!(total.is_one());
    let windows = full_success_windows(&step, &total);
    Ok(DacScan {
        scanned: "every real absorbing reward per step".into(),
        success_windows: windows.iter().map(DacWindow::of).collect(),
        guarantee: "exact",
        windows,
    })
}
