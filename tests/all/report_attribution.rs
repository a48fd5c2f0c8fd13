//! The report's attribution input: a real diagnose output parses into the counts the section
//! shows, and a malformed file is refused with its path and field.

use std::path::Path;

use rewardbias::experiments::report::attribution;

#[test]
fn malformed_diagnose_files_name_the_file_and_field() {
    let p = Path::new("results/x/diagnose.json");
    let missing = r#"{"guarantee": "exact-for-learned", "commit": "c", "success_margin": 0.1, "runs": [{"env": "empty", "reward": "neutral", "seed": 1, "checkpoints": []}]}"#;
    let e = attribution::parse(missing, p).unwrap_err().to_string();
    assert!(
        e.contains("diagnose.json") && e.contains("attribution"),
        "{e}"
    );
    let bad = r#"{"guarantee": "g", "commit": "c", "success_margin": 0.1, "runs": [{"env": "empty", "reward": "neutral", "seed": 1, "attribution": "maybe", "checkpoints": []}]}"#;
    let e = attribution::parse(bad, p).unwrap_err().to_string();
    assert!(
        e.contains("runs[0].attribution") && e.contains("maybe"),
        "{e}"
    );
    // A file written before the labels' margin: the missing field is named.
    let old = r#"{"guarantee": "g", "runs": []}"#;
    let e = attribution::parse(old, p).unwrap_err().to_string();
    assert!(e.contains("success_margin") || e.contains("commit"), "{e}");
    let e = attribution::parse("{not json", p).unwrap_err().to_string();
    assert!(e.contains("diagnose.json"), "{e}");
}
