//! `claims`' default Markdown, within 120 columns: the verdicts as a short table, then each
//! claim's evidence and witness as a list item wrapped with a hanging indent (still Markdown:
//! a list item's continuation lines and a code span's line breaks render as spaces).
//! `claims --wide` is [`super::markdown`], one table line per claim with every column.
//!
//! # Complexity
//! O(total text): one pass over the rows.

use super::{ClaimRow, CLAIMS};
use crate::rational::format;
use crate::verify::output::fit::paragraph;
use crate::verify::Options;

fn short_env(env: &str) -> &str {
    env.trim_start_matches("MiniGrid-").trim_end_matches("-v0")
}

/// The claims in Markdown within 120 columns (module docs).
pub fn markdown_narrow(rows: &[ClaimRow], opts: &Options) -> String {
    let mut s = paragraph(
        &format!(
            "Variant `{}`, oracle discriminator with R = {}, expert `{}`, checks at gamma = {} unless stated.",
            opts.variant.name(),
            format(&opts.scale),
            opts.expert.name(),
            format(&opts.gamma)
        ),
        "",
        "",
    );
    s.push('\n');
    for (i, c) in CLAIMS.iter().enumerate() {
        s += &paragraph(c, &format!("{}. ", i + 1), "   ");
    }
    s += "\n| claim | env | verdict | guarantee |\n|---|---|---|---|\n";
    for r in rows {
        s += &format!(
            "| {} | {} | **{}** | {} |\n",
            r.claim,
            short_env(&r.env),
            r.verdict.name(),
            r.guarantee
        );
    }
    s += "\nThe evidence, and the witness where one exists:\n\n";
    for r in rows {
        let head = format!("- claim {}, {}: ", r.claim, short_env(&r.env));
        s += &paragraph(&r.evidence, &head, "  ");
        if let Some(w) = &r.witness {
            let text = format!(
                "{} after `{}` (return {:.4} vs expert {:.4})",
                w.end,
                w.actions_text(),
                w.witness_return,
                w.expert_return
            );
            s += &paragraph(&text, "  - witness: ", "    ");
        }
    }
    s
}
