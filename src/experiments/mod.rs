//! The experiment grid: scenario files, `rewardbias reproduce` and `rewardbias report`.
//!
//! Read in this order: [`scenario`] (the TOML schema and the grid it defines),
//! [`mod@reproduce`] (every run, in parallel, atomic, resumable, shardable), [`mod@report`] (RESULTS.md
//! and the plots from the files alone), [`stats`] (mean ± std and the Wilson interval).
//!
//! # The output directory ([`run_files`] owns every name and row type below)
//! ```text
//! DIR/
//!   scenario.toml                 copy of the scenario the results belong to (reproduce refuses
//!                                 a DIR holding another one unless --force)
//!   summary.csv                   one row per run of the grid, grid order (run_files::SummaryRow),
//!                                 rewritten after every finished run
//!   runs/<env>/<reward>/seed<S>/  one directory per run (<reward> = row name, e.g. env-reward)
//!     curve.csv                   one row per PPO update: gail::UpdateStats without `fps`
//!     eval.csv                    run_files::EvalRow: the `protocol` and `large` evaluations
//!     timing.csv                  run_files::TimingRow: fps and seconds (machine-dependent)
//!     checkpoints/                the weights at K + 1 updates (docs/checkpoints.md)
//!     done.json                   run_files::RunRecord, written last: the completion marker
//!   verify.csv                    you add: rewardbias verify --format csv > DIR/verify.csv
//!   claims.json                   you add: rewardbias claims --format json -o DIR/claims.json
//!   plots/<env>.svg               written by report
//! ```
//! Every file except `timing.csv` is a deterministic function of the scenario and the seed.

pub mod diagnose;
pub mod export;
pub mod plots;
pub mod report;
pub mod reproduce;
pub mod run_files;
pub mod scenario;
pub mod slurm;
pub mod stats;
pub mod train;

pub use report::{report, ReportOutcome};
pub use reproduce::{reproduce, reproduce_with, Outcome, Runner};
pub use scenario::{Row, RunKey, Scenario, Shard};
