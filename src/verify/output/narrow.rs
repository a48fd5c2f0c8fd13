//! `verify`'s default table, within [`WIDTH`] columns: one short line per row (env, reward,
//! success, a short verdict, the first threshold in gamma and how many others, the success as
//! gamma -> 1), then per task a block with what did not fit: the verdict in words, every
//! threshold with the success below and above it, the Blackwell range, DAC's windows, the
//! witness. `verify --wide` is [`super::table`], one line per row with every column.
//!
//! # Complexity
//! O(rows + thresholds + witness length): one pass per row for the summary, one for the blocks.

use num_traits::{One, Zero};

use super::fit::{columns, paragraph, WIDTH};
use super::{
    elide_middle, guarantee_name, paper_threshold, range_text, rewards_kind, short_env,
    threshold_text, thresholds, title, verdict,
};
use super::{Report, Row};
use crate::rational::{format, to_f64};

/// The verdict in a few words: `no bias`, `survival bias: loops 100%`, `termination bias:
/// fails 75%`, ... (the block below the table has [`verdict`]'s sentence).
pub fn short_verdict(r: &Row) -> String {
    let m = &r.eval.mix;
    if r.eval.success_min.is_one() {
        return "no bias".into();
    }
    let pct = |q: &num_rational::BigRational| format!("{:.0}%", 100.0 * to_f64(q));
    let mut parts = Vec::new();
    if !m.looping.is_zero() {
        parts.push(format!("loops {}", pct(&m.looping)));
    }
    if !m.timeout.is_zero() {
        parts.push(format!("times out {}", pct(&m.timeout)));
    }
    let survival = !parts.is_empty();
    if !m.failure.is_zero() {
        parts.push(format!("fails {}", pct(&m.failure)));
    }
    let kind = match (survival, !m.failure.is_zero()) {
        (true, false) => "survival bias",
        (false, true) => "termination bias",
        (true, true) => "survival+termination bias",
        // The canonical policy succeeds but a tied optimal policy does not.
        (false, false) => return "ties: some optimal policies fail".into(),
    };
    format!("{kind}: {}", parts.join(", "))
}

/// The row's guarantee in words, as the wide table's column says it.
fn guarantee_text(r: &Row) -> String {
    match (r.guarantee_tag, rewards_kind(r)) {
        (Some(tag), _) => tag.to_string(),
        (None, "f64") => "exact for f64 rewards".to_string(),
        (None, _) => guarantee_name(r.eval.guarantee).to_string(),
    }
}

fn success_text(r: &Row) -> String {
    let (a, b) = (to_f64(&r.eval.success_min), to_f64(&r.eval.success_max));
    if r.eval.success_min == r.eval.success_max {
        format!("{a:.3}")
    } else {
        format!("{a:.3}-{b:.3}")
    }
}

/// The summary's threshold cell: the first one and how many more; `none` without any,
/// `not computed` where a table's analysis was skipped, blank for a finite horizon.
fn first_threshold(r: &Row) -> String {
    match (thresholds(r), &r.picture) {
        ([first, rest @ ..], _) if rest.is_empty() => first.decimal.clone(),
        ([first, rest @ ..], _) => format!("{} (+{})", first.decimal, rest.len()),
        ([], Some(_)) => "none".into(),
        ([], None) if r.thresholds_skipped.is_some() => "not computed".into(),
        ([], None) => String::new(),
    }
}

fn blackwell_range(r: &Row) -> String {
    r.picture.as_ref().map_or(String::new(), |p| {
        range_text(
            &p.blackwell.success_min_exact,
            &p.blackwell.success_max_exact,
        )
    })
}

/// The reward's label, with DAC's absorbing reward as the wide table writes it.
fn reward_text(r: &Row) -> String {
    match &r.absorbing {
        Some(a) => format!("{} [r_abs={}]", r.reward.label(), format(a)),
        None => r.reward.label().to_string(),
    }
}

/// Every threshold as `decimal (below->above)`, the middle ones elided past
/// `SHOWN_THRESHOLDS` as in the wide table (`elide_middle`), with the paper's closed form where it applies.
fn threshold_words(r: &Row) -> Vec<String> {
    let mut words: Vec<String> = thresholds(r).iter().map(threshold_text).collect();
    elide_middle(&mut words);
    if r.picture.is_some() && words.is_empty() {
        words.push("none".into());
    }
    if let Some(p) = paper_threshold(r) {
        words.push(format!("[paper (sqrt5-1)/2 = {p:.12}]"));
    }
    words
}

/// Whether the row's block would say more than its summary line: thresholds, a witness,
/// DAC's windows, a skipped analysis, or a guarantee other than the report's.
fn has_details(r: &Row, uniform_guarantee: bool) -> bool {
    !thresholds(r).is_empty()
        || paper_threshold(r).is_some()
        || r.eval.witness.is_some()
        || r.dac.is_some()
        || r.absorbing.is_some()
        || r.thresholds_skipped.is_some()
        || !uniform_guarantee
}

/// One row's block, indented under its task.
fn row_block(r: &Row, uniform_guarantee: bool, polynomials: bool) -> String {
    let mut head = verdict(r);
    if let Some(d) = &r.dac {
        let ivs: Vec<String> = d.success_windows.iter().map(|w| w.text(Some(6))).collect();
        let ivs = if ivs.is_empty() {
            "none".to_string()
        } else {
            ivs.join(" ")
        };
        head = format!("{head}; succeeds for r_abs in {ivs}");
    }
    let label = format!("  {}: ", reward_text(r));
    let mut s = paragraph(&head, &label, "      ");
    if r.picture.is_some() || r.thresholds_skipped.is_some() {
        let words = match &r.thresholds_skipped {
            Some(why) => vec![why.clone()],
            None => threshold_words(r),
        };
        s += &paragraph(&words.join(" "), "    gamma*: ", "            ");
    }
    if polynomials {
        for t in thresholds(r) {
            let text = format!(
                "{}: [{}] in [{}, {}]",
                t.decimal,
                t.polynomial.join(", "),
                t.interval[0],
                t.interval[1]
            );
            s += &paragraph(&text, "      ", "          ");
        }
    }
    if let Some(p) = &r.picture {
        let b = &p.blackwell;
        let v = range_text(&b.success_min_exact, &b.success_max_exact);
        let text = match &b.above {
            Some(g) => format!("{v} for gamma > {g}"),
            None => format!("{v} for every gamma"),
        };
        s += &paragraph(&text, "    gamma->1: ", "              ");
    }
    if let Some(w) = &r.eval.witness {
        let text = format!(
            "{} after {}; return {:.6} vs expert {:.6} ({})",
            w.end,
            w.actions_text(),
            w.witness_return,
            w.expert_return,
            w.expert_actions.join(" ")
        );
        s += &paragraph(&text, "    witness: ", "             ");
    }
    if !uniform_guarantee {
        s += &paragraph(&guarantee_text(r), "    guarantee: ", "               ");
    }
    s
}

/// The line above the blocks: what they hold, for the fields this report has.
fn intro_text(rep: &Report) -> String {
    let mut parts = vec!["per task, the rows with more to say: the verdict in words".to_string()];
    if rep.rows.iter().any(|r| r.picture.is_some()) {
        parts.push(
            "gamma*: every discount factor where the success changes (below->above); gamma->1: the success above the last one"
                .into(),
        );
    }
    if rep.rows.iter().any(|r| r.eval.witness.is_some()) {
        parts.push(
            "witness: from the first initial state whose optimal policy does not succeed".into(),
        );
    }
    parts.join("; ")
}

/// The report within [`WIDTH`] columns (module docs); `polynomials` adds each threshold's
/// polynomial and isolating interval under its row.
pub fn table(rep: &Report, polynomials: bool) -> String {
    let mut s = String::new();
    // The title breaks between its comma-separated parts, not inside one.
    let mut line = String::new();
    for part in title(rep).split(", ") {
        if !line.is_empty() && line.chars().count() + 2 + part.chars().count() > WIDTH {
            s += &line;
            s += ",\n";
            line = "  ".into();
        } else if !line.is_empty() {
            line += ", ";
        }
        line += part;
    }
    s += &line;
    s.push('\n');
    let kinds: Vec<String> = rep.rows.iter().map(guarantee_text).collect();
    let uniform = kinds.windows(2).all(|w| w[0] == w[1]);
    match kinds.first() {
        Some(g) if uniform => s += &paragraph(g, "guarantee: ", "  "),
        Some(_) => s += "guarantee: per row, in the blocks below\n",
        None => {}
    }
    let head = [
        "env",
        "reward",
        "success",
        "verdict",
        "gamma* (+more)",
        "gamma->1",
    ];
    let rows: Vec<Vec<String>> = rep
        .rows
        .iter()
        .map(|r| {
            vec![
                short_env(r).to_string(),
                r.reward.label().to_string(),
                success_text(r),
                short_verdict(r),
                first_threshold(r),
                blackwell_range(r),
            ]
        })
        .collect();
    // A finite horizon has no thresholds: its two empty columns are left out.
    let keep: Vec<usize> = (0..head.len())
        .filter(|&i| i < 4 || rows.iter().any(|r| !r[i].is_empty()))
        .collect();
    let head: Vec<&str> = keep.iter().map(|&i| head[i]).collect();
    let rows: Vec<Vec<String>> = rows
        .into_iter()
        .map(|r| keep.iter().map(|&i| r[i].clone()).collect())
        .collect();
    s += &columns(&head, &rows, 3, 20, WIDTH);
    let mut envs: Vec<_> = Vec::new();
    for r in &rep.rows {
        if !envs.contains(&r.env) {
            envs.push(r.env);
        }
    }
    let mut intro = false;
    for env in envs {
        let detailed: Vec<&Row> = rep
            .rows
            .iter()
            .filter(|r| r.env == env && has_details(r, uniform))
            .collect();
        let Some(first) = detailed.first() else {
            continue;
        };
        if !intro {
            s += "\n";
            s += &paragraph(&intro_text(rep), "", "  ");
            intro = true;
        }
        s += &format!("\n{}:\n", short_env(first));
        for r in detailed {
            s += &row_block(r, uniform, polynomials);
        }
    }
    s
}
