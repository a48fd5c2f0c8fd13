//! `predict --mdp FILE`: an exported task gives the built-in tabular prediction; a small file
//! with observations plays the linear class; a stochastic file, a file without observations
//! under the linear class, a missing `--steps` and `--env` beside `--mdp` are one-line errors
//! naming the fix.

use crate::binary::{fails_with, ok_stdout, rb, s, scratch_file, stdout};

/// The cells of a prediction without the fields that name the source (`env`) or come from
/// the tasks' witness (`oracle_loop`).
fn cells(json: &str) -> Vec<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    v["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let mut c = c.clone();
            let o = c.as_object_mut().unwrap();
            o.remove("env");
            o.remove("oracle_loop");
            c
        })
        .collect()
}

#[test]
fn predict_on_an_exported_task_file_gives_the_built_in_tabular_prediction() {
    for env in ["empty", "distshift1"] {
        let f = scratch_file(&format!("predict-file-{env}.json"));
        ok_stdout(&[
            "states",
            "--env",
            env,
            "--pairs",
            "--format",
            "mdp",
            "-o",
            s(&f),
        ]);
        let common = ["--class", "tabular", "--steps", "8", "--format", "json"];
        let built_in = ok_stdout(&[&["predict", "--env", env][..], &common].concat());
        let file = ok_stdout(&[&["predict", "--mdp", s(&f)][..], &common].concat());
        let (a, b) = (cells(&built_in), cells(&file));
        assert_eq!(a.len(), 7, "{env}");
        assert_eq!(a, b, "{env}: the file's game differs from the built-in one");
        let v: serde_json::Value = serde_json::from_str(&file).unwrap();
        assert!(v["cells"][0]["env"]
            .as_str()
            .unwrap()
            .starts_with("MiniGrid-"));
    }
}

const TOY: &str = r#"{"format": "rewardbias-mdp/1", "name": "toy", "max_steps": 12,
 "initial": [[0, "1"]],
 "observations": [{"x": 0, "door": "shut"}, {"x": 1, "door": "shut"}, {"x": 1, "door": "open"}],
 "next": [[1, 0, "failure"], [0, 2, 1], ["success", 1, 2]]}"#;

#[test]
fn a_file_with_observations_plays_both_classes() {
    let f = scratch_file("predict-file-toy.json");
    std::fs::write(&f, TOY).unwrap();
    let out = ok_stdout(&[
        "predict",
        "--mdp",
        s(&f),
        "--steps",
        "5",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 14);
    for c in cells {
        assert_eq!(c["env"], "toy");
        let p = c["success"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p), "{c}");
        assert_eq!(c["steps"].as_u64().unwrap() <= 5, true);
    }
    assert!(cells.iter().any(|c| c["class"] == "linear"));
}

#[test]
fn bad_files_and_flags_are_one_line_errors_naming_the_fix() {
    let toy = scratch_file("predict-file-bad-toy.json");
    std::fs::write(&toy, TOY).unwrap();
    let plain = scratch_file("predict-file-plain.json");
    std::fs::write(
        &plain,
        r#"{"format": "rewardbias-mdp/1", "max_steps": 5, "initial": [[0, "1"]], "next": [["success", 0]]}"#,
    )
    .unwrap();
    let stoch = scratch_file("predict-file-stoch.json");
    std::fs::write(
        &stoch,
        r#"{"format": "rewardbias-mdp/1", "max_steps": 5, "initial": [[0, "1"]],
 "next": [[[["success", "1/2"], [0, "1/2"]], 0]]}"#,
    )
    .unwrap();
    let no_limit = scratch_file("predict-file-nolimit.json");
    std::fs::write(
        &no_limit,
        r#"{"format": "rewardbias-mdp/1", "initial": [[0, "1"]], "next": [["success", 0]]}"#,
    )
    .unwrap();
    for (args, needle) in [
        (vec!["predict", "--mdp", s(&toy)], "pass --steps N"),
        (
            vec![
                "predict",
                "--mdp",
                s(&toy),
                "--steps",
                "3",
                "--env",
                "empty",
            ],
            "drop --env",
        ),
        (
            vec!["predict", "--mdp", s(&plain), "--steps", "3"],
            "or pass --class tabular",
        ),
        (
            vec![
                "predict",
                "--mdp",
                s(&stoch),
                "--steps",
                "3",
                "--class",
                "tabular",
            ],
            "pass a deterministic file",
        ),
        (
            vec![
                "predict",
                "--mdp",
                s(&no_limit),
                "--steps",
                "3",
                "--class",
                "tabular",
            ],
            "add \"max_steps\"",
        ),
    ] {
        let o = rb(&args);
        let e = fails_with(&o, 2, needle);
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(stdout(&o).is_empty());
    }
    // Without observations the tabular class plays.
    let out = ok_stdout(&[
        "predict",
        "--mdp",
        s(&plain),
        "--steps",
        "3",
        "--class",
        "tabular",
    ]);
    assert!(!out.is_empty());
}
