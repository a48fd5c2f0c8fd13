//! A table written from the oracle's own discriminator gives exactly `verify`'s results.

use std::path::Path;

use crate::common::{oracle_table, q};
use num_rational::BigRational;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdp::pairs::Pairs;
use rewardbias::pairsolve::per_pair;
use rewardbias::rational::{self, Gamma};
use rewardbias::rewards::table::{parse_table, table_rewards, TableGuarantee, TableKind};
use rewardbias::rewards::RewardFn;
use rewardbias::verify::{self, ExpertMode, Options};

fn check_env(env: EnvKind) {
    let spec = EnvSpec::new(env, Variant::Paper);
    let pairs = Pairs::build(spec);
    let prep = verify::prepare(spec, ExpertMode::First);
    let gamma = Gamma::new(q(99, 100)).unwrap();
    let opts = Options::new(gamma.clone());
    let path = Path::new("oracle.jsonl");
    for row in [
        RewardFn::Positive,
        RewardFn::Negative,
        RewardFn::Neutral,
        RewardFn::ConstPositive,
        RewardFn::ConstNegative,
        RewardFn::Dac,
    ] {
        let (pair, g) = verify::row_rewards(row, &opts).unwrap();
        let absorbing = verify::absorbing_reward(row, &pair, &opts);
        let want = verify::evaluate_infinite(&prep, &pair, &absorbing, &gamma, g, false).unwrap();
        let text = oracle_table(
            &pairs,
            &format!("\"{}\"", rational::format(&pair.expert)),
            &format!("\"{}\"", rational::format(&pair.other)),
        );
        let table = parse_table(path, &text, false, TableKind::Reward, pairs.n_pairs()).unwrap();
        let rewards = table_rewards(&table, row).unwrap();
        assert_eq!(rewards.guarantee, TableGuarantee::Exact);
        let dac = (row == RewardFn::Dac).then_some(&absorbing);
        let got = per_pair::evaluate(&pairs, &rewards, &gamma, dac).unwrap();
        let ctx = format!("{env} {row}");
        assert_eq!(got.success_min, want.success_min, "{ctx}");
        assert_eq!(got.success_max, want.success_max, "{ctx}");
        assert_eq!(got.mix.success, want.mix.success, "{ctx}");
        assert_eq!(got.mix.failure, want.mix.failure, "{ctx}");
        assert_eq!(got.mix.looping, want.mix.looping, "{ctx}");
        assert_eq!(got.mix.timeout, want.mix.timeout, "{ctx}");
        // The oracle is colour-blind: one solve per component, not per raw layout.
        assert_eq!(got.solves, pairs.mdp.components.len(), "{ctx}");
    }
    // An imperfect oracle written as logits: exactly `verify --eps` (whose rewards are the
    // same doubles).
    let eps_opts = Options {
        eps: Some(q(1, 100)),
        ..Options::new(gamma.clone())
    };
    let h = (-0.01f64).ln_1p() - 0.01f64.ln();
    for row in [RewardFn::Positive, RewardFn::Neutral, RewardFn::Negative] {
        let (pair, g) = verify::row_rewards(row, &eps_opts).unwrap();
        let zero = BigRational::from_integer(0.into());
        let want = verify::evaluate_infinite(&prep, &pair, &zero, &gamma, g, false).unwrap();
        let text = oracle_table(&pairs, &format!("{h}"), &format!("{}", -h));
        let table = parse_table(path, &text, false, TableKind::Logit, pairs.n_pairs()).unwrap();
        let rewards = table_rewards(&table, row).unwrap();
        assert_eq!(rewards.guarantee, TableGuarantee::ExactForDoubles);
        let got = per_pair::evaluate(&pairs, &rewards, &gamma, None).unwrap();
        let ctx = format!("{env} {row} eps");
        assert_eq!(got.success_min, want.success_min, "{ctx}");
        assert_eq!(got.success_max, want.success_max, "{ctx}");
        assert_eq!(got.mix.looping, want.mix.looping, "{ctx}");
        assert_eq!(got.mix.failure, want.mix.failure, "{ctx}");
    }
}

#[test]
fn oracle_table_matches_verify_empty() {
    check_env(EnvKind::Empty);
}
#[test]
fn oracle_table_matches_verify_doorkey() {
    check_env(EnvKind::DoorKey);
}
#[test]
fn oracle_table_matches_verify_distshift1() {
    check_env(EnvKind::DistShift1);
}
#[test]
fn oracle_table_matches_verify_gotodoor() {
    check_env(EnvKind::GoToDoor);
}
#[test]
fn oracle_table_matches_verify_redbluedoors() {
    check_env(EnvKind::RedBlueDoors);
}

/// Rewards that differ between colour-equivalent layouts are solved per layout. In paper
/// GoToDoor every component merges the same number m of equally likely layouts (checked), so
/// paying the neutral oracle in the first layout of each component and -1 everywhere else
/// must give exactly `A / m + B (m - 1) / m`, with A the all-oracle and B the all -1 answer.
#[test]
fn per_layout_rewards_are_solved_per_layout() {
    let pairs = Pairs::build(EnvSpec::new(EnvKind::GoToDoor, Variant::Paper));
    let m = pairs.mdp.components[0].merged_layouts;
    assert!(pairs.mdp.components.iter().all(|c| c.merged_layouts == m));
    let p0 = &pairs.layouts[0].initial;
    assert!(pairs
        .layouts
        .iter()
        .all(|l| l.initial.len() == p0.len() && l.initial.iter().zip(p0).all(|(a, b)| a.1 == b.1)));
    let mut first_of = vec![usize::MAX; pairs.mdp.components.len()];
    for (i, l) in pairs.layouts.iter().enumerate() {
        if first_of[l.component] == usize::MAX {
            first_of[l.component] = i;
        }
    }
    let mut paid = vec![false; pairs.n_states()];
    for &i in &first_of {
        for &g in &pairs.layouts[i].global {
            if g != u32::MAX {
                paid[g as usize] = true;
            }
        }
    }
    let table = |pay: &dyn Fn(usize) -> bool| {
        rewardbias::rewards::table::PairRewards::from_exact((0..pairs.n_pairs()).map(|id| {
            let s = (id / 7) as u32;
            if pay(s as usize) && pairs.first_expert(s) == Some(id % 7) {
                q(1, 1)
            } else {
                q(-1, 1)
            }
        }))
    };
    let gamma = Gamma::new(q(99, 100)).unwrap();
    let run = |r| per_pair::evaluate(&pairs, &r, &gamma, None).unwrap();
    let a = run(table(&|_| true));
    let b = run(table(&|_| false));
    let mixed = run(table(&|s| paid[s]));
    assert_eq!(mixed.solves, 2 * pairs.mdp.components.len());
    let w = q(1, m as i64);
    let expect = |x: &BigRational, y: &BigRational| x * &w + y * (q(1, 1) - &w);
    assert_eq!(mixed.success_min, expect(&a.success_min, &b.success_min));
    assert_eq!(mixed.success_max, expect(&a.success_max, &b.success_max));
    assert_eq!(mixed.mix.looping, expect(&a.mix.looping, &b.mix.looping));
    assert_ne!(
        a.mix, b.mix,
        "the two tables must differ for the test to mean anything"
    );
}

/// A table's thresholds in gamma (`pairsolve::per_pair_gamma`) against the certified fixed-gamma
/// solver, independently: inside every piece between two thresholds and just either side of
/// each threshold (within 2^-60), the certified success range equals the picture's. The table
/// pays the neutral oracle plus a small id-dependent term, so rewards differ between
/// colour-equivalent layouts and every layout is its own parametric problem.
#[test]
fn table_thresholds_agree_with_the_certified_solver() {
    use rewardbias::pairsolve::per_pair_gamma::success_in_gamma;
    for env in [EnvKind::Empty, EnvKind::RedBlueDoors] {
        let pairs = Pairs::build(EnvSpec::new(env, Variant::Paper));
        let rewards =
            rewardbias::rewards::table::PairRewards::from_exact((0..pairs.n_pairs()).map(|id| {
                let s = (id / 7) as u32;
                let base = if pairs.first_expert(s) == Some(id % 7) {
                    q(1, 1)
                } else {
                    q(-1, 1)
                };
                base + q((id % 5) as i64, 64)
            }));
        let step = success_in_gamma(&pairs, &rewards, None).unwrap();
        assert!(!step.points.is_empty(), "{env}: the test needs a threshold");
        let mut points = step.points.clone();
        for p in &mut points {
            p.refine_bits(60);
        }
        let check = |x: BigRational, want: &rewardbias::solve::step_fn::SuccessRange, at: &str| {
            let gamma = Gamma::new(x.clone()).unwrap();
            let got = per_pair::evaluate(&pairs, &rewards, &gamma, None).unwrap();
            assert_eq!(got.success_min, want.min, "{env} {at} gamma = {x}");
            assert_eq!(got.success_max, want.max, "{env} {at} gamma = {x}");
        };
        for i in 0..=points.len() {
            let lo = if i == 0 {
                q(0, 1)
            } else {
                points[i - 1].hi().clone()
            };
            let hi = if i == points.len() {
                q(1, 1)
            } else {
                points[i].lo().clone()
            };
            assert!(lo < hi, "{env}: thresholds {i} overlap after refinement");
            check((lo + hi) / q(2, 1), &step.between[i], "inside piece");
        }
        let tiny = BigRational::new(1.into(), num_bigint::BigInt::from(1u8) << 60);
        for (i, p) in points.iter().enumerate() {
            let (below, above) = match p.as_rational() {
                Some(r) => {
                    check(r.clone(), &step.at[i], "at a rational threshold");
                    (r - &tiny, r + &tiny)
                }
                None => (p.lo().clone(), p.hi().clone()),
            };
            check(below, &step.between[i], "just below threshold");
            check(above, &step.between[i + 1], "just above threshold");
        }
    }
}

/// The episode-horizon optimum by the task's pairs as one problem (taken where the layouts'
/// components repeat states, as DoorKey's do) is the one by layout problems, for rewards
/// with near-ties everywhere (a learned-looking table), few values with exact ties, and DAC's
/// absorbing value.
#[test]
fn finite_optimum_by_the_pairs_equals_by_the_layouts() {
    let pairs = Pairs::build(EnvSpec::new(EnvKind::DoorKey, Variant::Paper));
    let by_layout: usize = pairs.layouts.iter().map(|l| l.global.len()).sum();
    assert!(
        by_layout >= 2 * pairs.n_states(),
        "DoorKey must take the one-problem path"
    );
    let gamma = Gamma::new(q(99, 100)).unwrap();
    // A fixed pseudo-random stream (an LCG), so the test is the same on every run.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        x = x
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (x >> 33) as i64
    };
    // Expert pairs mostly pay more than the others, so that the optimum succeeds from some
    // starts and not from others.
    let expert = |id: usize| pairs.first_expert((id / 7) as u32) == Some(id % 7);
    let learned: Vec<BigRational> = (0..pairs.n_pairs())
        .map(|id| {
            let r = next() % (1 << 20);
            q(
                if expert(id) {
                    r
                } else {
                    r / 8 - (1 << 20) + (1 << 18)
                },
                1 << 20,
            )
        })
        .collect();
    let few: Vec<BigRational> = (0..pairs.n_pairs())
        .map(|id| {
            if expert(id) {
                q(1, 4)
            } else {
                q(next() % 2 - 1, 4)
            }
        })
        .collect();
    for (name, values, abs) in [
        ("learned", &learned, None),
        ("few", &few, None),
        ("few, absorbing", &few, Some(q(1, 8))),
    ] {
        let rewards = rewardbias::rewards::table::PairRewards::from_exact(values.iter().cloned());
        let h = pairs.spec().max_steps();
        let all = per_pair::evaluate_finite(&pairs, &rewards, &gamma, abs.as_ref(), h).unwrap();
        let lay =
            per_pair::evaluate_finite_by_layout(&pairs, &rewards, &gamma, abs.as_ref(), h).unwrap();
        // Neither all nor nothing: the test compares something.
        let (zero, one_q) = (q(0, 1), q(1, 1));
        assert!(lay.success_max > zero && lay.success_min < one_q, "{name}");
        assert_eq!(all.solves, 1, "{name}");
        assert!(lay.solves > 1, "{name}");
        assert_eq!(
            (&all.success_min, &all.success_max, &all.mix),
            (&lay.success_min, &lay.success_max, &lay.mix),
            "{name}"
        );
    }
}
