//! The exact finite-horizon evaluation of a stochastic policy: exact on hand-built chains, and
//! within a Monte Carlo confidence interval of the real env sampled by `reset` and `step`.

use std::collections::HashMap;

use crate::common::q;
use num_rational::BigRational;
use rand::{Rng, SeedableRng};
use rewardbias::envs::{Action, Env, EnvKind, EnvSpec, EnvState, Variant};
use rewardbias::mdp::pairs::Pairs;
use rewardbias::mdp::Transition;
use rewardbias::pairsolve::chain::{evaluate, evaluate_exact, evaluate_pairs, ChainError};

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

/// The plain pass the blocked evaluation must reproduce bit for bit: every step over all
/// states, each state's new mass summed over its predecessor entries in pair order, the
/// success and failure increments summed per chunk of 1024 states (non-zero masses only) and
/// the chunk sums in order.
fn plain_pass(next: &[Transition], initial: &[f64], pi: &[f64], steps: u32) -> [f64; 3] {
    const CHUNK: usize = 1024;
    let n = initial.len();
    let mut preds: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (k, t) in next.iter().enumerate() {
        if let Transition::State(j) = t {
            preds[*j as usize].push(k);
        }
    }
    let ends: Vec<[f64; 2]> = (0..n)
        .map(|s| {
            let mut e = [0.0; 2];
            for a in 0..7 {
                match next[s * 7 + a] {
                    Transition::Success => e[0] += pi[s * 7 + a],
                    Transition::Failure => e[1] += pi[s * 7 + a],
                    Transition::State(_) => {}
                }
            }
            e
        })
        .collect();
    let chunked = |mass: &[f64], f: &dyn Fn(usize, f64) -> [f64; 2]| {
        let mut total = [0.0f64; 2];
        for (c, xs) in mass.chunks(CHUNK).enumerate() {
            let mut acc = [0.0f64; 2];
            for (i, &m) in xs.iter().enumerate() {
                if m != 0.0 {
                    let v = f(c * CHUNK + i, m);
                    acc[0] += v[0];
                    acc[1] += v[1];
                }
            }
            total = [total[0] + acc[0], total[1] + acc[1]];
        }
        total
    };
    let mut mass = initial.to_vec();
    let (mut success, mut failure) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        let [s, f] = chunked(&mass, &|s, m| [m * ends[s][0], m * ends[s][1]]);
        success += s;
        failure += f;
        mass = preds
            .iter()
            .map(|p| {
                let mut acc = 0.0f64;
                for &k in p {
                    acc += mass[k / 7] * pi[k];
                }
                acc
            })
            .collect();
    }
    let [timeout, _] = chunked(&mass, &|_, m| [m, 0.0]);
    [success, failure, timeout]
}

#[test]
fn blocked_evaluation_is_the_plain_pass_bit_for_bit() {
    use rewardbias::pairsolve::chain::{self, ChainModel};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    // 5000 states in groups closed under the transitions: whole chunks (blocks of one or two
    // chunks), chunks 0, 2, 4 against 1, 3 (a block of chunks that are not adjacent), groups
    // across chunk boundaries (one block), and one group over everything.
    let n = 5000;
    let modes: [(&str, fn(usize) -> usize); 5] = [
        ("chunks", |s| s / 1024),
        ("pairs of chunks", |s| s / 2048),
        ("alternate chunks", |s| s / 1024 % 2),
        ("across chunks", |s| s / 700),
        ("one group", |_| 0),
    ];
    for (mode, group_of) in modes {
        let members: Vec<Vec<u32>> = {
            let mut m: Vec<Vec<u32>> = vec![Vec::new(); n];
            for s in 0..n {
                m[group_of(s)].push(s as u32);
            }
            m
        };
        let next: Vec<Transition> = (0..n * 7)
            .map(|k| {
                let g = &members[group_of(k / 7)];
                match rng.gen_range(0..20) {
                    0 => Transition::Success,
                    1 => Transition::Failure,
                    _ => Transition::State(g[rng.gen_range(0..g.len())]),
                }
            })
            .collect();
        let pi: Vec<f64> = (0..n)
            .flat_map(|_| {
                let w: Vec<f64> = (0..7).map(|_| rng.gen_range(0.01..1.0)).collect();
                let sum: f64 = w.iter().sum();
                w.into_iter().map(move |x| x / sum)
            })
            .collect();
        let initial: Vec<BigRational> = (0..n)
            .map(|s| if s % 3 == 0 { q(1, 1667) } else { q(0, 1) })
            .collect();
        let init_f: Vec<f64> = initial
            .iter()
            .map(|p| num_traits::ToPrimitive::to_f64(p).unwrap())
            .collect();
        let model = ChainModel::new(&next, 7, &initial).unwrap();
        // Other policies to run side by side with `pi`: 1 to 2 * LANES + 1 of them, so that
        // groups are full and short.
        let others: Vec<Vec<f64>> = (0..2 * chain::LANES + 1)
            .map(|_| {
                (0..n)
                    .flat_map(|_| {
                        let w: Vec<f64> = (0..7).map(|_| rng.gen_range(0.0..1.0)).collect();
                        let sum: f64 = w.iter().sum();
                        w.into_iter().map(move |x| x / sum)
                    })
                    .collect()
            })
            .collect();
        for steps in [0, 1, 37] {
            let got = model.evaluate(&pi, steps).unwrap();
            let want = plain_pass(&next, &init_f, &pi, steps);
            let bits = |o: &chain::ChainOutcome| {
                [o.success, o.failure, o.timeout, o.error_bound].map(f64::to_bits)
            };
            let g = bits(&got);
            for k in 0..3 {
                assert_eq!(
                    g[k],
                    want[k].clamp(0.0, 1.0).to_bits(),
                    "{mode}, {steps} steps, outcome {k}"
                );
            }
            for m in [1, 2, chain::LANES, chain::LANES + 1, 2 * chain::LANES + 2] {
                let policies: Vec<&[f64]> = std::iter::once(pi.as_slice())
                    .chain(others.iter().map(|p| p.as_slice()))
                    .take(m)
                    .collect();
                let many = model.evaluate_many(&policies, steps).unwrap();
                assert_eq!(many.len(), m);
                for (i, (o, p)) in many.iter().zip(&policies).enumerate() {
                    let alone = model.evaluate(p, steps).unwrap();
                    assert_eq!(
                        bits(o),
                        bits(&alone),
                        "{mode}, {steps} steps, {m} policies, #{i}"
                    );
                }
            }
        }
    }
}
