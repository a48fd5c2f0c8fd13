//! `predict --mdp FILE`: a user's own MDP file (docs/mdp-format.md, read by
//! [`crate::mdpfile::read`]) as a game MDP.
//!
//! - **Transitions**: deterministic only (the game's passes follow one successor per pair);
//!   a stochastic file is refused with one line. Every state must have the same number of
//!   actions (the learner's softmax is over a fixed action set).
//! - **Step limit**: the file's `max_steps` (required).
//! - **Expert**: the file's (or the shortest paths to success), its lowest-index action per
//!   state, as `verify --expert first` and the tasks' demos.
//! - **Features of the linear class**: from the file's `observations`. Each state's
//!   observation is flattened (arrays and objects depth-first, object keys in file order) to
//!   its leaves by position; every distinct `(position, leaf)` is one binary input, numbered
//!   in order of first appearance over the states in order (the one-hot encoding of each
//!   observation cell, as the MiniGrid feature map encodes a grid's cells). One more input,
//!   the DAC absorbing state's. Without `observations` only the tabular class can play.
//!
//! # Complexity
//! O(pairs + total observation size).

use std::collections::HashMap;
use std::path::Path;

use num_traits::ToPrimitive;

use super::mdp::{GameMdp, END};
use crate::error::{Error, Result};
use crate::mdpfile::{Step, Target};
use crate::verify::ExpertMode;

/// A file's game MDP.
#[derive(Clone, Debug)]
pub struct FileTask {
    /// The file's `name` (the cells' `env`).
    pub name: String,
    /// The MDP, with the observation features when the file has them.
    pub mdp: GameMdp,
    /// The number of observation inputs (the absorbing input's index); `None`: the file has
    /// no observations, so the linear class cannot play.
    pub n_features: Option<usize>,
}

fn leaves(v: &serde_json::Value, path: &mut String, out: &mut Vec<(String, String)>) {
    match v {
        serde_json::Value::Array(xs) => {
            for (i, x) in xs.iter().enumerate() {
                let n = path.len();
                path.push_str(&format!("[{i}]"));
                leaves(x, path, out);
                path.truncate(n);
            }
        }
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let n = path.len();
                path.push_str(&format!(".{k}"));
                leaves(x, path, out);
                path.truncate(n);
            }
        }
        leaf => out.push((path.clone(), leaf.to_string())),
    }
}

/// Reads `path` into a game MDP (module docs).
///
/// # Errors
/// The file's own errors; a stochastic file, unequal action counts, no `max_steps`, or an
/// expert that does not reach success: one line naming the file and the fix.
pub fn load(path: &Path) -> Result<FileTask> {
    let f = crate::mdpfile::read::read(path)?;
    let shown = path.display();
    if !f.is_deterministic() {
        return Err(Error::Usage(format!(
            "--mdp {shown}: the file has stochastic transitions, and predict's game runs on deterministic MDPs only; pass a deterministic file (verify --mdp analyses stochastic ones)"
        )));
    }
    let (n, a) = (f.n_states(), f.max_actions());
    if let Some(s) = (0..n).find(|&s| f.n_actions(s) != a) {
        return Err(Error::Usage(format!(
            "--mdp {shown}: state {s} has {} actions but others have {a}; predict's learner needs the same actions in every state: give state {s} all {a}",
            f.n_actions(s)
        )));
    }
    let horizon = f.max_steps.ok_or_else(|| {
        Error::Usage(format!(
            "--mdp {shown}: the file has no `max_steps`; predict needs the episode's step limit: add \"max_steps\": T to the file"
        ))
    })?;
    let mut next = Vec::with_capacity(n * a);
    let mut success = Vec::with_capacity(n * a);
    for s in 0..n {
        for x in 0..a {
            let (t, ok) = match f.step(s, x) {
                Step::Det(Target::State(j)) => (*j, false),
                Step::Det(Target::Success) => (END, true),
                Step::Det(Target::Failure) | Step::Stoch { .. } => (END, false),
            };
            next.push(t);
            success.push(ok);
        }
    }
    let mut initial = vec![0.0; n];
    for (s, p) in &f.initial {
        initial[*s as usize] += p.to_f64().unwrap_or(f64::NAN);
    }
    let masks = crate::mdpfile::det::expert_masks(&f, ExpertMode::First)
        .map_err(|e| Error::Usage(format!("--mdp {shown}: {e}")))?;
    let expert = masks
        .iter()
        .map(|&m| (m != 0).then(|| m.trailing_zeros() as u8))
        .collect();
    let (features, n_features) = match &f.observations {
        None => (vec![Vec::new(); n], None),
        Some(obs) => {
            let mut index: HashMap<(String, String), u32> = HashMap::new();
            let mut features = Vec::with_capacity(n);
            for (s, raw) in obs.iter().enumerate() {
                let v: serde_json::Value = serde_json::from_str(raw.get()).map_err(|e| {
                    Error::Usage(format!(
                        "--mdp {shown}: observation of state {s} is not JSON ({e}); fix the file's `observations`"
                    ))
                })?;
                let mut ls = Vec::new();
                leaves(&v, &mut String::new(), &mut ls);
                let mut fs: Vec<u32> = ls
                    .into_iter()
                    .map(|k| {
                        let next_id = index.len() as u32;
                        *index.entry(k).or_insert(next_id)
                    })
                    .collect();
                fs.sort_unstable();
                fs.dedup();
                features.push(fs);
            }
            let k = index.len();
            (features, Some(k))
        }
    };
    let mdp = GameMdp::new(
        a,
        next,
        success,
        initial,
        horizon,
        expert,
        features,
        n_features.map_or(0, |k| k + 1),
    )
    .map_err(|e| Error::Usage(format!("--mdp {shown}: {e}")))?;
    Ok(FileTask {
        name: f.name.clone(),
        mdp,
        n_features,
    })
}
