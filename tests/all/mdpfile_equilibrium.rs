//! `verify --mdp FILE --discriminator equilibrium`: every task exported as a file gives the
//! tasks' output byte for byte (with and without `--d-off`), and a three-state stochastic
//! MDP's critical d_off, values and premises match the hand computation.

use num_rational::BigRational;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdpfile::{read, rows, write};
use rewardbias::rational::{q, Gamma};
use rewardbias::rewards::RewardFn;
use rewardbias::verify::{self, output, Discriminator, Options};

use crate::binary::{ok, rb, stdout};
use crate::common::THREE_MDP;

fn opts(gamma: BigRational, d_off: Option<BigRational>) -> Options {
    let mut o = Options::new(Gamma::new(gamma).unwrap());
    o.discriminator = Discriminator::Equilibrium;
    o.d_off = d_off;
    o
}

#[test]
fn every_task_round_trips_byte_for_byte_under_the_equilibrium_discriminator() {
    for env in EnvKind::ALL {
        let spec = EnvSpec::new(env, Variant::Paper);
        let text = write::to_json(&write::from_task(&rewardbias::mdp::builder::build(spec)));
        for d_off in [None, Some(q(1, 10))] {
            let mut o = opts(q(99, 100), d_off.clone());
            o.envs = vec![env];
            let direct = verify::run(&o, |_| {}).unwrap();
            let m = read::from_slice(text.as_bytes(), "x").unwrap();
            let back = rows::run_mdp(&o, m, "x", |_| {}).unwrap();
            let at = format!("{env:?}, d_off {d_off:?}");
            assert_eq!(output::json(&direct), output::json(&back), "{at}");
            assert_eq!(
                output::table(&direct, true),
                output::table(&back, true),
                "{at}"
            );
            assert_eq!(output::csv_of(&[direct]), output::csv_of(&[back]), "{at}");
        }
    }
}

/// The support never leaves s0 -> s1 and ends in success surely, without a cycle.
const ACYCLIC: &str = r#"{"format": "rewardbias-mdp/1", "name": "acyclic",
 "initial": [[0, "1"]],
 "next": [
  [[[1, "1/2"], ["success", "1/2"]], "failure"],
  ["success", [[0, "1/2"], ["failure", "1/2"]]]
 ]}"#;

fn rows_of(text: &str, o: &Options) -> serde_json::Value {
    let m = read::from_slice(text.as_bytes(), "m").unwrap();
    let rep = rows::run_mdp(o, m, "m", |_| {}).unwrap();
    serde_json::from_str(&output::json(&rep)).unwrap()
}

fn row<'a>(j: &'a serde_json::Value, reward: RewardFn) -> &'a serde_json::Value {
    j["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["reward"] == reward.name())
        .unwrap()
}

#[test]
fn a_stochastic_mdp_s_critical_d_off_match_the_hand_computation() {
    // gamma = 9/10; the expert (success reward) is `safe` in s0 and s1, s2 has none: the
    // support is {(s0, safe), (s1, safe)}, which cycles s0 -> s1 -> s0.
    let j = rows_of(THREE_MDP, &opts(q(9, 10), None));
    // -log(1-D): p = 1, q = k in (0, 1) per unit. Keeping to the support is worth 190/73
    // from s0 (v0 = 1 + 0.9 v1, v1 = 1 + 0.3 v0); looping in s2 after `safe` is worth
    // 1 + 0.9 (k + 0.9 * 10 k) = 1 + 9 k. They tie at k = 13/73: below it the support
    // succeeds surely, above it the policy loops.
    let t = &row(&j, RewardFn::Positive)["d_off_thresholds"];
    assert_eq!(t.as_array().unwrap().len(), 1, "{t}");
    assert_eq!(t[0]["direction"], "73:13");
    assert_eq!(t[0]["closed_form"], "1 - 2^(-13/73)");
    assert_eq!(t[0]["success_below"]["min_exact"], "1");
    assert_eq!(t[0]["success_above"]["max_exact"], "0");
    assert_eq!(t[0]["success_at"]["min_exact"], "0");
    assert_eq!(t[0]["success_at"]["max_exact"], "1");
    // log D: p = -1, q = -k, k > 1. Ending at once (`risky`) is worth -k, the support
    // -190/73: the tie at k = 190/73, d_off = 2^(-190/73); small d_off (large k) makes the
    // support worth it (success 1), larger d_off takes the coin flip (1/2).
    let t = &row(&j, RewardFn::Negative)["d_off_thresholds"];
    assert_eq!(t.as_array().unwrap().len(), 1, "{t}");
    assert_eq!(t[0]["closed_form"], "2^(-190/73)");
    assert_eq!(t[0]["success_below"]["min_exact"], "1");
    assert_eq!(t[0]["success_above"]["min_exact"], "1/2");
    assert_eq!(t[0]["success_above"]["max_exact"], "1/2");
    // Neutral (0 : -1): the support is worth 0 and succeeds surely; it has a cycle, so the
    // proof's premises do not hold and the verdict stays computed.
    let r = row(&j, RewardFn::Neutral);
    assert_eq!(r["success_exact"], "1");
    assert_eq!(r["guarantee"], "exact");
    assert_eq!(
        r["equilibrium"]["premises"],
        "premise broken at state 0: the support contains no cycle"
    );
    // FAIRL (0 : 1): off the support forever. `risky` in s0 is worth 1, `safe` then `risky`
    // then the loop in s2 gamma / (1 - gamma): one threshold in gamma, at 1/2.
    let r = row(&j, RewardFn::Fairl);
    assert_eq!(r["success_exact"], "0");
    assert_eq!(r["thresholds"][0]["decimal"], "0.500000000000");
    // At d_off = 1/5 (above both critical values, 0.1161 and 0.1646) and 1/10 (below both).
    let j = rows_of(THREE_MDP, &opts(q(9, 10), Some(q(1, 5))));
    assert_eq!(row(&j, RewardFn::Positive)["success_max"], 0.0);
    assert_eq!(row(&j, RewardFn::Negative)["success_min"], 0.5);
    let j = rows_of(THREE_MDP, &opts(q(9, 10), Some(q(1, 10))));
    assert_eq!(row(&j, RewardFn::Positive)["success_min"], 1.0);
    assert_eq!(row(&j, RewardFn::Negative)["success_min"], 1.0);
    assert_eq!(row(&j, RewardFn::Negative)["guarantee"], "exact");
}

#[test]
fn the_proof_s_premises_are_checked_on_every_outcome_of_a_stochastic_support() {
    let j = rows_of(ACYCLIC, &opts(q(99, 100), None));
    for r in [
        RewardFn::Neutral,
        RewardFn::BoundedNeutral,
        RewardFn::DacLogit,
        RewardFn::Dac,
    ] {
        let r = row(&j, r);
        assert_eq!(r["guarantee"], "proof", "{r}");
        assert_eq!(r["equilibrium"]["premises"], "hold");
        assert_eq!(r["success_exact"].as_str().unwrap_or("1"), "1");
        assert_eq!(r["success_min"], 1.0);
    }
    // A support outcome into failure breaks the second premise (s1's expert action fails
    // half the time when it is `1`).
    let broken = ACYCLIC.replace(
        r#""initial": [[0, "1"]],"#,
        r#""initial": [[0, "1"]], "expert": {"policy": [0, 1]},"#,
    );
    let j = rows_of(&broken, &opts(q(99, 100), None));
    let r = row(&j, RewardFn::Neutral);
    assert_eq!(
        r["equilibrium"]["premises"],
        "premise broken at state 1: no support pair ends the episode other than in success"
    );
    assert_ne!(r["guarantee"], "proof");
}

#[test]
fn the_command_line_runs_the_equilibrium_discriminator_on_a_file() {
    let dir = std::env::temp_dir().join(format!("rb-mdpfile-eq-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("empty.json");
    let fs = f.to_str().unwrap();
    ok(rb(&[
        "states", "--env", "empty", "--pairs", "--format", "mdp", "-o", fs,
    ]));
    for extra in [&[][..], &["--d-off", "1/4"][..]] {
        let mut a = vec!["verify", "--env", "empty", "--discriminator", "equilibrium"];
        a.extend(extra);
        let direct = stdout(&ok(rb(&a)));
        a[1..3].copy_from_slice(&["--mdp", fs]);
        assert_eq!(direct, stdout(&ok(rb(&a))), "{extra:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
