//! Where the time of one learner run goes, phase by phase (one thread).
//!
//! `cargo bench --bench learn_phases -- [ENV|all] [REWARD|env|all] [frames|paper] [seed]`
//! ENV: empty, doorkey, distshift1, gotodoor, redbluedoors (default doorkey); REWARD: a
//! `rewards` row name or `env` (default neutral). Prints, per run, the seconds of each phase:
//! demos (expert episodes under the feature map, once per process), setup (demo validation and
//! DAC padding), rollout, advantage (GAIL rewards, GAE, expert D), ppo (the epochs),
//! discriminator, stats, evaluation ([20, 1000] episodes, as `reproduce` runs them), and the
//! end-to-end frames/s of training + evaluation. The feature map is built before the clock.

use std::time::Instant;

use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::gail::minigrid::{self, eval_seed, FeatureMap, MiniGridEnv, SeedUse};
use rewardbias::gail::{evaluate, train, Demos, GailConfig, GailReward, RewardSpec};
use rewardbias::rewards::RewardFn;

const ENVS: [&str; 5] = ["empty", "doorkey", "distshift1", "gotodoor", "redbluedoors"];
const ROWS: [&str; 7] = [
    "positive",
    "const-positive",
    "negative",
    "const-negative",
    "dac",
    "neutral",
    "env",
];

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let envs: Vec<&str> = match args.first().map_or("doorkey", String::as_str) {
        "all" => ENVS.to_vec(),
        e => vec![e],
    };
    let rows: Vec<&str> = match args.get(1).map_or("neutral", String::as_str) {
        "all" => ROWS.to_vec(),
        r => vec![r],
    };
    let frames = args.get(2).filter(|s| s.as_str() != "paper");
    let seed: u64 = args.get(3).map_or(1, |s| s.parse().expect("seed"));
    // One thread per run, as `reproduce --threads-per-run 1` runs it.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .expect("rayon pool");
    println!("env,reward,frames,demos_s,setup_s,rollout_s,advantage_s,ppo_s,discriminator_s,stats_s,evaluation_s,train_eval_s,fps");
    for env in &envs {
        let kind: EnvKind = env.parse().expect("env name");
        let spec = EnvSpec::new(kind, Variant::Paper);
        let map = FeatureMap::for_spec(spec);
        for row in &rows {
            let reward: Option<RewardFn> = match *row {
                "env" => None,
                r => Some(r.parse().expect("reward row")),
            };
            let cfg = GailConfig {
                frames: frames.map_or(minigrid::paper_frames(kind), |s| {
                    s.parse::<f64>().expect("frames") as u64
                }),
                num_steps: minigrid::paper_num_steps(kind),
                ..GailConfig::default()
            };
            let t = Instant::now();
            let demos = match reward {
                None => std::sync::Arc::new(Demos::new()),
                Some(_) => minigrid::expert_demos(spec, 1000),
            };
            let demos_s = t.elapsed().as_secs_f64();
            let from_logit = |h: f64| reward.map_or(0.0, |r| r.from_logit(h));
            let rs = match reward {
                None => RewardSpec::Env,
                Some(r) => RewardSpec::Gail(GailReward {
                    from_logit: &from_logit,
                    frozen: r.frozen_discriminator(),
                    absorbing: r == RewardFn::Dac,
                }),
            };
            let t = Instant::now();
            let res = train(
                &cfg,
                || MiniGridEnv::with_map(map.clone(), SeedUse::Train),
                rs,
                &demos,
                seed,
            )
            .expect("training");
            let te = Instant::now();
            let mut eval_env = MiniGridEnv::with_map(map.clone(), SeedUse::Eval);
            for (k, n) in [20, 1000].into_iter().enumerate() {
                evaluate(&res.policy, &mut eval_env, n, eval_seed(seed, k));
            }
            let eval_s = te.elapsed().as_secs_f64();
            let total = t.elapsed().as_secs_f64();
            let p = res.phases;
            let frames = res.stats.last().map_or(0, |s| s.frames);
            println!(
                "{env},{row},{frames},{demos_s:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{eval_s:.3},{total:.3},{:.0}",
                p.setup,
                p.rollout,
                p.advantage,
                p.ppo,
                p.discriminator,
                p.stats,
                frames as f64 / total
            );
        }
    }
}
