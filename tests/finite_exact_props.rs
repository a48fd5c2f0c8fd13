//! Exact finite-horizon backward induction against brute force over all action sequences.
mod common;

use common::{arb_mdp, q};
use num_rational::BigRational;
use num_traits::{One, Zero};
use proptest::prelude::*;
use rewardbias::rational::Gamma;
use rewardbias::solve::finite_exact::solve_finite;
use rewardbias::solve::{DetMdp, Next, TerminalKind};

/// One action sequence: its return, how it ends, its actions.
type Sequence = (BigRational, Option<TerminalKind>, Vec<u8>);

/// Every action sequence from `s` at time `t`.
#[allow(clippy::too_many_arguments)]
fn sequences(
    m: &DetMdp,
    g: &BigRational,
    abs: &BigRational,
    horizon: usize,
    s: usize,
    t: usize,
    out: &mut Vec<Sequence>,
    prefix: &mut Vec<u8>,
    ret: BigRational,
    disc: BigRational,
) {
    if t == horizon {
        out.push((ret, None, prefix.clone()));
        return;
    }
    for a in 0..m.n_actions {
        let r = &ret + &disc * m.reward_value(s, a);
        prefix.push(a as u8);
        match m.next(s, a) {
            Next::Terminal(k) => {
                // The absorbing state pays `abs` for each remaining step after this one.
                let mut tail = BigRational::zero();
                let mut d = &disc * g;
                for _ in t + 1..horizon {
                    tail += &d * abs;
                    d *= g;
                }
                out.push((r + tail, Some(k), prefix.clone()));
            }
            Next::State(j) => sequences(
                m,
                g,
                abs,
                horizon,
                j as usize,
                t + 1,
                out,
                prefix,
                r,
                &disc * g,
            ),
        }
        prefix.pop();
    }
}

proptest! {
    #![proptest_config(common::prop_config_with(256))]

    #[test]
    fn equals_brute_force(m in arb_mdp(4, 3), horizon in 0usize..6, g in 1i64..10, abs in -2i64..=2) {
        let gamma = q(g, 10);
        let absorbing = q(abs, 3);
        let sol = solve_finite(&m, &Gamma::new(gamma.clone()).unwrap(), &absorbing, horizon as u32).unwrap();
        for s in 0..m.n_states {
            let mut all = Vec::new();
            sequences(&m, &gamma, &absorbing, horizon, s, 0, &mut all, &mut Vec::new(), BigRational::zero(), BigRational::one());
            let best = all.iter().map(|x| x.0.clone()).max().unwrap();
            prop_assert_eq!(&sol.values[s], &best, "state {}", s);
            let opt: Vec<_> = all.iter().filter(|x| x.0 == best).collect();
            let succ = |x: &&Sequence| x.1 == Some(TerminalKind::Success);
            prop_assert_eq!(sol.success_min[s], opt.iter().all(succ));
            prop_assert_eq!(sol.success_max[s], opt.iter().any(succ));
            // The canonical policy is the lexicographically first optimal sequence.
            let first = opt.iter().min_by(|a, b| a.2.cmp(&b.2)).unwrap();
            prop_assert_eq!(sol.canonical_end[s], first.1);
            if horizon > 0 {
                let mut mask = 0u8;
                for x in &opt {
                    mask |= 1 << x.2[0];
                }
                prop_assert_eq!(sol.optimal0[s], mask);
            }
        }
    }
}

/// A decision at a gap of `2^-71`, far below `f64` resolution at values near 2: ending in
/// success now pays `2 - 2^-71`; surviving along a corridor of 70 steps (reward 1 each at
/// gamma 1/2, then failure) pays `2 - 2^-70`. Both round to the same double, so a float
/// backward induction calls them tied (success range [0, 1]); the exact one decides.
#[test]
fn decides_a_gap_far_below_f64() {
    use num_bigint::BigInt;
    let len = 70usize;
    let two = q(2, 1);
    let tiny = |k: usize| BigRational::new(BigInt::one(), BigInt::one() << k);
    // State 0: action 0 -> success (reward 2 - 2^-71), action 1 -> state 1 (reward 1).
    // States 1..=len-1: both actions move on (reward 1); state len: both fail (reward 1).
    let n = len + 1;
    let mut next = Vec::new();
    let mut reward = Vec::new();
    for s in 0..n {
        for a in 0..2 {
            let (t, r) = if s == 0 && a == 0 {
                (Next::Terminal(TerminalKind::Success), 0u16)
            } else if s == len {
                (Next::Terminal(TerminalKind::Failure), 1)
            } else {
                (Next::State(s as u32 + 1), 1)
            };
            next.push(t);
            reward.push(r);
        }
    }
    let m = DetMdp {
        n_states: n,
        n_actions: 2,
        next,
        reward,
        reward_values: vec![&two - tiny(71), q(1, 1)],
        expert: vec![1; n],
    };
    let gamma = q(1, 2);
    let sol = solve_finite(
        &m,
        &Gamma::new(gamma.clone()).unwrap(),
        &BigRational::zero(),
        100,
    )
    .unwrap();
    let survive = &two - tiny(70); // sum_{j <= 70} 2^-j
    let dash = &two - tiny(71);
    assert!(dash > survive);
    use num_traits::ToPrimitive;
    assert_eq!(
        dash.to_f64(),
        survive.to_f64(),
        "the gap is below f64 resolution"
    );
    assert_eq!(sol.values[0], dash);
    assert_eq!(sol.optimal0[0], 0b01);
    assert!(sol.success_min[0] && sol.success_max[0]);
    assert_eq!(sol.canonical_end[0], Some(TerminalKind::Success));
    // One step further down the corridor the float-invisible gap flips nothing: survival is
    // the only option there, and it ends in failure.
    assert!(!sol.success_max[1]);
}
