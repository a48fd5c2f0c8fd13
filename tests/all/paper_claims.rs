//! The paper's oracle-discriminator sketches, checked exactly on its "expert path of length p"
//! (a corridor: the expert action moves forward, the last one succeeds; the non-expert action
//! stays, steps back, or ends the episode) across discount factors.

use crate::common;

use common::{corridor, prop_config, q, with_oracle, Detour};
use num_rational::BigRational;
use num_traits::{One, Zero};
use proptest::prelude::*;
use rewardbias::rational::Gamma;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::thresholds::beats_golden;
use rewardbias::solve::{
    analyse, find_thresholds, golden_threshold, solve, trajectory_return, DetMdp, End, Method,
    Next, TerminalKind, TerminalValues, ThresholdConfig, Trajectory,
};

fn arb_gamma() -> impl Strategy<Value = BigRational> {
    prop_oneof![
        (1i64..1000).prop_map(|k| q(k, 1000)),
        // Close to the golden threshold on both sides: 0.618033988749...
        (-1000i64..1000).prop_map(|k| q(618_033_988_749 + k, 1_000_000_000_000)),
        Just(q(99, 100)),
    ]
}

/// The expert trajectory from state 0 (p forward steps).
fn expert_traj(p: usize) -> Trajectory {
    Trajectory {
        states: (0..p as u32).collect(),
        actions: vec![0; p],
        cycle_start: None,
        end: End::Terminal(TerminalKind::Success),
    }
}

/// The paper's loop on the Back corridor: expert for p-1 steps to state p-1, then alternate
/// non-expert (back to p-2) and expert (forward to p-1) forever.
fn paper_loop(p: usize) -> Trajectory {
    let mut states: Vec<u32> = (0..p as u32).collect();
    let mut actions = vec![0u8; p - 1];
    actions.push(1); // at p-1: step back
    states.push(p as u32 - 2);
    actions.push(0); // at p-2: forward again, back to p-1 = states[p-1]
    Trajectory {
        states,
        actions,
        cycle_start: Some(p - 1),
        end: End::Loop,
    }
}

fn corridor_terminate(p: usize) -> DetMdp {
    let mut m = corridor(p, Detour::Stay);
    for s in 0..p {
        m.next[2 * s + 1] = Next::Terminal(TerminalKind::Failure);
    }
    m
}

fn value_and_success(m: &DetMdp, gamma: &BigRational) -> (BigRational, bool, bool) {
    let sol = solve(
        m,
        &Gamma::new(gamma.clone()).unwrap(),
        &TerminalValues::zero(),
        Method::ExactPolicyCertificate,
    )
    .unwrap();
    let out = analyse(m, &sol);
    (
        sol.value(0).unwrap().clone(),
        out.success_min[0],
        out.success_max[0],
    )
}

proptest! {
    #![proptest_config(prop_config())]

    /// Claim 1 (survival bias): with the positive oracle R/0 the paper's loop beats the expert
    /// iff gamma^2 + gamma - 1 >= 0, for every p >= 2; the paper's closed forms hold exactly;
    /// and the exact optimal policy from the start succeeds iff gamma is below the threshold.
    #[test]
    fn positive_loop_beats_expert_iff_golden(p in 2usize..40, gamma in arb_gamma()) {
        let m = with_oracle(&corridor(p, Detour::Back), RewardFn::Positive);
        let term = TerminalValues::zero();
        let one = BigRational::one();
        let re = trajectory_return(&m, &gamma, &term, &expert_traj(p));
        let rl = trajectory_return(&m, &gamma, &term, &paper_loop(p));
        let g = |k: usize| num_traits::pow(gamma.clone(), k);
        prop_assert_eq!(&re, &((&one - g(p)) / (&one - &gamma)));
        prop_assert_eq!(&rl, &((&one - g(p - 1)) / (&one - &gamma) + g(p) / (&one - g(2))));
        prop_assert_eq!(rl >= re, beats_golden(&gamma));
        let (v, smin, smax) = value_and_success(&m, &gamma);
        prop_assert!(v >= re.clone().max(rl));
        // gamma is rational and the threshold irrational, so there is never an exact tie.
        prop_assert_eq!(smin, !beats_golden(&gamma));
        prop_assert_eq!(smax, !beats_golden(&gamma));
        prop_assert_eq!(beats_golden(&gamma), num_traits::ToPrimitive::to_f64(&gamma).unwrap() >= golden_threshold());
    }

    /// Claim 2: with the neutral oracle R/-R the alternating loop never beats the expert, and
    /// the optimal policy (over all policies, not just that loop family) always succeeds.
    #[test]
    fn neutral_loop_never_beats_expert(p in 2usize..40, gamma in arb_gamma()) {
        let m = with_oracle(&corridor(p, Detour::Back), RewardFn::Neutral);
        let term = TerminalValues::zero();
        let re = trajectory_return(&m, &gamma, &term, &expert_traj(p));
        let rl = trajectory_return(&m, &gamma, &term, &paper_loop(p));
        prop_assert!(rl < re);
        let (v, smin, _) = value_and_success(&m, &gamma);
        prop_assert_eq!(v, re);
        prop_assert!(smin);
        // Staying in place instead of stepping back changes nothing.
        let (_, smin_stay, _) = value_and_success(&with_oracle(&corridor(p, Detour::Stay), RewardFn::Neutral), &gamma);
        prop_assert!(smin_stay);
    }

    /// Claim 3: with the neutral oracle no early termination by a non-expert action beats the
    /// expert: R_term = sum_{i<p-1} gamma^i R - gamma^(p-1) R < R_E, and the optimal policy
    /// succeeds when every non-expert action ends the episode in failure.
    #[test]
    fn neutral_no_early_termination(p in 1usize..40, gamma in arb_gamma()) {
        let m = with_oracle(&corridor_terminate(p), RewardFn::Neutral);
        let term = TerminalValues::zero();
        let re = trajectory_return(&m, &gamma, &term, &expert_traj(p));
        for k in 0..p {
            // expert for k steps, then the terminating non-expert action
            let mut t = expert_traj(k + 1);
            t.actions[k] = 1;
            t.end = End::Terminal(TerminalKind::Failure);
            prop_assert!(trajectory_return(&m, &gamma, &term, &t) < re);
        }
        let (v, smin, _) = value_and_success(&m, &gamma);
        prop_assert_eq!(v, re);
        prop_assert!(smin);
    }
}

/// The threshold search finds the golden threshold of claim 1 on the corridor, to 1e-6.
#[test]
fn threshold_search_finds_golden_ratio() {
    let m = with_oracle(&corridor(6, Detour::Back), RewardFn::Positive);
    let f = |g: &BigRational| value_and_success(&m, g).2;
    let found = find_thresholds(f, &ThresholdConfig::default());
    assert_eq!(found.len(), 1, "{found:?}");
    let c = &found[0];
    assert!(c.success_below && !c.success_above);
    assert!(&c.hi - &c.lo <= q(1, 1_000_000));
    let (lo, hi) = (
        num_traits::ToPrimitive::to_f64(&c.lo).unwrap(),
        num_traits::ToPrimitive::to_f64(&c.hi).unwrap(),
    );
    assert!(
        lo < golden_threshold() && golden_threshold() < hi,
        "{lo} {hi}"
    );
    assert!(!beats_golden(&c.lo) && beats_golden(&c.hi));
}

/// Bisection follows every change between two grid points, not just one.
#[test]
fn threshold_search_splits_multiple_changes() {
    // Success on (0.30, 0.31) only: one grid interval of 1/65 spacing holds both changes but
    // its ends agree, so a coarse grid misses them; a grid that lands inside finds both.
    let f = |g: &BigRational| *g > q(30, 100) && *g < q(31, 100);
    let coarse = ThresholdConfig {
        grid: 8,
        golden_points: 0,
        near_one: 0,
        ..ThresholdConfig::default()
    };
    assert!(
        find_thresholds(f, &coarse).is_empty(),
        "documented limitation"
    );
    let fine = ThresholdConfig {
        grid: 199,
        golden_points: 0,
        near_one: 0,
        ..ThresholdConfig::default()
    };
    let found = find_thresholds(f, &fine);
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(found[0].lo <= q(30, 100) && q(30, 100) <= found[0].hi);
    assert!(found[1].lo < q(31, 100) && q(31, 100) <= found[1].hi);
    // Grid 1/4, 1/2, 3/4: both changes lie in (1/4, 1/2) and its midpoint 3/8 differs from
    // both ends, so both halves are searched.
    let g3 = |g: &BigRational| {
        if *g < q(1, 3) {
            0
        } else if *g < q(2, 5) {
            1
        } else {
            2
        }
    };
    let one_gap = ThresholdConfig {
        grid: 3,
        golden_points: 0,
        near_one: 0,
        ..ThresholdConfig::default()
    };
    let found = find_thresholds(g3, &one_gap);
    assert_eq!(
        found
            .iter()
            .map(|c| (c.success_below, c.success_above))
            .collect::<Vec<_>>(),
        vec![(0, 1), (1, 2)]
    );
    let _ = BigRational::zero();
}
