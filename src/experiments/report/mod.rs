//! `rewardbias report`: RESULTS.md's generated section and the SVG learning curves, from the
//! files of a reproduce directory alone.
//!
//! [`load`] reads the files into [`ReportData`]; [`render`] is a pure function of that data
//! (plus the paths it prints), so the same files give byte-identical output; [`report`] writes
//! the results atomically and replaces only the part of RESULTS.md between the markers.

pub mod attribution;
pub mod command;
mod exact;
mod load;
mod model;
mod sections;
mod table;

use std::path::{Component, Path, PathBuf};

use super::export::markdown;
use super::plots;
use super::run_files::files;
use crate::error::{Error, Result};

pub use load::{load, load_paper, load_verify, parse_paper};
pub use model::{env_title, Cell, ExactCell, Links, PaperTable, Rendered, ReportData, VerifyTable};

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

impl ReportOutcome {
    /// What `rewardbias report` prints on stderr: each warning, then what it wrote.
    pub fn describe(&self) -> String {
        let mut s: String = self
            .warnings
            .iter()
            .map(|w| format!("warning: {w}\n"))
            .collect();
        s += &format!(
            "report: wrote {} and {} plots",
            self.output.display(),
            self.plots.len()
        );
        s
    }
}

/// The generated section and the plots: a pure function of `data` and `links`.
pub fn render(data: &ReportData, links: &Links) -> Result<Rendered> {
    let mut plots = Vec::new();
    for env in data.columns() {
        let x_max = data.scenario.run_frames(env) as f64;
        let title = if data.curves_real {
            format!(
                "{}: success rate while training (real env frames)",
                env_title(env)
            )
        } else {
            format!("{}: success rate while training", env_title(env))
        };
        let series = data.series(env);
        let svg =
            plots::learning_curves(&title, "success rate (training episodes)", x_max, &series)?;
        plots.push((format!("{}.svg", env.short_name()), svg));
    }
    plots.extend(attribution::plots(data, &data.columns())?);
    Ok(Rendered {
        section: sections::section(data, links),
        plots,
    })
}

/// Loads, renders, and writes the plots and the Markdown file.
pub fn report(opts: &command::Args) -> Result<ReportOutcome> {
    let (data, warnings) = load(&opts.dir, &opts.paper)?;
    let out_dir = match opts.output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    for p in [
        opts.output.clone(),
        opts.dir.join(files::PLOTS).join("x.svg"),
    ] {
        crate::provenance::check_clean(super::run_files::COMMIT, &p, opts.allow_dirty)
            .map_err(Error::Usage)?;
    }
    crate::fsutil::check_writable(&opts.output)?;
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
        let p = opts.dir.join(files::PLOTS).join(name);
        crate::fsutil::write(&p, svg.as_bytes())?;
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
    crate::fsutil::write(&opts.output, merged.as_bytes())?;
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
}
