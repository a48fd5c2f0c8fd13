//! [`diagnose_with`]: every run under the paths read and checked, then diagnosed one task at a
//! time, then summarised per run. Each step is a function of its own, named for its banner:
//! [`load_runs`], [`check_runs`], [`diagnose_task`] (whose parts are [`learner_chains`],
//! [`solve_distinct`] and [`checkpoint_report`]) and [`run_report`].
//!
//! # Complexity
//! As the module's ([`super`]): the work is in [`diagnose_task`], one exact solve per distinct
//! (component, reward vector) and one chain per checkpoint; the other steps are linear in the
//! files read.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::optimum::{self, SolveKey};
use super::task::{oracle_loop, row_absorbing, OracleLoop, Task};
use super::{
    checkpoint_labels, d_stats, labels, learned_absorbing, learned_rewards, learner_of,
    learner_policy, loop_reward, mean_d, run_dirs, CheckpointReport, Diagnosis, Label, RunReport,
    GUARANTEE,
};
use crate::envs::{EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::experiments::run_files::{checkpoints, files, RunRecord, REAL_RUNNER};
use crate::experiments::scenario::Row;
use crate::gail::minigrid::{Checkpoint, FeatureMap};
use crate::pairsolve::chain;
use crate::rational::{self, Gamma};
use crate::rewards::RewardFn;

/// One run as read: its record, discount and checkpoints.
struct Loaded {
    dir: PathBuf,
    rec: RunRecord,
    row: RewardFn,
    gamma: Gamma,
    index: checkpoints::CheckpointIndex,
    cps: Vec<Checkpoint>,
}

/// A run's task and reward row, checked against its checkpoints.
type RunTask = (EnvSpec, RewardFn);

/// The oracle's loop per (row, exact gamma) of one task.
type OracleLoops = HashMap<(RewardFn, String), Option<OracleLoop>>;

pub(super) fn read_record(dir: &Path) -> Result<RunRecord> {
    let p = dir.join(files::DONE);
    let text = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
    let rec: RunRecord = serde_json::from_str(&text).map_err(|e| Error::Malformed {
        path: p.clone(),
        line: e.line(),
        field: "(record)".into(),
        message: format!("{e}: an older or damaged run; re-run it with this version"),
    })?;
    if rec.runner != REAL_RUNNER {
        return Err(Error::Malformed {
            path: p,
            line: 1,
            field: "runner".into(),
            message: format!(
                "written by the `{}` runner, not the real learner: nothing to diagnose; re-run without --fake-runner",
                rec.runner
            ),
        });
    }
    Ok(rec)
}

/// [`super::diagnose`], solving each checkpoint within the episode's step limit
/// (`optimum_episode`) only when `episode`: without it, `optimum_episode` is `null` (for cost
/// comparisons; the command always solves it).
///
/// # Errors
/// As [`super::diagnose`].
pub fn diagnose_with(
    paths: &[PathBuf],
    episode: bool,
    on_checkpoint: &(dyn Fn(u64) + Sync),
) -> Result<Diagnosis> {
    let (loaded, skipped) = load_runs(paths)?;
    let run_task = check_runs(&loaded)?;
    // One task at a time (in order of first appearance), its data built once for all its
    // runs and dropped before the next: memory is one task's, not every task's.
    let mut specs: Vec<EnvSpec> = Vec::new();
    for &(spec, _) in &run_task {
        if !specs.contains(&spec) {
            specs.push(spec);
        }
    }
    let first_job: Vec<usize> = loaded
        .iter()
        .scan(0, |n, l| {
            let first = *n;
            *n += l.cps.len();
            Some(first)
        })
        .collect();
    let n_jobs: usize = loaded.iter().map(|l| l.cps.len()).sum();
    let mut reports: Vec<Option<Result<CheckpointReport>>> = (0..n_jobs).map(|_| None).collect();
    for spec in specs {
        for ((ri, ci), r) in diagnose_task(spec, &loaded, &run_task, episode, on_checkpoint)? {
            reports[first_job[ri] + ci] = Some(r);
        }
    }
    let mut reports = reports
        .into_iter()
        .map(|r| r.expect("every checkpoint of every run is a job of its task"));
    let mut runs = Vec::with_capacity(loaded.len());
    for l in &loaded {
        let cps: Vec<CheckpointReport> =
            reports.by_ref().take(l.cps.len()).collect::<Result<_>>()?;
        runs.push(run_report(l, cps));
    }
    Ok(Diagnosis {
        guarantee: GUARANTEE.into(),
        commit: crate::experiments::run_files::COMMIT.into(),
        success_threshold: 0.5,
        success_margin: labels::MARGIN,
        skipped,
        runs,
    })
}

/// Every run under `paths` with its record, gamma and checkpoints; the env-reward runs (no
/// discriminator) as skipped directories.
fn load_runs(paths: &[PathBuf]) -> Result<(Vec<Loaded>, Vec<String>)> {
    let mut loaded = Vec::new();
    let mut skipped = Vec::new();
    // Runs of another learner's numerics are refused before any is solved.
    let mut records = Vec::new();
    for p in paths {
        for dir in run_dirs(p)? {
            records.push((dir.clone(), read_record(&dir)?.numerics));
        }
    }
    crate::experiments::run_files::check_numerics(&records)?;
    for p in paths {
        for dir in run_dirs(p)? {
            let rec = read_record(&dir)?;
            let Row::Gail(row) = rec.run.reward else {
                skipped.push(dir.display().to_string());
                continue;
            };
            let gamma = rec.run.gamma(&dir)?;
            let (index, cps) = checkpoints::read(&dir)?;
            if cps.is_empty() {
                return Err(Error::Usage(format!(
                    "{}: the checkpoint index lists no checkpoints: re-run it with this version",
                    dir.display()
                )));
            }
            loaded.push(Loaded {
                dir,
                rec,
                row,
                gamma,
                index,
                cps,
            });
        }
    }
    Ok((loaded, skipped))
}

/// Every run's task, row and checks, before any solve.
fn check_runs(loaded: &[Loaded]) -> Result<Vec<RunTask>> {
    let mut run_task: Vec<RunTask> = Vec::with_capacity(loaded.len());
    for l in loaded {
        let bad = |field: &str, message: String| Error::Malformed {
            path: l.dir.join(files::DONE),
            line: 1,
            field: field.into(),
            message,
        };
        let env: EnvKind = l.rec.run.env.parse().map_err(|m| bad("env", m))?;
        let variant: Variant = l.rec.run.variant.parse().map_err(|m| bad("variant", m))?;
        let row = l.row;
        let spec = EnvSpec::new(env, variant);
        let n_features = FeatureMap::for_spec(spec).n_features();
        if l.index.n_features != n_features {
            return Err(Error::Malformed {
                path: l.dir.join(checkpoints::DIR).join(checkpoints::INDEX),
                line: 1,
                field: "n_features".into(),
                message: format!(
                    "the checkpoints have {} features but {env} ({}) has {} in this version's feature map: re-run it with this version",
                    l.index.n_features,
                    variant.name(),
                    n_features
                ),
            });
        }
        if l.index.absorbing != row.absorbing() {
            return Err(Error::Malformed {
                path: l.dir.join(checkpoints::DIR).join(checkpoints::INDEX),
                line: 1,
                field: "absorbing".into(),
                message: format!(
                    "the index says absorbing = {} but the row `{row}` {} an absorbing state: it was written before the absorbing-row fix; re-train the run with this version (docs/checkpoints.md)",
                    l.index.absorbing,
                    if row.absorbing() { "trains with" } else { "has no" }
                ),
            });
        }
        run_task.push((spec, row));
    }
    Ok(run_task)
}

/// Every checkpoint of the runs of task `spec`, as `((run, checkpoint), report)`. Within the
/// task, checkpoints run in parallel and land in their slot; each is a deterministic function
/// of its inputs, so the output does not depend on the threads.
fn diagnose_task(
    spec: EnvSpec,
    loaded: &[Loaded],
    run_task: &[RunTask],
    episode: bool,
    on_checkpoint: &(dyn Fn(u64) + Sync),
) -> Result<Vec<((usize, usize), Result<CheckpointReport>)>> {
    let task = Task::build(spec)?;
    let runs: Vec<usize> = (0..loaded.len())
        .filter(|&ri| run_task[ri].0 == spec)
        .collect();
    // The oracle's loop once per (row, gamma) of this task.
    let mut oracle: OracleLoops = HashMap::new();
    for &ri in &runs {
        let (row, gamma) = (run_task[ri].1, &loaded[ri].gamma);
        let key = (row, rational::format(gamma.get()));
        if !oracle.contains_key(&key) {
            oracle.insert(key, oracle_loop(&task.pairs, row, gamma)?);
        }
    }
    let jobs: Vec<(usize, usize)> = runs
        .iter()
        .flat_map(|&ri| (0..loaded[ri].cps.len()).map(move |ci| (ri, ci)))
        .collect();
    let learners = learner_chains(&task, loaded, &jobs, spec.max_steps());
    let solve = |j: usize| -> Result<optimum::Found> {
        let (ri, ci) = jobs[j];
        let l = &loaded[ri];
        let (rewards, absorbing) = learned_rewards(
            &task.features,
            &l.cps[ci],
            run_task[ri].1,
            l.index.absorbing_input as u32,
            &l.dir,
        )?;
        optimum::optimum(
            &task.pairs,
            &rewards,
            absorbing.as_ref(),
            &l.gamma,
            &task.chain,
            episode,
        )
    };
    let (rep, found) = solve_distinct(loaded, run_task, &jobs, &solve, on_checkpoint);
    let done: Vec<Result<CheckpointReport>> = jobs
        .par_iter()
        .enumerate()
        .zip(learners)
        .map(|((j, &(ri, ci)), learner)| {
            // Errors in the order a checkpoint meets them alone: rewards, solves, chain.
            // A shared solve that failed is redone by each checkpoint, whose error then
            // names its own run.
            let shared = found[rep[j]].as_ref().expect("every first key solved");
            let r = match shared {
                Ok(o) => Ok(o.clone()),
                Err(_) => solve(j),
            };
            let l = &loaded[ri];
            let row = run_task[ri].1;
            let oracle_loop = &oracle[&(row, rational::format(l.gamma.get()))];
            r.and_then(|o| {
                learner
                    .map(|ch| (o, ch))
                    .map_err(|e| Error::Other(format!("the learner's chain: {e}")))
            })
            .map(|(found, learner)| {
                checkpoint_report(&task, l, ci, row, oracle_loop.as_ref(), found, &learner)
            })
        })
        .collect();
    Ok(jobs.into_iter().zip(done).collect())
}

/// The learners' chains, `chain::LANES` checkpoints side by side (their policies alive only
/// for their group), in job order.
fn learner_chains(
    task: &Task,
    loaded: &[Loaded],
    jobs: &[(usize, usize)],
    steps: u32,
) -> Vec<std::result::Result<chain::ChainOutcome, chain::ChainError>> {
    jobs.par_chunks(chain::LANES)
        .flat_map_iter(|group| {
            let policies: Vec<Vec<f64>> = group
                .iter()
                .map(|&(ri, ci)| learner_policy(&task.pairs, &task.features, &loaded[ri].cps[ci]))
                .collect();
            let refs: Vec<&[f64]> = policies.iter().map(|p| p.as_slice()).collect();
            match task.chain.evaluate_many(&refs, steps) {
                Ok(v) => v.into_iter().map(Ok).collect::<Vec<_>>(),
                Err(e) => group.iter().map(|_| Err(e.clone())).collect(),
            }
        })
        .collect()
}

/// The optimum of each distinct reward once (`optimum` module docs), in parallel: per job the
/// job whose solve it shares, and the solves by job (`Some` at the first job of each key).
fn solve_distinct(
    loaded: &[Loaded],
    run_task: &[RunTask],
    jobs: &[(usize, usize)],
    solve: &(dyn Fn(usize) -> Result<optimum::Found> + Sync),
    on_checkpoint: &(dyn Fn(u64) + Sync),
) -> (Vec<usize>, Vec<Option<Result<optimum::Found>>>) {
    let keys: Vec<SolveKey> = jobs
        .iter()
        .map(|&(ri, ci)| {
            let l = &loaded[ri];
            SolveKey::new(
                run_task[ri].1,
                &l.gamma,
                l.index.absorbing_input,
                &l.cps[ci],
            )
        })
        .collect();
    let (rep, firsts) = optimum::first_of(&keys);
    let mut found: Vec<Option<Result<optimum::Found>>> = (0..jobs.len()).map(|_| None).collect();
    let solved: Vec<Result<optimum::Found>> = firsts
        .par_iter()
        .map(|&(j, shared_by)| {
            let r = solve(j);
            on_checkpoint(shared_by);
            r
        })
        .collect();
    for (&(j, _), r) in firsts.iter().zip(solved) {
        found[j] = Some(r);
    }
    (rep, found)
}

/// Checkpoint `ci` of run `l`: its optimum and learner's chain with the labels and the
/// learned D statistics.
fn checkpoint_report(
    task: &Task,
    l: &Loaded,
    ci: usize,
    row: RewardFn,
    oracle_loop: Option<&OracleLoop>,
    found: optimum::Found,
    learner: &chain::ChainOutcome,
) -> CheckpointReport {
    let (c, entry) = (&l.cps[ci], &l.index.checkpoints[ci]);
    let learner = learner_of(learner);
    let (optimum_label, learner_label, attribution) =
        checkpoint_labels(&found.stationary, found.episode.as_ref(), &learner);
    let gamma = rational::to_f64(l.gamma.get());
    let absorbing = row_absorbing(row, || learned_absorbing(c, row, l.index.absorbing_input));
    CheckpointReport {
        update: entry.update,
        frames: entry.frames,
        real_frames: entry.real_frames,
        attribution: attribution.into(),
        optimum: found.optimum,
        optimum_episode: found.episode,
        optimum_stationary: found.stationary,
        optimum_label: optimum_label.into(),
        learner_label: learner_label.into(),
        learner_success: learner.success,
        learner,
        witness: found.witness,
        d_expert: mean_d(c, &task.features, &task.expert),
        d_oracle_loop: oracle_loop.map(|w| mean_d(c, &task.features, &w.cycle())),
        d: d_stats(c, &task.pairs, &task.features, &task.support),
        loop_reward: oracle_loop
            .map(|w| loop_reward(c, &task.pairs, &task.features, row, w, gamma, absorbing)),
    }
}

/// A run's report: its checkpoints and their summary (`labels::summary`).
fn run_report(l: &Loaded, cps: Vec<CheckpointReport>) -> RunReport {
    let all: Vec<&str> = cps.iter().map(|c| c.attribution.as_ref()).collect();
    let (attribution, shares) = labels::summary(&all);
    let attribution = Label::from(attribution.to_string());
    let attribution_shares = shares
        .into_iter()
        .map(|(l, v)| (Label::from(l.to_string()), v))
        .collect();
    let final_attribution = cps.last().map_or("mixed".into(), |r| r.attribution.clone());
    RunReport {
        dir: l.dir.display().to_string(),
        env: l.rec.run.env.clone(),
        variant: l.rec.run.variant.clone(),
        reward: l.rec.run.reward.name().to_string(),
        seed: l.rec.run.seed,
        gamma: rational::format(l.gamma.get()),
        commit: l.rec.commit.clone(),
        attribution,
        attribution_shares,
        final_attribution,
        checkpoints: cps,
    }
}
