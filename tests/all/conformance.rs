//! Every public trace recorded from the reference package replays bit-exactly, both from
//! `reset(seed)` and from the recorded initial state.

use std::path::PathBuf;

use rewardbias::conform::check_file;

fn conformance_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/conformance")
}

fn check(name: &str, expected_episodes: usize) {
    let path = conformance_dir().join(name);
    let mut failures = Vec::new();
    let sum = check_file(&path, &mut |m| failures.push(m)).expect("the trace file is readable");
    assert!(
        failures.is_empty(),
        "{} mismatches, first: {}",
        failures.len(),
        failures[0]
    );
    assert_eq!(sum.passed, expected_episodes);
    assert_eq!(sum.failed, 0);
}

#[test]
fn empty_random_6x6() {
    check("empty_random_6x6.jsonl", 40);
}

#[test]
fn doorkey_6x6() {
    check("doorkey_6x6.jsonl", 40);
}

#[test]
fn distshift1() {
    check("distshift1.jsonl", 40);
}

#[test]
fn gotodoor_6x6() {
    check("gotodoor_6x6.jsonl", 40);
}

#[test]
fn redbluedoors_6x6() {
    check("redbluedoors_6x6.jsonl", 30);
}
