//! Throughput of the learner on the toy grid with MiniGrid-sized features.
//!
//! `cargo run --release --bench gail_bench -- [env|neutral|dac|frozen] [frames] [threads] [filler_active] [filler_block]`
//! 6x6 cells, max_steps 144; by default 60 active of 1,511 features (36 cell one-hot +
//! 59 distractor blocks of 25).

use rewardbias::gail::{evaluate, train, GailConfig, GailReward, RewardSpec};
use rewardbias::testing::toy::ToyGrid;

mod setup;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("neutral", String::as_str).to_string();
    let frames: u64 = args.get(2).map_or(163_840, |s| s.parse().unwrap());
    let threads: usize = args.get(3).map_or(1, |s| s.parse().unwrap());
    let active: u32 = args.get(4).map_or(59, |s| s.parse().unwrap());
    let block: u32 = args.get(5).map_or(25, |s| s.parse().unwrap());
    let make = || ToyGrid::new(6, 6, 144, active, block);
    let demos = make().expert_demos(1000, 1_000_000);
    let cfg = GailConfig {
        frames,
        ..GailConfig::default()
    };
    let neutral = |h: f64| h;
    let positive = |h: f64| h.max(0.0) + (-h.abs()).exp().ln_1p();
    let reward = match mode.as_str() {
        "env" => RewardSpec::Env,
        "neutral" => RewardSpec::Gail(GailReward {
            from_logit: &neutral,
            frozen: false,
            absorbing: false,
        }),
        "dac" => RewardSpec::Gail(GailReward {
            from_logit: &positive,
            frozen: false,
            absorbing: true,
        }),
        "frozen" => RewardSpec::Gail(GailReward {
            from_logit: &positive,
            frozen: true,
            absorbing: false,
        }),
        m => panic!("unknown mode {m}"),
    };
    let pool = setup::pool(threads);
    let t0 = std::time::Instant::now();
    let res = pool
        .install(|| train(&cfg, make, reward, &demos, 1))
        .unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let last = res.stats.last().unwrap();
    let ev = evaluate(&res.policy, &mut make(), 1000, 7);
    println!(
        "mode={mode} threads={threads} active={} features={} frames={} time={secs:.2}s fps={:.0} train_success={:?} eval_success={:.3} d_expert={:?} d_learner={:?}",
        active + 1,
        rewardbias::gail::LearnEnv::n_features(&make()),
        last.frames,
        last.frames as f64 / secs,
        last.success_rate,
        ev.success_rate,
        last.d_expert,
        last.d_learner
    );
}
