//! The attribution section and its plots, from the committed `diagnose` output
//! (`DIR/diagnose.json`, written by `rewardbias diagnose DIR --format json -o
//! DIR/diagnose.json`): per cell (env x GAIL reward row) the attribution of each seed's final
//! checkpoint, every cell where the oracle prediction (`verify.csv`'s `success_min`) and the
//! learner's exact success differ by 0.5 or more, and per env one SVG over training with the
//! learner's exact success and the success of the optimum under its learned reward.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::super::plots::{self, BandPoint, Series};
use super::super::scenario::Row;
use super::model::{env_title, ReportData};
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::experiments::diagnose::labels::ATTRIBUTIONS;
use crate::experiments::diagnose::{CheckpointReport, Diagnosis, LoopReward, RunReport};

/// The diagnose output's file name inside the reproduce directory.
pub const FILE: &str = "diagnose.json";

/// Reads `DIR/diagnose.json`: `Ok(None)` when it is missing.
///
/// # Errors
/// Unreadable or malformed (naming the file, line and field).
pub fn load(dir: &Path) -> Result<Option<Diagnosis>> {
    let p = dir.join(FILE);
    let text = match std::fs::read_to_string(&p) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&p, e)),
    };
    parse(&text, &p).map(Some)
}

/// Parses diagnose JSON read from `path` into the writer's own types (leniently where the
/// report does not need a field: [`crate::experiments::diagnose`]'s model docs).
///
/// # Errors
/// Malformed JSON, a missing or mistyped field, an unknown attribution, a run without
/// checkpoints: one error naming the file, line and field.
pub fn parse(text: &str, path: &Path) -> Result<Diagnosis> {
    let fix = format!(
        "regenerate it with `rewardbias diagnose DIR --format json -o {}`",
        path.display()
    );
    let d: Diagnosis = serde_json::from_str(text).map_err(|e| {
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
        if !ATTRIBUTIONS.contains(&r.attribution.as_ref()) {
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

fn runs_of<'a>(diag: &'a Diagnosis, env: EnvKind, row: Row) -> Vec<&'a RunReport> {
    let mut v: Vec<&RunReport> = diag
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
        "From `{FILE}` (`rewardbias diagnose`, guarantee `{}`): every checkpoint of every run, solved \
         exactly under its own learned reward, in the learner's horizon: the infinite-horizon \
         optimum's stationary policy run within the step limit, and the time-aware optimum within \
         the step limit (its worst optimal policy). A probability counts as success at >= 1/2 + {m} \
         and as failure at <= 1/2 - {m}; in between it is `mixed`. Per checkpoint: `biased` (the \
         optimum, in both horizons, and the learner fail), `optimisation` (the optimum succeeds, the \
         learner fails), `not-converged` (the learner succeeds although the optimum fails), `ok` \
         (both succeed), `horizon-dependent` (the optimum succeeds in one horizon and fails in the \
         other), `mixed` (a probability within the margin). A run's attribution is the label of more \
         than half of the second half of its checkpoints (`mixed` if none); a cell counts its seeds \
         per attribution.\n",
        diag.guarantee,
        m = diag.success_margin
    );
    let rows = gail_rows(d);
    super::table::header(o, cols);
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
                    .expect("checked on load");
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
         within the step limit of the stationary optimum under the reward it had learned by then \
         (`optimum_stationary`); mean over seeds (line) and min–max over seeds (band).\n"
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

/// The statistic that separates the rows: the learned reward on the oracle's witness (mean
/// per step, and the witness's discounted value against the expert path's from the same start),
/// and the learned D on and off the expert's support; final checkpoint, mean over seeds.
fn loop_vs_expert(o: &mut String, diag: &Diagnosis, rows: &[Row], cols: &[EnvKind]) {
    let _ = writeln!(
        o,
        "The learned reward on the oracle's witness loop, final checkpoint, mean over seeds \
         (`loop_reward` of `{FILE}`): `r` is the learned reward's mean per step on the cycle, \
         `loop` the witness's discounted value from its start (its path, then the cycle forever), \
         `expert` the expert path's discounted value from the same start (absorbing state \
         included); where `loop` exceeds `expert`, the oracle's loop beats the expert's path from that \
         start under the learned reward. A row whose \
         oracle optimum does not loop has no loop to score (—):\n"
    );
    final_table(o, diag, rows, cols, |o, finals| {
        let lr: Vec<&LoopReward> = finals
            .iter()
            .filter_map(|c| c.loop_reward.as_ref())
            .collect();
        let _ = match (
            mean(lr.iter().map(|l| l.mean_per_step)),
            mean(lr.iter().map(|l| l.witness_value)),
            mean(lr.iter().map(|l| l.expert_value)),
        ) {
            (Some(r), Some(w), Some(e)) => {
                write!(o, " r {r:.3}, loop {w:.2} / expert {e:.2} |")
            }
            _ if finals.is_empty() => write!(o, " (no diagnosis) |"),
            _ => write!(o, " — |"),
        };
    });
    let _ = writeln!(
        o,
        "Learned D on the expert's occupancy support against D off it (every other reachable \
         pair), final checkpoint, mean over seeds (`d.support` / `d.off_support`):\n"
    );
    final_table(o, diag, rows, cols, |o, finals| {
        let _ = match (
            mean(finals.iter().map(|c| c.d.support)),
            mean(finals.iter().map(|c| c.d.off_support)),
        ) {
            (Some(a), Some(b)) => write!(o, " {a:.3} / {b:.3} |"),
            _ => write!(o, " (no diagnosis) |"),
        };
    });
}

/// A table of one cell per (row, env) from the runs' final checkpoints, written by `cell`.
fn final_table(
    o: &mut String,
    diag: &Diagnosis,
    rows: &[Row],
    cols: &[EnvKind],
    cell: impl Fn(&mut String, &[&CheckpointReport]),
) {
    super::table::header(o, cols);
    for &row in rows {
        let _ = write!(o, "| {} |", row.label());
        for &env in cols {
            let runs = runs_of(diag, env, row);
            let finals: Vec<&CheckpointReport> =
                runs.iter().filter_map(|r| r.checkpoints.last()).collect();
            cell(o, &finals);
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(o);
}

/// Every cell where the oracle prediction and the learner's success differ by >= 0.5.
fn disagreements(o: &mut String, d: &ReportData, diag: &Diagnosis, rows: &[Row], cols: &[EnvKind]) {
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
            let last = |r: &&RunReport| r.checkpoints.last().map(|c| c.learner_success);
            let Some(learner) = mean(runs.iter().filter_map(last)) else {
                continue;
            };
            if (cell.success_min - learner).abs() >= 0.5 {
                let per_seed: Vec<String> = runs
                    .iter()
                    .map(|r| {
                        let c = r.checkpoints.last().expect("checked on load");
                        let episode = c.optimum_episode.as_ref().map_or(String::new(), |e| {
                            format!(", time-aware {:.3}", e.success_min)
                        });
                        format!(
                            "seed {}: {} (stationary {:.3}{episode}, learner {:.3})",
                            r.seed, r.attribution, c.optimum_stationary.success, c.learner_success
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
        " (final checkpoint; stationary: the infinite-horizon optimum's policy run within the step \
         limit; time-aware: the worst optimal policy within the step limit; both under the learned \
         reward)"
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
            let pts = |f: &dyn Fn(&CheckpointReport) -> f64| -> Vec<Vec<(f64, f64)>> {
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
            let optimum = band(&pts(&|c| c.optimum_stationary.success));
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
