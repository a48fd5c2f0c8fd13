//! The sweepers that share values and advantages across components (verify's pictures in
//! gamma and DAC scans) give each component exactly the analysis it gets alone, in any
//! order, with small rewards (the machine-word path) and huge ones (the BigInt path), and
//! verify's answers do not depend on the thread count.
use crate::common;

use common::{arb_mdp, prop_config, q};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use proptest::prelude::*;
use rewardbias::envs::EnvKind;
use rewardbias::rational::Gamma;
use rewardbias::solve::absorbing_window::{analyse_absorbing, AffineSweeper};
use rewardbias::solve::parametric::{analyse_gamma, GammaSweeper, RootCache};
use rewardbias::solve::{solve, DetMdp, Method, TerminalValues};
use rewardbias::verify::{self, Options};

/// Seven reward values: small ones, or ones near 2^62 whose numerators overflow a word.
fn values(huge: bool) -> Vec<BigRational> {
    let base: [i64; 7] = [-2, -1, 0, 1, 2, 3, 5];
    base.iter()
        .map(|&v| {
            if huge {
                BigRational::from_integer((BigInt::one() << 62usize) * v + v)
            } else {
                q(v, 3)
            }
        })
        .collect()
}

fn with_values(mut m: DetMdp, v: &[BigRational]) -> DetMdp {
    m.reward_values = v.to_vec();
    m
}

proptest! {
    #![proptest_config(prop_config())]

    #[test]
    fn gamma_sweeper_gives_each_component_its_own_analysis(
        ms in proptest::collection::vec(arb_mdp(6, 3), 1..4),
        huge in any::<bool>(),
        a in -2i64..=2,
    ) {
        let (small, big) = (values(false), values(true));
        let v = if huge { &big } else { &small };
        let absorbing = q(a, 1);
        let ms: Vec<DetMdp> = ms.into_iter().map(|m| with_values(m, v)).collect();
        let alone: Vec<_> = ms.iter().map(|m| analyse_gamma(m, &absorbing).unwrap()).collect();
        let roots = RootCache::new();
        let mut sw = GammaSweeper::new(v, &absorbing, &roots);
        // Twice over, the second time in reverse, then one with other rewards and back.
        for (i, m) in ms.iter().enumerate().chain(ms.iter().enumerate().rev()) {
            prop_assert_eq!(&sw.analyse(m).unwrap(), &alone[i]);
        }
        let other = with_values(ms[0].clone(), if huge { &small } else { &big });
        prop_assert_eq!(sw.analyse(&other).unwrap(), analyse_gamma(&other, &absorbing).unwrap());
        prop_assert_eq!(&sw.analyse(&ms[0]).unwrap(), &alone[0]);
    }

    #[test]
    fn affine_sweeper_gives_each_component_its_own_analysis(
        ms in proptest::collection::vec(arb_mdp(6, 3), 1..4),
        huge in any::<bool>(),
        g in 1i64..20,
    ) {
        let v = values(huge);
        let gamma = Gamma::new(q(g, 20)).unwrap();
        let ms: Vec<DetMdp> = ms.into_iter().map(|m| with_values(m, &v)).collect();
        let alone: Vec<_> = ms.iter().map(|m| analyse_absorbing(m, &gamma).unwrap()).collect();
        let mut sw = AffineSweeper::absorbing(&gamma, &v);
        for (i, m) in ms.iter().enumerate().chain(ms.iter().enumerate().rev()) {
            prop_assert_eq!(&sw.analyse(m).unwrap(), &alone[i]);
        }
    }

    /// With rewards whose numerators overflow a word part of the way, the sweep still
    /// agrees with the certified fixed-gamma solver.
    #[test]
    fn huge_rewards_match_the_fixed_gamma_solver(m in arb_mdp(5, 3), k in 0usize..4) {
        let mut v = values(true);
        // Mix small and huge values so that some numerators fit words and some do not.
        for x in v.iter_mut().take(k) {
            *x = x.clone() / BigRational::from_integer(BigInt::one() << 60usize);
        }
        let m = with_values(m, &v);
        let an = analyse_gamma(&m, &BigRational::zero()).unwrap();
        for j in 1..16 {
            let x = q(j, 16);
            let want = solve(&m, &Gamma::new(x.clone()).unwrap(), &TerminalValues::zero(),
                Method::ExactPolicyCertificate).unwrap().optimal;
            prop_assert_eq!(an.optimal_at(&x), &want[..], "gamma = {}", x);
        }
    }
}

/// Every oracle row of two tasks (pictures in gamma, DAC scans and evaluations, run longest
/// first on the pool) gives the same report on 1, 2 and 3 threads.
#[test]
fn all_rows_do_not_depend_on_the_thread_count() {
    let run = |threads| {
        crate::common::on_threads(threads, || {
            let mut o = Options::new(Gamma::new(q(99, 100)).unwrap());
            o.envs = vec![
                EnvKind::GoToDoor,
                EnvKind::RedBlueDoors,
                EnvKind::DistShift1,
            ];
            verify::output::json(&verify::run(&o, |_| {}).unwrap())
        })
    };
    let one = run(1);
    assert!(one.contains("\"dac\""), "the DAC rows are in");
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}
