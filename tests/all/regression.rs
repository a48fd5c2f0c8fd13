//! One test per fixed bug, each named after what broke and citing the commit that fixed it
//! (ripgrep's `tests/regression.rs`). A test here must fail on the code before the fix.

use crate::binary::{ok, rb, result_files as tree, scratch};
use std::path::PathBuf;

/// Broke: a `reproduce` killed while writing left `.NAME.PID.tmp` files behind, and a
/// `--resume` of that directory kept them, so it differed from an uninterrupted run (the
/// kill-and-resume test was flaky). Fixed in 8491ff3: `reproduce` clears stale temporaries
/// before running.
#[test]
fn resume_after_an_interrupted_writer_equals_an_uninterrupted_run() {
    let d = scratch("regression-interrupted-writer");
    let smoke = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/smoke.toml");
    let (a, b) = (d.join("a"), d.join("b"));
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    let fake = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "reproduce",
            smoke,
            "-o",
            out,
            "--fake-runner",
            "--jobs",
            "1",
        ];
        args.extend_from_slice(extra);
        ok(rb(&args));
    };
    fake(sa, &[]);
    fake(sb, &[]);
    // What a writer killed between creating and renaming its temporary files leaves: the
    // run it was writing has no marker, and temporaries lie beside the targets.
    let run = b.join("runs/empty/positive/seed1");
    std::fs::remove_file(run.join("done.json")).unwrap();
    std::fs::write(run.join(".curve.csv.4242.tmp"), "half a curve").unwrap();
    std::fs::write(b.join(".summary.csv.4242.tmp"), "half a summary").unwrap();
    fake(sb, &["--resume"]);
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
