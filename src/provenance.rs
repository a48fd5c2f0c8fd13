//! Which code wrote a file: the git commit of a checkout, `-dirty` when the code that builds
//! the binary differs from it. `build.rs` includes this file to stamp the binary
//! (`REWARDBIAS_COMMIT`); the library exposes it so the rule is tested on real checkouts.
//!
//! Only std, so that the build script can include it as it is.

use std::path::Path;
use std::process::Command;

/// The paths whose changes change the binary: a change anywhere else (results, docs) leaves
/// the code at its commit.
pub const CODE: [&str; 4] = ["src", "build.rs", "Cargo.toml", "Cargo.lock"];

/// `git -C dir args`, its trimmed stdout when it succeeds and prints something.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

/// The commit of the checkout at `dir`, with `-dirty` when [`CODE`] has uncommitted or
/// untracked changes; `unknown` outside a checkout or without git.
pub fn commit_of(dir: &Path) -> String {
    let Some(mut commit) = git(dir, &["rev-parse", "HEAD"]) else {
        return "unknown".to_string();
    };
    let mut args = vec!["status", "--porcelain", "--untracked-files=all", "--"];
    args.extend(CODE);
    if git(dir, &args).is_some() {
        commit.push_str("-dirty");
    }
    commit
}

/// Whether a commit string names a modified tree.
pub fn is_dirty(commit: &str) -> bool {
    commit.ends_with("-dirty")
}

/// Whether `path` (a file to write) belongs to committed results: it, or a file beside it,
/// is tracked by git. Outside a checkout, or without git, nothing is committed.
pub fn is_committed(path: &Path) -> bool {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return false;
    }
    git(dir, &["ls-files", "--", "."]).is_some()
}

/// Refuses to write committed results (`path`, see [`is_committed`]) from a binary built from
/// a modified tree (`commit`), unless `allow` (`--allow-dirty`, for experiments): a committed
/// file must name the code that wrote it.
pub fn check_clean(commit: &str, path: &Path, allow: bool) -> Result<(), String> {
    if allow || !is_dirty(commit) || !is_committed(path) {
        return Ok(());
    }
    Err(format!(
        "{}: this binary was built from a modified tree ({commit}) and the file is in committed results: commit the code and rebuild, or pass --allow-dirty for an experiment",
        path.display()
    ))
}
