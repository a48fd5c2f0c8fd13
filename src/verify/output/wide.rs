//! The one-line-per-row table (`verify --wide`, about 330 characters a line) and the
//! verdict in words, which the 120-column layout (`narrow`) shares.

#![allow(clippy::wildcard_imports)]
use super::*;

/// The verdict in words.
pub fn verdict(r: &Row) -> String {
    let m = &r.eval.mix;
    if r.eval.success_min.is_one() {
        return "succeeds: no bias".into();
    }
    let pct = |q: &num_rational::BigRational| format!("{:.0}%", 100.0 * to_f64(q));
    let mut parts = Vec::new();
    if !m.looping.is_zero() {
        parts.push(format!(
            "survival bias: loops forever ({})",
            pct(&m.looping)
        ));
    }
    if !m.failure.is_zero() {
        parts.push(format!(
            "termination bias: ends in failure ({})",
            pct(&m.failure)
        ));
    }
    if !m.timeout.is_zero() {
        parts.push(format!("survives to the time limit ({})", pct(&m.timeout)));
    }
    if parts.is_empty() {
        // The canonical policy succeeds but a tied optimal policy does not.
        parts.push("ties: some optimal policies fail".into());
    }
    parts.join("; ")
}

pub(super) fn short_env(r: &Row) -> &'static str {
    r.env_name()
        .trim_start_matches("MiniGrid-")
        .trim_end_matches("-v0")
}

pub(super) fn pct(q: &str) -> String {
    crate::rational::parse(q).map_or_else(|| q.to_string(), |v| format!("{:.3}", to_f64(&v)))
}

pub(super) fn range_text(min: &str, max: &str) -> String {
    if min == max {
        pct(min)
    } else {
        format!("{}-{}", pct(min), pct(max))
    }
}

/// One threshold as `decimal (below->above)`, the success on either side (both layouts).
pub(super) fn threshold_text(t: &Threshold) -> String {
    format!(
        "{} ({}->{})",
        t.decimal,
        range_text(&t.success_below.min_exact, &t.success_below.max_exact),
        range_text(&t.success_above.min_exact, &t.success_above.max_exact)
    )
}

/// The first line of either table (without its newline): the run's options.
pub(super) fn title(rep: &Report) -> String {
    let o = &rep.opts;
    format!(
        "rewardbias verify: gamma = {} ({}), variant {}, horizon {}, expert {}, {}",
        format(&o.gamma),
        to_f64(&o.gamma),
        o.variant.name(),
        o.horizon.name(),
        o.expert.name(),
        match (&o.table, &o.eps) {
            (Some(t), _) => format!("table {} ({})", t.path.display(), t.kind.name()),
            (None, _) if o.discriminator == crate::verify::Discriminator::Equilibrium => format!(
                "equilibrium discriminator (D = 1/2 on the support, {})",
                o.d_off
                    .as_ref()
                    .map_or("every d_off in (0, 1/2)".into(), |d| format!(
                        "d_off = {}",
                        format(d)
                    ))
            ),
            (None, None) => format!("oracle discriminator (R = {})", format(&o.scale)),
            (None, Some(e)) => format!("imperfect discriminator (eps = {})", format(e)),
        }
    )
}

/// The report as aligned columns for a person, one line per row (`verify --wide`; the
/// default is [`narrow::table`]); `polynomials` adds each threshold's polynomial and
/// isolating interval below the table; then the critical `d_off` and the witnesses.
pub fn table(rep: &Report, polynomials: bool) -> String {
    let head = [
        "env",
        "reward",
        "success",
        "verdict",
        "gamma* (success below->above)",
        "gamma->1",
        "guarantee",
    ];
    let mut lines: Vec<[String; 7]> = vec![head.map(String::from)];
    lines.extend(rep.rows.iter().map(cells));
    let mut s = title(rep) + "\n" + &aligned(&lines);
    if polynomials {
        s.push_str(&polynomials_block(rep));
    }
    s.push_str(&d_off_block(rep));
    s.push_str(&witnesses_block(rep));
    s
}

/// A row's seven cells.
fn cells(r: &Row) -> [String; 7] {
    let (a, b) = (to_f64(&r.eval.success_min), to_f64(&r.eval.success_max));
    let success = if r.eval.success_min == r.eval.success_max {
        format!("{a:.3}")
    } else {
        format!("{a:.3}-{b:.3}")
    };
    let blackwell = r.picture.as_ref().map_or(String::new(), |p| {
        let b = &p.blackwell;
        let v = range_text(&b.success_min_exact, &b.success_max_exact);
        match &b.above {
            Some(g) => format!("{v} for gamma > {g}"),
            None => format!("{v} for every gamma"),
        }
    });
    let mut reward = r.reward.label().to_string();
    if let Some(a) = &r.absorbing {
        reward = format!("{reward} [r_abs={}]", format(a));
    }
    let mut verdict_text = verdict(r);
    if let Some(d) = &r.dac {
        let ivs: Vec<String> = d.success_windows.iter().map(|w| w.text(Some(6))).collect();
        let ivs = if ivs.is_empty() {
            "none".to_string()
        } else {
            ivs.join(" ")
        };
        verdict_text = format!("{verdict_text}; succeeds for r_abs in {ivs}");
    }
    [
        short_env(r).to_string(),
        reward,
        success,
        verdict_text,
        gamma_star(r),
        blackwell,
        match (r.guarantee_tag, rewards_kind(r)) {
            (Some(tag), _) => tag.to_string(),
            (None, "f64") => "exact for f64 rewards".to_string(),
            (None, _) => guarantee_name(r.eval.guarantee).to_string(),
        },
    ]
}

/// The `gamma*` cell: every threshold (the two at each end of a long list), why there are
/// none, and the paper's threshold where it applies.
fn gamma_star(r: &Row) -> String {
    let mut gstar: Vec<String> = thresholds(r).iter().map(threshold_text).collect();
    if r.picture.is_some() && gstar.is_empty() {
        gstar.push("none".into());
    }
    if let Some(why) = &r.thresholds_skipped {
        gstar.push(if r.equilibrium.is_some() {
            "depend on d_off (give --d-off)".into()
        } else if why.contains("stochastic") {
            "not computed (stochastic MDP)".into()
        } else {
            "not computed (a large table: add --thresholds)".into()
        });
    }
    elide_middle(&mut gstar);
    if let Some(p) = paper_threshold(r) {
        gstar.push(format!("[paper (sqrt5-1)/2 = {p:.12}]"));
    }
    gstar.join(" ")
}

/// The lines' cells left-aligned in columns two spaces apart, each line trimmed.
fn aligned(lines: &[[String; 7]]) -> String {
    let widths: Vec<usize> = (0..7)
        .map(|i| {
            lines
                .iter()
                .map(|l| l[i].chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut s = String::new();
    for l in lines {
        let cells: Vec<String> = l
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect();
        s.push_str(cells.join("  ").trim_end());
        s.push('\n');
    }
    s
}

/// Each threshold's integer polynomial and isolating interval (`--show-polynomials`).
fn polynomials_block(rep: &Report) -> String {
    let mut s = String::from(
        "\nthresholds (integer polynomial, lowest degree first; its only root in the interval):\n",
    );
    for r in &rep.rows {
        for t in thresholds(r) {
            s.push_str(&format!(
                "  {} / {}: {}  [{}]  in [{}, {}]\n",
                short_env(r),
                r.reward.label(),
                t.decimal,
                t.polynomial.join(", "),
                t.interval[0],
                t.interval[1]
            ));
        }
    }
    s
}

/// The critical `d_off` of the equilibrium rows without `--d-off` (empty for the others).
fn d_off_block(rep: &Report) -> String {
    let crit: Vec<&Row> = rep
        .rows
        .iter()
        .filter(|r| d_off_thresholds(r).is_some())
        .collect();
    if crit.is_empty() {
        return String::new();
    }
    let mut s =
        String::from("\ncritical d_off (success below->above; none: the same for every d_off):\n");
    for r in crit {
        let t = d_off_text(r);
        let t = if t.is_empty() {
            "none".into()
        } else {
            t.replace(';', "  ")
        };
        s.push_str(&format!(
            "  {} / {}: {}\n",
            short_env(r),
            r.reward.label(),
            t
        ));
    }
    s
}

/// Each row's witness (empty when every row succeeds).
fn witnesses_block(rep: &Report) -> String {
    let wit: Vec<&Row> = rep
        .rows
        .iter()
        .filter(|r| r.eval.witness.is_some())
        .collect();
    if wit.is_empty() {
        return String::new();
    }
    let mut s =
        String::from("\nwitnesses (first initial state whose optimal policy does not succeed):\n");
    for r in wit {
        let w = r.eval.witness.as_ref().expect("filtered");
        s.push_str(&format!(
            "  {} / {}: {} after {}; return {:.6} vs expert {:.6} ({})\n",
            short_env(r),
            r.reward.label(),
            w.end,
            w.actions_text(),
            w.witness_return,
            w.expert_return,
            w.expert_actions.join(" ")
        ));
    }
    s
}
