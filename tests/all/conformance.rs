//! Every public trace replays bit-exactly: the reference package's traces both from
//! `reset(seed)` and from the recorded initial state (reference variant), and the traces of
//! the paper authors' fork from their initial state (paper variant). A trace of one variant
//! checked as the other is one variant-mismatch line, and an edited paper trace fails at the
//! edited field.

use std::path::{Path, PathBuf};

use rewardbias::conform::{check_file, Summary};
use rewardbias::envs::Variant;
use serde_json::Value;

fn conformance_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/conformance")
}

fn run(path: &Path, want: Option<Variant>) -> (Summary, Vec<String>) {
    let mut lines = Vec::new();
    let sum = check_file(path, want, &mut |m| lines.push(m)).expect("the trace file is readable");
    (sum, lines)
}

fn check_as(name: &str, want: Option<Variant>, expected_episodes: usize) {
    let (sum, failures) = run(&conformance_dir().join(name), want);
    assert!(
        failures.is_empty(),
        "{} mismatches, first: {}",
        failures.len(),
        failures[0]
    );
    assert_eq!(sum.passed, expected_episodes);
    assert_eq!(sum.failed, 0);
}

fn check(name: &str, expected_episodes: usize) {
    check_as(name, None, expected_episodes);
    check_as(name, Some(Variant::Reference), expected_episodes);
}

fn check_paper(name: &str) {
    let name = format!("paper/{name}");
    check_as(&name, None, 20);
    check_as(&name, Some(Variant::Paper), 20);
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

#[test]
fn paper_empty_random_6x6() {
    check_paper("empty_random_6x6.jsonl");
}

#[test]
fn paper_doorkey_6x6() {
    check_paper("doorkey_6x6.jsonl");
}

#[test]
fn paper_distshift1() {
    check_paper("distshift1.jsonl");
}

#[test]
fn paper_gotodoor_6x6() {
    check_paper("gotodoor_6x6.jsonl");
}

#[test]
fn paper_redbluedoors_6x6() {
    check_paper("redbluedoors_6x6.jsonl");
}

#[test]
fn a_trace_of_the_other_variant_is_one_mismatch_line() {
    for (name, want, says) in [
        ("paper/gotodoor_6x6.jsonl", Variant::Reference, "says paper"),
        ("gotodoor_6x6.jsonl", Variant::Paper, "no `variant` field"),
    ] {
        let (sum, lines) = run(&conformance_dir().join(name), Some(want));
        assert_eq!(
            sum,
            Summary {
                passed: 0,
                failed: 1
            },
            "{name}"
        );
        assert_eq!(lines.len(), 1, "{name}: {lines:?}");
        assert!(lines[0].contains("variant mismatch"), "{}", lines[0]);
        assert!(lines[0].contains(says), "{}", lines[0]);
    }
}

/// The episodes of a public paper trace file, as JSON.
fn paper_episodes(name: &str) -> Vec<Value> {
    let text = std::fs::read_to_string(conformance_dir().join("paper").join(name)).unwrap();
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Checks one edited episode and returns the report lines.
fn check_edited(tag: &str, ep: &Value) -> (Summary, Vec<String>) {
    let dir = std::env::temp_dir().join(format!("rb-conform-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{tag}.jsonl"));
    std::fs::write(&path, format!("{ep}\n")).unwrap();
    let out = run(&path, None);
    std::fs::remove_file(&path).unwrap();
    out
}

fn expect_failure(tag: &str, ep: &Value, field: &str) {
    let (sum, lines) = check_edited(tag, ep);
    assert_eq!(
        sum,
        Summary {
            passed: 0,
            failed: 1
        },
        "{tag}: {lines:?}"
    );
    assert!(
        lines[0].contains(&format!("field {field}:")) || lines[0].contains(&format!("`{field}`")),
        "{tag}: expected a failure at {field}, got {}",
        lines[0]
    );
}

fn last_step(ep: &mut Value) -> &mut Value {
    ep["steps"].as_array_mut().unwrap().last_mut().unwrap()
}

#[test]
fn edited_paper_traces_fail_at_the_edited_field() {
    let eps = paper_episodes("gotodoor_6x6.jsonl");
    let max = |e: &Value| e["max_steps"].as_u64().unwrap() as usize;
    // A success landing on the step limit: done, truncated, and terminated only without it.
    let late = eps
        .iter()
        .find(|e| {
            let s = e["steps"].as_array().unwrap();
            s.len() == max(e) && s.last().unwrap()["terminated_without_limit"] == true
        })
        .expect("the public GoToDoor traces hold a termination on the step limit");
    let (sum, _) = check_edited("late", late);
    assert_eq!(sum.passed, 1);

    let mut e = late.clone();
    last_step(&mut e)["terminated_without_limit"] = Value::Bool(false);
    expect_failure("twl", &e, "terminated_without_limit");

    let mut e = late.clone();
    last_step(&mut e)["done"] = Value::Bool(false);
    expect_failure("done", &e, "done");

    let mut e = late.clone();
    last_step(&mut e)
        .as_object_mut()
        .unwrap()
        .remove("terminated_without_limit");
    expect_failure("missing", &e, "steps[179].terminated_without_limit");

    // The target must be the red door, whatever target_pos says.
    let mut e = late.clone();
    let other = e["door_pos"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| **p != e["target_pos"])
        .unwrap()
        .clone();
    e["target_pos"] = other;
    expect_failure("target", &e, "target_pos");

    let mut e = late.clone();
    e["door_pos"].as_array_mut().unwrap().swap(0, 1);
    expect_failure("doors", &e, "door_pos");

    // An initial state the fork's reset cannot produce (an unlocked door).
    let mut e = late.clone();
    let (x, y) = (
        e["target_pos"][0].as_u64().unwrap() as usize,
        e["target_pos"][1].as_u64().unwrap() as usize,
    );
    e["initial"]["grid"][x][y][2] = Value::from(1);
    expect_failure("initial", &e, "initial");

    let mut e = late.clone();
    e["variant"] = Value::from("fork");
    expect_failure("variant", &e, "variant");
}

/// A file with no episode replays nothing: it is an error naming the file, not `0 passed`,
/// and the command exits non-zero; a file with one episode among blank lines still passes.
#[test]
fn a_trace_without_episodes_is_an_error() {
    let dir = crate::binary::scratch("conform-empty");
    for (name, text) in [("empty.jsonl", ""), ("blank.jsonl", "\n  \n\t\n")] {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let mut lines = Vec::new();
        let e = check_file(&p, None, &mut |m| lines.push(m)).expect_err(name);
        assert!(e.to_string().contains(&p.display().to_string()), "{e}");
        assert!(e.to_string().contains("no episode"), "{e}");
        let o = crate::binary::rb(&["conform", crate::binary::s(&p)]);
        let out = crate::binary::stdout(&o);
        assert_ne!(o.status.code(), Some(0), "{out}");
        assert!(
            out.contains(&format!("{}: no episode", p.display())),
            "{out}"
        );
        assert!(out.contains("0 passed, 1 failed"), "{out}");
    }
    // One real episode padded with blank lines is still checked and passes.
    let src = conformance_dir().join("paper/empty_random_6x6.jsonl");
    let first = std::fs::read_to_string(&src).unwrap();
    let first = first.lines().next().unwrap();
    let p = dir.join("padded.jsonl");
    std::fs::write(&p, format!("\n{first}\n\n")).unwrap();
    let (sum, failures) = run(&p, None);
    assert!(failures.is_empty(), "{failures:?}");
    assert_eq!((sum.passed, sum.failed), (1, 0));
}
