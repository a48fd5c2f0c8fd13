//! The exact analysis in the report: the verdict table with every threshold in gamma, the
//! Blackwell verdict and the DAC windows (from `verify.csv`), and the claims table (from
//! `claims.json`).

use std::fmt::Write as _;

use super::super::export::markdown::cell_escape;
use super::model::{ExactCell, Links, ReportData, VerifyTable};
use super::table::{header, row_label};
use crate::envs::EnvKind;
use crate::rewards::RewardFn;

/// What the exact analysis (`verify.csv`) predicts per cell.
pub(super) fn exact_table(o: &mut String, d: &ReportData, l: &Links, cols: &[EnvKind]) {
    let dir = &l.dir;
    o.push_str("### What the exact analysis predicts\n\n");
    let Some(v) = &d.verify else {
        let _ = writeln!(
            o,
            "`{dir}/verify.csv` is missing: produce it with `rewardbias verify --format csv > {dir}/verify.csv` and run report again.\n"
        );
        return;
    };
    let _ = writeln!(
        o,
        "Success rate of the optimal policies under an oracle discriminator (`rewardbias verify {}`): \
         min–max over all optimal policies, weighted over the initial states, with where the \
         other episodes end. * = floating point, not certified. The env-reward row has no \
         discriminator. The DAC rows are solved at an absorbing reward per step of R; beside \
         that, the absorbing rewards in [-2R, 2R] for which every start succeeds (exact ends \
         in `verify.csv`, printed to 2 decimals; an end at ±2R is where the scan stops, not \
         where success does).\n",
        v.flags
    );
    header(o, cols);
    for row in d.rows() {
        let _ = write!(o, "| {} |", row_label(row));
        for &env in cols {
            let text = row
                .reward()
                .and_then(|r| v.cells.get(&(r, env)))
                .map_or("—".to_string(), exact_text);
            let _ = write!(o, " {text} |");
        }
        o.push('\n');
    }
    o.push('\n');
    thresholds_table(o, v, cols);
}

/// Every gamma in (0, 1) where each row's success changes, and the Blackwell verdict, from
/// `verify.csv`; then DAC's exact absorbing-reward windows.
fn thresholds_table(o: &mut String, v: &VerifyTable, cols: &[EnvKind]) {
    if !v.cells.values().any(|c| c.blackwell.is_some()) {
        return;
    }
    o.push_str(
        "Every discount factor in (0, 1) where the success of the worst optimal policy changes \
         (exact and complete: each is a root of an integer polynomial, given with its isolating \
         interval by `verify --format json`; shown to 12 decimals as `gamma*: before -> after`), \
         and the success range for every gamma above the last one (the Blackwell-optimal \
         policies). The paper's closed form for the positive row is (sqrt5-1)/2 = 0.618033988750.\n\n",
    );
    o.push_str("| env | reward | thresholds | gamma -> 1 |\n|---|---|---|---|\n");
    for &env in cols {
        for (&(reward, e), c) in &v.cells {
            if e != env {
                continue;
            }
            let Some((lo, hi)) = c.blackwell else {
                continue;
            };
            let t = if c.thresholds.is_empty() {
                "none".to_string()
            } else {
                c.thresholds.replace(';', "; ")
            };
            let b = if lo == hi {
                format!("{lo:.3}")
            } else {
                format!("{lo:.3}–{hi:.3}")
            };
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} |",
                env.short_name(),
                reward.label(),
                t,
                b
            );
        }
    }
    o.push('\n');
    let dac: Vec<_> = cols
        .iter()
        .flat_map(|&env| {
            [RewardFn::Dac, RewardFn::DacLogit]
                .into_iter()
                .filter_map(move |r| v.cells.get(&(r, env)).map(|c| (env, r, c)))
        })
        .filter(|(_, _, c)| !c.dac_windows.is_empty())
        .collect();
    if !dac.is_empty() {
        o.push_str(
            "DAC: the absorbing rewards per step for which every optimal policy succeeds from every \
             start, over every real value, with exact rational ends (at the run's gamma):\n\n\
             | env | reward | windows |\n|---|---|---|\n",
        );
        for (env, r, c) in dac {
            let _ = writeln!(
                o,
                "| {} | {} | {} |",
                env.short_name(),
                r.name(),
                c.dac_windows.replace(';', " ")
            );
        }
        o.push('\n');
    }
}

/// The paper's claims (`claims.json`) with their verdicts and witnesses.
pub(super) fn claims(o: &mut String, d: &ReportData, l: &Links) {
    let dir = &l.dir;
    o.push_str("### The paper's claims on the real MDPs\n\n");
    let Some(rows) = &d.claims else {
        let _ = writeln!(
            o,
            "`{dir}/claims.json` is missing: produce it with `rewardbias claims --format json -o {dir}/claims.json` and run report again.\n"
        );
        return;
    };
    let _ = writeln!(
        o,
        "From `{dir}/claims.json`; the claims as `protocol.md` §6 numbers them:\n"
    );
    for (i, c) in crate::verify::claims::CLAIMS.iter().enumerate() {
        let _ = writeln!(o, "{}. {c}", i + 1);
    }
    o.push_str("\n| claim | env | verdict | guarantee | evidence | witness | proof |\n|---|---|---|---|---|---|---|\n");
    for r in rows {
        let w = r.witness.as_ref().map_or("—".to_string(), |w| {
            let mut a = w.actions.clone();
            if let Some(c) = w.cycle_start {
                if c <= a.len() {
                    a.insert(c, "[cycle:".into());
                    a.push("]".into());
                }
            }
            format!(
                "{} after `{}` (return {:.4} vs expert {:.4})",
                w.end,
                a.join(" "),
                w.witness_return,
                w.expert_return
            )
        });
        let env = r
            .env
            .trim_start_matches("MiniGrid-")
            .trim_end_matches("-v0")
            .to_string();
        let proof = if r.proof.is_empty() {
            "—".to_string()
        } else {
            format!("[{0}]({0})", r.proof)
        };
        let _ = writeln!(
            o,
            "| {} | {} | **{}** | {} | {} | {} | {} |",
            r.claim,
            cell_escape(&env),
            cell_escape(r.verdict.name()),
            cell_escape(&r.guarantee),
            cell_escape(&r.evidence),
            cell_escape(&w),
            proof
        );
    }
    o.push('\n');
}

pub(super) fn exact_text(c: &ExactCell) -> String {
    let mut s = if (c.success_max - c.success_min).abs() < 1e-12 {
        format!("{:.2}", c.success_min)
    } else {
        format!("{:.2}–{:.2}", c.success_min, c.success_max)
    };
    let ends: Vec<String> = [
        ("loop", c.looping),
        ("failure", c.failure),
        ("timeout", c.timeout),
    ]
    .iter()
    .filter(|(_, v)| *v > 0.0)
    .map(|(n, v)| format!("{n} {v:.2}"))
    .collect();
    if !ends.is_empty() {
        let _ = write!(s, " ({})", ends.join(", "));
    }
    if c.guarantee != "exact" {
        s.push_str(" *");
    }
    if !c.absorbing_window.is_empty() {
        let _ = write!(
            s,
            "; succeeds for r_abs in {}",
            c.absorbing_window.join(" ")
        );
    }
    s
}
