//! Exact finite-horizon backward induction ([`solve_finite`]) on the five tasks' real MDPs at
//! `gamma` (default 0.99) over each task's episode length, for every oracle reward row:
//! wall time per row (components in parallel), keys evaluated, success range.
//!
//! `cargo bench --bench finite_bench -- [gamma] [env-name-substring] [--check]`
//!
//! `--check` also runs the general path ([`solve_finite_by_values`], much slower) and
//! reports any row where the two disagree. The load average is printed before and after,
//! since the machine is shared and wall times depend on it.
#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::rational::{to_f64, Gamma};
use rewardbias::solve::finite_exact::{solve_finite, solve_finite_by_values, FiniteSolution};
use rewardbias::verify::{prepare, ExpertMode};

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let check = args.iter().any(|a| a == "--check");
    let mut plain = args.iter().filter(|a| !a.starts_with('-'));
    let gamma = plain
        .next()
        .map_or_else(|| Gamma::parse("0.99"), |a| Gamma::parse(a))
        .expect("a gamma in (0, 1)");
    let only = plain.next();
    println!("load average before: {}", load());
    let mut total = 0.0;
    let mut disagree = 0;
    for env in EnvKind::ALL {
        if only.is_some_and(|o| !env.gym_id().contains(o.as_str())) {
            continue;
        }
        let spec = EnvSpec::new(env, Variant::Paper);
        let prep = prepare(spec, ExpertMode::First);
        let horizon = spec.max_steps();
        for (row, pair, absorbing) in common::oracle_rows() {
            let dets: Vec<_> = prep
                .dets
                .iter()
                .map(|d| common::with_pair(d, &pair))
                .collect();
            let t = Instant::now();
            let sols: Vec<FiniteSolution> = dets
                .par_iter()
                .map(|d| solve_finite(d, &gamma, &absorbing, horizon).expect("valid"))
                .collect();
            let dt = t.elapsed().as_secs_f64();
            total += dt;
            let (mut lo, mut hi, mut keys) = (BigRational::zero(), BigRational::zero(), 0);
            for (sol, c) in sols.iter().zip(&prep.mdp.components) {
                keys += sol.keys;
                for (s, p) in &c.initial {
                    if sol.success_min[*s as usize] {
                        lo += p;
                    }
                    if sol.success_max[*s as usize] {
                        hi += p;
                    }
                }
            }
            let verdict = if check {
                let same = dets.par_iter().zip(&sols).all(|(d, a)| {
                    let b = solve_finite_by_values(d, &gamma, &absorbing, horizon).expect("valid");
                    (
                        &a.values,
                        &a.optimal0,
                        &a.success_min,
                        &a.success_max,
                        &a.canonical_end,
                    ) == (
                        &b.values,
                        &b.optimal0,
                        &b.success_min,
                        &b.success_max,
                        &b.canonical_end,
                    )
                });
                disagree += usize::from(!same);
                if same {
                    "  general path agrees"
                } else {
                    "  GENERAL PATH DISAGREES"
                }
            } else {
                ""
            };
            println!(
                "{:30} {:15} T={horizon:3} {:8.1} ms (keys {keys:8}) success [{:.4}, {:.4}]{verdict}",
                env.gym_id(),
                row.name(),
                dt * 1e3,
                to_f64(&lo),
                to_f64(&hi),
            );
        }
    }
    println!("exact finite total {total:.2} s");
    println!("load average after: {}", load());
    if disagree > 0 {
        eprintln!("{disagree} rows where the two paths disagree");
        std::process::exit(1);
    }
}
