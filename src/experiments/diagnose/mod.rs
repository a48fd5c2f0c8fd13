//! `rewardbias diagnose RUN_DIR...`: the task solved exactly under the discriminator that
//! learning produced, checkpoint by checkpoint, and why a run ends where it does.
//!
//! For each checkpoint of a run (`run_files::checkpoints`): the checkpoint's logit `h(s, a)`
//! on every reachable state-action pair ([`Pairs`], un-merged real colours) through the run's
//! own feature map (DAC: the absorbing input too), the run's reward row applied in `f64` and
//! each double converted to the rational it is ([`table::logit_rewards`]), then
//! - **optimum** (infinite horizon): [`per_pair::evaluate`] at the run's gamma (the decimal
//!   the run was configured with, e.g. 0.99 = 99/100): success over all optimal policies
//!   (`success_min`, `success_max`) and the canonical optimal policy's outcome mix, with a
//!   witness trajectory when it does not succeed. Guarantee `exact-for-learned`: exact for the
//!   learned doubles.
//! - **optimum_episode** (the episode's step limit): the same fields from the exact
//!   finite-horizon solve ([`per_pair::evaluate_finite`]).
//! - **learner**: the checkpoint's own stochastic policy evaluated on the MDP from the exact
//!   initial distribution within the step limit ([`chain::ChainModel`], `f64` with a
//!   rigorous error bound; [`chain::LANES`] checkpoints side by side, each with the doubles
//!   it gets alone).
//! - **D on the oracle's loop**: the mean learned `D` over the pairs of the cycle that the
//!   oracle discriminator's optimum loops on (the witness of `verify`'s row, if it loops),
//!   against the mean learned `D` over the expert's pairs (every state's first shortest-path
//!   action).
//!
//! **Attribution**, with "succeeds" meaning a success probability of at least 1/2 (the
//! optimum: `success_min`, every optimal policy): `biased` (neither the optimum nor the
//! learner succeeds), `optimisation` (the optimum succeeds, the learner does not),
//! `not-converged` (the learner succeeds although the optimum of its own reward does not),
//! `ok` (both succeed). A run's attribution is its final checkpoint's.
//!
//! # Complexity
//! Per checkpoint: O(|pairs| · active features) for the logits, one exact solve per distinct
//! (component, reward vector) (a learned, colour-sensitive `D` gives one per raw layout), and
//! O(T · |pairs|) for the learner's chain over T steps. Pairs, features and the oracle's
//! witness are built once per env and row.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use num_rational::BigRational;
use rayon::prelude::*;

use super::run_files::{checkpoints, files, RunRecord, REAL_RUNNER};
use crate::envs::{EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::gail::minigrid::{Checkpoint, FeatureMap};
use crate::gail::N_ACTIONS;
use crate::mdp::pairs::Pairs;
use crate::pairsolve::chain;
use crate::rational::{self, Gamma};
use crate::rewards::table::{self, PairRewards, TableKind};
use crate::rewards::RewardFn;

mod command;
pub mod labels;
mod model;
mod optimum;
mod output;
pub mod pictures;
mod stats;
mod task;
pub use command::{run, DiagnoseOptions};
pub use model::*;
use optimum::SolveKey;
pub use output::{render, Format};
pub use stats::{d_stats, loop_reward};
use task::Task;
pub use task::{occupancy_support, oracle_loop, row_absorbing, OracleLoop};

/// The guarantee of every optimum reported.
pub const GUARANTEE: &str = "exact-for-learned";

/// A checkpoint's labels (module docs, [`labels`]): the optimum's verdict over both
/// horizons, the learner's label, and the attribution.
pub fn checkpoint_labels(
    stationary: &Learner,
    episode: Option<&Optimum>,
    learner: &Learner,
) -> (&'static str, &'static str, &'static str) {
    let st = labels::outcome(stationary.success);
    let opt = match episode {
        // The worst optimal policy's success, as for the other optima: a reward "succeeds"
        // only if every policy optimal for it does.
        Some(e) => labels::optimum(st, labels::outcome(e.success_min)),
        None => st,
    };
    let learner = labels::outcome(learner.success);
    (opt, learner, labels::attribution(opt, learner))
}

/// Run directories under `path`: itself if it holds `done.json`, else every
/// `runs/<env>/<row>/seed<S>/` of a reproduce output that does, in sorted order.
///
/// # Errors
/// Neither a run nor a reproduce directory.
pub fn run_dirs(path: &Path) -> Result<Vec<PathBuf>> {
    if path.join(files::DONE).is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let runs = path.join("runs");
    if !runs.is_dir() {
        return Err(Error::Usage(format!(
            "{}: neither a finished run (no {}) nor a reproduce output (no runs/): pass a run directory or a reproduce -o directory",
            path.display(),
            files::DONE
        )));
    }
    let mut out = Vec::new();
    let list = |d: &Path| -> Result<Vec<PathBuf>> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(d)
            .map_err(|e| Error::io(d, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        v.sort();
        Ok(v)
    };
    for env in list(&runs)? {
        for row in list(&env)? {
            for seed in list(&row)? {
                if seed.join(files::DONE).is_file() {
                    out.push(seed);
                }
            }
        }
    }
    Ok(out)
}

/// The learned rewards of a checkpoint: per pair (ids in the order of `features`, one entry
/// per state), the row's reward of the checkpoint's logit (exact rationals of the doubles),
/// and DAC's absorbing reward (the best action's there).
pub fn learned_rewards(
    features: &[Vec<u32>],
    c: &Checkpoint,
    row: RewardFn,
    absorbing_input: u32,
    path: &Path,
) -> Result<(PairRewards, Option<BigRational>)> {
    let per_state: Vec<[f64; N_ACTIONS]> = features
        .par_iter()
        .map(|f| c.discriminator.logits(f))
        .collect();
    let logits: Vec<f64> = per_state.into_iter().flatten().collect();
    let rewards = table::logit_rewards(&logits, row)
        .map_err(|(id, r)| table::not_finite(path, 0, id, row, TableKind::Logit, logits[id], r))?;
    let absorbing = row_absorbing(row, || {
        let best = learned_absorbing(c, row, absorbing_input as usize);
        rational::exact_double(best).ok_or_else(|| Error::Malformed {
            path: path.to_path_buf(),
            line: 1,
            field: "absorbing reward".into(),
            message: format!(
                "the checkpoint of update {} has a learned absorbing reward of {best}, not a finite number: its discriminator diverged; re-train the run",
                c.update
            ),
        })
    })
    .transpose()?;
    Ok((rewards, absorbing))
}

/// An absorbing row's learned absorbing reward per step: the best action's there.
fn learned_absorbing(c: &Checkpoint, row: RewardFn, absorbing_input: usize) -> f64 {
    (0..N_ACTIONS as u8)
        .map(|a| row.from_logit(c.discriminator.logit(&[absorbing_input as u32], a)))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The checkpoint's policy as `pi(a|s)` per pair id.
pub fn learner_policy(pairs: &Pairs, features: &[Vec<u32>], c: &Checkpoint) -> Vec<f64> {
    let per_state: Vec<[f64; N_ACTIONS]> = (0..pairs.n_states())
        .into_par_iter()
        .map(|s| c.policy.probs(&features[s]))
        .collect();
    per_state.into_iter().flatten().collect()
}

/// What [`diagnose_rewards`] finds for one checkpoint.
pub struct Diagnosed {
    /// The infinite-horizon optimum.
    pub optimum: Optimum,
    /// The optimum within the episode's step limit (when asked for).
    pub optimum_episode: Option<Optimum>,
    /// The canonical infinite-horizon optimal policy run within the step limit.
    pub optimum_stationary: Learner,
    /// A witness when the canonical infinite-horizon optimum does not succeed.
    pub witness: Option<Witness>,
    /// The learner's own policy on the chain.
    pub learner: Learner,
}

fn learner_of(ch: &chain::ChainOutcome) -> Learner {
    Learner {
        success: ch.success,
        failure: ch.failure,
        timeout: ch.timeout,
        error_bound: ch.error_bound,
    }
}

/// The optimum under `rewards` (infinite horizon, its canonical policy within the step limit,
/// and, when `episode`, the time-aware optimum within the step limit) and the learner's
/// chain, as a checkpoint report (without the D statistics, which need the discriminator).
pub fn diagnose_rewards(
    pairs: &Pairs,
    rewards: &PairRewards,
    absorbing: Option<&BigRational>,
    gamma: &Gamma,
    chain: &chain::ChainModel,
    policy: &[f64],
    episode: bool,
) -> Result<Diagnosed> {
    let found = optimum::optimum(pairs, rewards, absorbing, gamma, chain, episode)?;
    let ch = chain
        .evaluate(policy, pairs.spec().max_steps())
        .map_err(|e| Error::Other(format!("the learner's chain: {e}")))?;
    Ok(Diagnosed {
        optimum: found.optimum,
        optimum_episode: found.episode,
        optimum_stationary: found.stationary,
        witness: found.witness,
        learner: learner_of(&ch),
    })
}

fn mean_d(c: &Checkpoint, features: &[Vec<u32>], pairs: &[(u32, u8)]) -> f64 {
    if pairs.is_empty() {
        return f64::NAN;
    }
    let total: f64 = pairs
        .iter()
        .map(|&(s, a)| {
            crate::gail::discriminator::sigmoid(c.discriminator.logit(&features[s as usize], a))
        })
        .sum();
    total / pairs.len() as f64
}

fn read_record(dir: &Path) -> Result<RunRecord> {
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

/// The run's discount as the exact decimal it was written as (0.99 -> 99/100).
fn run_gamma(rec: &RunRecord, dir: &Path) -> Result<Gamma> {
    let text = format!("{}", rec.config.gamma);
    Gamma::parse(&text).map_err(|e| Error::Malformed {
        path: dir.join(files::DONE),
        line: 1,
        field: "config.gamma".into(),
        message: format!("{e}: re-run with a gamma in (0, 1)"),
    })
}

/// Diagnoses every run under `paths` (module docs), `optimum_episode` included;
/// `on_checkpoint` is called after each checkpoint (progress). Everything is read and checked
/// before any solve.
///
/// # Errors
/// A path that is neither a run nor a reproduce output; a run of the stand-in runner; a run
/// without checkpoints (older than them); a checkpoint over another feature count; I/O.
pub fn diagnose(paths: &[PathBuf], on_checkpoint: &(dyn Fn(u64) + Sync)) -> Result<Diagnosis> {
    diagnose_with(paths, true, on_checkpoint)
}

/// [`diagnose`], solving each checkpoint within the episode's step limit (`optimum_episode`)
/// only when `episode`: without it, `optimum_episode` is `null` (for cost comparisons; the
/// command always solves it).
///
/// # Errors
/// As [`diagnose`].
pub fn diagnose_with(
    paths: &[PathBuf],
    episode: bool,
    on_checkpoint: &(dyn Fn(u64) + Sync),
) -> Result<Diagnosis> {
    struct Loaded {
        dir: PathBuf,
        rec: RunRecord,
        gamma: Gamma,
        index: checkpoints::CheckpointIndex,
        cps: Vec<Checkpoint>,
    }
    let mut loaded = Vec::new();
    let mut skipped = Vec::new();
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
            if rec.reward == "env-reward" {
                skipped.push(dir.display().to_string());
                continue;
            }
            let gamma = run_gamma(&rec, &dir)?;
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
                gamma,
                index,
                cps,
            });
        }
    }
    // Every run's task, row and checks, before any solve.
    let mut run_task: Vec<(EnvSpec, RewardFn)> = Vec::with_capacity(loaded.len());
    for l in &loaded {
        let bad = |field: &str, message: String| Error::Malformed {
            path: l.dir.join(files::DONE),
            line: 1,
            field: field.into(),
            message,
        };
        let env: EnvKind = l.rec.env.parse().map_err(|m| bad("env", m))?;
        let variant: Variant = l.rec.variant.parse().map_err(|m| bad("variant", m))?;
        let row: RewardFn = l
            .rec
            .reward
            .parse()
            .map_err(|e: <RewardFn as std::str::FromStr>::Err| bad("reward", e.to_string()))?;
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
    // One task at a time (in order of first appearance), its data built once for all its
    // runs and dropped before the next: memory is one task's, not every task's. Within a
    // task, checkpoints run in parallel and land in their (run, checkpoint) slot; each is a
    // deterministic function of its inputs, so the output does not depend on the threads.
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
        let task = Task::build(spec)?;
        let runs: Vec<usize> = (0..loaded.len())
            .filter(|&ri| run_task[ri].0 == spec)
            .collect();
        // The oracle's loop once per (row, gamma) of this task.
        let mut oracle: HashMap<(RewardFn, String), Option<OracleLoop>> = HashMap::new();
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
        // The learners' chains first, `chain::LANES` checkpoints side by side (their policies
        // alive only for their group), then the solves.
        let steps = spec.max_steps();
        let learners: Vec<std::result::Result<chain::ChainOutcome, chain::ChainError>> = jobs
            .par_chunks(chain::LANES)
            .flat_map_iter(|group| {
                let policies: Vec<Vec<f64>> = group
                    .iter()
                    .map(|&(ri, ci)| {
                        learner_policy(&task.pairs, &task.features, &loaded[ri].cps[ci])
                    })
                    .collect();
                let refs: Vec<&[f64]> = policies.iter().map(|p| p.as_slice()).collect();
                match task.chain.evaluate_many(&refs, steps) {
                    Ok(v) => v.into_iter().map(Ok).collect::<Vec<_>>(),
                    Err(e) => group.iter().map(|_| Err(e.clone())).collect(),
                }
            })
            .collect();
        // The optimum of each distinct reward once (`optimum` module docs), in parallel.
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
        let mut found: Vec<Option<Result<optimum::Found>>> =
            (0..jobs.len()).map(|_| None).collect();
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
        let done: Vec<Result<CheckpointReport>> = jobs
            .par_iter()
            .enumerate()
            .zip(learners)
            .map(|((j, &(ri, ci)), learner)| {
                let l = &loaded[ri];
                let row = run_task[ri].1;
                let oracle_loop = &oracle[&(row, rational::format(l.gamma.get()))];
                let (c, entry) = (&l.cps[ci], &l.index.checkpoints[ci]);
                // Errors in the order a checkpoint meets them alone: rewards, solves, chain.
                // A shared solve that failed is redone by each checkpoint, whose error then
                // names its own run.
                let shared = found[rep[j]].as_ref().expect("every first key solved");
                let r = match shared {
                    Ok(o) => Ok(o.clone()),
                    Err(_) => solve(j),
                };
                let r = r.and_then(|o| {
                    learner
                        .map(|ch| (o, ch))
                        .map_err(|e| Error::Other(format!("the learner's chain: {e}")))
                });
                r.map(|(found, learner)| {
                    let learner = learner_of(&learner);
                    let (optimum_label, learner_label, attribution) =
                        checkpoint_labels(&found.stationary, found.episode.as_ref(), &learner);
                    let gamma = rational::to_f64(l.gamma.get());
                    let absorbing =
                        row_absorbing(row, || learned_absorbing(c, row, l.index.absorbing_input));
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
                        d_oracle_loop: oracle_loop
                            .as_ref()
                            .map(|w| mean_d(c, &task.features, &w.cycle())),
                        d: d_stats(c, &task.pairs, &task.features, &task.support),
                        loop_reward: oracle_loop.as_ref().map(|w| {
                            loop_reward(c, &task.pairs, &task.features, row, w, gamma, absorbing)
                        }),
                    }
                })
            })
            .collect();
        for (&(ri, ci), r) in jobs.iter().zip(done) {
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
        let all: Vec<&str> = cps.iter().map(|c| c.attribution.as_ref()).collect();
        let (attribution, shares) = labels::summary(&all);
        let attribution = Label::from(attribution.to_string());
        let attribution_shares = shares
            .into_iter()
            .map(|(l, v)| (Label::from(l.to_string()), v))
            .collect();
        let final_attribution = cps.last().map_or("mixed".into(), |r| r.attribution.clone());
        runs.push(RunReport {
            dir: l.dir.display().to_string(),
            env: l.rec.env.clone(),
            variant: l.rec.variant.clone(),
            reward: l.rec.reward.clone(),
            seed: l.rec.seed,
            gamma: rational::format(l.gamma.get()),
            commit: l.rec.commit.clone(),
            attribution,
            attribution_shares,
            final_attribution,
            checkpoints: cps,
        });
    }
    Ok(Diagnosis {
        guarantee: GUARANTEE.into(),
        commit: super::run_files::COMMIT.into(),
        success_threshold: 0.5,
        success_margin: labels::MARGIN,
        skipped,
        runs,
    })
}

/// The number of checkpoints `diagnose` will solve under `paths` (for a progress bar);
/// unreadable runs count 0 (`diagnose` reports them).
pub fn count_checkpoints(paths: &[PathBuf]) -> u64 {
    let mut n = 0;
    for p in paths {
        for dir in run_dirs(p).unwrap_or_default() {
            let ip = dir.join(checkpoints::DIR).join(checkpoints::INDEX);
            if let Ok(t) = std::fs::read_to_string(ip) {
                if let Ok(i) = serde_json::from_str::<checkpoints::CheckpointIndex>(&t) {
                    if i.reward != "env-reward" {
                        n += i.checkpoints.len() as u64;
                    }
                }
            }
        }
    }
    n
}
