//! Hand-built cases: value gaps far below `f64` resolution, exact ties through long loops at
//! `gamma = 0.99`, and DAC's absorbing reward.

use crate::common;

use common::q;
use num_bigint::BigInt;
use num_rational::BigRational;
use rewardbias::rational::Gamma;
use rewardbias::solve::{
    analyse, solve, DetMdp, Method, Next, Outcome, TerminalKind, TerminalValues,
};

fn exact(m: &DetMdp, gamma: &BigRational, term: &TerminalValues) -> rewardbias::solve::Solution {
    let gamma = Gamma::new(gamma.clone()).unwrap();
    solve(m, &gamma, term, Method::ExactPolicyCertificate).unwrap()
}

/// Two ways to succeed whose rewards differ by 1e-20: only the better one is optimal.
#[test]
fn gap_below_float_resolution() {
    let tiny = BigRational::new(1.into(), BigInt::from(10).pow(20));
    let m = DetMdp {
        n_states: 1,
        n_actions: 2,
        next: vec![
            Next::Terminal(TerminalKind::Success),
            Next::Terminal(TerminalKind::Failure),
        ],
        reward: vec![0, 1],
        reward_values: vec![q(1, 1), q(1, 1) + &tiny],
        expert: vec![1],
    };
    let sol = exact(&m, &q(99, 100), &TerminalValues::zero());
    assert_eq!(sol.optimal, vec![0b10]);
    assert_eq!(sol.value(0).unwrap(), q(1, 1) + &tiny);
    let out = analyse(&m, &sol);
    assert!(!out.success_max[0]);
    // The float method cannot tell them apart and reports both as (near-)optimal.
    let fl = solve(
        &m,
        &Gamma::new(q(99, 100)).unwrap(),
        &TerminalValues::zero(),
        Method::FloatPolicyIteration,
    )
    .unwrap();
    assert_eq!(fl.optimal, vec![0b11]);
}

/// State 0 chooses between ending now with reward `x` (action 0) and entering a 150-state
/// cycle paying 1 on an irregular pattern of steps (action 1). The cycle's value at gamma = 0.99 has a
/// denominator of hundreds of digits; `x` is set to that value exactly, or off by 1e-40.
fn loop_vs_stop(x: BigRational) -> DetMdp {
    let c = 150;
    let n = 1 + c;
    let mut next = Vec::new();
    let mut reward = Vec::new();
    // state 0
    next.push(Next::Terminal(TerminalKind::Success));
    reward.push(2);
    next.push(Next::State(1));
    reward.push(0);
    for i in 0..c {
        let succ = Next::State(1 + ((i + 1) % c) as u32);
        let r = if (i * i + i / 7) % 11 < 4 && i != 149 {
            1
        } else {
            0
        };
        next.push(succ);
        reward.push(r);
        next.push(succ);
        reward.push(r);
    }
    DetMdp {
        n_states: n,
        n_actions: 2,
        next,
        reward,
        reward_values: vec![q(0, 1), q(1, 1), x],
        expert: vec![1; n],
    }
}

#[test]
fn exact_ties_through_long_loops() {
    let gamma = q(99, 100);
    let term = TerminalValues::zero();
    // Value of action 1 at state 0: 0 + gamma * V(cycle start).
    let probe = exact(&loop_vs_stop(q(0, 1)), &gamma, &term);
    let v_loop = probe.value(0).unwrap(); // x = 0 < loop value
    assert!(
        v_loop.denom().bits() > 300,
        "denominator {} bits",
        v_loop.denom().bits()
    );
    assert_eq!(probe.optimal[0], 0b10);
    let eps = BigRational::new(1.into(), BigInt::from(10).pow(40));

    let tie = loop_vs_stop(v_loop.clone());
    let sol = exact(&tie, &gamma, &term);
    assert_eq!(sol.optimal[0], 0b11, "exact tie: both optimal");
    let out = analyse(&tie, &sol);
    assert!(out.success_max[0] && !out.success_min[0]);
    assert_eq!(out.canonical[0], Outcome::Terminal(TerminalKind::Success));

    let above = loop_vs_stop(&v_loop + &eps);
    let sol = exact(&above, &gamma, &term);
    assert_eq!(sol.optimal[0], 0b01);
    assert!(analyse(&above, &sol).success_min[0]);

    let below = loop_vs_stop(&v_loop - &eps);
    let sol = exact(&below, &gamma, &term);
    assert_eq!(sol.optimal[0], 0b10);
    let out = analyse(&below, &sol);
    assert!(!out.success_max[0]);
    assert_eq!(out.canonical[0], Outcome::Loop { cycle_start: 1 });
}

/// DAC: an absorbing reward per step makes ending attractive (> 0), repulsive (< 0) or neutral.
#[test]
fn dac_absorbing_reward_decides_termination() {
    // One state: action 0 ends the episode (success), action 1 stays; both pay the oracle
    // "other" reward 0 here, so only the absorbing state matters.
    let m = DetMdp {
        n_states: 1,
        n_actions: 2,
        next: vec![Next::Terminal(TerminalKind::Success), Next::State(0)],
        reward: vec![0, 0],
        reward_values: vec![q(0, 1)],
        expert: vec![1],
    };
    let gamma = q(9, 10);
    for (r_abs, mask) in [(q(1, 100), 0b01), (q(-1, 100), 0b10), (q(0, 1), 0b11)] {
        let term = TerminalValues::absorbing(&gamma, &r_abs);
        assert_eq!(
            term.get(TerminalKind::Failure),
            &(&r_abs / (q(1, 1) - &gamma))
        );
        assert_eq!(
            exact(&m, &gamma, &term).optimal,
            vec![mask],
            "r_abs = {r_abs}"
        );
    }
}

/// The certified solver on a MiniGrid-sized room with every oracle reward (smoke + speed).
#[test]
fn grid_world_all_rewards() {
    let base = common::grid_world(20, 20, 3, true);
    let gamma = q(99, 100);
    for rf in rewardbias::rewards::RewardFn::all() {
        if rf.oracle(&q(1, 1)).is_err() {
            continue;
        }
        let m = common::with_oracle(&base, rf);
        let sol = exact(&m, &gamma, &TerminalValues::zero());
        let vals = sol.exact.as_ref().unwrap().to_vec();
        rewardbias::solve::check_certificate(&m, &gamma, &TerminalValues::zero(), &vals).unwrap();
    }
}

/// DAC's absorbing reward as a free parameter: the optimal policy of the corridor with the
/// positive oracle succeeds exactly when the absorbing state pays enough per step.
#[test]
fn dac_absorbing_interval() {
    use rewardbias::solve::find_changes;
    let m = common::with_oracle(
        &common::corridor(4, common::Detour::Back),
        rewardbias::rewards::RewardFn::Dac,
    );
    let gamma = q(99, 100);
    let f = |r_abs: &BigRational| {
        let term = TerminalValues::absorbing(&gamma, r_abs);
        analyse(&m, &exact(&m, &gamma, &term)).success_min[0]
    };
    let grid: Vec<BigRational> = (-32..=32).map(|k| q(k, 16)).collect();
    let found = find_changes(&grid, f, &q(1, 1_000_000));
    assert_eq!(found.len(), 1, "{found:?}");
    // At the last state: finish (1 + gamma r / (1 - gamma)) or alternate back/forward forever
    // (gamma / (1 - gamma^2)); finishing wins iff r > (gamma^2 + gamma - 1) / (gamma (1 + gamma)).
    let c = &found[0];
    assert!(!c.success_below && c.success_above);
    let one = q(1, 1);
    let expected = (&gamma * &gamma + &gamma - &one) / (&gamma * (&one + &gamma));
    assert!(c.lo < expected && expected <= c.hi, "{c:?}");
}
