//! The learner's numerics version 2 (issue 27, docs/performance.md "Issue 27: the numerics
//! change"): its Adam ordering measured against the exact value, runs bit-identical across
//! rayon threads, `--jobs` and shards, and `report`/`diagnose` refusing runs of numerics 1.

use crate::binary::{self, fails_with, rb, result_files, s, scratch};
use num_rational::BigRational;
use num_traits::{Signed, Zero};
use rewardbias::gail::adam::Adam;
use std::path::Path;
use std::process::Command;

fn q(x: f64) -> BigRational {
    BigRational::from_float(x).unwrap()
}

/// |got - exact| in units of the last place of `exact` (its f64 rounding).
fn ulps(got: f64, exact: &BigRational) -> f64 {
    let e = num_traits::ToPrimitive::to_f64(exact).unwrap();
    let ulp = (f64::from_bits(e.abs().to_bits() + 1) - e.abs()).abs();
    let diff = (q(got) - exact).abs();
    num_traits::ToPrimitive::to_f64(&(diff / q(ulp))).unwrap()
}

/// The sweep behind the accuracy claim: the parameter update of one element, PyTorch's
/// ordering (numerics 1) and Kingma and Ba's (numerics 2), against the exact update for the
/// same f64 inputs. `sqrt(v)` is made exact (v = s^2 with s of 26 bits) so that only the
/// orderings differ; the bias corrections are the f64 values both orderings use.
#[test]
fn adam_numerics_2_is_at_least_as_accurate_as_pytorchs_ordering() {
    let (b1, b2, lr, eps) = (0.9f64, 0.999f64, 3e-4f64, 1e-5f64);
    let (mut max_old, mut max_new, mut sum_old, mut sum_new, mut n) = (0.0f64, 0.0f64, 0.0, 0.0, 0);
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    for t in [1i32, 2, 3, 10, 100, 1000, 5000, 19_520, 36_000] {
        let bc1 = 1.0 - b1.powi(t);
        let bc2 = (1.0 - b2.powi(t)).sqrt();
        for _ in 0..2000 {
            let m = ((next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
                * 10f64.powi(-((next() % 8) as i32));
            let s = ((next() >> 38) as f64 + 1.0) * 2f64.powi(-((next() % 40) as i32) - 26);
            let v = s * s;
            assert_eq!(v.sqrt(), s);
            let old = lr / bc1 * m / (v.sqrt() / bc2 + eps);
            let new = (lr * bc2 / bc1) * m / (v.sqrt() + eps * bc2);
            let exact = q(lr) * q(m) / (q(bc1) * (q(s) / q(bc2) + q(eps)));
            if exact.is_zero() {
                continue;
            }
            let (eo, en) = (ulps(old, &exact), ulps(new, &exact));
            max_old = max_old.max(eo);
            max_new = max_new.max(en);
            sum_old += eo;
            sum_new += en;
            n += 1;
        }
    }
    let (mean_old, mean_new) = (sum_old / f64::from(n), sum_new / f64::from(n));
    eprintln!(
        "adam update error vs exact over {n} cases: numerics 1 (PyTorch) max {max_old:.3} ulp, mean {mean_old:.3}; numerics 2 (Kingma-Ba) max {max_new:.3} ulp, mean {mean_new:.3}"
    );
    assert!(
        max_new <= max_old && mean_new <= mean_old,
        "{max_new} {max_old} {mean_new} {mean_old}"
    );

    // The learner's step is that ordering: one step from zero moments.
    let mut a = Adam::new(1, lr, eps);
    let (mut p, mut g) = (vec![0.25], vec![-0.0375]);
    a.step_scaled_clear(&mut p, &mut g, 1.0);
    let v1 = 0.999 * 0.0 + (1.0 - 0.999) * -0.0375f64 * -0.0375;
    let (st, e) = a.folded();
    assert_eq!(
        p[0],
        0.25 - st * ((1.0 - 0.9) * -0.0375 + 0.9 * 0.0) / (v1.sqrt() + e)
    );
    assert_eq!(g[0], 0.0);
}

fn scenario(dir: &Path) -> std::path::PathBuf {
    let text = r#"
name = "numerics"
description = "numerics 2 determinism"
variant = "paper"
seeds = [1]
rewards = ["neutral", "dac"]
demo_episodes = 50
eval_episodes = [20, 50]

[envs.empty]
frames = 32_768

[envs.doorkey]
frames = 32_768
"#;
    let p = dir.join("numerics.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn reproduce(scen: &Path, out: &Path, threads: &str, extra: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(["reproduce", s(scen), "-o", s(out)])
        .args(extra)
        .env("RAYON_NUM_THREADS", threads)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn numerics_2_runs_are_bit_identical_across_threads_jobs_and_shards() {
    let d = scratch("numerics-det");
    let scen = scenario(&d);
    let (one, two, sharded) = (d.join("one"), d.join("two"), d.join("sharded"));
    reproduce(&scen, &one, "1", &["--jobs", "1"]);
    reproduce(&scen, &two, "2", &["--jobs", "2"]);
    reproduce(&scen, &sharded, "2", &["--jobs", "1", "--shard", "1/2"]);
    reproduce(&scen, &sharded, "1", &["--jobs", "1", "--shard", "2/2"]);
    let strip = |dir: &Path| {
        let mut f = result_files(dir);
        // scenario.toml's first line names its source; the rest must agree.
        if let Some(v) = f.get_mut(Path::new("scenario.toml")) {
            let t = String::from_utf8_lossy(v).into_owned();
            *v = t
                .split_once('\n')
                .map_or(t.clone(), |x| x.1.to_string())
                .into_bytes();
        }
        f
    };
    let (a, b, c) = (strip(&one), strip(&two), strip(&sharded));
    assert!(a.keys().any(|k| k.ends_with("curve.csv")));
    assert_eq!(a.len(), b.len());
    for (k, v) in &a {
        assert!(
            b.get(k) == Some(v),
            "1 vs 2 threads and jobs differ in {}",
            k.display()
        );
        assert!(
            c.get(k) == Some(v),
            "unsharded vs shards differ in {}",
            k.display()
        );
    }
    let done = std::fs::read_to_string(one.join("runs/doorkey/dac/seed1/done.json")).unwrap();
    let rec: serde_json::Value = serde_json::from_str(&done).unwrap();
    assert_eq!(rec["numerics"], rewardbias::gail::NUMERICS);

    // `train -o` on 1 and 2 rayon threads: the same bytes.
    let train = |threads: &str, out: &Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_rewardbias"))
            .args([
                "train", "--env", "doorkey", "--reward", "neutral", "--seed", "3",
            ])
            .args([
                "--frames",
                "32768",
                "--demo-episodes",
                "50",
                "--eval-episodes",
                "20",
            ])
            .args(["-o", s(out)])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        result_files(out)
    };
    let (t1, t2) = (train("1", &d.join("t1")), train("2", &d.join("t2")));
    assert!(!t1.is_empty());
    assert_eq!(t1, t2, "train -o differs between 1 and 2 rayon threads");
}

#[test]
fn report_and_diagnose_refuse_runs_of_older_numerics() {
    let d = scratch("numerics-gate");
    let text = std::fs::read_to_string(format!(
        "{}/scenarios/smoke.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let start = text.find("rewards = [").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let scen = d.join("one.toml");
    std::fs::write(
        &scen,
        format!("{}rewards = [\"neutral\"]{}", &text[..start], &text[end..]),
    )
    .unwrap();
    let out = d.join("out");
    let o = rb(&[
        "reproduce",
        s(&scen),
        "-o",
        s(&out),
        "--fake-runner",
        "--jobs",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // As the real learner wrote them; the first run from before the numerics field.
    let mut dones: Vec<_> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path().join("neutral/seed1/done.json"))
        .collect();
    dones.sort();
    // `fresh`: the file is as reproduce wrote it, so it must carry this build's version.
    let edit = |p: &Path, drop_numerics: bool, fresh: bool| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        let m = v.as_object_mut().unwrap();
        m.insert("runner".into(), "gail".into());
        if fresh {
            assert_eq!(m["numerics"], rewardbias::gail::NUMERICS);
        }
        if drop_numerics {
            m.remove("numerics");
        }
        std::fs::write(p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    };
    for (k, p) in dones.iter().enumerate() {
        edit(p, k == 0, true);
    }
    let stale = dones[0].parent().unwrap().display().to_string();
    let results = out.join("RESULTS.md");
    let err = fails_with(&binary::report(&out, &results), 2, "numerics");
    assert!(
        err.contains(&stale) && err.contains("(numerics 1)"),
        "{err}"
    );
    assert!(
        err.contains("mixed with newer runs") && err.contains("rewardbias reproduce"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!results.exists());
    let o = rb(&["diagnose", s(&out)]);
    let err = fails_with(&o, 2, "numerics");
    assert!(
        err.contains(&stale) && err.contains("rewardbias reproduce"),
        "{err}"
    );

    // Every run from before the change: refused too (nothing to mix with, still stale).
    for p in &dones {
        edit(p, true, false);
    }
    let err = fails_with(&binary::report(&out, &results), 2, "older learner");
    assert!(err.contains("5 of 5 runs"), "{err}");
}
