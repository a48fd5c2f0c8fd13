//! `rewardbias phase`: the reward-bias phase diagram of each task, exactly along grid lines.
//!
//! Every reward of the paper is *two-valued*: it pays `p` on the support (the expert's pairs)
//! and `q` on every other pair, plus, for DAC's rows, `b` per step after a terminal. A policy's
//! value is `A(gamma) p + B(gamma) q` (with `b = ratio * p` folded into `A`), so what the
//! optimum does depends only on the discount factor and the direction `theta` of `(p, q)`:
//! one plane `(0, 1) x (-pi, pi]` per task, support and absorbing ratio.
//!
//! **Method.** Two families of exact lines, each complete on its line:
//! - *gamma lines* ([`sweep`]): at a rational gamma every value is linear in `(p, q)`, the
//!   optimal value a convex piecewise-linear function of the direction, and parametric policy
//!   iteration over the direction (two affine charts `(±1, ±t)` of the circle, plus the poles
//!   `(0, ±1)`) finds every direction where the optimal set changes, as a rational `(p : q)`;
//!   the success is summed over components and its changes are the breakpoints;
//! - *direction lines*: at a rational direction the existing parametric analysis in gamma
//!   ([`crate::verify::gamma_picture_with`], what `verify` reports as a row's thresholds)
//!   gives every gamma where the success changes, as an algebraic number.
//!
//! **Boundaries** ([`boundary`]): at each breakpoint of a gamma line, the two policies tying
//! there and their tie curve `q / p = -dA(gamma) / dB(gamma)`, grouped over the gamma lines
//! with the range of grid gammas where each bounds the region. Between grid lines nothing is
//! claimed: completeness is exact along the lines only.
//!
//! **Your own MDP** (`--mdp FILE`, docs/mdp-format.md): a deterministic file is one more task,
//! its components the solver inputs of `verify --mdp` ([`crate::mdpfile::det`]); every line and
//! boundary is the same code ([`sweep`] and [`boundary`] are generic over
//! [`crate::verify::Solvable`]). A stochastic file is refused with a one-line error: a
//! boundary's tie curve is built from a policy's path word, which a stochastic policy does not
//! have.
//!
//! # Complexity
//! Per task and support: one MDP enumeration (or one file read); per gamma line one direction sweep per
//! component and chart (see [`sweep`]); per direction line one parametric analysis in gamma
//! per component ([`crate::solve::parametric`], root structures shared over the run). Lines
//! run in parallel (rayon), results in input order (independent of the thread count).

pub mod boundary;
pub mod command;
pub mod direction;
pub mod output;
pub mod overlay;
pub mod rows;
pub mod svg;
pub mod sweep;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use crate::envs::{EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::rational::Gamma;
use crate::rewards::RewardPair;
use crate::solve::parametric::RootCache;
use crate::solve::step_fn::SuccessRange;
use crate::verify::{
    gamma_picture_with, oracle_det, Discriminator, ExpertMode, GammaPicture, Prepared, Solvable,
};
pub use boundary::Tie;
pub use direction::Direction;
pub use rows::RowMark;
pub use sweep::CirclePoint;

/// Which pairs pay `p`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Support {
    /// The expert's action in every state.
    Action,
    /// The pairs the expert visits from the exact initial distribution.
    Occupancy,
}

impl Support {
    /// `action` or `occupancy`.
    pub fn name(self) -> &'static str {
        match self {
            Support::Action => "action",
            Support::Occupancy => "occupancy",
        }
    }

    fn discriminator(self) -> Discriminator {
        match self {
            Support::Action => Discriminator::Action,
            Support::Occupancy => Discriminator::Occupancy,
        }
    }
}

/// The validated options of one phase run.
#[derive(Clone, Debug)]
pub struct Options {
    /// Tasks, in output order.
    pub envs: Vec<EnvKind>,
    /// Supports, in output order.
    pub supports: Vec<Support>,
    /// Rules.
    pub variant: Variant,
    /// Expert tie-break.
    pub expert: ExpertMode,
    /// The absorbing reward per step as `b : p` (`None`: no absorbing reward).
    pub absorbing: Option<(BigInt, BigInt)>,
    /// The gamma lines, increasing.
    pub gammas: Vec<Gamma>,
    /// The direction grid, in angular order.
    pub thetas: Vec<Direction>,
    /// Extra direction lines (`--directions`), in the order given.
    pub directions: Vec<Direction>,
    /// A user's MDP file instead of the tasks (`envs` is then empty).
    pub mdp: Option<std::path::PathBuf>,
}

impl Options {
    /// `b / p` (0 without an absorbing reward).
    pub fn ratio(&self) -> BigRational {
        match &self.absorbing {
            None => BigRational::zero(),
            Some((b, p)) => BigRational::new(b.clone(), p.clone()),
        }
    }
}

/// A gamma line's result.
#[derive(Clone, Debug)]
pub struct GammaLine {
    /// The discount factor.
    pub gamma: Gamma,
    /// Every change on the circle, in angular order.
    pub points: Vec<CirclePoint>,
    /// The success when nothing changes.
    pub everywhere: Option<SuccessRange>,
    /// Per point, the index of its boundary in [`TaskPhase::boundaries`].
    pub boundary: Vec<Option<usize>>,
    /// The success at each direction of the grid ([`Options::thetas`]), exactly.
    pub on_thetas: Vec<SuccessRange>,
}

/// A direction line's result.
#[derive(Clone, Debug)]
pub struct DirectionLine {
    /// The direction.
    pub dir: Direction,
    /// `true` for a grid direction, `false` for one of `--directions`.
    pub grid: bool,
    /// The success over gamma in (0, 1).
    pub picture: GammaPicture,
}

/// One boundary: a tie curve with the gamma lines where it bounds the region.
#[derive(Clone, Debug)]
pub struct Boundary {
    /// The policies and the curve.
    pub tie: Tie,
    /// Indices into [`Options::gammas`] of the lines where it was found, increasing.
    pub gamma_lines: Vec<usize>,
}

/// One task and support.
#[derive(Clone, Debug)]
pub struct TaskPhase {
    /// Task (a placeholder for a file's, which [`TaskPhase::env_name`] names).
    pub env: EnvKind,
    /// A file's name (`None`: a task, named by its gymnasium id).
    pub env_name: Option<&'static str>,
    /// Support.
    pub support: Support,
    /// States in the MDP.
    pub states: usize,
    /// Support pairs over all components.
    pub support_pairs: usize,
    /// Direction lines: the grid's, then `--directions`.
    pub direction_lines: Vec<DirectionLine>,
    /// Gamma lines, in grid order.
    pub gamma_lines: Vec<GammaLine>,
    /// Boundaries, in order of first appearance.
    pub boundaries: Vec<Boundary>,
}

impl TaskPhase {
    /// The task's gymnasium id, or the file's name.
    pub fn name(&self) -> &'static str {
        self.env_name.unwrap_or_else(|| self.env.gym_id())
    }
}

/// A whole run.
#[derive(Clone, Debug)]
pub struct Phase {
    /// The options.
    pub opts: Options,
    /// Tasks outer, supports inner.
    pub tasks: Vec<TaskPhase>,
    /// The rows drawn on this plane.
    pub rows: Vec<RowMark>,
}

/// A task's solver inputs under each support, from one enumeration.
fn prepare(opts: &Options, env: EnvKind) -> Result<Vec<Prepared>> {
    let mdp = crate::mdp::builder::build(EnvSpec::new(env, opts.variant));
    let mut out = Vec::new();
    for &s in &opts.supports {
        let dets: Vec<_> = mdp
            .components
            .par_iter()
            .map(|c| oracle_det(c, opts.expert, s.discriminator()))
            .collect();
        if !dets.iter().any(|d| d.reward.contains(&1)) {
            return Err(Error::Usage(format!(
                "--support {}: {} has no pair in that support; use --support action",
                s.name(),
                env.gym_id()
            )));
        }
        out.push(Prepared {
            mdp: mdp.clone(),
            dets,
        });
    }
    Ok(out)
}

/// The gamma line at `gamma`: the circle's changes and their ties.
fn gamma_line<P: Solvable + ?Sized>(
    prep: &P,
    gamma: &Gamma,
    ratio: &BigRational,
    thetas: &[Direction],
) -> Result<(GammaLine, Vec<Option<Tie>>)> {
    let c = sweep::circle(prep, gamma, ratio)?;
    let ties = (0..c.points.len())
        .map(|k| boundary::tie_at(prep, &c, k, gamma, ratio))
        .collect();
    let on_thetas = thetas.iter().map(|d| c.success_at(d).clone()).collect();
    Ok((
        GammaLine {
            gamma: gamma.clone(),
            boundary: vec![None; c.points.len()],
            points: c.points,
            everywhere: c.everywhere,
            on_thetas,
        },
        ties,
    ))
}

/// Runs the analysis; `progress` gets a short message per task.
///
/// # Errors
/// [`Error::Usage`] for a support a task lacks, and for a bad or stochastic `--mdp` file;
/// otherwise only a malformed MDP (a bug).
pub fn run(opts: &Options, progress: impl Fn(&str) + Sync) -> Result<Phase> {
    let ratio = opts.ratio();
    let roots = RootCache::new();
    let mut tasks = Vec::new();
    for &env in &opts.envs {
        progress(&format!("{}: enumerating", env.gym_id()));
        let preps = prepare(opts, env)?;
        for (si, prep) in preps.iter().enumerate() {
            let support = opts.supports[si];
            progress(&format!("{} / {}: lines", env.gym_id(), support.name()));
            let task = Task {
                env,
                env_name: None,
                states: prep.mdp.n_states(),
            };
            tasks.push(task_phase(opts, task, support, prep, &ratio, &roots)?);
        }
    }
    if let Some(path) = &opts.mdp {
        progress(&format!("{}: reading", path.display()));
        for (support, prep) in prepare_file(opts, path)? {
            let name = crate::mdpfile::rows::leak_name(&prep.mdp.name);
            progress(&format!("{name} / {}: lines", support.name()));
            let task = Task {
                env: EnvKind::ALL[0],
                env_name: Some(name),
                states: prep.mdp.n_states(),
            };
            tasks.push(task_phase(opts, task, support, &prep, &ratio, &roots)?);
        }
    }
    Ok(Phase {
        opts: opts.clone(),
        tasks,
        rows: rows::rows_on(&ratio),
    })
}

/// A deterministic file's solver inputs under each support (see the module docs).
fn prepare_file(
    opts: &Options,
    path: &std::path::Path,
) -> Result<Vec<(Support, crate::mdpfile::det::DetFile)>> {
    let m = crate::mdpfile::read::read(path)?;
    if !m.is_deterministic() {
        return Err(Error::Usage(format!(
            "--mdp {}: the file is stochastic, and phase solves deterministic files only (a boundary is the tie of two policies' paths); use verify --mdp {} for its rows and exact thresholds in gamma",
            path.display(),
            path.display()
        )));
    }
    opts.supports
        .iter()
        .map(|&s| {
            let prep = crate::mdpfile::det::prepare(m.clone(), opts.expert, s.discriminator())
                .map_err(|e| Error::Usage(format!("{}: {e}", path.display())))?;
            if !prep.dets.iter().any(|d| d.reward.contains(&1)) {
                return Err(Error::Usage(format!(
                    "--support {}: {} has no pair in that support; use --support action",
                    s.name(),
                    path.display()
                )));
            }
            Ok((s, prep))
        })
        .collect()
}

/// What names a task's planes.
struct Task {
    env: EnvKind,
    env_name: Option<&'static str>,
    states: usize,
}

/// One task and support: its gamma lines and direction lines in parallel, then the
/// boundaries grouped over the gamma lines.
fn task_phase<P: Solvable + ?Sized>(
    opts: &Options,
    task: Task,
    support: Support,
    prep: &P,
    ratio: &BigRational,
    roots: &RootCache,
) -> Result<TaskPhase> {
    let dirs: Vec<(Direction, bool)> = opts
        .thetas
        .iter()
        .map(|d| (d.clone(), true))
        .chain(opts.directions.iter().map(|d| (d.clone(), false)))
        .collect();
    let (lines, pictures) = rayon::join(
        || {
            opts.gammas
                .par_iter()
                .map(|g| gamma_line(prep, g, ratio, &opts.thetas))
                .collect::<Vec<Result<_>>>()
        },
        || {
            dirs.par_iter()
                .map(|(d, _)| {
                    let (p, q, b) = d.rewards(ratio);
                    let pair = RewardPair {
                        expert: p,
                        other: q,
                    };
                    gamma_picture_with(prep, &pair, &b, roots)
                })
                .collect::<Vec<Result<_>>>()
        },
    );
    let (gamma_lines, boundaries) = group_boundaries(lines)?;
    let direction_lines = dirs
        .into_iter()
        .zip(pictures)
        .map(|((dir, grid), pic)| {
            Ok(DirectionLine {
                dir,
                grid,
                picture: pic?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(TaskPhase {
        env: task.env,
        env_name: task.env_name,
        support,
        states: task.states,
        support_pairs: prep
            .dets()
            .iter()
            .map(|d| d.reward.iter().filter(|&&r| r == 1).count())
            .sum(),
        direction_lines,
        gamma_lines,
        boundaries,
    })
}

/// The gamma lines with each tie assigned to its boundary: equal rays with equal outcome
/// classes are one boundary, in order of first appearance.
fn group_boundaries(
    lines: Vec<Result<(GammaLine, Vec<Option<Tie>>)>>,
) -> Result<(Vec<GammaLine>, Vec<Boundary>)> {
    let mut gamma_lines = Vec::new();
    let mut boundaries: Vec<Boundary> = Vec::new();
    for (gi, line) in lines.into_iter().enumerate() {
        let (mut line, ties) = line?;
        for (k, tie) in ties.into_iter().enumerate() {
            let Some(tie) = tie else { continue };
            let checked = tie.checked;
            let same = |b: &Boundary| {
                b.tie.ray_p == tie.ray_p
                    && b.tie.ray_q == tie.ray_q
                    && b.tie.before == tie.before
                    && b.tie.after == tie.after
            };
            let i = match boundaries.iter().position(same) {
                Some(i) => i,
                None => {
                    boundaries.push(Boundary {
                        tie,
                        gamma_lines: Vec::new(),
                    });
                    boundaries.len() - 1
                }
            };
            boundaries[i].tie.checked &= checked;
            if boundaries[i].gamma_lines.last() != Some(&gi) {
                boundaries[i].gamma_lines.push(gi);
            }
            line.boundary[k] = Some(i);
        }
        gamma_lines.push(line);
    }
    Ok((gamma_lines, boundaries))
}
