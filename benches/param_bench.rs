//! Timing of the exact parametric analysis in gamma on the five tasks' real MDPs.
//!
//! `cargo bench --bench param_bench -- [env-name-substring]`
use std::time::Instant;

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::rational::Gamma;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::parametric::{analyse_gamma_with, RootCache};
use rewardbias::solve::step_fn::{success_step, StepFn};
use rewardbias::verify::{dac_windows, prepare, ExpertMode};

fn main() {
    let filter = std::env::args().nth(1).filter(|a| !a.starts_with('-'));
    let row_filter = std::env::args().nth(2).filter(|a| !a.starts_with('-'));
    let one = BigRational::from_integer(1.into());
    // PARAM_DUMP=file: every component's breakpoints and pieces, for before/after comparisons.
    let mut dump = std::env::var("PARAM_DUMP").ok().map(|_| String::new());
    let t_all = Instant::now();
    let mut t_solve = 0.0;
    for env in EnvKind::ALL {
        if filter
            .as_ref()
            .is_some_and(|f| !env.gym_id().contains(f.as_str()))
        {
            continue;
        }
        let t = Instant::now();
        let prep = prepare(EnvSpec::new(env, Variant::Paper), ExpertMode::First);
        println!(
            "{}: {} components, {} states, built in {:.0} ms",
            env.gym_id(),
            prep.dets.len(),
            prep.mdp.n_states(),
            t.elapsed().as_secs_f64() * 1e3
        );
        for row in RewardFn::all() {
            if row_filter.as_ref().is_some_and(|f| row.name() != f) {
                continue;
            }
            let Ok(pair) = row.oracle(&one) else { continue };
            let absorbing = if row == RewardFn::Dac {
                pair.expert.clone()
            } else {
                BigRational::zero()
            };
            let t = Instant::now();
            let roots = RootCache::new();
            let dumping = dump.is_some();
            let parts: Vec<_> = prep
                .dets
                .par_iter()
                .zip(prep.mdp.components.par_iter())
                .map(|(d, c)| {
                    let mut d = d.clone();
                    d.reward_values = vec![pair.other.clone(), pair.expert.clone()];
                    let an = analyse_gamma_with(&d, &absorbing, &roots).expect("valid MDP");
                    let text: String = if !dumping {
                        String::new()
                    } else {
                        an.breakpoints
                            .iter()
                            .map(|b| {
                                format!(
                                    "  bp {:?} ({}, {}) {:?}\n",
                                    b.root.poly().coeff_strings(),
                                    b.root.lo(),
                                    b.root.hi(),
                                    b.optimal
                                )
                            })
                            .chain(an.pieces.iter().map(|p| format!("  piece {p:?}\n")))
                            .collect()
                    };
                    (
                        success_step(&d, &an, &c.initial),
                        an.stats,
                        an.breakpoints.len(),
                        text,
                    )
                })
                .collect();
            let steps: Vec<_> = parts.iter().map(|p| p.0.clone()).collect();
            if let Some(out) = dump.as_mut() {
                for (k, p) in parts.iter().enumerate() {
                    out.push_str(&format!(
                        "{} {} component {k}\n{}",
                        env.gym_id(),
                        row.name(),
                        p.3
                    ));
                }
            }
            let total = StepFn::sum(&steps);
            let dt = t.elapsed().as_secs_f64();
            t_solve += dt;
            let samples: usize = parts.iter().map(|p| p.1.samples).sum();
            let polys: usize = parts.iter().map(|p| p.1.polys).sum();
            let deg = parts.iter().map(|p| p.1.max_degree).max().unwrap_or(0);
            let bps: usize = parts.iter().map(|p| p.2).sum();
            let f = |q: &BigRational| rewardbias::rational::to_f64(q);
            let mut desc = Vec::new();
            for (i, p) in total.points.iter().enumerate() {
                let mut r = p.clone();
                desc.push(format!(
                    "{} (deg {}) {:.4}->{:.4}",
                    r.decimal(12),
                    r.poly().degree().unwrap_or(0),
                    f(&total.between[i].min),
                    f(&total.between[i + 1].min)
                ));
            }
            println!(
                "  {:15} {:7.1} ms  samples {samples:5} polys {polys:6} maxdeg {deg:3} set-breakpoints {bps:5}  blackwell min {:.4} max {:.4}  thresholds: [{}]",
                row.name(),
                dt * 1e3,
                f(&total.between.last().unwrap().min),
                f(&total.between.last().unwrap().max),
                desc.join(", ")
            );
        }
    }
    // DAC's exact absorbing-reward windows at gamma = 0.99 (what verify's DAC rows add).
    let gamma = Gamma::parse("0.99").expect("literal");
    let mut t_dac = 0.0;
    for env in EnvKind::ALL {
        if filter
            .as_ref()
            .is_some_and(|f| !env.gym_id().contains(f.as_str()))
        {
            continue;
        }
        let prep = prepare(EnvSpec::new(env, Variant::Paper), ExpertMode::First);
        for row in RewardFn::all().into_iter().filter(|r| r.absorbing()) {
            if row_filter.as_ref().is_some_and(|f| row.name() != f) {
                continue;
            }
            let Ok(pair) = row.oracle(&one) else { continue };
            let t = Instant::now();
            let scan = dac_windows(&prep, &pair, &gamma).expect("valid MDP");
            let dt = t.elapsed().as_secs_f64();
            t_dac += dt;
            let w: Vec<String> = scan.success_windows.iter().map(|w| w.text(None)).collect();
            println!(
                "{:30} {:15} absorbing windows {:7.1} ms  [{}]",
                env.gym_id(),
                row.name(),
                dt * 1e3,
                w.join(" ")
            );
        }
    }
    println!("absorbing windows total {t_dac:.2} s");
    if let (Some(out), Ok(path)) = (dump, std::env::var("PARAM_DUMP")) {
        std::fs::write(&path, out).expect("writable PARAM_DUMP");
    }
    println!(
        "parametric total {:.2} s (all {:.2} s with MDP building)",
        t_solve,
        t_all.elapsed().as_secs_f64()
    );
}
