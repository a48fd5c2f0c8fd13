//! `rewardbias diagnose`: identical bytes on a second run, the oracle's D reproduces
//! `verify`'s row exactly, solves shared between checkpoints equal solves alone, a frozen
//! discriminator is attributed `biased` with a loop witness,
//! and bad input is a one-line error with nothing written.

use std::path::{Path, PathBuf};

use crate::binary::{rb, s, scratch};
use crate::common;
use num_rational::BigRational;
use num_traits::ToPrimitive;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::experiments::diagnose;
use rewardbias::experiments::run_files;
use rewardbias::gail::minigrid::{self, RunSpec};

use rewardbias::mdp::pairs::Pairs;
use rewardbias::pairsolve::chain::ChainModel;
use rewardbias::rational::Gamma;
use rewardbias::rewards::table::PairRewards;
use rewardbias::rewards::RewardFn;
use rewardbias::verify::{self, ExpertMode, Options};

/// A tiny real run written as `train -o` writes it.
fn train(dir: &Path, env: EnvKind, reward: RewardFn) -> PathBuf {
    let spec = RunSpec {
        env,
        variant: Variant::Paper,
        reward: Some(reward),
        seed: 1,
        config: common::tiny_config(4),
        demo_episodes: 10,
        eval_episodes: vec![2, 2],
    };
    let out = minigrid::run(&spec, |_| {}).unwrap();
    let d = dir.join(format!("{env}-{}", reward.name()));
    std::fs::create_dir_all(&d).unwrap();
    run_files::write_train_run(&d, &spec, &out).unwrap();
    d
}

#[test]
fn diagnose_twice_gives_identical_bytes_in_every_format() {
    let d = scratch("diag-twice");
    let a = train(&d, EnvKind::Empty, RewardFn::Neutral);
    let b = train(&d, EnvKind::DoorKey, RewardFn::Dac);
    for format in ["json", "csv", "table"] {
        let run = || {
            let o = rb(&["diagnose", s(&a), s(&b), "--format", format]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            o.stdout
        };
        let first = run();
        assert_eq!(first, run(), "{format}");
        assert!(!first.is_empty());
        if format == "table" {
            for l in String::from_utf8_lossy(&first).lines() {
                assert!(l.chars().count() <= 120, "over 120 columns: {l}");
            }
        }
    }
    let o = rb(&["diagnose", s(&a), "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let run = &v["runs"][0];
    assert_eq!(
        (run["env"].as_str(), run["reward"].as_str()),
        (Some("empty"), Some("neutral"))
    );
    assert_eq!(run["seed"], 1);
    let cps = run["checkpoints"].as_array().unwrap();
    assert_eq!(cps.len(), 3);
    for c in cps {
        for k in [
            "update",
            "frames",
            "optimum",
            "optimum_episode",
            "learner_success",
            "attribution",
        ] {
            assert!(c.get(k).is_some(), "{k}");
        }
        for k in ["success_min", "success_max", "outcomes"] {
            assert!(c["optimum"].get(k).is_some(), "{k}");
        }
    }
    assert_eq!(run["attribution"], cps[2]["attribution"]);
}

#[test]
fn the_oracles_d_gives_verifys_row_exactly() {
    let gamma = Gamma::parse("0.99").unwrap();
    for env in [EnvKind::Empty, EnvKind::DoorKey] {
        let spec = EnvSpec::new(env, Variant::Paper);
        let pairs = Pairs::build(spec);
        let prep = verify::prepare(spec, ExpertMode::First);
        let opts = Options::new(gamma.clone());
        // Any policy will do for the chain; the uniform one.
        let uniform = vec![1.0 / 7.0; pairs.n_pairs()];
        let chain = ChainModel::new(&pairs.next, 7, &pairs.initial_p).unwrap();
        // Every row with a finite oracle reward: the absorbing rows (`dac`, `dac-logit`) get
        // their absorbing reward from the one place diagnose decides it.
        for &row in RewardFn::all().iter().filter(|r| **r != RewardFn::Fairl) {
            let (pair, g) = verify::row_rewards(row, &opts).unwrap();
            let absorbing = verify::absorbing_reward(row, &pair, &opts);
            let want =
                verify::evaluate_infinite(&prep, &pair, &absorbing, &gamma, g, false).unwrap();
            let rewards = PairRewards::from_exact((0..pairs.n_pairs()).map(|id| {
                if pairs.first_expert((id / 7) as u32) == Some(id % 7) {
                    pair.expert.clone()
                } else {
                    pair.other.clone()
                }
            }));
            let absorbing = diagnose::row_absorbing(row, || absorbing.clone());
            assert_eq!(
                absorbing.is_some(),
                matches!(row, RewardFn::Dac | RewardFn::DacLogit),
                "{env} {row}"
            );
            let d = diagnose::diagnose_rewards(
                &pairs,
                &rewards,
                absorbing.as_ref(),
                &gamma,
                &chain,
                &uniform,
                true,
            )
            .unwrap();
            let opt = d.optimum;
            // Within the episode the canonical optimum cannot loop: it times out instead.
            let ep = d.optimum_episode.expect("asked for");
            assert_eq!(ep.outcomes.looping, 0.0);
            assert!(ep.success_min <= ep.success_max);
            let sum = ep.outcomes.success + ep.outcomes.failure + ep.outcomes.timeout;
            assert!((sum - 1.0).abs() < 1e-12, "{sum}");
            let f = |q: &BigRational| q.to_f64().unwrap();
            let ctx = format!("{env} {row}");
            assert_eq!(
                opt.success_min_exact,
                rewardbias::rational::format(&want.success_min),
                "{ctx}"
            );
            assert_eq!(
                opt.success_max_exact,
                rewardbias::rational::format(&want.success_max),
                "{ctx}"
            );
            assert_eq!(opt.outcomes.looping, f(&want.mix.looping), "{ctx}");
            assert_eq!(opt.outcomes.failure, f(&want.mix.failure), "{ctx}");
            assert_eq!(opt.outcomes.success, f(&want.mix.success), "{ctx}");
        }
    }
}

#[test]
fn a_frozen_discriminator_is_biased_with_a_loop_witness() {
    let d = scratch("diag-frozen");
    let run = train(&d, EnvKind::DoorKey, RewardFn::ConstPositive);
    let o = rb(&["diagnose", s(&run), "--format", "json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r = &v["runs"][0];
    assert_eq!(r["attribution"], "biased", "{r}");
    for c in r["checkpoints"].as_array().unwrap() {
        assert_eq!(c["attribution"], "biased");
        assert_eq!(c["optimum"]["success_max"], 0.0);
        assert_eq!(c["witness"]["end"], "loop");
        assert!(c["witness"]["cycle_start"].is_u64());
        // D = 0.5 exactly everywhere: the oracle's loop and the expert look alike.
        assert_eq!(c["d_expert"], 0.5);
    }
}

/// `diagnose` solves checkpoints whose rewards must coincide once (a frozen row's, equal
/// parameters); each must still get exactly what its own rewards give alone.
#[test]
fn shared_solves_equal_each_checkpoint_solved_alone() {
    let d = scratch("diag-shared");
    let gamma = Gamma::parse("0.99").unwrap();
    let spec = EnvSpec::new(EnvKind::DoorKey, Variant::Paper);
    let pairs = Pairs::build(spec);
    let map = rewardbias::gail::minigrid::FeatureMap::for_spec(spec);
    let features = map.features_of_all(&pairs.states);
    let chain = ChainModel::new(&pairs.next, 7, &pairs.initial_p).unwrap();
    let runs: Vec<(PathBuf, RewardFn)> =
        [RewardFn::Neutral, RewardFn::ConstPositive, RewardFn::Dac]
            .into_iter()
            .map(|r| (train(&d, EnvKind::DoorKey, r), r))
            .collect();
    // The neutral run twice: its checkpoints share their solves with their copies.
    let mut dirs: Vec<PathBuf> = runs.iter().map(|(p, _)| p.clone()).collect();
    dirs.push(runs[0].0.clone());
    let got = diagnose::diagnose(&dirs, &|_| {}).unwrap();
    assert_eq!(got.runs[0], got.runs[3]);
    for ((dir, row), report) in runs.iter().zip(&got.runs) {
        let (index, cps) = run_files::checkpoints::read(dir).unwrap();
        assert_eq!(cps.len(), report.checkpoints.len());
        for (c, rep) in cps.iter().zip(&report.checkpoints) {
            let (rewards, abs) =
                diagnose::learned_rewards(&features, c, *row, index.absorbing_input as u32, dir)
                    .unwrap();
            let policy = diagnose::learner_policy(&pairs, &features, c);
            let alone = diagnose::diagnose_rewards(
                &pairs,
                &rewards,
                abs.as_ref(),
                &gamma,
                &chain,
                &policy,
                true,
            )
            .unwrap();
            let ctx = format!("{row} update {}", rep.update);
            assert_eq!(rep.optimum, alone.optimum, "{ctx}");
            assert_eq!(rep.optimum_episode, alone.optimum_episode, "{ctx}");
            assert_eq!(rep.witness, alone.witness, "{ctx}");
        }
    }
}

#[test]
fn bad_input_is_one_line_and_writes_nothing() {
    let d = scratch("diag-bad");
    let good = train(&d, EnvKind::Empty, RewardFn::Neutral);
    let out = d.join("out.json");
    let check = |dir: &Path, needle: &str| {
        let o = rb(&["diagnose", s(dir), "--format", "json", "-o", s(&out)]);
        assert_eq!(o.status.code(), Some(2), "{needle}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(needle), "{e}");
        assert_eq!(e.trim().lines().count(), 1, "{e}");
        assert!(!out.exists());
    };
    // An older run: no checkpoints.
    let old = d.join("old");
    std::fs::create_dir_all(&old).unwrap();
    for f in ["done.json", "curve.csv", "eval.csv"] {
        std::fs::copy(good.join(f), old.join(f)).unwrap();
    }
    check(&old, "re-run it with this version");
    // Checkpoints over another feature count.
    let other = d.join("other");
    std::fs::create_dir_all(other.join("checkpoints")).unwrap();
    for f in ["done.json", "curve.csv", "eval.csv"] {
        std::fs::copy(good.join(f), other.join(f)).unwrap();
    }
    for e in std::fs::read_dir(good.join("checkpoints")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, other.join("checkpoints").join(p.file_name().unwrap())).unwrap();
    }
    let ip = other.join("checkpoints/index.json");
    let text = std::fs::read_to_string(&ip)
        .unwrap()
        .replace("\"n_features\": 171", "\"n_features\": 170");
    std::fs::write(&ip, text).unwrap();
    check(&other, "inputs");
    // Neither a run nor a reproduce output.
    check(&d.join("nothing-here"), "neither a finished run");
}

/// Every absorbing row trains with its absorbing state, and its checkpoints say so: the index
/// flag and the learned absorbing reward come from the row's own `absorbing()`.
#[test]
fn dac_logit_runs_carry_their_learned_absorbing_reward() {
    let d = scratch("diag-dac-logit");
    let run = train(&d, EnvKind::Empty, RewardFn::DacLogit);
    let (index, cps) = run_files::checkpoints::read(&run).unwrap();
    assert!(index.absorbing, "dac-logit trains with the absorbing state");
    let spec = EnvSpec::new(EnvKind::Empty, Variant::Paper);
    let pairs = Pairs::build(spec);
    let features =
        rewardbias::gail::minigrid::FeatureMap::for_spec(spec).features_of_all(&pairs.states);
    let last = cps.last().unwrap();
    let (_, abs) = diagnose::learned_rewards(
        &features,
        last,
        RewardFn::DacLogit,
        index.absorbing_input as u32,
        &run,
    )
    .unwrap();
    // The neutral reward of the absorbing input's best action, exactly as a double.
    let best = (0..7u8)
        .map(|a| last.discriminator.logit(&[index.absorbing_input as u32], a))
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(abs.unwrap().to_f64().unwrap(), best);
    // A non-absorbing row gets none.
    let (_, none) = diagnose::learned_rewards(
        &features,
        last,
        RewardFn::Neutral,
        index.absorbing_input as u32,
        &run,
    )
    .unwrap();
    assert!(none.is_none());
}

/// An index whose absorbing flag disagrees with its row (written before the fix) is refused
/// with the fix named, not diagnosed as another reward.
#[test]
fn an_index_that_disagrees_with_its_row_is_refused() {
    let d = scratch("diag-absorbing-flag");
    let run = train(&d, EnvKind::Empty, RewardFn::DacLogit);
    let ip = run.join("checkpoints").join("index.json");
    let text = std::fs::read_to_string(&ip).unwrap();
    assert!(text.contains("\"absorbing\": true"), "{text}");
    std::fs::write(
        &ip,
        text.replace("\"absorbing\": true", "\"absorbing\": false"),
    )
    .unwrap();
    let o = rb(&["diagnose", s(&run), "--format", "json"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(e.contains("absorbing") && e.contains("re-train"), "{e}");
}

fn learner(success: f64) -> diagnose::Learner {
    diagnose::Learner {
        success,
        failure: 1.0 - success,
        timeout: 0.0,
        error_bound: 0.0,
    }
}

fn episode(min: f64, max: f64) -> diagnose::Optimum {
    diagnose::Optimum {
        success_min: min,
        success_max: max,
        success_min_exact: String::new(),
        success_max_exact: String::new(),
        outcomes: diagnose::Outcomes {
            success: min,
            failure: 1.0 - min,
            looping: 0.0,
            timeout: 0.0,
        },
        guarantee: diagnose::GUARANTEE,
    }
}

#[test]
fn labels_have_a_margin_and_two_horizons() {
    use diagnose::labels::{self, MARGIN};
    assert_eq!(labels::SUCCEEDS_AT, 0.5 + MARGIN);
    assert_eq!(labels::FAILS_AT, 0.5 - MARGIN);
    // Successes within half a margin of 1/2 are mixed, for the learner and for the optimum.
    for x in [0.5 - MARGIN / 2.0, 0.5, 0.5 + MARGIN / 2.0] {
        let (opt, l, a) =
            diagnose::checkpoint_labels(&learner(0.9), Some(&episode(0.9, 0.9)), &learner(x));
        assert_eq!((opt, l, a), ("succeeds", "mixed", "mixed"), "{x}");
        let (opt, _, a) =
            diagnose::checkpoint_labels(&learner(x), Some(&episode(x, x)), &learner(0.9));
        assert_eq!((opt, a), ("mixed", "mixed"), "{x}");
    }
    // The stationary optimum loops within the step limit while the time-aware one succeeds.
    let (opt, _, a) =
        diagnose::checkpoint_labels(&learner(0.0), Some(&episode(1.0, 1.0)), &learner(1.0));
    assert_eq!((opt, a), ("horizon-dependent", "horizon-dependent"));
    let (opt, _, a) =
        diagnose::checkpoint_labels(&learner(1.0), Some(&episode(0.0, 0.2)), &learner(0.0));
    assert_eq!((opt, a), ("horizon-dependent", "horizon-dependent"));
    // The time-aware optimum succeeds only if its worst optimal policy does.
    let (opt, _, _) =
        diagnose::checkpoint_labels(&learner(0.0), Some(&episode(0.0, 1.0)), &learner(0.0));
    assert_eq!(opt, "fails");
    // Both horizons agree: the verdict is about the reward.
    let cases = [
        (0.0, 0.0, "biased"),
        (1.0, 0.0, "optimisation"),
        (0.0, 1.0, "not-converged"),
        (1.0, 1.0, "ok"),
    ];
    for (o, l, want) in cases {
        let (_, _, a) = diagnose::checkpoint_labels(&learner(o), Some(&episode(o, o)), &learner(l));
        assert_eq!(a, want);
    }
    // A run is summarised over the second half of its checkpoints; a label needs a majority.
    let (l, shares) = labels::summary(&["biased", "biased", "ok", "ok", "ok"]);
    assert_eq!(l, "ok");
    assert_eq!(shares["ok"], 1.0);
    let (l, shares) =
        labels::summary(&["ok", "ok", "ok", "biased", "ok", "biased", "ok", "biased"]);
    assert_eq!(l, "mixed");
    assert_eq!((shares["ok"], shares["biased"]), (0.5, 0.5));
}

/// The loop statistic by hand: a discriminator that ignores the state (biases only) pays
/// the same reward r on every pair, so the cycle's mean is r, running it forever is worth
/// r / (1 - gamma), and the expert's path of K steps from the start r (1 - gamma^K) / (1 - gamma).
#[test]
fn the_loop_statistic_matches_a_hand_computation() {
    let gamma = Gamma::parse("0.99").unwrap();
    let g = 0.99f64;
    let spec = EnvSpec::new(EnvKind::Empty, Variant::Paper);
    let pairs = Pairs::build(spec);
    let features =
        rewardbias::gail::minigrid::FeatureMap::for_spec(spec).features_of_all(&pairs.states);
    let n_inputs = rewardbias::gail::minigrid::FeatureMap::for_spec(spec).n_features() + 1;
    let witness = diagnose::oracle_loop(&pairs, RewardFn::Positive, &gamma)
        .unwrap()
        .expect("the positive oracle loops on Empty");
    let mut disc = rewardbias::gail::discriminator::Discriminator::new(n_inputs);
    let h = -0.7;
    let nb = disc.params.len();
    for b in &mut disc.params[nb - 7..] {
        *b = h;
    }
    let c = rewardbias::gail::minigrid::Checkpoint {
        update: 0,
        policy: rewardbias::gail::policy::LinearPolicy::new(n_inputs),
        discriminator: disc,
    };
    for row in [RewardFn::Positive, RewardFn::Neutral, RewardFn::Negative] {
        let r = row.from_logit(h);
        let got = diagnose::loop_reward(&c, &pairs, &features, row, &witness, g, None);
        let len = witness.actions.len() - witness.cycle_start;
        assert_eq!(got.cycle_length, len);
        assert!((got.mean_per_step - r).abs() < 1e-12, "{row}");
        assert!((got.cycle_value - r / (1.0 - g)).abs() < 1e-9, "{row}");
        assert!((got.witness_value - r / (1.0 - g)).abs() < 1e-9, "{row}");
        // The expert's path from the witness's start, counted here step by step.
        let mut k = 0;
        let mut st = got.start;
        loop {
            let a = pairs.first_expert(st).unwrap();
            k += 1;
            match pairs.next[Pairs::pair_id(st, a)] {
                rewardbias::mdp::Transition::State(j) => st = j,
                _ => break,
            }
        }
        let want = r * (1.0 - g.powi(k)) / (1.0 - g);
        assert!(
            (got.expert_value - want).abs() < 1e-9,
            "{row}: {} vs {want}",
            got.expert_value
        );
        // An absorbing reward b per step adds gamma^K b / (1 - gamma).
        let b = 0.25;
        let with = diagnose::loop_reward(&c, &pairs, &features, row, &witness, g, Some(b));
        let want = want + g.powi(k) * b / (1.0 - g);
        assert!((with.expert_value - want).abs() < 1e-9, "{row}");
    }
    // D on and off the support: sigmoid(h) everywhere.
    let support = diagnose::occupancy_support(&pairs);
    let d = diagnose::d_stats(&c, &pairs, &features, &support);
    let want = 1.0 / (1.0 + (0.7f64).exp());
    assert!((d.support - want).abs() < 1e-12 && (d.off_support - want).abs() < 1e-12);
    assert!(support.iter().any(|&b| b) && support.iter().any(|&b| !b));
}
