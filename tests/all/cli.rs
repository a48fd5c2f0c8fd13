//! The binary end to end: exit codes and messages for good and bad input.

use crate::binary::{fails_with, rb, stdout};

fn shared(p: &str) -> String {
    format!("{}/../shared/{p}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn conform_passes_every_public_trace() {
    let files: Vec<String> = [
        "empty_random_6x6",
        "doorkey_6x6",
        "distshift1",
        "gotodoor_6x6",
        "redbluedoors_6x6",
    ]
    .iter()
    .map(|f| shared(&format!("conformance/{f}.jsonl")))
    .collect();
    let args: Vec<&str> = std::iter::once("conform")
        .chain(files.iter().map(String::as_str))
        .collect();
    let o = rb(&args);
    assert!(o.status.success(), "{}", stdout(&o));
    assert_eq!(
        stdout(&o).trim_end().lines().last(),
        Some("190 passed, 0 failed")
    );
}

#[test]
fn conform_reports_a_malformed_line_and_checks_the_rest() {
    let dir = std::env::temp_dir().join(format!("rb-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(shared("conformance/empty_random_6x6.jsonl")).unwrap();
    let mut lines: Vec<String> = src.lines().take(3).map(String::from).collect();
    // Line 2: a reward that is not a number; line 3: a wrong recorded action outcome.
    lines[1] = lines[1].replacen("\"reward\":0.0", "\"reward\":\"zero\"", 1);
    lines[2] = lines[2].replacen("\"agent_dir\":", "\"agent_dir\":9,\"x\":", 1);
    let f = dir.join("bad.jsonl");
    std::fs::write(&f, lines.join("\n") + "\n{not json\n").unwrap();
    let o = rb(&["conform", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let out = stdout(&o);
    assert!(
        out.contains("bad.jsonl:2: field `steps[0].reward`"),
        "{out}"
    );
    assert!(
        out.contains("bad.jsonl:4: field `(line)`: not valid JSON"),
        "{out}"
    );
    assert_eq!(
        out.trim_end().lines().last(),
        Some("1 passed, 3 failed"),
        "{out}"
    );
}

#[test]
fn conform_detects_a_changed_reward() {
    let dir = std::env::temp_dir().join(format!("rb-cli-r-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(shared("conformance/distshift1.jsonl")).unwrap();
    let line = src
        .lines()
        .find(|l| l.contains("0.9535714285714285"))
        .expect("an optimal episode");
    let f = dir.join("changed.jsonl");
    std::fs::write(&f, line.replace("0.9535714285714285", "0.9535714285714286")).unwrap();
    let o = rb(&["conform", f.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        stdout(&o).contains("field reward: expected 0.9535714285714286 got 0.9535714285714285"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn conform_names_an_unreadable_file() {
    let o = rb(&["conform", "/nonexistent/trace.jsonl"]);
    assert!(!o.status.success());
    assert!(stdout(&o).contains("/nonexistent/trace.jsonl"));
    assert!(stdout(&o).contains("0 passed, 1 failed"));
}

#[test]
fn states_counts_match_the_reference_support() {
    for (env, n) in [
        ("empty", "60"),
        ("doorkey", "816"),
        ("distshift1", "1"),
        ("redbluedoors", "1024"),
    ] {
        let o = rb(&["states", "--env", env, "--count"]);
        assert!(o.status.success());
        assert_eq!(stdout(&o).trim(), n, "{env}");
    }
    let o = rb(&["states", "--env", "MiniGrid-GoToDoor-6x6-v0", "--count"]);
    assert_eq!(stdout(&o).trim(), "2079360");
}

#[test]
fn states_jsonl_has_the_documented_fields() {
    let o = rb(&["states", "--env", "empty"]);
    let first = stdout(&o).lines().next().unwrap().to_string();
    let v: serde_json::Value = serde_json::from_str(&first).unwrap();
    assert_eq!(v["p"], "1/60");
    assert_eq!(v["mission"], "get to the green goal square");
    assert_eq!(v["grid"].as_array().unwrap().len(), 6);
    assert!(v["agent_pos"].is_array() && v["agent_dir"].is_u64());
    let csv = rb(&["states", "--env", "distshift1", "--format", "csv"]);
    assert!(stdout(&csv).starts_with("grid,agent_x,agent_y,agent_dir,mission,p\n"));
}

#[test]
fn render_shows_the_reference_layout() {
    let o = rb(&["render", "--env", "doorkey", "--seed", "0"]);
    assert!(o.status.success());
    // docs/minigrid.md §5: seed 0 puts the agent at (1,3) facing down, the key at (2,3).
    assert_eq!(stdout(&o).lines().nth(3), Some("WGVVKYWG  WG"));
}

#[test]
fn unknown_env_is_a_clear_error() {
    let o = rb(&["states", "--env", "nosuch", "--count"]);
    fails_with(&o, 2, "unknown env 'nosuch'");
}

#[test]
fn seed_out_of_range_is_a_clear_error() {
    let o = rb(&["render", "--env", "empty", "--seed", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    let o = rb(&["render", "--env", "empty", "--seed", "18446744073709551616"]);
    fails_with(&o, 2, "--seed");
}
