//! The report's model: what `report` reads from a reproduce directory, and the aggregates
//! the sections show. Read by [`super::load`], rendered by [`super::sections`].

use std::collections::BTreeMap;

use super::super::plots::{BandPoint, Series};
use super::super::run_files::{SummaryRow, TimingRow};
use super::super::scenario::{Row, RunKey, Scenario};
use crate::envs::EnvKind;
use crate::rewards::RewardFn;
use crate::verify::claims::ClaimRow;

/// The paper's Table 1.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperTable {
    /// Envs in the paper's column order.
    pub env_order: Vec<EnvKind>,
    /// `(mean, std)` per row and env.
    pub cells: BTreeMap<(Row, EnvKind), (f64, f64)>,
    /// Trajectories behind each cell (the optional `trajectories` column; 60 in the paper).
    pub trajectories: BTreeMap<(Row, EnvKind), u64>,
}

/// The exact analysis for one env x reward (a row of `verify.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct ExactCell {
    /// Success of the worst optimal policy.
    pub success_min: f64,
    /// Success of the best optimal policy.
    pub success_max: f64,
    /// Fraction of initial states that loop forever.
    pub looping: f64,
    /// Fraction ending in a failure terminal.
    pub failure: f64,
    /// Fraction cut by the step limit.
    pub timeout: f64,
    /// `exact` or `float`.
    pub guarantee: String,
    /// DAC rows: the windows of absorbing rewards per step for which every start succeeds,
    /// for a person (`[a, b]`, `(a, b)`, ..., ends to 2 decimals; from `verify.csv`'s
    /// `dac_success_intervals`; empty otherwise).
    pub absorbing_window: Vec<String>,
    /// Every gamma where the success changes, as `verify.csv` writes them
    /// (`decimal:min_below->min_above`, `;`-separated; empty: none).
    pub thresholds: String,
    /// Success range for every gamma above the last threshold (absent in older files).
    pub blackwell: Option<(f64, f64)>,
    /// DAC only: the exact windows of absorbing rewards with full success.
    pub dac_windows: String,
}

/// `verify.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyTable {
    /// The flags that reproduce it (`--gamma 99/100 --horizon infinite ...`).
    pub flags: String,
    /// Its cells.
    pub cells: BTreeMap<(RewardFn, EnvKind), ExactCell>,
}

/// Everything the report shows, read from the files.
#[derive(Clone, Debug)]
pub struct ReportData {
    /// The scenario the directory belongs to (its copy).
    pub scenario: Scenario,
    /// The scenario file it was copied from, as given to `reproduce`.
    pub source: Option<String>,
    /// `summary.csv`, in grid order.
    pub summary: Vec<SummaryRow>,
    /// `(frames, training success rate)` per update, per finished run. The frames are the
    /// real env frames (`curve.csv`'s `real_frames`) where the run recorded them, so that the
    /// DAC rows' absorbing padding does not stretch their curves; otherwise `frames`.
    pub curves: BTreeMap<RunKey, Vec<(f64, Option<f64>)>>,
    /// `true` when every finished run's curve has the `real_frames` column.
    pub curves_real: bool,
    /// `(real env frames, padding frames)` at the last update, per finished run that records
    /// them (`curve.csv`'s `real_frames` and `padding_frames`).
    pub frame_split: BTreeMap<RunKey, (f64, f64)>,
    /// Rows of the scenario file the directory was made from (when it is readable) that the
    /// directory's copy lacks: shown as pending until `reproduce --force` adopts the file.
    pub pending_rows: Vec<Row>,
    /// `timing.csv` per finished run (where present).
    pub timings: BTreeMap<RunKey, TimingRow>,
    /// The paper's numbers.
    pub paper: PaperTable,
    /// The exact analysis, if `verify.csv` is there.
    pub verify: Option<VerifyTable>,
    /// The claims, if `claims.json` is there.
    pub claims: Option<Vec<ClaimRow>>,
    /// The `diagnose` output, if `diagnose.json` is there ([`super::attribution`]).
    pub diagnosis: Option<crate::experiments::diagnose::Diagnosis>,
    /// The git commits the finished runs were written by (`done.json`'s `commit`, "unknown"
    /// for older runs), with how many runs each.
    pub commits: BTreeMap<String, usize>,
}

/// How the generated text names files: paths relative to the Markdown file's directory.
#[derive(Clone, Debug, PartialEq)]
pub struct Links {
    /// The reproduce directory.
    pub dir: String,
    /// The Markdown file.
    pub output: String,
    /// The paper's numbers.
    pub paper: String,
}

/// What [`render`] produces.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// The generated section, markers included.
    pub section: String,
    /// `(file name inside DIR/plots, SVG text)` per env.
    pub plots: Vec<(String, String)>,
}

/// Aggregates of one table cell (row x env) over its finished seeds.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Cell {
    /// Seeds the scenario plans for the cell.
    pub planned: usize,
    /// Seeds finished.
    pub done: usize,
    /// Protocol evaluation: (successes, episodes) pooled over seeds.
    pub protocol: (u64, u64),
    /// Large evaluation: (successes, episodes) pooled over seeds.
    pub large: (u64, u64),
    /// Large evaluation: each finished seed's success rate, in `summary.csv` order.
    pub large_rates: Vec<f64>,
}

impl ReportData {
    /// The envs as table columns: the paper's order, then any others.
    pub fn columns(&self) -> Vec<EnvKind> {
        let mine: Vec<EnvKind> = self.scenario.envs.iter().map(|p| p.env).collect();
        let mut cols: Vec<EnvKind> = self
            .paper
            .env_order
            .iter()
            .copied()
            .filter(|e| mine.contains(e))
            .collect();
        for e in mine {
            if !cols.contains(&e) {
                cols.push(e);
            }
        }
        cols
    }

    /// The table rows: the scenario's, then the [`ReportData::pending_rows`].
    pub fn rows(&self) -> Vec<Row> {
        let mut rows = self.scenario.rows.clone();
        rows.extend(self.pending_rows.iter().copied());
        rows
    }

    /// The aggregates of one cell.
    pub fn cell(&self, row: Row, env: EnvKind) -> Cell {
        let mut c = Cell {
            planned: self.scenario.plan(env).map_or(0, |p| p.seeds.len()),
            ..Cell::default()
        };
        for r in &self.summary {
            if r.env == env.short_name() && r.reward == row.name() && r.is_done() {
                c.done += 1;
                c.protocol.0 += r.protocol_successes.unwrap_or(0);
                c.protocol.1 += r.protocol_episodes.unwrap_or(0);
                c.large.0 += r.large_successes.unwrap_or(0);
                c.large.1 += r.large_episodes.unwrap_or(0);
                if let (Some(k), Some(n)) = (r.large_successes, r.large_episodes) {
                    if n > 0 {
                        c.large_rates.push(k as f64 / n as f64);
                    }
                }
            }
        }
        c
    }

    /// The learning-curve series of one env, one per row with finished runs: per
    /// update index, the mean, min and max over the seeds that have a value there.
    pub fn series(&self, env: EnvKind) -> Vec<Series> {
        let mut out = Vec::new();
        for row in self.rows() {
            let runs: Vec<&Vec<(f64, Option<f64>)>> = self
                .curves
                .iter()
                .filter(|(k, _)| k.env == env && k.row == row)
                .map(|(_, v)| v)
                .collect();
            // A row without finished runs (pending) gets no legend entry.
            if runs.is_empty() {
                continue;
            }
            let len = runs.iter().map(|r| r.len()).max().unwrap_or(0);
            let mut points = Vec::new();
            for u in 0..len {
                let vals: Vec<(f64, f64)> = runs
                    .iter()
                    .filter_map(|r| r.get(u).and_then(|&(x, y)| y.map(|y| (x, y))))
                    .collect();
                if vals.is_empty() {
                    continue;
                }
                // Seeds differ in real frames per update when padding is excluded.
                let x = vals.iter().map(|v| v.0).sum::<f64>() / vals.len() as f64;
                let ys = vals.iter().map(|v| v.1);
                let mean = ys.clone().sum::<f64>() / vals.len() as f64;
                let lo = ys.clone().fold(f64::INFINITY, f64::min);
                let hi = ys.fold(f64::NEG_INFINITY, f64::max);
                points.push(BandPoint { x, mean, lo, hi });
            }
            out.push(Series {
                label: row.label().to_string(),
                points,
            });
        }
        out
    }
}

/// `Empty-Random-6x6`, `DoorKey-6x6`, ...: the gymnasium id without prefix and version.
pub fn env_title(env: EnvKind) -> &'static str {
    let id = env.gym_id();
    let id = id.strip_prefix("MiniGrid-").unwrap_or(id);
    id.strip_suffix("-v0").unwrap_or(id)
}
