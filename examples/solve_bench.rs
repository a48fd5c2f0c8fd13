//! Timing of the certified solver on synthetic MiniGrid-like rooms.
//!
//! `cargo run --release --example solve_bench -- [side] [gamma_num/gamma_den]`
#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use num_rational::BigRational;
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
    let base = common::grid_world(side, side, 3, false);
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
