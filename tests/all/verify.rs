//! The main job end to end: `verify` output contract, bad input, and the claims on the real
//! MDPs (each `proofs/claim*.md` names the test here that checks it).

use rewardbias::envs::EnvKind;
use rewardbias::rewards::RewardFn;
use rewardbias::verify::{self, claims, claims::Verdict, Options};

use crate::binary::rb;
use rewardbias::rational::{q, Gamma};

#[test]
fn json_has_the_documented_fields() {
    let o = rb(&[
        "verify",
        "--gamma",
        "0.99",
        "--env",
        "distshift1",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["gamma"], "99/100");
    assert_eq!(v["variant"], "paper");
    assert_eq!(v["horizon"], "infinite");
    assert_eq!(v["expert"], "first");
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8, "all rows but FAIRL, which needs --eps");
    for r in rows {
        for f in [
            "env",
            "reward",
            "initial_states",
            "success_min",
            "success_max",
            "success_exact",
            "outcomes",
            "guarantee",
            "witness",
            "thresholds",
        ] {
            assert!(r.get(f).is_some(), "row lacks {f}: {r}");
        }
        for f in ["success", "failure", "loop", "timeout"] {
            assert!(r["outcomes"][f].is_f64(), "outcomes lacks {f}");
        }
        assert_eq!(r["env"], "MiniGrid-DistShift1-v0");
        assert_eq!(r["guarantee"], "exact");
    }
    let neg = rows.iter().find(|r| r["reward"] == "negative").unwrap();
    assert_eq!(neg["success_exact"], "1");
    assert!(neg["witness"].is_null());
    let c = rows
        .iter()
        .find(|r| r["reward"] == "const-negative")
        .unwrap();
    assert_eq!(c["witness"]["end"], "failure");
    assert_eq!(
        c["witness"]["actions"],
        serde_json::json!(["forward", "forward"])
    );
}

#[test]
fn csv_has_one_row_per_task_and_reward() {
    let o = rb(&[
        "verify", "--env", "empty", "--reward", "positive", "--reward", "neutral", "--format",
        "csv",
    ]);
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3);
    assert!(
        lines[0].starts_with("gamma,variant,horizon,expert,env,reward,initial_states,success_min")
    );
}

#[test]
fn bad_gamma_is_a_one_line_error_with_exit_code_2() {
    for g in ["NaN", "0", "1", "1.5", "-0.1", "abc", "inf", "1/0"] {
        let o = rb(&["verify", "--gamma", g]);
        assert_eq!(o.status.code(), Some(2), "gamma {g}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("--gamma"), "{err}");
    }
}

#[test]
fn bad_env_reward_and_eps_are_errors_with_exit_code_2() {
    for args in [
        vec!["verify", "--env", "nosuch"],
        vec!["verify", "--reward", "nosuch"],
        vec!["verify", "--eps", "0.5"],
        vec!["verify", "--eps", "0"],
        vec!["verify", "--reward", "fairl"],
        vec!["verify", "--horizon", "forever"],
    ] {
        let o = rb(&args);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    }
}

#[test]
fn gamma_decimal_is_read_exactly() {
    assert_eq!(rewardbias::rational::parse("0.99"), Some(q(99, 100)));
    assert_eq!(rewardbias::rational::parse("99/100"), Some(q(99, 100)));
    assert_eq!(rewardbias::rational::parse(".5"), Some(q(1, 2)));
    assert_eq!(rewardbias::rational::parse("NaN"), None);
    assert_eq!(rewardbias::rational::parse("1e-3"), Some(q(1, 1000)));
    assert_eq!(rewardbias::rational::parse("1e99999"), None);
}

fn opts(env: EnvKind) -> Options {
    let mut o = Options::new(Gamma::new(q(99, 100)).unwrap());
    o.envs = vec![env];
    o
}

/// The claims of one task, computed once per test binary (they take seconds).
fn verdict(env: EnvKind, claim: u8) -> claims::ClaimRow {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<EnvKind, Arc<OnceLock<Vec<claims::ClaimRow>>>>>> =
        OnceLock::new();
    let cell = CACHE
        .get_or_init(Default::default)
        .lock()
        .unwrap()
        .entry(env)
        .or_default()
        .clone();
    let rows = cell.get_or_init(|| claims::check_all(&opts(env), |_| {}).unwrap());
    rows.iter().find(|r| r.claim == claim).unwrap().clone()
}

/// proofs/claim1-positive-survival.md: the golden-ratio threshold holds on Empty, DoorKey,
/// DistShift1 and RedBlueDoors, and is refuted on GoToDoor (survival bias from 0.5188).
#[test]
fn claim1_positive_threshold_on_the_real_mdps() {
    for env in [EnvKind::Empty, EnvKind::DistShift1] {
        assert_eq!(verdict(env, 1).verdict, Verdict::Confirmed, "{env:?}");
    }
    let g = verdict(EnvKind::GoToDoor, 1);
    assert_eq!(g.verdict, Verdict::Refuted);
    let w = g.witness.expect("a refutation carries a witness");
    assert_eq!(w.end, "loop");
    assert!(w.witness_return > w.expert_return);
}

/// proofs/claim2-neutral-loop.md: on every task some loop beats the expert at gamma = 0.99.
#[test]
fn claim2_neutral_loops_on_the_real_mdps() {
    for env in [EnvKind::Empty, EnvKind::DistShift1, EnvKind::GoToDoor] {
        let c = verdict(env, 2);
        assert_eq!(c.verdict, Verdict::Refuted, "{env:?}");
        let w = c.witness.unwrap();
        assert_eq!(w.end, "loop");
        assert!(w.cycle_start.is_some());
        let (wr, er) = (
            rewardbias::rational::parse(w.witness_return_exact.as_ref().unwrap()).unwrap(),
            rewardbias::rational::parse(w.expert_return_exact.as_ref().unwrap()).unwrap(),
        );
        assert!(wr > er, "the loop's exact return beats the expert's");
    }
}

/// proofs/claim3-neutral-termination.md and claim4/claim5: termination claims.
#[test]
fn termination_claims_on_the_real_mdps() {
    assert_eq!(verdict(EnvKind::Empty, 3).verdict, Verdict::NotApplicable);
    assert_eq!(verdict(EnvKind::DistShift1, 3).verdict, Verdict::Confirmed);
    let c4 = verdict(EnvKind::DistShift1, 4);
    assert_eq!(c4.verdict, Verdict::Confirmed);
    assert_eq!(c4.witness.unwrap().end, "failure");
    let c5 = verdict(EnvKind::DistShift1, 5);
    assert_eq!(c5.verdict, Verdict::Confirmed);
    assert_eq!(c5.witness.unwrap().end, "failure");
}

#[test]
fn verify_does_not_depend_on_the_thread_count() {
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut o = opts(EnvKind::DoorKey);
            o.rewards = vec![
                RewardFn::Positive,
                RewardFn::Neutral,
                RewardFn::ConstNegative,
            ];
            verify::output::json(&verify::run(&o, |_| {}).unwrap())
        })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn gamma_grid_sweeps_and_rejects_bad_specs() {
    let o = rb(&[
        "verify",
        "--env",
        "empty",
        "--reward",
        "neutral",
        "--gamma-grid",
        "0.5,0.99",
        "--format",
        "csv",
    ]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 2);
    assert!(rows[0].starts_with("1/2,") && rows[1].starts_with("99/100,"));
    let j = rb(&[
        "verify",
        "--env",
        "empty",
        "--reward",
        "neutral",
        "--gamma-grid",
        "0.5:0.9:3",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 3);
    for bad in ["0.5:1:3", "x", "0.9:0.5:3", "0.5:0.9:1"] {
        assert_eq!(
            rb(&["verify", "--gamma-grid", bad]).status.code(),
            Some(2),
            "{bad}"
        );
    }
}

#[test]
fn finite_horizons_and_expert_modes_are_labelled_and_consistent() {
    for args in [
        vec![
            "verify",
            "--env",
            "distshift1",
            "--horizon",
            "episode",
            "--format",
            "json",
        ],
        vec![
            "verify",
            "--env",
            "gotodoor",
            "--horizon",
            "30",
            "--format",
            "json",
        ],
        vec![
            "verify", "--env", "doorkey", "--expert", "all", "--format", "json",
        ],
    ] {
        let o = rb(&args);
        assert!(o.status.success(), "{args:?}");
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let finite = args.contains(&"--horizon");
        for r in v["rows"].as_array().unwrap() {
            assert_eq!(
                r["guarantee"],
                if finite { "float" } else { "exact" },
                "{args:?}"
            );
            let m = &r["outcomes"];
            let total: f64 = ["success", "failure", "loop", "timeout"]
                .iter()
                .map(|k| m[k].as_f64().unwrap())
                .sum();
            assert!((total - 1.0).abs() < 1e-12, "outcomes sum to {total}");
            if finite {
                assert_eq!(m["loop"], 0.0, "a finite horizon cannot loop");
            }
            assert!(r["success_min"].as_f64().unwrap() <= r["success_max"].as_f64().unwrap());
        }
    }
}

#[test]
fn the_shortest_horizon_times_out() {
    // One step is too few to reach the goal from DistShift1's start.
    let o = rb(&[
        "verify",
        "--env",
        "distshift1",
        "--reward",
        "negative",
        "--horizon",
        "1",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["rows"][0]["outcomes"]["timeout"], 1.0);
}
