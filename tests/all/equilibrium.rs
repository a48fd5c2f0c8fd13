//! `verify --discriminator equilibrium [--d-off X]`: the verdict at a d_off equals a
//! `--reward-table` solve of the same two-valued table, the critical d_off agree with solves
//! on either side, the proof's premises hold on every task and a breaking MDP is refused.

use std::collections::VecDeque;
use std::fmt::Write as _;

use crate::binary::{fails_with, ok_stdout, rb, scratch_file};
use num_rational::BigRational;
use num_traits::Zero;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdp::pairs::Pairs;
use rewardbias::rational;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::{DetMdp, Next, TerminalKind};
use rewardbias::verify::equilibrium::{self, d_off, premises};
use rewardbias::verify::{prepare_with, Discriminator, ExpertMode};

fn json(args: &[&str]) -> serde_json::Value {
    let mut a = args.to_vec();
    a.extend(["--format", "json"]);
    serde_json::from_str(&ok_stdout(&a)).expect("verify prints JSON")
}

fn equilibrium(env: &str, reward: &str, extra: &[&str]) -> serde_json::Value {
    let mut a = vec![
        "verify",
        "--env",
        env,
        "--reward",
        reward,
        "--discriminator",
        "equilibrium",
    ];
    a.extend(extra);
    json(&a)
}

/// The pair ids of the occupancy support: the expert's first action in every state it visits
/// from a state of positive initial probability.
fn support(pairs: &Pairs) -> Vec<bool> {
    let mut on = vec![false; pairs.n_pairs()];
    let mut seen = vec![false; pairs.n_states()];
    let mut queue: VecDeque<u32> = VecDeque::new();
    for s in 0..pairs.n_states() as u32 {
        if !pairs.initial_p[s as usize].is_zero() {
            seen[s as usize] = true;
            queue.push_back(s);
        }
    }
    while let Some(s) = queue.pop_front() {
        if let Some(a) = pairs.first_expert(s) {
            let id = Pairs::pair_id(s, a);
            on[id] = true;
            if let Some(t) = pairs.next_state(id) {
                if !seen[t as usize] {
                    seen[t as usize] = true;
                    queue.push_back(t);
                }
            }
        }
    }
    on
}

/// `verify --reward-table` of the table paying `p` on the support and `q` elsewhere.
fn table_solve(
    env: EnvKind,
    reward: &str,
    (p, q, b): (&str, &str, &str),
    gamma: &str,
    tag: &str,
) -> serde_json::Value {
    let pairs = Pairs::build(EnvSpec::new(env, Variant::Paper));
    let on = support(&pairs);
    let mut t = String::new();
    for (id, &o) in on.iter().enumerate() {
        writeln!(t, "{{\"id\":{id},\"value\":\"{}\"}}", if o { p } else { q }).unwrap();
    }
    let tag = tag.replace(['/', '.'], "_");
    let path = scratch_file(&format!("eq-{}-{reward}-{tag}.jsonl", env.gym_id()));
    std::fs::write(&path, t).unwrap();
    let mut args = vec![
        "verify",
        "--env",
        env.gym_id(),
        "--reward",
        reward,
        "--gamma",
        gamma,
        "--reward-table",
        path.to_str().unwrap(),
        "--table-kind",
        "reward",
    ];
    if RewardFn::Dac.name() == reward || RewardFn::DacLogit.name() == reward {
        args.extend(["--dac-absorbing", b]);
    }
    json(&args)
}

fn verdict(row: &serde_json::Value) -> Vec<serde_json::Value> {
    ["success_min", "success_max", "outcomes"]
        .iter()
        .map(|k| row[*k].clone())
        .collect()
}

#[test]
fn the_verdict_at_a_d_off_equals_the_reward_table_solve() {
    let cases = [
        (EnvKind::DistShift1, "negative", "1/10", "0.99"),
        (EnvKind::DistShift1, "negative", "0.4", "0.99"),
        (EnvKind::GoToDoor, "negative", "0.05", "0.99"),
        (EnvKind::Empty, "positive", "1/5", "0.9"),
        (EnvKind::RedBlueDoors, "dac", "0.1", "0.99"),
        (EnvKind::DoorKey, "neutral", "0.3", "0.99"),
        (EnvKind::DistShift1, "fairl", "0.2", "0.99"),
    ];
    for (env, reward, x, gamma) in cases {
        let e = equilibrium(env.gym_id(), reward, &["--d-off", x, "--gamma", gamma]);
        assert_eq!(e["discriminator"], "equilibrium");
        assert_eq!(e["d_off"], rational::format(&rational::parse(x).unwrap()));
        let row = &e["rows"][0];
        let solved = &row["equilibrium"]["solved_rewards"];
        let (p, q, b) = (
            solved[0].as_str().unwrap(),
            solved[1].as_str().unwrap(),
            solved[2].as_str().unwrap(),
        );
        // The solved rewards are f(1/2) and f(d_off) (their doubles where irrational).
        let r: RewardFn = reward.parse().unwrap();
        let xf = rational::to_f64(&rational::parse(x).unwrap());
        let pf = rational::to_f64(&rational::parse(p).unwrap());
        let qf = rational::to_f64(&rational::parse(q).unwrap());
        assert!(
            (qf - r.from_probability(xf)).abs() <= 1e-15 * qf.abs().max(1.0),
            "{reward} q"
        );
        assert!((pf - r.from_probability(0.5)).abs() <= 1e-15, "{reward} p");
        let t = table_solve(env, reward, (p, q, b), gamma, x);
        let trow = &t["rows"][0];
        assert_eq!(
            verdict(row),
            verdict(trow),
            "{} {reward} d_off {x}",
            env.gym_id()
        );
        let (iv, tv) = (
            row["initial_value"].as_f64().unwrap(),
            trow["initial_value"].as_f64().unwrap(),
        );
        assert!((iv - tv).abs() <= 1e-9 * tv.abs().max(1.0));
        assert!(["exact", "proof"].contains(&row["guarantee"].as_str().unwrap()));
        assert!(
            row.get("d_off_thresholds").is_none(),
            "no thresholds with --d-off"
        );
    }
}

#[test]
fn critical_d_off_agree_with_solves_on_either_side() {
    for (env, want) in [("distshift1", 1), ("gotodoor", 17)] {
        let all = equilibrium(env, "negative", &[]);
        let ts = all["rows"][0]["d_off_thresholds"]
            .as_array()
            .unwrap()
            .clone();
        assert_eq!(ts.len(), want, "{env}");
        // Ends and a middle one (each check is a run of the binary).
        let pick: Vec<usize> = [0, ts.len() / 2, ts.len() - 1].into_iter().collect();
        let mut prev_hi = BigRational::zero();
        for t in &ts {
            let lo = rational::parse(t["lo"].as_str().unwrap()).unwrap();
            let hi = rational::parse(t["hi"].as_str().unwrap()).unwrap();
            let dec: f64 = t["decimal"].as_str().unwrap().parse().unwrap();
            assert!(
                prev_hi < lo && lo < hi,
                "{env}: enclosures sorted and disjoint"
            );
            assert!(rational::to_f64(&lo) <= dec + 1e-12 && dec - 1e-12 <= rational::to_f64(&hi));
            // The closed form 2^(-k) gives the same value.
            let k = t["closed_form"].as_str().unwrap();
            let k = rational::parse(k.trim_start_matches("2^(-").trim_end_matches(')')).unwrap();
            assert!(((-rational::to_f64(&k)).exp2() - dec).abs() < 1e-11);
            prev_hi = hi;
        }
        for i in pick {
            let t = &ts[i];
            let eps = rational::q(1, 1_000_000_000_000);
            let lo = rational::parse(t["lo"].as_str().unwrap()).unwrap() - &eps;
            let hi = rational::parse(t["hi"].as_str().unwrap()).unwrap() + &eps;
            for (x, side) in [(lo, "success_below"), (hi, "success_above")] {
                let xs = rational::format(&x);
                let r = equilibrium(env, "negative", &["--d-off", &xs]);
                let row = &r["rows"][0];
                assert_eq!(row["success_min"], t[side]["min"], "{env} #{i} {side}");
                assert_eq!(row["success_max"], t[side]["max"], "{env} #{i} {side}");
                assert_eq!(row["guarantee"], "exact");
            }
        }
        // The row's success_min is the worst over every interval of d_off.
        let worst = ts
            .iter()
            .map(|t| t["success_above"]["min"].as_f64().unwrap())
            .chain([ts[0]["success_below"]["min"].as_f64().unwrap()])
            .fold(f64::INFINITY, f64::min);
        assert_eq!(all["rows"][0]["success_min"].as_f64().unwrap(), worst);
    }
}

#[test]
fn rows_with_a_fixed_direction_have_no_critical_d_off_and_the_proven_rows_say_proof() {
    let r = json(&[
        "verify",
        "--env",
        "gotodoor",
        "--discriminator",
        "equilibrium",
        "--reward",
        "neutral",
        "--reward",
        "dac",
        "--reward",
        "dac-logit",
        "--reward",
        "const-negative",
        "--reward",
        "positive",
    ]);
    for row in r["rows"].as_array().unwrap() {
        let name = row["reward"].as_str().unwrap();
        let proven = ["neutral", "dac", "dac-logit"].contains(&name);
        assert_eq!(row["guarantee"] == "proof", proven, "{name}");
        if proven {
            assert_eq!(row["success_min"], 1.0);
            assert_eq!(row["equilibrium"]["premises"], "hold");
        }
        assert!(row["d_off_thresholds"].is_array(), "{name}");
    }
    // The constant rows are the oracle's.
    let o = json(&["verify", "--env", "gotodoor", "--reward", "const-negative"]);
    let c = r["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["reward"] == "const-negative")
        .unwrap();
    assert_eq!(c["success_min"], o["rows"][0]["success_min"]);
    assert_eq!(c["thresholds"], o["rows"][0]["thresholds"]);
}

#[test]
fn the_premises_hold_on_every_task() {
    for env in EnvKind::ALL {
        let prep = prepare_with(
            EnvSpec::new(env, Variant::Paper),
            ExpertMode::First,
            Discriminator::Equilibrium,
        );
        assert_eq!(
            equilibrium::check_premises(&prep),
            Ok(()),
            "{}",
            env.gym_id()
        );
    }
}

/// A 3-state corridor 0 -> 1 -> 2 -> success whose support (reward index 1) is action 0.
fn corridor() -> DetMdp {
    let mut next = Vec::new();
    for s in 0..3u32 {
        next.push(if s == 2 {
            Next::Terminal(TerminalKind::Success)
        } else {
            Next::State(s + 1)
        });
        next.push(Next::State(s));
    }
    DetMdp {
        n_states: 3,
        n_actions: 2,
        next,
        reward: vec![1, 0, 1, 0, 1, 0],
        reward_values: vec![BigRational::zero(), BigRational::zero()],
        expert: vec![1, 1, 1],
    }
}

#[test]
fn an_mdp_breaking_a_premise_is_refused_and_the_label_falls_back() {
    assert_eq!(premises::check(&corridor(), &[0]), Ok(()));
    // The support loops back: 2 -> 0.
    let mut cycle = corridor();
    cycle.next[4] = Next::State(0);
    let e = premises::check(&cycle, &[0]).unwrap_err();
    assert_eq!(e.premise, premises::Premise::SupportAcyclic);
    // The expert's last step fails.
    let mut fails = corridor();
    fails.next[4] = Next::Terminal(TerminalKind::Failure);
    let e = premises::check(&fails, &[0]).unwrap_err();
    assert_eq!(
        (e.premise, e.state),
        (premises::Premise::SupportEndsInSuccess, 2)
    );
    // The expert is stranded in state 1.
    let mut stranded = corridor();
    stranded.reward[2] = 0;
    let e = premises::check(&stranded, &[0]).unwrap_err();
    assert_eq!(
        (e.premise, e.state),
        (premises::Premise::ExpertNeverStranded, 1)
    );
    assert!(e.to_string().contains("support action"));
    // The label: proof only for a proven row whose premises hold.
    let broken: Result<(), String> = Err(e.to_string());
    assert_eq!(
        equilibrium::label(RewardFn::Neutral, &broken, "exact", false),
        Ok("exact")
    );
    assert_eq!(
        equilibrium::label(RewardFn::Neutral, &Ok(()), "exact", true),
        Ok("proof")
    );
    assert_eq!(
        equilibrium::label(RewardFn::Negative, &Ok(()), "exact", true),
        Ok("exact")
    );
    assert!(equilibrium::label(RewardFn::Dac, &Ok(()), "exact", false).is_err());
}

#[test]
fn bad_d_off_is_a_one_line_error() {
    let eq = ["verify", "--env", "empty", "--discriminator", "equilibrium"];
    for (extra, needle) in [
        (vec!["--d-off", "0.5"], "--d-off 0.5 is outside (0, 1/2)"),
        (vec!["--d-off", "0"], "--d-off 0 is outside (0, 1/2)"),
        (vec!["--d-off=-1/10"], "outside (0, 1/2)"),
        (vec!["--d-off", "x"], "--d-off 'x' is not a number"),
        (vec!["--eps", "1/10"], "drop --eps"),
        (vec!["--dac-absorbing", "1"], "drop --dac-absorbing"),
        (vec!["--horizon", "episode"], "drop --horizon"),
    ] {
        let mut a = eq.to_vec();
        a.extend(extra);
        let o = rb(&a);
        let e = fails_with(&o, 2, needle);
        assert_eq!(e.trim().lines().count(), 1, "{e}");
    }
    let o = rb(&["verify", "--env", "empty", "--d-off", "0.1"]);
    let e = fails_with(&o, 2, "add --discriminator equilibrium");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
}

#[test]
fn ln_bounds_enclose_ln() {
    for (n, d) in [
        (1, 10),
        (1, 3),
        (9, 10),
        (7, 16),
        (1, 1_000_000),
        (3, 2),
        (123_456_789, 1_000),
    ] {
        let x = rational::q(n, d);
        let (lo, hi) = d_off::ln_bounds(&x);
        let (elo, ehi) = rewardbias::rewards::ln_enclosure(&x);
        assert!(lo <= ehi && elo <= hi, "{n}/{d}: the two enclosures meet");
        assert!(&hi - &lo < rational::q(1, 1 << 40), "{n}/{d}: narrow");
        let f = (n as f64 / d as f64).ln();
        assert!(rational::to_f64(&lo) <= f + 1e-15 && f - 1e-15 <= rational::to_f64(&hi));
    }
}
