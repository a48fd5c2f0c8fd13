//! The float certificate with an a-posteriori bound (`solve::bounded_cert`, the per-pair fast
//! path) against the exact solver: whenever it proves a policy the unique optimum, the exact
//! certificate's optimal sets are exactly that policy's actions; and the per-pair solve that
//! uses it gives the exact path's answers on tables with ties and near-ties.

use std::collections::HashMap;
use std::sync::OnceLock;

use num_rational::BigRational;
use proptest::prelude::*;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdp::pairs::Pairs;
use rewardbias::pairsolve::per_pair;
use rewardbias::rational::{exact_double, to_f64, Gamma};
use rewardbias::rewards::table::PairRewards;
use rewardbias::solve::bounded_cert::{unique_optimal, Floats};
use rewardbias::solve::{
    analyse, float_pi, solve, DetMdp, Method, Outcome, TerminalKind, TerminalValues,
};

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

/// `[success_min, success_max, canonical success, canonical loop, optimal value]`, weighted
/// by the initial distribution, by the exact solver alone: every layout's own exact MDP
/// rebuilt here from the public pieces, solved by `solve` (exact evaluation and certificate).
fn exact_path(pairs: &Pairs, rewards: &PairRewards, gamma: &Gamma) -> [BigRational; 5] {
    let mut sums: [BigRational; 5] = std::array::from_fn(|_| q(0, 1));
    for lay in &pairs.layouts {
        let comp = &pairs.mdp.components[lay.component];
        let mut local: HashMap<u32, u16> = HashMap::new();
        let mut values = Vec::new();
        let mut reward = Vec::with_capacity(comp.next.len());
        for &g in &lay.global {
            for a in 0..7 {
                let id = if g == u32::MAX {
                    0
                } else {
                    rewards.index[Pairs::pair_id(g, a)]
                };
                let k = *local.entry(id).or_insert_with(|| {
                    values.push(rewards.values[id as usize].clone());
                    (values.len() - 1) as u16
                });
                reward.push(k);
            }
        }
        let det = DetMdp {
            n_states: comp.len(),
            n_actions: 7,
            next: comp
                .next
                .iter()
                .map(|&t| per_pair::solver_next(t))
                .collect(),
            reward,
            reward_values: values,
            expert: comp
                .shortest
                .iter()
                .map(|&m| if m == 0 { 0 } else { 1 << m.trailing_zeros() })
                .collect(),
        };
        let sol = solve(
            &det,
            gamma,
            &TerminalValues::zero(),
            Method::ExactPolicyCertificate,
        )
        .unwrap();
        let out = analyse(&det, &sol);
        for (l, p) in &lay.initial {
            let l = *l as usize;
            let canonical = out.canonical[l];
            for (i, yes) in [
                out.success_min[l],
                out.success_max[l],
                canonical == Outcome::Terminal(TerminalKind::Success),
                matches!(canonical, Outcome::Loop { .. }),
            ]
            .into_iter()
            .enumerate()
            {
                if yes {
                    sums[i] += p;
                }
            }
            sums[4] += p * sol.value(l).unwrap();
        }
    }
    sums
}

proptest! {
    #![proptest_config(prop_config_with(4))]

    /// `evaluate_optimum` and `evaluate` (the fast path, the exact path where it cannot decide)
    /// against the exact solver on every layout ([`exact_path`]), on GoToDoor tables mixing
    /// distinct doubles with a few shared values.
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
        let with_value = per_pair::evaluate(pairs, &rewards, &gamma, None).unwrap();
        let exact = exact_path(pairs, &rewards, &gamma);
        for (got, name) in [
            (&fast.success_min, "success_min"),
            (&with_value.success_min, "success_min (evaluate)"),
        ] {
            prop_assert_eq!(got, &exact[0], "{}", name);
        }
        prop_assert_eq!(&fast.success_max, &exact[1]);
        prop_assert_eq!(&with_value.success_max, &exact[1]);
        prop_assert_eq!(&fast.mix.success, &exact[2]);
        prop_assert_eq!(&fast.mix.looping, &exact[3]);
        prop_assert_eq!(&with_value.value, &exact[4]);
        prop_assert_eq!(&fast.mix, &with_value.mix);
        prop_assert_eq!(fast.solves, with_value.solves);
        prop_assert_eq!(fast.witness.as_ref(), with_value.witness.as_ref().map(|w| &w.path));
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
