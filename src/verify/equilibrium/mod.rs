//! `verify --discriminator equilibrium [--d-off X]`: GAIL's nominal equilibrium
//! discriminator, `D = 1/2` on the expert's occupancy support (and on DAC's absorbing state),
//! `d_off` in (0, 1/2) on every other pair (`docs/equilibrium.md`).
//!
//! Every row `f(D)` is then two-valued, `p = f(1/2)` on the support and `q = f(d_off)` off
//! it, and its optimal set depends only on the direction of `(p, q)`:
//! - the constant rows keep `D` frozen at 1/2 and are the oracle's;
//! - neutral, bounded-neutral and DAC-logit have `p = 0 > q`, FAIRL `p = 0 < q`: one
//!   direction for every `d_off`, so one exact answer (and, where the premises of
//!   `proofs/claim6-equilibrium.md` hold, a proof);
//! - `log D`, `-log(1-D)` and DAC move along a segment of directions as `d_off` goes over
//!   (0, 1/2): [`directions::sweep`] finds every critical direction exactly at the run's
//!   gamma, and [`d_off::Curve`] maps each back to its `d_off` (closed form and a rigorous
//!   enclosure).
//!
//! With `--d-off X` the log rows' rewards are irrational: they are solved at their f64 values
//! (as `--eps` does), and the success is then certified for the true rewards by locating `X`
//! among the critical `d_off` exactly (the success is constant between them).
//!
//! # Complexity
//! Per task, one sweep per moving row (see [`directions`]) and one certified solve plus one
//! parametric analysis in gamma per row; rows and components in parallel.

pub mod d_off;
pub mod directions;
pub mod premises;
pub mod row;

use std::cmp::Ordering;

use num_rational::BigRational;
use rayon::prelude::*;
use serde::Serialize;

use self::d_off::Curve;
use self::directions::{Absorbing, Direction, DirectionSweep};
use super::param::Success;
use super::prepare::{prepare_with, Prepared};
use super::{Options, Report, Row, Solvable};
use crate::envs::EnvSpec;
use crate::error::Result;
use crate::rewards::RewardFn;
use crate::solve::parametric::RootCache;
use crate::solve::step_fn::SuccessRange;

/// How a reward row's equilibrium reward depends on `d_off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// `D` frozen at 1/2 (the constant rows): the oracle's rewards.
    Frozen,
    /// `p = f(1/2) = 0`: the direction `(0 : sign q)` for every `d_off`.
    Fixed(i64, Absorbing),
    /// The direction moves from `from` (`d_off -> 0` or `1/2`) to `to` as `k = q / p` follows
    /// the curve.
    Moving(Curve, Absorbing),
}

/// The equilibrium shape of a row.
pub fn shape(r: RewardFn) -> Shape {
    match r {
        RewardFn::ConstPositive | RewardFn::ConstNegative => Shape::Frozen,
        RewardFn::Neutral | RewardFn::BoundedNeutral => Shape::Fixed(-1, Absorbing::Zero),
        RewardFn::DacLogit => Shape::Fixed(-1, Absorbing::LikeSupport),
        RewardFn::Fairl => Shape::Fixed(1, Absorbing::Zero),
        RewardFn::Positive => Shape::Moving(Curve::LogOneMinusD, Absorbing::Zero),
        RewardFn::Dac => Shape::Moving(Curve::LogOneMinusD, Absorbing::LikeSupport),
        RewardFn::Negative => Shape::Moving(Curve::LogD, Absorbing::Zero),
    }
}

/// The segment of directions a moving row covers, from `s = 0` to `s = 1`.
pub fn segment(c: Curve) -> (Direction, Direction) {
    match c {
        // p = log 2, q = -log(1 - d) in (0, log 2): from (1 : 0) at d -> 0 to (1 : 1) at 1/2.
        Curve::LogOneMinusD => (Direction::new(1, 0), Direction::new(1, 1)),
        // p = -log 2, q = log d < p: from (-1 : -1) at d = 1/2 to (0 : -1) as d -> 0.
        Curve::LogD => (Direction::new(-1, -1), Direction::new(0, -1)),
    }
}

/// Rows whose success for every gamma and every `d_off` is proven (`proofs/claim6`).
pub fn proven_row(r: RewardFn) -> bool {
    matches!(
        r,
        RewardFn::Neutral | RewardFn::BoundedNeutral | RewardFn::DacLogit | RewardFn::Dac
    )
}

/// One critical `d_off` of a row (JSON `d_off_thresholds[]`).
#[derive(Clone, Debug, Serialize)]
pub struct DOffThreshold {
    /// The value, 12 decimals.
    pub decimal: String,
    /// A rigorous lower bound (a decimal, exactly).
    pub lo: String,
    /// A rigorous upper bound.
    pub hi: String,
    /// The value in closed form (`2^(-k)` or `1 - 2^(-k)`, `k` exact).
    pub closed_form: String,
    /// Success for `d_off` just below.
    pub success_below: Success,
    /// Success for `d_off` just above.
    pub success_above: Success,
    /// Success at exactly this `d_off`.
    pub success_at: Success,
    /// The critical direction `p:q` in coprime integers.
    pub direction: String,
}

/// What the equilibrium analysis adds to a row (JSON `equilibrium`).
#[derive(Clone, Debug, Serialize)]
pub struct RowInfo {
    /// `--d-off`, exactly (null: every value).
    pub d_off: Option<String>,
    /// Every `d_off` in (0, 1/2) where the success changes (without `--d-off`).
    #[serde(skip)]
    pub d_off_thresholds: Option<Vec<DOffThreshold>>,
    /// The support reward `p`, the other pairs' `q` and the absorbing reward the values,
    /// witness and thresholds in gamma were computed at, exactly.
    pub solved_rewards: [String; 3],
    /// `exact` (the true rewards), `f64` (their doubles) or `direction` (a positive multiple
    /// of the true rewards, or, for a row whose direction moves, the direction of the worst
    /// interval of `d_off`).
    pub values_at: &'static str,
    /// The success range: `proof`, `exact` (certified for the true, irrational rewards) or
    /// `float` (exact for the doubles only).
    pub success_guarantee: &'static str,
    /// The thresholds in gamma: `exact`, `f64` (for the doubles), or `none` (they depend on
    /// `d_off`: give `--d-off`).
    pub thresholds_guarantee: &'static str,
    /// For the proven rows: `hold`, or the premise a component breaks.
    pub premises: Option<String>,
}

/// Runs the equilibrium analysis of `opts` (its discriminator is
/// [`super::Discriminator::Equilibrium`]).
///
/// # Errors
/// Only for a malformed MDP or a broken invariant (a bug).
pub fn run(opts: &Options, progress: impl Fn(&str) + Sync) -> Result<Report> {
    let preps: Vec<Prepared> = opts
        .envs
        .par_iter()
        .map(|&env| {
            progress(&format!("{}: enumerating", env.gym_id()));
            prepare_with(
                EnvSpec::new(env, opts.variant),
                opts.expert,
                opts.discriminator,
            )
        })
        .collect();
    let jobs: Vec<(usize, RewardFn)> = (0..opts.envs.len())
        .flat_map(|e| opts.rewards.iter().map(move |&r| (e, r)))
        .collect();
    let roots = RootCache::new();
    let rows: Vec<Result<Row>> = jobs
        .par_iter()
        .map(|&(e, reward)| {
            progress(&format!("{}: {}", opts.envs[e].gym_id(), reward.name()));
            let target = row::Det {
                prep: &preps[e],
                roots: &roots,
                env: opts.envs[e],
                env_name: None,
                initial_states: preps[e].mdp.initial_states,
                n_states: preps[e].mdp.n_states(),
            };
            row::row(opts, &target, reward)
        })
        .collect();
    Ok(Report {
        opts: opts.clone(),
        rows: rows.into_iter().collect::<Result<Vec<Row>>>()?,
    })
}

/// The premises of the proof on every component of `prep`: `Ok` if all hold, else the first
/// broken one with its component.
pub fn check_premises<P: Solvable + ?Sized>(prep: &P) -> std::result::Result<(), String> {
    for (ci, d) in prep.dets().iter().enumerate() {
        let initial: Vec<u32> = prep.initial(ci).iter().map(|&(s, _)| s).collect();
        premises::check(d, &initial).map_err(|b| format!("component {ci}: {b}"))?;
    }
    Ok(())
}

/// The guarantee a row's verdict is labelled with: `proof` for a row of
/// `proofs/claim6-equilibrium.md` whose premises hold on the task, else the `computed` one.
///
/// # Errors
/// The premises hold but the computed success is not 1 (the proof or the solver is wrong: a
/// bug).
pub fn label(
    reward: RewardFn,
    premises: &std::result::Result<(), String>,
    computed: &'static str,
    computed_success_is_one: bool,
) -> std::result::Result<&'static str, String> {
    if !proven_row(reward) || premises.is_err() {
        return Ok(computed);
    }
    if !computed_success_is_one {
        return Err(
            "the premises of proofs/claim6-equilibrium.md hold but the solver finds a success below 1 (a bug)"
                .into(),
        );
    }
    Ok("proof")
}

/// `k = q / p` of a direction.
fn ratio(d: &Direction) -> BigRational {
    &d.q / &d.p
}

/// The exact success at `d_off = x`: its place among the sweep's breaks, certified; `None` if
/// an 80-bit enclosure cannot separate `x` from a critical value.
pub fn locate(curve: Curve, sw: &DirectionSweep, x: &BigRational) -> Option<SuccessRange> {
    // Position on the segment: count the breaks before x in segment order.
    let mut before = 0;
    for b in &sw.breaks {
        let c = curve.compare(x, &ratio(&b.direction))?;
        // Segment order is d order when d grows with s.
        let c = if curve.increasing() { c } else { c.reverse() };
        match c {
            Ordering::Greater => before += 1,
            Ordering::Equal => return Some(b.at.clone()),
            Ordering::Less => break,
        }
    }
    Some(sw.pieces[before].success.clone())
}

/// The sweep's breaks as critical `d_off`, in increasing `d_off`.
pub fn thresholds(curve: Curve, sw: &DirectionSweep) -> Vec<DOffThreshold> {
    let mut out: Vec<DOffThreshold> = sw
        .breaks
        .iter()
        .map(|b| {
            let k = ratio(&b.direction);
            let (lo, hi) = curve.enclosure(&k);
            let (below, above) = if curve.increasing() {
                (&b.before, &b.after)
            } else {
                (&b.after, &b.before)
            };
            DOffThreshold {
                decimal: format!("{:.12}", curve.approx(&k)),
                lo: d_off::decimal_text(&lo),
                hi: d_off::decimal_text(&hi),
                closed_form: curve.closed_form(&k),
                success_below: Success::of(below),
                success_above: Success::of(above),
                success_at: Success::of(&b.at),
                direction: b.direction.text(),
            }
        })
        .collect();
    if !curve.increasing() {
        out.reverse();
    }
    out
}
