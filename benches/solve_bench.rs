//! Timing of the certified solver on synthetic MiniGrid-like rooms.
//!
//! `cargo run --release --bench solve_bench -- [side] [gamma_num/gamma_den]`
#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use num_rational::BigRational;
use rewardbias::rational::Gamma;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::{analyse, solve, Method, TerminalValues};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let side: usize = args.get(1).map_or(158, |s| s.parse().unwrap());
    let gamma: BigRational = args
        .get(2)
        .map_or("99/100".to_string(), |s| s.clone())
        .parse()
        .unwrap();
    let gamma = Gamma::new(gamma).expect("gamma in (0, 1)");
    let base = common::grid_world(side, side, 3, false);
    many_small(&gamma);
    println!("states: {}, gamma = {gamma}", base.n_states);
    for rf in RewardFn::all() {
        if rf == RewardFn::Fairl {
            continue;
        }
        let m = common::with_oracle(&base, rf);
        for method in [Method::FloatPolicyIteration, Method::ExactPolicyCertificate] {
            let t = Instant::now();
            let sol = solve(&m, &gamma, &TerminalValues::zero(), method).unwrap();
            let dt = t.elapsed();
            let out = analyse(&m, &sol);
            let succ = out.success_min.iter().filter(|&&b| b).count();
            println!(
                "{:16} {:?}: {:8.1} ms, stats {:?}, success_min states {}",
                rf.name(),
                method,
                dt.as_secs_f64() * 1e3,
                sol.stats,
                succ
            );
        }
    }
}

/// Many small components (MiniGrid's one-component-per-layout shape), solved with solve_many.
fn many_small(gamma: &Gamma) {
    use rewardbias::solve::solve_many;
    let comps: Vec<_> = (0..1000)
        .map(|i| common::grid_world(6 + i % 3, 6, 2 + i % 3, i % 2 == 0))
        .collect();
    let states: usize = comps.iter().map(|m| m.n_states).sum();
    for rf in [
        RewardFn::Positive,
        RewardFn::Neutral,
        RewardFn::ConstNegative,
    ] {
        let ms: Vec<_> = comps.iter().map(|m| common::with_oracle(m, rf)).collect();
        let t = Instant::now();
        let fl = solve_many(
            &ms,
            gamma,
            &TerminalValues::zero(),
            Method::FloatPolicyIteration,
        );
        println!(
            "  float only: {:8.1} ms ({} ok)",
            t.elapsed().as_secs_f64() * 1e3,
            fl.len()
        );
        let t = Instant::now();
        let sols = solve_many(
            &ms,
            gamma,
            &TerminalValues::zero(),
            Method::ExactPolicyCertificate,
        );
        let (mut classes, mut cmps, mut rounds) = (0, 0, 0);
        for s in sols.iter().flatten() {
            classes += s.stats.value_classes;
            cmps += s.stats.exact_comparisons;
            rounds += s.stats.exact_rounds;
        }
        println!("  classes {classes}, exact comparisons {cmps}, exact rounds {rounds}");
        println!(
            "1000 components, {states} states, {:16} exact solve_many: {:8.1} ms ({} ok)",
            rf.name(),
            t.elapsed().as_secs_f64() * 1e3,
            sols.iter().filter(|s| s.is_ok()).count()
        );
    }
}
