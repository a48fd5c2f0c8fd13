//! The float certificate with an a-posteriori bound (`solve::bounded_cert`, the per-pair fast
//! path) against the exact solver: whenever it proves a policy the unique optimum, the exact
//! certificate's optimal sets are exactly that policy's actions; and the per-pair solve that
//! uses it gives the exact path's answers on tables with ties and near-ties.

use std::sync::OnceLock;

use num_rational::BigRational;
use proptest::prelude::*;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdp::pairs::Pairs;
use rewardbias::rational::{exact_double, to_f64, Gamma};
use rewardbias::rewards::table::PairRewards;
use rewardbias::solve::bounded_cert::{unique_optimal, Floats};
use rewardbias::solve::{float_pi, per_pair, solve, DetMdp, Method, TerminalValues};

use crate::common::{arb_mdp, prop_config_with, q};

/// `mdp` with a reward of its own per pair: a double from `draws` or, where the draw is
/// `None`, one of a few rationals (ties, and values that are not doubles).
fn with_rewards(mut mdp: DetMdp, draws: &[(Option<f64>, usize)]) -> DetMdp {
    let pool = [q(-1, 1), q(0, 1), q(1, 3), q(1, 1)];
    mdp.reward_values = (0..mdp.next.len())
        .map(|i| {
            let (d, k) = draws[i % draws.len()];
            d.and_then(exact_double)
                .unwrap_or_else(|| pool[k % pool.len()].clone())
        })
        .collect();
    mdp.reward = (0..mdp.next.len() as u16).collect();
    mdp
}

fn expert_start(m: &DetMdp) -> Vec<u8> {
    m.expert
        .iter()
        .map(|&x| if x == 0 { 0 } else { x.trailing_zeros() as u8 })
        .collect()
}

fn gammas() -> impl Strategy<Value = BigRational> {
    proptest::sample::select(vec![q(1, 2), q(9, 10), q(99, 100), q(999, 1000)])
}

/// GoToDoor's pairs, built once for every case.
fn gotodoor() -> &'static Pairs {
    static P: OnceLock<Pairs> = OnceLock::new();
    P.get_or_init(|| Pairs::build(EnvSpec::new(EnvKind::GoToDoor, Variant::Paper)))
}

proptest! {
    #![proptest_config(prop_config_with(512))]

    /// Sound for the float policy iteration's candidate and for an arbitrary policy.
    #[test]
    fn proved_policies_are_the_exact_optimum(
        base in arb_mdp(12, 5),
        draws in proptest::collection::vec(
            (proptest::option::weighted(0.8, -3.0f64..3.0), 0usize..4), 1..80),
        per_pair_rewards in proptest::bool::ANY,
        g in gammas(),
        absorbing in proptest::option::of(-2i64..3),
        other in proptest::collection::vec(0u8..8, 12),
    ) {
        let m = if per_pair_rewards { with_rewards(base, &draws) } else { base };
        let gamma = Gamma::new(g.clone()).unwrap();
        let term = match absorbing {
            Some(r) => TerminalValues::absorbing(&g, &q(r, 1)),
            None => TerminalValues::zero(),
        };
        let exact = solve(&m, &gamma, &term, Method::ExactPolicyCertificate).unwrap();
        let f = Floats::new(&gamma, &term);
        let rf: Vec<f64> = m.reward_values.iter().map(to_f64).collect();
        let fp = float_pi::policy_iteration(&m, f.gamma, &f.term, expert_start(&m));
        let arbitrary: Vec<u8> =
            (0..m.n_states).map(|s| other[s] % m.n_actions as u8).collect();
        let v = float_pi::evaluate(&m, f.gamma, &f.term, &arbitrary);
        for (policy, values) in [(&fp.policy, &fp.values), (&arbitrary, &v)] {
            if unique_optimal(&m, &rf, &f, policy, values) {
                let masks: Vec<u8> = policy.iter().map(|&a| 1u8 << a).collect();
                prop_assert_eq!(&exact.optimal, &masks);
            }
        }
    }
}

proptest! {
    #![proptest_config(prop_config_with(6))]

    /// `evaluate_optimum` (the fast path, the exact path where it cannot decide) against
    /// `evaluate` (the exact path for every problem), on GoToDoor tables mixing distinct
    /// doubles with a few shared values.
    #[test]
    fn per_pair_fast_path_matches_the_exact_path(
        seed in 0u64..1_000_000,
        share in 0u64..4,
        g in gammas(),
    ) {
        let pairs = gotodoor();
        let pool = [q(-1, 1), q(0, 1), q(1, 3)];
        // A cheap deterministic mix of the seed and the id.
        let rewards = PairRewards::from_exact((0..pairs.n_pairs() as u64).map(|id| {
            let h = (id ^ seed).wrapping_mul(0x9e37_79b9_7f4a_7c15).rotate_left(17);
            if h % 8 < share {
                pool[(h >> 8) as usize % pool.len()].clone()
            } else {
                exact_double(((h >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0).unwrap()
            }
        }));
        let gamma = Gamma::new(g).unwrap();
        let fast = per_pair::evaluate_optimum(pairs, &rewards, &gamma, None).unwrap();
        let exact = per_pair::evaluate(pairs, &rewards, &gamma, None).unwrap();
        prop_assert_eq!(&fast.success_min, &exact.success_min);
        prop_assert_eq!(&fast.success_max, &exact.success_max);
        prop_assert_eq!(&fast.mix, &exact.mix);
        prop_assert_eq!(fast.solves, exact.solves);
        prop_assert_eq!(fast.witness.as_ref(), exact.witness.as_ref().map(|w| &w.path));
    }
}

/// Not vacuous: on a room with a distinct double reward per pair, the float candidate is
/// proved (and is the exact optimum).
#[test]
fn proves_a_clear_optimum() {
    let base = crate::common::grid_world(8, 8, 3, false);
    let draws: Vec<(Option<f64>, usize)> = (0..base.next.len() as u64)
        .map(|i| {
            let h = i.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 11;
            (Some(h as f64 / (1u64 << 53) as f64 - 0.5), 0)
        })
        .collect();
    let m = with_rewards(base, &draws);
    let gamma = Gamma::new(q(99, 100)).unwrap();
    let term = TerminalValues::zero();
    let f = Floats::new(&gamma, &term);
    let rf: Vec<f64> = m.reward_values.iter().map(to_f64).collect();
    let fp = float_pi::policy_iteration(&m, f.gamma, &f.term, expert_start(&m));
    assert!(unique_optimal(&m, &rf, &f, &fp.policy, &fp.values));
    let exact = solve(&m, &gamma, &term, Method::ExactPolicyCertificate).unwrap();
    let masks: Vec<u8> = fp.policy.iter().map(|&a| 1u8 << a).collect();
    assert_eq!(exact.optimal, masks);
}

proptest! {
    #![proptest_config(prop_config_with(256))]

    /// `ExactValues::weighted_sums` (the per-pair value tally) sums to `sum_i p_i V(s_i)`.
    #[test]
    fn weighted_sums_are_the_weighted_values(
        m in arb_mdp(12, 4),
        g in gammas(),
        picks in proptest::collection::vec((0usize..12, 1i64..5, 1i64..7), 0..20),
    ) {
        let gamma = Gamma::new(g).unwrap();
        let sol = solve(&m, &gamma, &TerminalValues::zero(), Method::ExactPolicyCertificate).unwrap();
        let exact = sol.exact.unwrap();
        let probs: Vec<(usize, BigRational)> =
            picks.iter().map(|&(s, a, b)| (s % m.n_states, q(a, b))).collect();
        let refs: Vec<(usize, &BigRational)> = probs.iter().map(|(s, p)| (*s, p)).collect();
        let got = exact
            .weighted_sums(&refs)
            .into_iter()
            .fold(q(0, 1), |acc, v| acc + v);
        let want = probs.iter().fold(q(0, 1), |acc, (s, p)| acc + p * exact.get(*s));
        prop_assert_eq!(got, want);
    }
}
