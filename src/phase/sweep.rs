//! One gamma line of the phase plane: at a fixed rational gamma, every direction `(p : q)` on
//! the whole circle where the task's optimal success changes, exactly and completely.
//!
//! The circle is covered by two charts and two poles. On the chart `(p, q) = (1, t)`, `t`
//! real (`theta` in `(-pi/2, pi/2)`), every reward is affine in `t`, so the parametric policy
//! iteration of [`crate::solve::absorbing_window::analyse_affine`] finds every breakpoint of
//! each component's optimal set over all real `t`, as exact rationals; likewise on
//! `(p, q) = (-1, -t)` (`theta` in `(pi/2, 3 pi/2)`, increasing with `t`). The two poles
//! `(0 : 1)` and `(0 : -1)` are single certified exact solves. The absorbing reward, `b = ratio
//! * p`, is a constant on each chart (`ratio` and `-ratio`) and 0 at the poles. Each
//! component's success is a step function of `t` ([`success_step`]); they are summed per chart
//! ([`StepFn::sum`]) and the charts and poles joined into one cyclic step function on the
//! circle, whose changes are the breakpoints.
//!
//! # Complexity
//! Per component: two affine sweeps (one float solve each, then pivots per breakpoint, see
//! [`crate::solve::absorbing_window`]) and two certified solves; then one merge of the
//! breakpoints per chart. Components in parallel.

use std::cmp::Ordering;

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::direction::Direction;
use crate::error::{Error, Result};
use crate::rational::Gamma;
use crate::solve::absorbing_window::analyse_affine;
use crate::solve::parametric::ParamAnalysis;
use crate::solve::step_fn::{success_range, success_step, StepFn, SuccessRange};
use crate::solve::{solve, Method, TerminalValues};
use crate::verify::Solvable;

/// Where a point of the circle comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Origin {
    /// `(sign, sign * t)` at chart parameter `t` (`sign` 1 or -1).
    Chart {
        /// 1 for `(1, t)`, -1 for `(-1, -t)`.
        sign: i64,
        /// The parameter.
        t: BigRational,
    },
    /// `(0, q_sign)`.
    Pole {
        /// 1 or -1.
        q_sign: i64,
    },
}

/// One component's analysis on the circle.
pub struct ComponentCircle {
    /// Chart `(1, t)`: the optimal sets and the success.
    pub up: (ParamAnalysis, StepFn<SuccessRange>),
    /// Chart `(-1, -t)`.
    pub down: (ParamAnalysis, StepFn<SuccessRange>),
    /// The optimal sets at `(0 : 1)` and `(0 : -1)`, with their success.
    pub poles: [(Vec<u8>, SuccessRange); 2],
}

/// A direction where the task's success changes, with the success just before it (smaller
/// angle), at it, and just after it.
#[derive(Clone, Debug)]
pub struct CirclePoint {
    /// The direction.
    pub dir: Direction,
    /// Where it lies.
    pub origin: Origin,
    /// Success on the arc just before.
    pub before: SuccessRange,
    /// Success at the direction itself.
    pub at: SuccessRange,
    /// Success on the arc just after.
    pub after: SuccessRange,
}

/// A gamma line: its changes in angular order on `(-pi, pi]`.
pub struct Circle {
    /// Every change, increasing in angle.
    pub points: Vec<CirclePoint>,
    /// The success when it never changes.
    pub everywhere: Option<SuccessRange>,
    /// Per component, for the witnesses of the boundaries.
    pub comps: Vec<ComponentCircle>,
}

fn chart(
    d: &crate::solve::DetMdp,
    gamma: &Gamma,
    sign: i64,
    ratio: &BigRational,
    initial: &[(u32, BigRational)],
) -> Result<(ParamAnalysis, StepFn<SuccessRange>)> {
    let s = BigRational::from_integer(sign.into());
    let zero = BigRational::zero();
    // Index 0: the other pairs pay q = sign * t; index 1: the support pays p = sign.
    let rewards = [(zero.clone(), s.clone()), (s.clone(), zero.clone())];
    let terminal = (ratio * &s, zero);
    let an = analyse_affine(d, gamma, &rewards, &terminal)
        .map_err(|e| Error::Other(format!("direction sweep: {e}")))?;
    let step = success_step(d, &an, initial);
    Ok((an, step))
}

fn pole(
    d: &crate::solve::DetMdp,
    gamma: &Gamma,
    q_sign: i64,
    initial: &[(u32, BigRational)],
) -> Result<(Vec<u8>, SuccessRange)> {
    let mut d = d.clone();
    d.reward_values = vec![
        BigRational::from_integer(q_sign.into()),
        BigRational::zero(),
    ];
    let sol = solve(
        &d,
        gamma,
        &TerminalValues::zero(),
        Method::ExactPolicyCertificate,
    )
    .map_err(|e| Error::Other(format!("pole solve: {e}")))?;
    let r = success_range(&d, &sol.optimal, initial);
    Ok((sol.optimal, r))
}

/// The gamma line at `gamma` of `prep` (a task's components or a deterministic file's) with
/// absorbing reward `ratio * p` per step.
///
/// # Errors
/// Only for a malformed MDP (a bug).
pub fn circle<P: Solvable + ?Sized>(
    prep: &P,
    gamma: &Gamma,
    ratio: &BigRational,
) -> Result<Circle> {
    let comps: Vec<ComponentCircle> = prep
        .dets()
        .par_iter()
        .enumerate()
        .map(|(c, d)| {
            let initial = prep.initial(c);
            Ok(ComponentCircle {
                up: chart(d, gamma, 1, ratio, initial)?,
                down: chart(d, gamma, -1, ratio, initial)?,
                poles: [pole(d, gamma, 1, initial)?, pole(d, gamma, -1, initial)?],
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let up = StepFn::sum(&comps.iter().map(|c| c.up.1.clone()).collect::<Vec<_>>());
    let down = StepFn::sum(&comps.iter().map(|c| c.down.1.clone()).collect::<Vec<_>>());
    let pole_sum = |i: usize| {
        comps
            .iter()
            .fold(SuccessRange::zero(), |a, c| a + c.poles[i].1.clone())
    };
    // The cycle from (0 : -1): chart (1, t), (0 : 1), chart (-1, -t), back to (0 : -1).
    let mut cyc: Vec<(Direction, Origin, SuccessRange, SuccessRange)> = Vec::new();
    let pole_dir = |q: i64| Direction::of(0, q).expect("nonzero");
    cyc.push((
        pole_dir(-1),
        Origin::Pole { q_sign: -1 },
        pole_sum(1),
        up.between[0].clone(),
    ));
    for (sign, f) in [(1i64, &up), (-1, &down)] {
        for (i, p) in f.points.iter().enumerate() {
            let t = p
                .as_rational()
                .expect("direction breakpoints are rational")
                .clone();
            cyc.push((
                Direction::of_chart(&t, sign),
                Origin::Chart { sign, t },
                f.at[i].clone(),
                f.between[i + 1].clone(),
            ));
        }
        if sign == 1 {
            cyc.push((
                pole_dir(1),
                Origin::Pole { q_sign: 1 },
                pole_sum(0),
                down.between[0].clone(),
            ));
        }
    }
    let n = cyc.len();
    let mut points: Vec<CirclePoint> = (0..n)
        .filter_map(|j| {
            let before = &cyc[(j + n - 1) % n].3;
            let (dir, origin, at, after) = &cyc[j];
            (!(before == at && at == after)).then(|| CirclePoint {
                dir: dir.clone(),
                origin: origin.clone(),
                before: before.clone(),
                at: at.clone(),
                after: after.clone(),
            })
        })
        .collect();
    points.sort_by(|a, b| a.dir.cmp_angle(&b.dir));
    debug_assert!(points
        .windows(2)
        .all(|w| w[0].dir.cmp_angle(&w[1].dir) == Ordering::Less));
    let everywhere = points.is_empty().then(|| up.between[0].clone());
    Ok(Circle {
        points,
        everywhere,
        comps,
    })
}

impl Circle {
    /// The success at the direction `d` (exactly, from the breakpoints).
    pub fn success_at(&self, d: &Direction) -> &SuccessRange {
        if let Some(e) = &self.everywhere {
            return e;
        }
        for p in &self.points {
            match d.cmp_angle(&p.dir) {
                Ordering::Less => return &p.before,
                Ordering::Equal => return &p.at,
                Ordering::Greater => {}
            }
        }
        &self.points.last().expect("nonempty").after
    }
}
