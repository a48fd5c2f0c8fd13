//! Shared test helpers.
#![allow(dead_code)]

use proptest::test_runner::{Config, FileFailurePersistence};

/// Proptest config with `cases` cases whose regressions go next to the test source
/// (`tests/<name>.regressions`; commit them).
pub fn prop_config(cases: u32) -> Config {
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..Config::default()
    }
}
