//! Scans of a row over a parameter: the discount factors where its verdict changes, and
//! DAC's success as a function of its absorbing reward. Both locate changes with the float
//! solver and certify every bracket exactly ([`thresholds::certified_changes`]).

use num_rational::BigRational;
use num_traits::{One, Zero};

use super::evaluate::{evaluate_infinite, evaluate_with, Witness};
use super::options::Options;
use super::prepare::{absorbing_reward, row_rewards, Prepared};
use crate::error::{Error, Result};
use crate::rational::{format, q, to_f64, Gamma};
use crate::rewards::RewardFn;
use crate::solve::{thresholds, Method};

/// One change of the verdict in gamma.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Threshold {
    /// Lower end of the certified interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Lower end, exactly.
    pub lo_exact: String,
    /// Upper end, exactly.
    pub hi_exact: String,
    /// Weighted success of the worst optimal policy at `lo`.
    pub success_below: f64,
    /// ... and at `hi`.
    pub success_above: f64,
    /// Weighted success of the best optimal policy at `lo`.
    pub success_max_below: f64,
    /// ... and at `hi`.
    pub success_max_above: f64,
}

/// Every gamma in (0, 1) where the row's (success_min, success_max) changes, each as a
/// certified interval of width at most 1e-6 (both ends solved exactly).
pub fn verdict_thresholds(
    prep: &Prepared,
    row: RewardFn,
    opts: &Options,
) -> Result<Vec<Threshold>> {
    let (pair, g) = row_rewards(row, opts)?;
    let absorbing = absorbing_reward(row, &pair, opts);
    let f = |gamma: &BigRational, method: Method| -> (BigRational, BigRational) {
        let eval = Gamma::new(gamma.clone())
            .map_err(|e| Error::Other(e.to_string()))
            .and_then(|gamma| evaluate_with(prep, &pair, &absorbing, &gamma, g, false, method));
        match eval {
            Ok(e) => (e.success_min, e.success_max),
            // A solver failure here is a bug; make it visible as an impossible value.
            Err(_) => (-BigRational::one(), -BigRational::one()),
        }
    };
    let cfg = thresholds::ThresholdConfig::default();
    let cps = thresholds::certified_changes(
        &cfg.points(),
        |g| f(g, Method::FloatPolicyIteration),
        |g| f(g, Method::ExactPolicyCertificate),
        &cfg.tol,
    );
    Ok(cps
        .into_iter()
        .map(|c| Threshold {
            lo: to_f64(&c.lo),
            hi: to_f64(&c.hi),
            lo_exact: format(&c.lo),
            hi_exact: format(&c.hi),
            success_below: to_f64(&c.success_below.0),
            success_above: to_f64(&c.success_above.0),
            success_max_below: to_f64(&c.success_below.1),
            success_max_above: to_f64(&c.success_above.1),
        })
        .collect())
}

/// A run of absorbing rewards over which every start succeeds: `from` and `to` are
/// certified success points (solved exactly); the true ends lie within 1e-6 outside them,
/// or at the scanned range's ends.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DacInterval {
    /// Lowest certified absorbing reward of the run.
    pub from: f64,
    /// Highest certified absorbing reward of the run.
    pub to: f64,
    /// `from`, exactly.
    pub from_exact: String,
    /// `to`, exactly.
    pub to_exact: String,
}

/// DAC's success as a function of its absorbing reward per step, at the run's gamma.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DacScan {
    /// The scanned range, in words.
    pub scanned: String,
    /// Runs of absorbing rewards where every optimal policy succeeds from every start.
    pub success_intervals: Vec<DacInterval>,
    /// The smallest absorbing reward (within 1e-6, from above) at which some start ends in
    /// failure under the canonical optimal policy.
    pub first_failure: Option<f64>,
}

/// [`absorbing_scan`] of the paper's `dac` row.
pub fn dac_scan(prep: &Prepared, opts: &Options) -> Result<(DacScan, Option<Witness>)> {
    absorbing_scan(prep, RewardFn::Dac, opts)
}

/// Scans the absorbing reward of a DAC row (`dac` or `dac-logit`) over `[-2R, 2R]` (grid
/// `R/8`, then exact bisection of every change to width 1e-6), and returns the success runs
/// and a failure witness if any.
pub fn absorbing_scan(
    prep: &Prepared,
    row: RewardFn,
    opts: &Options,
) -> Result<(DacScan, Option<Witness>)> {
    let (pair, g) = row_rewards(row, opts)?;
    let pts: Vec<BigRational> = (-16..=16).map(|k| &opts.scale * q(k, 8)).collect();
    let fm = |r: &BigRational, method: Method| match evaluate_with(
        prep,
        &pair,
        r,
        &opts.gamma,
        g,
        false,
        method,
    ) {
        Ok(e) => (e.success_min.is_one(), !e.mix.failure.is_zero()),
        Err(_) => (false, false),
    };
    let f = |r: &BigRational| fm(r, Method::ExactPolicyCertificate);
    let tol = q(1, 1_000_000);
    let changes =
        thresholds::certified_changes(&pts, |r| fm(r, Method::FloatPolicyIteration), f, &tol);
    // Walk the range: a success run starts at the range start or at a change's `hi`, and ends
    // at a change's `lo` or the range end.
    let mut ivs = Vec::new();
    let first = pts[0].clone();
    let last = pts[pts.len() - 1].clone();
    let mut state = f(&first);
    let mut run_from = state.0.then(|| first.clone());
    let mut first_failure = state.1.then(|| first.clone());
    for c in &changes {
        if state.0 && !c.success_above.0 {
            let from = run_from.take().unwrap_or_else(|| first.clone());
            ivs.push((from, c.lo.clone()));
        }
        if !state.0 && c.success_above.0 {
            run_from = Some(c.hi.clone());
        }
        if first_failure.is_none() && c.success_above.1 {
            first_failure = Some(c.hi.clone());
        }
        state = c.success_above;
    }
    if let Some(from) = run_from {
        ivs.push((from, last.clone()));
    }
    // Show the failure a quarter of R past its onset, where it is clear, not a near-tie.
    let witness = match &first_failure {
        Some(r) => {
            let r = (r + &opts.scale * q(1, 4)).min(last.clone());
            evaluate_infinite(prep, &pair, &r, &opts.gamma, g, true)?.witness
        }
        None => None,
    };
    let scan = DacScan {
        scanned: format!("[-2R, 2R] with R = {}", format(&opts.scale)),
        success_intervals: ivs
            .into_iter()
            .map(|(a, b)| DacInterval {
                from: to_f64(&a),
                to: to_f64(&b),
                from_exact: format(&a),
                to_exact: format(&b),
            })
            .collect(),
        first_failure: first_failure.as_ref().map(to_f64),
    };
    Ok((scan, witness))
}
