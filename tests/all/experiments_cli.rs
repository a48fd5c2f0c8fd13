//! `reproduce` and `report` through the real binary: the smoke scenario end to end,
//! determinism over --jobs, resume after an interruption, shards, scenario changes, report
//! purity and malformed scenarios.
//!
//! The learner: these tests use the real one (`gail::minigrid::run`) when it is there. Until
//! it lands, `run` answers "not written yet" and the tests fall back to the hidden
//! `--fake-runner` (a deterministic stand-in), so the plumbing is tested either way; the
//! fallback is printed on stderr.

use crate::binary::{self, fails_with, ok, rb, result_files as files, s, scratch, stderr};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn smoke() -> String {
    format!("{}/scenarios/smoke.toml", env!("CARGO_MANIFEST_DIR"))
}

/// `[]` when the real learner works, `["--fake-runner"]` until it lands.
fn runner_flags() -> &'static [&'static str] {
    static FLAGS: OnceLock<Vec<&'static str>> = OnceLock::new();
    FLAGS.get_or_init(|| {
        let d = scratch("exp-probe");
        let scen = d.join("one.toml");
        let text = std::fs::read_to_string(smoke())
            .unwrap()
            .replace("rewards = [\"positive\", \"const-positive\", \"negative\", \"const-negative\", \"dac\", \"neutral\", \"dac-logit\", \"env-reward\"]", "rewards = [\"neutral\"]");
        std::fs::write(&scen, text).unwrap();
        let o = rb(&["reproduce", s(&scen), "-o", s(&d.join("out")), "--jobs", "1"]);
        if o.status.success() {
            vec![]
        } else {
            let e = stderr(&o);
            assert!(e.contains("not written yet"), "the real learner fails: {e}");
            eprintln!("NOTE: gail::minigrid::run is not written yet; testing with --fake-runner");
            vec!["--fake-runner"]
        }
    })
}

fn reproduce(scenario: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["reproduce", scenario, "-o", s(out)];
    args.extend_from_slice(runner_flags());
    args.extend_from_slice(extra);
    rb(&args)
}

/// The files two result directories differ in (scenario.toml names its source, so it is
/// compared without its first line).
fn differences(a: &Path, b: &Path) -> Vec<PathBuf> {
    let (fa, fb) = (files(a), files(b));
    let mut keys: Vec<&PathBuf> = fa.keys().chain(fb.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter(|k| {
            let strip = |v: Option<&Vec<u8>>| {
                v.map(|v| {
                    let t = String::from_utf8_lossy(v).into_owned();
                    if k.as_os_str() == "scenario.toml" {
                        t.split_once('\n').map_or(t.clone(), |x| x.1.to_string())
                    } else {
                        t
                    }
                })
            };
            strip(fa.get(*k)) != strip(fb.get(*k))
        })
        .cloned()
        .collect()
}

fn summary_rows(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("summary.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(String::from)
        .collect()
}

/// `ran N` and `skipped M` from reproduce's closing line.
fn counts(o: &Output) -> (usize, usize) {
    let e = stderr(o);
    let num = |after: &str| -> usize {
        let i = e
            .find(after)
            .unwrap_or_else(|| panic!("no `{after}` in: {e}"))
            + after.len();
        e[i..]
            .split(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    (num("ran "), num("skipped "))
}

#[test]
fn smoke_scenario_end_to_end() {
    let d = scratch("exp-e2e");
    let out = d.join("smoke");
    let o = ok(reproduce(&smoke(), &out, &["--jobs", "2"]));
    assert_eq!(counts(&o), (40, 0));
    let rows = summary_rows(&out);
    assert_eq!(rows.len(), 40);
    assert!(rows.iter().all(|r| r.contains(",done,")), "{rows:?}");
    for f in ["curve.csv", "eval.csv", "timing.csv", "done.json"] {
        assert!(
            out.join("runs/redbluedoors/env-reward/seed1")
                .join(f)
                .exists(),
            "{f}"
        );
    }
    // The exact analysis and the claims, as RESULTS.md's commands say.
    let v = ok(rb(&["verify", "--format", "csv"]));
    std::fs::write(out.join("verify.csv"), &v.stdout).unwrap();
    ok(rb(&[
        "claims",
        "--env",
        "empty",
        "--format",
        "json",
        "-o",
        s(&out.join("claims.json")),
    ]));
    ok(rb(&[
        "diagnose",
        s(&out),
        "--format",
        "json",
        "-o",
        s(&out.join("diagnose.json")),
    ]));
    let results = d.join("RESULTS.md");
    let r = ok(binary::report(&out, &results));
    assert!(!stderr(&r).contains("warning"), "{}", stderr(&r));
    let md = std::fs::read_to_string(&results).unwrap();
    // The attribution section comes from the diagnose output of these runs.
    let diag: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagnose.json")).unwrap()).unwrap();
    let first = &diag["runs"][0];
    assert!(md.contains("### Attribution: the optimum under the learned reward"));
    assert!(!md.contains("No `diagnose.json`"), "{md}");
    assert!(
        md.contains(&format!("{} 1", first["attribution"].as_str().unwrap())),
        "{md}"
    );
    for needle in [
        "<!-- BEGIN GENERATED: smoke",
        "<!-- END GENERATED: smoke -->",
        "rewardbias reproduce ",
        "rewardbias verify --gamma 99/100 --horizon infinite --expert first --variant paper --format csv > smoke/verify.csv",
        "rewardbias claims --format json -o smoke/claims.json",
        "rewardbias report smoke -o RESULTS.md",
        "| `-log(1-D)` |",
        "| `-log(0.5)` |",
        "| `log(D)` |",
        "| `log(0.5)` |",
        "| `-log(1-D)+absorbing` (the paper's DAC) |",
        "| `log(D)-log(1-D)+absorbing` (published DAC, *not in the paper*) |",
        "**11 of the 14 cells with a non-zero std (11 of all 30) have no such k**",
        "| `log(D)-log(1-D)` | GoToDoor-6x6 | 0.97 ± 0.15 | 60 | 58/60 = 0.9667 (0.1795) |",
        "seed-level 95% t-interval",
        "| `log(D)-log(1-D)` |",
        "| env reward (PPO) (*not in the paper*) |",
        "| reward | Empty-Random-6x6 | DoorKey-6x6 | GoToDoor-6x6 | RedBlueDoors-6x6 | DistShift1 |",
        "(paper 0.97 ± 0.15)",
        "95% Wilson interval",
        "### What the exact analysis predicts",
        "0.00 (loop 1.00)",
        "![RedBlueDoors-6x6](smoke/plots/redbluedoors.svg)",
        "| 1 | Empty-Random-6x6 | **",
        "Runs finished: **40 of 40**",
    ] {
        assert!(md.contains(needle), "RESULTS.md lacks {needle:?}:\n{md}");
    }
    for env in ["empty", "doorkey", "distshift1", "gotodoor", "redbluedoors"] {
        let svg = std::fs::read_to_string(out.join("plots").join(format!("{env}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("log(D)-log(1-D)"),
            "{env}"
        );
    }
}

#[test]
fn jobs_1_and_jobs_2_give_identical_files() {
    let d = scratch("exp-jobs");
    ok(reproduce(&smoke(), &d.join("a"), &["--jobs", "1"]));
    ok(reproduce(
        &smoke(),
        &d.join("b"),
        &["--jobs", "2", "--threads-per-run", "2"],
    ));
    let diff = differences(&d.join("a"), &d.join("b"));
    assert!(diff.is_empty(), "--jobs 1 and --jobs 2 differ in {diff:?}");
    assert!(files(&d.join("a")).len() >= 1 + 1 + 40 * 3);
}

#[test]
fn resume_redoes_only_interrupted_runs_and_gives_the_same_files() {
    let d = scratch("exp-resume");
    let (a, b) = (d.join("a"), d.join("b"));
    ok(reproduce(&smoke(), &a, &["--jobs", "2"]));
    ok(reproduce(&smoke(), &b, &["--jobs", "2"]));
    // Interrupt two runs: one lost its marker and has a half-written curve, one lost its
    // directory except a stray temporary file.
    let r1 = b.join("runs/doorkey/dac/seed1");
    std::fs::remove_file(r1.join("done.json")).unwrap();
    let curve = std::fs::read(r1.join("curve.csv")).unwrap();
    std::fs::write(r1.join("curve.csv"), &curve[..curve.len() / 2]).unwrap();
    let r2 = b.join("runs/empty/neutral/seed1");
    std::fs::remove_dir_all(&r2).unwrap();
    std::fs::create_dir_all(&r2).unwrap();
    std::fs::write(r2.join(".eval.csv.123.tmp"), "partial").unwrap();
    let kept = b.join("runs/gotodoor/positive/seed1/timing.csv");
    let (kept_bytes, kept_time) = (
        std::fs::read(&kept).unwrap(),
        std::fs::metadata(&kept).unwrap().modified().unwrap(),
    );

    // Without --resume the directory is refused, naming the flag.
    let o = reproduce(&smoke(), &b, &["--jobs", "2"]);
    fails_with(&o, 2, "pass --resume");

    let o = ok(reproduce(&smoke(), &b, &["--jobs", "2", "--resume"]));
    assert_eq!(counts(&o), (2, 38), "{}", stderr(&o));
    assert!(!r2.join(".eval.csv.123.tmp").exists());
    assert_eq!(std::fs::read(&kept).unwrap(), kept_bytes);
    assert_eq!(
        std::fs::metadata(&kept).unwrap().modified().unwrap(),
        kept_time
    );
    let diff = differences(&a, &b);
    assert!(
        diff.is_empty(),
        "resumed and uninterrupted runs differ in {diff:?}"
    );

    // Nothing left to do: a second resume runs nothing and changes nothing.
    let o = ok(reproduce(&smoke(), &b, &["--resume"]));
    assert_eq!(counts(&o), (0, 40));
    assert!(differences(&a, &b).is_empty());
}

#[test]
fn a_killed_reproduce_resumes_to_the_same_files() {
    // The fake learner, slowed down, so that the process dies with runs in flight.
    let d = scratch("exp-kill");
    let (a, b) = (d.join("a"), d.join("b"));
    let args = |out: &Path| {
        vec![
            "reproduce".to_string(),
            smoke(),
            "-o".into(),
            s(out).into(),
            "--fake-runner".into(),
            "--jobs".into(),
            "2".into(),
        ]
    };
    ok(Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(args(&a))
        .output()
        .unwrap());
    let mut child = Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(args(&b))
        .args(["--fake-delay-ms", "25"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // 40 runs x 4 updates x 25 ms on 2 workers: about 2 s; die after about a third.
    std::thread::sleep(std::time::Duration::from_millis(600));
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "the run finished before the kill; raise the delay"
    );
    // Finished runs are those with a marker (the summary may lag one run behind).
    let done_before = files(&b)
        .keys()
        .filter(|k| k.ends_with("done.json"))
        .count();
    assert!(done_before < 40);
    let mut resume = args(&b);
    resume.push("--resume".into());
    let o = ok(Command::new(env!("CARGO_BIN_EXE_rewardbias"))
        .args(&resume)
        .output()
        .unwrap());
    let (ran, skipped) = counts(&o);
    assert_eq!(ran + skipped, 40);
    assert_eq!(skipped, done_before, "{}", stderr(&o));
    let diff = differences(&a, &b);
    assert!(
        diff.is_empty(),
        "killed + resumed and uninterrupted differ in {diff:?}"
    );
}

#[test]
fn shards_cover_the_grid_exactly_once() {
    let d = scratch("exp-shards");
    let (full, sharded) = (d.join("full"), d.join("sharded"));
    ok(reproduce(&smoke(), &full, &["--jobs", "2"]));
    let mut ran = 0;
    for i in 1..=3 {
        let shard = format!("{i}/3");
        let o = ok(reproduce(&smoke(), &sharded, &["--shard", &shard]));
        let (r, skipped) = counts(&o);
        assert_eq!(skipped, 0);
        // 40 runs: shards of 14, 13, 13, and grid index k belongs to shard k mod 3 + 1.
        assert_eq!(r, if i == 1 { 14 } else { 13 }, "shard {shard}");
        let done: Vec<usize> = summary_rows(&sharded)
            .iter()
            .enumerate()
            .filter(|(_, r)| r.contains(",done,"))
            .map(|(k, _)| k)
            .collect();
        assert!(done.iter().all(|k| k % 3 < i), "shard {shard}: {done:?}");
        ran += r;
    }
    assert_eq!(ran, 40);
    assert!(differences(&full, &sharded).is_empty());
    let o = rb(&["reproduce", &smoke(), "-o", s(&sharded), "--shard", "4/3"]);
    fails_with(&o, 2, "use i/n with 1 <= i <= n");
}

#[test]
fn a_different_scenario_is_refused_unless_forced() {
    let d = scratch("exp-force");
    let out = d.join("out");
    ok(reproduce(&smoke(), &out, &[]));
    let changed = d.join("changed.toml");
    let text = std::fs::read_to_string(smoke()).unwrap();
    let text = text.replacen(
        "[envs.empty]\nframes = 512",
        "[envs.empty]\nframes = 384",
        1,
    );
    std::fs::write(&changed, text).unwrap();
    let o = reproduce(s(&changed), &out, &["--resume"]);
    let e = fails_with(&o, 2, "holds results of a different scenario");
    assert!(e.contains("--force"), "{e}");
    assert!(e.contains("`envs[0].config.frames`: 512 vs 384"), "{e}");
    // Forced: only the eight Empty runs are redone.
    let o = ok(reproduce(s(&changed), &out, &["--force"]));
    assert_eq!(counts(&o), (8, 32), "{}", stderr(&o));
    // A directory that is not a reproduce directory is refused.
    let other = d.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    let o = reproduce(&smoke(), &other, &[]);
    fails_with(&o, 2, "not a reproduce directory");
}

#[test]
fn report_is_a_pure_function_of_the_files_and_keeps_the_prose() {
    let d = scratch("exp-report");
    let a = d.join("a");
    ok(reproduce(&smoke(), &a, &["--jobs", "2"]));
    let v = ok(rb(&["verify", "--format", "csv"]));
    std::fs::write(a.join("verify.csv"), &v.stdout).unwrap();
    let results = a.join("RESULTS.md");
    std::fs::write(
        &results,
        "# Mine\n\nprose before\n\n<!-- BEGIN GENERATED: smoke (old) -->\nstale\n<!-- END GENERATED: smoke -->\n\nprose after\n",
    )
    .unwrap();
    let run = |dir: &Path| ok(binary::report(dir, &dir.join("RESULTS.md")));
    let r = run(&a);
    assert!(
        stderr(&r).contains("claims.json is missing")
            && stderr(&r).contains("rewardbias claims --format json -o")
    );
    let first = std::fs::read_to_string(&results).unwrap();
    assert!(first.starts_with("# Mine\n\nprose before\n\n<!-- BEGIN GENERATED: smoke (written"));
    assert!(
        first.ends_with("<!-- END GENERATED: smoke -->\n\nprose after\n"),
        "{first}"
    );
    assert!(!first.contains("stale"));
    let plots = |dir: &Path| -> Vec<Vec<u8>> {
        ["empty", "doorkey", "distshift1", "gotodoor", "redbluedoors"]
            .iter()
            .map(|e| std::fs::read(dir.join("plots").join(format!("{e}.svg"))).unwrap())
            .collect()
    };
    let first_plots = plots(&a);
    run(&a);
    assert_eq!(std::fs::read_to_string(&results).unwrap(), first);
    assert_eq!(plots(&a), first_plots);
    // A copy of the files elsewhere gives the same bytes: only the files matter.
    let b = d.join("b");
    std::fs::create_dir_all(&b).unwrap();
    for (rel, bytes) in files(&a) {
        if rel.starts_with("plots") {
            continue;
        }
        let p = b.join(&rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
    copy_timings(&a, &b);
    run(&b);
    assert_eq!(
        std::fs::read_to_string(b.join("RESULTS.md")).unwrap(),
        first
    );
    assert_eq!(plots(&b), first_plots);
}

fn copy_timings(from: &Path, to: &Path) {
    for env in ["empty", "doorkey", "distshift1", "gotodoor", "redbluedoors"] {
        let ed = from.join("runs").join(env);
        for row in std::fs::read_dir(&ed).unwrap() {
            let row = row.unwrap().path();
            let t = row.join("seed1/timing.csv");
            let dest = to.join(t.strip_prefix(from).unwrap());
            std::fs::copy(&t, dest).unwrap();
        }
    }
}

#[test]
fn report_names_what_is_missing() {
    let d = scratch("exp-report-missing");
    let o = rb(&["report", s(&d), "-o", s(&d.join("R.md"))]);
    fails_with(
        &o,
        2,
        "not a reproduce directory; run `rewardbias reproduce SCENARIO.toml -o",
    );
}

#[test]
fn malformed_scenarios_name_file_line_and_field() {
    let d = scratch("exp-malformed");
    let base = std::fs::read_to_string(smoke()).unwrap();
    let line_of =
        |text: &str, needle: &str| 1 + text[..text.find(needle).unwrap()].matches('\n').count();
    let cases: Vec<(String, &str, &str, &str)> = vec![
        (
            base.replace("num_minibatches = 4", "num_minibatchs = 4"),
            "num_minibatchs",
            "train.num_minibatchs",
            "unknown field `num_minibatchs`",
        ),
        (
            base.replace("\"dac\", \"neutral\"", "\"dac\", \"nuetral\""),
            "\"nuetral\"",
            "rewards[5]",
            "unknown reward `nuetral`",
        ),
        (
            base.replace(
                "[envs.gotodoor]\nframes = 512",
                "[envs.gotodoor]\nframes = \"512\"",
            ),
            "frames = \"512\"",
            "envs.gotodoor.frames",
            "invalid type: string",
        ),
        (
            base.replace("[envs.distshift1]", "[envs.distshift]"),
            "[envs.distshift]",
            "envs.distshift",
            "unknown variant `distshift`",
        ),
        (
            base.replace("seeds = [1]", "seeds = [1, 1]"),
            "seeds = [1, 1]",
            "seeds[1]",
            "seed 1 is listed twice",
        ),
        (
            base.replace("eval_episodes = [5, 20]", "eval_episodes = [5]"),
            "eval_episodes",
            "eval_episodes",
            "give two positive episode counts",
        ),
        (
            base.replace("num_steps = 128", "num_steps = 99"),
            "num_steps = 99",
            "envs.redbluedoors.num_steps",
            "num_minibatches must divide",
        ),
    ];
    for (i, (text, at, field, message)) in cases.iter().enumerate() {
        let f = d.join(format!("bad{i}.toml"));
        std::fs::write(&f, text).unwrap();
        let o = reproduce(s(&f), &d.join(format!("out{i}")), &[]);
        assert_eq!(o.status.code(), Some(2), "case {i}: {}", stderr(&o));
        let want = format!(
            "error: {}:{}: field `{field}`: ",
            f.display(),
            line_of(text, at)
        );
        let e = stderr(&o);
        assert!(
            e.starts_with(&want) && e.contains(message),
            "case {i}: want {want}…{message}, got {e}"
        );
        assert!(
            !d.join(format!("out{i}")).exists(),
            "case {i}: nothing is written"
        );
    }
}

/// `reproduce --shard slurm` with the variables of task `id` of `sbatch --array=1-3`.
fn slurm_task(out: &Path, id: usize, delay_ms: &str) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rewardbias"));
    c.args(["reproduce", &smoke(), "-o", s(out), "--fake-runner"])
        .args(["--shard", "slurm", "--resume", "--jobs", "1"])
        .env("SLURM_ARRAY_TASK_ID", id.to_string())
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_MAX", "3")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .env("SLURM_ARRAY_TASK_STEP", "1")
        .args(["--fake-delay-ms", delay_ms]);
    c
}

#[test]
fn concurrent_slurm_shards_in_one_directory_equal_one_run_and_a_killed_one_resumes() {
    let d = scratch("exp-slurm");
    let (full, shared) = (d.join("full"), d.join("shared"));
    ok(rb(&[
        "reproduce",
        &smoke(),
        "-o",
        s(&full),
        "--fake-runner",
        "--jobs",
        "2",
    ]));
    // Three array tasks at once into one directory; task 2 is killed mid-run.
    let spawn = |id| {
        slurm_task(&shared, id, "10")
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (t1, mut t2, t3) = (spawn(1), spawn(2), spawn(3));
    // 13 or 14 runs x 4 updates x 10 ms per task: about 0.5 s; kill task 2 after about a third.
    std::thread::sleep(std::time::Duration::from_millis(200));
    t2.kill().unwrap();
    assert!(
        !t2.wait().unwrap().success(),
        "task 2 finished before the kill; raise the delay"
    );
    // Tasks 1 and 3 are shards 1/3 and 3/3 of the 40-run grid: 14 and 13 runs.
    for (t, runs) in [(t1, 14), (t3, 13)] {
        let o = t.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(counts(&o), (runs, 0), "{}", stderr(&o));
    }
    // Task 2's finished runs are those with a marker; its restart redoes only the others.
    let finished = |dir: &Path| -> Vec<usize> {
        summary_rows(dir)
            .iter()
            .enumerate()
            .filter(|(_, r)| r.contains(",done,"))
            .map(|(k, _)| k)
            .collect()
    };
    let markers = files(&shared)
        .keys()
        .filter(|k| k.ends_with("done.json"))
        .count();
    assert!(markers < 40, "task 2 was not interrupted");
    let task2_done = markers - 27;
    let o = slurm_task(&shared, 2, "0").output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(counts(&o), (13 - task2_done, task2_done), "{}", stderr(&o));
    assert!(stderr(&o).contains("shard 2/3"), "{}", stderr(&o));
    assert_eq!(finished(&shared), (0..40).collect::<Vec<_>>());
    let diff = differences(&full, &shared);
    assert!(
        diff.is_empty(),
        "three concurrent shards and one unsharded run differ in {diff:?}"
    );
    // A task outside an array, or of an array that is no range, is told which variable.
    let o = rb(&[
        "reproduce",
        &smoke(),
        "-o",
        s(&d.join("x")),
        "--shard",
        "slurm",
    ]);
    fails_with(&o, 2, "SLURM_ARRAY_TASK_ID is not set");
    let o = slurm_task(&d.join("y"), 2, "0")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .output()
        .unwrap();
    fails_with(&o, 2, "SLURM_ARRAY_TASK_COUNT=2");
}
