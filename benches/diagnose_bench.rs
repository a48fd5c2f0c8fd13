//! `diagnose` cost per checkpoint, per env, and the projection for a scenario's grid (every
//! GAIL run at the scenario's checkpoints; the env-reward runs are skipped by `diagnose`).
//!
//! `cargo bench --bench diagnose_bench -- [--scenario FILE] [--without-episode] [ENV...]`
//! (default: the scenario's envs; FILE default `scenarios/table1.toml`; `--without-episode`
//! leaves out the episode-horizon optimum, which `diagnose` always computes). The counts (GAIL rows x seeds per
//! env, checkpoints per run) come from the scenario, not from assumptions. Each env: one
//! short neutral run with 3 checkpoints (the cost of a solve depends on the task and on how
//! many distinct rewards the learned D gives, not on the training budget), diagnosed once to
//! build the per-task data (pairs, features, oracle witness) and then again as two runs, so
//! that the difference is the cost of one run's checkpoints (each the fastest of three).

use std::path::PathBuf;
use std::time::Instant;

use rewardbias::envs::EnvKind;
use rewardbias::experiments::scenario::Scenario;
use rewardbias::experiments::{diagnose, run_files};
use rewardbias::gail::minigrid::{self, RunSpec};
use rewardbias::gail::GailConfig;
use rewardbias::rewards::RewardFn;

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn main() {
    let mut args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let mut scenario = PathBuf::from("scenarios/table1.toml");
    if let Some(i) = args.iter().position(|a| a == "--scenario") {
        scenario = args.get(i + 1).expect("--scenario FILE").into();
        args.drain(i..i + 2);
    }
    let episode = match args.iter().position(|a| a == "--without-episode") {
        Some(i) => {
            args.remove(i);
            false
        }
        None => true,
    };
    let sc = Scenario::load(&scenario).unwrap_or_else(|e| panic!("{e}"));
    let gail_rows = sc.rows.iter().filter(|r| r.reward().is_some()).count();
    let envs: Vec<EnvKind> = if args.is_empty() {
        sc.envs.iter().map(|p| p.env).collect()
    } else {
        args.iter().map(|a| a.parse().unwrap()).collect()
    };
    println!(
        "load average before: {}; episode-horizon optimum {}",
        load(),
        if episode { "included" } else { "left out" }
    );
    let tmp = std::env::temp_dir().join(format!("rb-diagnose-bench-{}", std::process::id()));
    let (mut projected, mut total_runs, mut total_cps) = (0.0, 0, 0);
    for env in envs {
        let plan = sc
            .plan(env)
            .unwrap_or_else(|| panic!("{env} is not in {}", scenario.display()));
        let runs = gail_rows * plan.seeds.len();
        // Every run saves K evenly spaced checkpoints and the final one.
        let cps_per_run = plan.config.checkpoints + 1;
        let spec = RunSpec {
            env,
            variant: sc.file.variant,
            reward: Some(RewardFn::Neutral),
            seed: 1,
            config: GailConfig {
                frames: 8 * 2048 * 4,
                checkpoints: 2,
                ..GailConfig::default()
            },
            demo_episodes: 100,
            eval_episodes: vec![1, 1],
        };
        let out = minigrid::run(&spec, |_| {}).unwrap();
        let dir = tmp.join(env.short_name());
        std::fs::create_dir_all(&dir).unwrap();
        run_files::write_train_run(&dir, &spec, &out).unwrap();
        // The fastest of three, each: the machine is shared.
        let time = |dirs: &[PathBuf]| {
            (0..3)
                .map(|_| {
                    let t = Instant::now();
                    diagnose::diagnose_with(dirs, episode, &|_| {}).unwrap();
                    t.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let first = time(std::slice::from_ref(&dir));
        let two = time(&[dir.clone(), dir.clone()]);
        let per_run = (two - first).max(0.0);
        let per_cp = per_run / out.checkpoints.len() as f64;
        let setup = (first - per_run).max(0.0);
        // The task data once per env; every GAIL run's checkpoints.
        let env_total = setup + (runs * cps_per_run) as f64 * per_cp;
        projected += env_total;
        total_runs += runs;
        total_cps += runs * cps_per_run;
        println!(
            "{env}: task data {setup:.2} s, {per_cp:.3} s per checkpoint; {runs} GAIL runs x {cps_per_run} checkpoints: projection {env_total:.1} s"
        );
    }
    println!(
        "{} projection ({total_runs} GAIL runs, {total_cps} checkpoints): {projected:.1} s (target 120 s)",
        sc.name()
    );
    println!("load average after: {}", load());
    let _ = std::fs::remove_dir_all(&tmp);
}
