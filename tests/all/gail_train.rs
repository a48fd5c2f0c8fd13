//! End-to-end tests of the training loop on the toy grid: it learns (env reward and GAIL),
//! it is bit-deterministic across rayon thread counts, the frozen discriminator gives
//! D = 0.5 exactly, the DAC wrapper pads episodes, and the config is the protocol's.

use clap::Parser;
use rewardbias::gail::{
    evaluate, train, Demos, GailConfig, GailError, GailReward, LearnEnv, RewardSpec, UpdateStats,
};
use rewardbias::testing::toy::ToyGrid;

fn small_cfg(frames: u64) -> GailConfig {
    GailConfig {
        frames,
        num_envs: 8,
        num_steps: 256,
        num_minibatches: 8,
        disc_steps: 8,
        disc_batch_size: 256,
        ..GailConfig::default()
    }
}

fn toy() -> ToyGrid {
    ToyGrid::new(5, 3, 30, 8, 6)
}

fn softplus(h: f64) -> f64 {
    h.max(0.0) + (-h.abs()).exp().ln_1p()
}
fn neutral(h: f64) -> f64 {
    h
}

fn gail(from_logit: &(dyn Fn(f64) -> f64 + Sync), frozen: bool, absorbing: bool) -> RewardSpec<'_> {
    RewardSpec::Gail(GailReward {
        from_logit,
        frozen,
        absorbing,
    })
}

fn without_fps(stats: &[UpdateStats]) -> Vec<UpdateStats> {
    stats
        .iter()
        .map(|s| UpdateStats {
            fps: 0.0,
            ..s.clone()
        })
        .collect()
}

#[test]
fn ppo_learns_toy_grid_from_env_reward() {
    let res = train(&small_cfg(250_000), toy, RewardSpec::Env, &Demos::new(), 3).unwrap();
    let ev = evaluate(&res.policy, &mut toy(), 500, 11);
    assert!(ev.success_rate > 0.9, "success {}", ev.success_rate);
    let first = &res.stats[0];
    let last = res.stats.last().unwrap();
    assert!(last.env_return.unwrap() > first.env_return.unwrap());
    assert!(last.d_expert.is_none() && last.disc_loss.is_none());
}

#[test]
fn gail_neutral_learns_toy_grid_from_expert_demos() {
    let demos = toy().expert_demos(200, 1000);
    let res = train(
        &small_cfg(250_000),
        toy,
        gail(&neutral, false, false),
        &demos,
        4,
    )
    .unwrap();
    let ev = evaluate(&res.policy, &mut toy(), 500, 12);
    assert!(ev.success_rate > 0.9, "success {}", ev.success_rate);
    let last = res.stats.last().unwrap();
    assert!(last.disc_loss.is_some() && last.d_expert.is_some());
}

#[test]
fn same_seed_is_bit_identical_with_one_and_two_threads() {
    let demos = toy().expert_demos(50, 7);
    for (frozen, absorbing) in [(false, false), (false, true)] {
        let run = |threads| {
            crate::common::on_threads(threads, || {
                train(
                    &small_cfg(20_000),
                    toy,
                    gail(&softplus, frozen, absorbing),
                    &demos,
                    9,
                )
                .unwrap()
            })
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(without_fps(&a.stats), without_fps(&b.stats));
        assert_eq!(a.policy, b.policy);
        assert_eq!(a.discriminator, b.discriminator);
    }
    let env_runs: Vec<_> = [1, 2]
        .into_iter()
        .map(|t| {
            crate::common::on_threads(t, || {
                train(&small_cfg(20_000), toy, RewardSpec::Env, &Demos::new(), 9).unwrap()
            })
        })
        .collect();
    assert_eq!(
        without_fps(&env_runs[0].stats),
        without_fps(&env_runs[1].stats)
    );
    // And a different seed gives a different run.
    let other = train(&small_cfg(20_000), toy, RewardSpec::Env, &Demos::new(), 10).unwrap();
    assert_ne!(other.policy, env_runs[0].policy);
}

#[test]
fn frozen_discriminator_gives_d_one_half_exactly() {
    let demos = toy().expert_demos(20, 3);
    for absorbing in [false, true] {
        let res = train(
            &small_cfg(10_000),
            toy,
            gail(&softplus, true, absorbing),
            &demos,
            5,
        )
        .unwrap();
        assert!(res.discriminator.params.iter().all(|&p| p == 0.0));
        for s in &res.stats {
            assert_eq!(s.d_expert, Some(0.5));
            assert_eq!(s.d_learner, Some(0.5));
            assert_eq!(s.disc_accuracy_expert, Some(0.5));
            assert_eq!(s.disc_accuracy_learner, Some(0.5));
            assert_eq!(s.disc_loss, None);
            // -log 0.5 on every step.
            assert!((s.reward_mean - std::f64::consts::LN_2).abs() < 1e-12);
        }
    }
}

#[test]
fn dac_pads_demos_and_learns_the_absorbing_reward() {
    let mut env = toy();
    let demos = env.expert_demos(10, 0);
    let absorbing = env.n_features() as u32;
    let mut rng = rand::SeedableRng::seed_from_u64(0);
    let rng: &mut rand_chacha::ChaCha8Rng = &mut rng;
    let padded = demos.padded_with_absorbing(absorbing, env.max_steps(), rng);
    assert_eq!(padded.n_episodes(), 10);
    for k in 0..10 {
        let (orig, pad) = (demos.episode(k), padded.episode(k));
        assert_eq!(pad.len(), env.max_steps() as usize);
        for (i, j) in orig.clone().zip(pad.clone()) {
            assert_eq!(
                (demos.features(i), demos.action(i)),
                (padded.features(j), padded.action(j))
            );
        }
        for j in pad.start + orig.len()..pad.end {
            assert_eq!(padded.features(j), &[absorbing]);
        }
    }
    // A DAC run trains the absorbing rows of the discriminator (learner episodes are padded too).
    let res = train(
        &small_cfg(20_000),
        toy,
        gail(&softplus, false, true),
        &demos,
        2,
    )
    .unwrap();
    let row = absorbing as usize * 7;
    assert!(res.discriminator.params[row..row + 7]
        .iter()
        .any(|&w| w != 0.0));
    let plain = train(
        &small_cfg(20_000),
        toy,
        gail(&softplus, false, false),
        &demos,
        2,
    )
    .unwrap();
    assert!(plain.discriminator.params[row..row + 7]
        .iter()
        .all(|&w| w == 0.0));
}

#[test]
fn bad_inputs_are_errors() {
    let empty = train(
        &small_cfg(1),
        toy,
        gail(&neutral, false, false),
        &Demos::new(),
        0,
    );
    assert_eq!(empty.err(), Some(GailError::EmptyDemos));
    let bad = Demos::from_episodes(&[vec![(vec![0u32, 9999], 1u8)]]);
    let err = train(&small_cfg(1), toy, gail(&neutral, false, false), &bad, 0).err();
    assert!(matches!(
        err,
        Some(GailError::FeatureOutOfRange { index: 9999, .. })
    ));
    let cfg = GailConfig {
        num_minibatches: 7,
        ..small_cfg(1)
    };
    assert!(matches!(
        train(&cfg, toy, RewardSpec::Env, &Demos::new(), 0).err(),
        Some(GailError::InvalidConfig(_))
    ));
}

#[test]
fn evaluate_is_seeded() {
    let res = train(&small_cfg(10_000), toy, RewardSpec::Env, &Demos::new(), 1).unwrap();
    let a = evaluate(&res.policy, &mut toy(), 50, 3);
    let b = evaluate(&res.policy, &mut toy(), 50, 3);
    assert_eq!(a, b);
    assert_eq!(a.returns.len(), 50);
    assert_eq!(
        a.successes,
        a.returns.iter().filter(|&&r| r > 0.0).count() as u64
    );
}

#[test]
fn config_defaults_are_the_protocol_values() {
    let c = GailConfig::default();
    assert_eq!(
        (c.num_envs, c.num_steps, c.batch_size(), c.minibatch_size()),
        (8, 2048, 16384, 512)
    );
    assert_eq!(
        (c.learning_rate, c.adam_eps, c.gamma, c.gae_lambda),
        (3e-4, 1e-5, 0.99, 0.95)
    );
    assert_eq!(
        (c.update_epochs, c.num_minibatches, c.clip_coef, c.vf_coef),
        (10, 32, 0.2, 0.5)
    );
    assert_eq!(
        (c.ent_coef, c.max_grad_norm, c.norm_adv, c.clip_vloss),
        (0.0, 0.5, true, true)
    );
    assert_eq!(
        (c.disc_learning_rate, c.disc_steps, c.disc_batch_size),
        (1e-3, 32, 512)
    );
    assert!(!c.anneal_lr);
    assert_eq!(c.num_updates(200_000), 12);
    assert_eq!(c.num_updates(1), 1);

    // serde: missing keys take the defaults, unknown keys are errors, round trip is exact.
    let parsed: GailConfig = toml::from_str("num_steps = 128\nent_coef = 0.01").unwrap();
    assert_eq!(
        parsed,
        GailConfig {
            num_steps: 128,
            ent_coef: 0.01,
            ..GailConfig::default()
        }
    );
    let err = toml::from_str::<GailConfig>("num_step = 128")
        .unwrap_err()
        .to_string();
    assert!(err.contains("num_step"), "{err}");
    let back: GailConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);

    // clap: the same struct parses flags.
    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        cfg: GailConfig,
    }
    let cli = Cli::parse_from([
        "x",
        "--num-envs",
        "4",
        "--norm-adv",
        "false",
        "--frames",
        "1000",
    ]);
    assert_eq!(
        cli.cfg,
        GailConfig {
            num_envs: 4,
            norm_adv: false,
            frames: 1000,
            ..GailConfig::default()
        }
    );
}

#[test]
fn stats_serialise_as_one_flat_csv_row() {
    let res = train(&small_cfg(4096), toy, RewardSpec::Env, &Demos::new(), 1).unwrap();
    let mut w = csv::Writer::from_writer(Vec::new());
    for s in &res.stats {
        w.serialize(s).unwrap();
    }
    let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.starts_with("update,frames,episodes,env_return,success_rate"));
    assert!(header.ends_with(
        "explained_variance,fps,reward_expert,reward_learner,real_frames,padding_frames"
    ));
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let back: Vec<UpdateStats> = r.deserialize().map(Result::unwrap).collect();
    assert_eq!(without_fps(&back), without_fps(&res.stats));
}
