//! Reads and checks a finite-MDP file (docs/mdp-format.md), JSON or npz ([`super::npz`]).
//!
//! Parsing is one pass of serde_json over the bytes, with hand-written visitors for the
//! steps (no intermediate `Value`), so its errors keep serde_json's line and column; the
//! checks after it name the field (`next[3][1]`), the state and the fix. Nothing is returned
//! half: the first problem is the error.
//!
//! # Complexity
//! O(bytes + pairs + outcomes) time and space; each probability is one exact parse.

use std::fmt;
use std::path::Path;

use num_rational::BigRational;
use num_traits::{One, Zero};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

use super::{Expert, FileMdp, Step, Target, FORMAT, MAX_ACTIONS, MAX_FILE_BYTES};
use crate::error::{Error, Result};

/// One outcome target as written: a state index, `"success"` or `"failure"`.
struct RawTarget(Target);

fn end_kind<E: de::Error>(s: &str) -> std::result::Result<Target, E> {
    match s {
        "success" => Ok(Target::Success),
        "failure" => Ok(Target::Failure),
        other => Err(E::custom(format!(
            "field `next`: unknown end kind \"{other}\": use \"success\", \"failure\" or a state index"
        ))),
    }
}

fn state_index<E: de::Error>(v: u64) -> std::result::Result<Target, E> {
    u32::try_from(v)
        .ok()
        .filter(|&v| v != u32::MAX)
        .map(Target::State)
        .ok_or_else(|| {
            E::custom(format!(
                "field `next`: state index {v} is over the 2^32 - 2 limit"
            ))
        })
}

impl<'de> Deserialize<'de> for RawTarget {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawTarget;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a state index, \"success\" or \"failure\"")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<RawTarget, E> {
                state_index(v).map(RawTarget)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<RawTarget, E> {
                end_kind(v).map(RawTarget)
            }
        }
        d.deserialize_any(V)
    }
}

/// An exact probability as written: a string (`"1/3"`, `"0.25"`) or the integers 0 and 1.
struct RawProb(BigRational);

impl<'de> Deserialize<'de> for RawProb {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawProb;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an exact probability as a string, e.g. \"1/3\"")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<RawProb, E> {
                Ok(RawProb(BigRational::from_integer(v.into())))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<RawProb, E> {
                Err(E::custom(format!(
                    "probability {v} is a JSON float: write it exactly as a string, e.g. \"1/3\" or \"{v}\""
                )))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<RawProb, E> {
                crate::rational::parse(v).map(RawProb).ok_or_else(|| {
                    E::custom(format!(
                        "probability \"{v}\" is not a rational: write e.g. \"1/3\" or \"0.25\""
                    ))
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// One pair's transition as written.
enum RawStep {
    Det(Target),
    Stoch(Vec<(RawTarget, RawProb)>),
}

impl<'de> Deserialize<'de> for RawStep {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawStep;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "a step: a state index, \"success\", \"failure\" or a list of [target, \"probability\"]",
                )
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<RawStep, E> {
                state_index(v).map(RawStep::Det)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<RawStep, E> {
                end_kind(v).map(RawStep::Det)
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<RawStep, A::Error> {
                let mut out = Vec::new();
                while let Some(o) = seq.next_element::<(RawTarget, RawProb)>()? {
                    out.push(o);
                }
                Ok(RawStep::Stoch(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// One state's expert entry: an action, a set of equally good ones, or none.
#[derive(Deserialize)]
#[serde(untagged)]
pub(crate) enum RawChoice {
    One(u8),
    Set(Vec<u8>),
    None(()),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
pub(crate) enum RawExpert {
    Policy(Vec<RawChoice>),
    Demonstrations(Vec<(u32, u8)>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    format: String,
    name: Option<String>,
    actions: Option<Vec<String>>,
    initial: Vec<(u32, RawProb)>,
    next: Vec<Vec<RawStep>>,
    expert: Option<RawExpert>,
    labels: Option<Vec<Box<serde_json::value::RawValue>>>,
    observations: Option<Vec<Box<serde_json::value::RawValue>>>,
    initial_states: Option<usize>,
    components: Option<Vec<usize>>,
    max_steps: Option<u32>,
}

/// Reads and checks the file at `path` (see the module docs).
///
/// # Errors
/// A file that cannot be read, is over [`MAX_FILE_BYTES`], is not valid JSON of the format
/// (with serde_json's line and column), or fails a check of [`check`].
pub fn read(path: &Path) -> Result<FileMdp> {
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    if len > MAX_FILE_BYTES {
        return Err(Error::Usage(format!(
            "{}: {len} bytes is over the {MAX_FILE_BYTES}-byte limit of docs/mdp-format.md: drop the optional `labels` and `observations`, or split the MDP",
            path.display()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let stem = path
        .file_stem()
        .map_or_else(|| "mdp".to_string(), |s| s.to_string_lossy().into_owned());
    from_bytes(&bytes, &stem).map_err(|m| Error::Usage(format!("{}:{m}", path.display())))
}

/// [`from_slice`] of either form: an npz archive (zip bytes, [`super::npz`]) or JSON.
pub fn from_bytes(bytes: &[u8], stem: &str) -> std::result::Result<FileMdp, String> {
    if super::npz::is_npz(bytes) {
        return super::npz::from_reader(std::io::Cursor::new(bytes), stem);
    }
    from_slice(bytes, stem)
}

/// [`read`] of bytes in memory; `stem` names the MDP when the file has no `name`. The error
/// is the message after the file's name (`LINE:COLUMN: ...` or ` field ...`).
pub fn from_slice(bytes: &[u8], stem: &str) -> std::result::Result<FileMdp, String> {
    let raw: RawFile = serde_json::from_slice(bytes).map_err(|e| {
        let msg = e.to_string();
        let msg = msg
            .rsplit_once(" at line ")
            .map_or(msg.as_str(), |(m, _)| m)
            .to_string();
        format!(
            "{}:{}: {msg} (see docs/mdp-format.md)",
            e.line(),
            e.column()
        )
    })?;
    convert(raw, stem).map_err(|m| format!(" {m}"))
}

fn convert(raw: RawFile, stem: &str) -> std::result::Result<FileMdp, String> {
    if raw.format != FORMAT {
        return Err(format!(
            "field `format`: \"{}\" is not \"{FORMAT}\": set it to \"{FORMAT}\"",
            raw.format
        ));
    }
    let n = raw.next.len();
    if n == 0 {
        return Err("field `next`: no states: give each state a list of its actions' steps".into());
    }
    let mut start = Vec::with_capacity(n + 1);
    let mut pairs = Vec::new();
    let mut outcomes = Vec::new();
    start.push(0u32);
    for (s, acts) in raw.next.into_iter().enumerate() {
        if acts.is_empty() || acts.len() > MAX_ACTIONS {
            return Err(format!(
                "field `next[{s}]`: state {s} has {} actions: give it between 1 and {MAX_ACTIONS} (a dead end is a self-loop [{s}])",
                acts.len()
            ));
        }
        for (a, st) in acts.into_iter().enumerate() {
            pairs.push(match st {
                RawStep::Det(t) => Step::Det(t),
                RawStep::Stoch(list) => stoch_step(s, a, list, &mut outcomes)?,
            });
        }
        start.push(pairs.len() as u32);
        if pairs.len() > u32::MAX as usize / 2 {
            return Err("field `next`: more than 2^31 state-action pairs: split the MDP".into());
        }
    }
    let mdp = FileMdp {
        name: raw.name.unwrap_or_else(|| stem.to_string()),
        action_names: raw.actions.unwrap_or_default(),
        start,
        pairs,
        outcomes,
        initial: raw.initial.into_iter().map(|(s, p)| (s, p.0)).collect(),
        expert: match raw.expert {
            None => Expert::Default,
            Some(RawExpert::Demonstrations(d)) => Expert::Demonstrations(d),
            Some(RawExpert::Policy(p)) => Expert::Policy(policy_masks(p)?),
        },
        labels: raw.labels,
        observations: raw.observations,
        initial_states: raw.initial_states,
        components: raw.components,
        max_steps: raw.max_steps,
    };
    check(&mdp)?;
    Ok(mdp)
}

fn stoch_step(
    s: usize,
    a: usize,
    list: Vec<(RawTarget, RawProb)>,
    outcomes: &mut Vec<(Target, BigRational)>,
) -> std::result::Result<Step, String> {
    let mut sum = BigRational::zero();
    let first = outcomes.len();
    for (t, p) in list {
        if p.0 < BigRational::zero() || p.0 > BigRational::one() {
            return Err(format!(
                "field `next[{s}][{a}]`: state {s} action {a}: probability {} is outside [0, 1]: fix it",
                crate::rational::format(&p.0)
            ));
        }
        sum += &p.0;
        if !p.0.is_zero() {
            outcomes.push((t.0, p.0));
        }
    }
    if !sum.is_one() {
        return Err(format!(
            "field `next[{s}][{a}]`: state {s} action {a}: probabilities sum to {}, not 1: fix them so they sum to exactly 1",
            crate::rational::format(&sum)
        ));
    }
    // One outcome of probability 1 is a deterministic step.
    if outcomes.len() == first + 1 {
        let (t, _) = outcomes.pop().expect("one outcome");
        return Ok(Step::Det(t));
    }
    Ok(Step::Stoch {
        start: first as u32,
        len: (outcomes.len() - first) as u32,
    })
}

pub(crate) fn policy_masks(p: Vec<RawChoice>) -> std::result::Result<Vec<u8>, String> {
    p.into_iter()
        .enumerate()
        .map(|(s, c)| {
            let acts = match c {
                RawChoice::One(a) => vec![a],
                RawChoice::Set(v) => v,
                RawChoice::None(()) => vec![],
            };
            acts.iter().try_fold(0u8, |m, &a| {
                if (a as usize) < MAX_ACTIONS {
                    Ok(m | 1 << a)
                } else {
                    Err(format!(
                        "field `expert.policy[{s}]`: action {a} of state {s} is not an action of that state: use an index below its number of actions"
                    ))
                }
            })
        })
        .collect()
}

/// Every check of docs/mdp-format.md on an assembled MDP: successors and initial states are
/// states, the initial distribution sums to 1, the optional per-state lists have one entry a
/// state, the expert's actions exist, and the component hint has no transition across blocks.
/// (Whether the expert reaches success is checked where the expert is resolved, in
/// [`super::det`] and [`super::stoch`].)
///
/// # Errors
/// The first problem, naming the field, the state and the fix.
pub fn check(m: &FileMdp) -> std::result::Result<(), String> {
    let n = m.n_states();
    let one = BigRational::one();
    for s in 0..n {
        for a in 0..m.n_actions(s) {
            for (t, _) in m.outcomes_of(m.step(s, a), &one) {
                if let Target::State(j) = t {
                    if j as usize >= n {
                        return Err(format!(
                            "field `next[{s}][{a}]`: state {s} action {a} leads to state {j}, which is not a state (there are {n}): use an index below {n}, \"success\" or \"failure\""
                        ));
                    }
                }
            }
        }
    }
    if m.initial.is_empty() {
        return Err(
            "field `initial`: empty: list [state, \"probability\"] pairs summing to 1".into(),
        );
    }
    let mut sum = BigRational::zero();
    for (s, p) in &m.initial {
        if *s as usize >= n {
            return Err(format!(
                "field `initial`: state {s} is not a state (there are {n}): use an index below {n}"
            ));
        }
        if *p <= BigRational::zero() || *p > one {
            return Err(format!(
                "field `initial`: state {s}: probability {} is outside (0, 1]: fix it or drop the entry",
                crate::rational::format(p)
            ));
        }
        sum += p;
    }
    if !sum.is_one() {
        return Err(format!(
            "field `initial`: the probabilities sum to {}, not 1: fix them so they sum to exactly 1",
            crate::rational::format(&sum)
        ));
    }
    for (field, list) in [("labels", &m.labels), ("observations", &m.observations)] {
        if let Some(l) = list {
            if l.len() != n {
                return Err(format!(
                    "field `{field}`: {} entries for {n} states: give one per state (or drop the field)",
                    l.len()
                ));
            }
        }
    }
    match &m.expert {
        Expert::Default => {}
        Expert::Policy(p) => {
            if p.len() != n {
                return Err(format!(
                    "field `expert.policy`: {} entries for {n} states: give one per state (null where the expert has no action)",
                    p.len()
                ));
            }
            for (s, &mask) in p.iter().enumerate() {
                if mask >> m.n_actions(s) != 0 {
                    let a = 7 - mask.leading_zeros() as usize;
                    return Err(format!(
                        "field `expert.policy[{s}]`: action {a} is not an action of state {s} (it has {}): use an index below {}",
                        m.n_actions(s),
                        m.n_actions(s)
                    ));
                }
            }
        }
        Expert::Demonstrations(d) => {
            if d.is_empty() {
                return Err("field `expert.demonstrations`: empty: list the demonstrated [state, action] pairs".into());
            }
            for (i, &(s, a)) in d.iter().enumerate() {
                if s as usize >= n || a as usize >= m.n_actions(s as usize) {
                    return Err(format!(
                        "field `expert.demonstrations[{i}]`: [{s}, {a}] is not a state-action pair of the MDP: use a state below {n} and one of its actions"
                    ));
                }
            }
        }
    }
    if let Some(sizes) = &m.components {
        check_components(m, sizes)?;
    }
    Ok(())
}

fn check_components(m: &FileMdp, sizes: &[usize]) -> std::result::Result<(), String> {
    let n = m.n_states();
    if sizes.iter().sum::<usize>() != n || sizes.contains(&0) {
        return Err(format!(
            "field `components`: the block sizes sum to {}, not the {n} states (or a block is empty): fix them or drop the field",
            sizes.iter().sum::<usize>()
        ));
    }
    let one = BigRational::one();
    let mut lo = 0;
    for &len in sizes {
        for s in lo..lo + len {
            for a in 0..m.n_actions(s) {
                for (t, _) in m.outcomes_of(m.step(s, a), &one) {
                    if let Target::State(j) = t {
                        if (j as usize) < lo || j as usize >= lo + len {
                            return Err(format!(
                                "field `components`: state {s} action {a} leads to state {j}, outside its block {lo}..{}: fix the blocks or drop the field",
                                lo + len
                            ));
                        }
                    }
                }
            }
        }
        lo += len;
    }
    Ok(())
}
