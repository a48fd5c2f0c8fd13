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

/// Broke: inside the value clip range `old + (new - old)` can round one ulp away from `new`
/// (when `old` and `new` are not within a factor of 2, e.g. near a sign change); the clipped
/// loss then won the max by that ulp and `gail::ppo` gave the sample's value gradient 0, where
/// CleanRL's autograd passes the clamp's gradient. Found by `ppo_total_loss_gradient`, whose
/// samples on that edge were skipped until the fix; fixed by taking autograd's `clamp` and
/// `maximum` rules in `gail::ppo`. Every edge problem among the first 5000 seeds of the
/// property test's generator now matches finite differences.
#[test]
fn value_clip_rounding_edge_keeps_the_gradient() {
    use crate::gail_props::{check_ppo_grad_batch, random_problem};
    use rewardbias::gail::policy::forward;
    use rewardbias::gail::{GailConfig, N_ACTIONS};
    let cfg = GailConfig {
        ent_coef: 0.05,
        ..GailConfig::default()
    };
    // A sample where the difference `new - old` need not be exact, inside the clip range:
    // a superset of the samples where the rounding happens.
    let on_edge = |params: &[f64], batch: &rewardbias::gail::rollout::Batch| {
        (0..batch.len()).any(|i| {
            let new = forward(params, batch.obs.row(i))[N_ACTIONS];
            let old = batch.values[i];
            let exact =
                new * old > 0.0 && new.abs() / 2.0 <= old.abs() && old.abs() <= 2.0 * new.abs();
            (new - old).abs() <= cfg.clip_coef && !exact
        })
    };
    let mut checked = 0;
    for seed in 0..5_000 {
        let (params, mut batch) = random_problem(seed, 0.12);
        // Advantages 0 take the policy clip's kinks out, which finite differences straddle.
        batch.advantages.iter_mut().for_each(|a| *a = 0.0);
        if on_edge(&params, &batch) {
            checked += 1;
            if let Err(e) = check_ppo_grad_batch(&params, &batch, &cfg) {
                panic!("seed {seed}: {e}");
            }
        }
    }
    assert!(
        checked > 0,
        "no problem on the rounding edge among 5000 seeds"
    );
}
