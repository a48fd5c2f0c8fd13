//! Bring your own discriminator, through the binary: `states --pairs`, `verify --reward-table`
//! and `verify --discriminator occupancy`.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use crate::binary::{ok_stdout, rb, scratch_file};
use crate::common::oracle_table;
use num_rational::BigRational;
use num_traits::Zero;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdp::pairs::Pairs;
use rewardbias::rational::{self, Gamma};
use rewardbias::rewards::RewardFn;
use rewardbias::verify::{self, Discriminator, ExpertMode, Options};

/// The fields of a verify JSON row that say what optimal agents do.
fn verdict(row: &serde_json::Value) -> Vec<serde_json::Value> {
    [
        "success_min",
        "success_max",
        "success_exact",
        "outcomes",
        "initial_value_exact",
        "thresholds",
        "blackwell",
    ]
    .iter()
    .map(|k| row[*k].clone())
    .collect()
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).expect("verify prints JSON")
}

/// `verify --env ENV` with each of `rows` as a `--reward`, then `extra`.
fn verify_args<'a>(env: &'a str, rows: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["verify", "--env", env];
    for r in rows {
        args.extend(["--reward", r]);
    }
    args.extend(extra);
    args
}

/// The JSON report of [`verify_args`], which must succeed.
fn verify_json(env: &str, rows: &[&str], extra: &[&str]) -> serde_json::Value {
    let mut extra = extra.to_vec();
    extra.extend(["--format", "json"]);
    json(&ok_stdout(&verify_args(env, rows, &extra)))
}

#[test]
fn oracle_table_gives_verify_results_on_every_task() {
    let gamma = Gamma::new(rational::q(99, 100)).unwrap();
    let opts = Options::new(gamma);
    for env in EnvKind::ALL {
        let pairs = Pairs::build(EnvSpec::new(env, Variant::Paper));
        let name = env.gym_id();
        let rows = [RewardFn::Positive, RewardFn::Negative, RewardFn::Neutral];
        let want = verify_json(name, &rows.map(|r| r.name()), &[]);
        for (k, row) in rows.iter().enumerate() {
            let (pair, _) = verify::row_rewards(*row, &opts).unwrap();
            let path = scratch_file(&format!("byo-{name}-{}.jsonl", row.name()));
            let text = oracle_table(
                &pairs,
                &format!("\"{}\"", rational::format(&pair.expert)),
                &format!("\"{}\"", rational::format(&pair.other)),
            );
            std::fs::write(&path, text).unwrap();
            let table = [
                "--reward-table",
                path.to_str().unwrap(),
                "--table-kind",
                "reward",
            ];
            let got = verify_json(name, &[row.name()], &table);
            assert_eq!(got["discriminator"], "table");
            let (g, w) = (&got["rows"][0], &want["rows"][k]);
            assert_eq!(g["reward"], w["reward"]);
            assert_eq!(verdict(g), verdict(w), "{name} {row}");
            assert_eq!(g["guarantee"], "exact");
            // A non-succeeding optimum comes with a witness, as in verify.
            assert_eq!(
                g["witness"].is_null(),
                w["witness"].is_null(),
                "{name} {row}"
            );
        }
    }
}

#[test]
fn logit_and_d_tables_give_the_imperfect_oracle() {
    // `verify --eps 1/100` pays the row's f64 formula at the logit of D = 0.99 / 0.01.
    let h = (-0.01f64).ln_1p() - 0.01f64.ln();
    for env in [EnvKind::Empty, EnvKind::DoorKey] {
        let pairs = Pairs::build(EnvSpec::new(env, Variant::Paper));
        let name = env.gym_id();
        let rows = ["positive", "neutral", "negative"];
        let want = verify_json(name, &rows, &["--eps", "1/100"]);
        let logit = scratch_file(&format!("byo-{name}-logit.jsonl"));
        std::fs::write(
            &logit,
            oracle_table(&pairs, &format!("{h}"), &format!("{}", -h)),
        )
        .unwrap();
        let d = scratch_file(&format!("byo-{name}-d.csv"));
        let mut csv = String::from("id,value\n");
        for line in oracle_table(&pairs, "0.99", "0.01").lines() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            writeln!(csv, "{},{}", v["id"], v["value"]).unwrap();
        }
        std::fs::write(&d, csv).unwrap();
        for (path, kind) in [(&logit, "logit"), (&d, "d")] {
            let table = [
                "--reward-table",
                path.to_str().unwrap(),
                "--table-kind",
                kind,
            ];
            let got = verify_json(name, &rows, &table);
            for k in 0..3 {
                let (g, w) = (&got["rows"][k], &want["rows"][k]);
                assert_eq!(g["guarantee"], "exact-for-doubles");
                for f in ["success_min", "success_max", "outcomes", "blackwell"] {
                    assert_eq!(g[f], w[f], "{name} {kind} {} {f}", w["reward"]);
                }
                // The logits are the eps rows' doubles, so the thresholds are theirs exactly;
                // `1 - 0.99` is not 0.01 in f64, so kind d's rewards (and the roots they give)
                // differ in the last bits, but not where success changes or to what.
                let (gt, wt) = (&g["thresholds"], &w["thresholds"]);
                if kind == "logit" {
                    assert_eq!(gt, wt, "{name} {kind} {} thresholds", w["reward"]);
                }
                let n = wt.as_array().unwrap().len();
                assert_eq!(
                    gt.as_array().unwrap().len(),
                    n,
                    "{name} {kind} {}",
                    w["reward"]
                );
                for i in 0..n {
                    for f in ["success_below", "success_above"] {
                        assert_eq!(gt[i][f], wt[i][f], "{name} {kind} {} {f}", w["reward"]);
                    }
                    let (a, b) = (
                        gt[i]["value"].as_f64().unwrap(),
                        wt[i]["value"].as_f64().unwrap(),
                    );
                    assert!((a - b).abs() < 1e-9, "{name} {kind}: threshold {a} vs {b}");
                }
            }
        }
    }
}

#[test]
fn bad_tables_are_one_line_errors() {
    let pairs = Pairs::build(EnvSpec::new(EnvKind::Empty, Variant::Paper));
    let n = pairs.n_pairs();
    let good: Vec<String> = (0..n)
        .map(|i| format!("{{\"id\":{i},\"value\":0.5}}"))
        .collect();
    let with = |edit: &dyn Fn(&mut Vec<String>)| {
        let mut v = good.clone();
        edit(&mut v);
        v.join("\n") + "\n"
    };
    let cases: Vec<(&str, String, &str, &[&str])> = vec![
        (
            "missing",
            with(&|v| {
                v.remove(5);
            }),
            "d",
            &["missing.jsonl", "id", "5"],
        ),
        (
            "duplicate",
            with(&|v| v[7] = "{\"id\":3,\"value\":0.5}".into()),
            "d",
            &["duplicate.jsonl", "jsonl:8:", "id", "twice"],
        ),
        (
            "nonfinite",
            with(&|v| v[2] = "{\"id\":2,\"value\":\"NaN\"}".into()),
            "logit",
            &["nonfinite.jsonl", "jsonl:3:", "value"],
        ),
        (
            "unknown",
            with(&|v| v.push(format!("{{\"id\":{n},\"value\":0.5}}"))),
            "d",
            &["unknown.jsonl", "id"],
        ),
        (
            "outside",
            with(&|v| v[0] = "{\"id\":0,\"value\":1}".into()),
            "d",
            &["outside.jsonl", "jsonl:1:", "value", "(0, 1)"],
        ),
    ];
    for (name, text, kind, needles) in cases {
        let path = scratch_file(&format!("byo-{name}.jsonl"));
        std::fs::write(&path, text).unwrap();
        let table = [
            "--reward-table",
            path.to_str().unwrap(),
            "--table-kind",
            kind,
        ];
        let o = rb(&verify_args("empty", &["neutral"], &table));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}: accepted");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
        for needle in needles {
            assert!(err.contains(needle), "{name}: '{needle}' not in {err}");
        }
    }
    // Flag combinations the table cannot honour.
    let path = scratch_file("byo-flags.jsonl");
    std::fs::write(&path, good.join("\n")).unwrap();
    let p = path.to_str().unwrap();
    for args in [
        vec!["verify", "--env", "empty", "--reward-table", p],
        vec!["verify", "--reward-table", p, "--table-kind", "d"],
        vec![
            "verify",
            "--env",
            "empty",
            "--reward-table",
            p,
            "--table-kind",
            "reward",
        ],
        vec![
            "verify",
            "--env",
            "empty",
            "--reward-table",
            p,
            "--table-kind",
            "x",
        ],
        vec!["verify", "--env", "empty", "--table-kind", "d"],
    ] {
        let o = rb(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && !err.contains("panicked"),
            "{args:?}: {err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn states_pairs_round_trip_jsonl_and_npz() {
    let pairs = Pairs::build(EnvSpec::new(EnvKind::DoorKey, Variant::Paper));
    let count: usize = ok_stdout(&["states", "--env", "doorkey", "--pairs", "--count"])
        .trim()
        .parse()
        .unwrap();
    assert_eq!(count, pairs.n_pairs());
    let text = ok_stdout(&["states", "--env", "doorkey", "--pairs"]);
    let keys: BTreeSet<&str> = ["id", "state", "action", "next", "end", "initial_p", "obs"].into();
    let mut total = BigRational::zero();
    let mut lines = 0;
    for (k, line) in text.lines().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let have: BTreeSet<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(have, keys, "line {k}");
        assert_eq!(v["id"], k);
        let (s, a) = (k / 7, k % 7);
        assert_eq!(v["state"], s);
        assert_eq!(v["action"], a);
        assert_eq!(v["next"].is_null(), !v["end"].is_null(), "line {k}");
        assert_eq!(v["next"].as_u64().map(|x| x as u32), pairs.next_state(k));
        if a == 0 {
            total += rational::parse(v["initial_p"].as_str().unwrap()).unwrap();
        }
        lines += 1;
    }
    assert_eq!(lines, pairs.n_pairs());
    assert_eq!(total, BigRational::from_integer(1.into()));
    let npz = scratch_file("byo-doorkey.npz");
    ok_stdout(&[
        "states",
        "--env",
        "doorkey",
        "--pairs",
        "--format",
        "npz",
        "-o",
        npz.to_str().unwrap(),
    ]);
    let mut z = ndarray_npy::NpzReader::new(std::fs::File::open(&npz).unwrap()).unwrap();
    let state: ndarray::Array1<u32> = z.by_name("state").unwrap();
    let next: ndarray::Array1<i64> = z.by_name("next").unwrap();
    assert_eq!(state.len(), pairs.n_pairs());
    for (k, line) in text.lines().enumerate().step_by(97) {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(v["state"], state[k]);
        assert_eq!(v["next"].as_i64().unwrap_or(-1), next[k]);
    }
    // npz needs a file, and csv is not a pairs format.
    assert!(
        !rb(&["states", "--env", "doorkey", "--pairs", "--format", "npz"])
            .status
            .success()
    );
    assert!(
        !rb(&["states", "--env", "doorkey", "--pairs", "--format", "csv"])
            .status
            .success()
    );
}

/// A hand-built component: 0 -forward-> 1 -forward-> success is the expert's path; 0 -left->
/// 2 -forward-> 0 leaves it (2's shortest action is forward, but the expert never visits 2).
/// Every other action stays put. Under the positive row (expert 1, other 0) at gamma 0.99 the
/// action oracle pays the cycle 0, 2, 0, ... 0 + 1 + 0 + 1 ... = 0.99 / (1 - 0.99^2) ~ 49.7 >
/// 1 + 0.99 (walk to success), so the optimum loops; the occupancy oracle pays nothing on
/// (2, forward), the cycle is worth 0, and the optimum walks to success.
#[test]
fn occupancy_pays_only_the_expert_support() {
    use rewardbias::mdp::{expert, Component, Transition};
    use rewardbias::solve::{self, outcomes, Method, Outcome, TerminalKind, TerminalValues};
    let (left, fwd) = (0usize, 2usize);
    let mut next = vec![Transition::State(0); 21];
    for s in 0..3u32 {
        for a in 0..7 {
            next[s as usize * 7 + a] = Transition::State(s);
        }
    }
    next[fwd] = Transition::State(1);
    next[left] = Transition::State(2);
    next[7 + fwd] = Transition::Success;
    next[14 + fwd] = Transition::State(0);
    let (dist, shortest) = expert::shortest_paths(3, &next);
    assert_eq!(shortest, vec![1 << fwd, 1 << fwd, 1 << fwd]);
    let st = rewardbias::envs::Env::new(EnvSpec::new(EnvKind::Empty, Variant::Paper)).state;
    let c = Component {
        states: vec![st.clone(), st.clone(), st],
        next,
        initial: vec![(0, BigRational::from_integer(1.into()))],
        dist,
        shortest,
        merged_layouts: 1,
    };
    let gamma = Gamma::new(rational::q(99, 100)).unwrap();
    let outcome = |disc| {
        let mut d = verify::oracle_det(&c, ExpertMode::First, disc);
        d.reward_values = vec![BigRational::zero(), BigRational::from_integer(1.into())];
        let paid: Vec<usize> = (0..21).filter(|&k| d.reward[k] == 1).collect();
        let sol = solve::solve(
            &d,
            &gamma,
            &TerminalValues::zero(),
            Method::ExactPolicyCertificate,
        )
        .unwrap();
        (
            paid,
            outcomes::analyse(&d, &sol).canonical[0],
            sol.value(0).unwrap(),
        )
    };
    let (paid, out, v) = outcome(Discriminator::Action);
    assert_eq!(paid, vec![fwd, 7 + fwd, 14 + fwd]);
    assert!(matches!(out, Outcome::Loop { .. }));
    assert_eq!(
        v,
        rational::q(99, 100) / (rational::q(1, 1) - rational::q(9801, 10000))
    );
    let (paid, out, v) = outcome(Discriminator::Occupancy);
    assert_eq!(paid, vec![fwd, 7 + fwd]);
    assert_eq!(out, Outcome::Terminal(TerminalKind::Success));
    assert_eq!(v, rational::q(199, 100));
}

#[test]
fn occupancy_flag_reaches_the_report() {
    let a = verify_json("doorkey", &["positive"], &[]);
    let o = verify_json("doorkey", &["positive"], &["--discriminator", "occupancy"]);
    assert_eq!(a["discriminator"], "action");
    assert_eq!(o["discriminator"], "occupancy");
    // The occupancy oracle pays the expert value on fewer pairs, so the optimal value of the
    // start cannot be higher than the action oracle's under a reward with other = 0.
    let v = |j: &serde_json::Value| {
        rational::parse(j["rows"][0]["initial_value_exact"].as_str().unwrap()).unwrap()
    };
    assert!(v(&o) <= v(&a));
}

/// A table with many distinct rewards (as a learned `D` has) is solved at the given gamma by
/// default and its thresholds are skipped with the reason; `--thresholds` computes them.
#[test]
fn large_tables_get_thresholds_on_request() {
    let pairs = Pairs::build(EnvSpec::new(EnvKind::Empty, Variant::Paper));
    let text: String = (0..pairs.n_pairs())
        .map(|i| {
            format!(
                "{{\"id\":{i},\"value\":{}}}\n",
                0.2 + 0.6 * (i % 97) as f64 / 97.0
            )
        })
        .collect();
    let path = scratch_file("byo-many-values.jsonl");
    std::fs::write(&path, text).unwrap();
    let table = [
        "--reward-table",
        path.to_str().unwrap(),
        "--table-kind",
        "d",
    ];
    let name = EnvKind::Empty.gym_id();
    let plain = verify_json(name, &["neutral"], &table);
    let row = &plain["rows"][0];
    assert!(row["thresholds"].as_array().unwrap().is_empty());
    assert!(row["blackwell"].is_null());
    let why = row["thresholds_skipped"].as_str().expect("a reason");
    assert!(why.contains("--thresholds"), "{why}");
    let mut with = table.to_vec();
    with.push("--thresholds");
    let full = verify_json(name, &["neutral"], &with);
    let row2 = &full["rows"][0];
    assert!(row2.get("thresholds_skipped").is_none());
    assert!(!row2["blackwell"].is_null());
    assert_eq!(verdict_at_gamma(row), verdict_at_gamma(row2));
}

fn verdict_at_gamma(row: &serde_json::Value) -> Vec<serde_json::Value> {
    ["success_min", "success_max", "outcomes", "witness"]
        .iter()
        .map(|k| row[*k].clone())
        .collect()
}
