//! Timing of the certified solver on synthetic MiniGrid-like rooms.
//!
//! `cargo run --release --bench solve_bench -- [side] [gamma_num/gamma_den]`
//!
//! `cargo bench --bench solve_bench -- per-pair RUN_DIR [REPEATS]`: instead, the certified
//! infinite-horizon optimum under each checkpoint's learned rewards of a `train` run
//! ([`per_pair::evaluate_optimum`], as `diagnose` calls it, and [`per_pair::evaluate`], as
//! `verify --reward-table` does), the fastest of REPEATS (default 3) per checkpoint, with a
//! digest of the answers so that two builds can be compared (`RB_BENCH_OPTIMUM_ONLY=1`:
//! `evaluate_optimum` only, for profiles).
#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use num_rational::BigRational;
use rewardbias::rational::Gamma;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::{analyse, solve, Method, TerminalValues};

fn main() {
    let args: Vec<String> = std::env::args().filter(|a| a != "--bench").collect();
    if args.get(1).map(String::as_str) == Some("per-pair") {
        let dir = args.get(2).expect("per-pair RUN_DIR");
        let repeats = args
            .get(3)
            .map_or(3, |s| s.parse().expect("a repeat count"));
        per_pair_run(std::path::Path::new(dir), repeats);
        return;
    }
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

/// The per-pair solves of every checkpoint of the run in `dir` (see the module docs).
fn per_pair_run(dir: &std::path::Path, repeats: usize) {
    use rewardbias::envs::{EnvKind, EnvSpec, Variant};
    use rewardbias::experiments::{diagnose, run_files::checkpoints};
    use rewardbias::gail::minigrid::FeatureMap;
    use rewardbias::mdp::pairs::Pairs;
    use rewardbias::pairsolve::per_pair;
    let (index, cps) = checkpoints::read(dir).expect("a run with checkpoints");
    let env: EnvKind = index.env.parse().expect("an env");
    let variant: Variant = index.variant.parse().expect("a variant");
    let row: RewardFn = index.reward.parse().expect("a GAIL row");
    let spec = EnvSpec::new(env, variant);
    let pairs = Pairs::build(spec);
    let map = FeatureMap::for_spec(spec);
    let features = map.features_of_all(&pairs.states);
    let gamma = Gamma::new(BigRational::new(99.into(), 100.into())).expect("0.99");
    // The process's CPU time (user + system, clock ticks of /proc/self/stat): on a shared
    // machine, less noisy than the wall clock.
    let cpu = || -> f64 {
        let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
        let after = stat.rsplit(')').next().unwrap_or("");
        let f: Vec<f64> = after
            .split_whitespace()
            .skip(11)
            .take(2)
            .filter_map(|x| x.parse().ok())
            .collect();
        f.iter().sum::<f64>() / 100.0
    };
    let (mut c_opt, mut c_eval) = (0.0, 0.0);
    let best = |f: &mut dyn FnMut(), total: &mut f64| {
        (0..repeats)
            .map(|_| {
                let (t, c) = (Instant::now(), cpu());
                f();
                *total += cpu() - c;
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (mut t_opt, mut t_eval) = (0.0, 0.0);
    for c in &cps {
        let (rewards, absorbing) =
            diagnose::learned_rewards(&features, c, row, index.absorbing_input as u32, dir)
                .expect("finite rewards");
        let abs = absorbing.as_ref();
        let mut opt = None;
        t_opt += best(
            &mut || {
                opt =
                    Some(per_pair::evaluate_optimum(&pairs, &rewards, &gamma, abs).expect("solve"))
            },
            &mut c_opt,
        );
        let mut ev = None;
        if std::env::var_os("RB_BENCH_OPTIMUM_ONLY").is_none() {
            t_eval += best(
                &mut || {
                    ev = Some(per_pair::evaluate(&pairs, &rewards, &gamma, abs).expect("solve"))
                },
                &mut c_eval,
            );
        }
        let o = opt.unwrap();
        println!(
            "update {}: {} solves, success {}..{}, loop {}, value {}, witness {:?}",
            c.update,
            o.solves,
            o.success_min,
            o.success_max,
            o.mix.looping,
            ev.map(|e| e.value.to_string()).unwrap_or_default(),
            o.witness
                .as_ref()
                .map(|w| (w.state, w.actions.len(), w.end))
        );
    }
    let runs = (cps.len() * repeats) as f64;
    println!(
        "{env}: {} checkpoints, per checkpoint: evaluate_optimum {:.3} s wall (fastest of {repeats}), {:.3} s CPU (mean); evaluate {:.3} s wall, {:.3} s CPU",
        cps.len(),
        t_opt / cps.len() as f64,
        c_opt / runs,
        t_eval / cps.len() as f64,
        c_eval / runs
    );
}
