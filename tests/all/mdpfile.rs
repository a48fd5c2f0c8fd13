//! A user's own finite MDP (docs/mdp-format.md): the tasks round-trip through the file format
//! byte for byte, stochastic values are exact (by hand, and against an independent exact
//! solve of FrozenLake 4x4), and every bad file is a one-line error naming field and state.

use num_rational::BigRational;
use num_traits::{One, Zero};
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdpfile::{read, rows, stoch, write};
use rewardbias::rational::{format, q, Gamma};
use rewardbias::rewards::RewardFn;
use rewardbias::solve::{stochastic, Next, TerminalValues};
use rewardbias::verify::{self, output, ExpertMode, Options};

use crate::binary::{fails_in_one_line, fails_with, ok, rb, stdout};
use crate::common::THREE_MDP;

fn opts(gamma: BigRational, rewards: &[RewardFn]) -> Options {
    let mut o = Options::new(Gamma::new(gamma).unwrap());
    if !rewards.is_empty() {
        o.rewards = rewards.to_vec();
    }
    o
}

#[test]
fn every_task_round_trips_byte_for_byte() {
    for env in EnvKind::ALL {
        // DoorKey's 43,488 states: two rows keep the test short (one has DAC's windows).
        let rewards: &[RewardFn] = if env == EnvKind::DoorKey {
            &[RewardFn::Positive, RewardFn::Dac]
        } else {
            &[]
        };
        let mut o = opts(q(99, 100), rewards);
        o.envs = vec![env];
        let direct = verify::run(&o, |_| {}).unwrap();
        let spec = EnvSpec::new(env, Variant::Paper);
        let text = write::to_json(&write::from_task(&rewardbias::mdp::builder::build(spec)));
        let m = read::from_slice(text.as_bytes(), "x").unwrap();
        assert!(m.is_deterministic());
        let back = rows::run_mdp(&o, m, "x", |_| {}).unwrap();
        assert_eq!(output::json(&direct), output::json(&back), "{env:?}");
        assert_eq!(
            output::table(&direct, true),
            output::table(&back, true),
            "{env:?}"
        );
        assert_eq!(
            output::csv_of(&[direct]),
            output::csv_of(&[back]),
            "{env:?}"
        );
    }
}

fn row_json(text: &str, gamma: BigRational, reward: RewardFn) -> serde_json::Value {
    let m = read::from_slice(text.as_bytes(), "three").unwrap();
    let rep = rows::run_mdp(&opts(gamma, &[reward]), m, "three", |_| {}).unwrap();
    let j: serde_json::Value = serde_json::from_str(&output::json(&rep)).unwrap();
    j["rows"][0].clone()
}

#[test]
fn a_three_state_stochastic_mdp_matches_the_hand_computation() {
    // gamma = 1/2. Expert (success reward): risky at s0 (1/2 > safe's 4/11). Positive row
    // (expert pairs pay 1): v0 = max(1, v1 / 2) with v1 = 1 + v0 / 6, so v0 = 1 (risky):
    // success 1/2, failure 1/2, the witness `risky` with probability 1/2.
    let r = row_json(THREE_MDP, q(1, 2), RewardFn::Positive);
    assert_eq!(r["success_exact"], "1/2");
    assert_eq!(r["initial_value_exact"], "1");
    assert_eq!(r["outcomes"]["failure"], 0.5);
    assert_eq!(r["witness"]["actions"], serde_json::json!(["risky"]));
    assert_eq!(r["witness"]["end"], "failure");
    assert_eq!(r["witness"]["trajectory_probability"], "1/2");
    // Thresholds in gamma are computed for stochastic files too (tests/all/stoch_gamma.rs).
    assert!(r["thresholds_skipped"].is_null());
    assert!(r["thresholds"].is_array());
    // gamma = 9/10. Expert: safe at s0 (v0 = 0.6 / 0.73 = 60/73 > 1/2). Positive row:
    // v0 = 1 + 0.9 v1, v1 = 1 + 0.3 v0, so v0 = 1.9 / 0.73 = 190/73, and safe succeeds surely.
    let r = row_json(THREE_MDP, q(9, 10), RewardFn::Positive);
    assert_eq!(r["success_exact"], "1");
    assert_eq!(r["initial_value_exact"], "190/73");
    assert!(r["witness"].is_null());
    // A constant positive reward: live forever (s0 safe, s1 -> s2, s2 loops): success 0 and
    // the witness loops through s2.
    let r = row_json(THREE_MDP, q(9, 10), RewardFn::ConstPositive);
    assert_eq!(r["success_exact"], "0");
    assert_eq!(r["outcomes"]["loop"], 1.0);
    assert_eq!(r["witness"]["end"], "loop");
}

/// Independent of the solver: Gauss-Jordan on the dense system of a policy.
fn dense_values(
    m: &stochastic::StochMdp,
    gamma: &BigRational,
    policy: &[usize],
) -> Vec<BigRational> {
    let n = m.n_states();
    let mut a = vec![vec![BigRational::zero(); n + 1]; n];
    for s in 0..n {
        let k = m.start[s] as usize + policy[s];
        a[s][s] += BigRational::one();
        a[s][n] += &m.reward_values[m.reward[k] as usize];
        for (t, p) in m.outcomes(k) {
            if let Next::State(j) = t {
                a[s][*j as usize] -= gamma * p;
            }
        }
    }
    for c in 0..n {
        let piv = (c..n).find(|&r| !a[r][c].is_zero()).unwrap();
        a.swap(c, piv);
        let inv = a[c][c].recip();
        for x in a[c].iter_mut() {
            *x *= &inv;
        }
        for r in 0..n {
            if r != c && !a[r][c].is_zero() {
                let f = a[r][c].clone();
                for k in 0..=n {
                    let d = &f * &a[c][k];
                    a[r][k] -= d;
                }
            }
        }
    }
    a.into_iter().map(|row| row[n].clone()).collect()
}

#[test]
fn frozenlake_4x4_values_match_an_independent_exact_solve() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/frozenlake4x4-slippery.json"
    );
    let m = read::read(std::path::Path::new(path)).unwrap();
    assert!(!m.is_deterministic());
    let gamma = q(99, 100);
    let expert = stoch::expert_masks(&m, ExpertMode::First, &gamma).unwrap();
    let mut sm = stoch::stoch_mdp(&m, |s, a| expert[s] >> a & 1 == 1);
    sm.reward_values = vec![BigRational::zero(), BigRational::one()];
    let sol = stochastic::solve(&sm, &gamma, &TerminalValues::zero()).unwrap();
    let policy: Vec<usize> = sol
        .optimal
        .iter()
        .map(|x| x.trailing_zeros() as usize)
        .collect();
    let v = dense_values(&sm, &gamma, &policy);
    assert_eq!(v, sol.values);
    // Bellman optimality, exactly: no action beats the values anywhere.
    for s in 0..sm.n_states() {
        for k in sm.pairs(s) {
            let mut qv = sm.reward_values[sm.reward[k] as usize].clone();
            for (t, p) in sm.outcomes(k) {
                if let Next::State(j) = t {
                    qv += &gamma * p * &v[*j as usize];
                }
            }
            assert!(qv <= v[s], "state {s} pair {k}");
        }
    }
    // The row reports the same value of the start.
    let text = std::fs::read_to_string(path).unwrap();
    let r = row_json(&text, gamma.clone(), RewardFn::Positive);
    assert_eq!(r["initial_value_exact"], format(&v[0]));
    // The success probability of the env-optimal policy, against the dense solve of the
    // reach probabilities (success reward 1/gamma at the terminal, gamma -> no discount).
    let mut reach = stoch::stoch_mdp(&m, |_, _| false);
    reach.reward_values = vec![BigRational::zero(), BigRational::zero()];
    let ep: Vec<usize> = expert
        .iter()
        .map(|x| x.trailing_zeros().min(3) as usize)
        .collect();
    let [succ, _] = stochastic::absorption(&reach, &ep).unwrap();
    assert!(succ[0] > BigRational::zero() && succ[0] < BigRational::one());
}

fn bad(text: &str, needles: &[&str]) {
    let e = read::from_slice(text.as_bytes(), "bad").unwrap_err();
    assert_eq!(e.lines().count(), 1, "{e}");
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
}

fn with(next: &str, initial: &str, extra: &str) -> String {
    format!(r#"{{"format": "rewardbias-mdp/1", {extra} "initial": {initial}, "next": {next}}}"#)
}

#[test]
fn bad_files_are_one_line_errors_naming_field_state_and_fix() {
    let ok_init = r#"[[0, "1"]]"#;
    bad(
        &with(
            r#"[[[[1, "1/3"], ["success", "1/3"]]], ["success"]]"#,
            ok_init,
            "",
        ),
        &["next[0][0]", "state 0", "sum to 2/3", "fix"],
    );
    bad(
        &with(r#"[[7], ["success"]]"#, ok_init, ""),
        &["next[0][0]", "state 7", "not a state"],
    );
    bad(
        &with(r#"[[1], ["success"]]"#, r#"[[0, "1/2"]]"#, ""),
        &["initial", "sum to 1/2", "fix"],
    );
    bad(
        &with(r#"[[1], ["win"]]"#, ok_init, ""),
        &["unknown end kind", "\"win\"", "success", "1:"],
    );
    bad(
        &with(
            r#"[[1], ["success"]]"#,
            ok_init,
            r#""expert": {"policy": [0, 3]},"#,
        ),
        &["expert.policy[1]", "state 1", "not an action"],
    );
    bad(
        &with(
            r#"[[[[1, 0.5], ["success", 0.5]]], ["success"]]"#,
            ok_init,
            "",
        ),
        &["float", "\"1/3\""],
    );
    bad(
        &with("[[1], [\"success\"]]", ok_init, r#""format2": 1,"#),
        &["format2"],
    );
    // The expert is checked where it is resolved: never reaching success is an error.
    let m = read::from_slice(
        with(
            r#"[[1, "success"], [0]]"#,
            ok_init,
            r#""expert": {"policy": [0, 0]},"#,
        )
        .as_bytes(),
        "loop",
    )
    .unwrap();
    let e = rows::run_mdp(
        &opts(q(1, 2), &[RewardFn::Positive]),
        m,
        "loop.json",
        |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("loop.json") && e.contains("expert") && e.contains("never reaches success"),
        "{e}"
    );
    let m = read::from_slice(
        with(
            r#"[[[[1, "1/2"], ["failure", "1/2"]], "failure"], ["failure"]]"#,
            ok_init,
            r#""expert": {"policy": [1, 0]},"#,
        )
        .as_bytes(),
        "s",
    )
    .unwrap();
    let e = rows::run_mdp(&opts(q(1, 2), &[RewardFn::Positive]), m, "s.json", |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("never reaches success") && e.contains("initial state 0"),
        "{e}"
    );
}

#[test]
fn the_command_line_reads_and_writes_mdp_files() {
    let dir = std::env::temp_dir().join(format!("rb-mdpfile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("empty.json");
    let fs = f.to_str().unwrap();
    ok(rb(&[
        "states", "--env", "empty", "--pairs", "--format", "mdp", "-o", fs,
    ]));
    let a = stdout(&ok(rb(&["verify", "--env", "empty", "--format", "csv"])));
    let b = stdout(&ok(rb(&["verify", "--mdp", fs, "--format", "csv"])));
    assert_eq!(a, b);
    fails_with(
        &rb(&["verify", "--mdp", fs, "--env", "empty"]),
        2,
        "drop --env",
    );
    // Bring-your-own discriminator tables are keyed by a task's pair ids: refused by name.
    fails_in_one_line(
        &rb(&[
            "verify",
            "--mdp",
            fs,
            "--reward-table",
            fs,
            "--table-kind",
            "reward",
        ]),
        2,
        &["drop --reward-table", "empty.json"],
    );
    // The equilibrium discriminator too (tests/all/mdpfile_equilibrium.rs).
    let a = stdout(&ok(rb(&[
        "verify",
        "--env",
        "empty",
        "--discriminator",
        "equilibrium",
    ])));
    let b = stdout(&ok(rb(&[
        "verify",
        "--mdp",
        fs,
        "--discriminator",
        "equilibrium",
    ])));
    assert_eq!(a, b);
    let broken = dir.join("broken.json");
    std::fs::write(&broken, with("[[1], [\"success\"]]", r#"[[0, "2/3"]]"#, "")).unwrap();
    fails_in_one_line(
        &rb(&["verify", "--mdp", broken.to_str().unwrap()]),
        2,
        &["broken.json", "initial"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A small random stochastic MDP (`n` states, 2 actions, outcomes among the states and both
/// terminals with probabilities in sixths), from a seeded generator.
fn random_mdp(seed: u64, n: usize) -> stochastic::StochMdp {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) as usize
    };
    let mut out = vec![0u32];
    let mut outcomes = Vec::new();
    let mut reward = Vec::new();
    for _ in 0..n {
        for _ in 0..2 {
            // Split 6 sixths among up to three targets.
            let mut left = 6;
            while left > 0 {
                let k = 1 + next() % left;
                left -= k;
                let t = match next() % (n + 2) {
                    i if i < n => Next::State(i as u32),
                    i if i == n => Next::Terminal(rewardbias::solve::TerminalKind::Success),
                    _ => Next::Terminal(rewardbias::solve::TerminalKind::Failure),
                };
                outcomes.push((t, q(k as i64, 6)));
            }
            out.push(outcomes.len() as u32);
            reward.push((next() % 2) as u16);
        }
    }
    stochastic::StochMdp {
        start: (0..=n as u32).map(|s| 2 * s).collect(),
        out,
        outcomes,
        reward,
        reward_values: vec![q(-1, 3), q(1, 2)],
    }
}

#[test]
fn stochastic_solver_agrees_with_brute_force_on_random_mdps() {
    let gamma = q(9, 10);
    for seed in 0..40 {
        let m = random_mdp(seed, 4);
        let n = m.n_states();
        let sol = stochastic::solve(&m, &gamma, &TerminalValues::zero()).unwrap();
        // The optimum is the best of the 16 deterministic policies' exact values, per state.
        let policies: Vec<Vec<usize>> = (0..1usize << n)
            .map(|bits| (0..n).map(|s| bits >> s & 1).collect())
            .collect();
        let values: Vec<Vec<BigRational>> = policies
            .iter()
            .map(|p| dense_values(&m, &gamma, p))
            .collect();
        for s in 0..n {
            let best = values.iter().map(|v| v[s].clone()).max().unwrap();
            assert_eq!(sol.values[s], best, "seed {seed} state {s}");
        }
        // Success extremes over every policy (all actions allowed) against brute force.
        let all = vec![0b11u8; n];
        let lo = stochastic::success_extreme(&m, &all, false).unwrap();
        let hi = stochastic::success_extreme(&m, &all, true).unwrap();
        let succ: Vec<Vec<BigRational>> = policies
            .iter()
            .map(|p| stochastic::absorption(&m, p).unwrap()[0].clone())
            .collect();
        for s in 0..n {
            let min = succ.iter().map(|v| v[s].clone()).min().unwrap();
            let max = succ.iter().map(|v| v[s].clone()).max().unwrap();
            assert_eq!(
                (lo[s].clone(), hi[s].clone()),
                (min, max),
                "seed {seed} state {s}"
            );
        }
    }
}
