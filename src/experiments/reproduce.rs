//! `rewardbias reproduce`: every run of a scenario, in parallel, written atomically per run,
//! resumable and shardable.
//!
//! Each run's files are written to temporary names and renamed ([`crate::atomic`]); its marker
//! `done.json` goes last, so a run directory without a marker is an interrupted run and is
//! redone by `--resume`. `summary.csv` is rewritten (atomically) after every finished run, so
//! partial results survive a crash (hyperfine's intermediate exports).
//!
//! Determinism: every file except `timing.csv` is a function of the scenario and the seed
//! only. The learner is bit-identical for any thread count, each run gets its own rayon pool,
//! and nothing a run writes depends on which other runs share the machine, so `--jobs 1` and
//! `--jobs 8` give the same bytes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use super::export::csv;
use super::rows::{EvalRow, RunRecord, SummaryRow, TimingRow};
use super::scenario::{first_difference, RunKey, Scenario, Shard};
use super::stats;
use crate::error::{Error, Result};
use crate::gail::minigrid::{RunOutput, RunSpec};
use crate::gail::{Evaluation, UpdateStats};

/// File names inside a run directory and the output directory.
pub mod files {
    /// The learning curve (one row per PPO update, no machine-dependent column).
    pub const CURVE: &str = "curve.csv";
    /// The final evaluations.
    pub const EVAL: &str = "eval.csv";
    /// Machine-dependent speed and time.
    pub const TIMING: &str = "timing.csv";
    /// The completion marker, written last.
    pub const DONE: &str = "done.json";
    /// One row per run of the grid.
    pub const SUMMARY: &str = "summary.csv";
    /// The copy of the scenario the directory belongs to.
    pub const SCENARIO: &str = "scenario.toml";
}

/// What `reproduce` was asked to do (the resolved command line).
#[derive(Clone, Debug)]
pub struct ReproduceOptions {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The output directory.
    pub out: PathBuf,
    /// Runs at the same time (worker threads).
    pub jobs: usize,
    /// Rayon threads inside each run.
    pub threads_per_run: usize,
    /// Which part of the grid to run.
    pub shard: Shard,
    /// Keep finished runs and redo interrupted ones.
    pub resume: bool,
    /// Adopt the scenario in a directory that holds a different one (implies `resume`; runs
    /// whose settings did not change are kept).
    pub force: bool,
    /// Draw a progress bar on stderr (hidden anyway when stderr is not a terminal).
    pub progress: bool,
}

/// What `reproduce` did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outcome {
    /// Runs in the whole grid.
    pub grid: usize,
    /// Runs in this shard.
    pub in_shard: usize,
    /// Runs trained now.
    pub ran: usize,
    /// Runs of this shard already finished and kept.
    pub skipped: usize,
    /// Of `ran`, those that had a partial directory or a stale marker.
    pub redone: usize,
    /// Finished runs of the whole grid after this call.
    pub done: usize,
}

/// The learner: one run, calling the callback after every PPO update.
pub type Runner<'a> =
    dyn Fn(&RunSpec, &mut dyn FnMut(&UpdateStats)) -> Result<RunOutput> + Sync + 'a;

/// Runs the scenario with the real learner, [`crate::gail::minigrid::run`].
pub fn reproduce(opts: &ReproduceOptions) -> Result<Outcome> {
    reproduce_with(opts, "gail", &|spec, cb| {
        crate::gail::minigrid::run(spec, |u| cb(u))
    })
}

/// Runs the scenario with `runner`; `runner_name` goes into every `done.json`, so runs of
/// one runner are never taken for runs of another.
///
/// # Errors
/// A malformed scenario; an output directory that holds something else (the message names
/// the flag that allows it); a failed run (finished runs are kept, the message says to
/// `--resume`); I/O errors.
pub fn reproduce_with(
    opts: &ReproduceOptions,
    runner_name: &str,
    runner: &Runner<'_>,
) -> Result<Outcome> {
    let text = std::fs::read_to_string(&opts.scenario).map_err(|e| Error::io(&opts.scenario, e))?;
    let scenario = Scenario::parse(&text, &opts.scenario)?;
    let out = &opts.out;
    check_directory(&scenario, opts)?;

    let grid = scenario.runs();
    let records: Vec<RunRecord> = grid
        .iter()
        .map(|k| record(&scenario, k, runner_name))
        .collect();
    let states: Vec<RunState> = grid
        .iter()
        .zip(&records)
        .map(|(k, r)| run_state(out, k, r))
        .collect();
    let in_shard: Vec<usize> = (0..grid.len())
        .filter(|&i| opts.shard.contains(i))
        .collect();
    let kept = in_shard
        .iter()
        .filter(|&&i| matches!(states[i], RunState::Done(_)))
        .count();
    let touched = in_shard
        .iter()
        .filter(|&&i| !matches!(states[i], RunState::Absent))
        .count();
    if touched > 0 && !opts.resume && !opts.force {
        return Err(Error::Usage(format!(
            "{} already holds {kept} finished and {} interrupted or outdated runs of this shard: \
             pass --resume to keep the finished ones and run the rest, or choose another -o DIR",
            out.display(),
            touched - kept
        )));
    }

    crate::atomic::check_writable(&out.join(files::SUMMARY))?;
    // An interrupted writer leaves its temporary file behind; no reader trusts one, so clear
    // them before running, so that a resumed directory equals an uninterrupted one. Other
    // shards may be writing in `out` at the same time: clear only this shard's unfinished
    // runs, and the shared files' under the lock (see `write_summary`).
    for &i in &in_shard {
        if !matches!(states[i], RunState::Done(_)) {
            crate::atomic::remove_stale_temporaries(&out.join(grid[i].rel_dir()))?;
        }
    }
    let copy = format!(
        "# Copy of {} made by `rewardbias reproduce`: the results in this directory belong to it.\n{text}",
        opts.scenario.display()
    );
    crate::atomic::locked(out, || {
        crate::atomic::remove_stale_temporaries_here(out)?;
        crate::atomic::write(&out.join(files::SCENARIO), copy.as_bytes())
    })?;

    let mut summary: Vec<SummaryRow> = grid
        .iter()
        .zip(&states)
        .map(|(k, s)| match s {
            RunState::Done(row) => row.clone(),
            _ => SummaryRow::pending(k.env.short_name(), k.row.name(), k.seed),
        })
        .collect();
    let shared = (&grid[..], &records[..]);
    write_summary(out, shared, &mut summary)?;

    // Longest runs first, so that the last minutes are not one long run on one core.
    let mut todo: Vec<usize> = in_shard
        .iter()
        .copied()
        .filter(|&i| !matches!(states[i], RunState::Done(_)))
        .collect();
    todo.sort_by_key(|&i| std::cmp::Reverse(scenario.run_frames(grid[i].env)));
    let redone = todo
        .iter()
        .filter(|&&i| !matches!(states[i], RunState::Absent))
        .count();

    let total_frames: u64 = todo.iter().map(|&i| scenario.run_frames(grid[i].env)).sum();
    let bar = progress_bar(opts.progress, total_frames, todo.len());
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let first_error: Mutex<Option<Error>> = Mutex::new(None);
    let summary_lock = Mutex::new(summary);
    let workers = opts.jobs.max(1).min(todo.len());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                let pool = match rayon::ThreadPoolBuilder::new()
                    .num_threads(opts.threads_per_run.max(1))
                    .build()
                {
                    Ok(p) => p,
                    Err(e) => {
                        stop.store(true, Ordering::SeqCst);
                        let mut slot = first_error.lock().expect("no poisoning");
                        slot.get_or_insert(Error::Other(format!("cannot start threads: {e}")));
                        return;
                    }
                };
                loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let t = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&i) = todo.get(t) else { break };
                    let key = grid[i];
                    let spec = scenario.spec(&key);
                    let res = execute(out, &key, &spec, &records[i], runner, &pool, &|d| {
                        bar.inc(d)
                    });
                    match res {
                        Ok(row) => {
                            let mut sum = summary_lock.lock().expect("no poisoning");
                            sum[i] = row;
                            let w = write_summary(out, shared, &mut sum);
                            drop(sum);
                            let n = finished.fetch_add(1, Ordering::SeqCst) + 1;
                            bar.set_message(format!("runs {n}/{}", todo.len()));
                            if let Err(e) = w {
                                stop.store(true, Ordering::SeqCst);
                                first_error.lock().expect("no poisoning").get_or_insert(e);
                            }
                        }
                        Err(e) => {
                            stop.store(true, Ordering::SeqCst);
                            first_error
                                .lock()
                                .expect("no poisoning")
                                .get_or_insert(Error::Other(format!(
                                    "run {key}: {e}; finished runs are kept in {}: fix the cause and rerun with --resume",
                                    out.display()
                                )));
                        }
                    }
                }
            });
        }
    });
    bar.finish_and_clear();
    let summary = summary_lock.into_inner().expect("no poisoning");
    if let Some(e) = first_error.into_inner().expect("no poisoning") {
        return Err(e);
    }
    let done = summary.iter().filter(|r| r.is_done()).count();
    Ok(Outcome {
        grid: grid.len(),
        in_shard: in_shard.len(),
        ran: todo.len(),
        skipped: kept,
        redone,
        done,
    })
}

/// Refuses an output directory that holds another scenario (unless `--force`) or that is not
/// a reproduce directory at all.
fn check_directory(scenario: &Scenario, opts: &ReproduceOptions) -> Result<()> {
    let out = &opts.out;
    let copy = out.join(files::SCENARIO);
    if copy.exists() {
        let old = Scenario::load(&copy).map_err(|e| {
            Error::Other(format!(
                "{e}\n{} is the copy of the scenario the results in {} belong to and it is damaged: restore it, or choose another -o DIR",
                copy.display(),
                out.display()
            ))
        })?;
        let (a, b) = (old.identity(), scenario.identity());
        if a != b && !opts.force {
            let diff = first_difference(&a, &b).unwrap_or_default();
            return Err(Error::Usage(format!(
                "{} holds results of a different scenario ({}; {diff} there vs in {}): \
                 choose another -o DIR, or pass --force to adopt the new scenario there \
                 (runs whose settings are unchanged are kept, the others are redone)",
                out.display(),
                copy.display(),
                opts.scenario.display()
            )));
        }
        return Ok(());
    }
    if let Ok(entries) = std::fs::read_dir(out) {
        // Another shard starting in the same directory leaves only these before its copy of
        // the scenario lands.
        let transient = |n: &str| {
            n == ".lock"
                || n.starts_with(".rewardbias-probe.")
                || n.starts_with('.') && n.ends_with(".tmp")
        };
        let mut entries = entries
            .filter_map(|e| e.ok())
            .filter(|e| !transient(&e.file_name().to_string_lossy()));
        if entries.next().is_some() {
            return Err(Error::Usage(format!(
                "{} is not empty and has no {}, so it is not a reproduce directory: choose a new or empty -o DIR",
                out.display(),
                files::SCENARIO
            )));
        }
    }
    Ok(())
}

/// What a run directory holds.
enum RunState {
    /// Finished, with a marker equal to the run's record, and readable files.
    Done(SummaryRow),
    /// Something, but not a trustworthy finished run (no marker, another record, damage).
    Partial,
    /// Nothing yet.
    Absent,
}

fn record(s: &Scenario, k: &RunKey, runner: &str) -> RunRecord {
    let spec = s.spec(k);
    RunRecord {
        runner: runner.to_string(),
        env: k.env.short_name().to_string(),
        variant: spec.variant.name().to_string(),
        reward: k.row.name().to_string(),
        seed: k.seed,
        demo_episodes: spec.demo_episodes,
        eval_episodes: spec.eval_episodes,
        config: spec.config,
    }
}

fn marker_text(r: &RunRecord) -> String {
    serde_json::to_string_pretty(r).expect("a record serialises") + "\n"
}

fn run_state(out: &Path, key: &RunKey, rec: &RunRecord) -> RunState {
    let dir = out.join(key.rel_dir());
    if !dir.exists() {
        return RunState::Absent;
    }
    let marker = std::fs::read_to_string(dir.join(files::DONE)).ok();
    let ok = marker
        .and_then(|m| serde_json::from_str::<RunRecord>(&m).ok())
        .is_some_and(|m| &m == rec);
    if !ok {
        return RunState::Partial;
    }
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).ok();
    match (read(files::CURVE), read(files::EVAL)) {
        (Some(c), Some(e)) => match summary_row(key, &c, &e, &dir) {
            Ok(row) => RunState::Done(row),
            Err(_) => RunState::Partial,
        },
        _ => RunState::Partial,
    }
}

/// Trains one run and writes its directory; returns its summary row (computed from the
/// files' text, exactly as a later `--resume` would read it).
fn execute(
    out: &Path,
    key: &RunKey,
    spec: &RunSpec,
    rec: &RunRecord,
    runner: &Runner<'_>,
    pool: &rayon::ThreadPool,
    on_frames: &(dyn Fn(u64) + Sync),
) -> Result<SummaryRow> {
    let dir = out.join(key.rel_dir());
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    // The marker goes first: from here on the directory is an unfinished run.
    match std::fs::remove_file(dir.join(files::DONE)) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(Error::io(dir.join(files::DONE), e)),
    }
    remove_temp_files(&dir);

    let start = Instant::now();
    let mut last = 0u64;
    let mut cb = |u: &UpdateStats| {
        on_frames(u.frames.saturating_sub(last));
        last = u.frames;
    };
    let output = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        pool.install(|| runner(spec, &mut cb))
    }))
    .map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Error::Other(format!("the learner panicked: {msg}"))
    })??;
    let wall = start.elapsed().as_secs_f64();

    if output.evals.len() != spec.eval_episodes.len() || output.curve.is_empty() {
        return Err(Error::Other(format!(
            "the learner returned {} update rows and {} evaluations, expected at least one row and {}",
            output.curve.len(),
            output.evals.len(),
            spec.eval_episodes.len()
        )));
    }
    let curve_text = csv::curve(&output.curve);
    let evals: Vec<EvalRow> = ["protocol", "large"]
        .iter()
        .zip(&output.evals)
        .map(|(name, e)| eval_row(name, e))
        .collect();
    let eval_text = csv::rows(&evals);
    let lastu = output.curve.last().expect("checked non-empty");
    let timing = TimingRow {
        updates: lastu.update,
        frames: lastu.frames,
        train_fps: lastu.fps,
        train_seconds: if lastu.fps > 0.0 {
            lastu.frames as f64 / lastu.fps
        } else {
            0.0
        },
        wall_seconds: wall,
        threads: pool.current_num_threads(),
    };
    csv::write(&dir.join(files::CURVE), &curve_text)?;
    csv::write(&dir.join(files::EVAL), &eval_text)?;
    csv::write(&dir.join(files::TIMING), &csv::rows(&[timing]))?;
    let row = summary_row(key, &curve_text, &eval_text, &dir)?;
    csv::write(&dir.join(files::DONE), &marker_text(rec))?;
    Ok(row)
}

fn remove_temp_files(dir: &Path) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// The `eval.csv` row of one evaluation.
pub fn eval_row(name: &str, e: &Evaluation) -> EvalRow {
    let n = e.returns.len().max(1) as f64;
    let mean = e.returns.iter().sum::<f64>() / n;
    let var = e
        .returns
        .iter()
        .map(|r| (r - mean) * (r - mean))
        .sum::<f64>()
        / n;
    EvalRow {
        eval: name.to_string(),
        episodes: e.episodes,
        successes: e.successes,
        success_rate: e.success_rate,
        mean_return: e.mean_return,
        std_return: var.sqrt(),
    }
}

/// The summary row of a finished run, from the text of its `curve.csv` and `eval.csv`.
pub fn summary_row(key: &RunKey, curve: &str, eval: &str, dir: &Path) -> Result<SummaryRow> {
    let eval_path = dir.join(files::EVAL);
    let curve_path = dir.join(files::CURVE);
    let evals: Vec<EvalRow> = csv::read_rows(eval, &eval_path)?;
    let find = |name: &str| {
        evals.iter().find(|e| e.eval == name).ok_or_else(|| Error::Malformed {
            path: eval_path.clone(),
            line: 1,
            field: "eval".into(),
            message: format!("no `{name}` evaluation row: rerun this run (delete its done.json, then --resume)"),
        })
    };
    let (p, l) = (find("protocol")?, find("large")?);
    let t = csv::Table::parse(curve, &curve_path)?;
    let last = t.records().last().ok_or_else(|| Error::Malformed {
        path: curve_path.clone(),
        line: 1,
        field: "(rows)".into(),
        message: "no update rows: rerun this run (delete its done.json, then --resume)".into(),
    })?;
    let col = |name: &str| -> Result<&str> { Ok(&last[t.column(name, &curve_path)?]) };
    let wil = stats::wilson(l.successes, l.episodes, stats::Z95);
    let mut row = SummaryRow::pending(key.env.short_name(), key.row.name(), key.seed);
    row.status = "done".into();
    row.frames = col("frames")?.parse().ok();
    row.updates = col("update")?.parse().ok();
    row.protocol_episodes = Some(p.episodes);
    row.protocol_successes = Some(p.successes);
    row.protocol_rate = Some(p.success_rate);
    row.large_episodes = Some(l.episodes);
    row.large_successes = Some(l.successes);
    row.large_rate = Some(l.success_rate);
    row.large_wilson_lo = wil.map(|w| w.0);
    row.large_wilson_hi = wil.map(|w| w.1);
    row.large_mean_return = Some(l.mean_return);
    row.final_train_success_rate = csv::opt_f64(col("success_rate")?);
    row.final_d_expert = csv::opt_f64(col("d_expert")?);
    row.final_d_learner = csv::opt_f64(col("d_learner")?);
    Ok(row)
}

/// Rewrites summary.csv under the directory's lock, first taking in the runs other shards
/// sharing `out` have finished since (their markers on disk), so that whichever shard writes
/// last writes every finished run: the union of concurrent shards equals one unsharded run.
fn write_summary(
    out: &Path,
    (grid, records): (&[RunKey], &[RunRecord]),
    rows: &mut [SummaryRow],
) -> Result<()> {
    crate::atomic::locked(out, || {
        for ((row, key), rec) in rows.iter_mut().zip(grid).zip(records) {
            if !row.is_done() {
                if let RunState::Done(r) = run_state(out, key, rec) {
                    *row = r;
                }
            }
        }
        crate::atomic::remove_stale_temporaries_here(out)?;
        csv::write(&out.join(files::SUMMARY), &csv::rows(rows))
    })
}

fn progress_bar(show: bool, frames: u64, runs: usize) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(frames),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "[{elapsed_precise}] {bar:30} {msg} · {human_pos}/{human_len} frames · {fps} · ETA {eta}",
        )
        .expect("a valid template")
        .with_key(
            "fps",
            |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0} frames/s", s.per_sec());
            },
        ),
    );
    bar.set_message(format!("runs 0/{runs}"));
    bar
}
