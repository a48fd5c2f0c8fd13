//! Stamps the binary with the git commit it is built from (`REWARDBIAS_COMMIT`; `-dirty` for
//! a modified tree, `unknown` outside a checkout), so every record says which code wrote it.
//! The rule lives in `src/provenance.rs`, shared with the library.

#[allow(dead_code)]
#[path = "src/provenance.rs"]
mod provenance;

fn main() {
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let commit = provenance::commit_of(here);
    println!("cargo:rustc-env=REWARDBIAS_COMMIT={commit}");
    // A directory is scanned for any change, so every edit of the code reruns this script;
    // the branch's ref moves on every commit.
    for p in provenance::CODE {
        println!("cargo:rerun-if-changed={p}");
    }
    for w in ["HEAD", "packed-refs"] {
        git_path_watch(here, w);
    }
    if let Ok(o) = std::process::Command::new("git")
        .args(["rev-parse", "--symbolic-full-name", "HEAD"])
        .output()
    {
        let r = String::from_utf8_lossy(&o.stdout).trim().to_string();
        if r.starts_with("refs/") {
            git_path_watch(here, &r);
        }
    }
}

/// Watches a file of the git directory (`--git-path` resolves worktrees); a missing file
/// would make cargo rerun this script on every build, so only existing ones.
fn git_path_watch(here: &std::path::Path, name: &str) {
    let Ok(o) = std::process::Command::new("git")
        .arg("-C")
        .arg(here)
        .args(["rev-parse", "--git-path", name])
        .output()
    else {
        return;
    };
    let p = String::from_utf8_lossy(&o.stdout).trim().to_string();
    if !p.is_empty() && std::path::Path::new(&p).exists() {
        println!("cargo:rerun-if-changed={p}");
    }
}
