//! `diagnose`'s writers: one per format (table, CSV, JSON), depending only on [`Diagnosis`].
//! The table's columns add up to 117 characters, within the 120 of every default table.
//! CSV and table draw their per-checkpoint cells from one column list ([`COLUMNS`]), so a
//! field is defined once for both.

use std::fmt::Write as _;

use super::{CheckpointReport, Diagnosis, RunReport, GUARANTEE};
use crate::verify::output::fit::WIDTH;

/// How `diagnose` prints: one aligned line per checkpoint, one CSV row per checkpoint, or one
/// JSON document (module docs).
pub use crate::format::Format;

/// A cell's text from its run and checkpoint.
type Cell = fn(&RunReport, &CheckpointReport) -> String;

/// One per-checkpoint column: its CSV header and cell (full precision), and, if the table
/// shows it, its table header, width (negative: left-aligned) and cell (`None`: the CSV's).
struct Column {
    csv: &'static str,
    cell: Cell,
    table: Option<(&'static str, i32, Option<Cell>)>,
}

/// A column of the CSV only.
const fn csv(csv: &'static str, cell: Cell) -> Column {
    Column {
        csv,
        cell,
        table: None,
    }
}

/// A column of both, with the same cell.
const fn both(csv: &'static str, cell: Cell, header: &'static str, width: i32) -> Column {
    Column {
        csv,
        cell,
        table: Some((header, width, None)),
    }
}

/// A column of both, shown in the table as `table` (rounded).
const fn rounded(csv: &'static str, cell: Cell, header: &'static str, table: Cell) -> Column {
    Column {
        csv,
        cell,
        table: Some((header, 8, Some(table))),
    }
}

/// The columns in CSV order; the table shows those with a table form, in the same order
/// (its combined "optimum success" column stands where `optimum_success_max` does).
const COLUMNS: &[Column] = &[
    both("env", |r, _| r.env.clone(), "env", -12),
    both("reward", |r, _| r.reward.clone(), "reward", -15),
    both("seed", |r, _| r.seed.to_string(), "seed", 4),
    both("update", |_, c| c.update.to_string(), "update", 7),
    both("frames", |_, c| c.frames.to_string(), "frames", 9),
    csv("real_frames", |_, c| c.real_frames.to_string()),
    csv("optimum_success_min", |_, c| {
        c.optimum.success_min.to_string()
    }),
    Column {
        csv: "optimum_success_max",
        cell: |_, c| c.optimum.success_max.to_string(),
        table: Some((
            "optimum success",
            17,
            Some(|_, c| format!("{:.3}-{:.3}", c.optimum.success_min, c.optimum.success_max)),
        )),
    },
    csv("optimum_success", |_, c| {
        c.optimum.outcomes.success.to_string()
    }),
    csv("optimum_failure", |_, c| {
        c.optimum.outcomes.failure.to_string()
    }),
    csv("optimum_loop", |_, c| {
        c.optimum.outcomes.looping.to_string()
    }),
    csv("optimum_timeout", |_, c| {
        c.optimum.outcomes.timeout.to_string()
    }),
    rounded(
        "optimum_stationary_success",
        |_, c| c.optimum_stationary.success.to_string(),
        "in limit",
        |_, c| format!("{:.3}", c.optimum_stationary.success),
    ),
    csv("optimum_stationary_timeout", |_, c| {
        c.optimum_stationary.timeout.to_string()
    }),
    csv("optimum_episode_success_min", |_, c| {
        c.optimum_episode
            .as_ref()
            .map_or(String::new(), |e| e.success_min.to_string())
    }),
    rounded(
        "optimum_episode_success_max",
        |_, c| {
            c.optimum_episode
                .as_ref()
                .map_or(String::new(), |e| e.success_max.to_string())
        },
        "episode",
        |_, c| {
            c.optimum_episode
                .as_ref()
                .map_or("-".to_string(), |e| format!("{:.3}", e.success_min))
        },
    ),
    csv("optimum_label", |_, c| c.optimum_label.to_string()),
    rounded(
        "learner_success",
        |_, c| c.learner_success.to_string(),
        "learner",
        |_, c| format!("{:.3}", c.learner_success),
    ),
    csv("learner_error_bound", |_, c| {
        c.learner.error_bound.to_string()
    }),
    csv("learner_label", |_, c| c.learner_label.to_string()),
    csv("d_expert", |_, c| c.d_expert.to_string()),
    csv("d_oracle_loop", |_, c| {
        c.d_oracle_loop.map_or(String::new(), |x| x.to_string())
    }),
    csv("d_support", |_, c| c.d.support.to_string()),
    csv("d_off_support", |_, c| c.d.off_support.to_string()),
    csv("d_failure_actions", |_, c| {
        c.d.failure_actions.map_or(String::new(), |x| x.to_string())
    }),
    csv("loop_mean_reward", |_, c| {
        c.loop_reward
            .as_ref()
            .map_or(String::new(), |l| l.mean_per_step.to_string())
    }),
    csv("loop_cycle_value", |_, c| {
        c.loop_reward
            .as_ref()
            .map_or(String::new(), |l| l.cycle_value.to_string())
    }),
    csv("loop_witness_value", |_, c| {
        c.loop_reward
            .as_ref()
            .map_or(String::new(), |l| l.witness_value.to_string())
    }),
    csv("loop_expert_value", |_, c| {
        c.loop_reward
            .as_ref()
            .map_or(String::new(), |l| l.expert_value.to_string())
    }),
    csv("witness_end", |_, c| {
        c.witness.as_ref().map_or("", |w| &w.end).to_string()
    }),
    both(
        "attribution",
        |_, c| c.attribution.to_string(),
        "attribution",
        -17,
    ),
    csv("run_attribution", |r, _| r.attribution.to_string()),
];

/// `text` padded to `width` (negative: left-aligned).
fn pad(s: &mut String, text: &str, width: i32) {
    let w = width.unsigned_abs() as usize;
    let _ = if width < 0 {
        write!(s, "{text:<w$}")
    } else {
        write!(s, "{text:>w$}")
    };
}

/// One table line: the table columns' texts, space-separated.
fn table_line<'a>(s: &mut String, texts: impl Iterator<Item = (&'a str, i32)>) {
    for (i, (text, width)) in texts.enumerate() {
        if i > 0 {
            s.push(' ');
        }
        pad(s, text, width);
    }
    s.push('\n');
}

/// The text of `d` in `format`.
pub fn render(d: &Diagnosis, format: Format) -> String {
    let checkpoints = || {
        d.runs
            .iter()
            .flat_map(|r| r.checkpoints.iter().map(move |c| (r, c)))
    };
    match format {
        Format::Json => serde_json::to_string_pretty(d).expect("a diagnosis serialises") + "\n",
        Format::Csv => {
            let header: Vec<&str> = COLUMNS.iter().map(|c| c.csv).collect();
            let mut s = header.join(",") + "\n";
            for (r, c) in checkpoints() {
                let cells: Vec<String> = COLUMNS.iter().map(|col| (col.cell)(r, c)).collect();
                s += &cells.join(",");
                s.push('\n');
            }
            s
        }
        Format::Table => {
            let mut s = format!(
                "guarantee: {GUARANTEE} (optimum exact for the learned doubles; learner, in limit: exact chain\n\
                 in f64 within its error bound). in limit: the infinite-horizon optimum's stationary policy\n\
                 run within the step limit; episode: the time-aware optimum's worst success\n"
            );
            let shown = || {
                COLUMNS
                    .iter()
                    .filter_map(|c| c.table.map(|(h, w, t)| (h, w, t.unwrap_or(c.cell))))
            };
            table_line(&mut s, shown().map(|(h, w, _)| (h, w)));
            for r in &d.runs {
                for c in &r.checkpoints {
                    let cells: Vec<(String, i32)> = shown().map(|(_, w, f)| (f(r, c), w)).collect();
                    table_line(&mut s, cells.iter().map(|(t, w)| (t.as_str(), *w)));
                }
                let shares: Vec<String> = r
                    .attribution_shares
                    .iter()
                    .map(|(l, v)| format!("{l} {v:.2}"))
                    .collect();
                let _ = writeln!(
                    s,
                    "{:<12} {:<15} {:>4} run attribution: {} (second half: {})",
                    r.env,
                    r.reward,
                    r.seed,
                    r.attribution,
                    shares.join(", ")
                );
            }
            // A path is never broken: one too long for the line goes whole onto the next.
            for k in &d.skipped {
                let head = "skipped (no discriminator):";
                let sep = if head.len() + 1 + k.chars().count() > WIDTH {
                    "\n  "
                } else {
                    " "
                };
                let _ = writeln!(s, "{head}{sep}{k}");
            }
            s
        }
    }
}
