//! Where the time of one learner run goes, phase by phase (one thread).
//!
//! `cargo bench --bench learn_phases -- [ENV|all] [REWARD|env|all] [frames|paper] [seed]`
//! `cargo bench --bench learn_phases -- kernels` times the Adam step and `exp` alone.
//! ENV: empty, doorkey, distshift1, gotodoor, redbluedoors (default doorkey); REWARD: a
//! `rewards` row name or `env` (default neutral). Prints, per run, the seconds of each phase:
//! demos (expert episodes under the feature map, once per process), setup (demo validation and
//! DAC padding), rollout, advantage (GAIL rewards, GAE, expert D), ppo (the epochs),
//! discriminator, stats, evaluation ([20, 1000] episodes, as `reproduce` runs them), and the
//! end-to-end frames/s of training + evaluation. Seconds are on-CPU seconds of the run's
//! thread (Linux; wall-clock elsewhere), so other load on the machine does not inflate them. The feature map is built before the clock.

use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::gail::minigrid::{self, eval_seed, FeatureMap, MiniGridEnv, SeedUse};
use rewardbias::gail::{evaluate, phase_clock, train, Demos, GailConfig, GailReward, RewardSpec};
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

mod setup;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    if args.first().map(String::as_str) == Some("kernels") {
        return kernels();
    }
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
    // One thread per run, as `reproduce --threads-per-run 1` runs it; everything runs on that
    // thread so that its CPU clock sees all the work.
    setup::pool(1).install(|| run(&envs, &rows, frames, seed));
}

fn run(envs: &[&str], rows: &[&str], frames: Option<&String>, seed: u64) {
    println!("env,reward,frames,demos_s,setup_s,rollout_s,advantage_s,ppo_s,discriminator_s,stats_s,evaluation_s,train_eval_s,fps");
    for env in envs {
        let kind: EnvKind = env.parse().expect("env name");
        let spec = EnvSpec::new(kind, Variant::Paper);
        let map = FeatureMap::for_spec(spec);
        for row in rows {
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
            let t = phase_clock();
            let demos = match reward {
                None => std::sync::Arc::new(Demos::new()),
                Some(_) => minigrid::expert_demos(spec, 1000),
            };
            let demos_s = phase_clock() - t;
            let from_logit = |h: f64| reward.map_or(0.0, |r| r.from_logit(h));
            let rs = match reward {
                None => RewardSpec::Env,
                Some(r) => RewardSpec::Gail(GailReward {
                    from_logit: &from_logit,
                    frozen: r.frozen_discriminator(),
                    absorbing: r == RewardFn::Dac,
                }),
            };
            let t = phase_clock();
            let res = train(
                &cfg,
                || MiniGridEnv::with_map(map.clone(), SeedUse::Train),
                rs,
                &demos,
                seed,
            )
            .expect("training");
            let te = phase_clock();
            let mut eval_env = MiniGridEnv::with_map(map.clone(), SeedUse::Eval);
            for (k, n) in [20, 1000].into_iter().enumerate() {
                evaluate(&res.policy, &mut eval_env, n, eval_seed(seed, k));
            }
            let eval_s = phase_clock() - te;
            let total = phase_clock() - t;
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

/// The inner kernels alone (on-CPU ns per element): the policy Adam step at DoorKey's
/// parameter count (984 rows x 8), `f64::exp` and the four-lane replica.
fn kernels() {
    use rewardbias::gail::adam::Adam;
    use rewardbias::gail::simd;
    let n = 984 * 8;
    let mut adam = Adam::new(n, 3e-4, 1e-5);
    let mut params = vec![0.0; n];
    let mut grad = vec![0.0; n];
    let steps = 20_000;
    let t = phase_clock();
    for k in 0..steps {
        for (j, g) in grad.iter_mut().enumerate() {
            *g = ((j * 7 + k) % 13) as f64 * 1e-3 - 6e-3;
        }
        adam.step_scaled_clear(&mut params, &mut grad, 0.7);
    }
    let adam_s = phase_clock() - t;
    let t = phase_clock();
    for k in 0..steps {
        for (j, g) in grad.iter_mut().enumerate() {
            *g = ((j * 7 + k) % 13) as f64 * 1e-3 - 6e-3;
        }
    }
    let fill_s = phase_clock() - t;
    println!(
        "adam_step: {:.2} ns/element ({n} elements, {steps} steps, gradient fill subtracted)",
        (adam_s - fill_s) * 1e9 / (steps * n) as f64
    );
    // First use builds the table and runs the self-check: outside the clock.
    simd::vector_exp_enabled();
    let mut xs: Vec<f64> = (0..4096).map(|i| -(i as f64) * 0.01).collect();
    let reps = 2000;
    let t = phase_clock();
    for _ in 0..reps {
        for x in xs.iter_mut() {
            *x = -x.exp();
        }
    }
    let scalar_s = phase_clock() - t;
    let t = phase_clock();
    for _ in 0..reps {
        simd::exp_in_place(&mut xs);
        for x in xs.iter_mut() {
            *x = -*x;
        }
    }
    let vec_s = phase_clock() - t;
    println!(
        "exp: f64::exp {:.2} ns/value, four-lane replica {:.2} ns/value (enabled: {})",
        scalar_s * 1e9 / (reps * xs.len()) as f64,
        vec_s * 1e9 / (reps * xs.len()) as f64,
        simd::vector_exp_enabled()
    );
    std::hint::black_box((&params, &xs));
}
