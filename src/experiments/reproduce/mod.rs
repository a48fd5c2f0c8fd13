//! `rewardbias reproduce`: every run of a scenario, in parallel, written atomically per run,
//! resumable and shardable.
//!
//! Each run's files are written to temporary names and renamed ([`crate::fsutil`]); its marker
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

use super::run_files::{self, files, RunRecord, SummaryRow, TimingRow};
use super::scenario::{first_difference, RunKey, Scenario, Shard};
use crate::error::{Error, Result};
use crate::gail::minigrid::{RunOutput, RunSpec};
use crate::gail::UpdateStats;

pub mod command;

/// What `reproduce` was asked to do: the validated command line ([`command::Args::options`]).
#[derive(Clone, Debug)]
pub struct Options {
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

impl Outcome {
    /// The summary `rewardbias reproduce` prints on stderr, with the next command once the
    /// grid is complete.
    pub fn describe(&self, opts: &Options) -> String {
        let mut s = format!(
            "reproduce: shard {} has {} of the grid's {} runs: ran {}, skipped {} finished (of the ran, {} redone after an interruption or change); {} of {} runs of the grid are finished; summary in {}",
            opts.shard,
            self.in_shard,
            self.grid,
            self.ran,
            self.skipped,
            self.redone,
            self.done,
            self.grid,
            opts.out.join(files::SUMMARY).display()
        );
        if self.done == self.grid {
            s.push_str(&format!(
                "\nnext: rewardbias report {} -o RESULTS.md",
                opts.out.display()
            ));
        }
        s
    }
}

/// The learner: one run, calling the callback after every PPO update.
pub type Runner<'a> =
    dyn Fn(&RunSpec, &mut dyn FnMut(&UpdateStats)) -> Result<RunOutput> + Sync + 'a;

/// Runs the scenario with the real learner, [`crate::gail::minigrid::run`].
pub fn reproduce(opts: &Options) -> Result<Outcome> {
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
pub fn reproduce_with(opts: &Options, runner_name: &str, runner: &Runner<'_>) -> Result<Outcome> {
    let text = std::fs::read_to_string(&opts.scenario).map_err(|e| Error::io(&opts.scenario, e))?;
    let scenario = Scenario::parse(&text, &opts.scenario)?;
    let out = &opts.out;
    check_directory(&scenario, opts)?;

    let grid = scenario.runs();
    let records: Vec<RunRecord> = grid
        .iter()
        .map(|k| RunRecord::new(runner_name, &scenario.spec(k)))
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

    prepare_directory(opts, &text, &grid, &states, &in_shard)?;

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
    let work = Work {
        out,
        scenario: &scenario,
        grid: &grid,
        records: &records,
        todo: &todo,
        runner,
        threads_per_run: opts.threads_per_run,
    };
    let summary = train_all(&work, opts.jobs, summary, &bar);
    bar.finish_and_clear();
    let summary = summary?;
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

/// Makes `opts.out` ready for this shard's runs: writable, without the temporary files of
/// interrupted writers, holding the copy of the scenario (`text`).
fn prepare_directory(
    opts: &Options,
    text: &str,
    grid: &[RunKey],
    states: &[RunState],
    in_shard: &[usize],
) -> Result<()> {
    crate::fsutil::check_writable(&opts.out.join(files::SUMMARY))?;
    // An interrupted writer leaves its temporary file behind; no reader trusts one, so clear
    // them before running, so that a resumed directory equals an uninterrupted one. Other
    // shards may be writing in `out` at the same time: clear only this shard's unfinished
    // runs, and the shared files' under the lock (see `write_summary`).
    for &i in in_shard {
        if !matches!(states[i], RunState::Done(_)) {
            crate::fsutil::remove_stale_temporaries(&opts.out.join(grid[i].rel_dir()))?;
        }
    }
    let copy = format!(
        "# Copy of {} made by `rewardbias reproduce`: the results in this directory belong to it.\n{text}",
        opts.scenario.display()
    );
    crate::fsutil::locked(&opts.out, || {
        crate::fsutil::remove_stale_temporaries_here(&opts.out)?;
        crate::fsutil::write(&opts.out.join(files::SCENARIO), copy.as_bytes())
    })?;
    Ok(())
}

/// What every worker of [`train_all`] reads.
struct Work<'a> {
    out: &'a Path,
    scenario: &'a Scenario,
    grid: &'a [RunKey],
    records: &'a [RunRecord],
    /// The grid indices to train, in the order workers take them.
    todo: &'a [usize],
    runner: &'a Runner<'a>,
    threads_per_run: usize,
}

/// What the workers of [`train_all`] share while they run.
struct Shared {
    next: AtomicUsize,
    finished: AtomicUsize,
    stop: AtomicBool,
    first_error: Mutex<Option<Error>>,
    summary: Mutex<Vec<SummaryRow>>,
}

impl Shared {
    /// Stops every worker after its current run; the first error is the one reported.
    fn fail(&self, e: Error) {
        self.stop.store(true, Ordering::SeqCst);
        self.first_error
            .lock()
            .expect("no poisoning")
            .get_or_insert(e);
    }
}

/// Trains `work.todo` on `jobs` worker threads (each with its own rayon pool), each finished
/// run's row put into `summary` and the file rewritten; returns the summary, or the first
/// error (the workers stop after their current run).
fn train_all(
    work: &Work<'_>,
    jobs: usize,
    summary: Vec<SummaryRow>,
    bar: &indicatif::ProgressBar,
) -> Result<Vec<SummaryRow>> {
    let shared = Shared {
        next: AtomicUsize::new(0),
        finished: AtomicUsize::new(0),
        stop: AtomicBool::new(false),
        first_error: Mutex::new(None),
        summary: Mutex::new(summary),
    };
    let workers = jobs.max(1).min(work.todo.len());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| worker(work, &shared, bar));
        }
    });
    let summary = shared.summary.into_inner().expect("no poisoning");
    match shared.first_error.into_inner().expect("no poisoning") {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}

/// One worker of [`train_all`]: takes the next run until none is left or another failed.
fn worker(work: &Work<'_>, shared: &Shared, bar: &indicatif::ProgressBar) {
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(work.threads_per_run.max(1))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            shared.fail(Error::Other(format!("cannot start threads: {e}")));
            return;
        }
    };
    let out = work.out;
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            break;
        }
        let t = shared.next.fetch_add(1, Ordering::SeqCst);
        let Some(&i) = work.todo.get(t) else { break };
        let key = work.grid[i];
        let spec = work.scenario.spec(&key);
        let res = execute(
            out,
            &key,
            &spec,
            &work.records[i],
            work.runner,
            &pool,
            &|d| bar.inc(d),
        );
        match res {
            Ok(row) => {
                let mut sum = shared.summary.lock().expect("no poisoning");
                sum[i] = row;
                let w = write_summary(out, (work.grid, work.records), &mut sum);
                drop(sum);
                let n = shared.finished.fetch_add(1, Ordering::SeqCst) + 1;
                bar.set_message(format!("runs {n}/{}", work.todo.len()));
                if let Err(e) = w {
                    shared.fail(e);
                }
            }
            Err(e) => shared.fail(Error::Other(format!(
                "run {key}: {e}; finished runs are kept in {}: fix the cause and rerun with --resume",
                out.display()
            ))),
        }
    }
}

/// Refuses an output directory that holds another scenario (unless `--force`) or that is not
/// a reproduce directory at all.
fn check_directory(scenario: &Scenario, opts: &Options) -> Result<()> {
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

fn run_state(out: &Path, key: &RunKey, rec: &RunRecord) -> RunState {
    let dir = out.join(key.rel_dir());
    if !dir.exists() {
        return RunState::Absent;
    }
    match run_files::finished_run(&dir, key, rec) {
        Some(row) => RunState::Done(row),
        None => RunState::Partial,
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
    run_files::begin_reproduced_run(&dir)?;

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
    run_files::finish_reproduced_run(&dir, key, spec, &output, &timing, rec)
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

/// Rewrites summary.csv under the directory's lock, first taking in the runs other shards
/// sharing `out` have finished since (their markers on disk), so that whichever shard writes
/// last writes every finished run: the union of concurrent shards equals one unsharded run.
fn write_summary(
    out: &Path,
    (grid, records): (&[RunKey], &[RunRecord]),
    rows: &mut [SummaryRow],
) -> Result<()> {
    crate::fsutil::locked(out, || {
        for ((row, key), rec) in rows.iter_mut().zip(grid).zip(records) {
            if !row.is_done() {
                if let RunState::Done(r) = run_state(out, key, rec) {
                    *row = r;
                }
            }
        }
        crate::fsutil::remove_stale_temporaries_here(out)?;
        run_files::write_summary(out, rows)
    })
}
