//! Writes a [`FileMdp`] in the format of docs/mdp-format.md, and turns one of the five tasks
//! into one.
//!
//! A task is written as the merged MDP `verify` solves ([`crate::mdp::TaskMdp`]: colour-
//! equivalent layouts are one component), its components as consecutive blocks of states
//! (the `components` field), each state labelled as `states` prints it. Re-importing the file
//! therefore gives the same components, initial states and expert, hence `verify`'s results
//! byte for byte. (The per-pair ids of `states --pairs --format jsonl` are those of the
//! un-merged MDP of real colours, docs/pairs.md; its success numbers are the same.)
//!
//! # Complexity
//! O(pairs + outcomes + labels) time; the text is built in memory, then written atomically.

use std::fmt::Write as _;
use std::path::Path;

use num_rational::BigRational;

use super::{Expert, FileMdp, Step, Target, FORMAT};
use crate::envs::{Action, EnvSpec};
use crate::error::Result;
use crate::mdp::{builder, TaskMdp, Transition};
use crate::rational::format;

fn target(out: &mut String, t: Target) {
    match t {
        Target::State(j) => write!(out, "{j}").expect("writing to a String"),
        Target::Success => out.push_str("\"success\""),
        Target::Failure => out.push_str("\"failure\""),
    }
}

fn json(v: &impl serde::Serialize) -> String {
    serde_json::to_string(v).expect("a JSON value serialises")
}

/// The file's text: one state's steps a line in `next` (so a state's line is easy to find),
/// every probability as an exact `"a/b"` string.
pub fn to_json(m: &FileMdp) -> String {
    let mut out = String::with_capacity(16 * m.n_pairs() + 64);
    out.push_str("{\n");
    let _ = writeln!(out, "\"format\": \"{FORMAT}\",");
    let _ = writeln!(out, "\"name\": {},", json(&m.name));
    if !m.action_names.is_empty() {
        let _ = writeln!(out, "\"actions\": {},", json(&m.action_names));
    }
    if let Some(k) = m.initial_states {
        let _ = writeln!(out, "\"initial_states\": {k},");
    }
    if let Some(c) = &m.components {
        let _ = writeln!(out, "\"components\": {},", json(c));
    }
    if let Some(t) = m.max_steps {
        let _ = writeln!(out, "\"max_steps\": {t},");
    }
    out.push_str("\"initial\": [");
    for (i, (s, p)) in m.initial.iter().enumerate() {
        let sep = if i == 0 { "" } else { ", " };
        let _ = write!(out, "{sep}[{s}, \"{}\"]", format(p));
    }
    out.push_str("],\n");
    match &m.expert {
        Expert::Default => {}
        Expert::Policy(p) => {
            let entries = policy_entries(p);
            let _ = writeln!(out, "\"expert\": {{\"policy\": {}}},", json(&entries));
        }
        Expert::Demonstrations(d) => {
            let _ = writeln!(out, "\"expert\": {{\"demonstrations\": {}}},", json(d));
        }
    }
    for (field, list) in [("labels", &m.labels), ("observations", &m.observations)] {
        if let Some(l) = list {
            let _ = writeln!(out, "\"{field}\": [");
            for (i, v) in l.iter().enumerate() {
                let sep = if i + 1 == l.len() { "" } else { "," };
                let _ = writeln!(out, "{}{sep}", v.get());
            }
            out.push_str("],\n");
        }
    }
    out.push_str("\"next\": [\n");
    let n = m.n_states();
    for s in 0..n {
        out.push('[');
        for a in 0..m.n_actions(s) {
            if a > 0 {
                out.push_str(", ");
            }
            match m.step(s, a) {
                Step::Det(t) => target(&mut out, *t),
                Step::Stoch { start, len } => {
                    out.push('[');
                    let os = &m.outcomes[*start as usize..(*start + *len) as usize];
                    for (k, (t, p)) in os.iter().enumerate() {
                        out.push_str(if k == 0 { "[" } else { ", [" });
                        target(&mut out, *t);
                        let _ = write!(out, ", \"{}\"]", format(p));
                    }
                    out.push(']');
                }
            }
        }
        out.push_str(if s + 1 == n { "]\n" } else { "],\n" });
    }
    out.push_str("]\n}\n");
    out
}

/// Writes `m` to `path` atomically.
///
/// # Errors
/// The file cannot be written.
pub fn write(m: &FileMdp, path: &Path) -> Result<()> {
    crate::fsutil::write(path, to_json(m).as_bytes())
}

/// The merged MDP `verify` solves for `spec`, as a file (see the module docs).
pub fn from_task(mdp: &TaskMdp) -> FileMdp {
    let spec: EnvSpec = mdp.spec;
    let mut start = vec![0u32];
    let mut pairs = Vec::with_capacity(mdp.n_states() * Action::COUNT);
    let mut initial: Vec<(u32, BigRational)> = Vec::new();
    let mut labels = Vec::with_capacity(mdp.n_states());
    let mut sizes = Vec::with_capacity(mdp.components.len());
    let mut base = 0u32;
    for c in &mdp.components {
        for s in 0..c.len() {
            for a in 0..Action::COUNT {
                pairs.push(Step::Det(match c.next(s, a) {
                    Transition::State(j) => Target::State(base + j),
                    Transition::Success => Target::Success,
                    Transition::Failure => Target::Failure,
                }));
            }
            start.push(pairs.len() as u32);
            let text = json(&crate::verify::state_json(spec, &c.states[s]));
            labels.push(serde_json::value::RawValue::from_string(text).expect("valid JSON"));
        }
        initial.extend(c.initial.iter().map(|(s, p)| (base + s, p.clone())));
        sizes.push(c.len());
        base += c.len() as u32;
    }
    FileMdp {
        name: spec.kind.gym_id().to_string(),
        action_names: Action::ALL.iter().map(|a| a.name().to_string()).collect(),
        start,
        pairs,
        outcomes: Vec::new(),
        initial,
        expert: Expert::Default,
        labels: Some(labels),
        observations: None,
        initial_states: Some(mdp.initial_states),
        components: Some(sizes),
        max_steps: Some(spec.max_steps()),
    }
}

/// `states --env E --pairs --format mdp`: the task's merged MDP written to `path`.
///
/// # Errors
/// The file cannot be written.
pub fn write_task(spec: EnvSpec, path: &Path) -> Result<()> {
    write(&from_task(&builder::build(spec)), path)
}

/// An expert policy's per-state entries as the file writes them: `null` for no action, the
/// action, or the list of its equally good actions (JSON and npz's `meta` alike).
pub(super) fn policy_entries(p: &[u8]) -> Vec<serde_json::Value> {
    p.iter()
        .map(|&mask| {
            let acts: Vec<u8> = (0..8).filter(|a| mask >> a & 1 == 1).collect();
            match acts.len() {
                0 => serde_json::Value::Null,
                1 => acts[0].into(),
                _ => acts.into(),
            }
        })
        .collect()
}
