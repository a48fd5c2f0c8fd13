//! `report` on directories the scenario has outgrown and on runs that record real and padding
//! frames: pending rows, the DAC frame split and real-frame curves, through the real binary.

use crate::binary::{ok, rb, s, scratch};

/// A two-env, one-seed scenario with the given rows (the smoke budgets).
fn scenario(rows: &str) -> String {
    format!(
        "name = \"rows\"\ndescription = \"report rows test\"\nvariant = \"paper\"\nseeds = [1]\n\
         rewards = [{rows}]\ndemo_episodes = 20\neval_episodes = [5, 20]\n\n\
         [envs.empty]\nframes = 256\n\n[envs.doorkey]\nframes = 256\n\n\
         [train]\nnum_envs = 2\nnum_steps = 64\nnum_minibatches = 4\nupdate_epochs = 2\n\
         disc_steps = 2\ndisc_batch_size = 64\n"
    )
}

fn paper() -> String {
    format!("{}/scenarios/paper_table1.csv", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn rows_added_to_the_scenario_file_are_pending_not_an_error() {
    let d = scratch("rows-pending");
    let file = d.join("rows.toml");
    std::fs::write(&file, scenario("\"dac\", \"neutral\"")).unwrap();
    let out = d.join("out");
    ok(rb(&["reproduce", s(&file), "-o", s(&out), "--jobs", "1"]));
    // The file gains published DAC after the runs were made.
    std::fs::write(&file, scenario("\"dac\", \"neutral\", \"dac-logit\"")).unwrap();
    let md = d.join("RESULTS.md");
    let o = ok(rb(&["report", s(&out), "-o", s(&md), "--paper", &paper()]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("dac-logit") && err.contains("--force"),
        "{err}"
    );
    let text = std::fs::read_to_string(&md).unwrap();
    for needle in [
        "Pending: ",
        "| `log(D)-log(1-D)+absorbing` (published DAC, *not in the paper*) | *pending* (0/1 seeds) | *pending* (0/1 seeds) |",
        "| `-log(1-D)+absorbing` (the paper's DAC) | **",
        // Runs record their real and padding frames, so the curves are against real frames.
        "against real env frames (the DAC rows' absorbing padding steps excluded)",
    ] {
        assert!(text.contains(needle), "lacks {needle:?}:\n{text}");
    }
    // With one seed there is no seed-level interval, only the pooled one.
    assert!(!text.contains("; seeds "), "{text}");
}

#[test]
fn recorded_real_and_padding_frames_are_reported_and_plotted() {
    let d = scratch("rows-frames");
    let file = d.join("rows.toml");
    std::fs::write(&file, scenario("\"dac\", \"dac-logit\"")).unwrap();
    let out = d.join("out");
    ok(rb(&["reproduce", s(&file), "-o", s(&out), "--jobs", "1"]));
    // The runs record their real and padding frames; the report splits DAC's frames by them.
    let curve = std::fs::read_to_string(out.join("runs/empty/dac/seed1/curve.csv")).unwrap();
    let header: Vec<&str> = curve.lines().next().unwrap().split(',').collect();
    let last: Vec<&str> = curve.lines().last().unwrap().split(',').collect();
    let col = |name: &str| last[header.iter().position(|c| *c == name).unwrap()];
    let (real, padding) = (col("real_frames"), col("padding_frames"));
    assert_eq!(
        real.parse::<u64>().unwrap() + padding.parse::<u64>().unwrap(),
        col("frames").parse::<u64>().unwrap()
    );
    let md = d.join("RESULTS.md");
    ok(rb(&["report", s(&out), "-o", s(&md), "--paper", &paper()]));
    let text = std::fs::read_to_string(&md).unwrap();
    let split =
        format!("| `-log(1-D)+absorbing` (the paper's DAC) | real {real}, padding {padding} |");
    for needle in [
        "against real env frames (the DAC rows' absorbing padding steps excluded)",
        split.as_str(),
    ] {
        assert!(text.contains(needle), "lacks {needle:?}:\n{text}");
    }
    let svg = std::fs::read_to_string(out.join("plots/empty.svg")).unwrap();
    assert!(svg.contains("(real env frames)"), "{svg}");
}
