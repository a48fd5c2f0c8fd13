//! A user's own reward table: one value per state-action pair of
//! [`crate::mdp::pairs::Pairs`], read from JSONL or CSV and turned into exact rational rewards
//! of a reward row.
//!
//! **Formats.** JSONL, one object a line: `{"id": 17, "value": 0.25}` (other keys ignored;
//! `value` a JSON number or a string holding a decimal or `a/b`). CSV: `id,value` per line,
//! an optional header `id,value`. Blank lines are skipped. The format is chosen by the file's
//! extension (`.csv` is CSV, anything else JSONL).
//!
//! **Kinds.** `d`: the discriminator's probability `D(s, a)` in `(0, 1)`; `logit`: its logit
//! `h = log D - log(1 - D)`; `reward`: the per-step reward itself.
//!
//! **Guarantees.** For `d` and `logit` the row's formula is applied in `f64` (through the
//! stable logit of [`super::logit`] and [`RewardFn::from_logit`]), and each resulting double
//! is converted to the rational it exactly is: the solve is exact *for these doubles*
//! ([`TableGuarantee::ExactForDoubles`]). For `reward` the values are taken exactly as
//! written, decimals included (`0.1` is 1/10) ([`TableGuarantee::Exact`]).
//!
//! # Complexity
//! Reading: O(file size). Conversion: O(n_pairs) hash operations plus one exact conversion
//! per distinct value.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use num_rational::BigRational;
use num_traits::ToPrimitive;
use rayon::prelude::*;

use super::{logit, RewardFn};
use crate::error::{Error, Result};
use crate::mdp::pairs::FibMap;

mod lines;
use lines::{line_chunks, parse_chunk, LineOut};

/// What a table's values are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TableKind {
    /// The discriminator's probability of "expert", in `(0, 1)`.
    D,
    /// Its logit `log D - log(1 - D)`, any finite number.
    Logit,
    /// The per-step reward.
    Reward,
}

impl TableKind {
    /// `d`, `logit` or `reward`.
    pub fn name(self) -> &'static str {
        match self {
            TableKind::D => "d",
            TableKind::Logit => "logit",
            TableKind::Reward => "reward",
        }
    }
}

impl fmt::Display for TableKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TableKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "d" | "D" => Ok(TableKind::D),
            "logit" => Ok(TableKind::Logit),
            "reward" => Ok(TableKind::Reward),
            _ => Err(format!(
                "unknown table kind '{s}': use d (the discriminator's probability), logit or reward"
            )),
        }
    }
}

/// What the rewards of a table are known to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum TableGuarantee {
    /// Exactly the values written (kind `reward`).
    #[serde(rename = "exact")]
    Exact,
    /// The row's `f64` formula applied to the inputs, each resulting double taken exactly
    /// (kinds `d` and `logit`).
    #[serde(rename = "exact-for-doubles")]
    ExactForDoubles,
}

impl TableGuarantee {
    /// `exact` or `exact-for-doubles`.
    pub fn name(self) -> &'static str {
        match self {
            TableGuarantee::Exact => "exact",
            TableGuarantee::ExactForDoubles => "exact-for-doubles",
        }
    }
}

/// One value as written: a double (kinds `d`, `logit`) or an exact rational (`reward`).
#[derive(Clone, Debug, PartialEq)]
pub enum TableValue {
    /// Parsed to the nearest double (a decimal) or the double nearest `a/b`.
    Float(f64),
    /// Exactly the decimal or fraction written (boxed: a table of doubles holds a million of
    /// these, and the box keeps each to two words).
    Exact(Box<BigRational>),
}

/// A validated table: one value per pair id `0..n_pairs`.
#[derive(Clone, Debug)]
pub struct Table {
    /// The file it came from (for messages).
    pub path: PathBuf,
    /// What the values are.
    pub kind: TableKind,
    /// Per pair id; for kind `reward` every value is [`TableValue::Exact`], otherwise
    /// [`TableValue::Float`].
    pub values: Vec<TableValue>,
    /// Per pair id, the line it was read from (1-based).
    pub lines: Vec<u32>,
}

/// Per-pair exact rewards, with equal rewards shared.
#[derive(Clone, Debug, PartialEq)]
pub struct PairRewards {
    /// The distinct rewards.
    pub values: Vec<BigRational>,
    /// Per distinct reward, its double: exactly the value where that is a double (a learned
    /// `D`'s rewards always are), else the nearest. The float sweeps read these, so the
    /// exact values are converted once, not once per solve.
    pub floats: Vec<f64>,
    /// Per pair id, an index into `values`.
    pub index: Vec<u32>,
    /// What they are known to be.
    pub guarantee: TableGuarantee,
}

impl PairRewards {
    /// The reward of pair `id`.
    pub fn get(&self, id: usize) -> &BigRational {
        &self.values[self.index[id] as usize]
    }

    /// Rewards given exactly per pair, equal ones shared.
    pub fn from_exact(per_pair: impl IntoIterator<Item = BigRational>) -> PairRewards {
        let mut intern: HashMap<BigRational, u32> = HashMap::new();
        let mut values = Vec::new();
        let index = per_pair
            .into_iter()
            .map(|v| {
                *intern.entry(v).or_insert_with_key(|v| {
                    values.push(v.clone());
                    values.len() as u32 - 1
                })
            })
            .collect();
        PairRewards {
            floats: values.iter().map(crate::rational::to_f64).collect(),
            values,
            index,
            guarantee: TableGuarantee::Exact,
        }
    }
}

/// Reads and validates a table for a task with `n_pairs` pairs.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read; [`Error::Malformed`] naming the line and field
/// for a bad line, a duplicate or unknown id, a non-finite value or a `D` outside `(0, 1)`;
/// [`Error::Usage`] naming the file for missing ids.
pub fn read_table(path: &Path, kind: TableKind, n_pairs: usize) -> Result<Table> {
    read_lines(path, kind)?.validate(n_pairs)
}

/// A table's lines read and parsed, not yet checked against the task (which ids exist):
/// reading does not wait for the task's pairs ([`TableLines::validate`] does).
pub struct TableLines {
    path: PathBuf,
    kind: TableKind,
    /// Per chunk in file order: its lines, and the error that ended it.
    chunks: Vec<(Vec<LineOut>, Option<Error>)>,
}

/// Reads and parses the lines of the table at `path` (CSV for a `.csv` name, else JSONL).
///
/// # Errors
/// [`Error::Io`] if the file cannot be read; the rest is reported by
/// [`TableLines::validate`], in the order a sequential reader would meet it.
pub fn read_lines(path: &Path, kind: TableKind) -> Result<TableLines> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    Ok(parse_lines(path, &text, csv, kind))
}

/// [`read_table`] on text already in memory (`csv` selects the format).
///
/// # Errors
/// As [`read_table`].
pub fn parse_table(
    path: &Path,
    text: &str,
    csv: bool,
    kind: TableKind,
    n_pairs: usize,
) -> Result<Table> {
    parse_lines(path, text, csv, kind).validate(n_pairs)
}

/// The lines of `text` parsed in parallel chunks; [`TableLines::validate`] merges them in file
/// order, so the first error reported is the one a sequential reader would meet first.
///
/// A chunk numbers its lines from its own start (counting them apart first was a tenth of
/// the reading); the numbers are made absolute here.
fn parse_lines(path: &Path, text: &str, csv: bool, kind: TableKind) -> TableLines {
    let parsed: Vec<_> = line_chunks(text, 64)
        .par_iter()
        .enumerate()
        .map(|(i, chunk)| parse_chunk(path, chunk, i == 0, csv, kind))
        .collect();
    let mut before = 0usize;
    let chunks = parsed
        .into_iter()
        .map(|(mut outs, mut err, lines)| {
            for o in &mut outs {
                o.line = o
                    .line
                    .saturating_add(u32::try_from(before).unwrap_or(u32::MAX));
            }
            if let Some(Error::Malformed { line, .. }) = &mut err {
                *line += before;
            }
            before += lines;
            (outs, err)
        })
        .collect();
    TableLines {
        path: path.to_path_buf(),
        kind,
        chunks,
    }
}

impl TableLines {
    /// The table if its lines are well formed and their ids are exactly `0..n` for `n` lines,
    /// which is what a table of a task with `n` pairs is; otherwise the lines, for
    /// [`TableLines::validate`] against the task. Lets a caller form a table's rewards
    /// before the task's pairs are known, and check the count after.
    pub fn dense(self) -> std::result::Result<Table, TableLines> {
        let n: usize = self.chunks.iter().map(|(outs, _)| outs.len()).sum();
        let mut seen = vec![false; n];
        let ok = self.chunks.iter().all(|(outs, err)| {
            err.is_none()
                && outs.iter().all(|o| {
                    o.value.is_ok() && o.id < n && !std::mem::replace(&mut seen[o.id], true)
                })
        });
        if !ok {
            return Err(self);
        }
        let mut values: Vec<Option<TableValue>> = vec![None; n];
        let mut lines = vec![0; n];
        for o in self.chunks.into_iter().flat_map(|(outs, _)| outs) {
            lines[o.id] = o.line;
            values[o.id] = o.value.ok();
        }
        Ok(Table {
            path: self.path,
            kind: self.kind,
            values: values.into_iter().flatten().collect(),
            lines,
        })
    }

    /// The table for a task with `n_pairs` pairs: ids in range, each exactly once.
    ///
    /// # Errors
    /// As [`read_table`].
    pub fn validate(self, n_pairs: usize) -> Result<Table> {
        let path = self.path;
        let mut values: Vec<Option<TableValue>> = vec![None; n_pairs];
        let mut line_of: Vec<u32> = vec![0; n_pairs];
        for (outs, err) in self.chunks {
            for o in outs {
                let bad = |field: &str, message: String| Error::Malformed {
                    path: path.clone(),
                    line: o.line as usize,
                    field: field.to_string(),
                    message,
                };
                if o.id >= n_pairs {
                    let m = format!(
                        "id {} does not exist (this task has ids 0..{}); regenerate the table from `states --pairs` of the same env and variant",
                        o.id,
                        n_pairs.saturating_sub(1)
                    );
                    return Err(bad("id", m));
                }
                if values[o.id].is_some() {
                    return Err(bad(
                        "id",
                        format!(
                            "id {} appears twice (first on line {}); keep one value per pair",
                            o.id, line_of[o.id]
                        ),
                    ));
                }
                values[o.id] = Some(o.value.map_err(|m| bad("value", m))?);
                line_of[o.id] = o.line;
            }
            if let Some(e) = err {
                return Err(e);
            }
        }
        let missing: Vec<usize> = (0..n_pairs).filter(|&k| values[k].is_none()).collect();
        if let Some(&first) = missing.first() {
            let shown: Vec<String> = missing.iter().take(5).map(|k| k.to_string()).collect();
            return Err(Error::Usage(format!(
                "{}: field `id`: {} of {n_pairs} pairs have no value (ids {}{}); write one line for every pair of `states --pairs` (first missing: {first})",
                path.display(),
                missing.len(),
                shown.join(", "),
                if missing.len() > 5 { ", ..." } else { "" }
            )));
        }
        Ok(Table {
            path,
            kind: self.kind,
            values: values.into_iter().flatten().collect(),
            lines: line_of,
        })
    }
}

impl Table {
    /// Back to its lines, in file order: [`TableLines::validate`] against another pair count
    /// then reports what it would have reported on the file.
    pub fn into_lines(self) -> TableLines {
        let mut outs: Vec<LineOut> = self
            .values
            .into_iter()
            .zip(self.lines)
            .enumerate()
            .map(|(id, (value, line))| LineOut {
                line,
                id,
                value: Ok(value),
            })
            .collect();
        outs.sort_unstable_by_key(|o| o.line);
        TableLines {
            path: self.path,
            kind: self.kind,
            chunks: vec![(outs, None)],
        }
    }
}

/// The table's exact per-pair rewards under `row`.
///
/// For kinds `d` and `logit`, each pair's reward is `row.from_logit(h)` in `f64` (with
/// `h = logit(D)` for kind `d`), converted exactly; for kind `reward`, the values themselves
/// (the row does not enter). DAC's absorbing-state reward is not part of the table: pass it to
/// the solver separately.
///
/// # Errors
/// [`Error::Malformed`] when the row's formula is not finite at some value (FAIRL's `-h e^h`
/// overflows for `h > 709`), naming the pair id.
pub fn table_rewards(table: &Table, row: RewardFn) -> Result<PairRewards> {
    if table.kind == TableKind::Reward {
        return Ok(PairRewards::from_exact(table.values.iter().map(
            |v| match v {
                TableValue::Exact(q) => (**q).clone(),
                TableValue::Float(x) => BigRational::from_float(*x).unwrap_or_default(),
            },
        )));
    }
    let x_of = |v: &TableValue| match v {
        TableValue::Float(x) => *x,
        TableValue::Exact(q) => q.to_f64().unwrap_or(f64::NAN),
    };
    let logits: Vec<f64> = table
        .values
        .par_iter()
        .map(|v| match table.kind {
            TableKind::D => logit(x_of(v)),
            _ => x_of(v),
        })
        .collect();
    logit_rewards(&logits, row).map_err(|(id, r)| {
        let (line, x) = (table.lines[id] as usize, x_of(&table.values[id]));
        not_finite(&table.path, line, id, row, table.kind, x, r)
    })
}

/// Per position, the first position holding an equal key. A learned `D` gives nearly every
/// pair its own value, and one hash map over a million keys misses the cache on every insert;
/// so the positions are first split by hash into buckets whose maps stay in cache (a stable
/// counting sort: positions increase within a bucket, so the first insert of a key is its
/// first position), and the buckets, independent, are resolved in parallel.
///
/// # Complexity
/// O(n) work and memory, two passes over `keys`, one over the buckets and one scatter.
fn first_equal(keys: &[u64]) -> Vec<u32> {
    const PER_BUCKET: usize = 4096;
    let n = keys.len();
    let bits = (n / PER_BUCKET)
        .max(1)
        .next_power_of_two()
        .trailing_zeros()
        .min(12);
    // Middle bits of the product: the maps' own hash (`FibMap`, the same product) reads its
    // top and bottom bits, which must still differ within a bucket.
    let mask = (1u64 << bits) - 1;
    let bucket = |k: u64| ((k.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) & mask) as usize;
    let mut start = vec![0usize; (1 << bits) + 1];
    for &k in keys {
        start[bucket(k) + 1] += 1;
    }
    for b in 0..1 << bits {
        start[b + 1] += start[b];
    }
    let mut order = vec![0u32; n];
    let mut fill = start.clone();
    for (i, &k) in keys.iter().enumerate() {
        let b = bucket(k);
        order[fill[b]] = i as u32;
        fill[b] += 1;
    }
    // Per slot of `order`, the first position of its key: bucket slices are disjoint.
    let mut first_in_order = vec![0u32; n];
    let mut slices = Vec::with_capacity(1 << bits);
    let mut rest = first_in_order.as_mut_slice();
    for b in 0..1 << bits {
        let (head, tail) = rest.split_at_mut(start[b + 1] - start[b]);
        slices.push((b, head));
        rest = tail;
    }
    slices
        .into_par_iter()
        .for_each_init(FibMap::<u64, u32>::default, |map, (b, out)| {
            map.clear();
            for (o, &i) in out.iter_mut().zip(&order[start[b]..start[b + 1]]) {
                *o = *map.entry(keys[i as usize]).or_insert(i);
            }
        });
    let mut first = vec![0u32; n];
    for (&i, &f) in order.iter().zip(&first_in_order) {
        first[i as usize] = f;
    }
    first
}

/// The error for a row whose reward is not finite at pair `id`, whose value (of `kind`) is
/// `x`, read from `path` at `line`.
pub fn not_finite(
    path: &Path,
    line: usize,
    id: usize,
    row: RewardFn,
    kind: TableKind,
    x: f64,
    r: f64,
) -> Error {
    Error::Malformed {
        path: path.to_path_buf(),
        line,
        field: "value".to_string(),
        message: format!(
            "id {id}: reward `{}` is not finite at {kind} = {x} (it gives {r}); use a smaller logit or another row",
            row.name()
        ),
    }
}

/// The exact per-pair rewards of `row` at the logits `h` (one per pair id): each
/// `row.from_logit(h)` in `f64`, converted exactly, equal doubles sharing one value (in order
/// of first use). `Err((id, reward))` names the first pair whose reward is not finite.
pub fn logit_rewards(h: &[f64], row: RewardFn) -> std::result::Result<PairRewards, (usize, f64)> {
    let r: Vec<f64> = h.par_iter().map(|&x| row.from_logit(x)).collect();
    if let Some(id) = r.par_iter().position_first(|v| !v.is_finite()) {
        return Err((id, r[id]));
    }
    // -0.0 and 0.0 are one reward.
    let keys: Vec<u64> = r
        .par_iter()
        .map(|&v| if v == 0.0 { 0 } else { v.to_bits() })
        .collect();
    let first = first_equal(&keys);
    // Distinct rewards numbered in order of first use; their exact values, one big-integer
    // allocation each, converted in parallel.
    let mut firsts = Vec::new();
    let mut index: Vec<u32> = Vec::with_capacity(r.len());
    for (id, &f) in first.iter().enumerate() {
        let k = if f as usize == id {
            firsts.push(id as u32);
            firsts.len() as u32 - 1
        } else {
            index[f as usize]
        };
        index.push(k);
    }
    let floats: Vec<f64> = firsts
        .par_iter()
        .map(|&id| {
            if r[id as usize] == 0.0 {
                0.0
            } else {
                r[id as usize]
            }
        })
        .collect();
    let values = floats
        .par_iter()
        .map(|&v| crate::rational::exact_double(v).unwrap_or_default())
        .collect();
    Ok(PairRewards {
        values,
        floats,
        index,
        guarantee: TableGuarantee::ExactForDoubles,
    })
}
