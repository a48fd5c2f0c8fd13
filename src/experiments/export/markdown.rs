//! Markdown: the markers of a generated section, merging it into the hand-written file, and
//! table-cell escaping. What the section says is written by `experiments::report`.

use std::path::Path;

use crate::error::{Error, Result};

/// The first line of a generated section (`name` is the scenario's).
pub fn begin_marker(name: &str) -> String {
    format!("<!-- BEGIN GENERATED: {name} (written by `rewardbias report`; edit outside these markers only) -->")
}

/// The last line of a generated section.
pub fn end_marker(name: &str) -> String {
    format!("<!-- END GENERATED: {name} -->")
}

fn is_begin(line: &str, name: &str) -> bool {
    line.strip_prefix(&format!("<!-- BEGIN GENERATED: {name}"))
        .is_some_and(|rest| rest.starts_with(' ') || rest.starts_with("-->"))
}

fn is_end(line: &str, name: &str) -> bool {
    line.trim_end() == end_marker(name)
}

/// Puts `section` into `existing` (the current RESULTS.md, if any): between the scenario's
/// markers if they are there, otherwise appended; the prose outside is kept byte for byte.
///
/// # Errors
/// A begin marker without its end marker (or two begin markers): the message gives the line.
pub fn merge(existing: Option<&str>, name: &str, section: &str, path: &Path) -> Result<String> {
    let Some(text) = existing else {
        return Ok(format!(
            "# Results\n\n\
             Hand-written notes go outside the generated section below (for example: where our \
             numbers differ from the paper's, and why). `rewardbias report` rewrites only what \
             lies between the markers.\n\n{section}"
        ));
    };
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let begins: Vec<usize> = (0..lines.len())
        .filter(|&i| is_begin(lines[i], name))
        .collect();
    let bad = |line: usize, message: String| Error::Malformed {
        path: path.to_path_buf(),
        line: line + 1,
        field: "generated section".into(),
        message,
    };
    match begins[..] {
        [] => {
            let mut s = text.to_string();
            if !s.is_empty() && !s.ends_with('\n') {
                s.push('\n');
            }
            if !s.is_empty() {
                s.push('\n');
            }
            s.push_str(section);
            Ok(s)
        }
        [b] => {
            let Some(e) = (b + 1..lines.len()).find(|&i| is_end(lines[i], name)) else {
                return Err(bad(
                    b,
                    format!(
                        "the begin marker of scenario `{name}` has no `{}` after it: restore the end marker (or delete the partial section) and run report again",
                        end_marker(name)
                    ),
                ));
            };
            let mut s: String = lines[..b].concat();
            s.push_str(section);
            s.push_str(&lines[e + 1..].concat());
            Ok(s)
        }
        [_, second, ..] => Err(bad(
            second,
            "a second begin marker of the same scenario: keep one generated section per scenario"
                .into(),
        )),
    }
}

/// A table cell's text with `|` escaped.
pub fn cell_escape(s: &str) -> String {
    s.replace('|', "\\|")
}

#[cfg(test)]
mod tests {
    use super::*;

    const SEC: &str = "<!-- BEGIN GENERATED: t (x) -->\nnew\n<!-- END GENERATED: t -->\n";

    #[test]
    fn merge_keeps_prose_outside_the_markers() {
        let p = Path::new("R.md");
        let old = "# R\nprose 1\n<!-- BEGIN GENERATED: t (y) -->\nold\n<!-- END GENERATED: t -->\nprose 2\n";
        assert_eq!(
            merge(Some(old), "t", SEC, p).unwrap(),
            format!("# R\nprose 1\n{SEC}prose 2\n")
        );
        // Another scenario's section is left alone; ours is appended.
        let other = "# R\n<!-- BEGIN GENERATED: u (y) -->\nu\n<!-- END GENERATED: u -->\n";
        assert_eq!(
            merge(Some(other), "t", SEC, p).unwrap(),
            format!("{other}\n{SEC}")
        );
        assert!(merge(None, "t", SEC, p).unwrap().ends_with(SEC));
        // Idempotent.
        let once = merge(Some(old), "t", SEC, p).unwrap();
        assert_eq!(merge(Some(&once), "t", SEC, p).unwrap(), once);
    }

    #[test]
    fn merge_refuses_a_lost_end_marker() {
        let e = merge(
            Some("a\n<!-- BEGIN GENERATED: t (y) -->\nold\n"),
            "t",
            SEC,
            Path::new("R.md"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("R.md:2: field `generated section`: the begin marker of scenario `t`"),
            "{e}"
        );
    }
}
