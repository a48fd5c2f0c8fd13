//! The files of a run directory and of a reproduce directory: their names, their row types,
//! their writers and the completion record. `rewardbias train -o DIR` and `reproduce` both
//! write through this module, so the same run gives the same bytes; a field added to a run's
//! record (`done.json`, `config.toml`) goes here and nowhere else.
//!
//! A run written by `train -o DIR`:
//! - `curve.csv`: one row per PPO update, the columns of [`UpdateStats`] in declaration order
//!   except `fps` (each documented there); an undefined value (no finished episode, no
//!   discriminator) is an empty cell. A deterministic function of config and seed.
//! - `timing.csv`: `update,frames,fps`, the only machine-dependent numbers.
//! - `eval.csv`: [`EvalRow`], one row per evaluation size (in the order of
//!   `RunSpec::eval_episodes`).
//! - `checkpoints/`: the weights at K + 1 updates ([`checkpoints`], docs/checkpoints.md).
//! - `config.toml`: the resolved run ([`RunSettings`], in its TOML spelling).
//! - `done.json`: the completion record ([`RunRecord`]: the run's [`RunSettings`], the crate
//!   version, the git commit and the runner), written last.
//!
//! A run written by `reproduce` (`runs/<env>/<reward>/seed<S>/`): the same `curve.csv`,
//! `eval.csv`, `checkpoints/` and `done.json` (same schema, written last), and a one-row
//! `timing.csv` ([`TimingRow`]). The directory around the runs holds `summary.csv`
//! ([`SummaryRow`]) and `scenario.toml`.
//!
//! Floats are written in Rust's shortest round-trip form, so the CSVs read back bit-exactly;
//! every row type is flat (no maps, no vectors in the CSV rows), so `csv::Writer::serialize`
//! works straight from the derive.

pub mod checkpoints;
mod record;

pub use record::{RunRecord, RunSettings};

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::export::csv;
use super::scenario::RunKey;
use super::stats;
use crate::error::{Error, Result};
use crate::gail::minigrid::{RunOutput, RunSpec};
use crate::gail::{Evaluation, UpdateStats};

/// File names inside a run directory and the reproduce directory around it.
pub mod files {
    /// The learning curve (one row per PPO update, no machine-dependent column).
    pub const CURVE: &str = "curve.csv";
    /// The final evaluations.
    pub const EVAL: &str = "eval.csv";
    /// Machine-dependent speed and time.
    pub const TIMING: &str = "timing.csv";
    /// The completion marker of a reproduced run, written last.
    pub const DONE: &str = "done.json";
    /// The resolved configuration of a `train -o` run, written last.
    pub const CONFIG: &str = "config.toml";
    /// One row per run of the grid.
    pub const SUMMARY: &str = "summary.csv";
    /// The copy of the scenario the directory belongs to.
    pub const SCENARIO: &str = "scenario.toml";
    /// Added by the user: `rewardbias verify --format csv > DIR/verify.csv`.
    pub const VERIFY: &str = "verify.csv";
    /// Added by the user: `rewardbias claims --format json -o DIR/claims.json`.
    pub const CLAIMS: &str = "claims.json";
    /// The plots' subdirectory, written by `report`.
    pub const PLOTS: &str = "plots";
}

/// Columns of `curve.csv`, in order: the fields of `UpdateStats` in declaration order
/// without `fps` (which goes to `timing.csv`). The last four were added later; a reader of
/// older runs finds only the first 18.
pub const CURVE_COLUMNS: [&str; 22] = [
    "update",
    "frames",
    "episodes",
    "env_return",
    "success_rate",
    "episode_length",
    "reward_mean",
    "d_expert",
    "d_learner",
    "disc_accuracy_expert",
    "disc_accuracy_learner",
    "disc_loss",
    "entropy",
    "approx_kl",
    "clipfrac",
    "value_loss",
    "policy_loss",
    "explained_variance",
    "reward_expert",
    "reward_learner",
    "real_frames",
    "padding_frames",
];

/// One row of a run's `eval.csv`: one evaluation of the final policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// `protocol` (the paper's: `eval_episodes[0]` trajectories per seed) or `large`
    /// (`eval_episodes[1]` per seed, for the Wilson interval).
    pub eval: String,
    /// Episodes played.
    pub episodes: u64,
    /// Episodes in which the env paid a positive reward.
    pub successes: u64,
    /// successes / episodes.
    pub success_rate: f64,
    /// Mean env return.
    pub mean_return: f64,
    /// Population standard deviation of the env return.
    pub std_return: f64,
}

/// The one row of a run's `timing.csv`: the machine-dependent numbers, kept apart so that
/// every other file is a deterministic function of the scenario and seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimingRow {
    /// PPO updates made.
    pub updates: u64,
    /// Frames consumed by training.
    pub frames: u64,
    /// Training frames per second (the learner's last `fps`: env + PPO + discriminator).
    pub train_fps: f64,
    /// Training seconds (frames / train_fps).
    pub train_seconds: f64,
    /// Wall seconds of the whole run: demonstrations, training and evaluations.
    pub wall_seconds: f64,
    /// Rayon threads the run had.
    pub threads: usize,
}

/// One row of `summary.csv`: one run of the grid, in grid order. Pending runs have only
/// `env`, `reward`, `seed` and `status`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// The env's short name.
    pub env: String,
    /// The row's name (a reward name or `env-reward`).
    pub reward: String,
    /// The seed.
    pub seed: u64,
    /// `done` or `pending`.
    pub status: String,
    /// Frames consumed by training.
    pub frames: Option<u64>,
    /// PPO updates made.
    pub updates: Option<u64>,
    /// Episodes of the protocol evaluation (the paper's 20 per seed).
    pub protocol_episodes: Option<u64>,
    /// Successes among them.
    pub protocol_successes: Option<u64>,
    /// Their success rate.
    pub protocol_rate: Option<f64>,
    /// Episodes of the large evaluation (1000 per seed).
    pub large_episodes: Option<u64>,
    /// Successes among them.
    pub large_successes: Option<u64>,
    /// Their success rate.
    pub large_rate: Option<f64>,
    /// 95% Wilson interval of `large_rate`, lower end.
    pub large_wilson_lo: Option<f64>,
    /// 95% Wilson interval of `large_rate`, upper end.
    pub large_wilson_hi: Option<f64>,
    /// Mean env return of the large evaluation.
    pub large_mean_return: Option<f64>,
    /// The last update's training success rate (episodes ended in its rollout).
    pub final_train_success_rate: Option<f64>,
    /// The last update's mean D on expert pairs.
    pub final_d_expert: Option<f64>,
    /// The last update's mean D on learner pairs.
    pub final_d_learner: Option<f64>,
}

impl SummaryRow {
    /// A run not finished yet.
    pub fn pending(env: &str, reward: &str, seed: u64) -> SummaryRow {
        SummaryRow {
            env: env.to_string(),
            reward: reward.to_string(),
            seed,
            status: "pending".into(),
            frames: None,
            updates: None,
            protocol_episodes: None,
            protocol_successes: None,
            protocol_rate: None,
            large_episodes: None,
            large_successes: None,
            large_rate: None,
            large_wilson_lo: None,
            large_wilson_hi: None,
            large_mean_return: None,
            final_train_success_rate: None,
            final_d_expert: None,
            final_d_learner: None,
        }
    }

    /// Whether the run finished.
    pub fn is_done(&self) -> bool {
        self.status == "done"
    }
}

/// The crate version the binary was built from.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit the binary was built from (`build.rs`; "unknown" outside a checkout).
pub const COMMIT: &str = env!("REWARDBIAS_COMMIT");

/// The runner name of the real learner (`crate::gail::minigrid::run`).
pub const REAL_RUNNER: &str = "gail";

/// What a record field missing from an older run's `done.json` reads as.
pub const UNKNOWN: &str = "unknown";

/// The numerics version of a run written before `done.json` recorded it.
pub const NUMERICS_BEFORE_FIELD: u32 = 1;

/// Refuses runs written with other numerics than this build's ([`crate::gail::NUMERICS`],
/// docs/performance.md "Issue 27: the numerics change"): `runs` are (run directory, numerics)
/// pairs. The error is one line naming the first runs and the fix.
pub fn check_numerics(runs: &[(std::path::PathBuf, u32)]) -> crate::error::Result<()> {
    let now = crate::gail::NUMERICS;
    let stale: Vec<&(std::path::PathBuf, u32)> = runs.iter().filter(|(_, n)| *n != now).collect();
    if stale.is_empty() {
        return Ok(());
    }
    let mut names: Vec<String> = stale
        .iter()
        .take(3)
        .map(|(d, n)| format!("{} (numerics {n})", d.display()))
        .collect();
    if stale.len() > 3 {
        names.push(format!("and {} more", stale.len() - 3));
    }
    let mixed = if stale.len() < runs.len() {
        "mixed with newer runs; "
    } else {
        ""
    };
    Err(crate::error::Error::Usage(format!(
        "{} of {} runs were written by an older learner, {mixed}this build's numerics are version {now}: {}; re-run them with `rewardbias reproduce SCENARIO -o DIR` at this build (tables never mix numerics versions)",
        stale.len(),
        runs.len(),
        names.join(", ")
    )))
}

/// `curve.csv` (module docs).
pub fn curve_csv(curve: &[UpdateStats]) -> String {
    csv::curve(curve)
}

/// The `timing.csv` of a `train -o` run: `update,frames,fps` per update.
pub fn train_timing_csv(curve: &[UpdateStats]) -> String {
    let mut s = String::from("update,frames,fps\n");
    for r in curve {
        s.push_str(&format!("{},{},{}\n", r.update, r.frames, r.fps));
    }
    s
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

/// `eval.csv`: `protocol` for the first evaluation, `large` for the second, `eval<k>` for
/// any further one.
pub fn eval_csv(evals: &[Evaluation]) -> String {
    let rows: Vec<EvalRow> = evals
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let name = match k {
                0 => "protocol".to_string(),
                1 => "large".to_string(),
                k => format!("eval{k}"),
            };
            eval_row(&name, e)
        })
        .collect();
    csv::rows(&rows)
}

/// Writes the files of a finished `train -o` run into `dir`, each atomically (`config.toml`
/// last, so its presence marks a complete run).
pub fn write_train_run(dir: &Path, spec: &RunSpec, out: &RunOutput) -> Result<()> {
    csv::write(&dir.join(files::CURVE), &curve_csv(&out.curve))?;
    csv::write(&dir.join(files::TIMING), &train_timing_csv(&out.curve))?;
    csv::write(&dir.join(files::EVAL), &eval_csv(&out.evals))?;
    write_checkpoints(dir, spec, out)?;
    csv::write(&dir.join(files::CONFIG), &RunSettings::of(spec).to_toml())?;
    csv::write(
        &dir.join(files::DONE),
        &RunRecord::new(REAL_RUNNER, spec).to_json(),
    )
}

fn write_checkpoints(dir: &Path, spec: &RunSpec, out: &RunOutput) -> Result<()> {
    if out.checkpoints.is_empty() {
        return Ok(());
    }
    checkpoints::write(dir, spec, &out.checkpoints, &out.curve)
}

/// Makes `dir` an unfinished reproduced run: creates it, removes its marker (first: from
/// here on the directory is not trusted) and any temporary file an interrupted writer left.
pub fn begin_reproduced_run(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    match std::fs::remove_file(dir.join(files::DONE)) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(Error::io(dir.join(files::DONE), e)),
    }
    // Best effort: a temporary file that cannot be removed is never read anyway.
    let _ = crate::fsutil::remove_stale_temporaries(dir);
    Ok(())
}

/// Writes the files of a finished reproduced run, the marker `rec` last, and returns its
/// summary row (computed from the files' text, exactly as a later `--resume` reads it).
pub fn finish_reproduced_run(
    dir: &Path,
    key: &RunKey,
    spec: &RunSpec,
    out: &RunOutput,
    timing: &TimingRow,
    rec: &RunRecord,
) -> Result<SummaryRow> {
    let curve_text = curve_csv(&out.curve);
    let eval_text = eval_csv(&out.evals);
    csv::write(&dir.join(files::CURVE), &curve_text)?;
    csv::write(&dir.join(files::EVAL), &eval_text)?;
    csv::write(&dir.join(files::TIMING), &csv::rows(&[timing]))?;
    write_checkpoints(dir, spec, out)?;
    let row = summary_row(key, &curve_text, &eval_text, dir)?;
    csv::write(&dir.join(files::DONE), &rec.to_json())?;
    Ok(row)
}

/// The summary row of a finished reproduced run in `dir` whose marker equals `rec`; `None`
/// when the marker is missing, different, or a file is unreadable.
pub fn finished_run(dir: &Path, key: &RunKey, rec: &RunRecord) -> Option<SummaryRow> {
    let marker = std::fs::read_to_string(dir.join(files::DONE)).ok()?;
    let m: RunRecord = serde_json::from_str(&marker).ok()?;
    if !m.same_run(rec) {
        return None;
    }
    // A run finished before checkpoints existed is redone.
    let index = dir.join(checkpoints::DIR).join(checkpoints::INDEX);
    if m.runner == REAL_RUNNER && !index.exists() {
        return None;
    }
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).ok();
    let (c, e) = (read(files::CURVE)?, read(files::EVAL)?);
    summary_row(key, &c, &e, dir).ok()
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

/// Rewrites the output directory's `summary.csv`.
pub fn write_summary(out: &Path, rows: &[SummaryRow]) -> Result<()> {
    csv::write(&out.join(files::SUMMARY), &csv::rows(rows))
}
