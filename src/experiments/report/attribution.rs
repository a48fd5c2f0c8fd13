//! The attribution section and its plots, from the committed `diagnose` output
//! (`DIR/diagnose.json`, written by `rewardbias diagnose DIR --format json -o
//! DIR/diagnose.json`): per cell (env x GAIL reward row) the attribution of each seed's final
//! checkpoint, every cell where the oracle prediction (`verify.csv`'s `success_min`) and the
//! learner's exact success differ by 0.5 or more, and per env one SVG over training with the
//! learner's exact success and the success of the optimum under its learned reward.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;

use super::super::plots::{self, BandPoint, Series};
use super::super::scenario::Row;
use super::model::{env_title, ReportData};
use crate::envs::EnvKind;
use crate::error::{Error, Result};

/// The diagnose output's file name inside the reproduce directory.
pub const FILE: &str = "diagnose.json";

/// What the report reads of one checkpoint.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct CheckpointIn {
    /// Frames consumed.
    pub frames: u64,
    /// The learner's exact success probability.
    pub learner_success: f64,
    /// The infinite-horizon optimum under the learned reward.
    pub optimum: OptimumIn,
    /// The optimum within the episode's step limit (`null` in outputs of versions that
    /// computed it only on request).
    #[serde(default)]
    pub optimum_episode: Option<OptimumIn>,
    /// `biased`, `optimisation`, `not-converged` or `ok`.
    pub attribution: String,
    /// Mean learned D over the expert's state-action pairs.
    pub d_expert: f64,
    /// Mean learned D over the pairs of the oracle's witness loop (none when the oracle's
    /// optimum does not loop).
    #[serde(default)]
    pub d_oracle_loop: Option<f64>,
}

/// The optimum's success range.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct OptimumIn {
    /// Success of the worst optimal policy.
    pub success_min: f64,
    /// ... of the best.
    pub success_max: f64,
}

/// What the report reads of one run.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct RunIn {
    /// The env's short name.
    pub env: String,
    /// The reward row.
    pub reward: String,
    /// The seed.
    pub seed: u64,
    /// The final checkpoint's attribution.
    pub attribution: String,
    /// In update order.
    pub checkpoints: Vec<CheckpointIn>,
}

/// The diagnose output as the report reads it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct DiagnosisIn {
    /// The optimum's guarantee.
    pub guarantee: String,
    /// The runs.
    pub runs: Vec<RunIn>,
}

const ATTRIBUTIONS: [&str; 4] = ["biased", "optimisation", "not-converged", "ok"];

/// Reads `DIR/diagnose.json`: `Ok(None)` when it is missing.
///
/// # Errors
/// Unreadable or malformed (naming the file, line and field).
pub fn load(dir: &Path) -> Result<Option<DiagnosisIn>> {
    let p = dir.join(FILE);
    let text = match std::fs::read_to_string(&p) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&p, e)),
    };
    parse(&text, &p).map(Some)
}

/// Parses diagnose JSON read from `path`.
///
/// # Errors
/// Malformed JSON, a missing or mistyped field, an unknown attribution, a run without
/// checkpoints: one error naming the file, line and field.
pub fn parse(text: &str, path: &Path) -> Result<DiagnosisIn> {
    let fix = format!(
        "regenerate it with `rewardbias diagnose DIR --format json -o {}`",
        path.display()
    );
    let d: DiagnosisIn = serde_json::from_str(text).map_err(|e| {
        let msg = e.to_string();
        // serde names the offending field in its message ("missing field `x`", "invalid
        // type ... expected ..."); keep the first backquoted name as the field.
        let field = msg
            .split('`')
            .nth(1)
            .map_or("(document)".to_string(), str::to_string);
        Error::Malformed {
            path: path.to_path_buf(),
            line: e.line(),
            field,
            message: format!("{msg}: {fix}"),
        }
    })?;
    for (i, r) in d.runs.iter().enumerate() {
        let bad = |field: String, message: String| Error::Malformed {
            path: path.to_path_buf(),
            line: 1,
            field,
            message: format!("{message}: {fix}"),
        };
        if !ATTRIBUTIONS.contains(&r.attribution.as_str()) {
            return Err(bad(
                format!("runs[{i}].attribution"),
                format!("unknown attribution `{}`", r.attribution),
            ));
        }
        if r.checkpoints.is_empty() {
            return Err(bad(
                format!("runs[{i}].checkpoints"),
                "a run without checkpoints".into(),
            ));
        }
        for (j, c) in r.checkpoints.iter().enumerate() {
            for (name, v) in [
                ("learner_success", c.learner_success),
                ("optimum.success_min", c.optimum.success_min),
            ] {
                if !(0.0..=1.0).contains(&v) {
                    return Err(bad(
                        format!("runs[{i}].checkpoints[{j}].{name}"),
                        format!("{v} is not a probability"),
                    ));
                }
            }
        }
    }
    Ok(d)
}

/// The GAIL rows of the report (the table's rows without the env-reward baseline).
fn gail_rows(d: &ReportData) -> Vec<Row> {
    d.rows()
        .into_iter()
        .filter(|r| r.reward().is_some())
        .collect()
}

fn runs_of<'a>(diag: &'a DiagnosisIn, env: EnvKind, row: Row) -> Vec<&'a RunIn> {
    let mut v: Vec<&RunIn> = diag
        .runs
        .iter()
        .filter(|r| r.env == env.short_name() && r.reward == row.name())
        .collect();
    v.sort_by_key(|r| r.seed);
    v
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// The section's Markdown.
pub fn section(o: &mut String, d: &ReportData, dir: &str, cols: &[EnvKind]) {
    let _ = writeln!(o, "### Attribution: the optimum under the learned reward\n");
    let Some(diag) = &d.diagnosis else {
        let _ = writeln!(
            o,
            "No `{FILE}` in the results directory: run `rewardbias diagnose DIR --format json -o DIR/{FILE}` \
             and re-run `report` to fill this section.\n"
        );
        return;
    };
    let _ = writeln!(
        o,
        "From `{FILE}` (`rewardbias diagnose`, guarantee `{}`): each run's final checkpoint, solved exactly \
         under its own learned reward. Per seed: `biased` (neither the optimum nor the learner succeeds, \
         success >= 1/2; the optimum's worst optimal policy), `optimisation` (the optimum succeeds, the \
         learner does not), `not-converged` (the learner succeeds although the optimum does not), `ok` \
         (both). A cell counts its seeds per attribution.\n",
        diag.guarantee
    );
    let rows = gail_rows(d);
    super::sections::header(o, cols);
    for &row in &rows {
        let _ = write!(o, "| {} |", row.label());
        for &env in cols {
            let runs = runs_of(diag, env, row);
            if runs.is_empty() {
                let _ = write!(o, " (no diagnosis) |");
                continue;
            }
            let mut counts: BTreeMap<usize, usize> = BTreeMap::new();
            for r in &runs {
                let k = ATTRIBUTIONS
                    .iter()
                    .position(|a| *a == r.attribution)
                    .unwrap_or(0);
                *counts.entry(k).or_default() += 1;
            }
            let text: Vec<String> = counts
                .iter()
                .map(|(k, n)| format!("{} {n}", ATTRIBUTIONS[*k]))
                .collect();
            let _ = write!(o, " {} |", text.join(", "));
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(o);
    loop_vs_expert(o, diag, &rows, cols);
    disagreements(o, d, diag, &rows, cols);
    let _ = writeln!(
        o,
        "Over training (x: frames at each checkpoint, DAC padding included), per env and reward row, \
         two series: `<row> learner`, the learner's exact success, and `<row> optimum`, the success \
         (`success_min`) of the optimum under the reward it had learned by then; mean over seeds \
         (line) and min–max over seeds (band).\n"
    );
    for &env in cols {
        let _ = writeln!(
            o,
            "![attribution, {}]({dir}/plots/{})\n",
            env_title(env),
            plot_name(env)
        );
    }
}

/// The direct test of "a learned D is low on the oracle's loop": mean D on the pairs of the
/// oracle's witness loop against mean D on the expert's pairs, final checkpoint, mean over
/// seeds; only the rows whose oracle optimum loops have a loop to score.
fn loop_vs_expert(o: &mut String, diag: &DiagnosisIn, rows: &[Row], cols: &[EnvKind]) {
    let _ = writeln!(
        o,
        "Learned D on the oracle's witness loop against learned D on the expert's pairs (final \
         checkpoint, mean over seeds, `d_oracle_loop` / `d_expert` of `{FILE}`); a row whose oracle \
         optimum does not loop has no loop to score (—):\n"
    );
    super::sections::header(o, cols);
    for &row in rows {
        let _ = write!(o, "| {} |", row.label());
        for &env in cols {
            let runs = runs_of(diag, env, row);
            let finals: Vec<&CheckpointIn> =
                runs.iter().filter_map(|r| r.checkpoints.last()).collect();
            let expert = mean(finals.iter().map(|c| c.d_expert));
            let on_loop = mean(finals.iter().filter_map(|c| c.d_oracle_loop));
            let _ = match (on_loop, expert) {
                (Some(l), Some(e)) => write!(o, " loop {l:.3} / expert {e:.3} |"),
                (None, Some(e)) => write!(o, " — / expert {e:.3} |"),
                _ => write!(o, " (no diagnosis) |"),
            };
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(o);
}

/// Every cell where the oracle prediction and the learner's success differ by >= 0.5.
fn disagreements(
    o: &mut String,
    d: &ReportData,
    diag: &DiagnosisIn,
    rows: &[Row],
    cols: &[EnvKind],
) {
    let Some(v) = &d.verify else {
        let _ = writeln!(
            o,
            "No `verify.csv`: the cells where the oracle prediction and the learner disagree cannot be listed.\n"
        );
        return;
    };
    let mut lines = Vec::new();
    for &row in rows {
        let Some(reward) = row.reward() else { continue };
        for &env in cols {
            let Some(cell) = v.cells.get(&(reward, env)) else {
                continue;
            };
            let runs = runs_of(diag, env, row);
            let last = |r: &&RunIn| r.checkpoints.last().map(|c| c.learner_success);
            let Some(learner) = mean(runs.iter().filter_map(last)) else {
                continue;
            };
            if (cell.success_min - learner).abs() >= 0.5 {
                let per_seed: Vec<String> = runs
                    .iter()
                    .map(|r| {
                        let c = r.checkpoints.last().expect("checked on load");
                        let episode = c.optimum_episode.as_ref().map_or(String::new(), |e| {
                            format!(", episode optimum {:.3}", e.success_min)
                        });
                        format!(
                            "seed {}: {} (optimum {:.3}{episode}, learner {:.3})",
                            r.seed, r.attribution, c.optimum.success_min, c.learner_success
                        )
                    })
                    .collect();
                lines.push(format!(
                    "| {} | {} | {:.3} | {:.3} | {} |",
                    env_title(env),
                    row.label(),
                    cell.success_min,
                    learner,
                    per_seed.join("; ")
                ));
            }
        }
    }
    if lines.is_empty() {
        let _ = writeln!(
            o,
            "No cell where the oracle prediction (`verify.csv`) and the learner's exact success differ by 0.5 or more.\n"
        );
        return;
    }
    let has_episode = diag
        .runs
        .iter()
        .any(|r| r.checkpoints.iter().any(|c| c.optimum_episode.is_some()));
    let episode_note = if has_episode {
        " (optimum: `success_min` under the learned reward, infinite horizon; episode optimum: the \
         same within the episode's step limit, the horizon the learner faces)"
    } else {
        ""
    };
    let _ = writeln!(
        o,
        "Cells where the oracle prediction (`verify.csv`'s `success_min`) and the learner's exact success at \
         its final checkpoint (mean over seeds) differ by 0.5 or more, with the measured attribution{episode_note}:\n"
    );
    let _ = writeln!(
        o,
        "| env | reward | oracle | learner | attribution per seed |\n|---|---|---|---|---|"
    );
    for l in lines {
        let _ = writeln!(o, "{l}");
    }
    let _ = writeln!(o);
}

/// `attribution-<env>.svg`.
pub fn plot_name(env: EnvKind) -> String {
    format!("attribution-{}.svg", env.short_name())
}

fn band(points: &[Vec<(f64, f64)>]) -> Vec<BandPoint> {
    let len = points.iter().map(Vec::len).max().unwrap_or(0);
    (0..len)
        .filter_map(|u| {
            let vals: Vec<(f64, f64)> = points.iter().filter_map(|p| p.get(u).copied()).collect();
            let x = mean(vals.iter().map(|v| v.0))?;
            let y = mean(vals.iter().map(|v| v.1))?;
            let lo = vals.iter().map(|v| v.1).fold(f64::INFINITY, f64::min);
            let hi = vals.iter().map(|v| v.1).fold(f64::NEG_INFINITY, f64::max);
            Some(BandPoint { x, mean: y, lo, hi })
        })
        .collect()
}

/// One SVG per env (none without `diagnose.json`): per reward row a pair of series, the
/// learner's exact success and the optimum's `success_min`, over frames.
///
/// # Errors
/// The plot writer's.
pub fn plots(d: &ReportData, cols: &[EnvKind]) -> Result<Vec<(String, String)>> {
    let Some(diag) = &d.diagnosis else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for &env in cols {
        let mut series = Vec::new();
        let mut x_max = 1.0f64;
        for row in gail_rows(d) {
            let runs = runs_of(diag, env, row);
            if runs.is_empty() {
                continue;
            }
            let pts = |f: &dyn Fn(&CheckpointIn) -> f64| -> Vec<Vec<(f64, f64)>> {
                runs.iter()
                    .map(|r| {
                        r.checkpoints
                            .iter()
                            .map(|c| (c.frames as f64, f(c)))
                            .collect()
                    })
                    .collect()
            };
            let learner = band(&pts(&|c| c.learner_success));
            let optimum = band(&pts(&|c| c.optimum.success_min));
            x_max = learner.iter().map(|p| p.x).fold(x_max, f64::max);
            series.push(Series {
                label: format!("{} learner", row.label()),
                points: learner,
            });
            series.push(Series {
                label: format!("{} optimum", row.label()),
                points: optimum,
            });
        }
        let title = format!(
            "{}: learner vs optimum of its learned reward (exact)",
            env_title(env)
        );
        let svg = plots::learning_curves(&title, "success probability", x_max, &series)?;
        out.push((plot_name(env), svg));
    }
    Ok(out)
}
