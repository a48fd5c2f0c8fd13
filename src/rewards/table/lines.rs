//! One line of a reward table: cutting the text into chunks, finding each line's `id` and
//! `value` (CSV, the common JSONL line in one pass, flat JSON objects, then serde), and parsing
//! the value of a table's kind. [`super::TableLines::validate`] checks the result against the
//! task.
//!
//! # Complexity
//! O(line length) per line; [`line_chunks`] O(file size).

use std::path::Path;

use num_traits::ToPrimitive;

use super::{TableKind, TableValue};
use crate::error::Error;

/// One parsed line: its id (checked against the task by [`TableLines::validate`]) and its
/// value or what is wrong with it.
pub(super) struct LineOut {
    pub(super) line: u32,
    pub(super) id: usize,
    pub(super) value: std::result::Result<TableValue, String>,
}

/// `text` cut at line ends into about `n` pieces.
pub(super) fn line_chunks(text: &str, n: usize) -> Vec<&str> {
    let target = text.len() / n + 1;
    let mut pieces = Vec::new();
    let mut start = 0;
    while start < text.len() {
        let mut end = (start + target).min(text.len());
        while end < text.len() && !text.is_char_boundary(end) {
            end += 1;
        }
        end = match text[end..].find('\n') {
            Some(k) if end < text.len() => end + k + 1,
            _ => text.len(),
        };
        pieces.push(&text[start..end]);
        start = end;
    }
    pieces
}

/// Parses the lines of one chunk until the first error that ends reading (a line that is
/// not a table line, an id that is not an integer); value errors are kept per line, to be
/// reported after the range and duplicate checks, as a sequential reader would.
pub(super) fn parse_chunk(
    path: &Path,
    chunk: &str,
    first_chunk: bool,
    csv: bool,
    kind: TableKind,
) -> (Vec<LineOut>, Option<Error>, usize) {
    let mut outs = Vec::new();
    let mut lines = 0;
    for (i, line) in chunk.lines().enumerate() {
        let ln = i + 1;
        lines = ln;
        // Unicode trimming only where an end may need it.
        let edge = |c: Option<&u8>| c.is_some_and(|&c| c.is_ascii_whitespace() || c >= 0x80);
        let line = if edge(line.as_bytes().first()) || edge(line.as_bytes().last()) {
            line.trim()
        } else {
            line
        };
        if line.is_empty() {
            continue;
        }
        let bad = |field: &str, message: String| Error::Malformed {
            path: path.to_path_buf(),
            line: ln,
            field: field.to_string(),
            message,
        };
        let fields = if csv {
            match split_csv(line) {
                Some(("id", _)) if ln == 1 && first_chunk => continue,
                Some(p) => Ok(p),
                None => Err(bad(
                    "value",
                    format!("expected `id,value`, got `{line}`; write one `id,value` a line"),
                )),
            }
        } else {
            jsonl_fields(line).map_err(|(f, m)| bad(f, m))
        };
        let (id_text, value_text) = match fields {
            Ok(f) => f,
            Err(e) => return (outs, Some(e), lines),
        };
        let id: usize = match id_text.parse() {
            Ok(id) => id,
            Err(_) => {
                let m = format!(
                    "`{id_text}` is not a pair id; use the integer `id` of `states --pairs`"
                );
                return (outs, Some(bad("id", m)), lines);
            }
        };
        outs.push(LineOut {
            line: u32::try_from(ln).unwrap_or(u32::MAX),
            id,
            value: parse_value(value_text, kind),
        });
    }
    (outs, None, lines)
}

/// `id` and `value` of a CSV line (quotes around either are allowed).
pub(super) fn split_csv(line: &str) -> Option<(&str, &str)> {
    let (a, b) = line.split_once(',')?;
    Some((unquote(a), unquote(b)))
}

pub(super) fn unquote(s: &str) -> &str {
    let s = s.trim();
    s.strip_prefix('"')
        .and_then(|s| s.strip_suffix('"'))
        .unwrap_or(s)
}

#[derive(serde::Deserialize)]
pub(super) struct Line<'a> {
    #[serde(borrow)]
    id: Option<&'a serde_json::value::RawValue>,
    #[serde(borrow)]
    value: Option<&'a serde_json::value::RawValue>,
}

/// `id` and `value` of a flat JSON object whose values are numbers or strings without escapes
/// (what every writer of such a table produces); `None` sends the line to the full parser.
///
/// Why: serde's borrowed parse of 1.7M lines (GoToDoor) cost most of the table's reading.
pub(super) fn flat_fields(line: &str) -> Option<(&str, &str)> {
    let b = line.as_bytes();
    let ws = |i: &mut usize| {
        while *i < b.len() && b[*i].is_ascii_whitespace() {
            *i += 1;
        }
    };
    let mut i = 0;
    ws(&mut i);
    if b.get(i) != Some(&b'{') {
        return None;
    }
    i += 1;
    let (mut id, mut value) = (None, None);
    loop {
        ws(&mut i);
        if b.get(i) != Some(&b'"') {
            return None;
        }
        let k0 = i + 1;
        let k1 = k0 + line[k0..].find('"')?;
        let key = &line[k0..k1];
        i = k1 + 1;
        ws(&mut i);
        if b.get(i) != Some(&b':') {
            return None;
        }
        i += 1;
        ws(&mut i);
        let (v, end) = if b.get(i) == Some(&b'"') {
            if key == "id" {
                return None;
            }
            let v0 = i + 1;
            let v1 = v0 + line[v0..].find('"')?;
            (&line[v0..v1], v1 + 1)
        } else {
            let v1 =
                i + line[i..].find(|c: char| c == ',' || c == '}' || c.is_ascii_whitespace())?;
            let v = &line[i..v1];
            if v.is_empty()
                || !v
                    .bytes()
                    .all(|c| c.is_ascii_alphanumeric() || b"+-.".contains(&c))
            {
                return None;
            }
            (v, v1)
        };
        if v.contains('\\') {
            return None;
        }
        let slot = match key {
            "id" => &mut id,
            "value" => &mut value,
            _ => &mut None,
        };
        if slot.is_some() {
            return None;
        }
        *slot = Some(v);
        i = end;
        ws(&mut i);
        match b.get(i) {
            Some(b',') => i += 1,
            Some(b'}') => {
                i += 1;
                ws(&mut i);
                // JSON literals that are not numbers go to the full parser and its messages.
                let numeric = |t: &str| {
                    t.bytes()
                        .all(|c| c.is_ascii_digit() || b"+-.eE/".contains(&c))
                };
                return match (id, value) {
                    (Some(a), Some(v)) if i == b.len() && numeric(a) && numeric(v) => Some((a, v)),
                    _ => None,
                };
            }
            _ => return None,
        }
    }
}

/// `id` and `value` of the line every writer of a table produces, `{"id": N, "value": X}` in
/// that order (spaces optional, `X` a bare number), found in one pass over its bytes; `None`
/// sends the line to [`flat_fields`].
///
/// Why: even the flat parse's searches cost about 200 ns of a GoToDoor line's 400.
pub(super) fn common_fields(line: &str) -> Option<(&str, &str)> {
    let b = line.as_bytes();
    let mut i = 0;
    let skip_ws = |i: &mut usize| {
        while b.get(*i) == Some(&b' ') {
            *i += 1;
        }
    };
    let lit = |i: &mut usize, s: &[u8]| {
        let ok = b.get(*i..*i + s.len()) == Some(s);
        *i += s.len();
        ok
    };
    let token = |i: &mut usize, ok: fn(u8) -> bool| {
        let start = *i;
        while b.get(*i).is_some_and(|&c| ok(c)) {
            *i += 1;
        }
        (start < *i).then(|| &line[start..*i])
    };
    if !lit(&mut i, b"{\"id\":") {
        return None;
    }
    skip_ws(&mut i);
    let id = token(&mut i, |c| c.is_ascii_digit())?;
    skip_ws(&mut i);
    if !lit(&mut i, b",") {
        return None;
    }
    skip_ws(&mut i);
    if !lit(&mut i, b"\"value\":") {
        return None;
    }
    skip_ws(&mut i);
    let value = token(&mut i, |c| c.is_ascii_digit() || b"+-.eE".contains(&c))?;
    skip_ws(&mut i);
    (lit(&mut i, b"}") && i == b.len()).then_some((id, value))
}

/// `id` and `value` of a JSONL line as text (a string value without its quotes).
pub(super) fn jsonl_fields(
    line: &str,
) -> std::result::Result<(&str, &str), (&'static str, String)> {
    if let Some(f) = common_fields(line).or_else(|| flat_fields(line)) {
        return Ok(f);
    }
    let l: Line = serde_json::from_str(line).map_err(|e| {
        if line.contains("NaN") || line.contains("Infinity") {
            (
                "value",
                "not finite (NaN or Infinity); every value must be a finite number".to_string(),
            )
        } else {
            (
                "value",
                format!("not a JSON object ({e}); write {{\"id\": N, \"value\": X}} a line"),
            )
        }
    })?;
    let id =
        l.id.ok_or(("id", "missing; write {\"id\": N, \"value\": X}".to_string()))?
            .get();
    let value = l
        .value
        .ok_or((
            "value",
            "missing; write {\"id\": N, \"value\": X}".to_string(),
        ))?
        .get();
    let value = match value.strip_prefix('"').and_then(|v| v.strip_suffix('"')) {
        Some(v) if v.contains('\\') => {
            return Err((
                "value",
                format!("`{v}`: write the number without escapes, e.g. \"1/3\""),
            ))
        }
        Some(v) => v,
        None => value,
    };
    Ok((id, value))
}

/// One value of a table of the given kind.
pub(super) fn parse_value(text: &str, kind: TableKind) -> std::result::Result<TableValue, String> {
    let text = text.trim();
    let fraction = text.contains('/');
    // Exact parsing costs a big-integer gcd: only for the kind and form that need it.
    let exact = if kind == TableKind::Reward || fraction {
        crate::rational::parse(text)
    } else {
        None
    };
    let non_finite = || {
        format!("`{text}` is not finite; every value must be a finite number (a decimal or a/b)")
    };
    match kind {
        TableKind::Reward => match exact {
            Some(q) => Ok(TableValue::Exact(Box::new(q))),
            None if is_non_finite(text) => Err(non_finite()),
            None => Err(format!(
                "`{text}` is not a number; write a decimal (0.25, 1e-3) or a fraction a/b"
            )),
        },
        TableKind::D | TableKind::Logit => {
            let x = if fraction {
                exact.map(|q| q.to_f64().unwrap_or(f64::NAN))
            } else {
                text.parse::<f64>().ok()
            };
            let x = match x {
                Some(x) if x.is_finite() => x,
                Some(_) => return Err(non_finite()),
                None if is_non_finite(text) => return Err(non_finite()),
                None => {
                    return Err(format!(
                        "`{text}` is not a number; write a decimal (0.25, 1e-3) or a fraction a/b"
                    ))
                }
            };
            if kind == TableKind::D && !(x > 0.0 && x < 1.0) {
                return Err(format!(
                    "D = {text} is outside (0, 1), where the logit is infinite; clip D (e.g. to [1e-12, 1 - 1e-12]) or write the logit with --table-kind logit"
                ));
            }
            Ok(TableValue::Float(x))
        }
    }
}

pub(super) fn is_non_finite(text: &str) -> bool {
    let t = text.trim_start_matches(['+', '-']).to_ascii_lowercase();
    matches!(t.as_str(), "nan" | "inf" | "infinity")
}
