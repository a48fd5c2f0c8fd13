//! `rewardbias report`: RESULTS.md's generated section and the SVG learning curves, from the
//! files of a reproduce directory alone.
//!
//! [`load`] reads the files into [`ReportData`]; [`render`] is a pure function of that data
//! (plus the paths it prints), so the same files give byte-identical output; [`report`] writes
//! the results atomically and replaces only the part of RESULTS.md between the markers.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use serde::Deserialize;

use super::export::{csv, markdown};
use super::plots::{self, BandPoint, Series};
use super::reproduce::files;
use super::rows::{SummaryRow, TimingRow};
use super::scenario::{Row, RunKey, Scenario};
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::rewards::RewardFn;

/// Optional inputs the user adds to the reproduce directory.
pub mod inputs {
    /// `rewardbias verify --format csv > DIR/verify.csv`.
    pub const VERIFY: &str = "verify.csv";
    /// `rewardbias claims --format json -o DIR/claims.json`.
    pub const CLAIMS: &str = "claims.json";
    /// The plots' subdirectory.
    pub const PLOTS: &str = "plots";
}

/// What `report` was asked to do.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// The reproduce directory.
    pub dir: PathBuf,
    /// The Markdown file whose generated section is replaced (created if missing).
    pub output: PathBuf,
    /// The paper's numbers (`scenarios/paper_table1.csv`).
    pub paper: PathBuf,
}

/// What `report` wrote and what it could not find.
#[derive(Clone, Debug)]
pub struct ReportOutcome {
    /// The Markdown file.
    pub output: PathBuf,
    /// The SVG files.
    pub plots: Vec<PathBuf>,
    /// Missing optional inputs, each with the command that produces it.
    pub warnings: Vec<String>,
}

/// The paper's Table 1.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperTable {
    /// Envs in the paper's column order.
    pub env_order: Vec<EnvKind>,
    /// `(mean, std)` per row and env.
    pub cells: BTreeMap<(Row, EnvKind), (f64, f64)>,
    /// Trajectories behind each cell (the optional `trajectories` column; 60 in the paper).
    pub trajectories: BTreeMap<(Row, EnvKind), u64>,
}

/// The exact analysis for one env x reward (a row of `verify.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct ExactCell {
    /// Success of the worst optimal policy.
    pub success_min: f64,
    /// Success of the best optimal policy.
    pub success_max: f64,
    /// Fraction of initial states that loop forever.
    pub looping: f64,
    /// Fraction ending in a failure terminal.
    pub failure: f64,
    /// Fraction cut by the step limit.
    pub timeout: f64,
    /// `exact` or `float`.
    pub guarantee: String,
}

/// `verify.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyTable {
    /// The flags that reproduce it (`--gamma 99/100 --horizon infinite ...`).
    pub flags: String,
    /// Its cells.
    pub cells: BTreeMap<(RewardFn, EnvKind), ExactCell>,
}

/// One row of `claims.json` (as written by `rewardbias claims --format json`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct ClaimJson {
    /// 1..=5.
    pub claim: u8,
    /// gymnasium id.
    pub env: String,
    /// `confirmed`, `refuted` or `not_applicable`.
    pub verdict: String,
    /// `exact` or not.
    pub guarantee: String,
    /// What was measured.
    pub evidence: String,
    /// The witness trajectory.
    #[serde(default)]
    pub witness: Option<ClaimWitness>,
    /// The proofs/ file.
    #[serde(default)]
    pub proof: String,
}

/// The parts of a witness the table shows.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct ClaimWitness {
    /// `loop`, `failure` or `timeout`.
    pub end: String,
    /// Action names.
    pub actions: Vec<String>,
    /// Where the cycle starts, for loops.
    #[serde(default)]
    pub cycle_start: Option<usize>,
    /// Its discounted return.
    pub witness_return: f64,
    /// The expert's.
    pub expert_return: f64,
}

/// Everything the report shows, read from the files.
#[derive(Clone, Debug)]
pub struct ReportData {
    /// The scenario the directory belongs to (its copy).
    pub scenario: Scenario,
    /// The scenario file it was copied from, as given to `reproduce`.
    pub source: Option<String>,
    /// `summary.csv`, in grid order.
    pub summary: Vec<SummaryRow>,
    /// `(frames, training success rate)` per update, per finished run.
    pub curves: BTreeMap<RunKey, Vec<(f64, Option<f64>)>>,
    /// `timing.csv` per finished run (where present).
    pub timings: BTreeMap<RunKey, TimingRow>,
    /// The paper's numbers.
    pub paper: PaperTable,
    /// The exact analysis, if `verify.csv` is there.
    pub verify: Option<VerifyTable>,
    /// The claims, if `claims.json` is there.
    pub claims: Option<Vec<ClaimJson>>,
}

/// How the generated text names files: paths relative to the Markdown file's directory.
#[derive(Clone, Debug, PartialEq)]
pub struct Links {
    /// The reproduce directory.
    pub dir: String,
    /// The Markdown file.
    pub output: String,
    /// The paper's numbers.
    pub paper: String,
}

/// What [`render`] produces.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// The generated section, markers included.
    pub section: String,
    /// `(file name inside DIR/plots, SVG text)` per env.
    pub plots: Vec<(String, String)>,
}

/// Aggregates of one table cell (row x env) over its finished seeds.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Cell {
    /// Seeds the scenario plans for the cell.
    pub planned: usize,
    /// Seeds finished.
    pub done: usize,
    /// Protocol evaluation: (successes, episodes) pooled over seeds.
    pub protocol: (u64, u64),
    /// Large evaluation: (successes, episodes) pooled over seeds.
    pub large: (u64, u64),
}

impl ReportData {
    /// The envs as table columns: the paper's order, then any others.
    pub fn columns(&self) -> Vec<EnvKind> {
        let mine: Vec<EnvKind> = self.scenario.envs.iter().map(|p| p.env).collect();
        let mut cols: Vec<EnvKind> = self
            .paper
            .env_order
            .iter()
            .copied()
            .filter(|e| mine.contains(e))
            .collect();
        for e in mine {
            if !cols.contains(&e) {
                cols.push(e);
            }
        }
        cols
    }

    /// The aggregates of one cell.
    pub fn cell(&self, row: Row, env: EnvKind) -> Cell {
        let mut c = Cell {
            planned: self.scenario.plan(env).map_or(0, |p| p.seeds.len()),
            ..Cell::default()
        };
        for r in &self.summary {
            if r.env == env.short_name() && r.reward == row.name() && r.is_done() {
                c.done += 1;
                c.protocol.0 += r.protocol_successes.unwrap_or(0);
                c.protocol.1 += r.protocol_episodes.unwrap_or(0);
                c.large.0 += r.large_successes.unwrap_or(0);
                c.large.1 += r.large_episodes.unwrap_or(0);
            }
        }
        c
    }

    /// The learning-curve series of one env, one per row (empty without finished runs): per
    /// update index, the mean, min and max over the seeds that have a value there.
    pub fn series(&self, env: EnvKind) -> Vec<Series> {
        let mut out = Vec::new();
        for &row in &self.scenario.rows {
            let runs: Vec<&Vec<(f64, Option<f64>)>> = self
                .curves
                .iter()
                .filter(|(k, _)| k.env == env && k.row == row)
                .map(|(_, v)| v)
                .collect();
            let len = runs.iter().map(|r| r.len()).max().unwrap_or(0);
            let mut points = Vec::new();
            for u in 0..len {
                let vals: Vec<(f64, f64)> = runs
                    .iter()
                    .filter_map(|r| r.get(u).and_then(|&(x, y)| y.map(|y| (x, y))))
                    .collect();
                if vals.is_empty() {
                    continue;
                }
                let x = vals[0].0;
                let ys = vals.iter().map(|v| v.1);
                let mean = ys.clone().sum::<f64>() / vals.len() as f64;
                let lo = ys.clone().fold(f64::INFINITY, f64::min);
                let hi = ys.fold(f64::NEG_INFINITY, f64::max);
                points.push(BandPoint { x, mean, lo, hi });
            }
            out.push(Series {
                label: row.label().to_string(),
                points,
            });
        }
        out
    }
}

/// Reads everything the report needs from `dir` and the paper's table from `paper`;
/// missing optional inputs are reported in the second value with the command that makes them.
pub fn load(dir: &Path, paper: &Path) -> Result<(ReportData, Vec<String>)> {
    let copy = dir.join(files::SCENARIO);
    if !copy.exists() {
        return Err(Error::Usage(format!(
            "{} has no {}: it is not a reproduce directory; run `rewardbias reproduce SCENARIO.toml -o {}` first",
            dir.display(),
            files::SCENARIO,
            dir.display()
        )));
    }
    let copy_text = read(&copy)?;
    let scenario = Scenario::parse(&copy_text, &copy)?;
    let source = copy_text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("# Copy of "))
        .and_then(|l| l.split(" made by `rewardbias reproduce`").next())
        .map(String::from);

    let summary_path = dir.join(files::SUMMARY);
    let summary: Vec<SummaryRow> = csv::read_rows(&read(&summary_path)?, &summary_path)?;
    let mut curves = BTreeMap::new();
    let mut timings = BTreeMap::new();
    let known = scenario.runs();
    for r in summary.iter().filter(|r| r.is_done()) {
        let Some(key) = known
            .iter()
            .find(|k| k.env.short_name() == r.env && k.row.name() == r.reward && k.seed == r.seed)
        else {
            continue;
        };
        let rd = dir.join(key.rel_dir());
        let cp = rd.join(files::CURVE);
        let t = csv::Table::parse(&read(&cp)?, &cp)?;
        let (fx, sx) = (t.column("frames", &cp)?, t.column("success_rate", &cp)?);
        let pts = t
            .records()
            .iter()
            .map(|rec| {
                (
                    rec[fx].parse::<f64>().unwrap_or(f64::NAN),
                    csv::opt_f64(&rec[sx]),
                )
            })
            .collect();
        curves.insert(*key, pts);
        let tp = rd.join(files::TIMING);
        if let Ok(text) = std::fs::read_to_string(&tp) {
            if let Some(row) = csv::read_rows::<TimingRow>(&text, &tp)?.into_iter().next() {
                timings.insert(*key, row);
            }
        }
    }

    let paper = load_paper(paper)?;
    let mut warnings = Vec::new();
    let vp = dir.join(inputs::VERIFY);
    let verify = if vp.exists() {
        Some(load_verify(&read(&vp)?, &vp)?)
    } else {
        warnings.push(format!(
            "{} is missing: the exact-analysis table needs it; run `rewardbias verify --format csv > {}`",
            vp.display(),
            vp.display()
        ));
        None
    };
    let cp = dir.join(inputs::CLAIMS);
    let claims = if cp.exists() {
        let rows: Vec<ClaimJson> =
            serde_json::from_str(&read(&cp)?).map_err(|e| Error::Malformed {
                path: cp.clone(),
                line: e.line(),
                field: "(claims)".into(),
                message: format!(
                    "{e}: regenerate it with `rewardbias claims --format json -o {}`",
                    cp.display()
                ),
            })?;
        Some(rows)
    } else {
        warnings.push(format!(
            "{} is missing: the claims table needs it; run `rewardbias claims --format json -o {}`",
            cp.display(),
            cp.display()
        ));
        None
    };
    Ok((
        ReportData {
            scenario,
            source,
            summary,
            curves,
            timings,
            paper,
            verify,
            claims,
        },
        warnings,
    ))
}

fn read(p: &Path) -> Result<String> {
    std::fs::read_to_string(p).map_err(|e| Error::io(p, e))
}

/// Parses the paper's table: `reward,env,mean,std[,trajectories]` with `#` comment lines
/// (the citation).
pub fn load_paper(path: &Path) -> Result<PaperTable> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::Other(format!(
            "{}: {e}: the paper's Table 1 lives in scenarios/paper_table1.csv; run from the repository root or pass --paper FILE",
            path.display()
        ))
    })?;
    parse_paper(&text, path)
}

/// [`load_paper`] on text.
pub fn parse_paper(text: &str, path: &Path) -> Result<PaperTable> {
    let t = csv::Table::parse(text, path)?;
    let (ri, ei, mi, si) = (
        t.column("reward", path)?,
        t.column("env", path)?,
        t.column("mean", path)?,
        t.column("std", path)?,
    );
    let ti = t.column("trajectories", path).ok();
    let mut table = PaperTable {
        env_order: Vec::new(),
        cells: BTreeMap::new(),
        trajectories: BTreeMap::new(),
    };
    // Data lines: the header is the first non-comment line; count lines for messages.
    let data_lines: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty())
        .map(|(i, _)| i + 1)
        .skip(1)
        .collect();
    for (n, rec) in t.records().iter().enumerate() {
        let line = data_lines.get(n).copied().unwrap_or(1);
        let bad = |field: &str, message: String| Error::Malformed {
            path: path.to_path_buf(),
            line,
            field: field.into(),
            message,
        };
        let row: Row = rec[ri].parse().map_err(|m| bad("reward", m))?;
        let env: EnvKind = rec[ei].parse().map_err(|m| bad("env", m))?;
        let num = |i: usize, f: &str| {
            rec[i]
                .parse::<f64>()
                .map_err(|_| bad(f, format!("`{}` is not a number", rec[i])))
        };
        table
            .cells
            .insert((row, env), (num(mi, "mean")?, num(si, "std")?));
        if let Some(ti) = ti {
            let n = rec[ti].parse::<u64>().map_err(|_| {
                bad(
                    "trajectories",
                    format!("`{}` is not a whole number", rec[ti]),
                )
            })?;
            table.trajectories.insert((row, env), n);
        }
        if !table.env_order.contains(&env) {
            table.env_order.push(env);
        }
    }
    Ok(table)
}

/// Parses `verify.csv` (as written by `rewardbias verify --format csv`).
pub fn load_verify(text: &str, path: &Path) -> Result<VerifyTable> {
    let t = csv::Table::parse(text, path)?;
    let c = |n: &str| t.column(n, path);
    let (ei, ri) = (c("env")?, c("reward")?);
    let (lo, hi) = (c("success_min")?, c("success_max")?);
    let (lp, fl, to) = (
        c("outcome_loop")?,
        c("outcome_failure")?,
        c("outcome_timeout")?,
    );
    let (gi, hz, ex, va, gu) = (
        c("gamma")?,
        c("horizon")?,
        c("expert")?,
        c("variant")?,
        c("guarantee")?,
    );
    let mut cells = BTreeMap::new();
    let mut flags = String::new();
    for rec in t.records() {
        let (Ok(env), Ok(reward)) = (rec[ei].parse::<EnvKind>(), rec[ri].parse::<RewardFn>())
        else {
            continue;
        };
        if flags.is_empty() {
            flags = format!(
                "--gamma {} --horizon {} --expert {} --variant {}",
                rec[gi], rec[hz], rec[ex], rec[va]
            );
        }
        let f = |i: usize| rec[i].parse::<f64>().unwrap_or(f64::NAN);
        cells.entry((reward, env)).or_insert(ExactCell {
            success_min: f(lo),
            success_max: f(hi),
            looping: f(lp),
            failure: f(fl),
            timeout: f(to),
            guarantee: rec[gu].clone(),
        });
    }
    Ok(VerifyTable { flags, cells })
}

/// The generated section and the plots: a pure function of `data` and `links`.
pub fn render(data: &ReportData, links: &Links) -> Result<Rendered> {
    let mut plots = Vec::new();
    for env in data.columns() {
        let x_max = data.scenario.run_frames(env) as f64;
        let title = format!("{}: success rate while training", env_title(env));
        let svg = plots::learning_curves(
            &title,
            "success rate (training episodes)",
            x_max,
            &data.series(env),
        )?;
        plots.push((format!("{}.svg", env.short_name()), svg));
    }
    Ok(Rendered {
        section: markdown::section(data, links),
        plots,
    })
}

/// `Empty-Random-6x6`, `DoorKey-6x6`, ...: the gymnasium id without prefix and version.
pub fn env_title(env: EnvKind) -> &'static str {
    let id = env.gym_id();
    let id = id.strip_prefix("MiniGrid-").unwrap_or(id);
    id.strip_suffix("-v0").unwrap_or(id)
}

/// Loads, renders, and writes the plots and the Markdown file.
pub fn report(opts: &ReportOptions) -> Result<ReportOutcome> {
    let (data, warnings) = load(&opts.dir, &opts.paper)?;
    let out_dir = match opts.output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    crate::atomic::check_writable(&opts.output)?;
    let links = Links {
        dir: relative(&out_dir, &opts.dir),
        output: opts
            .output
            .file_name()
            .map_or("RESULTS.md".into(), |n| n.to_string_lossy().into_owned()),
        paper: relative(&out_dir, &opts.paper),
    };
    let rendered = render(&data, &links)?;
    let mut plot_paths = Vec::new();
    for (name, svg) in &rendered.plots {
        let p = opts.dir.join(inputs::PLOTS).join(name);
        crate::atomic::write(&p, svg.as_bytes())?;
        plot_paths.push(p);
    }
    let existing = match std::fs::read_to_string(&opts.output) {
        Ok(t) => Some(t),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(Error::io(&opts.output, e)),
    };
    let merged = markdown::merge(
        existing.as_deref(),
        data.scenario.name(),
        &rendered.section,
        &opts.output,
    )?;
    crate::atomic::write(&opts.output, merged.as_bytes())?;
    Ok(ReportOutcome {
        output: opts.output.clone(),
        plots: plot_paths,
        warnings,
    })
}

/// `to` relative to the directory `from`, with `/` separators (lexical: `..` and `.` are
/// folded, symbolic links are not followed).
pub fn relative(from: &Path, to: &Path) -> String {
    let norm = |p: &Path| -> Vec<String> {
        let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        let mut v: Vec<String> = Vec::new();
        for c in abs.components() {
            match c {
                Component::ParentDir => {
                    v.pop();
                }
                Component::CurDir => {}
                Component::RootDir | Component::Prefix(_) => v.clear(),
                Component::Normal(s) => v.push(s.to_string_lossy().into_owned()),
            }
        }
        v
    };
    let (a, b) = (norm(from), norm(to));
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut parts: Vec<String> = vec!["..".to_string(); a.len() - common];
    parts.extend(b[common..].iter().cloned());
    if parts.is_empty() {
        ".".into()
    } else {
        parts.join("/")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        assert_eq!(relative(Path::new("/a/b"), Path::new("/a/b/c/d")), "c/d");
        assert_eq!(relative(Path::new("/a/b"), Path::new("/a/x")), "../x");
        assert_eq!(relative(Path::new("/a/b/."), Path::new("/a/b/../b/c")), "c");
        assert_eq!(relative(Path::new("/a"), Path::new("/a")), ".");
    }

    #[test]
    fn paper_table_parses_with_its_citation() {
        let t = parse_paper(
            "# source: the paper's Table 1\nreward,env,mean,std\nneutral,gotodoor,0.97,0.15\nneutral,empty,1.0,0.0\n",
            Path::new("p.csv"),
        )
        .unwrap();
        assert_eq!(t.env_order, vec![EnvKind::GoToDoor, EnvKind::Empty]);
        assert_eq!(
            t.cells[&(Row::Gail(RewardFn::Neutral), EnvKind::GoToDoor)],
            (0.97, 0.15)
        );
        let e = parse_paper(
            "# c\nreward,env,mean,std\nneutral,empty,1,0\nneutral,nowhere,1,0\n",
            Path::new("p.csv"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("p.csv:4: field `env`: unknown env 'nowhere'"),
            "{e}"
        );
    }
}
