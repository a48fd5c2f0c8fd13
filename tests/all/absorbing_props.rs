//! DAC's absorbing-reward window: the exact parametric analysis against the certified solver
//! and against verify's scan.
use crate::common;

use common::{arb_mdp, prop_config, q};
use num_rational::BigRational;
use num_traits::One;
use proptest::prelude::*;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::rational::Gamma;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::absorbing_window::analyse_absorbing;
use rewardbias::solve::Guarantee;
use rewardbias::solve::{solve, Method, TerminalValues};
use rewardbias::verify::{dac_windows, evaluate_infinite, prepare, ExpertMode};

proptest! {
    #![proptest_config(prop_config())]

    #[test]
    fn breakpoints_match_fixed_reward_solver(m in arb_mdp(6, 3), g in 1i64..20) {
        let gamma = Gamma::new(q(g, 20)).unwrap();
        let an = analyse_absorbing(&m, &gamma).unwrap();
        let mut pts: Vec<BigRational> = (-40..=40).map(|k| q(k, 8)).collect();
        for b in &an.breakpoints {
            let x = b.root.as_rational().unwrap().clone();
            pts.push(&x + q(1, 1 << 30));
            pts.push(&x - q(1, 1 << 30));
            pts.push(x);
        }
        for x in pts {
            let want = solve(&m, &gamma, &TerminalValues::absorbing(&gamma, &x), Method::ExactPolicyCertificate)
                .unwrap()
                .optimal;
            prop_assert_eq!(an.optimal_at(&x), &want[..], "r_abs = {}", x);
        }
        for (i, b) in an.breakpoints.iter().enumerate() {
            prop_assert!(an.pieces[i] != b.optimal || an.pieces[i + 1] != b.optimal);
        }
    }
}

/// Verify's exact windows on real tasks, checked against the certified fixed-reward solver:
/// every start succeeds inside each window (at its middle and its closed ends), and not just
/// outside each finite end.
#[test]
fn windows_agree_with_the_certified_solver() {
    let gamma = Gamma::parse("0.99").unwrap();
    let tiny = q(1, 1 << 30);
    for env in [EnvKind::Empty, EnvKind::DistShift1, EnvKind::RedBlueDoors] {
        let prep = prepare(EnvSpec::new(env, Variant::Paper), ExpertMode::First);
        let pair = RewardFn::Dac.oracle(&BigRational::one()).unwrap();
        let scan = dac_windows(&prep, &pair, &gamma).unwrap();
        let full = |r: &BigRational| {
            evaluate_infinite(&prep, &pair, r, &gamma, Guarantee::Exact, false)
                .unwrap()
                .success_min
                .is_one()
        };
        assert!(!scan.windows.is_empty(), "{env:?}: DAC succeeds somewhere");
        for w in &scan.windows {
            let mid = match (&w.lo, &w.hi) {
                (Some(a), Some(b)) => (a + b) / q(2, 1),
                (Some(a), None) => a + q(1, 1),
                (None, Some(b)) => b - q(1, 1),
                (None, None) => q(0, 1),
            };
            assert!(full(&mid), "{env:?}: {w:?} at {mid}");
            if let Some(a) = &w.lo {
                assert_eq!(full(a), w.lo_closed, "{env:?}: {w:?} at its lower end");
                assert!(!full(&(a - &tiny)), "{env:?}: {w:?} below its lower end");
            }
            if let Some(b) = &w.hi {
                assert_eq!(full(b), w.hi_closed, "{env:?}: {w:?} at its upper end");
                assert!(!full(&(b + &tiny)), "{env:?}: {w:?} above its upper end");
            }
        }
    }
}
