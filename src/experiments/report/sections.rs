//! RESULTS.md's generated section: one function per section, in the order they appear.

use std::fmt::Write as _;

use super::super::export::markdown::{begin_marker, end_marker};
use super::super::plots::frames_label;
use super::super::scenario::Row;
use super::super::stats;
use super::model::{env_title, Links, ReportData};
use super::table::{header, row_label};
use crate::envs::EnvKind;

/// The generated section, markers included.
pub fn section(d: &ReportData, l: &Links) -> String {
    let name = d.scenario.name();
    let cols = d.columns();
    let mut o = String::new();
    let _ = writeln!(o, "{}", begin_marker(name));
    commands(&mut o, d, l);
    status(&mut o, d, l, &cols);
    protocol_table(&mut o, d, l, &cols);
    paper_consistency(&mut o, d, l);
    large_table(&mut o, d, &cols);
    super::exact::exact_table(&mut o, d, l, &cols);
    differences(&mut o, d, &cols);
    learning_curves(&mut o, d, l, &cols);
    frame_split(&mut o, d, &cols);
    throughput(&mut o, d, &cols);
    super::exact::claims(&mut o, d, l);
    super::attribution::section(&mut o, d, &l.dir, &cols);
    let _ = writeln!(o, "{}", end_marker(name));
    o
}

/// The title and the commands that regenerate the section.
fn commands(o: &mut String, d: &ReportData, l: &Links) {
    let name = d.scenario.name();
    let dir = &l.dir;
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
         rewardbias diagnose {dir} --format json -o {dir}/diagnose.json\n\
         rewardbias report {dir} -o {}{paper_flag}\n```\n",
        l.output
    );
}

/// Runs finished, the protocol, and the budget per env.
fn status(o: &mut String, d: &ReportData, l: &Links, cols: &[EnvKind]) {
    let sc = &d.scenario;
    let dir = &l.dir;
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
    if !d.pending_rows.is_empty() {
        let names: Vec<String> = d
            .pending_rows
            .iter()
            .map(|r| format!("`{}`", r.name()))
            .collect();
        let src = d.source.clone().unwrap_or_default();
        let _ = writeln!(
            o,
            "Pending: `{src}` now also has the rows {}, which this directory has no runs for \
             (`rewardbias reproduce {src} -o {dir} --force` adds them and keeps the finished \
             runs); their cells read *pending*.\n",
            names.join(", ")
        );
    }
    provenance(o, d);
    o.push_str(
        "| env | frames per run | samples per update | updates | seeds |\n|---|---|---|---|---|\n",
    );
    for &env in cols {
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
}

/// The commits the finished runs come from (their `done.json`), and a warning when several.
fn provenance(o: &mut String, d: &ReportData) {
    let list: Vec<String> = d
        .commits
        .iter()
        .map(|(c, n)| format!("`{c}` ({n} run{})", if *n == 1 { "" } else { "s" }))
        .collect();
    match list.len() {
        0 => {}
        1 => {
            let _ = writeln!(
                o,
                "Code: every finished run was written at commit {}.\n",
                list[0]
            );
        }
        _ => {
            let _ = writeln!(
                o,
                "**Warning: the finished runs come from {} different commits**: {}. Results \
                 from different code are not comparable; re-run the older ones.\n",
                list.len(),
                list.join(", ")
            );
        }
    }
    let diag = d.diagnosis.as_ref().map_or(String::new(), |g| {
        format!("; `diagnose.json` at commit `{}`", g.commit)
    });
    let _ = writeln!(
        o,
        "This section and its plots were written at commit `{}`{diag}.\n",
        crate::experiments::run_files::COMMIT
    );
}

/// Table 1: the protocol evaluation next to the paper's numbers.
fn protocol_table(o: &mut String, d: &ReportData, l: &Links, cols: &[EnvKind]) {
    let _ = writeln!(
        o,
        "### Table 1: success rate, the paper's protocol\n\n\
         Ours: mean ± std over all {} trajectories x seeds of a cell (binary success, population \
         std, as in the paper's caption); in parentheses the paper's Table 1 (`{}`). Rows marked \
         *not in the paper* have no paper numbers. The paper's DAC row is its authors' on-policy \
         variant: the positive reward `-log(1-D)` with a learned absorbing state padding each \
         episode. DAC as published (Kostrikov et al., 2019) rewards the logit \
         `log(D)-log(1-D)` with the same absorbing state: that is the row \
         `log(D)-log(1-D)+absorbing` (`dac-logit`), so the neutral reward is measured with and \
         without it.\n",
        d.scenario.eval_episodes[0], l.paper
    );
    header(o, cols);
    for row in d.rows() {
        let _ = write!(o, "| {} |", row_label(row));
        for &env in cols {
            let c = d.cell(row, env);
            let ours = stats::binary_mean_std(c.protocol.0, c.protocol.1)
                .map_or(missing(&c), |(m, s)| format!("**{m:.2} ± {s:.2}**"));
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
}

/// The large evaluation of one cell against the paper's mean.
struct LargeCell {
    /// Our success rate.
    p: f64,
    /// Our 95% Wilson interval.
    lo: f64,
    hi: f64,
    /// Episodes pooled.
    n: u64,
    /// The paper's mean lies outside our interval.
    off: bool,
    /// The seed-level interval, with 2 or more finished seeds.
    seeds: Option<stats::SeedInterval>,
    /// The seed-level interval lies entirely outside the paper's mean ± its std.
    beyond: bool,
}

fn large_cell(d: &ReportData, row: Row, env: EnvKind) -> Option<LargeCell> {
    let (k, n) = d.cell(row, env).large;
    let (lo, hi) = stats::wilson(k, n, stats::Z95)?;
    let p = k as f64 / n as f64;
    let paper = d.paper.cells.get(&(row, env));
    let off = paper.is_some_and(|(m, _)| *m < lo || *m > hi);
    let seeds = stats::seed_interval(&d.cell(row, env).large_rates);
    let beyond = match (paper, seeds) {
        (Some((m, sd)), Some(si)) => si.hi < m - sd || si.lo > m + sd,
        _ => false,
    };
    Some(LargeCell {
        p,
        lo,
        hi,
        n,
        off,
        seeds,
        beyond,
    })
}

/// The large evaluation with Wilson intervals, marking cells that differ from the paper.
fn large_table(o: &mut String, d: &ReportData, cols: &[EnvKind]) {
    let _ = writeln!(
        o,
        "### Success rate over {} evaluation episodes per seed: pooled 95% Wilson interval and seed-level 95% t-interval\n\n\
         Each cell: first the success rate of all seeds' episodes pooled with its 95% Wilson \
         interval (episodes as independent trials: it ignores how much training seeds differ); \
         then, after *seeds*, the mean over seeds of each seed's success rate with a 95% \
         t-interval over the seeds, `mean ± t(0.975, n-1) · sd / sqrt(n)` with the sample sd \
         (`ddof = 1`) of the n per-seed rates, clipped to [0, 1] (a t-interval, not a \
         bootstrap; with 3 seeds t = 4.303, and seeds that all agree give a zero-width \
         interval). † marks a cell whose Wilson interval excludes the paper's mean m. § marks a \
         cell whose seed-level interval lies entirely outside [m - s, m + s], the paper's mean \
         ± its own printed std s: the difference is larger than the spread the paper itself \
         reports. (The paper's cells cannot be turned into a sample of 60 outcomes, see the \
         check above, so no interval is built for them.)\n",
        d.scenario.eval_episodes[1]
    );
    header(o, cols);
    for row in d.rows() {
        let _ = write!(o, "| {} |", row_label(row));
        for &env in cols {
            let c = d.cell(row, env);
            let text = match large_cell(d, row, env) {
                None => missing(&c),
                Some(x) => {
                    let dagger = if x.off { " †" } else { "" };
                    let seeds = x.seeds.map_or(String::new(), |si| {
                        let sect = if x.beyond { " §" } else { "" };
                        format!("; seeds {:.3} [{:.3}, {:.3}]{sect}", si.mean, si.lo, si.hi)
                    });
                    format!("{:.3} [{:.3}, {:.3}]{dagger}{seeds}", x.p, x.lo, x.hi)
                }
            };
            let _ = write!(o, " {text}{} |", seeds_note(c.done, c.planned));
        }
        o.push('\n');
    }
    o.push('\n');
}

/// Every cell whose large-evaluation interval excludes the paper's mean.
fn differences(o: &mut String, d: &ReportData, cols: &[EnvKind]) {
    o.push_str("### Cells where our result and the paper's differ\n\n");
    let differs: Vec<(Row, EnvKind, LargeCell)> = d
        .rows()
        .into_iter()
        .flat_map(|row| cols.iter().map(move |&env| (row, env)))
        .filter_map(|(row, env)| large_cell(d, row, env).map(|x| (row, env, x)))
        .filter(|(_, _, x)| x.off)
        .collect();
    if differs.is_empty() {
        o.push_str("None: in every finished cell the paper's mean lies inside our 95% Wilson interval.\n\n");
        return;
    }
    for (row, env, x) in &differs {
        let (pm, ps) = d.paper.cells[&(*row, *env)];
        let seeds = x.seeds.map_or(String::new(), |si| {
            format!(
                "; seed-level {:.3} [{:.3}, {:.3}] over {} seeds{}",
                si.mean,
                si.lo,
                si.hi,
                si.n,
                if x.beyond {
                    ", outside the paper's mean ± std (§)"
                } else {
                    ""
                }
            )
        });
        let exact = row
            .reward()
            .and_then(|r| d.verify.as_ref().and_then(|v| v.cells.get(&(r, *env))))
            .map_or(String::new(), |c| {
                format!("; exact analysis: {}", super::exact::exact_text(c))
            });
        let _ = writeln!(
            o,
            "- {}, {}: ours {:.3} [{:.3}, {:.3}] over {} episodes, paper {pm:.2} ± {ps:.2}{seeds}{exact}",
            env_title(*env),
            row_label(*row),
            x.p,
            x.lo,
            x.hi,
            x.n,
        );
    }
    o.push('\n');
}

/// Links to the SVG learning curves.
fn learning_curves(o: &mut String, d: &ReportData, l: &Links, cols: &[EnvKind]) {
    let dir = &l.dir;
    let x = if d.curves_real {
        "real env frames (the DAC rows' absorbing padding steps excluded)"
    } else {
        "frames (these runs' `curve.csv` has no `real_frames` column, so for the two DAC rows \
         the frames include the absorbing padding steps, which count against their budget)"
    };
    let _ = writeln!(
        o,
        "### Learning curves\n\n\
         Success rate of the training episodes that ended in each rollout, against {x}: mean \
         over seeds (line) and min–max over seeds (band).\n"
    );
    for &env in cols {
        let _ = writeln!(
            o,
            "![{}]({dir}/plots/{}.svg)\n",
            env_title(env),
            env.short_name()
        );
    }
}

/// Machine-dependent speed, pooled per env from the runs' `timing.csv`.
fn throughput(o: &mut String, d: &ReportData, cols: &[EnvKind]) {
    o.push_str("### Throughput\n\n");
    if d.timings.is_empty() {
        o.push_str("No `timing.csv` files.\n\n");
        return;
    }
    o.push_str(
        "Machine-dependent (from the runs' `timing.csv`; not part of the determinism checks). \
         Train frames/s = frames / training seconds, pooled over the env's runs (env + PPO + \
         discriminator).\n\n\
         | env | runs | frames per run | train frames/s | train seconds | wall seconds | threads per run |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let (mut tf, mut ts, mut tw, mut tr) = (0u64, 0f64, 0f64, 0usize);
    for &env in cols {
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
            frames_label(d.scenario.run_frames(env) as f64),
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

/// Can the paper's printed mean ± std come from its caption's binary outcomes? Generated
/// from the paper's table: no number of it is typed here.
fn paper_consistency(o: &mut String, d: &ReportData, l: &Links) {
    o.push_str("### Are the paper's cells binary success rates of their trajectories?\n\n");
    let mut cells: Vec<_> = d
        .paper
        .cells
        .iter()
        .filter_map(|(k, &(m, s))| d.paper.trajectories.get(k).map(|&n| (*k, m, s, n)))
        .collect();
    // The paper's order: its rows, then its columns.
    let paper_rows = crate::rewards::RewardFn::paper_rows();
    cells.sort_by_key(|((row, env), ..)| {
        (
            row.reward()
                .and_then(|r| paper_rows.iter().position(|&p| p == r))
                .unwrap_or(usize::MAX),
            d.paper.env_order.iter().position(|e| e == env),
        )
    });
    if cells.is_empty() {
        let _ = writeln!(
            o,
            "`{}` gives no trajectory counts, so there is nothing to check.\n",
            l.paper
        );
        return;
    }
    let fails: Vec<_> = cells
        .iter()
        .filter(|(_, m, s, n)| stats::binary_witness(*m, *s, *n, 2).is_none())
        .collect();
    let spread = cells.iter().filter(|(_, _, s, _)| *s != 0.0).count();
    let _ = writeln!(
        o,
        "The caption says each cell is the mean and std over 3 seeds x 20 trajectories of a \
         binary success. Then a cell over n trajectories is k/n for some k in 0..n with \
         population std sqrt(p (1 - p)), p = k/n. For each cell of `{}` the check looks for a k \
         whose k/n rounds to the printed mean and whose sqrt(p (1 - p)) rounds to the printed \
         std (2 decimals, within half a unit of the last place). **{} of the {} cells with a \
         non-zero std ({} of all {}) have no such k**: the paper's std is not the one its \
         caption describes, so its cells cannot be read as samples of binary outcomes. Failing \
         cells:\n",
        l.paper,
        fails.iter().filter(|(_, _, s, _)| *s != 0.0).count(),
        spread,
        fails.len(),
        cells.len(),
    );
    o.push_str(
        "| reward | env | paper mean ± std | n | nearest k/n (its std) |\n|---|---|---|---|---|\n",
    );
    for ((row, env), m, s, n) in fails {
        let k = (m * *n as f64).round() as u64;
        let near = stats::binary_mean_std(k.min(*n), *n).map_or("—".to_string(), |(p, sd)| {
            format!("{}/{n} = {p:.4} ({sd:.4})", k.min(*n))
        });
        let _ = writeln!(
            o,
            "| {} | {} | {m:.2} ± {s:.2} | {n} | {near} |",
            row_label(*row),
            env_title(*env)
        );
    }
    o.push('\n');
}

/// Real env frames and absorbing padding frames of the DAC rows, where the runs record them.
fn frame_split(o: &mut String, d: &ReportData, cols: &[EnvKind]) {
    let dac_rows: Vec<Row> = d
        .rows()
        .into_iter()
        .filter(|r| r.reward().is_some_and(|f| f.absorbing()))
        .collect();
    if dac_rows.is_empty() {
        return;
    }
    o.push_str("### The DAC rows' frames: real env steps and absorbing padding\n\n");
    if d.frame_split.is_empty() {
        o.push_str(
            "These runs' `curve.csv` has no `real_frames` / `padding_frames` columns: the DAC rows' \
             frame budget includes their absorbing padding steps, and how many there were is not \
             recorded.\n\n",
        );
        return;
    }
    o.push_str(
        "Mean over seeds at the last update, from `curve.csv`'s `real_frames` and \
         `padding_frames`: a padding step is an absorbing-state step after a real terminal, \
         counted in the frame budget but not an env step.\n\n",
    );
    header(o, cols);
    for row in dac_rows {
        let _ = write!(o, "| {} |", row_label(row));
        for &env in cols {
            let v: Vec<(f64, f64)> = d
                .frame_split
                .iter()
                .filter(|(k, _)| k.env == env && k.row == row)
                .map(|(_, &v)| v)
                .collect();
            if v.is_empty() {
                o.push_str(" — |");
                continue;
            }
            let n = v.len() as f64;
            let real = v.iter().map(|x| x.0).sum::<f64>() / n;
            let pad = v.iter().map(|x| x.1).sum::<f64>() / n;
            let _ = write!(o, " real {real:.0}, padding {pad:.0} |");
        }
        o.push('\n');
    }
    o.push('\n');
}

/// A cell without finished seeds: planned but not run, or not planned at all.
fn missing(c: &super::model::Cell) -> String {
    if c.done == 0 {
        "*pending*".to_string()
    } else {
        "—".to_string()
    }
}

fn seeds_note(done: usize, planned: usize) -> String {
    if done == planned {
        String::new()
    } else {
        format!(" ({done}/{planned} seeds)")
    }
}
