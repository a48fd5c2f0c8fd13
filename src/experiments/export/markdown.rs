//! Markdown: RESULTS.md's generated section, and merging it into the hand-written file.

use std::fmt::Write as _;
use std::path::Path;

use super::super::plots::frames_label;
use super::super::report::{env_title, ExactCell, Links, ReportData};
use super::super::scenario::Row;
use super::super::stats;
use crate::envs::EnvKind;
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

/// The 95% Wilson interval of the paper's cell: round(mean x trajectories) successes.
fn paper_interval(d: &ReportData, row: Row, env: EnvKind) -> Option<(f64, f64)> {
    let (m, _) = d.paper.cells.get(&(row, env))?;
    let n = *d.paper.trajectories.get(&(row, env))?;
    stats::wilson((m * n as f64).round() as u64, n, stats::Z95)
}

fn cell_escape(s: &str) -> String {
    s.replace('|', "\\|")
}

fn row_label(row: Row) -> String {
    match row {
        Row::Gail(_) => format!("`{}`", row.label()),
        Row::EnvReward => row.label().to_string(),
    }
}

fn header(out: &mut String, cols: &[EnvKind]) {
    out.push_str("| reward |");
    for &c in cols {
        let _ = write!(out, " {} |", env_title(c));
    }
    out.push_str("\n|---|");
    for _ in cols {
        out.push_str("---|");
    }
    out.push('\n');
}

fn seeds_note(done: usize, planned: usize) -> String {
    if done == planned {
        String::new()
    } else {
        format!(" ({done}/{planned} seeds)")
    }
}

fn exact_text(c: &ExactCell) -> String {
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
    s
}

/// The generated section, markers included.
pub fn section(d: &ReportData, l: &Links) -> String {
    let sc = &d.scenario;
    let name = sc.name();
    let cols = d.columns();
    let rows = &sc.rows;
    let dir = &l.dir;
    let mut o = String::new();
    let _ = writeln!(o, "{}", begin_marker(name));
    let _ = writeln!(o, "## Results of scenario `{name}`\n");
    let _ = writeln!(
        o,
        "Everything between the markers is generated from the files in `{dir}` by the commands \
         below (run from this file's directory); the results do not depend on `--jobs`.\n"
    );
    let source = d
        .source
        .clone()
        .unwrap_or_else(|| format!("{dir}/scenario.toml"));
    let verify_flags = d
        .verify
        .as_ref()
        .map_or(String::new(), |v| format!("{} ", v.flags));
    let paper_flag = if l.paper == "scenarios/paper_table1.csv" {
        String::new()
    } else {
        format!(" --paper {}", l.paper)
    };
    let _ = writeln!(
        o,
        "```sh\nrewardbias reproduce {source} -o {dir}\n\
         rewardbias verify {verify_flags}--format csv > {dir}/verify.csv\n\
         rewardbias claims --format json -o {dir}/claims.json\n\
         rewardbias report {dir} -o {}{paper_flag}\n```\n",
        l.output
    );

    // Status and budgets.
    let done = d.summary.iter().filter(|r| r.is_done()).count();
    let _ = writeln!(
        o,
        "Runs finished: **{done} of {}** (per-run numbers in [`{dir}/summary.csv`]({dir}/summary.csv)). \
         Variant `{}`; {} expert demonstration episodes; evaluation per seed: {} episodes (the \
         paper's protocol) and {} episodes (the large evaluation); one set of hyperparameters \
         (`[train]` of the scenario) for every row.\n",
        d.summary.len(),
        sc.file.variant.name(),
        sc.file.demo_episodes,
        sc.eval_episodes[0],
        sc.eval_episodes[1],
    );
    o.push_str(
        "| env | frames per run | samples per update | updates | seeds |\n|---|---|---|---|---|\n",
    );
    for &env in &cols {
        if let Some(p) = sc.plan(env) {
            let seeds: Vec<String> = p.seeds.iter().map(u64::to_string).collect();
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} | {} |",
                env_title(env),
                sc.run_frames(env),
                p.config.batch_size(),
                p.config.num_updates(p.config.frames),
                seeds.join(", ")
            );
        }
    }
    o.push('\n');

    // Table 1.
    let _ = writeln!(
        o,
        "### Table 1: success rate, the paper's protocol\n\n\
         Ours: mean ± std over all {} trajectories x seeds of a cell (binary success, population \
         std, as in the paper's caption); in parentheses the paper's Table 1 (`{}`).\n",
        sc.eval_episodes[0], l.paper
    );
    header(&mut o, &cols);
    for &row in rows {
        let _ = write!(o, "| {} |", row_label(row));
        for &env in &cols {
            let c = d.cell(row, env);
            let ours = stats::binary_mean_std(c.protocol.0, c.protocol.1)
                .map_or("—".to_string(), |(m, s)| format!("**{m:.2} ± {s:.2}**"));
            let paper = d
                .paper
                .cells
                .get(&(row, env))
                .map_or(String::new(), |(m, s)| format!(" (paper {m:.2} ± {s:.2})"));
            let _ = write!(o, " {ours}{paper}{} |", seeds_note(c.done, c.planned));
        }
        o.push('\n');
    }
    o.push('\n');

    // Wilson table.
    let _ = writeln!(
        o,
        "### Success rate over {} evaluation episodes per seed, 95% Wilson interval\n\n\
         All seeds' episodes pooled. † marks a cell whose interval excludes the paper's mean; ‡ \
         marks one where, moreover, our rate lies outside the 95% Wilson interval of the \
         paper's own trajectories (its mean x trajectories successes), i.e. the difference is \
         beyond the sampling noise of both.\n",
        sc.eval_episodes[1]
    );
    header(&mut o, &cols);
    let mut differs = Vec::new();
    for &row in rows {
        let _ = write!(o, "| {} |", row_label(row));
        for &env in &cols {
            let c = d.cell(row, env);
            let (k, n) = c.large;
            let text = match stats::wilson(k, n, stats::Z95) {
                None => "—".to_string(),
                Some((lo, hi)) => {
                    let p = k as f64 / n as f64;
                    let paper = d.paper.cells.get(&(row, env));
                    let off = paper.is_some_and(|(m, _)| *m < lo || *m > hi);
                    let beyond =
                        off && paper_interval(d, row, env).is_some_and(|(a, b)| p < a || p > b);
                    if off {
                        differs.push((row, env, p, lo, hi, n, beyond));
                    }
                    let mark = match (off, beyond) {
                        (true, true) => " ‡",
                        (true, false) => " †",
                        _ => "",
                    };
                    format!("{p:.3} [{lo:.3}, {hi:.3}]{mark}")
                }
            };
            let _ = write!(o, " {text}{} |", seeds_note(c.done, c.planned));
        }
        o.push('\n');
    }
    o.push('\n');

    // Exact analysis.
    o.push_str("### What the exact analysis predicts\n\n");
    match &d.verify {
        None => {
            let _ = writeln!(
                o,
                "`{dir}/verify.csv` is missing: produce it with `rewardbias verify --format csv > {dir}/verify.csv` and run report again.\n"
            );
        }
        Some(v) => {
            let _ = writeln!(
                o,
                "Success rate of the optimal policies under an oracle discriminator (`rewardbias verify {}`): \
                 min–max over all optimal policies, weighted over the initial states, with where the \
                 other episodes end. * = floating point, not certified. The env-reward row has no \
                 discriminator.\n",
                v.flags
            );
            header(&mut o, &cols);
            for &row in rows {
                let _ = write!(o, "| {} |", row_label(row));
                for &env in &cols {
                    let text = row
                        .reward()
                        .and_then(|r| v.cells.get(&(r, env)))
                        .map_or("—".to_string(), exact_text);
                    let _ = write!(o, " {text} |");
                }
                o.push('\n');
            }
            o.push('\n');
        }
    }

    // Differences.
    o.push_str("### Cells where our result and the paper's differ\n\n");
    if differs.is_empty() {
        o.push_str("None: in every finished cell the paper's mean lies inside our 95% Wilson interval.\n\n");
    } else {
        for (row, env, p, lo, hi, n, beyond) in &differs {
            let (pm, ps) = d.paper.cells[&(*row, *env)];
            let paper_ci = paper_interval(d, *row, *env).map_or(String::new(), |(a, b)| {
                format!(
                    " [{a:.3}, {b:.3}] over {} trajectories{}",
                    d.paper.trajectories[&(*row, *env)],
                    if *beyond {
                        ", beyond both intervals"
                    } else {
                        ""
                    }
                )
            });
            let exact = row
                .reward()
                .and_then(|r| d.verify.as_ref().and_then(|v| v.cells.get(&(r, *env))))
                .map_or(String::new(), |c| {
                    format!("; exact analysis: {}", exact_text(c))
                });
            let _ = writeln!(
                o,
                "- {}, {}: ours {p:.3} [{lo:.3}, {hi:.3}] over {n} episodes, paper {pm:.2} ± {ps:.2}{paper_ci}{exact}",
                env_title(*env),
                row_label(*row),
            );
        }
        o.push('\n');
    }

    // Learning curves.
    let _ = writeln!(
        o,
        "### Learning curves\n\n\
         Success rate of the training episodes that ended in each rollout, against frames: mean \
         over seeds (line) and min–max over seeds (band).\n"
    );
    for &env in &cols {
        let _ = writeln!(
            o,
            "![{}]({dir}/plots/{}.svg)\n",
            env_title(env),
            env.short_name()
        );
    }

    // Throughput.
    o.push_str("### Throughput\n\n");
    if d.timings.is_empty() {
        o.push_str("No `timing.csv` files.\n\n");
    } else {
        o.push_str(
            "Machine-dependent (from the runs' `timing.csv`; not part of the determinism checks). \
             Train frames/s = frames / training seconds, pooled over the env's runs (env + PPO + \
             discriminator).\n\n\
             | env | runs | frames per run | train frames/s | train seconds | wall seconds | threads per run |\n\
             |---|---|---|---|---|---|---|\n",
        );
        let (mut tf, mut ts, mut tw, mut tr) = (0u64, 0f64, 0f64, 0usize);
        for &env in &cols {
            let ts_env: Vec<_> = d
                .timings
                .iter()
                .filter(|(k, _)| k.env == env)
                .map(|(_, t)| t)
                .collect();
            if ts_env.is_empty() {
                continue;
            }
            let frames: u64 = ts_env.iter().map(|t| t.frames).sum();
            let secs: f64 = ts_env.iter().map(|t| t.train_seconds).sum();
            let wall: f64 = ts_env.iter().map(|t| t.wall_seconds).sum();
            let mut threads: Vec<usize> = ts_env.iter().map(|t| t.threads).collect();
            threads.sort_unstable();
            threads.dedup();
            let threads: Vec<String> = threads.iter().map(usize::to_string).collect();
            let fps = if secs > 0.0 {
                frames as f64 / secs
            } else {
                0.0
            };
            let _ = writeln!(
                o,
                "| {} | {} | {} | {:.0} | {:.1} | {:.1} | {} |",
                env_title(env),
                ts_env.len(),
                frames_label(sc.run_frames(env) as f64),
                fps,
                secs,
                wall,
                threads.join(", ")
            );
            tf += frames;
            ts += secs;
            tw += wall;
            tr += ts_env.len();
        }
        let fps = if ts > 0.0 { tf as f64 / ts } else { 0.0 };
        let _ = writeln!(
            o,
            "| all | {tr} | {} in total | {fps:.0} | {ts:.1} | {tw:.1} | |\n",
            frames_label(tf as f64)
        );
    }

    // Claims.
    o.push_str("### The paper's claims on the real MDPs\n\n");
    match &d.claims {
        None => {
            let _ = writeln!(
                o,
                "`{dir}/claims.json` is missing: produce it with `rewardbias claims --format json -o {dir}/claims.json` and run report again.\n"
            );
        }
        Some(rows) => {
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
                    cell_escape(&r.verdict.replace('_', " ")),
                    cell_escape(&r.guarantee),
                    cell_escape(&r.evidence),
                    cell_escape(&w),
                    proof
                );
            }
            o.push('\n');
        }
    }
    let _ = writeln!(o, "{}", end_marker(name));
    o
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
