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

use std::cmp::Ordering;

use num_rational::BigRational;
use num_traits::{One, Zero};
use rayon::prelude::*;
use serde::Serialize;

use self::d_off::Curve;
use self::directions::{Absorbing, Direction, DirectionSweep};
use super::param::{gamma_picture_with, GammaPicture, Success};
use super::prepare::{prepare_with, Prepared};
use super::{evaluate_infinite, Evaluation, Options, Report, Row};
use crate::envs::{EnvKind, EnvSpec};
use crate::error::{Error, Result};
use crate::rational::{exact_double, format, to_f64, Gamma};
use crate::rewards::{RewardFn, RewardPair};
use crate::solve::parametric::RootCache;
use crate::solve::step_fn::SuccessRange;
use crate::solve::Guarantee;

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

fn rewards_text(p: &BigRational, q: &BigRational, b: &BigRational) -> [String; 3] {
    [format(p), format(q), format(b)]
}

fn double(x: f64) -> Result<BigRational> {
    exact_double(x).ok_or_else(|| Error::Other(format!("reward {x} is not finite (a bug)")))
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
            row(opts, &preps[e], opts.envs[e], reward, &roots)
        })
        .collect();
    Ok(Report {
        opts: opts.clone(),
        rows: rows.into_iter().collect::<Result<Vec<Row>>>()?,
    })
}

/// The premises of the proof on every component of `prep`: `Ok` if all hold, else the first
/// broken one with its component.
pub fn check_premises(prep: &Prepared) -> std::result::Result<(), String> {
    for (ci, (d, c)) in prep.dets.iter().zip(&prep.mdp.components).enumerate() {
        let initial: Vec<u32> = c.initial.iter().map(|&(s, _)| s).collect();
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

struct Solved {
    pair: RewardPair<BigRational>,
    absorbing: BigRational,
    values_at: &'static str,
}

fn solved(p: BigRational, q: BigRational, abs: Absorbing, values_at: &'static str) -> Solved {
    let absorbing = abs.reward(&Direction {
        p: p.clone(),
        q: q.clone(),
    });
    Solved {
        pair: RewardPair {
            expert: p,
            other: q,
        },
        absorbing,
        values_at,
    }
}

/// What a row solves: the rewards for its values and witness, the exact direction of its
/// picture in gamma when there is one, and its exact success range where that differs from
/// the solved rewards'.
struct Plan {
    solved: Solved,
    picture: Option<Solved>,
    exact_success: Option<SuccessRange>,
}

/// One row of the equilibrium discriminator: what to solve ([`plan`]), the evaluation and the
/// picture in gamma checked against it ([`picture_checked`]), then the guarantee labels
/// ([`prove`]).
fn row(
    opts: &Options,
    prep: &Prepared,
    env: EnvKind,
    reward: RewardFn,
    roots: &RootCache,
) -> Result<Row> {
    let gamma = &opts.gamma;
    let x = opts.d_off.as_ref();
    let mut info = RowInfo {
        d_off: x.map(format),
        d_off_thresholds: x.is_none().then(Vec::new),
        solved_rewards: Default::default(),
        values_at: "exact",
        success_guarantee: "exact",
        thresholds_guarantee: "exact",
        premises: None,
    };
    let Plan {
        solved: sv,
        picture: picture_pair,
        exact_success,
    } = plan(opts, prep, reward, &mut info)?;
    info.values_at = sv.values_at;
    info.solved_rewards = rewards_text(&sv.pair.expert, &sv.pair.other, &sv.absorbing);
    let g = if sv.values_at == "f64" {
        Guarantee::Float
    } else {
        Guarantee::Exact
    };
    let mut eval = evaluate_infinite(prep, &sv.pair, &sv.absorbing, gamma, g, true)?;
    let picture = match &picture_pair {
        Some(pp) => {
            let check = exact_success.is_none().then_some(&eval);
            Some(picture_checked(prep, pp, gamma, roots, check, env, reward)?)
        }
        None => None,
    };
    // The success is exact for the true rewards unless the location of d_off failed, also
    // where the values are those of the doubles (a fixed direction, or d_off located).
    let mut tag = match (g, info.success_guarantee) {
        (_, "float") => Some("float"),
        (Guarantee::Float, _) => Some("exact"),
        _ => None,
    };
    if let Some(r) = exact_success {
        eval.success_min = r.min;
        eval.success_max = r.max;
    }
    if proven_row(reward) && prove(prep, env, reward, &eval, tag, &mut info)? {
        tag = Some("proof");
    }
    let thresholds_skipped = picture.is_none().then(|| {
        "the thresholds in gamma depend on d_off for this row: give --d-off X".to_string()
    });
    Ok(Row {
        env_name: None,
        env,
        reward,
        initial_states: prep.mdp.initial_states,
        states: prep.mdp.n_states(),
        eval,
        absorbing: reward.absorbing().then(|| sv.absorbing.clone()),
        picture,
        dac: None,
        guarantee_tag: tag,
        thresholds_skipped,
        equilibrium: Some(info),
    })
}

/// What `reward`'s row solves, by its [`shape`]; `info`'s guarantees and `d_off` thresholds
/// are set where the shape decides them.
fn plan(opts: &Options, prep: &Prepared, reward: RewardFn, info: &mut RowInfo) -> Result<Plan> {
    match shape(reward) {
        Shape::Frozen => {
            let pair = reward
                .oracle(&opts.scale)
                .map_err(|e| Error::Usage(e.to_string()))?;
            let s = solved(pair.expert, pair.other, Absorbing::Zero, "exact");
            let pic = solved(
                s.pair.expert.clone(),
                s.pair.other.clone(),
                Absorbing::Zero,
                "exact",
            );
            Ok(Plan {
                solved: s,
                picture: Some(pic),
                exact_success: None,
            })
        }
        Shape::Fixed(sign, abs) => plan_fixed(opts, reward, sign, abs),
        Shape::Moving(curve, abs) => plan_moving(opts, prep, reward, curve, abs, info),
    }
}

/// A row whose direction is `(0 : sign)` for every `d_off`: solved at `d_off`'s `q` when given.
fn plan_fixed(opts: &Options, reward: RewardFn, sign: i64, abs: Absorbing) -> Result<Plan> {
    let x = opts.d_off.as_ref();
    let dir = || {
        solved(
            BigRational::zero(),
            BigRational::from_integer(sign.into()),
            abs,
            "direction",
        )
    };
    let s = match (reward, x) {
        (RewardFn::BoundedNeutral, Some(x)) => {
            let two = BigRational::from_integer(2.into());
            solved(
                BigRational::zero(),
                x * &two - BigRational::one(),
                abs,
                "exact",
            )
        }
        (_, Some(x)) => {
            let qf = double(reward.from_probability(to_f64(x)))?;
            // The true q has the sign of the direction; a double that rounds to 0
            // (d_off within 2^-53 of 1/2) would not: keep the direction then.
            if qf.is_zero() || (qf > BigRational::zero()) != (sign > 0) {
                dir()
            } else {
                solved(BigRational::zero(), qf, abs, "f64")
            }
        }
        _ => dir(),
    };
    Ok(Plan {
        solved: s,
        picture: Some(dir()),
        exact_success: None,
    })
}

/// A row whose direction moves with `d_off` along `curve`: the direction sweep, then at
/// `d_off` (located among the sweep's breaks) or, without it, every critical value and the
/// worst interval's direction.
fn plan_moving(
    opts: &Options,
    prep: &Prepared,
    reward: RewardFn,
    curve: Curve,
    abs: Absorbing,
    info: &mut RowInfo,
) -> Result<Plan> {
    let (from, to) = segment(curve);
    let sw = directions::sweep(prep, &from, &to, abs, &opts.gamma)?;
    if let Some(x) = opts.d_off.as_ref() {
        let pf = double(reward.from_probability(0.5))?;
        let qf = double(reward.from_probability(to_f64(x)))?;
        let located = locate(curve, &sw, x);
        info.thresholds_guarantee = "f64";
        if located.is_none() {
            info.success_guarantee = "float";
        }
        return Ok(Plan {
            solved: solved(pf.clone(), qf.clone(), abs, "f64"),
            picture: Some(solved(pf, qf, abs, "f64")),
            exact_success: located,
        });
    }
    info.d_off_thresholds = Some(thresholds(curve, &sw));
    info.thresholds_guarantee = "none";
    // The values and witness at the worst interval's direction.
    let worst = sw
        .pieces
        .iter()
        .min_by(|a, b| a.success.min.cmp(&b.success.min))
        .expect("a sweep has a piece");
    let range = SuccessRange {
        min: sw
            .pieces
            .iter()
            .map(|p| p.success.min.clone())
            .min()
            .expect("a piece"),
        max: sw
            .pieces
            .iter()
            .map(|p| p.success.max.clone())
            .max()
            .expect("a piece"),
    };
    let d = &worst.direction;
    Ok(Plan {
        solved: solved(d.p.clone(), d.q.clone(), abs, "direction"),
        picture: None,
        exact_success: Some(range),
    })
}

/// The picture in gamma of `pp`'s rewards; with `check`, its success at the run's gamma must
/// be the evaluation's (two independent exact answers).
fn picture_checked(
    prep: &Prepared,
    pp: &Solved,
    gamma: &Gamma,
    roots: &RootCache,
    check: Option<&Evaluation>,
    env: EnvKind,
    reward: RewardFn,
) -> Result<GammaPicture> {
    let pic = gamma_picture_with(prep, &pp.pair, &pp.absorbing, roots)?;
    let at = pic.step.value_at(gamma);
    if let Some(eval) = check {
        if at.min != eval.success_min || at.max != eval.success_max {
            return Err(Error::Other(format!(
                "{} / {}: the parametric analysis and the certified solver disagree at gamma = {} (a bug)",
                env.gym_id(),
                reward.name(),
                format(gamma)
            )));
        }
    }
    Ok(pic)
}

/// A row of `proofs/claim6-equilibrium.md`: its premises checked on the task (recorded in
/// `info`); `true` when the verdict is labelled `proof`.
fn prove(
    prep: &Prepared,
    env: EnvKind,
    reward: RewardFn,
    eval: &Evaluation,
    tag: Option<&'static str>,
    info: &mut RowInfo,
) -> Result<bool> {
    let premises = check_premises(prep);
    let computed = tag.unwrap_or("exact");
    let l = label(reward, &premises, computed, eval.success_min.is_one())
        .map_err(|e| Error::Other(format!("{} / {}: {e}", env.gym_id(), reward.name())))?;
    info.premises = Some(premises.err().unwrap_or_else(|| "hold".into()));
    if l == "proof" {
        info.success_guarantee = "proof";
    }
    Ok(l == "proof")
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
