//! Exact finite-horizon backward induction against brute force over all action sequences.
use crate::common;

use common::{arb_mdp, q};
use num_rational::BigRational;
use num_traits::{One, Zero};
use proptest::prelude::*;
use rewardbias::solve::finite_exact::{
    solve_finite, solve_finite_by_floats, solve_finite_by_values, solve_finite_with,
    FiniteSolution, Values,
};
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

/// Checks `sol` against every action sequence from every state.
fn check_brute_force(
    m: &DetMdp,
    gamma: &BigRational,
    absorbing: &BigRational,
    horizon: usize,
    sol: &FiniteSolution,
) -> Result<(), TestCaseError> {
    {
        for s in 0..m.n_states {
            let mut all = Vec::new();
            sequences(
                m,
                gamma,
                absorbing,
                horizon,
                s,
                0,
                &mut all,
                &mut Vec::new(),
                BigRational::zero(),
                BigRational::one(),
            );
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
    Ok(())
}

/// `arb_mdp` with its seven reward values redrawn from `{-1, 0, 1}`: every coefficient
/// difference is at most 2, below `p` for the discounts used with it, so `solve_finite` takes
/// its sequence path (the plain `arb_mdp` rewards differ by up to 24 in sixths, which sends
/// most discounts to the general path).
fn arb_small_reward_mdp(max_s: usize, max_a: usize) -> impl Strategy<Value = DetMdp> {
    (
        arb_mdp(max_s, max_a),
        proptest::collection::vec(-1i64..=1, 7),
    )
        .prop_map(|(mut m, r)| {
            m.reward_values = r.into_iter().map(|x| q(x, 1)).collect();
            m
        })
}

/// Discounts with numerator above 2 (the sequence path for rewards in {-1, 0, 1}).
const BIG_NUMERATOR: [(i64, i64); 5] = [(99, 100), (9, 10), (3, 4), (5, 7), (7, 8)];

/// The `g`-th discount of a table of (numerator, denominator).
fn gamma_of(table: &[(i64, i64)], g: usize) -> rewardbias::rational::Gamma {
    let (gn, gd) = table[g];
    rewardbias::rational::Gamma::new(q(gn, gd)).unwrap()
}

/// The `g`-th of [`BIG_NUMERATOR`].
fn big_numerator_gamma(g: usize) -> rewardbias::rational::Gamma {
    gamma_of(&BIG_NUMERATOR, g)
}

/// The decisions: optimal actions, success over optimal policies, the canonical ends.
fn same_decisions(a: &FiniteSolution, b: &FiniteSolution) -> Result<(), TestCaseError> {
    prop_assert_eq!(&a.optimal0, &b.optimal0);
    prop_assert_eq!(&a.success_min, &b.success_min);
    prop_assert_eq!(&a.success_max, &b.success_max);
    prop_assert_eq!(&a.canonical_end, &b.canonical_end);
    Ok(())
}

/// Everything but the work counter.
fn same_answer(a: &FiniteSolution, b: &FiniteSolution) -> Result<(), TestCaseError> {
    prop_assert_eq!(&a.values, &b.values);
    same_decisions(a, b)
}

proptest! {
    #![proptest_config(common::prop_config_with(256))]

    #[test]
    fn equals_brute_force(m in arb_mdp(4, 3), horizon in 0usize..6, g in 1i64..10, abs in -2i64..=2) {
        let gamma = rewardbias::rational::Gamma::new(q(g, 10)).unwrap();
        let absorbing = q(abs, 3);
        let sol = solve_finite(&m, &gamma, &absorbing, horizon as u32).unwrap();
        check_brute_force(&m, &gamma, &absorbing, horizon, &sol)?;
        let general = solve_finite_by_values(&m, &gamma, &absorbing, horizon as u32).unwrap();
        check_brute_force(&m, &gamma, &absorbing, horizon, &general)?;
    }

    #[test]
    fn sequence_path_equals_brute_force(
        m in arb_small_reward_mdp(4, 3),
        horizon in 0usize..7,
        g in 0usize..BIG_NUMERATOR.len(),
        abs in -1i64..=1,
    ) {
        let gamma = big_numerator_gamma(g);
        let sol = solve_finite(&m, &gamma, &q(abs, 1), horizon as u32).unwrap();
        check_brute_force(&m, &gamma, &q(abs, 1), horizon, &sol)?;
    }

    /// Long horizons, where the decisions repeat from step to step and the sequences get
    /// long: the sequence path against the general one.
    #[test]
    fn sequence_path_equals_general_path(
        m in arb_small_reward_mdp(8, 4),
        horizon in 0u32..120,
        g in 0usize..BIG_NUMERATOR.len(),
        abs in -1i64..=1,
    ) {
        let gamma = big_numerator_gamma(g);
        let fast = solve_finite(&m, &gamma, &q(abs, 1), horizon).unwrap();
        let general = solve_finite_by_values(&m, &gamma, &q(abs, 1), horizon).unwrap();
        same_answer(&fast, &general)?;
    }
}

/// The two-action world of the gap tests: states `0..=len`, where `step(s, a)` goes and which
/// of `reward_values` it pays; action 1 is the expert's everywhere.
fn dash_or_corridor(
    len: usize,
    reward_values: Vec<BigRational>,
    step: impl Fn(usize, usize) -> (Next, u16),
) -> DetMdp {
    let n = len + 1;
    let (next, reward) = (0..n)
        .flat_map(|s| (0..2).map(move |a| (s, a)))
        .map(|(s, a)| step(s, a))
        .unzip();
    DetMdp {
        n_states: n,
        n_actions: 2,
        next,
        reward,
        reward_values,
        expert: vec![1; n],
    }
}

/// The sequence path at a gap far below `f64`: at gamma 2/3 with rewards in {0, 1}, state 0
/// can end in success now (reward 1, value 1) or walk a corridor whose rewards are the greedy
/// expansion of 1 in powers of 2/3 after a first 0, then fail: a value below 1 by less than
/// `(2/3)^L`. The floats cannot separate them, so the exact comparison decides.
#[test]
fn sequence_path_decides_a_gap_far_below_f64() {
    use num_traits::ToPrimitive;
    let len = 120usize;
    let g = q(2, 3);
    let mut left = q(1, 1);
    let mut pow = q(1, 1);
    let mut corridor = vec![0u16]; // reward index at corridor step i (0: reward 0, 1: reward 1)
    let mut survive = BigRational::zero();
    for _ in 1..len {
        pow = &pow * &g;
        if pow <= left {
            left -= &pow;
            survive += &pow;
            corridor.push(1);
        } else {
            corridor.push(0);
        }
    }
    let dash = q(1, 1);
    assert!(survive < dash);
    assert!(
        (&dash - &survive).to_f64().unwrap() < 1e-20,
        "a gap far below f64"
    );
    assert_eq!(
        survive.to_f64(),
        dash.to_f64(),
        "the values round to the same double"
    );
    // State 0: action 0 -> success (reward 1), action 1 -> state 1 (corridor step 0).
    // State i in 1..=len: both actions take corridor step i - 1, to state i + 1 or failure.
    let m = dash_or_corridor(len, vec![q(0, 1), q(1, 1)], |s, a| {
        if s == 0 && a == 0 {
            (Next::Terminal(TerminalKind::Success), 1)
        } else if s == 0 {
            (Next::State(1), corridor[0])
        } else if s == len {
            (Next::Terminal(TerminalKind::Failure), 0)
        } else {
            (Next::State(s as u32 + 1), corridor[s])
        }
    });
    let gamma = rewardbias::rational::Gamma::new(g).unwrap();
    let sol = solve_finite(&m, &gamma, &BigRational::zero(), 200).unwrap();
    assert_eq!(sol.values[0], dash);
    assert_eq!(sol.optimal0[0], 0b01);
    assert!(sol.success_min[0] && sol.success_max[0]);
    assert_eq!(sol.canonical_end[0], Some(TerminalKind::Success));
    assert_eq!(sol.values[1], &survive / q(2, 3));
    let general = solve_finite_by_values(&m, &gamma, &BigRational::zero(), 200).unwrap();
    assert_eq!(sol.values, general.values);
    assert_eq!(sol.optimal0, general.optimal0);
}

/// The five tasks' real MDPs at their episode length, every oracle row: the sequence path
/// (which `solve_finite` takes there) against the general path, component by component.
#[test]
fn real_tasks_both_paths_agree() {
    use rewardbias::envs::{EnvKind, EnvSpec, Variant};
    use rewardbias::verify::{prepare, ExpertMode};
    let gamma = rewardbias::rational::Gamma::parse("0.99").unwrap();
    for env in [EnvKind::ALL[0], EnvKind::ALL[2]] {
        let spec = EnvSpec::new(env, Variant::Paper);
        let prep = prepare(spec, ExpertMode::First);
        for (row, pair, absorbing) in common::oracle_rows() {
            for d in &prep.dets {
                let d = common::with_pair(d, &pair);
                let a = solve_finite(&d, &gamma, &absorbing, spec.max_steps()).unwrap();
                let b = solve_finite_by_values(&d, &gamma, &absorbing, spec.max_steps()).unwrap();
                assert_eq!(a.values, b.values, "{} {}", env.gym_id(), row.name());
                assert_eq!(a.optimal0, b.optimal0, "{} {}", env.gym_id(), row.name());
                assert_eq!(a.success_min, b.success_min);
                assert_eq!(a.success_max, b.success_max);
                assert_eq!(a.canonical_end, b.canonical_end);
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
    let m = dash_or_corridor(len, vec![&two - tiny(71), q(1, 1)], |s, a| {
        if s == 0 && a == 0 {
            (Next::Terminal(TerminalKind::Success), 0)
        } else if s == len {
            (Next::Terminal(TerminalKind::Failure), 1)
        } else {
            (Next::State(s as u32 + 1), 1)
        }
    });
    let gamma = rewardbias::rational::Gamma::new(q(1, 2)).unwrap();
    let sol = solve_finite(&m, &gamma, &BigRational::zero(), 100).unwrap();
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
    // The rewards' gap is not below p = 1, so solve_finite took the filtered path: the floats
    // call the two actions tied and the exact walk decides.
    let general = solve_finite_by_values(&m, &gamma, &BigRational::zero(), 100).unwrap();
    assert_eq!(sol.values, general.values);
    assert_eq!(sol.optimal0, general.optimal0);
    let filtered = solve_finite_by_floats(&m, &gamma, &BigRational::zero(), 100).unwrap();
    assert_eq!(filtered.values, general.values);
}

/// A reward near a tie: a small dyadic base (ties between different sequences are common at
/// dyadic discounts) plus, in some draws, a perturbation far below `f64` resolution of the
/// values (a near-tie) or just above it.
fn arb_near_tie_reward() -> impl Strategy<Value = BigRational> {
    (-4i64..=4, 0usize..5).prop_map(|(base, eps)| {
        use num_bigint::BigInt;
        let tiny = |k: usize| BigRational::new(BigInt::one(), BigInt::one() << k);
        let r = q(base, 4);
        match eps {
            0 | 1 => r,
            2 => r + tiny(70),
            3 => r - tiny(60),
            _ => r + tiny(45),
        }
    })
}

/// `arb_mdp` with its reward values redrawn by `values`.
fn arb_mdp_with(
    max_s: usize,
    max_a: usize,
    values: impl Strategy<Value = BigRational>,
) -> impl Strategy<Value = DetMdp> {
    (arb_mdp(max_s, max_a), proptest::collection::vec(values, 7)).prop_map(|(mut m, r)| {
        m.reward_values = r;
        m
    })
}

/// A learned discriminator's rewards: doubles of any magnitude in a range, each the dyadic
/// rational it is.
fn arb_double_reward() -> impl Strategy<Value = BigRational> {
    (-3.0f64..3.0).prop_map(|x| rewardbias::rational::exact_double(x).unwrap())
}

/// Discounts for the filtered-path tests: dyadic ones (many exact ties between different
/// sequences), and the tasks'.
const FILTER_GAMMAS: [(i64, i64); 5] = [(1, 2), (3, 4), (99, 100), (2, 3), (1, 4)];

fn filter_gamma(g: usize) -> rewardbias::rational::Gamma {
    gamma_of(&FILTER_GAMMAS, g)
}

/// Everything but the values (for a solve that skipped them).
fn same_but_values(a: &FiniteSolution, b: &FiniteSolution) -> Result<(), TestCaseError> {
    prop_assert!(a.values.is_empty());
    same_decisions(a, b)
}

proptest! {
    #![proptest_config(common::prop_config_with(256))]

    /// The filtered path (floats with a certified bound, exact walks for near-ties) against
    /// brute force, on rewards built to tie and nearly tie.
    #[test]
    fn filtered_path_equals_brute_force(
        m in arb_mdp_with(4, 3, arb_near_tie_reward()),
        horizon in 0usize..6,
        g in 0usize..FILTER_GAMMAS.len(),
        abs in arb_near_tie_reward(),
    ) {
        let gamma = filter_gamma(g);
        let sol = solve_finite_by_floats(&m, &gamma, &abs, horizon as u32).unwrap();
        check_brute_force(&m, &gamma, &abs, horizon, &sol)?;
    }

    /// The filtered path against the general one over long horizons, on near-tie rewards and
    /// on learned-like doubles; and `solve_finite_with` without values against both.
    #[test]
    fn filtered_path_equals_general_path(
        m in arb_mdp_with(8, 4, arb_near_tie_reward()),
        learned in arb_mdp_with(8, 7, arb_double_reward()),
        horizon in 0u32..80,
        g in 0usize..FILTER_GAMMAS.len(),
        abs in arb_near_tie_reward(),
        abs_learned in arb_double_reward(),
    ) {
        let gamma = filter_gamma(g);
        for (m, abs) in [(&m, &abs), (&learned, &abs_learned)] {
            let filtered = solve_finite_by_floats(m, &gamma, abs, horizon).unwrap();
            let general = solve_finite_by_values(m, &gamma, abs, horizon).unwrap();
            same_answer(&filtered, &general)?;
            let skip = solve_finite_with(m, &gamma, abs, horizon, Values::Skip).unwrap();
            same_but_values(&skip, &general)?;
            let dispatched = solve_finite(m, &gamma, abs, horizon).unwrap();
            same_answer(&dispatched, &general)?;
        }
    }
}

/// Exact ties between different sequences everywhere (rewards {0, 1, 2} at gamma 1/2, where
/// `1 + 0 = 0 + 2 gamma`): the filtered path walks every tie and agrees with the general path;
/// the dispatcher, whose walk budget this exhausts on the larger case, agrees too.
#[test]
fn filtered_path_on_ties_everywhere() {
    let gamma = rewardbias::rational::Gamma::new(q(1, 2)).unwrap();
    // A ring of states; action 0 pays 1 and moves one step, action 1 pays 0 and moves two,
    // action 2 pays 2 and ends in success, action 3 stays and pays 1.
    for n in [5usize, 40] {
        let mut next = Vec::new();
        let mut reward = Vec::new();
        for s in 0..n {
            next.push(Next::State(((s + 1) % n) as u32));
            reward.push(1);
            next.push(Next::State(((s + 2) % n) as u32));
            reward.push(0);
            next.push(if s % 3 == 0 {
                Next::Terminal(TerminalKind::Success)
            } else {
                Next::Terminal(TerminalKind::Failure)
            });
            reward.push(2);
            next.push(Next::State(s as u32));
            reward.push(1);
        }
        let m = DetMdp {
            n_states: n,
            n_actions: 4,
            next,
            reward,
            reward_values: vec![q(0, 1), q(1, 1), q(2, 1)],
            expert: vec![1; n],
        };
        for horizon in [0u32, 1, 2, 7, 30] {
            let general =
                solve_finite_by_values(&m, &gamma, &BigRational::zero(), horizon).unwrap();
            let filtered =
                solve_finite_by_floats(&m, &gamma, &BigRational::zero(), horizon).unwrap();
            assert_eq!(filtered.values, general.values, "n {n} horizon {horizon}");
            assert_eq!(filtered.optimal0, general.optimal0);
            assert_eq!(filtered.success_min, general.success_min);
            assert_eq!(filtered.success_max, general.success_max);
            assert_eq!(filtered.canonical_end, general.canonical_end);
            let dispatched = solve_finite(&m, &gamma, &BigRational::zero(), horizon).unwrap();
            assert_eq!(dispatched.values, general.values);
            assert_eq!(dispatched.success_min, general.success_min);
            assert_eq!(dispatched.canonical_end, general.canonical_end);
        }
    }
}

/// The real MDPs of two tasks under a learned-like discriminator (every pair its own double
/// reward, drawn; one case with an absorbing reward): the filtered path, which `solve_finite`
/// takes there, against the general path, component by component.
#[test]
fn real_tasks_learned_rewards_filtered_equals_general() {
    use rewardbias::envs::{EnvKind, EnvSpec, Variant};
    use rewardbias::rational::exact_double;
    use rewardbias::verify::{prepare, ExpertMode};
    let gamma = rewardbias::rational::Gamma::parse("0.99").unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut draw = move || {
        // splitmix64, to [-2, 2)
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
    };
    for env in [EnvKind::ALL[0], EnvKind::ALL[2]] {
        let spec = EnvSpec::new(env, Variant::Paper);
        let prep = prepare(spec, ExpertMode::First);
        for (i, d) in prep.dets.iter().enumerate() {
            let mut d = d.clone();
            let pairs = d.n_states * d.n_actions;
            d.reward = (0..pairs as u16).collect();
            d.reward_values = (0..pairs).map(|_| exact_double(draw()).unwrap()).collect();
            let absorbing = if i % 2 == 0 {
                BigRational::zero()
            } else {
                exact_double(draw()).unwrap()
            };
            let a = solve_finite(&d, &gamma, &absorbing, spec.max_steps()).unwrap();
            let b = solve_finite_by_values(&d, &gamma, &absorbing, spec.max_steps()).unwrap();
            assert_eq!(a.values, b.values, "{} component {i}", env.gym_id());
            assert_eq!(a.optimal0, b.optimal0, "{} component {i}", env.gym_id());
            assert_eq!(a.success_min, b.success_min);
            assert_eq!(a.success_max, b.success_max);
            assert_eq!(a.canonical_end, b.canonical_end);
        }
    }
}

/// A base MDP's transitions and, per lane, its own draws of the seven reward values (near-tie
/// rationals or learned-like doubles) on a shared id space, as `solve_finite_lanes` takes
/// them.
fn arb_lanes() -> impl Strategy<Value = (DetMdp, Vec<Vec<BigRational>>)> {
    let values = prop_oneof![arb_near_tie_reward(), arb_double_reward()];
    (
        arb_mdp(8, 7),
        proptest::collection::vec(proptest::collection::vec(values, 7), 1..7),
    )
}

proptest! {
    #![proptest_config(common::prop_config_with(256))]

    /// The filtered path side by side over problems that share their transitions: every lane
    /// it answers is that problem's exact answer, alone.
    #[test]
    fn lanes_equal_the_one_problem_path(
        (m, lane_values) in arb_lanes(),
        horizon in 0u32..60,
        g in 0usize..FILTER_GAMMAS.len(),
        abs in arb_near_tie_reward(),
    ) {
        use rewardbias::solve::finite_exact::{solve_finite_lanes, Lanes};
        let gamma = filter_gamma(g);
        let all: Vec<BigRational> = lane_values.iter().flatten().cloned().collect();
        let floats: Vec<f64> = all.iter().map(rewardbias::rational::to_f64).collect();
        let ids: Vec<Vec<u32>> = (0..lane_values.len())
            .map(|l| m.reward.iter().map(|&r| (l * 7) as u32 + u32::from(r)).collect())
            .collect();
        let lane_mdp = |l: usize| DetMdp {
            reward_values: lane_values[l].clone(),
            ..m.clone()
        };
        let lanes = Lanes {
            reward: ids.iter().map(|v| v.as_slice()).collect(),
            floats: &floats,
            exact: &lane_mdp,
        };
        let solved = solve_finite_lanes(&m, &lanes, &gamma, &abs, horizon).unwrap();
        prop_assert_eq!(solved.len(), lane_values.len());
        for (l, sol) in solved.iter().enumerate() {
            let general = solve_finite_by_values(&lane_mdp(l), &gamma, &abs, horizon).unwrap();
            if let Some(sol) = sol {
                same_but_values(sol, &general)?;
            }
        }
    }
}
