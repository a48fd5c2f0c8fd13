//! Exact finite-horizon backward induction on the five tasks' real MDPs, next to the `f64`
//! version, at `gamma` (default 0.99) over each task's episode length.
//!
//! `cargo bench --bench finite_bench -- [gamma]`
use std::time::Instant;

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::rational::{to_f64, Gamma};
use rewardbias::solve::finite_exact::solve_finite;
use rewardbias::verify::{finite, prepare, ExpertMode};

mod setup;

fn main() {
    let gamma = setup::positional(1)
        .and_then(|a| Gamma::parse(&a).ok())
        .unwrap_or_else(|| Gamma::parse("0.99").expect("literal"));
    let mut total = 0.0;
    let only = setup::positional(2);
    for env in EnvKind::ALL {
        if !setup::selected(env, only.as_ref()) {
            continue;
        }
        let spec = EnvSpec::new(env, Variant::Paper);
        let prep = prepare(spec, ExpertMode::First);
        let horizon = spec.max_steps();
        for (row, pair, absorbing) in setup::oracle_rows() {
            let t = Instant::now();
            let parts: Vec<_> = prep
                .dets
                .par_iter()
                .zip(prep.mdp.components.par_iter())
                .map(|(d, c)| {
                    let d = setup::with_pair(d, &pair);
                    let sol = solve_finite(&d, &gamma, &absorbing, horizon).expect("valid");
                    let (mut lo, mut hi) = (BigRational::zero(), BigRational::zero());
                    for (s, p) in &c.initial {
                        if sol.success_min[*s as usize] {
                            lo += p;
                        }
                        if sol.success_max[*s as usize] {
                            hi += p;
                        }
                    }
                    (lo, hi, sol.keys)
                })
                .collect();
            let dt = t.elapsed().as_secs_f64();
            total += dt;
            let (mut lo, mut hi, mut keys) = (BigRational::zero(), BigRational::zero(), 0);
            for (a, b, k) in parts {
                lo += a;
                hi += b;
                keys += k;
            }
            let t = Instant::now();
            let fl = finite::evaluate(&prep, &pair, &absorbing, &gamma, horizon);
            let df = t.elapsed().as_secs_f64();
            let differ = fl.success_min != lo || fl.success_max != hi;
            println!(
                "{:30} {:15} T={horizon:3} exact {:7.1} ms (keys {keys:8}) success [{:.4}, {:.4}]   f64 {:6.1} ms [{:.4}, {:.4}]{}",
                env.gym_id(),
                row.name(),
                dt * 1e3,
                to_f64(&lo),
                to_f64(&hi),
                df * 1e3,
                to_f64(&fl.success_min),
                to_f64(&fl.success_max),
                if differ { "  DIFFERS" } else { "" }
            );
        }
    }
    println!("exact finite total {total:.2} s");
}
