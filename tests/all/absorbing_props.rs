//! DAC's absorbing-reward window: the exact parametric analysis against the certified solver
//! and against verify's scan.
use crate::common;

use common::{arb_mdp, prop_config, q};
use num_rational::BigRational;
use num_traits::One;
use proptest::prelude::*;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::rational::{parse as parse_rational, Gamma};
use rewardbias::rewards::RewardFn;
use rewardbias::solve::absorbing_window::{analyse_absorbing, full_success_windows};
use rewardbias::solve::step_fn::{success_step, StepFn};
use rewardbias::solve::{solve, Method, TerminalValues};
use rewardbias::verify::{dac_scan, prepare, ExpertMode, Options};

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

/// The exact windows contain the scan's certified success runs, and each finite end lies
/// within the scan's 1e-6 bracket outside them (or beyond the scanned range).
#[test]
fn windows_agree_with_the_scan() {
    let gamma = Gamma::parse("0.99").unwrap();
    for env in [EnvKind::Empty, EnvKind::DistShift1, EnvKind::RedBlueDoors] {
        let prep = prepare(EnvSpec::new(env, Variant::Paper), ExpertMode::First);
        let pair = RewardFn::Dac.oracle(&BigRational::one()).unwrap();
        let steps: Vec<_> = prep
            .dets
            .iter()
            .zip(&prep.mdp.components)
            .map(|(d, c)| {
                let d = common::with_pair(d, &pair);
                let an = analyse_absorbing(&d, &gamma).unwrap();
                success_step(&d, &an, &c.initial)
            })
            .collect();
        let windows = full_success_windows(&StepFn::sum(&steps), &BigRational::one());
        let mut opts = Options::new(gamma.clone());
        opts.envs = vec![env];
        let (scan, _) = dac_scan(&prep, &opts).unwrap();
        let tol = q(1, 1_000_000);
        let (range_lo, range_hi) = (q(-2, 1), q(2, 1));
        for run in &scan.success_intervals {
            let from = parse_rational(&run.from_exact).unwrap();
            let to = parse_rational(&run.to_exact).unwrap();
            let w = windows
                .iter()
                .find(|w| w.contains(&from))
                .unwrap_or_else(|| panic!("{env:?}: no window holds {from}: {windows:?}"));
            assert!(w.contains(&to), "{env:?}: {w:?} vs [{from}, {to}]");
            match &w.lo {
                Some(lo) => assert!(from == range_lo || (&from - lo) <= tol, "{env:?}: {w:?}"),
                None => assert_eq!(from, range_lo),
            }
            match &w.hi {
                Some(hi) => assert!(to == range_hi || (hi - &to) <= tol, "{env:?}: {w:?}"),
                None => assert_eq!(to, range_hi),
            }
        }
        // Conversely, every window meeting the scanned range holds one of the scan's runs.
        for w in &windows {
            if w.contains(&q(0, 1))
                || w.lo
                    .as_ref()
                    .is_some_and(|l| l > &range_lo && l < &range_hi)
            {
                assert!(
                    scan.success_intervals
                        .iter()
                        .any(|r| w.contains(&parse_rational(&r.from_exact).unwrap())),
                    "{env:?}: {w:?}"
                );
            }
        }
        eprintln!("{env:?}: {windows:?}");
    }
}
