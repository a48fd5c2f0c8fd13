//! Properties of the certified solver on random small deterministic MDPs.

use crate::common;

use common::{arb_mdp, prop_config, q};
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use proptest::prelude::*;
use rewardbias::rational::Gamma;
use rewardbias::solve::{
    analyse, check_certificate, exact_eval, solve, solve_many, trajectory, trajectory_return,
    CertificateViolation, DetMdp, End, Guarantee, Method, Next, Outcome, TerminalKind,
    TerminalValues,
};

fn arb_gamma() -> impl Strategy<Value = Gamma> {
    prop_oneof![
        Just(q(1, 2)),
        Just(q(9, 10)),
        Just(q(99, 100)),
        Just(q(61, 100)),
        Just(q(62, 100)),
        Just(q(999, 1000)),
        (1i64..100).prop_map(|k| q(k, 100)),
    ]
    .prop_map(|g| Gamma::new(g).unwrap())
}

fn arb_terminal() -> impl Strategy<Value = TerminalValues> {
    prop_oneof![
        3 => Just(TerminalValues::zero()),
        1 => (-3i64..=3, -3i64..=3, -3i64..=3).prop_map(|(a, b, c)| TerminalValues { values: [q(a, 2), q(b, 2), q(c, 2)] }),
    ]
}

/// Independent exact value of following `policy` from `s`: walk to a terminal or the first
/// repeated state, then prefix sum plus a geometric cycle sum.
fn brute_value(
    m: &DetMdp,
    gamma: &BigRational,
    term: &TerminalValues,
    policy: &[u8],
    s: usize,
) -> BigRational {
    let mut seen = vec![None; m.n_states];
    let mut rewards = Vec::new();
    let mut cur = s;
    let tail = loop {
        if let Some(i) = seen[cur] {
            // rewards[i..] repeats forever.
            let c = rewards.len() - i;
            let mut cyc = BigRational::zero();
            let mut g = BigRational::one();
            for r in &rewards[i..] {
                cyc += &g * r;
                g *= gamma;
            }
            let cyc = cyc / (BigRational::one() - g);
            // value = sum_{k<i} g^k r_k + g^i * cyc
            let _ = c;
            let mut v = BigRational::zero();
            let mut g = BigRational::one();
            for r in &rewards[..i] {
                v += &g * r;
                g *= gamma;
            }
            return v + g * cyc;
        }
        seen[cur] = Some(rewards.len());
        let a = policy[cur] as usize;
        rewards.push(m.reward_value(cur, a).clone());
        match m.next(cur, a) {
            Next::State(t) => cur = t as usize,
            Next::Terminal(k) => break term.get(k).clone(),
        }
    };
    let mut v = tail;
    for r in rewards.iter().rev() {
        v = r + gamma * v;
    }
    v
}

/// Every deterministic stationary policy of `m` (tiny MDPs only).
fn all_policies(m: &DetMdp) -> Vec<Vec<u8>> {
    let mut out = vec![vec![]];
    for _ in 0..m.n_states {
        out = out
            .into_iter()
            .flat_map(|p| {
                (0..m.n_actions as u8).map(move |a| {
                    let mut p = p.clone();
                    p.push(a);
                    p
                })
            })
            .collect();
    }
    out
}

proptest! {
    #![proptest_config(prop_config())]

    /// Certified values equal the best value over all deterministic stationary policies, and
    /// the optimal-action sets and success ranges match brute force over the optimal policies.
    #[test]
    fn exact_equals_brute_force(m in arb_mdp(4, 3), gamma in arb_gamma(), term in arb_terminal()) {
        let sol = solve(&m, &gamma, &term, Method::ExactPolicyCertificate).unwrap();
        prop_assert_eq!(sol.guarantee, Guarantee::Exact);
        let policies = all_policies(&m);
        let values: Vec<Vec<BigRational>> = policies
            .iter()
            .map(|p| (0..m.n_states).map(|s| brute_value(&m, &gamma, &term, p, s)).collect())
            .collect();
        let best: Vec<BigRational> = (0..m.n_states)
            .map(|s| values.iter().map(|v| v[s].clone()).max().unwrap())
            .collect();
        for s in 0..m.n_states {
            prop_assert_eq!(&sol.value(s).unwrap(), &best[s], "state {}", s);
        }
        // Optimal policies are those attaining the optimum everywhere.
        let optimal: Vec<&Vec<u8>> = policies.iter().zip(&values).filter(|(_, v)| **v == best).map(|(p, _)| p).collect();
        let outs = analyse(&m, &sol);
        for s in 0..m.n_states {
            let mask = optimal.iter().fold(0u8, |acc, p| acc | (1 << p[s]));
            prop_assert_eq!(sol.optimal[s], mask, "optimal actions of state {}", s);
            prop_assert_eq!(sol.policy[s], mask.trailing_zeros() as u8);
            let succ: Vec<bool> = optimal.iter().map(|p| trajectory(&m, s, p).end == End::Terminal(TerminalKind::Success)).collect();
            prop_assert_eq!(outs.success_max[s], succ.iter().any(|&b| b), "success_max of {}", s);
            prop_assert_eq!(outs.success_min[s], succ.iter().all(|&b| b), "success_min of {}", s);
        }
        prop_assert!(check_certificate(&m, &gamma, &term, &sol.exact.as_ref().unwrap().to_vec()).is_ok());
    }

    /// Float policy iteration agrees with the exact values to 1e-9 (relative to 1 + |v|).
    #[test]
    fn float_agrees_with_exact(m in arb_mdp(30, 7), gamma in arb_gamma(), term in arb_terminal()) {
        let ex = solve(&m, &gamma, &term, Method::ExactPolicyCertificate).unwrap();
        let fl = solve(&m, &gamma, &term, Method::FloatPolicyIteration).unwrap();
        prop_assert_eq!(fl.guarantee, Guarantee::Float);
        for s in 0..m.n_states {
            let e = ex.value(s).unwrap().to_f64().unwrap();
            prop_assert!((fl.values_f64[s] - e).abs() <= 1e-9 * (1.0 + e.abs()), "state {}: {} vs {}", s, fl.values_f64[s], e);
            prop_assert_eq!(ex.values_f64[s], e);
        }
    }

    /// Perturbing one optimal value down is rejected with a violation naming that state;
    /// perturbing it up is rejected too; and the exact values of a non-optimal policy are
    /// rejected while an optimal policy's are accepted.
    #[test]
    fn certificate_rejects_wrong_values(
        m in arb_mdp(12, 4),
        gamma in arb_gamma(),
        pick in any::<prop::sample::Index>(),
        policy_seed in proptest::collection::vec(any::<prop::sample::Index>(), 12),
        delta in (1i64..1000).prop_map(|k| q(k, 1_000_000_000)),
    ) {
        let term = TerminalValues::zero();
        let sol = solve(&m, &gamma, &term, Method::ExactPolicyCertificate).unwrap();
        let v = sol.exact.as_ref().unwrap().to_vec();
        let s = pick.index(m.n_states);
        let mut down = v.clone();
        down[s] -= &delta;
        // The first violation is at s itself (its optimal action now beats it) or at an
        // earlier state whose optimal action leads to s (its best Q-value fell below its claim).
        let leads_to_s = |p: usize| (0..m.n_actions).any(|a| m.next(p, a) == Next::State(s as u32));
        match check_certificate(&m, &gamma, &term, &down) {
            Err(CertificateViolation::Improvable { state, gap, .. }) => {
                prop_assert_eq!(state, s);
                prop_assert!(gap.is_positive());
            }
            Err(CertificateViolation::Unattained { state, gap }) => {
                prop_assert!(leads_to_s(state) && state < s, "state {} named for a change at {}", state, s);
                prop_assert!(gap.is_positive());
            }
            other => prop_assert!(false, "expected a violation at or before {}, got {:?}", s, other),
        }
        let mut up = v.clone();
        up[s] += &delta;
        prop_assert!(check_certificate(&m, &gamma, &term, &up).is_err());
        // A policy's exact values pass the certificate iff they are optimal.
        let policy: Vec<u8> = (0..m.n_states).map(|i| policy_seed[i].index(m.n_actions) as u8).collect();
        let vp = exact_eval::evaluate(&m, &gamma, &term, &policy).to_vec();
        prop_assert_eq!(check_certificate(&m, &gamma, &term, &vp).is_ok(), vp == v);
    }

    /// The canonical outcome, the witness trajectory and its exact return agree with the values.
    #[test]
    fn witnesses_match_values(m in arb_mdp(20, 5), gamma in arb_gamma(), term in arb_terminal()) {
        let sol = solve(&m, &gamma, &term, Method::ExactPolicyCertificate).unwrap();
        let outs = analyse(&m, &sol);
        for s in 0..m.n_states {
            let t = trajectory(&m, s, &sol.policy);
            prop_assert_eq!(trajectory_return(&m, &gamma, &term, &t), sol.value(s).unwrap());
            match (outs.canonical[s], t.end) {
                (Outcome::Terminal(k), End::Terminal(k2)) => prop_assert_eq!(k, k2),
                (Outcome::Loop { cycle_start }, End::Loop) => {
                    prop_assert_eq!(t.states[t.cycle_start.unwrap()], cycle_start)
                }
                (o, e) => prop_assert!(false, "outcome {:?} but trajectory ends {:?}", o, e),
            }
            if outs.success_min[s] {
                prop_assert!(outs.success_max[s]);
                prop_assert_eq!(outs.canonical[s], Outcome::Terminal(TerminalKind::Success));
            }
        }
    }

    /// Values are monotone in the terminal values and in the rewards (raising any of them
    /// never lowers any optimal value).
    #[test]
    fn values_monotone_in_rewards(m in arb_mdp(15, 4), gamma in arb_gamma(), bump in 0usize..7) {
        let base = solve(&m, &gamma, &TerminalValues::zero(), Method::ExactPolicyCertificate).unwrap();
        let mut m2 = m.clone();
        m2.reward_values[bump] += q(1, 3);
        let up = solve(&m2, &gamma, &TerminalValues::uniform(q(1, 5)), Method::ExactPolicyCertificate).unwrap();
        for s in 0..m.n_states {
            prop_assert!(up.value(s).unwrap() >= base.value(s).unwrap());
        }
    }
}

/// Results do not depend on the rayon thread count.
#[test]
fn thread_count_independence() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let mdps: Vec<DetMdp> = (0..40)
        .map(|_| arb_mdp(60, 7).new_tree(&mut runner).unwrap().current())
        .collect();
    let gamma = Gamma::new(q(99, 100)).unwrap();
    let run = |threads: usize| {
        crate::common::on_threads(threads, || {
            solve_many(
                &mdps,
                &gamma,
                &TerminalValues::zero(),
                Method::ExactPolicyCertificate,
            )
        })
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.len(), mdps.len());
    assert_eq!(one, two);
    for (m, r) in mdps.iter().zip(&one) {
        assert_eq!(
            r.as_ref().unwrap(),
            &solve(
                m,
                &gamma,
                &TerminalValues::zero(),
                Method::ExactPolicyCertificate
            )
            .unwrap()
        );
    }
}

/// Invalid input is refused with an error naming the fix, not a panic.
#[test]
fn bad_input_is_an_error() {
    let m = common::corridor(3, common::Detour::Stay);
    for g in [q(0, 1), q(1, 1), q(-1, 2), q(3, 2)] {
        let e = Gamma::new(g).unwrap_err();
        assert!(e.to_string().contains("strictly between 0 and 1"), "{e}");
    }
    let half = Gamma::new(q(1, 2)).unwrap();
    let mut bad = m.clone();
    bad.next[1] = Next::State(7);
    assert!(solve(
        &bad,
        &half,
        &TerminalValues::zero(),
        Method::ExactPolicyCertificate
    )
    .is_err());
    let mut bad = m.clone();
    bad.reward[0] = 5;
    assert!(solve(
        &bad,
        &half,
        &TerminalValues::zero(),
        Method::ExactPolicyCertificate
    )
    .is_err());
    assert!(check_certificate(&m, &q(1, 2), &TerminalValues::zero(), &[]).is_err());
}

/// A big integer from 64-bit digits (least significant first), negated when `neg`.
fn big(digits: &[u64], neg: bool) -> num_bigint::BigInt {
    let m = digits
        .iter()
        .rev()
        .fold(num_bigint::BigInt::zero(), |acc, &d| (acc << 64) + d);
    if neg {
        -m
    } else {
        m
    }
}

/// Digits whose leading bits are often runs of ones or zeros, where the rounding of the
/// leading bits is closest to a tie.
fn arb_digits(max: usize) -> impl Strategy<Value = Vec<u64>> {
    let digit = prop_oneof![
        any::<u64>(),
        Just(u64::MAX),
        Just(0),
        Just(1 << 63),
        (0u32..64).prop_map(|k| 1u64 << k),
        (0u32..64).prop_map(|k| u64::MAX >> k),
    ];
    proptest::collection::vec(digit, 1..=max)
}

proptest! {
    #![proptest_config(common::prop_config_with(2000))]

    /// The solver's conversion of an unnormalised ratio `n / (d 2^e)` is `BigRational`'s.
    #[test]
    fn nearest_f64_is_num_rationals(
        n in arb_digits(10), neg in any::<bool>(), d in arb_digits(10), e in prop_oneof![Just(0u64), 0u64..300],
    ) {
        let (n, d) = (big(&n, neg), big(&d, false));
        prop_assume!(!d.is_zero());
        let want = BigRational::new_raw(n.clone(), &d << e).to_f64().unwrap();
        let got = exact_eval::nearest_f64(&n, &d, e);
        prop_assert_eq!(got.to_bits(), want.to_bits(), "{} / ({} 2^{})", n, d, e);
    }
}

#[test]
fn nearest_f64_rounds_ties_to_even() {
    use num_bigint::BigInt;
    // (2^53 + 1) / 1 and (2^53 + 3) / 1 are halfway between doubles; so is either over 2^e.
    for (n, e) in [(1u64 << 53) + 1, (1 << 53) + 3]
        .into_iter()
        .flat_map(|n| [0u64, 7, 100].map(|e| (n, e)))
    {
        for neg in [false, true] {
            let n = if neg {
                -BigInt::from(n)
            } else {
                BigInt::from(n)
            };
            let want = BigRational::new_raw(n.clone(), BigInt::one() << e)
                .to_f64()
                .unwrap();
            assert_eq!(exact_eval::nearest_f64(&n, &BigInt::one(), e), want);
        }
    }
}
