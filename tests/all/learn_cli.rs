//! `rewardbias demos` and `rewardbias train` end to end: the files they write, and clear
//! errors with a non-zero exit (never a panic) for bad input.

use crate::binary::{rb, scratch_file, stderr};
use std::process::Output;

const TINY: [&str; 12] = [
    "--frames",
    "1024",
    "--num-envs",
    "2",
    "--num-steps",
    "256",
    "--num-minibatches",
    "4",
    "--disc-steps",
    "2",
    "--disc-batch-size",
    "64",
];

fn train(extra: &[&str]) -> Output {
    let mut args = vec!["train"];
    args.extend_from_slice(extra);
    rb(&args)
}

#[test]
fn train_writes_the_run_files() {
    let dir = scratch_file("learn-run");
    let d = dir.to_str().unwrap();
    let mut args = vec![
        "--env",
        "doorkey",
        "--reward",
        "neutral",
        "--seed",
        "2",
        "--demo-episodes",
        "20",
        "--eval-episodes",
        "3,7",
        "-o",
        d,
    ];
    args.extend_from_slice(&TINY);
    let o = train(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let curve = read("curve.csv");
    assert_eq!(curve.lines().count(), 3, "{curve}");
    assert!(curve.starts_with("update,frames,episodes,env_return,success_rate,"));
    assert!(!curve.lines().next().unwrap().contains("fps"));
    assert_eq!(read("timing.csv").lines().count(), 3);
    let eval = read("eval.csv");
    // The same rows as `reproduce` writes: the first evaluation is the paper's protocol.
    assert!(
        eval.starts_with("eval,episodes,successes,success_rate,mean_return,std_return\n"),
        "{eval}"
    );
    assert!(
        eval.lines().nth(1).unwrap().starts_with("protocol,3,"),
        "{eval}"
    );
    assert!(
        eval.lines().nth(2).unwrap().starts_with("large,7,"),
        "{eval}"
    );
    let cfg = read("config.toml");
    assert!(cfg.contains("env = \"doorkey\"") && cfg.contains("reward = \"neutral\""));
    assert!(
        cfg.contains("[train]") && cfg.contains("frames = 1024"),
        "{cfg}"
    );

    // Bit-reproducible: the same command gives the same curve.csv.
    let again = scratch_file("learn-run-again");
    let mut args2 = args.clone();
    let n = args2.len();
    args2[n - TINY.len() - 1] = again.to_str().unwrap();
    assert!(train(&args2).status.success());
    assert_eq!(
        std::fs::read(dir.join("curve.csv")).unwrap(),
        std::fs::read(again.join("curve.csv")).unwrap()
    );
}

#[test]
fn train_uses_the_paper_budget_when_frames_is_not_given() {
    // Empty's budget is 2e5 frames = 12 updates of 16384.
    let dir = scratch_file("learn-empty-default");
    let o = train(&[
        "--env",
        "empty",
        "--env-reward",
        "--seed",
        "1",
        "--eval-episodes",
        "5",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cfg = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(cfg.contains("frames = 200000") && cfg.contains("num_steps = 2048"));
    assert_eq!(
        std::fs::read_to_string(dir.join("curve.csv"))
            .unwrap()
            .lines()
            .count(),
        13
    );
}

fn assert_fails(args: &[&str], code: i32, needle: &str) {
    let o = train(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {e}");
    assert!(e.contains(needle), "{args:?}: {e}");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn train_rejects_bad_input_clearly() {
    let d = scratch_file("learn-bad");
    let d = d.to_str().unwrap();
    let base = ["--seed", "1", "-o", d];
    let with = |extra: &[&'static str]| -> Vec<&str> {
        let mut v: Vec<&str> = extra.to_vec();
        v.extend_from_slice(&base);
        v
    };
    assert_fails(
        &with(&["--env", "nope", "--env-reward"]),
        2,
        "unknown env 'nope'",
    );
    assert_fails(
        &with(&["--env", "empty", "--reward", "bogus"]),
        2,
        "unknown reward",
    );
    assert_fails(&with(&["--env", "empty"]), 2, "--env-reward");
    assert_fails(
        &with(&["--env", "empty", "--env-reward", "--reward", "neutral"]),
        2,
        "cannot be used with",
    );
    assert_fails(
        &with(&["--env", "empty", "--env-reward", "--num-minibatches", "7"]),
        2,
        "num_minibatches must divide",
    );
    assert_fails(
        &with(&["--env", "empty", "--env-reward", "--eval-episodes", "0"]),
        2,
        "--eval-episodes",
    );
    // An output directory that cannot be created.
    let file = scratch_file("learn-a-file");
    std::fs::create_dir_all(file.parent().unwrap()).unwrap();
    std::fs::write(&file, "x").unwrap();
    let under = file.join("dir");
    assert_fails(
        &[
            "--env",
            "empty",
            "--env-reward",
            "--seed",
            "1",
            "-o",
            under.to_str().unwrap(),
        ],
        1,
        "cannot create the output directory",
    );
}

#[test]
fn demos_writes_checked_jsonl() {
    let f = scratch_file("learn-gotodoor.jsonl");
    let o = rb(&[
        "demos",
        "--env",
        "gotodoor",
        "-n",
        "25",
        "-o",
        f.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let eps = rewardbias::gail::minigrid::demos::read_jsonl(&f).unwrap();
    assert_eq!(eps.len(), 25);
    assert!(eps.iter().all(|e| e.env_return > 0.0));
    let o = rb(&[
        "demos",
        "--env",
        "nope",
        "-n",
        "2",
        "-o",
        f.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// `train -o DIR` writes the same bytes as the committed `reproduce` runs of the cheapest
/// cell of every reward row (results/table1, Empty, seed 1: about 1.5 M frames in all), so a
/// code change that alters any row's results cannot land without re-running the scenario.
/// Compared whole: `curve.csv`, `eval.csv`, every checkpoint file and `done.json` except its
/// `commit` line (which names the binary, not the results); `timing.csv` is machine time.
#[test]
fn train_reproduces_the_committed_table1_runs_of_every_row() {
    let base = std::env::temp_dir().join(format!("rb-train-t1-{}", std::process::id()));
    let committed_dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/table1/runs/empty");
    let mut rows: Vec<String> = std::fs::read_dir(&committed_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    rows.sort();
    assert!(
        rows.len() >= 8,
        "results/table1 has every row of table1: {rows:?}"
    );
    let without_commit = |b: Vec<u8>| -> String {
        String::from_utf8(b)
            .unwrap()
            .lines()
            .filter(|l| !l.trim_start().starts_with("\"commit\""))
            .collect::<Vec<_>>()
            .join("\n")
    };
    for row in &rows {
        let dir = base.join(row);
        let d = dir.to_str().unwrap();
        let mut args = vec!["--env", "empty", "--seed", "1", "-o", d];
        if row == "env-reward" {
            args.push("--env-reward");
        } else {
            args.extend(["--reward", row.as_str()]);
        }
        let o = train(&args);
        assert!(o.status.success(), "{row}: {}", stderr(&o));
        let theirs = committed_dir.join(row).join("seed1");
        let mut files = vec!["curve.csv".to_string(), "eval.csv".to_string()];
        for e in std::fs::read_dir(theirs.join("checkpoints")).unwrap() {
            files.push(format!(
                "checkpoints/{}",
                e.unwrap().file_name().to_string_lossy()
            ));
        }
        for f in &files {
            let ours = std::fs::read(dir.join(f)).unwrap_or_default();
            assert!(
                ours == std::fs::read(theirs.join(f)).unwrap(),
                "{row}: {f} differs from results/table1/runs/empty/{row}/seed1/{f}"
            );
        }
        assert_eq!(
            without_commit(std::fs::read(dir.join("done.json")).unwrap()),
            without_commit(std::fs::read(theirs.join("done.json")).unwrap()),
            "{row}: done.json differs from the committed run"
        );
    }
    std::fs::remove_dir_all(&base).ok();
}
