//! `diagnose` cost per checkpoint, per env, and the projection for table1 (every GAIL run
//! at 11 checkpoints; the env-reward runs are skipped by `diagnose`).
//!
//! `cargo bench --bench diagnose_bench -- [ENV...]` (default: all five). Each env: one short
//! neutral run with 3 checkpoints (the cost of a solve depends on the task and on how many
//! distinct rewards the learned D gives, not on the training budget), diagnosed once to build
//! the per-task data (pairs, features, oracle witness) and then again with that data cached.

use std::time::Instant;

use rewardbias::envs::{EnvKind, Variant};
use rewardbias::experiments::{diagnose, run_files};
use rewardbias::gail::minigrid::{self, RunSpec};
use rewardbias::gail::GailConfig;
use rewardbias::rewards::RewardFn;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let envs: Vec<EnvKind> = if args.is_empty() {
        EnvKind::ALL.to_vec()
    } else {
        args.iter().map(|a| a.parse().unwrap()).collect()
    };
    let tmp = std::env::temp_dir().join(format!("rb-diagnose-bench-{}", std::process::id()));
    let mut projected = 0.0;
    for env in envs {
        let spec = RunSpec {
            env,
            variant: Variant::Paper,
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
        let t0 = Instant::now();
        diagnose::diagnose(std::slice::from_ref(&dir), &|_| {}).unwrap();
        let first = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        diagnose::diagnose(&[dir.clone(), dir.clone()], &|_| {}).unwrap();
        let two = t1.elapsed().as_secs_f64();
        let per_run = two - first;
        let per_cp = per_run / out.checkpoints.len() as f64;
        let setup = (first - per_run).max(0.0);
        // table1: 6 GAIL rows x 3 seeds per env, 11 checkpoints each; the task data once.
        let env_total = setup + 18.0 * 11.0 * per_cp;
        projected += env_total;
        println!(
            "{env}: task data {setup:.2} s, {per_cp:.3} s per checkpoint; table1 projection {env_total:.1} s"
        );
    }
    println!("table1 projection (90 GAIL runs x 11 checkpoints): {projected:.1} s (target 120 s)");
    let _ = std::fs::remove_dir_all(&tmp);
}
