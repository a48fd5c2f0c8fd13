//! Text that fits a terminal: words wrapped with a hanging indent, and aligned columns whose
//! one flexible column wraps inside itself. Used by the default tables of `verify`, `claims`
//! and `diagnose` (the `--wide` layouts keep one line per row).
//!
//! A word is never broken (a path or a long exact number stays whole, on a line of its own if
//! it must), so a line is longer than the width only when one word is.
//!
//! # Complexity
//! O(total characters) for [`wrap`]; O(rows x columns) cell widths plus the wrapping for
//! [`columns`].

/// The terminal width every default table fits.
pub const WIDTH: usize = 120;

/// `text`'s words in lines of at most `width` characters: the first line starts with
/// `first`, the next ones with `rest` (the hanging indent). Runs of spaces become one.
pub fn wrap(text: &str, first: &str, rest: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = first.to_string();
    // Whether `line` holds a word yet (a prefix alone takes the next word whatever its size).
    let mut has_word = false;
    for word in text.split_whitespace() {
        let len = line.chars().count();
        let wlen = word.chars().count();
        if has_word && len + 1 + wlen > width {
            lines.push(std::mem::replace(&mut line, rest.to_string()));
            has_word = false;
        }
        if has_word {
            line.push(' ');
        }
        line.push_str(word);
        has_word = true;
    }
    if has_word || lines.is_empty() {
        lines.push(line.trim_end().to_string());
    }
    lines
}

/// [`wrap`] at [`WIDTH`], as text ending in a newline.
pub fn paragraph(text: &str, first: &str, rest: &str) -> String {
    let mut s = String::new();
    for l in wrap(text, first, rest, WIDTH) {
        s.push_str(&l);
        s.push('\n');
    }
    s
}

/// `head` and `rows` as left-aligned columns two spaces apart within `width`: every column
/// as wide as its widest cell except column `flex`, which gets what is left (at least
/// `min_flex`) and wraps its cells onto continuation lines with the other cells blank.
/// Trailing spaces are trimmed.
pub fn columns(
    head: &[&str],
    rows: &[Vec<String>],
    flex: usize,
    min_flex: usize,
    width: usize,
) -> String {
    let n = head.len();
    let mut widths: Vec<usize> = head.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let fixed: usize = widths
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != flex)
        .map(|(_, w)| w)
        .sum::<usize>()
        + 2 * (n - 1);
    widths[flex] = widths[flex].min(width.saturating_sub(fixed).max(min_flex));
    let mut s = String::new();
    let mut line = |cells: &[String]| {
        let flex_lines = wrap(&cells[flex], "", "", widths[flex]);
        for (k, part) in flex_lines.iter().enumerate() {
            let texts: Vec<String> = (0..n)
                .map(|i| match (i == flex, k) {
                    (true, _) => part.clone(),
                    (false, 0) => cells[i].clone(),
                    (false, _) => String::new(),
                })
                .collect();
            let padded: Vec<String> = texts
                .iter()
                .zip(&widths)
                .map(|(t, w)| format!("{t:<w$}"))
                .collect();
            s.push_str(padded.join("  ").trim_end());
            s.push('\n');
        }
    };
    line(&head.iter().map(|h| h.to_string()).collect::<Vec<_>>());
    for r in rows {
        line(r);
    }
    s
}
