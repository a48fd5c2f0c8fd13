//! `rewardbias predict`: GAIL's two-player game played exactly (no sampling) on each task's
//! MDP, to predict the learning outcome of a reward row before training (docs/predict.md).
//!
//! Read in this order: [`mdp::GameMdp`] (a finite MDP with the learner's features, generic),
//! [`occupancy`] (exact visits, success and time-averaged action values within the step
//! limit), [`linear`] (the linear classes' sums over the features) with [`sigmoid`] (the
//! four-lane logistic function), [`disc`] (the discriminator on exact occupancies with the
//! learner's loss and Adam), [`actor`] (the policy and its regularised step), [`game`] (the
//! loop), [`task`] (a MiniGrid task as game MDPs), then [`predict`] (every cell of a grid)
//! and [`command`].
//!
//! Every number is `f64`, computed exactly up to rounding from the exact initial distribution
//! (guarantee `float`; nothing is sampled); sums run in a fixed order, so the output is
//! bit-identical for every thread count.

mod absorbing;
pub mod actor;
pub mod command;
pub mod disc;
pub mod file;
pub mod game;
mod kernels;
pub mod linear;
pub mod mdp;
pub mod occupancy;
mod output;
pub mod sigmoid;
pub mod task;
mod transposed;

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;

pub use command::{run, Args, Options};
pub use disc::Class;
pub use game::{GameOutcome, Settings, Status};
pub use output::{render, Format};

use crate::envs::{EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::gail::discriminator::sigmoid;
use crate::rational::Gamma;
use crate::rewards::RewardFn;

/// The learned reward on the oracle's loop (the cycle the oracle discriminator's optimum
/// loops on, `verify`'s witness), with the final discriminator.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoopValue {
    /// Pairs on the loop.
    pub pairs: usize,
    /// Mean reward per step on the loop.
    pub reward: f64,
    /// Mean D on the loop.
    pub d: f64,
}

/// One predicted cell.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cell {
    /// The gymnasium id, as in `verify`'s JSON.
    pub env: String,
    /// The row name.
    pub reward: String,
    /// The function class of policy and discriminator.
    pub class: Class,
    /// Predicted success within the step limit from the exact initial distribution.
    pub success: f64,
    /// See [`game`].
    pub converged: bool,
    /// Game steps played.
    pub steps: u64,
    /// The budget (the learner's PPO updates).
    pub budget: u64,
    /// How the game ended.
    pub status: Status,
    /// True when the game diverged (then `stopped_at` is the step).
    pub diverged: bool,
    /// The step of the fixed point or the divergence.
    pub stopped_at: Option<u64>,
    /// First step from which the success stays within 0.01 of its final value.
    pub settled_at: u64,
    /// Final mean D over the expert's pair distribution.
    pub d_expert: f64,
    /// Final mean D over the learner's pairs off the expert's support.
    pub d_off: Option<f64>,
    /// Final logistic loss of the discriminator (expert vs the final policy's pairs).
    pub disc_loss: f64,
    /// The learned reward on the oracle's loop (`None`: the oracle's optimum does not loop).
    pub oracle_loop: Option<LoopValue>,
    /// Whether the tabular game ran on the exact colour quotient ([`task`]).
    pub quotient: bool,
    /// Success before every game step, then the final one.
    pub curve: Vec<f64>,
}

/// A whole prediction (the JSON document).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Prediction {
    /// The discount.
    pub gamma: f64,
    /// The variant.
    pub variant: String,
    /// Where the budgets came from (a scenario name, or `--steps`).
    pub budgets: String,
    /// The policy step size (the budget is per cell).
    pub eta: f64,
    /// The policy's clip range per step.
    pub clip: f64,
    /// Discriminator Adam step size.
    pub disc_learning_rate: f64,
    /// Discriminator Adam epsilon.
    pub disc_adam_eps: f64,
    /// Discriminator Adam steps per game step.
    pub disc_steps: usize,
    /// The cells, env-major in the given env order, then rows, then classes.
    pub cells: Vec<Cell>,
}

/// What to predict: resolved options.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Discount.
    pub gamma: f64,
    /// The same discount as an exact rational (for the oracle's loop).
    pub gamma_exact: Gamma,
    /// Variant.
    pub variant: Variant,
    /// Envs with their budgets (game steps).
    pub envs: Vec<(EnvKind, u64)>,
    /// GAIL rows.
    pub rows: Vec<RewardFn>,
    /// Classes.
    pub classes: Vec<Class>,
    /// Step sizes; `budget` is replaced per env.
    pub settings: Settings,
    /// Where the budgets came from.
    pub budgets: String,
    /// `--mdp`'s file and its budget (then `envs` is empty).
    pub mdp: Option<(file::FileTask, u64)>,
}

/// Plays every cell of `plan` (cells in parallel, each deterministic).
///
/// # Errors
/// A task that cannot be built, or the oracle solve failing.
pub fn predict(plan: &Plan) -> Result<Prediction> {
    if let Some((f, budget)) = &plan.mdp {
        return predict_file(plan, f, *budget);
    }
    // The tasks and the oracle's loops, each independent: built in parallel.
    let mut kinds: Vec<EnvKind> = plan.envs.iter().map(|&(e, _)| e).collect();
    kinds.sort();
    kinds.dedup();
    let tasks: BTreeMap<EnvKind, task::Task> = kinds
        .par_iter()
        .map(|&env| Ok((env, task::Task::build(EnvSpec::new(env, plan.variant))?)))
        .collect::<Result<_>>()?;
    let keys: Vec<(EnvKind, RewardFn)> = kinds
        .iter()
        .flat_map(|&e| plan.rows.iter().map(move |&r| (e, r)))
        .collect();
    let loops: BTreeMap<(EnvKind, RewardFn), _> = keys
        .par_iter()
        .map(|&(env, row)| {
            let l = crate::experiments::diagnose::oracle_loop(
                &tasks[&env].pairs,
                row,
                &plan.gamma_exact,
            )?;
            Ok(((env, row), l.map(|w| w.cycle())))
        })
        .collect::<Result<_>>()?;
    let mut jobs = Vec::new();
    for &(env, budget) in &plan.envs {
        for &row in &plan.rows {
            for &class in &plan.classes {
                jobs.push((env, budget, row, class));
            }
        }
    }
    let play_cell = |&(env, budget, row, class): &(EnvKind, u64, RewardFn, Class)| -> Cell {
        let t = &tasks[&env];
        let (mdp, map) = t.mdp(class, row.absorbing());
        let settings = Settings {
            budget,
            ..plan.settings.clone()
        };
        let out = game::play(&mdp, row, class, &settings);
        let oracle_loop = loops[&(env, row)].as_ref().map(|l| {
            let (mut r, mut d) = (0.0, 0.0);
            for &(s, a) in l {
                let s = map.map_or(s, |m| m[s as usize]);
                let h = out.logits[s as usize * mdp.n_actions + a as usize];
                r += row.from_logit(h);
                d += sigmoid(h);
            }
            let n = l.len().max(1) as f64;
            LoopValue {
                pairs: l.len(),
                reward: r / n,
                d: d / n,
            }
        });
        cell(
            env.gym_id().to_string(),
            (row, class, budget),
            out,
            oracle_loop,
            map.is_some(),
        )
    };
    let cells = longest_first(
        &jobs,
        |&(env, budget, row, class)| {
            let t = &tasks[&env];
            let m = match (class, &t.quotient) {
                (Class::Tabular, Some((q, _))) => q,
                _ => &t.real,
            };
            m.n_pairs() as f64 * step_cost(m.horizon, row, class, &plan.settings) * budget as f64
        },
        play_cell,
    );
    finish(plan, cells)
}

/// A game step's estimated cost per pair, in units of one pair-step of a pass (for the
/// order of the cells only: the `T`-step pass, then the discriminator's steps, none for a
/// frozen one; a linear discriminator step (scores, sigmoid, gradient over the features)
/// costs about eight pass pair-steps).
fn step_cost(horizon: u32, row: RewardFn, class: Class, s: &Settings) -> f64 {
    let disc = match (row.frozen_discriminator(), class) {
        (true, _) => 0.0,
        (false, Class::Tabular) => 1.0,
        (false, Class::Linear) => 8.0,
    };
    horizon as f64 + disc * s.disc_steps as f64
}

/// `--mdp`'s file: every row and class on it (no oracle loop: that is the tasks' witness).
fn predict_file(plan: &Plan, f: &file::FileTask, budget: u64) -> Result<Prediction> {
    let jobs: Vec<(RewardFn, Class)> = plan
        .rows
        .iter()
        .flat_map(|&r| plan.classes.iter().map(move |&c| (r, c)))
        .collect();
    let cells = longest_first(
        &jobs,
        |_| 1.0,
        |&(row, class)| {
            let mdp = if row.absorbing() {
                f.mdp.with_absorbing(f.n_features.unwrap_or(0) as u32)
            } else {
                f.mdp.clone()
            };
            let settings = Settings {
                budget,
                ..plan.settings.clone()
            };
            let out = game::play(&mdp, row, class, &settings);
            cell(f.name.clone(), (row, class, budget), out, None, false)
        },
    );
    finish(plan, cells)
}

/// One cell of the output from its game.
fn cell(
    env: String,
    (row, class, budget): (RewardFn, Class, u64),
    out: GameOutcome,
    oracle_loop: Option<LoopValue>,
    quotient: bool,
) -> Cell {
    Cell {
        env,
        reward: row.name().to_string(),
        class,
        success: out.success,
        converged: out.converged,
        steps: out.steps,
        budget,
        status: out.status,
        diverged: out.status == Status::Diverged,
        stopped_at: out.stopped_at,
        settled_at: out.settled_at,
        d_expert: out.d_expert,
        d_off: out.d_off,
        disc_loss: out.disc_loss,
        oracle_loop,
        quotient,
        curve: out.curve,
    }
}

/// The prediction of `cells`, after the check that no success is silently non-finite.
fn finish(plan: &Plan, cells: Vec<Cell>) -> Result<Prediction> {
    if cells.iter().any(|c| !c.success.is_finite() && !c.diverged) {
        return Err(Error::Other(
            "a game produced a non-finite success without diverging (a bug)".into(),
        ));
    }
    Ok(Prediction {
        gamma: plan.gamma,
        variant: plan.variant.name().to_string(),
        budgets: plan.budgets.clone(),
        eta: plan.settings.eta,
        clip: plan.settings.clip,
        disc_learning_rate: plan.settings.disc_learning_rate,
        disc_adam_eps: plan.settings.disc_adam_eps,
        disc_steps: plan.settings.disc_steps,
        cells,
    })
}

/// Runs `f` on every job, the costliest first (by `cost`, an estimate), each thread taking
/// the next job when it is done with one, so that the long games do not all start last; the
/// results in the jobs' order. Each job is computed alone, so the output is the same for any
/// order and thread count.
fn longest_first<J: Sync, T: Send>(
    jobs: &[J],
    cost: impl Fn(&J) -> f64,
    f: impl Fn(&J) -> T + Sync,
) -> Vec<T> {
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    let costs: Vec<f64> = jobs.iter().map(cost).collect();
    order.sort_by(|&i, &j| costs[j].total_cmp(&costs[i]).then(i.cmp(&j)));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<T>>> =
        jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().min(jobs.len());
    rayon::scope(|s| {
        for _ in 0..workers {
            s.spawn(|_| loop {
                let n = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&i) = order.get(n) else { break };
                let out = f(&jobs[i]);
                *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(out);
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every job ran")
        })
        .collect()
}
