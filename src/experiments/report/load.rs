//! Reading a reproduce directory and the paper's table into [`ReportData`]. The files the
//! tool writes itself are read back with their writers' own row types.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::super::export::csv;
use super::super::run_files::{self, files, SummaryRow, TimingRow};
use super::super::scenario::{Row, RunKey, Scenario};
use super::model::{ExactCell, PaperTable, ReportData, VerifyTable};
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::rewards::RewardFn;
use crate::verify::claims::ClaimRow;
use crate::verify::output::CsvRow;

/// Reads everything the report needs from `dir` and the paper's table from `paper`;
/// missing optional inputs are reported in the second value with the command that makes them.
/// The steps, in the order their errors and warnings come: `read_scenario`, `read_runs`,
/// `pending_rows`, the paper's table, the numerics and commits of the runs, then the
/// optional inputs (`read_verify`, `read_claims`, the diagnosis).
pub fn load(dir: &Path, paper: &Path) -> Result<(ReportData, Vec<String>)> {
    let (scenario, source) = read_scenario(dir)?;
    let summary_path = dir.join(files::SUMMARY);
    let summary: Vec<SummaryRow> = csv::read_rows(&read(&summary_path)?, &summary_path)?;
    let runs = read_runs(dir, &scenario, &summary)?;
    let pending_rows = pending_rows(source.as_deref(), &scenario);
    let curves_real = runs.curves_real && !runs.curves.is_empty();
    let paper = load_paper(paper)?;
    let mut warnings = Vec::new();
    if let (false, Some(src)) = (pending_rows.is_empty(), &source) {
        let names: Vec<&str> = pending_rows.iter().map(|r| r.name()).collect();
        warnings.push(format!(
            "{src} has rows {} has no runs for ({}): they are shown as pending; run `rewardbias reproduce {src} -o {} --force` to add them",
            dir.display(),
            names.join(", "),
            dir.display()
        ));
    }
    run_files::check_numerics(&runs.numerics)?;
    let commits = runs.commits;
    if commits.len() > 1 {
        warnings.push(format!(
            "the runs in {} come from {} different commits ({}): re-run them at one commit \
             (`rewardbias reproduce SCENARIO -o DIR --resume` after deleting the older runs' done.json)",
            dir.display(),
            commits.len(),
            commits.keys().cloned().collect::<Vec<_>>().join(", ")
        ));
    }
    let verify = read_verify(dir, &mut warnings)?;
    let claims = read_claims(dir, &mut warnings)?;
    let diagnosis = super::attribution::load(dir)?;
    if diagnosis.is_none() {
        warnings.push(format!(
            "{} is missing: the attribution section needs it; run `rewardbias diagnose {} --format json -o {}`",
            dir.join(super::attribution::FILE).display(),
            dir.display(),
            dir.join(super::attribution::FILE).display()
        ));
    }
    Ok((
        ReportData {
            diagnosis,
            scenario,
            source,
            summary,
            curves: runs.curves,
            curves_real,
            frame_split: runs.frame_split,
            pending_rows,
            timings: runs.timings,
            paper,
            verify,
            claims,
            commits,
        },
        warnings,
    ))
}

/// The copy of the scenario in `dir` and the path it was copied from (its first line).
fn read_scenario(dir: &Path) -> Result<(Scenario, Option<String>)> {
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
    Ok((scenario, source))
}

/// What the finished runs' own files give the report.
struct Runs {
    curves: BTreeMap<RunKey, Vec<(f64, Option<f64>)>>,
    curves_real: bool,
    frame_split: BTreeMap<RunKey, (f64, f64)>,
    timings: BTreeMap<RunKey, TimingRow>,
    commits: BTreeMap<String, usize>,
    numerics: Vec<(PathBuf, u32)>,
}

/// Every finished run of `summary` that the scenario has, in summary order: its curve, its
/// real and padding frames, its timing, and the commit and numerics of its `done.json`.
fn read_runs(dir: &Path, scenario: &Scenario, summary: &[SummaryRow]) -> Result<Runs> {
    let mut runs = Runs {
        curves: BTreeMap::new(),
        curves_real: true,
        frame_split: BTreeMap::new(),
        timings: BTreeMap::new(),
        commits: BTreeMap::new(),
        numerics: Vec::new(),
    };
    let known = scenario.runs();
    for r in summary.iter().filter(|r| r.is_done()) {
        let Some(key) = known
            .iter()
            .find(|k| k.env.short_name() == r.env && k.row.name() == r.reward && k.seed == r.seed)
        else {
            continue;
        };
        let rd = dir.join(key.rel_dir());
        let (commit, n) = provenance(&rd.join(files::DONE))?;
        runs.numerics.push((rd.clone(), n));
        *runs.commits.entry(commit).or_default() += 1;
        let cp = rd.join(files::CURVE);
        let t = csv::Table::parse(&read(&cp)?, &cp)?;
        let real = t.column("real_frames", &cp).ok();
        let padding = t.column("padding_frames", &cp).ok();
        runs.curves_real &= real.is_some();
        let fx = match real {
            Some(i) => i,
            None => t.column("frames", &cp)?,
        };
        let sx = t.column("success_rate", &cp)?;
        if let (Some(ri), Some(pi), Some(last)) = (real, padding, t.records().last()) {
            let num = |i: usize| last[i].parse::<f64>().unwrap_or(f64::NAN);
            runs.frame_split.insert(*key, (num(ri), num(pi)));
        }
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
        runs.curves.insert(*key, pts);
        let tp = rd.join(files::TIMING);
        if let Ok(text) = std::fs::read_to_string(&tp) {
            if let Some(row) = csv::read_rows::<TimingRow>(&text, &tp)?.into_iter().next() {
                runs.timings.insert(*key, row);
            }
        }
    }
    Ok(runs)
}

/// The rows the scenario the copy came from (`source`, if it still exists) has and the copy
/// has not: shown as pending.
fn pending_rows(source: Option<&str>, scenario: &Scenario) -> Vec<Row> {
    source
        .map(Path::new)
        .filter(|p| p.exists())
        .and_then(|p| Scenario::load(p).ok())
        .map_or(Vec::new(), |s| {
            s.rows
                .into_iter()
                .filter(|r| !scenario.rows.contains(r))
                .collect()
        })
}

/// `verify.csv` of `dir`, or a warning naming the command that writes it.
fn read_verify(dir: &Path, warnings: &mut Vec<String>) -> Result<Option<VerifyTable>> {
    let vp = dir.join(files::VERIFY);
    if vp.exists() {
        return Ok(Some(load_verify(&read(&vp)?, &vp)?));
    }
    warnings.push(format!(
        "{} is missing: the exact-analysis table needs it; run `rewardbias verify --format csv > {}`",
        vp.display(),
        vp.display()
    ));
    Ok(None)
}

/// `claims.json` of `dir`, or a warning naming the command that writes it.
fn read_claims(dir: &Path, warnings: &mut Vec<String>) -> Result<Option<Vec<ClaimRow>>> {
    let cp = dir.join(files::CLAIMS);
    if cp.exists() {
        let rows: Vec<ClaimRow> =
            serde_json::from_str(&read(&cp)?).map_err(|e| Error::Malformed {
                path: cp.clone(),
                line: e.line(),
                field: "(claims)".into(),
                message: format!(
                    "{e}: regenerate it with `rewardbias claims --format json -o {}`",
                    cp.display()
                ),
            })?;
        return Ok(Some(rows));
    }
    warnings.push(format!(
        "{} is missing: the claims table needs it; run `rewardbias claims --format json -o {}`",
        cp.display(),
        cp.display()
    ));
    Ok(None)
}

/// The commit a finished run's `done.json` says wrote it ("unknown" for runs older than the
/// field) and its numerics version; an error for a run not written by the real learner,
/// whose numbers mean nothing.
fn provenance(path: &Path) -> Result<(String, u32)> {
    let text = read(path)?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Malformed {
        path: path.to_path_buf(),
        line: e.line(),
        field: "(record)".into(),
        message: format!("{e}: re-run this run (delete its done.json, then reproduce --resume)"),
    })?;
    let field = |k: &str| v.get(k).and_then(|x| x.as_str());
    let runner = field("runner").unwrap_or(run_files::UNKNOWN);
    if runner != run_files::REAL_RUNNER {
        return Err(Error::Malformed {
            path: path.to_path_buf(),
            line: 1,
            field: "runner".into(),
            message: format!(
                "this run was written by the `{runner}` runner, not the real learner `{}`: its numbers are not results; re-run the scenario without --fake-runner",
                run_files::REAL_RUNNER
            ),
        });
    }
    let numerics = v
        .get("numerics")
        .and_then(|x| x.as_u64())
        .map_or(run_files::NUMERICS_BEFORE_FIELD, |n| n as u32);
    Ok((
        field("commit").unwrap_or(run_files::UNKNOWN).to_string(),
        numerics,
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

/// DAC's full-success windows of `verify.csv` (`[a, b]`, `(a, b)`, `(-inf, b]`, ... with exact
/// ends, `;`-separated; older files wrote `a..b` runs) for a person, ends to 2 decimals.
fn window_texts(field: &str) -> Vec<String> {
    let num = |t: &str| match t.trim() {
        "-inf" | "inf" => Some(t.trim().to_string()),
        t => crate::rational::parse(t).map(|q| format!("{:.2}", crate::rational::to_f64(&q))),
    };
    field
        .split(';')
        .filter_map(|w| {
            let w = w.trim();
            if let Some((a, b)) = w.split_once("..") {
                return Some(format!("[{}, {}]", num(a)?, num(b)?));
            }
            let (open, rest) = w.split_at(w.find(|c| c != '[' && c != '(')?);
            let (body, close) = rest.split_at(rest.rfind(|c| c != ']' && c != ')')? + 1);
            let (a, b) = body.split_once(',')?;
            Some(format!("{open}{}, {}{close}", num(a)?, num(b)?))
        })
        .collect()
}

/// Parses `verify.csv` (as written by `rewardbias verify --format csv`, read with its
/// writer's row type); of several rows of one task and reward (a `--gamma-grid` file) the
/// first counts.
pub fn load_verify(text: &str, path: &Path) -> Result<VerifyTable> {
    let rows: Vec<CsvRow> = csv::read_rows(text, path)?;
    let mut cells = BTreeMap::new();
    let mut flags = String::new();
    for r in rows {
        let (Ok(env), Ok(reward)) = (r.env.parse::<EnvKind>(), r.reward.parse::<RewardFn>()) else {
            continue;
        };
        if flags.is_empty() {
            flags = format!(
                "--gamma {} --horizon {} --expert {} --variant {}",
                r.gamma, r.horizon, r.expert, r.variant
            );
        }
        cells.entry((reward, env)).or_insert(ExactCell {
            success_min: r.success_min,
            success_max: r.success_max,
            looping: r.outcome_loop,
            failure: r.outcome_failure,
            timeout: r.outcome_timeout,
            guarantee: r.guarantee,
            absorbing_window: window_texts(&r.dac_success_intervals),
            thresholds: r.thresholds,
            blackwell: r.blackwell_min.zip(r.blackwell_max),
            dac_windows: r.dac_success_intervals,
        });
    }
    Ok(VerifyTable { flags, cells })
}

#[cfg(test)]
mod tests {
    use super::*;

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
