//! The exact finite-horizon evaluation of a stochastic policy: exact on hand-built chains, and
//! within a Monte Carlo confidence interval of the real env sampled by `reset` and `step`.

use std::collections::HashMap;

use crate::common::q;
use num_rational::BigRational;
use rand::{Rng, SeedableRng};
use rewardbias::envs::{Action, Env, EnvKind, EnvSpec, EnvState, Variant};
use rewardbias::mdp::pairs::Pairs;
use rewardbias::mdp::Transition;
use rewardbias::solve::chain::{evaluate, evaluate_exact, evaluate_pairs, ChainError};

/// s0: a0 succeeds (1/2), a1 goes to s1 (1/2); s1: a0 fails (1/4), a1 back to s0 (3/4).
fn tiny() -> (Vec<Transition>, Vec<BigRational>, Vec<f64>) {
    let next = vec![
        Transition::Success,
        Transition::State(1),
        Transition::Failure,
        Transition::State(0),
    ];
    (next, vec![q(1, 1), q(0, 1)], vec![0.5, 0.5, 0.25, 0.75])
}

#[test]
fn tiny_chain_by_hand() {
    let (next, init, pi) = tiny();
    // Paths: S (1/2); F via s1 (1/8); S after s0 s1 s0 (3/16); the rest times out.
    for (t, want) in [
        (0, [q(0, 1), q(0, 1), q(1, 1)]),
        (1, [q(1, 2), q(0, 1), q(1, 2)]),
        (2, [q(1, 2), q(1, 8), q(3, 8)]),
        (3, [q(11, 16), q(1, 8), q(3, 16)]),
    ] {
        let exact = evaluate_exact(&next, 2, &init, &pi, t).unwrap();
        assert_eq!(exact, want, "T = {t}");
        let f = evaluate(&next, 2, &init, &pi, t).unwrap();
        // Dyadic inputs with few terms: the doubles are exact here.
        let got = [f.success, f.failure, f.timeout];
        for k in 0..3 {
            assert_eq!(BigRational::from_float(got[k]).unwrap(), want[k], "T = {t}");
        }
    }
}

#[test]
fn float_result_within_its_bound_of_the_exact_one() {
    // Non-dyadic probabilities over many steps: the float result rounds, the bound holds.
    let next = vec![
        Transition::Success,
        Transition::State(1),
        Transition::State(0),
        Transition::Failure,
        Transition::State(2),
        Transition::State(0),
        Transition::State(1),
        Transition::Success,
        Transition::State(2),
    ];
    let pi = vec![0.1, 0.6, 0.3, 0.05, 0.7, 0.25, 0.2, 0.1, 0.7];
    let init = vec![q(1, 3), q(1, 3), q(1, 3)];
    for t in [1, 7, 40] {
        let f = evaluate(&next, 3, &init, &pi, t).unwrap();
        let e = evaluate_exact(&next, 3, &init, &pi, t).unwrap();
        assert!(f.error_bound > 0.0 && f.error_bound < 1e-12, "{f:?}");
        for (x, y) in [f.success, f.failure, f.timeout].iter().zip(&e) {
            let d = BigRational::from_float(*x).unwrap() - y;
            let d = num_traits::Signed::abs(&d);
            assert!(
                d <= BigRational::from_float(f.error_bound).unwrap(),
                "T={t}"
            );
        }
    }
}

#[test]
fn bad_policies_are_refused() {
    let (next, init, mut pi) = tiny();
    pi[1] = 0.6;
    assert!(matches!(
        evaluate(&next, 2, &init, &pi, 3),
        Err(ChainError::NotNormalised { state: 0, .. })
    ));
    pi[1] = f64::NAN;
    assert!(matches!(
        evaluate(&next, 2, &init, &pi, 3),
        Err(ChainError::BadProbability {
            state: 0,
            action: 1,
            ..
        })
    ));
    assert!(matches!(
        evaluate(&next, 2, &init, &pi[..3], 3),
        Err(ChainError::BadLength { .. })
    ));
}

/// A policy that plays the oracle's expert action with extra probability `w`, uniform
/// otherwise.
fn policy(pairs: &Pairs, w: f64) -> Vec<f64> {
    let mut pi = vec![0.0; pairs.n_pairs()];
    for s in 0..pairs.n_states() as u32 {
        let e = pairs.first_expert(s);
        for a in 0..7 {
            let base = if e.is_some() {
                (1.0 - w) / 7.0
            } else {
                1.0 / 7.0
            };
            pi[Pairs::pair_id(s, a)] = base + if e == Some(a) { w } else { 0.0 };
        }
    }
    pi
}

fn monte_carlo(env: EnvKind, w: f64, episodes: u64) {
    let spec = EnvSpec::new(env, Variant::Paper);
    let pairs = Pairs::build(spec);
    let pi = policy(&pairs, w);
    let exact = evaluate_pairs(&pairs, &pi).unwrap();
    let ids: HashMap<EnvState, u32> = pairs
        .states
        .iter()
        .enumerate()
        .map(|(i, s)| (s.clone(), i as u32))
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut e = Env::new(spec);
    let mut count = [0u64; 3];
    for seed in 0..episodes {
        e.reset(Some(seed));
        let end = loop {
            let mut key = e.state.clone();
            key.step_count = 0;
            let s = *ids.get(&key).unwrap_or_else(|| {
                panic!("{env}: a state the real env reached is not a pair state")
            });
            let u: f64 = rng.gen();
            let mut a = 6;
            let mut c = 0.0;
            for k in 0..7 {
                c += pi[Pairs::pair_id(s, k)];
                if u < c {
                    a = k;
                    break;
                }
            }
            let out = e.step(Action::ALL[a]);
            if out.terminated {
                break if out.reward > 0.0 { 0 } else { 1 };
            }
            if out.truncated {
                break 2;
            }
        };
        count[end] += 1;
    }
    let n = episodes as f64;
    for (k, p) in [exact.success, exact.failure, exact.timeout]
        .iter()
        .enumerate()
    {
        let mc = count[k] as f64 / n;
        let sd = (p * (1.0 - p) / n).sqrt();
        assert!(
            (mc - p).abs() <= 4.0 * sd + exact.error_bound + 1e-12,
            "{env} outcome {k}: Monte Carlo {mc} vs exact {p} (4 sd = {})",
            4.0 * sd
        );
    }
    // The test means something only if the outcomes are genuinely uncertain.
    assert!(
        exact.success > 0.05 && exact.success < 0.95,
        "{env}: {exact:?}"
    );
}

#[test]
fn agrees_with_monte_carlo_doorkey() {
    monte_carlo(EnvKind::DoorKey, 0.03, 4000);
}

#[test]
fn agrees_with_monte_carlo_distshift1() {
    monte_carlo(EnvKind::DistShift1, 0.1, 4000);
}

#[test]
fn agrees_with_monte_carlo_gotodoor() {
    monte_carlo(EnvKind::GoToDoor, 0.1, 4000);
}
