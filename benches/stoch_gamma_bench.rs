//! Timing of the exact sweep in gamma of a stochastic MDP file, per distinct reward row, with
//! the sweep's counters (certified solves, policies, polynomials).
//!
//! `cargo bench --bench stoch_gamma_bench -- FILE.json [reward-name]`
//!
//! Every oracle row at R = 1, the DAC rows' absorbing reward R, the default expert at 0.99:
//! the rewards `verify --mdp FILE` sweeps. The file's states are taken as one component.
use std::time::Instant;

use num_rational::BigRational;
use num_traits::{One, Zero};
use rewardbias::mdpfile::read::read;
use rewardbias::mdpfile::stoch::{expert_masks, stoch_mdp};
use rewardbias::rewards::RewardFn;
use rewardbias::solve::stochastic::gamma::analyse_gamma;
use rewardbias::verify::ExpertMode;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let path = args
        .first()
        .expect("usage: stoch_gamma_bench FILE.json [reward]");
    let m = read(std::path::Path::new(path)).expect("a readable MDP file");
    let gamma = BigRational::new(99.into(), 100.into());
    let expert = expert_masks(&m, ExpertMode::First, &gamma).expect("an expert");
    let base = stoch_mdp(&m, |s, a| expert[s] >> a & 1 == 1);
    let one = BigRational::one();
    let mut seen: Vec<(BigRational, BigRational, BigRational)> = Vec::new();
    let t_all = Instant::now();
    for row in RewardFn::all() {
        if args.get(1).is_some_and(|f| row.name() != f) {
            continue;
        }
        let Ok(pair) = row.oracle(&one) else { continue };
        let absorbing = if row.absorbing() {
            pair.expert.clone()
        } else {
            BigRational::zero()
        };
        let key = (pair.other.clone(), pair.expert.clone(), absorbing.clone());
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        let mut sm = base.clone();
        sm.reward_values = vec![pair.other.clone(), pair.expert.clone()];
        let t = Instant::now();
        let (step, stats) = analyse_gamma(&sm, &absorbing, &m.initial).expect("a sweep");
        println!(
            "{:<16} {:>8.1} ms  {} thresholds, {} samples, {} policies, {} polys (max degree {})",
            row.name(),
            t.elapsed().as_secs_f64() * 1e3,
            step.points.len(),
            stats.samples,
            stats.policies,
            stats.polys,
            stats.max_degree
        );
    }
    println!("all: {:.1} ms", t_all.elapsed().as_secs_f64() * 1e3);
}
