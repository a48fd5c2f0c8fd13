//! One run of the learner on a MiniGrid task, printing a line every few updates and the
//! final evaluation, with the end-to-end frames/s (feature map and demos built beforehand).
//!
//! `cargo run --release --bench learn_bench -- ENV [env|REWARD] [frames] [seed] [threads] [every]`
//! ENV: empty, doorkey, distshift1, gotodoor, redbluedoors; REWARD: a `rewards` row name.
//! frames defaults to (or `paper` is) the paper budget; seed to 1; threads to 1.
//! A 7th argument `n > 1` runs n seeds side by side (one pool of `threads` each) and prints
//! the aggregate frames/s.

use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::gail::minigrid::{self, FeatureMap, RunSpec};
use rewardbias::gail::GailConfig;
use rewardbias::rewards::RewardFn;

mod setup;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let env: EnvKind = args.get(1).map_or("empty", String::as_str).parse().unwrap();
    let reward: Option<RewardFn> = match args.get(2).map_or("env", String::as_str) {
        "env" => None,
        r => Some(r.parse().unwrap()),
    };
    let frames: u64 = args
        .get(3)
        .filter(|s| s.as_str() != "paper")
        .map_or(minigrid::paper_frames(env), |s| {
            s.parse::<f64>().unwrap() as u64
        });
    let seed: u64 = args.get(4).map_or(1, |s| s.parse().unwrap());
    let threads: usize = args.get(5).map_or(1, |s| s.parse().unwrap());
    let every: u64 = args.get(6).map_or(5, |s| s.parse().unwrap());
    let side_by_side: usize = args.get(7).map_or(1, |s| s.parse().unwrap());
    let spec = RunSpec {
        env,
        variant: Variant::Paper,
        reward,
        seed,
        config: GailConfig {
            frames,
            num_steps: minigrid::paper_num_steps(env),
            ..GailConfig::default()
        },
        demo_episodes: 1000,
        eval_episodes: vec![20, 1000],
    };
    let t0 = std::time::Instant::now();
    let map = FeatureMap::for_spec(EnvSpec::new(env, Variant::Paper));
    if reward.is_some() {
        minigrid::expert_demos(map.spec(), 1000);
    }
    let prep = t0.elapsed().as_secs_f64();
    if side_by_side > 1 {
        return aggregate(&spec, side_by_side, threads);
    }
    let pool = setup::pool(threads);
    let t1 = std::time::Instant::now();
    let out = pool
        .install(|| {
            minigrid::run(&spec, |s| {
                if s.update % every == 0 || s.update == 1 {
                    println!(
                        "upd {:4} frames {:9} succ {:5.3} ret {:5.3} len {:6.1} ent {:5.3} kl {:7.5} vloss {:8.5} dexp {:5.3} dlrn {:5.3} fps {:7.0}",
                        s.update,
                        s.frames,
                        s.success_rate.unwrap_or(f64::NAN),
                        s.env_return.unwrap_or(f64::NAN),
                        s.episode_length.unwrap_or(f64::NAN),
                        s.entropy,
                        s.approx_kl,
                        s.value_loss,
                        s.d_expert.unwrap_or(f64::NAN),
                        s.d_learner.unwrap_or(f64::NAN),
                        s.fps
                    );
                }
            })
        })
        .unwrap();
    let secs = t1.elapsed().as_secs_f64();
    let frames = out.curve.last().unwrap().frames;
    println!(
        "env={env} reward={} features={} frames={frames} prep={prep:.2}s train+eval={secs:.2}s fps={:.0} eval20={:.3} eval1000={:.3} mean_return={:.3}",
        reward.map_or("env", |r| r.name()),
        map.n_features(),
        frames as f64 / secs,
        out.evals[0].success_rate,
        out.evals[1].success_rate,
        out.evals[1].mean_return
    );
}

/// `n` runs (seeds `seed..seed + n`) side by side in this one process, each on its own pool
/// of `threads` threads: the aggregate frames/s of a `reproduce --jobs n`.
fn aggregate(spec: &RunSpec, n: usize, threads: usize) {
    let t0 = std::time::Instant::now();
    let outs: Vec<_> = std::thread::scope(|sc| {
        let handles: Vec<_> = (0..n)
            .map(|i| {
                let mut s = spec.clone();
                s.seed += i as u64;
                sc.spawn(move || {
                    setup::pool(threads).install(|| minigrid::run(&s, |_| {}).unwrap())
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let secs = t0.elapsed().as_secs_f64();
    let frames: u64 = outs.iter().map(|o| o.curve.last().unwrap().frames).sum();
    println!(
        "env={} reward={} runs={n} frames={frames} time={secs:.2}s aggregate_fps={:.0} eval1000={:?}",
        spec.env,
        spec.reward.map_or("env", |r| r.name()),
        frames as f64 / secs,
        outs.iter().map(|o| o.evals[1].success_rate).collect::<Vec<_>>()
    );
}
