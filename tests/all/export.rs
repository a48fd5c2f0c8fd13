//! `rewardbias export --format drn`: the file's structure is what Storm expects.

use std::collections::HashMap;
use std::process::Command;

use num_rational::BigRational;
use num_traits::One;

fn export(env: &str, extra: &[&str]) -> String {
    let path = std::env::temp_dir().join(format!("rb-export-{env}-{}.drn", std::process::id()));
    let mut args = vec![
        "export",
        "--env",
        env,
        "--format",
        "drn",
        "-o",
        path.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(&args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(path).unwrap()
}

fn parse_q(s: &str) -> BigRational {
    rewardbias::rational::parse(s).unwrap_or_else(|| panic!("not a rational: {s}"))
}

#[test]
fn drn_structure_is_valid() {
    let text = export("doorkey", &[]);
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with("//")).collect();
    assert_eq!(lines[0], "@type: MDP");
    assert_eq!(lines[1], "@value_type: rational");
    let pos = |h: &str| {
        lines
            .iter()
            .position(|l| *l == h)
            .unwrap_or_else(|| panic!("no {h}"))
    };
    let models: Vec<&str> = lines[pos("@reward_models") + 1]
        .split_whitespace()
        .collect();
    assert!(models.contains(&"positive") && models.contains(&"const_negative"));
    assert!(models.iter().all(|m| !m.contains('-') && !m.contains('+')));
    let n: usize = lines[pos("@nr_states") + 1].parse().unwrap();
    let choices: usize = lines[pos("@nr_choices") + 1].parse().unwrap();
    // Every row of every action sums to exactly 1; rewards have one entry per model.
    let mut states = 0;
    let mut actions = 0;
    let mut sums: HashMap<(usize, usize), BigRational> = HashMap::new();
    for l in &lines[pos("@model") + 1..] {
        let t = l.trim();
        if t.starts_with("state ") {
            states += 1;
        } else if t.starts_with("action ") {
            actions += 1;
            let rew = t.split('[').nth(1).unwrap().trim_end_matches(']');
            assert_eq!(rew.split(',').count(), models.len(), "{t}");
        } else if let Some((_, p)) = t.split_once(" : ") {
            *sums
                .entry((states, actions))
                .or_insert_with(|| BigRational::from_integer(0.into())) += parse_q(p);
        }
    }
    assert_eq!(states, n);
    assert_eq!(actions, choices);
    assert_eq!(sums.len(), choices);
    assert!(
        sums.values().all(|s| s.is_one()),
        "a choice's probabilities do not sum to 1"
    );
}

#[test]
fn export_rejects_an_unwritable_path() {
    let o = Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(["export", "--env", "empty", "-o", "/proc/nope/x.drn"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/proc/nope"));
}

#[test]
fn values_side_file_sums_to_verify_initial_value() {
    let dir = std::env::temp_dir().join(format!("rb-export-values-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (drn, values) = (dir.join("e.drn"), dir.join("e.json"));
    let o = Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(["export", "--env", "empty", "-o"])
        .arg(&drn)
        .arg("--values")
        .arg(&values)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&values).unwrap()).unwrap();
    let v = Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(["verify", "--env", "empty", "--format", "json"])
        .output()
        .unwrap();
    assert!(v.status.success());
    let report: serde_json::Value = serde_json::from_slice(&v.stdout).unwrap();
    let text = std::fs::read_to_string(&drn).unwrap();
    // State 0's `start` targets, as the file writes them.
    let starts: Vec<(usize, BigRational)> = text
        .lines()
        .skip_while(|l| !l.starts_with("state 0 "))
        .skip(2)
        .take_while(|l| l.starts_with("\t\t"))
        .map(|l| {
            let (t, p) = l.trim().split_once(" : ").unwrap();
            (t.parse().unwrap(), parse_q(p))
        })
        .collect();
    let models = side["models"].as_array().unwrap();
    assert!(models.iter().any(|m| m["model"] == "dac_logit"));
    assert_eq!(models.len(), report["rows"].as_array().unwrap().len());
    for m in models {
        let entries = m["initial_values_exact"].as_array().unwrap();
        let got: Vec<(usize, BigRational)> = entries
            .iter()
            .map(|e| {
                let p = parse_q(e["probability"].as_str().unwrap());
                (e["state"].as_u64().unwrap() as usize, p)
            })
            .collect();
        assert_eq!(got, starts, "{}", m["model"]);
        let mut sum = BigRational::from_integer(0.into());
        for e in entries {
            sum +=
                parse_q(e["probability"].as_str().unwrap()) * parse_q(e["value"].as_str().unwrap());
        }
        let row = report["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["reward"] == m["reward"])
            .unwrap();
        assert_eq!(sum, parse_q(m["initial_value_exact"].as_str().unwrap()));
        assert_eq!(
            sum,
            parse_q(row["initial_value_exact"].as_str().unwrap()),
            "{}",
            m["reward"]
        );
    }
}
