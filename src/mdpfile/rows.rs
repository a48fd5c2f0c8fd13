//! `verify --mdp FILE`: the rows of a user's MDP, in the report `verify` prints for a task.
//!
//! A deterministic file goes through exactly the code of a task's rows ([`crate::verify`]'s
//! evaluation, thresholds in gamma with the Blackwell verdict, DAC windows, finite horizons,
//! all generic over [`crate::verify::Solvable`]); a stochastic one through [`super::stoch`].
//!
//! # Complexity
//! That of [`crate::verify::run`] on the file's components.

use std::path::Path;

use num_rational::BigRational;
use rayon::prelude::*;

use super::{det, read, stoch, FileMdp};
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::rewards::{RewardFn, RewardPair};
use crate::verify::equilibrium::row;
use crate::verify::{
    absorbing_reward, dac_windows, evaluate_infinite, finite, gamma_picture_with, row_rewards,
    Discriminator, GammaPicture, Horizon, Options, Report, Row,
};

/// The rows of the MDP file at `path` under `opts` (its `envs` are ignored).
///
/// # Errors
/// A bad file (one line naming the file, the field, the state and the fix), an analysis the
/// file cannot have (`--horizon episode` without `max_steps`), or a solver failure.
pub fn run(opts: &Options, path: &Path, progress: impl Fn(&str) + Sync) -> Result<Report> {
    progress(&format!("{}: reading", path.display()));
    let mdp = read::read(path)?;
    run_mdp(opts, mdp, &path.display().to_string(), progress)
}

/// [`run`] once per discount factor of `gamma_grid` (as [`crate::verify::command::run_grid`]),
/// the file read once.
///
/// # Errors
/// As [`run`], and a bad grid.
pub fn run_grid(
    opts: &Options,
    path: &Path,
    gamma_grid: Option<&str>,
    progress: impl Fn(&str) + Sync,
) -> Result<Vec<Report>> {
    let gammas = match gamma_grid {
        None => vec![opts.gamma.clone()],
        Some(g) => crate::rational::Gamma::parse_grid(g).map_err(Error::Usage)?,
    };
    progress(&format!("{}: reading", path.display()));
    let mdp = read::read(path)?;
    let origin = path.display().to_string();
    gammas
        .into_iter()
        .map(|g| {
            let o = Options {
                gamma: g,
                ..opts.clone()
            };
            run_mdp(&o, mdp.clone(), &origin, &progress)
        })
        .collect()
}

/// [`run`] of an MDP in memory; `origin` names it in errors (a file, or `mdp_from_table`).
///
/// # Errors
/// As [`run`].
pub fn run_mdp(
    opts: &Options,
    mdp: FileMdp,
    origin: &str,
    progress: impl Fn(&str) + Sync,
) -> Result<Report> {
    let bad = |m: String| Error::Usage(format!("{origin}: {m}"));
    if opts.table.is_some() {
        return Err(bad(
            "--reward-table is read for the five tasks only (its ids are a task's `states --pairs` ids, docs/pairs.md), not for an MDP file: drop --reward-table".into(),
        ));
    }
    let horizon = match opts.horizon {
        Horizon::Infinite => None,
        Horizon::Steps(n) => Some(n),
        Horizon::Episode => Some(mdp.max_steps.ok_or_else(|| {
            bad("field `max_steps`: missing, and --horizon episode needs it: add \"max_steps\": N or use --horizon N".into())
        })?),
    };
    let equilibrium = opts.discriminator == Discriminator::Equilibrium;
    let rows = if mdp.is_deterministic() {
        let prep = det::prepare(mdp, opts.expert, opts.discriminator).map_err(bad)?;
        if equilibrium {
            det_equilibrium_rows(opts, &prep, &progress)?
        } else {
            det_rows(opts, &prep, horizon, &progress)?
        }
    } else if equilibrium {
        super::stoch_equilibrium::rows(opts, &mdp, &progress).map_err(|e| match e {
            Error::Usage(m) => bad(m),
            e => e,
        })?
    } else {
        if horizon.is_some() {
            return Err(bad(
                "finite horizons are solved for deterministic files only: drop --horizon".into(),
            ));
        }
        stoch::rows(opts, &mdp, &progress).map_err(|e| match e {
            Error::Usage(m) => bad(m),
            e => e,
        })?
    };
    Ok(Report {
        opts: opts.clone(),
        rows,
    })
}

/// The reward rows of a run: FAIRL only with `--eps` (it has no finite oracle).
pub(crate) fn jobs(opts: &Options) -> Vec<RewardFn> {
    opts.rewards
        .iter()
        .copied()
        .filter(|&r| r != RewardFn::Fairl || opts.eps.is_some())
        .collect()
}

/// A row's rewards as the key of its picture in gamma: `(other, expert, absorbing)`.
pub(crate) type Key = (BigRational, BigRational, BigRational);

/// The distinct rewards of `jobs`' rows, in order of first appearance: rows with the same
/// rewards have the same picture in gamma, so each is analysed once (deterministic and
/// stochastic files alike). A row without an oracle has none.
pub(crate) fn picture_keys(opts: &Options, jobs: &[RewardFn]) -> Vec<Key> {
    let mut keys: Vec<Key> = Vec::new();
    for &reward in jobs {
        let Ok((pair, _)) = row_rewards(reward, opts) else {
            continue;
        };
        let absorbing = absorbing_reward(reward, &pair, opts);
        let key = (pair.other, pair.expert, absorbing);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys
}

/// A file's name as the report's rows carry it (`&'static`, like a task's gymnasium id:
/// one small string per run).
pub(crate) fn leak_name(name: &str) -> &'static str {
    Box::leak(name.to_string().into_boxed_str())
}

/// The rows of the equilibrium discriminator on a deterministic file: the tasks' code
/// ([`crate::verify::equilibrium::row`]) on its components.
fn det_equilibrium_rows(
    opts: &Options,
    prep: &det::DetFile,
    progress: &(impl Fn(&str) + Sync),
) -> Result<Vec<Row>> {
    let name = leak_name(&prep.mdp.name);
    let roots = crate::solve::parametric::RootCache::new();
    let target = row::Det {
        prep,
        roots: &roots,
        env: EnvKind::ALL[0],
        env_name: Some(name),
        initial_states: prep.mdp.initial_states.unwrap_or(prep.mdp.initial.len()),
        n_states: prep.mdp.n_states(),
    };
    opts.rewards
        .par_iter()
        .map(|&reward| {
            progress(&format!("{name}: {}", reward.name()));
            row::row(opts, &target, reward)
        })
        .collect()
}

fn det_rows(
    opts: &Options,
    prep: &det::DetFile,
    horizon: Option<u32>,
    progress: &(impl Fn(&str) + Sync),
) -> Result<Vec<Row>> {
    let name = leak_name(&prep.mdp.name);
    let jobs = jobs(opts);
    let keys = if horizon.is_none() {
        picture_keys(opts, &jobs)
    } else {
        Vec::new()
    };
    let roots = crate::solve::parametric::RootCache::new();
    let pictures: Vec<Result<GammaPicture>> = keys
        .par_iter()
        .map(|(other, expert, absorbing)| {
            let pair = RewardPair {
                other: other.clone(),
                expert: expert.clone(),
            };
            gamma_picture_with(prep, &pair, absorbing, &roots)
        })
        .collect();
    let initial_states = prep.mdp.initial_states.unwrap_or(prep.mdp.initial.len());
    jobs.par_iter()
        .map(|&reward| {
            progress(&format!("{name}: {}", reward.name()));
            let (pair, g) = row_rewards(reward, opts)?;
            let absorbing = absorbing_reward(reward, &pair, opts);
            let eval = match horizon {
                None => evaluate_infinite(prep, &pair, &absorbing, &opts.gamma, g, true)?,
                Some(n) => finite::evaluate(prep, &pair, &absorbing, &opts.gamma, n, g)?,
            };
            let (picture, dac) = if horizon.is_none() {
                let key = (pair.other.clone(), pair.expert.clone(), absorbing.clone());
                let i = keys
                    .iter()
                    .position(|k| *k == key)
                    .expect("every infinite-horizon row's rewards have a picture");
                let pic = pictures[i]
                    .as_ref()
                    .map_err(|e| Error::Other(e.to_string()))?
                    .clone();
                let at = pic.step.value_at(&opts.gamma);
                if at.min != eval.success_min || at.max != eval.success_max {
                    return Err(Error::Other(format!(
                        "{name} / {}: the parametric analysis and the certified solver disagree at gamma = {} (a bug)",
                        reward.name(),
                        crate::rational::format(&opts.gamma)
                    )));
                }
                let dac = reward
                    .absorbing()
                    .then(|| dac_windows(prep, &pair, &opts.gamma))
                    .transpose()?;
                (Some(pic), dac)
            } else {
                (None, None)
            };
            Ok(Row {
                equilibrium: None,
                env: EnvKind::ALL[0],
                reward,
                initial_states,
                states: prep.mdp.n_states(),
                eval,
                absorbing: reward.absorbing().then_some(absorbing),
                picture,
                dac,
                guarantee_tag: None,
                thresholds_skipped: None,
                env_name: Some(name),
            })
        })
        .collect()
}
