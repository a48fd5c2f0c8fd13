//! One row of the equilibrium discriminator on any MDP that can answer its questions (a
//! [`Target`]): the five tasks and a user's deterministic file through [`Det`] (any
//! [`Solvable`]), a user's stochastic file through its own implementation
//! (`mdpfile::stoch_equilibrium`). What a row solves (its plan, by the row's [`shape`]) and
//! how its guarantees are labelled is this one code for all of them.
//!
//! # Complexity
//! Per row: at most one direction sweep, one exact evaluation and one analysis in gamma of
//! the target (their costs are the target's).

use num_rational::BigRational;
use num_traits::{One, Zero};

use super::d_off::Curve;
use super::directions::{self, Absorbing, Direction, DirectionSweep};
use super::{
    check_premises, label, locate, proven_row, segment, shape, thresholds, RowInfo, Shape,
};
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::rational::{exact_double, format, to_f64, Gamma};
use crate::rewards::{RewardFn, RewardPair};
use crate::solve::parametric::RootCache;
use crate::solve::step_fn::SuccessRange;
use crate::solve::Guarantee;
use crate::verify::param::{gamma_picture_with, GammaPicture};
use crate::verify::{evaluate_infinite, Evaluation, Options, Row, Solvable};

/// What the equilibrium rows ask of an MDP.
pub trait Target: Sync {
    /// The MDP in error messages (a task's gymnasium id, a file's name).
    fn name(&self) -> String;
    /// The rows' `env` (a file's rows carry [`Target::env_name`] instead).
    fn env(&self) -> EnvKind;
    /// A file's name for the rows' `env` column (`None` for a task).
    fn env_name(&self) -> Option<&'static str>;
    /// The rows' `initial_states`.
    fn initial_states(&self) -> usize;
    /// The rows' `states`.
    fn n_states(&self) -> usize;
    /// Every critical direction between `from` and `to` at `gamma`
    /// ([`directions::sweep`]).
    ///
    /// # Errors
    /// A solver failure or a broken invariant (a bug).
    fn sweep(
        &self,
        from: &Direction,
        to: &Direction,
        abs: Absorbing,
        gamma: &Gamma,
    ) -> Result<DirectionSweep>;
    /// The row's evaluation (values, success, witness) at the rewards `pair` on the support
    /// (reward index 1) and off it, with `absorbing` per step after a terminal.
    ///
    /// # Errors
    /// A solver failure.
    fn evaluate(
        &self,
        pair: &RewardPair<BigRational>,
        absorbing: &BigRational,
        gamma: &Gamma,
        guarantee: Guarantee,
    ) -> Result<Evaluation>;
    /// The row's picture in gamma at these rewards: `Ok(Err(why))` when it is not computed
    /// (the row's `thresholds_skipped`).
    ///
    /// # Errors
    /// A solver failure or a broken invariant (a bug).
    fn picture(
        &self,
        pair: &RewardPair<BigRational>,
        absorbing: &BigRational,
    ) -> Result<std::result::Result<GammaPicture, String>>;
    /// The premises of `proofs/claim6-equilibrium.md`: `Ok` if all hold, else the first broken
    /// one.
    fn premises(&self) -> std::result::Result<(), String>;
}

/// A deterministic MDP made of [`Solvable`] components (a task's [`super::super::Prepared`],
/// a deterministic file) as a [`Target`].
pub struct Det<'a, P: Solvable + ?Sized> {
    /// The components.
    pub prep: &'a P,
    /// Shared by the rows' analyses in gamma.
    pub roots: &'a RootCache,
    /// The rows' `env`.
    pub env: EnvKind,
    /// A file's name (`None`: the task's gymnasium id names it).
    pub env_name: Option<&'static str>,
    /// The rows' `initial_states`.
    pub initial_states: usize,
    /// The rows' `states`.
    pub n_states: usize,
}

impl<P: Solvable + ?Sized> Target for Det<'_, P> {
    fn name(&self) -> String {
        self.env_name
            .map_or_else(|| self.env.gym_id().to_string(), str::to_string)
    }
    fn env(&self) -> EnvKind {
        self.env
    }
    fn env_name(&self) -> Option<&'static str> {
        self.env_name
    }
    fn initial_states(&self) -> usize {
        self.initial_states
    }
    fn n_states(&self) -> usize {
        self.n_states
    }
    fn sweep(
        &self,
        from: &Direction,
        to: &Direction,
        abs: Absorbing,
        gamma: &Gamma,
    ) -> Result<DirectionSweep> {
        directions::sweep(self.prep, from, to, abs, gamma)
    }
    fn evaluate(
        &self,
        pair: &RewardPair<BigRational>,
        absorbing: &BigRational,
        gamma: &Gamma,
        guarantee: Guarantee,
    ) -> Result<Evaluation> {
        evaluate_infinite(self.prep, pair, absorbing, gamma, guarantee, true)
    }
    fn picture(
        &self,
        pair: &RewardPair<BigRational>,
        absorbing: &BigRational,
    ) -> Result<std::result::Result<GammaPicture, String>> {
        gamma_picture_with(self.prep, pair, absorbing, self.roots).map(Ok)
    }
    fn premises(&self) -> std::result::Result<(), String> {
        check_premises(self.prep)
    }
}

fn rewards_text(p: &BigRational, q: &BigRational, b: &BigRational) -> [String; 3] {
    [format(p), format(q), format(b)]
}

fn double(x: f64) -> Result<BigRational> {
    exact_double(x).ok_or_else(|| Error::Other(format!("reward {x} is not finite (a bug)")))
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
pub fn row<T: Target + ?Sized>(opts: &Options, target: &T, reward: RewardFn) -> Result<Row> {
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
    } = plan(opts, target, reward, &mut info)?;
    info.values_at = sv.values_at;
    info.solved_rewards = rewards_text(&sv.pair.expert, &sv.pair.other, &sv.absorbing);
    let g = if sv.values_at == "f64" {
        Guarantee::Float
    } else {
        Guarantee::Exact
    };
    let mut eval = target.evaluate(&sv.pair, &sv.absorbing, gamma, g)?;
    let mut thresholds_skipped = None;
    let picture = match &picture_pair {
        Some(pp) => {
            let check = exact_success.is_none().then_some(&eval);
            match picture_checked(target, pp, gamma, check, reward)? {
                Ok(p) => Some(p),
                Err(why) => {
                    info.thresholds_guarantee = "none";
                    thresholds_skipped = Some(why);
                    None
                }
            }
        }
        None => {
            thresholds_skipped = Some(
                "the thresholds in gamma depend on d_off for this row: give --d-off X".to_string(),
            );
            None
        }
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
    if proven_row(reward) && prove(target, reward, &eval, tag, &mut info)? {
        tag = Some("proof");
    }
    Ok(Row {
        env_name: target.env_name(),
        env: target.env(),
        reward,
        initial_states: target.initial_states(),
        states: target.n_states(),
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
fn plan<T: Target + ?Sized>(
    opts: &Options,
    target: &T,
    reward: RewardFn,
    info: &mut RowInfo,
) -> Result<Plan> {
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
        Shape::Moving(curve, abs) => plan_moving(opts, target, reward, curve, abs, info),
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
fn plan_moving<T: Target + ?Sized>(
    opts: &Options,
    target: &T,
    reward: RewardFn,
    curve: Curve,
    abs: Absorbing,
    info: &mut RowInfo,
) -> Result<Plan> {
    let (from, to) = segment(curve);
    let sw = target.sweep(&from, &to, abs, &opts.gamma)?;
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

/// The picture in gamma of `pp`'s rewards (or why there is none); with `check`, its success
/// at the run's gamma must be the evaluation's (two independent exact answers).
fn picture_checked<T: Target + ?Sized>(
    target: &T,
    pp: &Solved,
    gamma: &Gamma,
    check: Option<&Evaluation>,
    reward: RewardFn,
) -> Result<std::result::Result<GammaPicture, String>> {
    let pic = match target.picture(&pp.pair, &pp.absorbing)? {
        Ok(p) => p,
        Err(why) => return Ok(Err(why)),
    };
    let at = pic.step.value_at(gamma);
    if let Some(eval) = check {
        if at.min != eval.success_min || at.max != eval.success_max {
            return Err(Error::Other(format!(
                "{} / {}: the parametric analysis and the certified solver disagree at gamma = {} (a bug)",
                target.name(),
                reward.name(),
                format(gamma)
            )));
        }
    }
    Ok(Ok(pic))
}

/// A row of `proofs/claim6-equilibrium.md`: its premises checked on the MDP (recorded in
/// `info`); `true` when the verdict is labelled `proof`.
fn prove<T: Target + ?Sized>(
    target: &T,
    reward: RewardFn,
    eval: &Evaluation,
    tag: Option<&'static str>,
    info: &mut RowInfo,
) -> Result<bool> {
    let premises = target.premises();
    let computed = tag.unwrap_or("exact");
    let l = label(reward, &premises, computed, eval.success_min.is_one())
        .map_err(|e| Error::Other(format!("{} / {}: {e}", target.name(), reward.name())))?;
    info.premises = Some(premises.err().unwrap_or_else(|| "hold".into()));
    if l == "proof" {
        info.success_guarantee = "proof";
    }
    Ok(l == "proof")
}
