//! The learned runs' pictures: `phase --overlay` (learned runs over a phase diagram) and
//! `learned-witness` (a run's greedy path from each witness's start), on the committed
//! table1 runs.

use rewardbias::envs::pixels::witness::start_state;
use rewardbias::envs::{Action, EnvKind, EnvSpec, Variant};
use rewardbias::phase::overlay::theta_of;
use rewardbias::rewards::RewardFn;

use crate::binary::{fails_with, ok, ok_stdout, rb};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("rb-pictures-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The direction of `(f(D on), f(D off))`: log D's (log 1/2, log 1/4) is (1 : 2) in the third
/// quadrant, neutral at D on = 1/2 points straight down, the constant rows at their oracle.
#[test]
fn overlay_directions() {
    let th = theta_of(RewardFn::Negative, 0.5, 0.25);
    assert!((th - (-2.0f64).atan2(-1.0)).abs() < 1e-12, "{th}");
    let th = theta_of(RewardFn::Neutral, 0.5, 0.1);
    assert!((th + std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{th}");
    let th = theta_of(RewardFn::ConstNegative, 0.3, 0.2);
    assert!((th - (-1.0f64).atan2(-1.0)).abs() < 1e-12, "{th}");
}

/// The overlay adds the learned paths to its task's diagram only, and nothing else changes
/// for the other diagrams; bad overlays are refused naming the field.
#[test]
fn overlay_draws_on_its_task() {
    let d = tmp("overlay");
    let ov = d.join("ov.json");
    std::fs::write(
        &ov,
        r#"{"paths": [{"env": "empty", "reward": "negative", "label": "seed 1", "gamma": "99/100",
            "d": [[0.5, 0.4], [0.55, 0.2]]}]}"#,
    )
    .unwrap();
    let (a, b) = (d.join("a"), d.join("b"));
    let base = [
        "phase",
        "--env",
        "empty",
        "--env",
        "distshift1",
        "--support",
        "occupancy",
    ];
    let grid = ["--gammas", "4", "--thetas", "4", "--format", "csv"];
    let mut with = base.to_vec();
    with.extend(grid);
    with.extend([
        "--svg",
        a.to_str().unwrap(),
        "--overlay",
        ov.to_str().unwrap(),
    ]);
    ok(rb(&with));
    let mut without = base.to_vec();
    without.extend(grid);
    without.extend(["--svg", b.to_str().unwrap()]);
    ok(rb(&without));
    let read = |dir: &std::path::Path, env: &str| {
        std::fs::read_to_string(dir.join(format!("phase-{env}-occupancy.svg"))).unwrap()
    };
    let (ea, eb) = (read(&a, "empty"), read(&b, "empty"));
    assert!(ea.contains("learned negative") && !eb.contains("learned negative"));
    assert!(ea.len() > eb.len());
    assert_eq!(read(&a, "distshift1"), read(&b, "distshift1"));
    // Refusals: without --svg, a DAC row on the plane without absorbing reward, a D outside (0, 1).
    let mut no_svg = base.to_vec();
    no_svg.extend(grid);
    no_svg.extend(["--overlay", ov.to_str().unwrap()]);
    fails_with(&rb(&no_svg), 2, "--svg");
    for (text, needle) in [
        (
            r#"{"paths": [{"env": "empty", "reward": "dac", "gamma": "0.99", "d": [[0.5, 0.4]]}]}"#,
            "--absorbing 1:1",
        ),
        (
            r#"{"paths": [{"env": "empty", "reward": "neutral", "gamma": "0.99", "d": [[0.5, 1.4]]}]}"#,
            "paths[0].d[0]",
        ),
        (
            r#"{"paths": [{"env": "nowhere", "reward": "neutral", "gamma": "0.99", "d": []}]}"#,
            "paths[0].env",
        ),
    ] {
        std::fs::write(&ov, text).unwrap();
        let mut bad = base.to_vec();
        bad.extend(grid);
        bad.extend([
            "--svg",
            a.to_str().unwrap(),
            "--overlay",
            ov.to_str().unwrap(),
        ]);
        let o = rb(&bad);
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(e.contains(needle), "{e}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// The learned run's greedy path, replayed from the witness's start with the task's own step,
/// ends as the report says: a success reaches the goal, a loop returns to the state where its
/// cycle starts; and `witness` draws the report.
#[test]
fn learned_witness_replays() {
    let d = tmp("learned");
    let report = d.join("oracle.json");
    let v = ok_stdout(&[
        "verify",
        "--env",
        "empty",
        "--env",
        "redbluedoors",
        "--reward",
        "neutral",
        "--gamma",
        "99/100",
        "--format",
        "json",
    ]);
    std::fs::write(&report, &v).unwrap();
    let mut ends = Vec::new();
    for env in ["empty", "redbluedoors"] {
        let run = format!("results/table1/runs/{env}/neutral/seed1");
        let out = ok_stdout(&["learned-witness", &run, report.to_str().unwrap()]);
        let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
        let rows = doc["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 1, "{out}");
        let w = &rows[0]["witness"];
        let kind: EnvKind = rows[0]["env"].as_str().unwrap().parse().unwrap();
        let spec = EnvSpec::new(kind, Variant::Paper);
        let mut s = start_state(kind, &w["initial_state"], "test").unwrap();
        let mut states = vec![s.clone()];
        let mut last = None;
        for a in w["actions"].as_array().unwrap() {
            let act = Action::ALL
                .into_iter()
                .find(|x| x.name() == a.as_str().unwrap())
                .unwrap();
            last = Some(s.step(spec, act));
            let mut k = s.clone();
            k.step_count = 0;
            states.push(k);
        }
        let end = w["end"].as_str().unwrap().to_string();
        match end.as_str() {
            "success" => assert!(last.unwrap().terminated && last.unwrap().reward > 0.0),
            "failure" => assert!(last.unwrap().terminated && last.unwrap().reward == 0.0),
            "loop" => {
                let c = w["cycle_start"].as_u64().unwrap() as usize;
                let mut first = states[c].clone();
                first.step_count = 0;
                assert_eq!(states.last().unwrap(), &first);
            }
            e => panic!("unexpected end {e}"),
        }
        ends.push(end);
        let lr = d.join(format!("{env}.json"));
        std::fs::write(&lr, &out).unwrap();
        let pics = d.join(format!("w-{env}"));
        let listed = ok_stdout(&[
            "witness",
            lr.to_str().unwrap(),
            "-o",
            pics.to_str().unwrap(),
        ]);
        assert!(
            listed.contains(&format!("{env}-neutral-learned.svg")),
            "{listed}"
        );
    }
    // A report for another variant is refused naming the field.
    let other = ok_stdout(&[
        "verify",
        "--env",
        "empty",
        "--reward",
        "neutral",
        "--variant",
        "reference",
        "--format",
        "json",
    ]);
    std::fs::write(&report, other).unwrap();
    fails_with(
        &rb(&[
            "learned-witness",
            "results/table1/runs/empty/neutral/seed1",
            report.to_str().unwrap(),
        ]),
        2,
        "variant",
    );
    std::fs::remove_dir_all(&d).unwrap();
}
