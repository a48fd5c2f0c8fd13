//! `gail::minigrid::run`: deterministic for a seed, the documented outputs, the reward rows
//! wired as protocol §3 says, and the sanity baseline on Empty.

use rewardbias::envs::{EnvKind, Variant};
use rewardbias::error::Error;
use rewardbias::experiments::run_files as output;
use rewardbias::gail::minigrid::{self, RunOutput, RunSpec};
use rewardbias::gail::{GailConfig, UpdateStats};
use rewardbias::rewards::RewardFn;

fn tiny(env: EnvKind, reward: Option<RewardFn>, seed: u64) -> RunSpec {
    RunSpec {
        env,
        variant: Variant::Paper,
        reward,
        seed,
        config: GailConfig {
            frames: 3 * 2 * 256,
            num_envs: 2,
            num_steps: 256,
            num_minibatches: 4,
            update_epochs: 2,
            disc_steps: 4,
            disc_batch_size: 128,
            ..GailConfig::default()
        },
        demo_episodes: 50,
        eval_episodes: vec![5, 30],
    }
}

fn curve_without_fps(out: &RunOutput) -> Vec<UpdateStats> {
    out.curve
        .iter()
        .map(|s| UpdateStats {
            fps: 0.0,
            ..s.clone()
        })
        .collect()
}

#[test]
fn same_seed_same_curve_and_evaluations() {
    for (env, reward) in [
        (EnvKind::DoorKey, Some(RewardFn::Neutral)),
        (EnvKind::RedBlueDoors, Some(RewardFn::Dac)),
        (EnvKind::GoToDoor, None),
    ] {
        let a = minigrid::run(&tiny(env, reward, 3), |_| {}).unwrap();
        let b = minigrid::run(&tiny(env, reward, 3), |_| {}).unwrap();
        let c = minigrid::run(&tiny(env, reward, 4), |_| {}).unwrap();
        assert_eq!(curve_without_fps(&a), curve_without_fps(&b), "{env}");
        assert_eq!(a.evals, b.evals, "{env}");
        assert_eq!(output::curve_csv(&a.curve), output::curve_csv(&b.curve));
        assert_ne!(
            curve_without_fps(&a),
            curve_without_fps(&c),
            "{env}: seed ignored"
        );
    }
}

#[test]
fn outputs_have_the_documented_shape() {
    let spec = tiny(EnvKind::Empty, Some(RewardFn::Negative), 1);
    let mut seen = 0;
    let out = minigrid::run(&spec, |s| {
        seen += 1;
        assert_eq!(s.update, seen);
    })
    .unwrap();
    assert_eq!(out.curve.len(), 3);
    assert_eq!(seen, 3);
    assert_eq!(out.curve[2].frames, 3 * 512);
    assert!(out
        .curve
        .iter()
        .all(|s| s.d_expert.is_some() && s.disc_loss.is_some()));
    assert_eq!(out.evals.len(), 2);
    assert_eq!((out.evals[0].episodes, out.evals[1].episodes), (5, 30));
    assert_eq!(out.evals[1].returns.len(), 30);

    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("learn_run_out");
    output::write_train_run(&dir, &spec, &out).unwrap();
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let curve = read("curve.csv");
    let header: Vec<&str> = curve.lines().next().unwrap().split(',').collect();
    assert_eq!(header, output::CURVE_COLUMNS.to_vec());
    assert!(!header.contains(&"fps"));
    assert_eq!(curve.lines().count(), 4);
    assert!(curve.lines().skip(1).all(|l| l.split(',').count() == 22));
    assert_eq!(read("timing.csv").lines().next(), Some("update,frames,fps"));
    let eval = read("eval.csv");
    assert_eq!(
        eval.lines().next(),
        Some("eval,episodes,successes,success_rate,mean_return,std_return")
    );
    assert_eq!(eval.lines().count(), 3);
    let cfg = output::RunSettings::from_toml(&read("config.toml")).unwrap();
    assert_eq!(cfg, output::RunSettings::of(&spec));
    assert_eq!(
        (cfg.env.as_str(), cfg.reward.config_name()),
        ("empty", "negative")
    );
}

#[test]
fn reward_rows_are_wired_as_the_protocol_says() {
    // Env reward: no discriminator columns.
    let env = minigrid::run(&tiny(EnvKind::Empty, None, 1), |_| {}).unwrap();
    assert!(env
        .curve
        .iter()
        .all(|s| s.d_expert.is_none() && s.disc_loss.is_none()));
    // Constant rows: frozen zero discriminator, D = 0.5 and reward +-log 2 exactly.
    for (r, sign) in [
        (RewardFn::ConstPositive, 1.0),
        (RewardFn::ConstNegative, -1.0),
    ] {
        let out = minigrid::run(&tiny(EnvKind::Empty, Some(r), 1), |_| {}).unwrap();
        for s in &out.curve {
            assert_eq!(s.d_expert, Some(0.5));
            assert_eq!(s.d_learner, Some(0.5));
            assert_eq!(s.disc_loss, None);
            assert!((s.reward_mean - sign * std::f64::consts::LN_2).abs() < 1e-12);
        }
    }
    // DAC pads episodes: frames count every padded step, and the discriminator trains.
    let dac = minigrid::run(&tiny(EnvKind::Empty, Some(RewardFn::Dac), 1), |_| {}).unwrap();
    assert!(dac.curve.iter().all(|s| s.disc_loss.is_some()));
    // GAIL without demonstrations is a usage error.
    let mut bad = tiny(EnvKind::Empty, Some(RewardFn::Neutral), 1);
    bad.demo_episodes = 0;
    assert!(matches!(minigrid::run(&bad, |_| {}), Err(Error::Usage(_))));
    let mut bad = tiny(EnvKind::Empty, None, 1);
    bad.config.num_minibatches = 7;
    assert!(matches!(minigrid::run(&bad, |_| {}), Err(Error::Usage(_))));
}

/// PPO on the env reward with the protocol's hyperparameters solves Empty within its paper
/// budget (2e5 frames), and GAIL with the neutral reward learns it from the expert.
#[test]
fn empty_is_learned_within_the_paper_budget() {
    for reward in [None, Some(RewardFn::Neutral)] {
        let spec = RunSpec {
            env: EnvKind::Empty,
            variant: Variant::Paper,
            reward,
            seed: 1,
            config: GailConfig {
                frames: minigrid::paper_frames(EnvKind::Empty),
                ..GailConfig::default()
            },
            demo_episodes: 1000,
            eval_episodes: vec![200],
        };
        let out = minigrid::run(&spec, |_| {}).unwrap();
        assert!(
            out.evals[0].success_rate >= 0.9,
            "{reward:?}: success {}",
            out.evals[0].success_rate
        );
    }
}

#[test]
fn demo_training_and_evaluation_seeds_are_disjoint() {
    use minigrid::demos::DEMO_SEED_BASE;
    use minigrid::SeedUse;
    for x in [0u64, 1, 12345, u64::MAX / 3, u64::MAX] {
        let (t, e) = (SeedUse::Train.reset_seed(x), SeedUse::Eval.reset_seed(x));
        assert!((1 << 63..3 << 62).contains(&t), "{t}");
        assert!(e >= 3 << 62, "{e}");
    }
    // Checked when the test compiles: the demo seeds stay below the train streams.
    const _: () = assert!(DEMO_SEED_BASE + 1_000_000_000 < 1 << 63);
    let seeds: std::collections::HashSet<u64> = (0..10)
        .flat_map(|s| (0..3).map(move |k| minigrid::eval_seed(s, k)))
        .collect();
    assert_eq!(seeds.len(), 30);
}
