//! Records the git commit the binary is built from (`REWARDBIAS_COMMIT`, "unknown" outside a
//! checkout or without git), so every run's record says which code wrote it.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=REWARDBIAS_COMMIT={commit}");
    println!("cargo:rerun-if-changed=build.rs");
    // `--git-path` resolves worktrees (their HEAD lives under the main repository's
    // .git/worktrees/NAME); the branch's ref file and packed-refs move on every commit.
    let mut watch = vec!["HEAD".to_string(), "packed-refs".to_string()];
    if let Some(r) = git(&["rev-parse", "--symbolic-full-name", "HEAD"]) {
        if r.starts_with("refs/") {
            watch.push(r);
        }
    }
    for w in watch {
        // A missing file would make cargo rerun this script on every build.
        if let Some(p) = git(&["rev-parse", "--git-path", &w]) {
            if std::path::Path::new(&p).exists() {
                println!("cargo:rerun-if-changed={p}");
            }
        }
    }
}
