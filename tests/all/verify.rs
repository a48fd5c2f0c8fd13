//! The main job end to end: `verify`'s output contract (thresholds, Blackwell verdict, exact
//! DAC windows, exact finite horizons), bad input, and the claims on the real MDPs checked
//! against facts derived outside the tool (closed forms, exact solves at other gammas).
//! `proofs/claim1..5` name the tests here that check them.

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
            "blackwell",
            "rewards",
        ] {
            assert!(r.get(f).is_some(), "row lacks {f}: {r}");
        }
        for f in ["success", "failure", "loop", "timeout"] {
            assert!(r["outcomes"][f].is_f64(), "outcomes lacks {f}");
        }
        assert_eq!(r["env"], "MiniGrid-DistShift1-v0");
        assert_eq!(r["guarantee"], "exact");
    }
    // The positive row's one threshold is the paper's closed form: the interval holds the
    // root of g^2 + g - 1 (checked here by its sign at the ends), and the polynomial changes
    // sign across it.
    let pos = rows.iter().find(|r| r["reward"] == "positive").unwrap();
    let t = pos["thresholds"].as_array().unwrap();
    assert_eq!(t.len(), 1, "{pos}");
    let t = &t[0];
    let lo = rewardbias::rational::parse(t["interval"][0].as_str().unwrap()).unwrap();
    let hi = rewardbias::rational::parse(t["interval"][1].as_str().unwrap()).unwrap();
    let golden = |x: &num_rational::BigRational| x * x + x - q(1, 1);
    assert!(golden(&lo) < q(0, 1) && golden(&hi) > q(0, 1), "{t}");
    let coeffs: Vec<num_rational::BigRational> = t["polynomial"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| rewardbias::rational::parse(c.as_str().unwrap()).unwrap())
        .collect();
    let eval =
        |x: &num_rational::BigRational| coeffs.iter().rev().fold(q(0, 1), |acc, c| acc * x + c);
    assert!(eval(&lo) * eval(&hi) < q(0, 1), "{t}");
    assert_eq!(t["decimal"], "0.618033988750");
    assert_eq!(t["is_paper_threshold"], true);
    assert_eq!(t["success_below"]["min_exact"], "1");
    assert_eq!(t["success_above"]["max_exact"], "0");
    assert_eq!(pos["blackwell"]["success_max_exact"], "0");
    let dac = rows.iter().find(|r| r["reward"] == "dac").unwrap();
    assert_eq!(dac["dac"]["guarantee"], "exact");
    assert!(!dac["dac"]["success_windows"].as_array().unwrap().is_empty());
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

/// proofs/claim1-positive-survival.md: confirmed where the complete set of changes is the
/// closed form alone; on GoToDoor the witness loop's exact return beats the expert's at a gamma
/// below the golden ratio, which the claim forbids.
#[test]
fn claim1_positive_threshold_on_the_real_mdps() {
    for env in [EnvKind::Empty, EnvKind::DistShift1] {
        let c = verdict(env, 1);
        assert_eq!(c.verdict, Verdict::Confirmed, "{env:?}");
        assert!(c.evidence.contains("0.618033988750"), "{}", c.evidence);
    }
    let g = verdict(EnvKind::GoToDoor, 1);
    assert_eq!(g.verdict, Verdict::Refuted);
    let w = g.witness.expect("a refutation carries a witness");
    assert_eq!(w.end, "loop");
    let (wr, er) = (
        rewardbias::rational::parse(w.witness_return_exact.as_ref().unwrap()).unwrap(),
        rewardbias::rational::parse(w.expert_return_exact.as_ref().unwrap()).unwrap(),
    );
    assert!(wr > er, "the loop's exact return beats the expert's");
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

/// proofs/claim3-neutral-termination.md and claim4/claim5: the termination claims. Claim 3's
/// verdict must agree with exact solves at gammas the checker never looked at.
#[test]
fn termination_claims_on_the_real_mdps() {
    assert_eq!(verdict(EnvKind::Empty, 3).verdict, Verdict::NotApplicable);
    let c3 = verdict(EnvKind::DistShift1, 3);
    assert_eq!(c3.verdict, Verdict::Confirmed);
    assert!(
        c3.evidence.contains("proved for every gamma"),
        "{}",
        c3.evidence
    );
    let prep = verify::prepare(
        rewardbias::envs::EnvSpec::new(EnvKind::DistShift1, rewardbias::envs::Variant::Paper),
        verify::ExpertMode::First,
    );
    let pair = RewardFn::Neutral.oracle(&q(1, 1)).unwrap();
    for g in [q(1, 1000), q(377, 1000), q(9_999_999, 10_000_000)] {
        let e = verify::evaluate_infinite(
            &prep,
            &pair,
            &q(0, 1),
            &Gamma::new(g.clone()).unwrap(),
            rewardbias::solve::Guarantee::Exact,
            false,
        )
        .unwrap();
        assert_eq!(e.mix.failure, q(0, 1), "gamma = {g}");
    }
    let c4 = verdict(EnvKind::DistShift1, 4);
    assert_eq!(c4.verdict, Verdict::Confirmed);
    assert!(
        c4.evidence.contains("false under the oracle"),
        "{}",
        c4.evidence
    );
    assert_eq!(c4.witness.unwrap().end, "failure");
    let c5 = verdict(EnvKind::DistShift1, 5);
    assert_eq!(c5.verdict, Verdict::HoldsByConstruction);
    assert_eq!(c5.guarantee, "by construction");
    assert_eq!(c5.witness.unwrap().end, "failure");
    // Each guarantee names what the verdict rests on.
    assert_eq!(
        verdict(EnvKind::DistShift1, 1).guarantee,
        "exact, every gamma"
    );
    assert_eq!(
        verdict(EnvKind::DistShift1, 3).guarantee,
        "proof (premises checked)"
    );
    assert!(
        c4.guarantee.ends_with("at gamma = 99/100"),
        "{}",
        c4.guarantee
    );
}

/// The Blackwell verdict (success above the last threshold) is what an exact solve at
/// gamma = 1 - 1e-12 finds.
#[test]
fn blackwell_agrees_with_gamma_near_one() {
    let near_one = Gamma::new(q(1, 1) - q(1, 1_000_000_000_000)).unwrap();
    for env in [EnvKind::Empty, EnvKind::GoToDoor] {
        let prep = verify::prepare(
            rewardbias::envs::EnvSpec::new(env, rewardbias::envs::Variant::Paper),
            verify::ExpertMode::First,
        );
        for row in [
            RewardFn::Positive,
            RewardFn::Neutral,
            RewardFn::ConstNegative,
        ] {
            let pair = row.oracle(&q(1, 1)).unwrap();
            let pic = verify::gamma_picture(&prep, &pair, &q(0, 1)).unwrap();
            let e = verify::evaluate_infinite(
                &prep,
                &pair,
                &q(0, 1),
                &near_one,
                rewardbias::solve::Guarantee::Exact,
                false,
            )
            .unwrap();
            let b = pic.step.between.last().unwrap();
            assert_eq!(
                (&b.min, &b.max),
                (&e.success_min, &e.success_max),
                "{env:?} {row:?}"
            );
        }
    }
}

#[test]
fn verify_does_not_depend_on_the_thread_count() {
    let run = |threads| {
        crate::common::on_threads(threads, || {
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
            assert_eq!(r["guarantee"], "exact", "{args:?}");
            if finite {
                assert!(r["thresholds"].as_array().unwrap().is_empty());
                assert!(r["blackwell"].is_null());
            } else {
                assert!(r["blackwell"].is_object());
            }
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

#[test]
fn thresholds_flag_is_a_no_op_and_polynomials_print_on_request() {
    let base = ["verify", "--env", "empty", "--reward", "positive"];
    let plain = rb(&base);
    let mut with = base.to_vec();
    with.push("--thresholds");
    assert_eq!(plain.stdout, rb(&with).stdout);
    let text = String::from_utf8(plain.stdout).unwrap();
    assert!(text.contains("0.618033988750 (1.000->0.000)"), "{text}");
    let mut polys = base.to_vec();
    polys.push("--show-polynomials");
    let text = String::from_utf8(rb(&polys).stdout).unwrap();
    assert!(text.contains("[-1, 1, 1]"), "{text}");
}

/// Empty over its whole episode (positive reward, gamma = 7/10, 144 steps: the agent loops,
/// then dashes to the goal in the last steps): an independent plain BigRational backward
/// induction here must agree with the shared-structure solver on every value and every
/// optimal set at time 0, ties included. (The sub-f64 decision itself is tested on a
/// hand-built corridor in `tests/finite_exact_props.rs`; at time 0 on Empty the smallest
/// positive gap is printed, not asserted.)
#[test]
fn finite_horizon_decides_gaps_below_f64_on_empty() {
    use num_rational::BigRational;
    use num_traits::{Signed, ToPrimitive, Zero};
    use rewardbias::solve::{finite_exact::solve_finite, Next};
    let spec = rewardbias::envs::EnvSpec::new(EnvKind::Empty, rewardbias::envs::Variant::Paper);
    let prep = verify::prepare(spec, verify::ExpertMode::First);
    let gamma = Gamma::new(q(7, 10)).unwrap();
    let horizon = spec.max_steps();
    let pair = RewardFn::Positive.oracle(&q(1, 1)).unwrap();
    let mut smallest_gap: Option<f64> = None;
    for d in &prep.dets {
        let mut d = d.clone();
        d.reward_values = vec![pair.other.clone(), pair.expert.clone()];
        let sol = solve_finite(&d, &gamma, &q(0, 1), horizon).unwrap();
        let n = d.n_states;
        let mut v = vec![BigRational::zero(); n];
        let mut q0 = vec![Vec::new(); n];
        for _t in 0..horizon {
            let mut nv = vec![BigRational::zero(); n];
            for s in 0..n {
                let qs: Vec<BigRational> = (0..d.n_actions)
                    .map(|a| {
                        let w = match d.next(s, a) {
                            Next::State(j) => v[j as usize].clone(),
                            Next::Terminal(_) => BigRational::zero(),
                        };
                        d.reward_value(s, a) + gamma.get() * w
                    })
                    .collect();
                nv[s] = qs.iter().max().unwrap().clone();
                q0[s] = qs;
            }
            v = nv;
        }
        for s in 0..n {
            assert_eq!(sol.values[s], v[s], "value of state {s}");
            let mask = (0..d.n_actions)
                .filter(|&a| q0[s][a] == v[s])
                .fold(0u8, |m, a| m | 1 << a);
            assert_eq!(sol.optimal0[s], mask, "optimal set of state {s}");
            for a in 0..d.n_actions {
                let gap = &v[s] - &q0[s][a];
                if gap.is_positive() {
                    let rel = (gap / v[s].abs()).to_f64().unwrap();
                    if smallest_gap.is_none_or(|g| rel < g) {
                        smallest_gap = Some(rel);
                    }
                }
            }
        }
    }
    let g = smallest_gap.expect("some action is suboptimal");
    eprintln!("smallest positive relative gap at time 0: {g:e}");
}
