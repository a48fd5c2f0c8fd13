//! Expert demonstrations: the exact shortest-path planner's episodes, as JSON Lines and as
//! the learner's [`Demos`].
//!
//! # Expert
//! [`crate::mdp::expert::shortest_actions`]: a shortest path to success (the env reward
//! `1 - 0.9 t / T` is maximal exactly there), ties broken towards the lowest-index action at
//! every step (`--expert first`). Episode `i` of a set starts from `reset(seed)` with
//! `seed = DEMO_SEED_BASE + i` = 1,000,000 + i; a seed whose layout cannot reach success would
//! be skipped (none of the five tasks has one), so a set of n episodes is seeds
//! 1,000,000 ..= 1,000,000 + n - 1. Training and evaluation layouts are drawn from seeds with
//! the top bit set (see [`super::SeedUse`]), so the two never share a seed.
//!
//! # File format (`rewardbias demos`)
//! UTF-8 JSON Lines, one episode a line, fields in this order:
//! - `env`: short env name (`empty`, `doorkey`, `distshift1`, `gotodoor`, `redbluedoors`);
//! - `variant`: `paper` or `reference`;
//! - `seed`: the `reset(seed)` seed;
//! - `actions`: the expert's actions, integers 0..=6 (MiniGrid's action indices);
//! - `return`: the env reward of the episode (paid at its last step; positive);
//! - `obs`: one string per action, the fully observed grid *before* that action: the
//!   `FullyObsWrapper` encoding, a `W x H x 3` array in `[x][y][channel]` (numpy C) order,
//!   channels (type, colour, state), the agent's cell `(10, 0, direction)`; one hex digit per
//!   value (all values are at most 10 = `a`), so a 6x6 grid is 108 characters.
//!
//! [`read_jsonl`] replays every episode from its seed and actions and rejects a file whose
//! observations, termination or return disagree with the env.

pub mod command;

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::feature_map::FeatureMap;
use crate::envs::{obs, Action, Env, EnvKind, EnvSpec, EnvState, Variant};
use crate::error::{Error, Result};
use crate::gail::Demos;
use crate::mdp::expert;

/// Seed of demonstration episode 0; episode `i` uses `DEMO_SEED_BASE + i`.
pub const DEMO_SEED_BASE: u64 = 1_000_000;

/// One expert episode (one line of the JSONL file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoEpisode {
    /// The task.
    pub env: EnvKind,
    /// Its rules.
    pub variant: Variant,
    /// The `reset(seed)` seed.
    pub seed: u64,
    /// Action indices 0..=6.
    pub actions: Vec<u8>,
    /// The env return (the success reward of the last step).
    #[serde(rename = "return")]
    pub env_return: f64,
    /// The full-grid observation before each action (module docs).
    pub obs: Vec<String>,
}

impl DemoEpisode {
    /// The env spec of the episode.
    pub fn spec(&self) -> EnvSpec {
        EnvSpec::new(self.env, self.variant)
    }

    /// The states before each action, by replaying the actions from `reset(seed)`.
    pub fn states(&self) -> Vec<EnvState> {
        let mut env = Env::new(self.spec());
        env.reset(Some(self.seed));
        let mut out = Vec::with_capacity(self.actions.len());
        for &a in &self.actions {
            out.push(env.state.clone());
            env.step(Action::from_index(a).unwrap_or(Action::Done));
        }
        out
    }
}

/// The observation string of a state (module docs).
pub fn obs_string(s: &EnvState) -> String {
    obs::full_grid(s)
        .iter()
        .map(|&v| char::from_digit(u32::from(v), 16).expect("encoding values are below 16"))
        .collect()
}

/// The expert episode from `reset(seed)`, or `None` if success is unreachable there.
pub fn expert_episode(spec: EnvSpec, seed: u64) -> Option<DemoEpisode> {
    let (start, actions, ret) = expert::expert_episode(spec, seed)?;
    let mut s = start;
    let mut obs = Vec::with_capacity(actions.len());
    for &a in &actions {
        obs.push(obs_string(&s));
        s.step(spec, a);
    }
    Some(DemoEpisode {
        env: spec.kind,
        variant: spec.variant,
        seed,
        actions: actions.iter().map(|&a| a as u8).collect(),
        env_return: ret,
        obs,
    })
}

/// `n` successful expert episodes from seeds `DEMO_SEED_BASE`, `DEMO_SEED_BASE + 1`, ...
pub fn expert_episodes(spec: EnvSpec, n: usize) -> Vec<DemoEpisode> {
    let mut out = Vec::with_capacity(n);
    let mut seed = DEMO_SEED_BASE;
    while out.len() < n {
        if let Some(ep) = expert_episode(spec, seed) {
            out.push(ep);
        }
        seed += 1;
    }
    out
}

/// The episodes as JSON Lines (one episode a line, each line ending in `\n`).
pub fn to_jsonl(episodes: &[DemoEpisode]) -> String {
    let mut s = String::new();
    for ep in episodes {
        s.push_str(&serde_json::to_string(ep).expect("an episode serialises"));
        s.push('\n');
    }
    s
}

/// `rewardbias demos`: `n` expert episodes of `spec` ([`expert_episodes`]) written to `path`
/// atomically, once `path` is known to be writable (before the planner runs).
pub fn write_expert_jsonl(spec: EnvSpec, n: usize, path: &Path) -> Result<()> {
    crate::fsutil::check_writable(path)?;
    write_jsonl(path, &expert_episodes(spec, n))
}

/// Writes the episodes to `path` atomically.
pub fn write_jsonl(path: &Path, episodes: &[DemoEpisode]) -> Result<()> {
    crate::fsutil::write(path, to_jsonl(episodes).as_bytes())
}

/// Parses JSON Lines text (named `path` in errors), replaying and checking every episode.
pub fn parse_jsonl(path: &Path, text: &str) -> Result<Vec<DemoEpisode>> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |field: &str, message: String| Error::Malformed {
            path: path.to_path_buf(),
            line: i + 1,
            field: field.to_string(),
            message,
        };
        let ep: DemoEpisode =
            serde_json::from_str(line).map_err(|e| bad("<line>", e.to_string()))?;
        if ep.obs.len() != ep.actions.len() {
            return Err(bad(
                "obs",
                format!(
                    "{} observations for {} actions",
                    ep.obs.len(),
                    ep.actions.len()
                ),
            ));
        }
        let spec = ep.spec();
        let mut env = Env::new(spec);
        env.reset(Some(ep.seed));
        let mut ret = 0.0;
        for (t, &a) in ep.actions.iter().enumerate() {
            let field = format!("actions[{t}]");
            let Some(action) = Action::from_index(a) else {
                return Err(bad(&field, format!("{a} is not an action index 0..=6")));
            };
            if obs_string(&env.state) != ep.obs[t] {
                return Err(bad(
                    &format!("obs[{t}]"),
                    "does not match the state replayed from seed and actions".into(),
                ));
            }
            let o = env.step(action);
            ret += o.reward;
            let last = t + 1 == ep.actions.len();
            if (o.terminated || o.truncated) != last {
                return Err(bad(
                    &field,
                    "the replayed episode does not end exactly at its last action".into(),
                ));
            }
        }
        if ret != ep.env_return {
            return Err(bad(
                "return",
                format!("{} but the replay returns {ret}", ep.env_return),
            ));
        }
        out.push(ep);
    }
    Ok(out)
}

/// Reads and checks a JSONL demonstration file.
pub fn read_jsonl(path: &Path) -> Result<Vec<DemoEpisode>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_jsonl(path, &text)
}

/// The learner's demonstrations: each episode's (features, action) pairs under `map`.
pub fn to_demos(episodes: &[DemoEpisode], map: &FeatureMap) -> Demos {
    let mut demos = Demos::new();
    let mut feats: Vec<Vec<u32>> = Vec::new();
    for ep in episodes {
        feats.clear();
        for s in ep.states() {
            let mut f = Vec::new();
            map.features(&s, &mut f);
            feats.push(f);
        }
        demos.push_episode(
            feats
                .iter()
                .zip(&ep.actions)
                .map(|(f, &a)| (f.as_slice(), a)),
        );
    }
    demos
}
