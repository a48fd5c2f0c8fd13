//! One test per fixed bug, each named after what broke and citing the commit that fixed it
//! (ripgrep's `tests/regression.rs`). A test here must fail on the code before the fix.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn rb(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        o.status.success(),
        "rewardbias {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rb-regression-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every file below `dir` with its bytes, except the machine-dependent `timing.csv`.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n != "timing.csv") {
                let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Broke: a `reproduce` killed while writing left `.NAME.PID.tmp` files behind, and a
/// `--resume` of that directory kept them, so it differed from an uninterrupted run (the
/// kill-and-resume test was flaky). Fixed in 8491ff3: `reproduce` clears stale temporaries
/// before running.
#[test]
fn resume_after_an_interrupted_writer_equals_an_uninterrupted_run() {
    let d = scratch("interrupted-writer");
    let smoke = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/smoke.toml");
    let (a, b) = (d.join("a"), d.join("b"));
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    rb(&["reproduce", smoke, "-o", sa, "--fake-runner", "--jobs", "1"]);
    rb(&["reproduce", smoke, "-o", sb, "--fake-runner", "--jobs", "1"]);
    // What a writer killed between creating and renaming its temporary files leaves: the
    // run it was writing has no marker, and temporaries lie beside the targets.
    let run = b.join("runs/empty/positive/seed1");
    std::fs::remove_file(run.join("done.json")).unwrap();
    std::fs::write(run.join(".curve.csv.4242.tmp"), "half a curve").unwrap();
    std::fs::write(b.join(".summary.csv.4242.tmp"), "half a summary").unwrap();
    rb(&[
        "reproduce",
        smoke,
        "-o",
        sb,
        "--fake-runner",
        "--jobs",
        "1",
        "--resume",
    ]);
    let (ta, tb) = (tree(&a), tree(&b));
    let differ: Vec<&PathBuf> = ta
        .keys()
        .chain(tb.keys())
        .filter(|k| ta.get(*k) != tb.get(*k))
        .collect();
    assert!(
        differ.is_empty(),
        "the resumed directory differs in {differ:?}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
