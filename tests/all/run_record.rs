//! A run's record and checkpoints: bit-exact checkpoint reload, the provenance fields of
//! `done.json`, `report` refusing a stand-in runner's runs and still reading runs older than
//! the provenance fields.

use std::path::{Path, PathBuf};

use crate::binary::{self, fails_with, rb, s, scratch};
use crate::common;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rewardbias::envs::{EnvKind, Variant};
use rewardbias::experiments::run_files::{self, checkpoints};
use rewardbias::gail::minigrid::{self, Checkpoint, RunSpec};
use rewardbias::gail::{Discriminator, LinearPolicy};
use rewardbias::rewards::RewardFn;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn checkpoint_bytes_reload_bit_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n_inputs = 40;
    let mut policy = LinearPolicy::new(n_inputs);
    let mut disc = Discriminator::new(n_inputs);
    // Arbitrary bit patterns (subnormals, -0.0, huge), with some all-zero rows left out.
    for (i, w) in policy.params_mut().iter_mut().enumerate() {
        if (i / 8) % 3 != 0 {
            *w = f64::from_bits(
                rng.gen::<u64>() & !(0x7ff << 52) | (rng.gen_range(0..0x7ffu64) << 52),
            );
        }
    }
    policy.params_mut()[8 * 3] = -0.0;
    for (i, w) in disc.params.iter_mut().enumerate() {
        if (i / 7) % 2 == 0 {
            *w = rng.gen_range(-1e3..1e3);
        }
    }
    let c = Checkpoint {
        update: 12,
        policy,
        discriminator: disc,
    };
    let x = Path::new("x.bin");
    let bytes = checkpoints::encode(&c, None);
    let back = checkpoints::decode(&bytes, n_inputs, None, x).unwrap();
    assert_eq!(back.update, 12);
    assert_eq!(bits(back.policy.params()), bits(c.policy.params()));
    assert_eq!(
        bits(&back.discriminator.params),
        bits(&c.discriminator.params)
    );
    // Stored against a base: every weight of the next checkpoint perturbed in its low bits,
    // some flipped in sign, some set to zero.
    let mut next = c.clone();
    next.update = 13;
    for (i, w) in next.policy.params_mut().iter_mut().enumerate() {
        *w = match i % 5 {
            0 => -*w,
            1 => 0.0,
            _ => f64::from_bits(w.to_bits() ^ rng.gen_range(0..1u64 << 20)),
        };
    }
    for w in &mut next.discriminator.params {
        *w += 1e-9;
    }
    let delta = checkpoints::encode(&next, Some(&c));
    let back = checkpoints::decode(&delta, n_inputs, Some(&c), x).unwrap();
    assert_eq!(back.update, 13);
    assert_eq!(bits(back.policy.params()), bits(next.policy.params()));
    assert_eq!(
        bits(&back.discriminator.params),
        bits(&next.discriminator.params)
    );
    // Read against another base (or none) it is refused, naming both.
    let e = checkpoints::decode(&delta, n_inputs, None, x).unwrap_err();
    assert!(
        e.to_string().contains("update 12") && e.to_string().contains("none"),
        "{e}"
    );
    // Another input count, a truncated file and a foreign file are one-line errors.
    let e = checkpoints::decode(&bytes, n_inputs + 1, None, x).unwrap_err();
    assert!(e.to_string().contains("inputs"), "{e}");
    assert!(checkpoints::decode(&bytes[..bytes.len() - 3], n_inputs, None, x).is_err());
    assert!(checkpoints::decode(b"not a checkpoint", n_inputs, None, x).is_err());
}

/// Format 1 (standalone sparse rows of raw doubles, written before format 2) still reads.
#[test]
fn a_format_1_checkpoint_still_reads() {
    let n_inputs = 3;
    let mut b = b"RBCKPT01".to_vec();
    b.extend_from_slice(&6u64.to_le_bytes());
    b.extend_from_slice(&(n_inputs as u32).to_le_bytes());
    // One policy row (row 1) and one discriminator row (row 3, the biases).
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&1u32.to_le_bytes());
    for k in 0..8 {
        b.extend_from_slice(&(k as f64 + 0.5).to_le_bytes());
    }
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&3u32.to_le_bytes());
    for k in 0..7 {
        b.extend_from_slice(&(-(k as f64)).to_le_bytes());
    }
    let c = checkpoints::decode(&b, n_inputs, None, Path::new("old.bin")).unwrap();
    assert_eq!(c.update, 6);
    assert_eq!(c.policy.params()[8 + 2], 2.5);
    assert_eq!(c.policy.params()[0], 0.0);
    assert_eq!(c.discriminator.params[3 * 7 + 6], -6.0);
    b.push(0);
    let e = checkpoints::decode(&b, n_inputs, None, Path::new("old.bin")).unwrap_err();
    assert!(
        e.to_string().contains("after the discriminator rows"),
        "{e}"
    );
}

fn tiny(env: EnvKind, reward: Option<RewardFn>) -> RunSpec {
    RunSpec {
        env,
        variant: Variant::Paper,
        reward,
        seed: 3,
        config: common::tiny_config(5),
        demo_episodes: 10,
        eval_episodes: vec![2, 3],
    }
}

#[test]
fn a_train_run_writes_its_record_and_checkpoints_that_reload_bit_exactly() {
    let spec = tiny(EnvKind::Empty, Some(RewardFn::Dac));
    let out = minigrid::run(&spec, |_| {}).unwrap();
    // Updates 0, floor(5/2) = 2 and 5.
    let updates: Vec<u64> = out.checkpoints.iter().map(|c| c.update).collect();
    assert_eq!(updates, vec![0, 2, 5]);
    assert_eq!(minigrid::checkpoint_updates(5, 2), vec![0, 2, 5]);
    assert_eq!(minigrid::checkpoint_updates(3, 10), vec![0, 1, 2, 3]);
    let dir = scratch("record-train");
    run_files::write_train_run(&dir, &spec, &out).unwrap();
    let (idx, back) = checkpoints::read(&dir).unwrap();
    assert_eq!(
        (idx.env.as_str(), idx.reward.name(), idx.absorbing),
        ("empty", "dac", true)
    );
    assert_eq!(idx.n_features + 1, out.checkpoints[0].policy.n_inputs());
    for (a, b) in out.checkpoints.iter().zip(&back) {
        assert_eq!(a.update, b.update);
        assert_eq!(bits(a.policy.params()), bits(b.policy.params()));
        assert_eq!(bits(&a.discriminator.params), bits(&b.discriminator.params));
    }
    // The last checkpoint is the trained discriminator, not the zero one.
    assert!(back
        .last()
        .unwrap()
        .discriminator
        .params
        .iter()
        .any(|&w| w != 0.0));
    // DAC: real and padding frames add up to the frames, and the index repeats them.
    let last = out.curve.last().unwrap();
    assert_eq!(last.real_frames + last.padding_frames, last.frames);
    assert_eq!(
        idx.checkpoints.last().unwrap().real_frames,
        last.real_frames
    );
    assert!(last.reward_expert.is_some() && last.reward_learner == Some(last.reward_mean));

    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("done.json")).unwrap()).unwrap();
    assert_eq!(rec["runner"], "gail");
    assert_eq!(rec["version"], env!("CARGO_PKG_VERSION"));
    let commit = rec["commit"].as_str().unwrap();
    assert!(
        commit == "unknown"
            || (commit.len() == 40 && commit.bytes().all(|b| b.is_ascii_hexdigit())),
        "{commit}"
    );
    assert_eq!(commit, run_files::COMMIT);
}

#[test]
fn an_env_reward_run_has_no_padding_and_no_gail_rewards() {
    let out = minigrid::run(&tiny(EnvKind::Empty, None), |_| {}).unwrap();
    for u in &out.curve {
        assert_eq!((u.real_frames, u.padding_frames), (u.frames, 0));
        assert_eq!((u.reward_expert, u.reward_learner), (None, None));
    }
}

fn smoke_one_row(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(format!(
        "{}/scenarios/smoke.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let start = text.find("rewards = [").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let text = format!("{}rewards = [\"neutral\"]{}", &text[..start], &text[end..]);
    let p = dir.join("one.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn report_refuses_a_stand_in_runner_and_reads_older_records() {
    let d = scratch("record-fake");
    let scen = smoke_one_row(&d);
    let out = d.join("out");
    let o = rb(&[
        "reproduce",
        s(&scen),
        "-o",
        s(&out),
        "--fake-runner",
        "--jobs",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let results = out.join("RESULTS.md");
    let err = fails_with(&binary::report(&out, &results), 2, "`fake` runner");
    assert!(err.contains("done.json"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    // The same runs as an older version of the real learner wrote them: no version, no
    // commit. The report reads them and says the commit is unknown.
    let runs = out.join("runs");
    let mut dones = Vec::new();
    for env in std::fs::read_dir(&runs).unwrap() {
        let p = env
            .unwrap()
            .path()
            .join("neutral")
            .join("seed1")
            .join("done.json");
        dones.push(p);
    }
    for (k, p) in dones.iter().enumerate() {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        let m = v.as_object_mut().unwrap();
        m.insert("runner".into(), "gail".into());
        m.remove("version");
        if k == 0 {
            m.remove("commit");
        } else {
            m.insert("commit".into(), "abc".into());
        }
        std::fs::write(p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    }
    let r = binary::report(&out, &results);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let md = std::fs::read_to_string(&results).unwrap();
    assert!(
        md.contains("`unknown` (1 run)") && md.contains("`abc` (4 runs)"),
        "{md}"
    );
    assert!(md.contains("different commits"));
    assert!(String::from_utf8_lossy(&r.stderr).contains("different commits"));
}

/// Every committed run's `done.json` and checkpoint index read into their types and written
/// back give the same bytes: the record types own these formats, legacy spellings included.
#[test]
fn committed_run_files_round_trip_byte_for_byte() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    let mut seen = (0, 0, 0);
    let mut stack = vec![root];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let name = p.file_name().unwrap().to_str().unwrap();
            if name != "done.json" && name != "index.json" {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            if name == "done.json" {
                let rec: run_files::RunRecord = serde_json::from_str(&text).unwrap();
                assert_eq!(rec.to_json(), text, "{}", p.display());
                seen.0 += 1;
                if rec.run.reward == rewardbias::experiments::Row::EnvReward {
                    assert!(text.contains("\"reward\": \"env-reward\""));
                    seen.1 += 1;
                }
            } else if name == "index.json" {
                let idx: checkpoints::CheckpointIndex = serde_json::from_str(&text).unwrap();
                let again = serde_json::to_string_pretty(&idx).unwrap() + "\n";
                assert_eq!(again, text, "{}", p.display());
                seen.2 += 1;
            }
        }
    }
    assert!(seen.0 > 100 && seen.1 > 10 && seen.2 > 100, "{seen:?}");
}

/// `config.toml` spells the baseline `env` and the hyperparameters `[train]`; `done.json`
/// spells them `env-reward` and `config`: one settings type, both read back to it.
#[test]
fn config_toml_keeps_its_own_spelling() {
    use rewardbias::experiments::Row;
    let spec = tiny(EnvKind::Empty, None);
    let settings = run_files::RunSettings::of(&spec);
    assert_eq!(settings.reward, Row::EnvReward);
    let toml = settings.to_toml();
    assert!(
        toml.contains("reward = \"env\"") && toml.contains("[train]"),
        "{toml}"
    );
    assert!(!toml.contains("env-reward"), "{toml}");
    assert_eq!(run_files::RunSettings::from_toml(&toml).unwrap(), settings);
    let json = run_files::RunRecord::new("gail", &spec).to_json();
    assert!(json.contains("\"reward\": \"env-reward\"") && json.contains("\"config\": {"));
    let rec: run_files::RunRecord = serde_json::from_str(&json).unwrap();
    assert_eq!(rec.run, settings);
    assert_eq!(Row::from_config_name("env"), Ok(Row::EnvReward));
    assert_eq!(Row::from_config_name("dac"), Ok(Row::Gail(RewardFn::Dac)));
    assert!(Row::from_config_name("env-reward").is_err());
    // The learner's gamma as the decimal it was given: 0.99 is 99/100 exactly.
    let g = settings.gamma(Path::new("run")).unwrap();
    assert_eq!(g.to_string(), "99/100");
}
