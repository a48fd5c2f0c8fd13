//! Thresholds in gamma of stochastic MDPs (`solve::stochastic::gamma`): the exact sweep
//! against brute force (every deterministic stationary policy evaluated exactly) on both
//! sides of every threshold, between thresholds and on a grid; and on deterministic files,
//! against verify's own thresholds.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use rewardbias::mdpfile::{read, rows, stoch};
use rewardbias::rational::{q, Gamma};
use rewardbias::solve::step_fn::{StepFn, SuccessRange};
use rewardbias::solve::stochastic::{self, gamma::analyse_gamma, StochMdp};
use rewardbias::solve::{Next, TerminalKind, TerminalValues};
use rewardbias::verify::Options;

/// A seeded random stochastic MDP: `n` states, `na` actions, outcomes among the states and
/// both terminals with probabilities in sixths, two reward values.
fn random_mdp(seed: u64, n: usize, na: usize) -> StochMdp {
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
        for _ in 0..na {
            let mut left = 6;
            while left > 0 {
                let k = 1 + next() % left;
                left -= k;
                let t = match next() % (n + 2) {
                    i if i < n => Next::State(i as u32),
                    i if i == n => Next::Terminal(TerminalKind::Success),
                    _ => Next::Terminal(TerminalKind::Failure),
                };
                outcomes.push((t, q(k as i64, 6)));
            }
            out.push(outcomes.len() as u32);
            reward.push((next() % 2) as u16);
        }
    }
    let values = [
        [q(0, 1), q(1, 1)],
        [q(1, 1), q(2, 1)],
        [q(-1, 1), q(0, 1)],
        [q(1, 2), q(-1, 3)],
    ];
    StochMdp {
        start: (0..=n as u32).map(|s| na as u32 * s).collect(),
        out,
        outcomes,
        reward,
        reward_values: values[next() % values.len()].to_vec(),
    }
}

fn terminal(gamma: &BigRational, absorbing: &BigRational) -> TerminalValues {
    if absorbing.is_zero() {
        TerminalValues::zero()
    } else {
        TerminalValues::absorbing(gamma, absorbing)
    }
}

/// The success range of the optimal policies at `gamma` by brute force: every deterministic
/// policy's exact values give the optimum; every policy taking only optimal actions is
/// evaluated for its success.
fn brute(
    m: &StochMdp,
    gamma: &BigRational,
    absorbing: &BigRational,
    initial: &[(u32, BigRational)],
) -> SuccessRange {
    let n = m.n_states();
    let na = (m.start[1] - m.start[0]) as usize;
    let term = terminal(gamma, absorbing);
    let policies: Vec<Vec<usize>> = (0..na.pow(n as u32))
        .map(|mut code| {
            (0..n)
                .map(|_| {
                    let a = code % na;
                    code /= na;
                    a
                })
                .collect()
        })
        .collect();
    let values: Vec<Vec<BigRational>> = policies
        .iter()
        .map(|p| stochastic::evaluate(m, gamma, &term, p).unwrap())
        .collect();
    let best: Vec<BigRational> = (0..n)
        .map(|s| values.iter().map(|v| v[s].clone()).max().unwrap())
        .collect();
    let q_value = |k: usize| {
        let mut acc = BigRational::zero();
        for (t, p) in m.outcomes(k) {
            acc += p * match t {
                Next::State(j) => best[*j as usize].clone(),
                Next::Terminal(kind) => term.get(*kind).clone(),
            };
        }
        &m.reward_values[m.reward[k] as usize] + gamma * acc
    };
    let optimal: Vec<Vec<bool>> = (0..n)
        .map(|s| m.pairs(s).map(|k| q_value(k) == best[s]).collect())
        .collect();
    let mut range: Option<SuccessRange> = None;
    for p in policies.iter().filter(|p| (0..n).all(|s| optimal[s][p[s]])) {
        let succ = &stochastic::absorption(m, p).unwrap()[0];
        let w: BigRational = initial.iter().map(|(s, x)| x * &succ[*s as usize]).sum();
        range = Some(match range {
            None => SuccessRange {
                min: w.clone(),
                max: w,
            },
            Some(r) => SuccessRange {
                min: r.min.min(w.clone()),
                max: r.max.max(w),
            },
        });
    }
    range.expect("some policy is optimal")
}

/// Rational points on both sides of every breakpoint (2^-30 away), between neighbouring
/// breakpoints, and on a grid.
fn probe_points(step: &StepFn<SuccessRange>) -> Vec<BigRational> {
    let mut pts: Vec<BigRational> = (1..40).map(|k| q(k, 40)).collect();
    let eps = BigRational::new(BigInt::one(), BigInt::one() << 30usize);
    let inside = |x: &BigRational| *x > BigRational::zero() && *x < BigRational::one();
    let mut prev: Option<BigRational> = None;
    for p in &step.points {
        let mut r = p.clone();
        r.refine_bits(40);
        let (lo, hi) = (r.lo() - &eps, r.hi() + &eps);
        if let Some(x) = r.as_rational() {
            pts.push(x.clone());
        }
        if let Some(pv) = &prev {
            pts.push((pv + &lo) / BigRational::from_integer(2.into()));
        }
        prev = Some(hi.clone());
        pts.extend([lo, hi].into_iter().filter(inside));
    }
    pts
}

#[test]
fn the_sweep_agrees_with_brute_force_on_random_stochastic_mdps() {
    let mut thresholds = 0;
    for seed in 0..60u64 {
        let (n, na) = if seed % 3 == 0 { (3, 3) } else { (4, 2) };
        let m = random_mdp(seed, n, na);
        let absorbing = [q(0, 1), q(1, 1), q(-1, 2)][seed as usize % 3].clone();
        let initial = vec![(0u32, q(1, 2)), (1, q(1, 2))];
        let (step, _) = analyse_gamma(&m, &absorbing, &initial).unwrap();
        thresholds += step.points.len();
        for x in probe_points(&step) {
            assert_eq!(
                step.value_at(&x),
                &brute(&m, &x, &absorbing, &initial),
                "seed {seed} at gamma = {x}"
            );
        }
        // The breakpoints are changes: the value differs on one side or at the point.
        for i in 0..step.points.len() {
            assert!(
                step.between[i] != step.at[i] || step.at[i] != step.between[i + 1],
                "seed {seed}: breakpoint {i} changes nothing"
            );
        }
    }
    // The test is about thresholds: the random MDPs must have some.
    assert!(thresholds >= 10, "only {thresholds} thresholds in 60 MDPs");
}

fn opts(gamma: BigRational) -> Options {
    Options::new(Gamma::new(gamma).unwrap())
}

#[test]
fn on_deterministic_files_the_sweep_gives_verifys_thresholds() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/beyond");
    for file in ["frozenlake4x4.json", "cliffwalking.json"] {
        let m = read::read(&dir.join(file)).unwrap();
        assert!(m.is_deterministic());
        let o = opts(q(99, 100));
        let det = rows::run_mdp(&o, m.clone(), file, |_| {}).unwrap();
        let sto = stoch::rows(&o, &m, &|_: &str| {}).unwrap();
        assert_eq!(det.rows.len(), sto.len());
        let mut seen = 0;
        for (d, s) in det.rows.iter().zip(&sto) {
            let (dp, sp) = (d.picture.as_ref().unwrap(), s.picture.as_ref().unwrap());
            let text = |p: &rewardbias::verify::GammaPicture| {
                p.thresholds
                    .iter()
                    .map(|t| {
                        (
                            t.decimal.clone(),
                            serde_json::to_string(&t.success_below).unwrap(),
                            serde_json::to_string(&t.success_at).unwrap(),
                            serde_json::to_string(&t.success_above).unwrap(),
                            t.is_paper_threshold,
                        )
                    })
                    .collect::<Vec<_>>()
            };
            assert_eq!(text(dp), text(sp), "{file} {:?}", d.reward);
            assert_eq!(
                serde_json::to_string(&dp.blackwell).unwrap(),
                serde_json::to_string(&sp.blackwell).unwrap()
            );
            seen += dp.thresholds.len();
        }
        assert!(seen > 0, "{file}: no thresholds to compare");
    }
}
