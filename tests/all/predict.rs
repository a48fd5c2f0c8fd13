//! `rewardbias predict`: the game on hand-built toy MDPs (a fixed point and the equilibrium
//! computed by hand, the clipped step by hand), the frozen rows against the exact optimum of
//! their constant reward, exact occupancies against Monte Carlo rollouts, the colour quotient
//! against the real states, identical bytes at 1 and 2 threads, and bad input.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::binary::{fails_with, ok_stdout, rb, stdout};
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::predict::actor::clipped_ratios;
use rewardbias::predict::game::{play, Settings, Status};
use rewardbias::predict::mdp::{GameMdp, END};
use rewardbias::predict::occupancy::pass;
use rewardbias::predict::task::Task;
use rewardbias::predict::Class;
use rewardbias::rewards::RewardFn;

fn settings(budget: u64) -> Settings {
    Settings {
        gamma: 0.99,
        eta: 0.2,
        clip: 0.2,
        disc_learning_rate: 1e-3,
        disc_adam_eps: 1e-8,
        disc_steps: 32,
        budget,
    }
}

/// One-hot features of the state (so the linear class can represent the table).
fn one_hot(n: usize) -> Vec<Vec<u32>> {
    (0..n as u32).map(|s| vec![s]).collect()
}

/// s0 (start): a0 ends with success, a1 goes to s1; s1: a0 ends without, a1 back to s0.
/// Expert: a0 in s0. Horizon 20.
fn chain_toy() -> GameMdp {
    GameMdp::new(
        2,
        vec![END, 1, END, 0],
        vec![true, false, false, false],
        vec![1.0, 0.0],
        20,
        vec![Some(0), Some(1)],
        one_hot(2),
        2,
    )
    .unwrap()
}

#[test]
fn a_game_whose_expert_the_uniform_learner_already_matches_is_a_fixed_point_at_step_one() {
    // One state, two actions, both end the episode, a0 with success. The expert acts
    // uniformly there (no expert action), so the uniform learner's pairs are the expert's:
    // by hand, the logistic gradient at h = 0 is w (sigmoid(0) - 1) + w sigmoid(0) = 0 and every
    // reward h = 0 is equal, so nothing moves: D = 1/2, pi uniform, success 1/2.
    let m = GameMdp::new(
        2,
        vec![END, END],
        vec![true, false],
        vec![1.0],
        5,
        vec![None],
        one_hot(1),
        1,
    )
    .unwrap();
    for class in [Class::Tabular, Class::Linear] {
        for row in [RewardFn::Neutral, RewardFn::Positive, RewardFn::Negative] {
            let o = play(&m, row, class, &settings(50));
            assert_eq!(o.status, Status::FixedPoint, "{row:?} {class:?}");
            assert_eq!((o.steps, o.stopped_at), (1, Some(1)));
            assert!(o.converged);
            assert_eq!(o.success, 0.5);
            assert_eq!(o.d_expert, 0.5);
            assert_eq!(o.policy, vec![0.5, 0.5]);
        }
    }
}

#[test]
fn the_neutral_tabular_game_reaches_the_equilibrium_computed_by_hand() {
    // By hand (docs/predict.md): the equilibrium of the toy is pi = the expert (a0 in s0),
    // so success 1, and the learner's pairs equal the expert's, where D = 1/2.
    let m = chain_toy();
    let o = play(&m, RewardFn::Neutral, Class::Tabular, &settings(3000));
    assert!(o.success > 0.999, "{}", o.success);
    assert!((o.d_expert - 0.5).abs() < 0.02, "{}", o.d_expert);
    assert!(o.policy[0] > 0.999);
    assert!(o.converged, "{:?}", o.status);
    // The uniform policy's success by hand: back in s0 with probability 1/4 every two steps,
    // 10 visits of s0 within the 20 steps, each ending with success with probability 1/2.
    let by_hand: f64 = (0..10).map(|k| 0.5 * 0.25f64.powi(k)).sum();
    assert!(
        (o.curve[0] - by_hand).abs() < 1e-15,
        "{} vs {by_hand}",
        o.curve[0]
    );
}

#[test]
fn the_clipped_step_matches_hand_computed_ratios() {
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
    // A one-standard-deviation advantage just reaches the clip, a larger one is clipped.
    assert!(close(
        &clipped_ratios(&[0.5, 0.5], &[1.0, -1.0], 0.2, 0.2),
        &[1.2, 0.8]
    ));
    assert!(close(
        &clipped_ratios(&[0.5, 0.5], &[3.0, -3.0], 0.2, 0.2),
        &[1.2, 0.8]
    ));
    assert!(close(
        &clipped_ratios(&[0.5, 0.5], &[0.5, -0.5], 0.2, 0.2),
        &[1.1, 0.9]
    ));
    // pi = (0.9, 0.1), A = (1, -9): a1 clipped at 0.8, so 0.9 r0 + 0.08 = 1, r0 = 0.92 / 0.9.
    let r = clipped_ratios(&[0.9, 0.1], &[1.0, -9.0], 0.2, 0.2);
    assert!(close(&r, &[0.92 / 0.9, 0.8]), "{r:?}");
}

#[test]
fn frozen_rows_predict_the_exact_optimum_of_their_constant_reward() {
    // Toy: a constant negative reward is best ended at once (a0 in s0: success 1); a constant
    // positive one is best collected until the time-out (loop s0 <-> s1: success 0).
    let m = chain_toy();
    for class in [Class::Tabular, Class::Linear] {
        let neg = play(&m, RewardFn::ConstNegative, class, &settings(400));
        let pos = play(&m, RewardFn::ConstPositive, class, &settings(400));
        assert!(neg.success > 0.999, "{class:?} {}", neg.success);
        assert!(pos.success < 1e-3, "{class:?} {}", pos.success);
        assert_eq!((neg.d_expert, pos.d_expert), (0.5, 0.5));
    }
    // Empty: the exact episode optimum of each constant reward (`verify --horizon episode`).
    let v = ok_stdout(&[
        "verify",
        "--env",
        "empty",
        "--reward",
        "const-positive",
        "--reward",
        "const-negative",
        "--horizon",
        "episode",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&v).unwrap();
    let exact: Vec<f64> = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["success_min"].as_f64().unwrap())
        .collect();
    let t = Task::build(EnvSpec::new(EnvKind::Empty, Variant::Paper)).unwrap();
    for (row, want) in [RewardFn::ConstPositive, RewardFn::ConstNegative]
        .into_iter()
        .zip(exact)
    {
        let (mdp, _) = t.mdp(Class::Tabular, false);
        let o = play(&mdp, row, Class::Tabular, &settings(300));
        assert!(
            (o.success - want).abs() < 0.01,
            "{row:?}: {} vs exact {want}",
            o.success
        );
    }
}

/// A random deterministic MDP: `n` states, 3 actions, ends with success / failure.
fn random_mdp(rng: &mut ChaCha8Rng, n: usize, horizon: u32) -> GameMdp {
    let a = 3;
    let mut next = Vec::new();
    let mut success = Vec::new();
    for _ in 0..n * a {
        let u: f64 = rng.gen();
        if u < 0.15 {
            next.push(END);
            success.push(rng.gen_bool(0.5));
        } else {
            next.push(rng.gen_range(0..n as u32));
            success.push(false);
        }
    }
    let mut initial: Vec<f64> = (0..n).map(|_| rng.gen::<f64>()).collect();
    let t: f64 = initial.iter().sum();
    initial.iter_mut().for_each(|p| *p /= t);
    GameMdp::new(
        a,
        next,
        success,
        initial,
        horizon,
        vec![None; n],
        one_hot(n),
        n,
    )
    .unwrap()
}

#[test]
fn exact_occupancies_match_monte_carlo_rollouts_within_their_intervals() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (case, absorbing) in [(0, false), (1, true)] {
        let base = random_mdp(&mut rng, 6, 12);
        let m = if absorbing {
            base.with_absorbing(6)
        } else {
            base
        };
        let a = m.n_actions;
        let policy: Vec<f64> = (0..m.n_states())
            .flat_map(|_| {
                let w: Vec<f64> = (0..a).map(|_| rng.gen::<f64>() + 0.1).collect();
                let t: f64 = w.iter().sum();
                w.into_iter().map(move |x| x / t)
            })
            .collect();
        let exact = pass(&m, &policy, None, 0.99);
        let n = 40_000;
        let mut sum = vec![0.0; m.n_pairs()];
        let mut sq = vec![0.0; m.n_pairs()];
        let mut succ = 0.0;
        let mut counts = vec![0.0; m.n_pairs()];
        for _ in 0..n {
            counts.iter_mut().for_each(|c| *c = 0.0);
            let mut u: f64 = rng.gen();
            let mut s = m
                .initial
                .iter()
                .position(|&p| {
                    u -= p;
                    u < 0.0
                })
                .unwrap_or(0);
            for _ in 0..m.horizon {
                let mut v: f64 = rng.gen();
                let act = (0..a)
                    .position(|x| {
                        v -= policy[s * a + x];
                        v < 0.0
                    })
                    .unwrap_or(a - 1);
                let k = s * a + act;
                counts[k] += 1.0;
                if m.success[k] {
                    succ += 1.0;
                }
                if m.next[k] == END {
                    break;
                }
                s = m.next[k] as usize;
            }
            for k in 0..m.n_pairs() {
                sum[k] += counts[k];
                sq[k] += counts[k] * counts[k];
            }
        }
        let nf = n as f64;
        for k in 0..m.n_pairs() {
            let mean = sum[k] / nf;
            let se = ((sq[k] / nf - mean * mean).max(0.0) / nf).sqrt();
            assert!(
                (mean - exact.visits[k]).abs() <= 4.5 * se + 1e-12,
                "case {case} pair {k}: sampled {mean} +- {se}, exact {}",
                exact.visits[k]
            );
        }
        let p = succ / nf;
        let se = (p * (1.0 - p) / nf).sqrt();
        assert!(
            (p - exact.success).abs() <= 4.5 * se + 1e-12,
            "case {case}: {p} vs {}",
            exact.success
        );
    }
}

#[test]
fn the_colour_quotient_plays_the_same_tabular_game_as_the_real_states() {
    // GoToDoor: 3,840 raw layouts merged by colour renaming into far fewer components.
    let t = Task::build(EnvSpec::new(EnvKind::GoToDoor, Variant::Paper)).unwrap();
    let (q, map) = t.mdp(Class::Tabular, false);
    assert!(map.is_some() && q.n_states() < t.real.n_states());
    for row in [RewardFn::Neutral, RewardFn::Dac] {
        let (q, _) = t.mdp(Class::Tabular, row.absorbing());
        let real = if row.absorbing() {
            t.real.with_absorbing(t.n_features as u32)
        } else {
            t.real.clone()
        };
        let a = play(&q, row, Class::Tabular, &settings(3));
        let b = play(&real, row, Class::Tabular, &settings(3));
        for (x, y) in a.curve.iter().zip(&b.curve) {
            assert!(
                (x - y).abs() < 1e-9,
                "{row:?}: {:?} vs {:?}",
                a.curve,
                b.curve
            );
        }
        assert!((a.d_expert - b.d_expert).abs() < 1e-9);
    }
}

#[test]
fn predict_gives_identical_bytes_at_one_and_two_threads() {
    let args = [
        "predict",
        "--env",
        "empty",
        "--env",
        "distshift1",
        "--reward",
        "neutral",
        "--reward",
        "dac",
        "--format",
        "json",
    ];
    let run = |threads: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_rewardbias"))
            .args(args)
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o.stdout
    };
    let one = run("1");
    assert_eq!(one, run("2"));
    assert_eq!(one, run("1"));
    let v: serde_json::Value = serde_json::from_slice(&one).unwrap();
    assert_eq!(v["gamma"], 0.99);
    assert_eq!(v["variant"], "paper");
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2 * 2 * 2);
    for c in cells {
        for k in ["env", "reward", "class", "success", "converged", "steps"] {
            assert!(c.get(k).is_some(), "{k} missing in {c}");
        }
        let s = c["success"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&s));
    }
    assert_eq!(cells[0]["env"], "MiniGrid-Empty-Random-6x6-v0");
    assert_eq!(cells[0]["class"], "tabular");
    assert_eq!(cells[1]["class"], "linear");
}

#[test]
fn bad_input_is_a_one_line_error_naming_the_fix() {
    for (args, needle) in [
        (vec!["predict", "--reward", "env-reward"], "pass a GAIL row"),
        (vec!["predict", "--steps", "0"], "--steps N with N >= 1"),
        (
            vec!["predict", "--gamma", "1.5"],
            "strictly between 0 and 1",
        ),
        (vec!["predict", "--gamma", "0"], "strictly between 0 and 1"),
        (vec!["predict", "--env", "nowhere"], "use one of"),
    ] {
        let o = rb(&args);
        let e = fails_with(&o, 2, needle);
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(stdout(&o).is_empty());
    }
}
