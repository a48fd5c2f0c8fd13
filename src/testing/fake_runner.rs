//! A deterministic stand-in for the learner, for testing the experiment plumbing (grid,
//! parallelism, resume, shards, report) in milliseconds. It learns nothing: its numbers are a
//! smooth curve plus seeded noise. `rewardbias reproduce --fake-runner` (a hidden flag) uses
//! it, and its runs are marked `runner = "fake"` in `done.json` so a real `--resume` redoes
//! them. An optional delay (`--fake-delay-ms`) makes every update sleep that long, so that tests
//! can kill a reproduce in the middle.

use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::experiments::reproduce::Options;
use crate::experiments::Outcome;
use crate::gail::minigrid::{RunOutput, RunSpec};
use crate::gail::{Evaluation, UpdateStats};

/// FNV-1a, to turn the run's identity into a seed.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// `rewardbias reproduce --fake-runner`: the scenario of `opts` with [`run`] as the learner
/// (its runs marked `runner = "fake"`).
pub fn reproduce(opts: &Options, delay: Option<Duration>) -> Result<Outcome> {
    crate::experiments::reproduce_with(opts, "fake", &|spec, cb| run(spec, delay, cb))
}

/// Plays a fake run: `config.num_updates(frames)` rows, then one evaluation per entry of
/// `eval_episodes`, sleeping `delay` before each update. Depends only on `spec` (not on
/// threads or timing, except `fps`).
pub fn run(
    spec: &RunSpec,
    delay: Option<Duration>,
    on_update: &mut dyn FnMut(&UpdateStats),
) -> Result<RunOutput> {
    spec.config
        .validate()
        .map_err(|e| Error::Other(e.to_string()))?;
    let start = Instant::now();
    let id = format!(
        "{}|{}|{}|{}|{}",
        spec.env.short_name(),
        spec.variant.name(),
        crate::experiments::Row::of(spec.reward).name(),
        spec.seed,
        serde_json::to_string(&spec.config).expect("config serialises"),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(fnv(id.as_bytes()));
    // Final skill in [0, 1], a fixed function of env and row, so cells differ.
    let skill = (fnv(id.split('|').take(3).collect::<String>().as_bytes()) % 101) as f64 / 100.0;
    let cfg = &spec.config;
    let n = cfg.num_updates(cfg.frames);
    let batch = cfg.batch_size() as u64;
    let mut curve = Vec::with_capacity(n as usize);
    for u in 1..=n {
        if let Some(d) = delay {
            std::thread::sleep(d);
        }
        let p = skill * u as f64 / n as f64;
        let episodes = rng.gen_range(0..8u64);
        let wins = (0..episodes).filter(|_| rng.gen::<f64>() < p).count() as f64;
        let rate = (episodes > 0).then(|| wins / episodes as f64);
        let frames = u * batch;
        let secs = start.elapsed().as_secs_f64().max(1e-9);
        let s = UpdateStats {
            update: u,
            frames,
            episodes,
            env_return: rate.map(|r| 0.9 * r),
            success_rate: rate,
            episode_length: (episodes > 0).then(|| rng.gen_range(5.0..100.0)),
            reward_mean: rng.gen_range(-1.0..1.0),
            d_expert: spec.reward.map(|_| rng.gen_range(0.5..1.0)),
            d_learner: spec.reward.map(|_| rng.gen_range(0.0..0.5)),
            disc_accuracy_expert: spec.reward.map(|_| rng.gen()),
            disc_accuracy_learner: spec.reward.map(|_| rng.gen()),
            disc_loss: spec.reward.map(|_| rng.gen_range(0.0..1.4)),
            entropy: rng.gen_range(0.0..1.95),
            approx_kl: rng.gen_range(0.0..0.02),
            clipfrac: rng.gen_range(0.0..0.3),
            value_loss: rng.gen(),
            policy_loss: rng.gen_range(-0.1..0.1),
            explained_variance: Some(rng.gen_range(-1.0..1.0)),
            fps: frames as f64 / secs,
            reward_expert: spec.reward.map(|_| rng.gen_range(-1.0..1.0)),
            reward_learner: spec.reward.map(|_| rng.gen_range(-1.0..1.0)),
            real_frames: frames,
            padding_frames: 0,
        };
        on_update(&s);
        curve.push(s);
    }
    let evals = spec
        .eval_episodes
        .iter()
        .map(|&k| {
            let returns: Vec<f64> = (0..k)
                .map(|_| {
                    if rng.gen::<f64>() < skill {
                        rng.gen_range(0.5..1.0)
                    } else {
                        0.0
                    }
                })
                .collect();
            let successes = returns.iter().filter(|&&r| r > 0.0).count() as u64;
            Evaluation {
                episodes: k as u64,
                successes,
                success_rate: successes as f64 / k.max(1) as f64,
                mean_return: returns.iter().sum::<f64>() / k.max(1) as f64,
                returns,
            }
        })
        .collect();
    // No parameters: the stand-in has none, and `diagnose` refuses its runs.
    Ok(RunOutput {
        curve,
        evals,
        checkpoints: Vec::new(),
    })
}
