//! The integration tests: one test crate whose modules are the suites, so the whole suite
//! links once. Run one suite with `cargo test --release --test all SUITE::`, e.g.
//! `cargo test --release --test all verify::`.
//!
//! Proptest suites keep their failure seeds next to their source, `tests/all/<suite>.regressions`
//! (committed; see `common::prop_config`).

#[path = "../common/mod.rs"]
mod common;

mod absorbing_props;
mod adam_kernel;
mod binary;
mod bounded_cert_props;
mod byo_cli;
mod chain;
mod cli;
mod conformance;
mod diagnose;
mod env_props;
mod equilibrium;
mod experiments_cli;
mod export;
mod finite_exact_props;
mod gail_props;
mod gail_train;
mod initial_states;
mod learn_cli;
mod learn_demos;
mod learn_features;
mod learn_run;
mod mdp;
mod mdpfile;
mod mdpfile_equilibrium;
mod mdpfile_npz;
mod numerics;
mod pairs;
mod paper_claims;
mod parametric_props;
mod phase;
mod phase_mdp;
mod pictures;
mod pixels;
mod poly_props;
mod predict;
mod predict_exact;
mod predict_file;
mod predict_linear;
mod provenance;
mod regression;
mod report_attribution;
mod report_rows;
mod reward_table;
mod run_record;
mod scenario_files;
mod solve_cases;
mod solve_props;
mod sparse_modular_props;
mod stoch_gamma;
mod sweepers;
mod table_solve;
mod tables_fit;
mod verify;
