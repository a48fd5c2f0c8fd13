//! The npz form of the finite-MDP file (docs/mdp-format.md, section "npz"): numpy's zip of
//! `.npy` arrays, read and written with `ndarray-npy` (already the project's npz writer for
//! `states --pairs --format npz`).
//!
//! The transitions are flat integer arrays (`n_actions` per state, `n_outcomes` per pair,
//! `target` and the exact probability `prob_num / prob_den` per outcome), the initial
//! distribution `initial_state` with `initial_num / initial_den`, and every other field of the
//! JSON form in `meta`, the UTF-8 bytes of a JSON object. The assembled MDP then goes through
//! the JSON form's checks ([`super::read::check`]), so both forms accept exactly the same MDPs
//! with the same messages past the array level.
//!
//! # Complexity
//! O(bytes + pairs + outcomes) time and space.

use std::io::{Read, Seek};
use std::path::Path;

use ndarray::{Array1, Array2, ArrayBase, DataOwned, Dimension, Ix1, Ix2};
use ndarray_npy::{NpzReader, NpzWriter, ReadNpyError, ReadNpzError, ReadableElement};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, ToPrimitive, Zero};
use serde::Deserialize;

use super::read::{check, policy_masks, RawChoice, RawExpert};
use super::{Expert, FileMdp, Step, Target, FORMAT, MAX_ACTIONS};
use crate::error::{Error, Result};

/// `target` of an outcome that ends the episode in success.
pub const SUCCESS: i64 = -1;
/// `target` of an outcome that ends the episode without it.
pub const FAILURE: i64 = -2;

/// The fields of `meta` (every field of the JSON form that is not an array here).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Meta {
    format: String,
    name: Option<String>,
    actions: Option<Vec<String>>,
    expert: Option<RawExpert>,
    labels: Option<Vec<Box<serde_json::value::RawValue>>>,
    observations: Option<Vec<Box<serde_json::value::RawValue>>>,
    initial_states: Option<usize>,
    components: Option<Vec<usize>>,
    max_steps: Option<u32>,
}

/// Whether `bytes` start like a zip archive (an npz file).
pub fn is_npz(bytes: &[u8]) -> bool {
    bytes.starts_with(b"PK\x03\x04") || bytes.starts_with(b"PK\x05\x06")
}

fn wrong_type(e: &ReadNpzError) -> bool {
    matches!(e, ReadNpzError::Npy(ReadNpyError::WrongDescriptor(_)))
}

/// One array as `i64`, whatever integer dtype it was written with; `None` if absent.
fn ints<D: Dimension, R: Read + Seek>(
    z: &mut NpzReader<R>,
    names: &[String],
    name: &str,
) -> std::result::Result<Option<ArrayBase<ndarray::OwnedRepr<i64>, D>>, String> {
    if !names.iter().any(|n| n == name) {
        return Ok(None);
    }
    fn as_i64<T, D, R>(
        z: &mut NpzReader<R>,
        name: &str,
    ) -> std::result::Result<ArrayBase<ndarray::OwnedRepr<i64>, D>, ReadNpzError>
    where
        T: ReadableElement + Copy + TryInto<i64>,
        ndarray::OwnedRepr<T>: DataOwned<Elem = T>,
        D: Dimension,
        R: Read + Seek,
    {
        let a: ArrayBase<ndarray::OwnedRepr<T>, D> = z.by_name(name)?;
        // u64 values over i64::MAX become -1: refused below like any negative index.
        let v: Vec<i64> = a.iter().map(|&x| x.try_into().unwrap_or(-1)).collect();
        Ok(ArrayBase::from_shape_vec(a.raw_dim(), v).expect("the same shape"))
    }
    let mut first: Option<ReadNpzError> = None;
    macro_rules! attempt {
        ($t:ty) => {
            match as_i64::<$t, D, R>(z, name) {
                Ok(a) => return Ok(Some(a)),
                Err(e) if wrong_type(&e) => {
                    first.get_or_insert(e);
                }
                Err(e) => return Err(format!("array `{name}`: {e}")),
            }
        };
    }
    attempt!(i64);
    attempt!(i32);
    attempt!(i16);
    attempt!(i8);
    attempt!(u64);
    attempt!(u32);
    attempt!(u16);
    attempt!(u8);
    Err(format!(
        "array `{name}`: {}: write it as integers (int64), of shape {}",
        first.map_or_else(String::new, |e| e.to_string()),
        if D::NDIM == Some(2) { "(k, 2)" } else { "(k,)" }
    ))
}

fn need<T>(a: Option<T>, name: &str, what: &str) -> std::result::Result<T, String> {
    a.ok_or_else(|| format!("array `{name}`: missing: add {what} (see docs/mdp-format.md)"))
}

fn same_len(a: usize, name: &str, n: usize, of: &str) -> std::result::Result<(), String> {
    if a == n {
        Ok(())
    } else {
        Err(format!(
            "array `{name}`: {a} entries for {n} {of}: give one per {}",
            of.trim_end_matches('s')
        ))
    }
}

fn prob(num: i64, den: i64, field: &str) -> std::result::Result<BigRational, String> {
    if den <= 0 || num < 0 || num > den {
        return Err(format!(
            "{field}: probability {num}/{den} is not in [0, 1] with a positive denominator: fix it"
        ));
    }
    Ok(BigRational::new(BigInt::from(num), BigInt::from(den)))
}

/// Reads and checks an npz file's bytes; `stem` names the MDP when `meta` has no `name`. The
/// error is the message after the file's name.
pub fn from_reader<R: Read + Seek>(r: R, stem: &str) -> std::result::Result<FileMdp, String> {
    let mut z = NpzReader::new(r).map_err(|e| format!(" not a readable npz archive: {e}"))?;
    let names = z.names().map_err(|e| format!(" {e}"))?;
    convert(&mut z, &names, stem).map_err(|m| format!(" {m}"))
}

/// The arrays of an archive as a [`FileMdp`], checked as a JSON file is (`read::check`). In
/// four parts, one per group of arrays: `meta`, `n_actions`, the outcomes, the initial states.
fn convert<R: Read + Seek>(
    z: &mut NpzReader<R>,
    names: &[String],
    stem: &str,
) -> std::result::Result<FileMdp, String> {
    let meta = read_meta(z, names)?;
    let start = read_pair_starts(z, names)?;
    let n = start.len() - 1;
    let (pairs, outcomes) = read_steps(z, names, &start)?;
    let initial = read_initial(z, names, n)?;
    let expert = expert(z, names, meta.expert)?;
    let mdp = FileMdp {
        name: meta.name.unwrap_or_else(|| stem.to_string()),
        action_names: meta.actions.unwrap_or_default(),
        start,
        pairs,
        outcomes,
        initial,
        expert,
        labels: meta.labels,
        observations: meta.observations,
        initial_states: meta.initial_states,
        components: meta.components,
        max_steps: meta.max_steps,
    };
    check(&mdp)?;
    Ok(mdp)
}

/// `meta`: the non-array fields, as the UTF-8 bytes of a JSON object.
fn read_meta<R: Read + Seek>(
    z: &mut NpzReader<R>,
    names: &[String],
) -> std::result::Result<Meta, String> {
    let meta = need(
        ints::<Ix1, R>(z, names, "meta")?,
        "meta",
        "`meta`, the UTF-8 bytes (uint8) of a JSON object with at least \"format\"",
    )?;
    let bytes: Vec<u8> = meta
        .iter()
        .map(|&b| {
            u8::try_from(b).map_err(|_| {
                "array `meta`: not bytes: write the UTF-8 bytes of the JSON object as uint8"
                    .to_string()
            })
        })
        .collect::<std::result::Result<_, _>>()?;
    let meta: Meta = serde_json::from_slice(&bytes).map_err(|e| {
        format!("array `meta`: {e}: write a JSON object of the fields of docs/mdp-format.md")
    })?;
    if meta.format != FORMAT {
        return Err(format!(
            "field `format`: \"{}\" is not \"{FORMAT}\": set it to \"{FORMAT}\"",
            meta.format
        ));
    }
    Ok(meta)
}

/// `n_actions`: per state the index of its first pair, and the number of pairs at the end.
fn read_pair_starts<R: Read + Seek>(
    z: &mut NpzReader<R>,
    names: &[String],
) -> std::result::Result<Vec<u32>, String> {
    let n_actions = need(
        ints::<Ix1, R>(z, names, "n_actions")?,
        "n_actions",
        "`n_actions`, per state its number of actions (int64, 1 to 8)",
    )?;
    let n = n_actions.len();
    if n == 0 {
        return Err("array `n_actions`: no states: give each state its number of actions".into());
    }
    let mut start = Vec::with_capacity(n + 1);
    start.push(0u32);
    for (s, &k) in n_actions.iter().enumerate() {
        if k < 1 || k > MAX_ACTIONS as i64 {
            return Err(format!(
                "array `n_actions[{s}]`: state {s} has {k} actions: give it between 1 and {MAX_ACTIONS} (a dead end is a self-loop)"
            ));
        }
        let total = *start.last().expect("start") as i64 + k;
        if total > u32::MAX as i64 / 2 {
            return Err(
                "array `n_actions`: more than 2^31 state-action pairs: split the MDP".into(),
            );
        }
        start.push(total as u32);
    }
    Ok(start)
}

/// `target`, `n_outcomes`, `prob_num`, `prob_den`: each pair's step (one successor, or a range
/// of the outcome list), its probabilities exact and summing to 1.
fn read_steps<R: Read + Seek>(
    z: &mut NpzReader<R>,
    names: &[String],
    start: &[u32],
) -> std::result::Result<(Vec<Step>, Vec<(Target, BigRational)>), String> {
    let n = start.len() - 1;
    let n_pairs = *start.last().expect("start") as usize;
    let target = need(
        ints::<Ix1, R>(z, names, "target")?,
        "target",
        "`target`, per outcome its state index, -1 (success) or -2 (failure)",
    )?;
    let n_outcomes = ints::<Ix1, R>(z, names, "n_outcomes")?;
    let counts: Vec<i64> = match &n_outcomes {
        Some(c) => {
            same_len(c.len(), "n_outcomes", n_pairs, "pairs")?;
            c.to_vec()
        }
        None => vec![1; n_pairs],
    };
    let total: i64 = counts.iter().sum();
    same_len(target.len(), "target", total.max(0) as usize, "outcomes")?;
    let (num, den) = match (
        ints::<Ix1, R>(z, names, "prob_num")?,
        ints::<Ix1, R>(z, names, "prob_den")?,
    ) {
        (Some(a), Some(b)) => {
            same_len(a.len(), "prob_num", target.len(), "outcomes")?;
            same_len(b.len(), "prob_den", target.len(), "outcomes")?;
            (a.to_vec(), b.to_vec())
        }
        (None, None) if n_outcomes.is_none() => (vec![1; target.len()], vec![1; target.len()]),
        _ => return Err("array `prob_num`, `prob_den`: give both (the exact probability of each outcome is prob_num / prob_den), or neither with one outcome a pair".into()),
    };
    let mut pairs = Vec::with_capacity(n_pairs);
    let mut outcomes = Vec::new();
    let mut k = 0usize;
    for s in 0..n {
        for a in 0..(start[s + 1] - start[s]) as usize {
            let field = format!("field `next[{s}][{a}]` (arrays `target`, `prob_num`, `prob_den`)");
            let c = counts[start[s] as usize + a];
            if c < 1 {
                return Err(format!(
                    "array `n_outcomes[{}]`: state {s} action {a} has {c} outcomes: give it at least 1",
                    start[s] as usize + a
                ));
            }
            let first = outcomes.len();
            let mut sum = BigRational::zero();
            for i in k..k + c as usize {
                let t = match target[i] {
                    SUCCESS => Target::Success,
                    FAILURE => Target::Failure,
                    j if j >= 0 && j < u32::MAX as i64 => Target::State(j as u32),
                    j => return Err(format!(
                        "{field}: state {s} action {a}: target {j} is not a state index, -1 (success) or -2 (failure): fix it"
                    )),
                };
                let p = prob(num[i], den[i], &format!("{field}: state {s} action {a}"))?;
                sum += &p;
                if !p.is_zero() {
                    outcomes.push((t, p));
                }
            }
            k += c as usize;
            if !sum.is_one() {
                return Err(format!(
                    "{field}: state {s} action {a}: probabilities sum to {}, not 1: fix them so they sum to exactly 1",
                    crate::rational::format(&sum)
                ));
            }
            pairs.push(if outcomes.len() == first + 1 {
                Step::Det(outcomes.pop().expect("one outcome").0)
            } else {
                Step::Stoch {
                    start: first as u32,
                    len: (outcomes.len() - first) as u32,
                }
            });
        }
    }
    Ok((pairs, outcomes))
}

/// `initial_state`, `initial_num`, `initial_den`: the exact initial distribution.
fn read_initial<R: Read + Seek>(
    z: &mut NpzReader<R>,
    names: &[String],
    n: usize,
) -> std::result::Result<Vec<(u32, BigRational)>, String> {
    let init = need(
        ints::<Ix1, R>(z, names, "initial_state")?,
        "initial_state",
        "`initial_state` with `initial_num` and `initial_den`, the exact initial distribution",
    )?;
    let inum = need(
        ints::<Ix1, R>(z, names, "initial_num")?,
        "initial_num",
        "the numerators of the initial probabilities",
    )?;
    let iden = need(
        ints::<Ix1, R>(z, names, "initial_den")?,
        "initial_den",
        "the denominators of the initial probabilities",
    )?;
    same_len(inum.len(), "initial_num", init.len(), "initial states")?;
    same_len(iden.len(), "initial_den", init.len(), "initial states")?;
    let mut initial = Vec::with_capacity(init.len());
    for i in 0..init.len() {
        let s = u32::try_from(init[i]).map_err(|_| {
            format!("field `initial` (array `initial_state[{i}]`): {} is not a state: use an index below {n}", init[i])
        })?;
        initial.push((
            s,
            prob(inum[i], iden[i], &format!("field `initial`: state {s}"))?,
        ));
    }
    Ok(initial)
}

/// The expert: `meta`'s `expert` (the JSON form), or the arrays `expert_policy` (per state an
/// action, -1 for none) or `expert_demonstrations` (shape (k, 2): state, action).
fn expert<R: Read + Seek>(
    z: &mut NpzReader<R>,
    names: &[String],
    meta: Option<RawExpert>,
) -> std::result::Result<Expert, String> {
    let policy = ints::<Ix1, R>(z, names, "expert_policy")?;
    let demos = ints::<Ix2, R>(z, names, "expert_demonstrations")?;
    let given = meta.is_some() as u8 + policy.is_some() as u8 + demos.is_some() as u8;
    if given > 1 {
        return Err("field `expert`: given twice (in `meta` and as an array): keep one".into());
    }
    if let Some(p) = policy {
        let choices = p
            .iter()
            .enumerate()
            .map(|(s, &a)| match a {
                -1 => Ok(RawChoice::None(())),
                a if (0..=255).contains(&a) => Ok(RawChoice::One(a as u8)),
                a => Err(format!(
                    "field `expert.policy[{s}]` (array `expert_policy`): action {a} of state {s} is not an action: use an index below its number of actions, or -1"
                )),
            })
            .collect::<std::result::Result<Vec<_>, String>>()?;
        return Ok(Expert::Policy(policy_masks(choices)?));
    }
    if let Some(d) = demos {
        if d.ncols() != 2 {
            return Err(format!(
                "array `expert_demonstrations`: shape ({}, {}): give one (state, action) row a pair, shape (k, 2)",
                d.nrows(),
                d.ncols()
            ));
        }
        return d
            .rows()
            .into_iter()
            .enumerate()
            .map(|(i, r)| match (u32::try_from(r[0]), u8::try_from(r[1])) {
                (Ok(s), Ok(a)) => Ok((s, a)),
                _ => Err(format!(
                    "field `expert.demonstrations[{i}]` (array `expert_demonstrations`): [{}, {}] is not a state-action pair of the MDP: use a state index and one of its actions",
                    r[0], r[1]
                )),
            })
            .collect::<std::result::Result<Vec<_>, String>>()
            .map(Expert::Demonstrations);
    }
    Ok(match meta {
        None => Expert::Default,
        Some(RawExpert::Demonstrations(d)) => Expert::Demonstrations(d),
        Some(RawExpert::Policy(p)) => Expert::Policy(policy_masks(p)?),
    })
}

/// The non-array fields of `m` as `meta`'s JSON object (with an expert that has sets of
/// equally good actions, which have no array).
fn meta_json(m: &FileMdp) -> String {
    let mut o = serde_json::Map::new();
    o.insert("format".into(), FORMAT.into());
    if let Expert::Policy(p) = &m.expert {
        if p.iter().any(|x| x.count_ones() > 1) {
            let entries = super::write::policy_entries(p);
            o.insert("expert".into(), serde_json::json!({ "policy": entries }));
        }
    }
    o.insert("name".into(), m.name.clone().into());
    if !m.action_names.is_empty() {
        o.insert("actions".into(), m.action_names.clone().into());
    }
    if let Some(k) = m.initial_states {
        o.insert("initial_states".into(), k.into());
    }
    if let Some(c) = &m.components {
        o.insert("components".into(), c.clone().into());
    }
    if let Some(t) = m.max_steps {
        o.insert("max_steps".into(), t.into());
    }
    for (field, list) in [("labels", &m.labels), ("observations", &m.observations)] {
        if let Some(l) = list {
            let v: Vec<serde_json::Value> = l
                .iter()
                .map(|x| serde_json::from_str(x.get()).expect("a stored value is JSON"))
                .collect();
            o.insert(field.into(), v.into());
        }
    }
    serde_json::Value::Object(o).to_string()
}

fn fit(x: &BigInt, what: &str) -> Result<i64> {
    x.to_i64().ok_or_else(|| {
        Error::Usage(format!(
            "{what} {x} does not fit in int64: write the MDP as JSON (its probabilities have no size limit)"
        ))
    })
}

/// `m` as npz bytes (see the module docs; deterministic MDPs omit `n_outcomes`, `prob_num`
/// and `prob_den`).
///
/// # Errors
/// A probability whose numerator or denominator does not fit in int64.
pub fn to_npz(m: &FileMdp) -> Result<Vec<u8>> {
    let one = BigRational::one();
    let det = m.is_deterministic();
    let n = m.n_states();
    let n_actions: Array1<i64> = (0..n).map(|s| m.n_actions(s) as i64).collect();
    let (mut counts, mut target, mut num, mut den) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for s in 0..n {
        for a in 0..m.n_actions(s) {
            let step = m.step(s, a);
            let mut c = 0;
            for (t, p) in m.outcomes_of(step, &one) {
                target.push(match t {
                    Target::State(j) => j as i64,
                    Target::Success => SUCCESS,
                    Target::Failure => FAILURE,
                });
                if !det {
                    num.push(fit(p.numer(), "probability numerator")?);
                    den.push(fit(p.denom(), "probability denominator")?);
                }
                c += 1;
            }
            counts.push(c as i64);
        }
    }
    let mut init = (Vec::new(), Vec::new(), Vec::new());
    for (s, p) in &m.initial {
        init.0.push(*s as i64);
        init.1
            .push(fit(p.numer(), "initial probability numerator")?);
        init.2
            .push(fit(p.denom(), "initial probability denominator")?);
    }
    let mut z = NpzWriter::new(std::io::Cursor::new(Vec::new()));
    let e = |e: ndarray_npy::WriteNpzError| Error::Other(format!("npz: {e}"));
    let arr = |v: Vec<i64>| Array1::from_vec(v);
    let meta: Array1<u8> = meta_json(m).into_bytes().into_iter().collect();
    z.add_array("meta", &meta).map_err(e)?;
    z.add_array("n_actions", &n_actions).map_err(e)?;
    if !det {
        z.add_array("n_outcomes", &arr(counts)).map_err(e)?;
        z.add_array("prob_num", &arr(num)).map_err(e)?;
        z.add_array("prob_den", &arr(den)).map_err(e)?;
    }
    z.add_array("target", &arr(target)).map_err(e)?;
    z.add_array("initial_state", &arr(init.0)).map_err(e)?;
    z.add_array("initial_num", &arr(init.1)).map_err(e)?;
    z.add_array("initial_den", &arr(init.2)).map_err(e)?;
    match &m.expert {
        Expert::Default => {}
        Expert::Policy(p) if p.iter().all(|x| x.count_ones() <= 1) => {
            let v: Array1<i64> = p
                .iter()
                .map(|&x| {
                    if x == 0 {
                        -1
                    } else {
                        x.trailing_zeros() as i64
                    }
                })
                .collect();
            z.add_array("expert_policy", &v).map_err(e)?;
        }
        // Sets of equally good actions: in `meta` (see `meta_json`).
        Expert::Policy(_) => {}
        Expert::Demonstrations(d) => {
            let mut a = Array2::<i64>::zeros((d.len(), 2));
            for (i, &(s, x)) in d.iter().enumerate() {
                a[[i, 0]] = s as i64;
                a[[i, 1]] = x as i64;
            }
            z.add_array("expert_demonstrations", &a).map_err(e)?;
        }
    }
    Ok(z.finish().map_err(e)?.into_inner())
}

/// Writes `m` to `path` as npz, atomically.
///
/// # Errors
/// As [`to_npz`], or the file cannot be written.
pub fn write(m: &FileMdp, path: &Path) -> Result<()> {
    crate::fsutil::write(path, &to_npz(m)?)
}
