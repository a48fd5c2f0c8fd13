//! `rewardbias verify`: what does an agent that maximises each GAIL reward actually do?
//!
//! For every task and reward row: build the task's exact MDP ([`crate::mdp`]), give each
//! state-action pair the oracle (or imperfect) discriminator's reward ([`crate::rewards`]),
//! solve it with certified exact values ([`crate::solve`]), and report the
//! initial-probability-weighted success of the optimal policies, the outcome mix of the
//! canonical one, a witness trajectory where it goes wrong, and, for the infinite horizon,
//! every discount factor in (0, 1) where the success changes with the Blackwell verdict as
//! gamma -> 1 ([`param`]), and DAC's exact absorbing-reward window.
//!
//! Guarantees: every number is exact (BigRational values checked by the certificate, or by
//! construction in the parametric and finite-horizon solvers) for the rewards used. With
//! `--eps` the log-based rewards are the f64 values of their formulas: everything is then
//! exact *for those doubles*, and the row is tagged `float` with `rewards: "f64"`.

pub mod claims;
pub mod command;
pub mod equilibrium;
mod evaluate;
pub mod export;
pub mod finite;
mod options;
pub mod output;
pub mod param;
mod prepare;
mod schedule;
mod solvable;
mod table;

use rayon::prelude::*;

use crate::envs::{EnvKind, EnvSpec};
use crate::error::Result;
use crate::rewards::{RewardFn, RewardPair};
use crate::solve::Guarantee;
use num_rational::BigRational;

pub use evaluate::{evaluate_infinite, state_json, Evaluation, Mix, Witness};
pub use options::{Discriminator, ExpertArg, ExpertMode, Horizon, Options, TableSource};
pub use param::{
    dac_windows, gamma_picture, gamma_picture_with, Blackwell, DacScan, DacWindow, GammaPicture,
    Threshold,
};
pub use prepare::{absorbing_reward, oracle_det, prepare, prepare_with, row_rewards, Prepared};
pub use solvable::Solvable;

/// One output row: a task and a reward function.
#[derive(Clone, Debug)]
pub struct Row {
    /// Task.
    pub env: EnvKind,
    /// Reward row.
    pub reward: RewardFn,
    /// Distinct initial states of `reset`.
    pub initial_states: usize,
    /// States in the MDP (all components).
    pub states: usize,
    /// The evaluation at the run's gamma.
    pub eval: Evaluation,
    /// DAC's absorbing reward per step used for this row (DAC only).
    pub absorbing: Option<BigRational>,
    /// Every change of the success in gamma and the Blackwell verdict (infinite horizon).
    pub picture: Option<GammaPicture>,
    /// DAC only (infinite horizon): success as a function of the absorbing reward, exactly.
    pub dac: Option<DacScan>,
    /// The guarantee's name where it is not the solver's (a user's table: `exact` or
    /// `exact-for-doubles`).
    pub guarantee_tag: Option<&'static str>,
    /// Why a table row has no picture in gamma (too large for the default: the fix is
    /// `--thresholds`); `None` for every row that has one and every oracle row.
    pub thresholds_skipped: Option<String>,
    /// The equilibrium discriminator's additions (`--discriminator equilibrium` only).
    pub equilibrium: Option<equilibrium::RowInfo>,
    /// The env's name where the row is not one of the five tasks' (`verify --mdp FILE`: the
    /// file's `name`); `env` is then unused.
    pub env_name: Option<&'static str>,
}

impl Row {
    /// The env as the outputs name it: the task's gymnasium id, or a file's name.
    pub fn env_name(&self) -> &'static str {
        self.env_name.unwrap_or_else(|| self.env.gym_id())
    }
}

/// The whole report of one verify run.
#[derive(Clone, Debug)]
pub struct Report {
    /// The options it ran with.
    pub opts: Options,
    /// One row per task x reward, tasks outer.
    pub rows: Vec<Row>,
}

/// Runs the analysis: a user's table ([`table_rows`]), the equilibrium discriminator
/// ([`equilibrium::run`]), or the oracle rows: every task prepared once, each row's rewards
/// computed once ([`jobs`]), each distinct evaluation, picture in gamma and DAC scan once
/// ([`tasks`]), all of them on the pool longest first ([`schedule::longest_first`]), then
/// the rows ([`oracle_row`]) in input order, so that the report does not depend on the
/// thread count.
///
/// # Errors
/// [`Error::Usage`](crate::error::Error::Usage) for a reward without a finite oracle (FAIRL
/// without `--eps`) or an invalid eps.
pub fn run(opts: &Options, progress: impl Fn(&str) + Sync) -> Result<Report> {
    if opts.discriminator == Discriminator::Equilibrium && opts.table.is_none() {
        return equilibrium::run(opts, progress);
    }
    if let Some(src) = &opts.table {
        return table_rows(opts, src, progress);
    }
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
    let jobs = jobs(opts);
    let tasks = tasks(opts, &jobs);
    let roots = crate::solve::parametric::RootCache::new();
    let done = schedule::longest_first(
        &tasks,
        |t| t.cost(&preps),
        Task::group,
        |t| t.run(opts, &preps, &roots, &progress),
    );
    let rows: Vec<Result<Row>> = jobs
        .iter()
        .map(|job| oracle_row(opts, &preps[job.env], job, &tasks, &done))
        .collect();
    Ok(Report {
        opts: opts.clone(),
        rows: rows.into_iter().collect::<Result<Vec<Row>>>()?,
    })
}

/// The rows of a user's table, task by task.
fn table_rows(opts: &Options, src: &TableSource, progress: impl Fn(&str) + Sync) -> Result<Report> {
    let mut rows = Vec::new();
    for &env in &opts.envs {
        progress(&format!(
            "{}: solving under {}",
            env.gym_id(),
            src.path.display()
        ));
        rows.extend(table::rows(opts, env, src)?);
    }
    Ok(Report {
        opts: opts.clone(),
        rows,
    })
}

/// One oracle row to analyse: a task (its index in `opts.envs`), a reward row, and that
/// row's rewards, guarantee and absorbing reward, computed once (or the usage message of why
/// it has none, [`row_rewards`]' only error).
struct Job {
    env: usize,
    reward: RewardFn,
    rewards: std::result::Result<(RewardPair<BigRational>, Guarantee, BigRational), String>,
}

/// Every (task, reward) row of `opts`, tasks outer, with its rewards and absorbing reward;
/// FAIRL has no finite oracle and is analysed only with `--eps`.
fn jobs(opts: &Options) -> Vec<Job> {
    (0..opts.envs.len())
        .flat_map(|e| opts.rewards.iter().map(move |&r| (e, r)))
        .filter(|&(_, r)| r != RewardFn::Fairl || opts.eps.is_some())
        .map(|(env, reward)| Job {
            env,
            reward,
            rewards: row_rewards(reward, opts)
                .map(|(pair, g)| {
                    let absorbing = absorbing_reward(reward, &pair, opts);
                    (pair, g, absorbing)
                })
                .map_err(|e| e.to_string()),
        })
        .collect()
}

/// One distinct computation of the oracle rows: rows with the same rewards (e.g. `neutral`
/// and `2D-1` at any scale) share it.
#[derive(PartialEq)]
enum Task {
    /// A row's evaluation at the run's gamma: task, rewards, absorbing reward, guarantee.
    Eval(usize, RewardPair<BigRational>, BigRational, Guarantee),
    /// A row's picture in gamma (infinite horizon): task, rewards, absorbing reward.
    Picture(usize, RewardPair<BigRational>, BigRational),
    /// A DAC row's windows in its absorbing reward (infinite horizon): task, rewards.
    Dac(usize, RewardPair<BigRational>),
}

/// A task's answer.
enum Done {
    Eval(Result<Evaluation>),
    Picture(Result<GammaPicture>),
    Dac(Result<DacScan>),
}

impl Task {
    /// A rough cost, for the order only: the task's states times the kind's weight. The
    /// largest pictures (DoorKey's `-log(1-D)` and `log D - log(1-D)`) cost about twice a DAC
    /// scan and run one after the other (their [`Task::group`]), so pictures start first.
    fn cost(&self, preps: &[Prepared]) -> u64 {
        let (env, weight) = match self {
            Task::Eval(e, ..) => (*e, 1),
            Task::Picture(e, ..) => (*e, 5),
            Task::Dac(e, ..) => (*e, 4),
        };
        preps[env].mdp.n_states() as u64 * weight
    }

    /// Pictures of one task share the root cache: kept apart, the later finds the earlier's
    /// polynomials isolated ([`schedule`]).
    fn group(&self) -> Option<u64> {
        match self {
            Task::Picture(e, ..) => Some(*e as u64),
            Task::Eval(..) | Task::Dac(..) => None,
        }
    }

    fn run(
        &self,
        opts: &Options,
        preps: &[Prepared],
        roots: &crate::solve::parametric::RootCache,
        progress: &(impl Fn(&str) + Sync),
    ) -> Done {
        let name = |e: usize| opts.envs[e].gym_id();
        match self {
            Task::Eval(e, pair, absorbing, g) => {
                progress(&format!("{}: evaluating", name(*e)));
                let env = opts.envs[*e];
                let prep = &preps[*e];
                let max_steps = EnvSpec::new(env, opts.variant).max_steps();
                Done::Eval(match opts.horizon {
                    Horizon::Infinite => {
                        evaluate_infinite(prep, pair, absorbing, &opts.gamma, *g, true)
                    }
                    Horizon::Episode => {
                        finite::evaluate(prep, pair, absorbing, &opts.gamma, max_steps, *g)
                    }
                    Horizon::Steps(n) => {
                        finite::evaluate(prep, pair, absorbing, &opts.gamma, n, *g)
                    }
                })
            }
            Task::Picture(e, pair, absorbing) => {
                progress(&format!("{}: thresholds in gamma", name(*e)));
                Done::Picture(param::gamma_picture_with(
                    &preps[*e], pair, absorbing, roots,
                ))
            }
            Task::Dac(e, pair) => {
                progress(&format!("{}: DAC windows", name(*e)));
                Done::Dac(dac_windows(&preps[*e], pair, &opts.gamma))
            }
        }
    }
}

/// The distinct tasks of `jobs`, in order of first need.
fn tasks(opts: &Options, jobs: &[Job]) -> Vec<Task> {
    let mut tasks: Vec<Task> = Vec::new();
    let mut add = |t: Task| {
        if !tasks.contains(&t) {
            tasks.push(t);
        }
    };
    for job in jobs {
        let Ok((pair, g, absorbing)) = &job.rewards else {
            continue;
        };
        add(Task::Eval(job.env, pair.clone(), absorbing.clone(), *g));
        if opts.horizon == Horizon::Infinite {
            add(Task::Picture(job.env, pair.clone(), absorbing.clone()));
            if job.reward.absorbing() {
                add(Task::Dac(job.env, pair.clone()));
            }
        }
    }
    tasks
}

/// One oracle row from its tasks' answers: its evaluation at the run's gamma, and in the
/// infinite horizon its picture in gamma (checked against the evaluation) and DAC's
/// absorbing-reward windows.
fn oracle_row(
    opts: &Options,
    prep: &Prepared,
    job: &Job,
    tasks: &[Task],
    done: &[Done],
) -> Result<Row> {
    let (env, reward) = (opts.envs[job.env], job.reward);
    let (pair, g, absorbing) = job
        .rewards
        .as_ref()
        .map_err(|m| crate::error::Error::Usage(m.clone()))?;
    let answer = |t: Task| {
        let i = tasks
            .iter()
            .position(|x| *x == t)
            .expect("every row's tasks are listed");
        &done[i]
    };
    let Done::Eval(eval) = answer(Task::Eval(job.env, pair.clone(), absorbing.clone(), *g)) else {
        unreachable!("an evaluation task answers with an evaluation")
    };
    let eval = eval.as_ref().map_err(same_error)?.clone();
    let (picture, dac) = if opts.horizon == Horizon::Infinite {
        let Done::Picture(pic) = answer(Task::Picture(job.env, pair.clone(), absorbing.clone()))
        else {
            unreachable!("a picture task answers with a picture")
        };
        let pic = pic.as_ref().map_err(same_error)?.clone();
        // Two independent exact answers at the run's gamma must agree.
        let at = pic.step.value_at(&opts.gamma);
        if at.min != eval.success_min || at.max != eval.success_max {
            return Err(crate::error::Error::Other(format!(
                "{} / {}: the parametric analysis and the certified solver disagree at gamma = {} (a bug)",
                env.gym_id(),
                reward.name(),
                crate::rational::format(&opts.gamma)
            )));
        }
        let dac = if reward.absorbing() {
            let Done::Dac(d) = answer(Task::Dac(job.env, pair.clone())) else {
                unreachable!("a DAC task answers with windows")
            };
            Some(d.as_ref().map_err(same_error)?.clone())
        } else {
            None
        };
        (Some(pic), dac)
    } else {
        (None, None)
    };
    Ok(Row {
        env,
        reward,
        initial_states: prep.mdp.initial_states,
        states: prep.mdp.n_states(),
        eval,
        absorbing: reward.absorbing().then(|| absorbing.clone()),
        picture,
        dac,
        guarantee_tag: None,
        thresholds_skipped: None,
        equilibrium: None,
        env_name: None,
    })
}

/// A shared task's error again, for each row that needs it (the same variant and message).
fn same_error(e: &crate::error::Error) -> crate::error::Error {
    use crate::error::Error;
    match e {
        Error::Usage(m) => Error::Usage(m.clone()),
        Error::Malformed {
            path,
            line,
            field,
            message,
        } => Error::Malformed {
            path: path.clone(),
            line: *line,
            field: field.clone(),
            message: message.clone(),
        },
        other => Error::Other(other.to_string()),
    }
}
