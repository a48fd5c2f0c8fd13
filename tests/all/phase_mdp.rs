//! `phase --mdp FILE`: every task exported (`states --pairs --format mdp`) and re-read gives
//! `phase --env`'s table, CSV and JSON byte for byte; a hand-made two-action file's gamma line,
//! boundary and direction line against the closed form; stochastic files and flags that do not
//! apply to a file are one-line errors.

use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdpfile::write;
use rewardbias::phase::command::{absorbing_arg, gammas_arg, thetas_arg, Args};
use rewardbias::phase::{self, Options, Support};
use rewardbias::verify::ExpertMode;

use crate::binary::{fails_with, ok_stdout, rb, s, scratch};

fn opts(gammas: &str, absorbing: Option<&str>, expert: ExpertMode) -> Options {
    Options {
        envs: Vec::new(),
        supports: vec![Support::Action, Support::Occupancy],
        variant: Variant::Paper,
        expert,
        absorbing: absorbing.map(|a| absorbing_arg(a).unwrap()),
        gammas: gammas_arg(gammas).unwrap(),
        thetas: thetas_arg("8").unwrap(),
        directions: phase::direction::Direction::parse("1:-1")
            .into_iter()
            .collect(),
        mdp: None,
    }
}

fn outputs(o: &Options) -> [String; 3] {
    let ph = phase::run(o, |_| {}).unwrap();
    [
        phase::output::json(&ph),
        phase::output::csv(&ph),
        phase::output::table(&ph),
    ]
}

#[test]
fn every_exported_task_gives_phase_env_byte_for_byte() {
    let dir = scratch("phase-mdp-tasks");
    for env in EnvKind::ALL {
        let file = dir.join(format!("{}.json", env.short_name()));
        let m = rewardbias::mdp::builder::build(EnvSpec::new(env, Variant::Paper));
        std::fs::write(&file, write::to_json(&write::from_task(&m))).unwrap();
        // DoorKey's 43,488 states: one plane keeps the test short.
        let planes: &[(Option<&str>, ExpertMode)] = if env == EnvKind::DoorKey {
            &[(Some("1:1"), ExpertMode::First)]
        } else {
            &[(None, ExpertMode::First), (Some("1:1"), ExpertMode::All)]
        };
        for &(absorbing, expert) in planes {
            let mut direct = opts("1/2,9/10", absorbing, expert);
            direct.envs = vec![env];
            let mut from_file = opts("1/2,9/10", absorbing, expert);
            from_file.mdp = Some(file.clone());
            let (a, b) = (outputs(&direct), outputs(&from_file));
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(x, y, "{env:?} absorbing {absorbing:?} expert {expert:?}");
            }
            assert!(a[0].contains("\"boundaries\""), "{env:?}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// State 0: `stay` loops, `go` ends in success. The expert goes: `go` pays p, `stay` pays q,
/// so going is worth p and staying q / (1 - gamma); they tie on q / p = 1 - gamma.
const LOOP: &str = r#"{"format": "rewardbias-mdp/1", "name": "loop",
 "actions": ["go", "stay"],
 "initial": [[0, "1"]],
 "next": [["success", 0]]}"#;

#[test]
fn a_two_action_file_matches_the_closed_form() {
    let dir = scratch("phase-mdp-loop");
    let file = dir.join("loop.json");
    std::fs::write(&file, LOOP).unwrap();
    let text = ok_stdout(&[
        "phase",
        "--mdp",
        s(&file),
        "--support",
        "action",
        "--gammas",
        "1/2",
        "--thetas",
        "8",
        "--directions",
        "2:1",
        "--format",
        "json",
    ]);
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    let t = &j["tasks"][0];
    assert_eq!(t["env"], "loop");
    assert_eq!(
        (t["states"].as_u64(), t["support_pairs"].as_u64()),
        (Some(1), Some(1))
    );
    // At gamma = 1/2 the tie is q / p = 1/2: the directions (-2:-1) and (2:1); going (success
    // 1) wins on the arc between them through (1:0), staying (success 0) on the other.
    let bp: Vec<(String, String, String, String)> = t["gamma_lines"][0]["breakpoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| {
            (
                b["p"].as_str().unwrap().to_string(),
                b["q"].as_str().unwrap().to_string(),
                b["success_before"]["max_exact"]
                    .as_str()
                    .unwrap()
                    .to_string(),
                b["success_after"]["max_exact"]
                    .as_str()
                    .unwrap()
                    .to_string(),
            )
        })
        .collect();
    let e = |p: &str, q: &str, b: &str, a: &str| {
        (p.to_string(), q.to_string(), b.to_string(), a.to_string())
    };
    assert_eq!(bp, vec![e("-2", "-1", "0", "1"), e("2", "1", "1", "0")]);
    // Both boundaries are the curve q / p = 1 - gamma, with the ray pointing either way.
    let rays: Vec<(serde_json::Value, serde_json::Value)> = t["boundaries"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| {
            (
                b["q_over_p"]["numerator"].clone(),
                b["q_over_p"]["denominator"].clone(),
            )
        })
        .collect();
    assert_eq!(rays.len(), 2, "{rays:?}");
    for (n, d) in &rays {
        let f = |v: &serde_json::Value| -> Vec<i64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_str().unwrap().parse().unwrap())
                .collect()
        };
        let (n, d) = (f(n), f(d));
        assert!(
            (n == [1, -1] && d == [1]) || (n == [-1, 1] && d == [-1]),
            "{n:?} / {d:?}"
        );
        assert!(t["boundaries"][0]["checked"].as_bool().unwrap());
    }
    // Along (2:1) going is optimal exactly while 1/2 < 1 - gamma: one threshold at 1/2.
    let line = t["direction_lines"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["p"] == "2" && d["q"] == "1" && d["grid"] == false)
        .unwrap();
    let th = line["thresholds"].as_array().unwrap();
    assert_eq!(th.len(), 1, "{th:?}");
    assert!(
        th[0]["decimal"].as_str().unwrap().starts_with("0.5000"),
        "{th:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn what_a_file_cannot_have_is_a_one_line_error() {
    let dir = scratch("phase-mdp-bad");
    let file = dir.join("loop.json");
    std::fs::write(&file, LOOP).unwrap();
    let f = s(&file);
    let one_line_code = |args: &[&str], code: i32, needle: &str| {
        let e = fails_with(&rb(args), code, needle);
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        e
    };
    let one_line = |args: &[&str], needle: &str| one_line_code(args, 2, needle);
    one_line(&["phase", "--mdp", f, "--env", "empty"], "drop --env");
    one_line(
        &["phase", "--mdp", f, "--variant", "reference"],
        "drop --variant",
    );
    one_line(
        &["phase", "--mdp", f, "--svg", s(&dir), "--overlay", f],
        "drop --overlay",
    );
    let slippery = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/results/beyond/frozenlake4x4-slippery.json"
    );
    let e = one_line(&["phase", "--mdp", slippery], "stochastic");
    assert!(e.contains("verify --mdp"), "{e}");
    let missing = dir.join("missing.json");
    // A file that cannot be read is an I/O error (exit code 1), as for verify --mdp.
    one_line_code(&["phase", "--mdp", s(&missing)], 1, "missing.json");
    // The file's own checks, as verify --mdp reports them.
    let broken = dir.join("broken.json");
    std::fs::write(
        &broken,
        r#"{"format": "rewardbias-mdp/1", "initial": [[0, "2/3"]], "next": [["success"]]}"#,
    )
    .unwrap();
    let e = one_line(&["phase", "--mdp", s(&broken)], "broken.json");
    assert!(e.contains("initial"), "{e}");
    // Python's path: the same Args, checked by options().
    let a = Args {
        mdp: Some(file.clone()),
        env: vec![EnvKind::Empty],
        ..Args::default()
    };
    assert!(a.options().unwrap_err().to_string().contains("drop --env"));
    std::fs::remove_dir_all(&dir).unwrap();
}
