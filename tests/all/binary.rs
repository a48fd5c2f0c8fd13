//! What the suites that run the `rewardbias` binary share: running it, reading its output,
//! scratch space, and the files of a result directory.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the binary with `args` in the package root (where `scenarios/` is).
pub fn rb(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

/// Its standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Its standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `o`, once it is checked to have succeeded (else its stderr is the failure message).
pub fn ok(o: Output) -> Output {
    assert!(o.status.success(), "failed: {}", stderr(&o));
    o
}

/// The stderr of `o`, once it is checked to have failed with exit code `code` and to say
/// `needle`.
pub fn fails_with(o: &Output, code: i32, needle: &str) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{e}");
    assert!(e.contains(needle), "{e}");
    e
}

/// The stderr of `o`, once it is checked to have failed with exit code `code` in one line that
/// says every one of `needles` (the standard for bad input: one line naming the file and the fix).
pub fn fails_in_one_line(o: &Output, code: i32, needles: &[&str]) -> String {
    let e = fails_with(o, code, needles[0]);
    assert!(needles.iter().all(|n| e.contains(n)), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    e
}

/// `rewardbias report DIR -o OUTPUT` against the committed paper table.
pub fn report(dir: &Path, output: &Path) -> Output {
    let paper = format!("{}/scenarios/paper_table1.csv", env!("CARGO_MANIFEST_DIR"));
    rb(&["report", s(dir), "-o", s(output), "--paper", &paper])
}

/// The standard output of a run of `args` that must succeed.
pub fn ok_stdout(args: &[&str]) -> String {
    let o = rb(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    String::from_utf8(o.stdout).expect("utf-8")
}

/// A fresh, empty directory named `name` (prefix it with the suite) for this test process.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rb-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The path `name` (prefix it with the suite) in a directory this test process shares between
/// its tests and never empties.
pub fn scratch_file(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rb-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d.join(name)
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file under `dir` (relative path -> bytes), without the machine-dependent
/// `timing.csv`.
pub fn result_files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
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
