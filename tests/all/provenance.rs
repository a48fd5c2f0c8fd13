//! Provenance: a binary built from a modified tree says so (`<commit>-dirty`), and such a
//! binary refuses to write committed results. Checked on a temporary clone of this checkout.

use std::path::Path;
use std::process::Command;

use rewardbias::provenance::{check_clean, commit_of, is_committed};

fn git(dir: &Path, args: &[&str]) -> String {
    let o = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "git {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap().trim().to_string()
}

#[test]
fn a_modified_tree_is_dirty_and_refuses_committed_results() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    if Command::new("git").arg("--version").output().is_err() || !here.join(".git").exists() {
        // Not a checkout (a packaged source): nothing to compare against.
        assert_eq!(commit_of(here), "unknown");
        return;
    }
    let tmp = std::env::temp_dir().join(format!("rb-provenance-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    git(
        here,
        &[
            "clone",
            "--quiet",
            "--no-checkout",
            ".",
            tmp.to_str().unwrap(),
        ],
    );
    git(
        &tmp,
        &[
            "checkout",
            "--quiet",
            "HEAD",
            "--",
            "src",
            "build.rs",
            "Cargo.toml",
            "Cargo.lock",
            "results/table1/claims.json",
        ],
    );
    let head = git(&tmp, &["rev-parse", "HEAD"]);
    assert_eq!(commit_of(&tmp), head, "a fresh clone is clean");
    // A change outside the code (a result, a doc) leaves the code at its commit.
    std::fs::write(tmp.join("NOTES.txt"), "not code").unwrap();
    assert_eq!(commit_of(&tmp), head);
    // A change to the code, tracked or new, makes it dirty.
    let lib = tmp.join("src/lib.rs");
    let text = std::fs::read_to_string(&lib).unwrap();
    std::fs::write(&lib, format!("{text}\n// edited\n")).unwrap();
    let dirty = commit_of(&tmp);
    assert_eq!(dirty, format!("{head}-dirty"));
    std::fs::write(&lib, &text).unwrap();
    assert_eq!(commit_of(&tmp), head);
    std::fs::write(tmp.join("src/new.rs"), "// new").unwrap();
    assert_eq!(commit_of(&tmp), format!("{head}-dirty"));
    // A dirty binary refuses to write a committed file, and is let through by the override
    // or for a file outside the committed results.
    let committed = tmp.join("results/table1/diagnose.json");
    assert!(is_committed(&committed));
    let e = check_clean(&dirty, &committed, false).unwrap_err();
    assert!(
        e.contains("--allow-dirty") && e.contains("modified tree"),
        "{e}"
    );
    assert!(check_clean(&dirty, &committed, true).is_ok());
    assert!(check_clean(&head, &committed, false).is_ok());
    let scratch = std::env::temp_dir().join(format!("rb-provenance-out-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    assert!(!is_committed(&scratch.join("diagnose.json")));
    assert!(check_clean(&dirty, &scratch.join("diagnose.json"), false).is_ok());
    let _ = std::fs::remove_dir_all(&tmp);
    let _ = std::fs::remove_dir_all(&scratch);
}

/// `scripts/check-results` names a derived file that is not what the code writes, and passes
/// the ones that are.
#[test]
fn check_results_names_an_edited_derived_file() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = std::env::temp_dir().join(format!("rb-check-results-{}", std::process::id()));
    let d = root.join("results/table1");
    std::fs::create_dir_all(&d).unwrap();
    for f in ["verify.csv", "claims.json"] {
        std::fs::copy(here.join("results/table1").join(f), d.join(f)).unwrap();
    }
    let run = || {
        Command::new("bash")
            .arg(here.join("scripts/check-results"))
            .args(["--only", "verify,claims", "--root"])
            .arg(&root)
            .env("REWARDBIAS_BIN", env!("CARGO_BIN_EXE_rewardbias"))
            .output()
            .unwrap()
    };
    let o = run();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // One number of the claims changed by hand.
    let claims = d.join("claims.json");
    let text = std::fs::read_to_string(&claims).unwrap();
    let edited = text.replacen("confirmed", "refuted", 1);
    assert_ne!(edited, text);
    std::fs::write(&claims, edited).unwrap();
    let o = run();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains(&format!("MISMATCH {}", claims.display())),
        "{out}"
    );
    assert!(
        out.contains(&format!("ok {}", d.join("verify.csv").display())),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&root);
}
