//! The parametric analysis in gamma against the fixed-gamma certified solver.
use crate::common;

use std::cmp::Ordering;

use common::{arb_mdp, corridor, q, with_oracle, Detour};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use proptest::prelude::*;
use rewardbias::rational::Gamma;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::parametric::{analyse_gamma, ParamAnalysis};
use rewardbias::solve::poly::Poly;
use rewardbias::solve::step_fn::{success_step, StepFn};
use rewardbias::solve::{solve, DetMdp, Method, TerminalValues};

fn optimal_at(m: &DetMdp, g: &BigRational, absorbing: &BigRational) -> Vec<u8> {
    let t = if absorbing.is_zero() {
        TerminalValues::zero()
    } else {
        TerminalValues::absorbing(g, absorbing)
    };
    let g = Gamma::new(g.clone()).unwrap();
    solve(m, &g, &t, Method::ExactPolicyCertificate)
        .unwrap()
        .optimal
}

fn pow2(k: usize) -> BigRational {
    BigRational::new(BigInt::one(), BigInt::one() << k)
}

/// Grid points and points just around every breakpoint.
fn probe_points(an: &ParamAnalysis) -> Vec<BigRational> {
    let mut pts: Vec<BigRational> = (1..64).map(|k| q(k, 64)).collect();
    for b in &an.breakpoints {
        let mut r = b.root.clone();
        r.refine_bits(50);
        let tiny = pow2(52);
        let (lo, hi) = (r.lo() - &tiny, r.hi() + &tiny);
        if lo > BigRational::zero() {
            pts.push(lo);
        }
        if hi < BigRational::one() {
            pts.push(hi);
        }
        if let Some(x) = r.as_rational() {
            pts.push(x.clone());
        }
    }
    pts
}

fn check_against_solver(m: &DetMdp, absorbing: &BigRational) -> Result<(), TestCaseError> {
    let an = analyse_gamma(m, absorbing).unwrap();
    prop_assert_eq!(an.pieces.len(), an.breakpoints.len() + 1);
    for x in probe_points(&an) {
        let want = optimal_at(m, &x, absorbing);
        prop_assert_eq!(an.optimal_at(&x).to_vec(), want, "gamma = {}", x);
    }
    for (i, b) in an.breakpoints.iter().enumerate() {
        // A true root: a sign change of its square-free polynomial, or an exact rational zero.
        let p = b.root.poly();
        match b.root.as_rational() {
            Some(x) => prop_assert_eq!(p.sign_at(x), Ordering::Equal),
            None => prop_assert_ne!(p.sign_at(b.root.lo()), p.sign_at(b.root.hi())),
        }
        // The optimal set really changes there.
        let (before, after) = (&an.pieces[i], &an.pieces[i + 1]);
        prop_assert!(
            before != &b.optimal || after != &b.optimal,
            "no change at {:?}",
            b.root
        );
        if i > 0 {
            prop_assert_eq!(
                an.breakpoints[i - 1].root.clone().cmp(&mut b.root.clone()),
                Ordering::Less
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(common::prop_config_with(256))]

    #[test]
    fn breakpoints_match_fixed_gamma_solver(m in arb_mdp(6, 3)) {
        check_against_solver(&m, &BigRational::zero())?;
    }

    #[test]
    fn breakpoints_match_with_absorbing_terminal(m in arb_mdp(5, 3), a in -3i64..=3) {
        check_against_solver(&m, &q(a, 2))?;
    }

    #[test]
    fn blackwell_agrees_with_gamma_near_one(m in arb_mdp(6, 3)) {
        let an = analyse_gamma(&m, &BigRational::zero()).unwrap();
        let g = BigRational::one() - BigRational::new(BigInt::one(), BigInt::from(10).pow(12));
        if let Some(last) = an.breakpoints.last() {
            prop_assume!(last.root.cmp_rational(&g) == Ordering::Less);
        }
        prop_assert_eq!(an.blackwell(), &optimal_at(&m, &g, &BigRational::zero())[..]);
    }
}

/// The paper's loop family: expert path of length p, the non-expert action steps back. Under
/// the positive reward the only change of success is at the root of g^2 + g - 1, for every p.
#[test]
fn golden_ratio_on_the_paper_loop_family() {
    let golden = Poly::from_i64(&[-1, 1, 1]);
    for p in 2..=12 {
        let m = with_oracle(&corridor(p, Detour::Back), RewardFn::Positive);
        let an = analyse_gamma(&m, &BigRational::zero()).unwrap();
        let f = success_step(&m, &an, &[(0, BigRational::one())]);
        assert_eq!(f.points.len(), 1, "p = {p}: {f:?}");
        let mut r = f.points[0].clone();
        assert!(r.is_root_of(&golden), "p = {p}");
        assert_eq!(r.decimal(12), "0.618033988750");
        assert_eq!(f.between[0].min, BigRational::one());
        assert_eq!(f.between[1].max, BigRational::zero());
        // At the threshold itself both the expert and the loop are optimal.
        assert_eq!(
            (f.at[0].min.clone(), f.at[0].max.clone()),
            (BigRational::zero(), BigRational::one())
        );
        // The summed profile of two copies has the same single threshold.
        let s = StepFn::sum(&[f.clone(), f.clone()]);
        assert_eq!(s.points.len(), 1);
        assert_eq!(s.between[0].min, q(2, 1));
    }
}

/// On real tasks, the exact success step function is what the certified fixed-gamma solver
/// finds on a grid of gammas and at both ends of every threshold's isolating interval (the
/// grid-and-bisection scan that used to answer, reduced to this cross-check).
#[test]
fn real_tasks_agree_with_the_fixed_gamma_solver() {
    use rewardbias::envs::{EnvKind, EnvSpec, Variant};
    use rewardbias::solve::Guarantee;
    use rewardbias::verify::{evaluate_infinite, gamma_picture, prepare, ExpertMode};
    for env in [EnvKind::GoToDoor, EnvKind::RedBlueDoors] {
        let prep = prepare(EnvSpec::new(env, Variant::Paper), ExpertMode::First);
        for row in [RewardFn::Positive, RewardFn::Neutral] {
            let pair = row.oracle(&BigRational::one()).unwrap();
            let pic = gamma_picture(&prep, &pair, &BigRational::zero()).unwrap();
            let mut pts: Vec<BigRational> = (1..50).map(|k| q(k, 50)).collect();
            for p in &pic.step.points {
                assert!(p.lo() < p.hi());
                pts.push(p.lo().clone());
                pts.push(p.hi().clone());
            }
            for x in pts {
                let want = evaluate_infinite(
                    &prep,
                    &pair,
                    &BigRational::zero(),
                    &Gamma::new(x.clone()).unwrap(),
                    Guarantee::Exact,
                    false,
                )
                .unwrap();
                let got = pic.step.value_at(&x);
                assert_eq!(
                    (&got.min, &got.max),
                    (&want.success_min, &want.success_max),
                    "{env:?} {row:?} gamma = {x}"
                );
            }
        }
    }
}
