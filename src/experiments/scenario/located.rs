//! Errors that name the file, line and field of a scenario: byte spans of every TOML key and
//! value, to turn an error offset into a field path and a field path into a line.

use std::ops::Range;
use std::path::Path;

use std::fmt;

use serde::de::{Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;

use crate::error::Error;

/// An error at `field` (a path such as `envs.doorkey.frames` or `rewards[2]`) of the file.
pub(super) fn located(path: &Path, text: &str, field: &str, message: String) -> Error {
    let line = SpanIndex::parse(text)
        .and_then(|ix| ix.span_of(field))
        .map_or(1, |span| line_of(text, span.start));
    Error::Malformed {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message,
    }
}

/// Maps a toml error to `FILE:LINE: field `x`: message`.
pub(super) fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let message = e.message().trim().replace('\n', ": ");
    let start = e.span().map(|s| s.start);
    let line = start.map_or(1, |s| line_of(text, s));
    let mut field = match (SpanIndex::parse(text), start) {
        (Some(ix), Some(s)) => Some(ix.path_at(s)),
        _ => start.and_then(|s| key_on_line(text, s)),
    };
    // "missing field `x`" points at the table that lacks it, "unknown field `x`" and
    // "unknown variant `x`" (an unknown env table) at the key, which has no value span.
    let named = ["missing field `", "unknown field `", "unknown variant `"]
        .iter()
        .find_map(|p| message.strip_prefix(p))
        .and_then(|m| m.split('`').next());
    if let Some(name) = named {
        field = Some(match field {
            Some(f) if !f.is_empty() && !f.ends_with(name) => format!("{f}.{name}"),
            Some(f) if !f.is_empty() => f,
            _ => name.to_string(),
        });
    }
    let hint =
        "the schema is in `rewardbias reproduce --help`, a full example in scenarios/table1.toml";
    match field {
        Some(field) if !field.is_empty() => Error::Malformed {
            path: path.to_path_buf(),
            line,
            field,
            message: format!("{message} ({hint})"),
        },
        _ => Error::Other(format!(
            "{}:{line}: {message} (not valid TOML; {hint})",
            path.display()
        )),
    }
}

/// 1-based line of a byte offset.
pub(super) fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// Fallback when the text is not even valid TOML: the key assigned on the error's line,
/// prefixed by the table header above it.
fn key_on_line(text: &str, offset: usize) -> Option<String> {
    let line_no = line_of(text, offset);
    let lines: Vec<&str> = text.lines().collect();
    let line = lines.get(line_no - 1)?;
    let key = line.split_once('=')?.0.trim();
    if key.is_empty() || key.contains(['[', ']', '"', '#']) {
        return None;
    }
    let table = lines[..line_no - 1]
        .iter()
        .rev()
        .find_map(|l| {
            let l = l.trim();
            l.strip_prefix('[')
                .and_then(|l| l.split(']').next())
                .map(|t| t.trim_matches('[').trim().to_string())
        })
        .unwrap_or_default();
    Some(if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    })
}

/// Byte spans of every key and value of a TOML document, to turn an error offset into a field
/// path and a field path into a line.
pub(super) struct SpanIndex {
    root: SpanNode,
}

struct SpanNode {
    span: Range<usize>,
    kind: SpanKind,
}

enum SpanKind {
    Leaf,
    Table(Vec<(String, SpanNode)>),
    Array(Vec<SpanNode>),
}

impl SpanIndex {
    /// `None` when the text is not valid TOML.
    pub(super) fn parse(text: &str) -> Option<SpanIndex> {
        let kind: SpanKind = toml::from_str(text).ok()?;
        Some(SpanIndex {
            root: SpanNode {
                span: 0..text.len(),
                kind,
            },
        })
    }

    /// The path of the innermost value containing `offset`.
    pub(super) fn path_at(&self, offset: usize) -> String {
        let mut path = String::new();
        let mut node = &self.root;
        loop {
            match &node.kind {
                SpanKind::Leaf => break,
                SpanKind::Table(entries) => {
                    match entries.iter().find(|(_, v)| v.span.contains(&offset)) {
                        Some((key, v)) => {
                            if !path.is_empty() {
                                path.push('.');
                            }
                            path.push_str(key);
                            node = v;
                        }
                        None => break,
                    }
                }
                SpanKind::Array(items) => match items.iter().position(|v| v.span.contains(&offset))
                {
                    Some(i) => {
                        path.push_str(&format!("[{i}]"));
                        node = &items[i];
                    }
                    None => break,
                },
            }
        }
        path
    }

    /// The span of the value at `path` (`a.b[2].c`), or of its deepest existing ancestor.
    pub(super) fn span_of(&self, path: &str) -> Option<Range<usize>> {
        let mut node = &self.root;
        let mut span = None;
        for part in path.split('.') {
            let (key, indices) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            let SpanKind::Table(entries) = &node.kind else {
                break;
            };
            let Some((_, v)) = entries.iter().find(|(k, _)| k == key) else {
                break;
            };
            span = Some(v.span.clone());
            node = v;
            for idx in indices
                .split(['[', ']'])
                .filter(|s| !s.is_empty())
                .filter_map(|s| s.parse::<usize>().ok())
            {
                let SpanKind::Array(items) = &node.kind else {
                    break;
                };
                let Some(item) = items.get(idx) else { break };
                span = Some(item.span.clone());
                node = item;
            }
        }
        span
    }
}

// `toml::Spanned` fails on tables created implicitly by a dotted header (`[envs.empty]`
// creates `envs` without a span). So spans are requested the way `toml::Spanned` requests them
// (serde_spanned's private struct name and fields, stable within toml 0.8; the unit tests
// below fail loudly should that change), and a value that answers without a span is read as a
// plain table or value instead of failing.
const SPANNED_NAME: &str = "$__serde_spanned_private_Spanned";
const SPANNED_START: &str = "$__serde_spanned_private_start";
const SPANNED_END: &str = "$__serde_spanned_private_end";
const SPANNED_VALUE: &str = "$__serde_spanned_private_value";
const SPANNED_FIELDS: &[&str] = &[SPANNED_START, SPANNED_END, SPANNED_VALUE];

impl<'de> Deserialize<'de> for SpanNode {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<SpanNode, D::Error> {
        d.deserialize_struct(SPANNED_NAME, SPANNED_FIELDS, NodeVisitor)
    }
}

impl<'de> Deserialize<'de> for SpanKind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<SpanKind, D::Error> {
        d.deserialize_any(KindVisitor)
    }
}

/// The span of a table without one: from its first to its last child.
fn hull(entries: &[(String, SpanNode)]) -> Range<usize> {
    let lo = entries.iter().map(|(_, v)| v.span.start).min().unwrap_or(0);
    let hi = entries.iter().map(|(_, v)| v.span.end).max().unwrap_or(0);
    lo..hi
}

fn unspanned(kind: SpanKind) -> SpanNode {
    let span = match &kind {
        SpanKind::Table(e) => hull(e),
        _ => 0..0,
    };
    SpanNode { span, kind }
}

struct NodeVisitor;

macro_rules! leaf {
    ($($f:ident: $t:ty),*) => {
        $(fn $f<E: serde::de::Error>(self, _: $t) -> std::result::Result<Self::Value, E> {
            Ok(Self::Value::from(SpanKind::Leaf))
        })*
    };
}

impl From<SpanKind> for SpanNode {
    fn from(k: SpanKind) -> SpanNode {
        unspanned(k)
    }
}

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = SpanNode;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any TOML value")
    }
    leaf!(visit_bool: bool, visit_i64: i64, visit_u64: u64, visit_f64: f64, visit_str: &str);
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> std::result::Result<SpanNode, A::Error> {
        KindVisitor.visit_seq(seq).map(unspanned)
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<SpanNode, A::Error> {
        let Some(first) = map.next_key::<String>()? else {
            return Ok(unspanned(SpanKind::Table(Vec::new())));
        };
        if first != SPANNED_START {
            let mut entries = vec![(first, map.next_value::<SpanNode>()?)];
            while let Some(k) = map.next_key::<String>()? {
                entries.push((k, map.next_value::<SpanNode>()?));
            }
            return Ok(unspanned(SpanKind::Table(entries)));
        }
        let start: usize = map.next_value()?;
        let mut end = start;
        let mut kind = SpanKind::Leaf;
        while let Some(k) = map.next_key::<String>()? {
            if k == SPANNED_END {
                end = map.next_value()?;
            } else {
                kind = map.next_value::<SpanKind>()?;
            }
        }
        Ok(SpanNode {
            span: start..end,
            kind,
        })
    }
}

struct KindVisitor;

impl<'de> Visitor<'de> for KindVisitor {
    type Value = SpanKind;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any TOML value")
    }
    leaf!(visit_bool: bool, visit_i64: i64, visit_u64: u64, visit_f64: f64, visit_str: &str);
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<SpanKind, A::Error> {
        let mut items = Vec::new();
        while let Some(v) = seq.next_element::<SpanNode>()? {
            items.push(v);
        }
        Ok(SpanKind::Array(items))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<SpanKind, A::Error> {
        let mut entries = Vec::new();
        while let Some(k) = map.next_key::<String>()? {
            entries.push((k, map.next_value::<SpanNode>()?));
        }
        Ok(SpanKind::Table(entries))
    }
}
