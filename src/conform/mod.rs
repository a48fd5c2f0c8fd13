//! Replays conformance traces and compares every recorded field bit-exactly: traces of the
//! reference Python package (checked as the reference variant; format as in the traces'
//! FORMAT.md) and traces of the paper authors' fork (checked as the paper variant, marked by
//! the episode field `"variant": "paper"`).
//!
//! A reference episode is replayed twice: from `reset(seed)` (which also checks our layout
//! RNG against the recorded `initial` state and `reset_obs`), and from the recorded `initial`
//! state alone. A paper episode is replayed from its `initial` state only, since the fork
//! seeds through old gym's RandomState, which we do not reproduce; instead its initial state
//! must be one of the states our paper variant's `reset` can produce. The fork has one
//! `done` flag; see [`compare_flags`] for how our two flags are checked against it.
//! Rewards are compared as IEEE-754 bit patterns.

use std::collections::HashSet;
use std::fmt;
use std::io::Write;
use std::path::Path;
use std::sync::OnceLock;

use serde_json::Value;

use crate::envs::grid::{color, obj, Cell, Grid};
use crate::envs::obs::OBS_LEN;
use crate::envs::{initial_states, Env, EnvKind, EnvSpec, EnvState, Pos, StepOutcome, Variant};
use crate::error::{Error, Result};

pub mod command;
mod trace;

use trace::{declared_variant, parse_episode, Episode, Step};

/// The first difference between a recorded episode and our replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// `seed` or `state` replay.
    pub replay: &'static str,
    /// The step (1-based; 0 = the reset).
    pub step: usize,
    /// The field that differs.
    pub field: String,
    /// The recorded value.
    pub expected: String,
    /// Ours.
    pub got: String,
}

impl Mismatch {
    /// A mismatch from a `(field, expected, got)` triple.
    fn at(
        replay: &'static str,
        step: usize,
        (field, expected, got): (String, String, String),
    ) -> Mismatch {
        Mismatch {
            replay,
            step,
            field,
            expected,
            got,
        }
    }
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} replay, step {}, field {}: expected {} got {}",
            self.replay, self.step, self.field, self.expected, self.got
        )
    }
}

fn check<T: PartialEq + fmt::Debug>(
    replay: &'static str,
    step: usize,
    field: &str,
    expected: &T,
    got: &T,
) -> std::result::Result<(), Mismatch> {
    if expected == got {
        Ok(())
    } else {
        Err(Mismatch {
            replay,
            step,
            field: field.to_string(),
            expected: format!("{expected:?}"),
            got: format!("{got:?}"),
        })
    }
}

fn first_cell_diff(expected: &Grid, got: &Grid) -> (String, String, String) {
    for x in 0..expected.width {
        for y in 0..expected.height {
            let (e, g) = (expected.get(x, y), got.get(x, y));
            if e != g {
                return (
                    format!("grid[{x}][{y}]"),
                    format!("{:?}", e.encode()),
                    format!("{:?}", g.encode()),
                );
            }
        }
    }
    ("grid".into(), "?".into(), "?".into())
}

fn first_image_diff(expected: &[u8; OBS_LEN], got: &[u8; OBS_LEN]) -> (String, String, String) {
    for k in 0..49 {
        let (e, g) = (&expected[3 * k..3 * k + 3], &got[3 * k..3 * k + 3]);
        if e != g {
            return (
                format!("obs.image[{}][{}]", k / 7, k % 7),
                format!("{e:?}"),
                format!("{g:?}"),
            );
        }
    }
    ("obs.image".into(), "?".into(), "?".into())
}

fn compare_state(
    replay: &'static str,
    step: usize,
    env: &Env,
    grid: &Grid,
    pos: Pos,
    dir: u8,
    image: &[u8; OBS_LEN],
    direction: u8,
) -> std::result::Result<(), Mismatch> {
    check(replay, step, "agent_pos", &pos, &env.state.agent_pos)?;
    check(replay, step, "agent_dir", &dir, &env.state.agent_dir)?;
    if grid != &env.state.grid {
        return Err(Mismatch::at(
            replay,
            step,
            first_cell_diff(grid, &env.state.grid),
        ));
    }
    let mut ours = [0u8; OBS_LEN];
    env.obs_image(&mut ours);
    if image != &ours {
        return Err(Mismatch::at(replay, step, first_image_diff(image, &ours)));
    }
    check(
        replay,
        step,
        "obs.direction",
        &direction,
        &env.state.agent_dir,
    )
}

/// The flags of one step. Reference traces record gymnasium's two flags, which we compare
/// directly. The fork returns one `done` flag, set on the step-limit step whatever else
/// happened; its traces record `truncated = step_count >= max_steps`, `terminated = done and
/// not truncated`, and on the last step `terminated_without_limit`, what our `terminated` means.
fn compare_flags(
    replay: &'static str,
    n: usize,
    s: &Step,
    out: &StepOutcome,
    last: bool,
) -> std::result::Result<(), Mismatch> {
    let Some(done) = s.done else {
        check(replay, n, "terminated", &s.terminated, &out.terminated)?;
        return check(replay, n, "truncated", &s.truncated, &out.truncated);
    };
    check(replay, n, "done", &done, &(out.terminated || out.truncated))?;
    check(replay, n, "truncated", &s.truncated, &out.truncated)?;
    check(
        replay,
        n,
        "terminated",
        &s.terminated,
        &(out.terminated && !out.truncated),
    )?;
    match s.terminated_without_limit {
        Some(t) if last => check(replay, n, "terminated_without_limit", &t, &out.terminated),
        _ => Ok(()),
    }
}

/// The doors in the outer wall in the fork's `doorPos` order: top, bottom, left, right (the
/// first found on each side; a side without one reads as (0, 0)).
fn wall_doors(g: &Grid) -> [Pos; 4] {
    let (w, h) = (g.width, g.height);
    let first = |cells: Vec<(usize, usize)>| {
        cells
            .into_iter()
            .find(|&(x, y)| g.get(x, y).kind == obj::DOOR)
            .map_or((0, 0), |(x, y)| (x as u8, y as u8))
    };
    [
        first((0..w).map(|x| (x, 0)).collect()),
        first((0..w).map(|x| (x, h - 1)).collect()),
        first((0..h).map(|y| (0, y)).collect()),
        first((0..h).map(|y| (w - 1, y)).collect()),
    ]
}

/// The paper variant's GoToDoor target: the red door (the fork redraws the colours until one
/// is red and always targets it), whatever the trace's `target_pos` says.
fn paper_target(g: &Grid) -> Option<Pos> {
    (0..g.width)
        .flat_map(|x| (0..g.height).map(move |y| (x, y)))
        .find(|&(x, y)| {
            let c = g.get(x, y);
            c.kind == obj::DOOR && c.color == color::RED
        })
        .map(|(x, y)| (x as u8, y as u8))
}

/// Every initial state the paper variant's `reset` can produce, per task, built on first use
/// (GoToDoor has 245,760).
fn paper_support(kind: EnvKind) -> &'static HashSet<EnvState> {
    static SETS: [OnceLock<HashSet<EnvState>>; 5] = [const { OnceLock::new() }; 5];
    let i = EnvKind::ALL
        .iter()
        .position(|&k| k == kind)
        .expect("ALL lists every kind");
    SETS[i].get_or_init(|| {
        let mut set = HashSet::new();
        initial_states::for_each_initial_state(EnvSpec::new(kind, Variant::Paper), |s| {
            set.insert(s.state);
        });
        set
    })
}

fn replay(ep: &Episode, mut env: Env, replay: &'static str) -> std::result::Result<(), Mismatch> {
    check(replay, 0, "mission", &ep.mission, &env.mission())?;
    check(replay, 0, "max_steps", &ep.max_steps, &env.spec.max_steps())?;
    let ini = &ep.initial;
    compare_state(
        replay,
        0,
        &env,
        &ini.grid,
        ini.agent_pos,
        ini.agent_dir,
        &ep.reset_image,
        ep.reset_direction,
    )?;
    if ep.kind == EnvKind::GoToDoor {
        check(replay, 0, "target_pos", &ini.target, &env.state.target)?;
    }
    if let Some(doors) = ep.door_pos {
        check(replay, 0, "door_pos", &doors, &wall_doors(&env.state.grid))?;
    }
    for (i, s) in ep.steps.iter().enumerate() {
        let n = i + 1;
        let out = env.step(s.action);
        check(
            replay,
            n,
            "reward",
            &s.reward.to_bits(),
            &out.reward.to_bits(),
        )
        .map_err(|mut m| {
            m.expected = format!("{:?}", s.reward);
            m.got = format!("{:?}", out.reward);
            m
        })?;
        compare_flags(replay, n, s, &out, n == ep.steps.len())?;
        check(
            replay,
            n,
            "carrying",
            &s.carrying.map(Cell::encode),
            &env.state.carrying.map(Cell::encode),
        )?;
        compare_state(
            replay,
            n,
            &env,
            &s.grid,
            s.agent_pos,
            s.agent_dir,
            &s.image,
            s.direction,
        )?;
    }
    Ok(())
}

/// The result of checking one trace line.
#[derive(Debug)]
pub enum LineResult {
    /// Every replay matched every field.
    Passed,
    /// A replay differed.
    Failed {
        /// The episode's seed.
        seed: u64,
        /// The first difference.
        mismatch: Mismatch,
    },
    /// The line could not be read as an episode, or is of another variant than asked for.
    Malformed(Error),
}

/// The one-line message for a trace of variant `got` checked as variant `want`.
fn variant_mismatch(want: Variant, got: Variant) -> String {
    let how = match got {
        Variant::Paper => "its `variant` field says paper (a trace of the authors' fork)",
        Variant::Reference => "it has no `variant` field, so it is a reference-package trace",
    };
    format!(
        "variant mismatch: checked as --variant {} but {how}; run conform with --variant {} \
         or without --variant",
        want.name(),
        got.name()
    )
}

/// Checks one trace line (an episode): a reference episode in both replay modes, a paper
/// episode from its initial state. With `want`, an episode of another variant is reported as a
/// variant mismatch instead of being replayed.
pub fn check_line(path: &Path, line_no: usize, text: &str, want: Option<Variant>) -> LineResult {
    let malformed = |field: String, message: String| {
        LineResult::Malformed(Error::Malformed {
            path: path.to_path_buf(),
            line: line_no,
            field,
            message,
        })
    };
    let v: Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) => return malformed("(line)".into(), format!("not valid JSON: {e}")),
    };
    let variant = match declared_variant(&v) {
        Ok(var) => var,
        Err(e) => return malformed(e.field, e.message),
    };
    if let Some(w) = want.filter(|&w| w != variant) {
        return malformed("variant".into(), variant_mismatch(w, variant));
    }
    let ep = match parse_episode(&v, variant) {
        Ok(ep) => ep,
        Err(e) => return malformed(e.field, e.message),
    };
    let spec = EnvSpec::new(ep.kind, variant);
    let result = match variant {
        Variant::Reference => {
            let mut seeded = Env::new(spec);
            seeded.reset(Some(ep.seed));
            let from_state = Env::from_state(spec, ep.initial.clone());
            replay(&ep, seeded, "seed").and_then(|()| replay(&ep, from_state, "state"))
        }
        Variant::Paper => {
            let mut ini = ep.initial.clone();
            if ep.kind == EnvKind::GoToDoor {
                ini.target = paper_target(&ini.grid);
                ini.target_color = color::RED;
            }
            if paper_support(ep.kind).contains(&ini) {
                replay(&ep, Env::from_state(spec, ini), "state")
            } else {
                Err(Mismatch {
                    replay: "state",
                    step: 0,
                    field: "initial".into(),
                    expected: "a state the paper variant's reset can produce".into(),
                    got: format!(
                        "none of its {} initial states",
                        paper_support(ep.kind).len()
                    ),
                })
            }
        }
    };
    match result {
        Ok(()) => LineResult::Passed,
        Err(mismatch) => LineResult::Failed {
            seed: ep.seed,
            mismatch,
        },
    }
}

/// Totals over all checked files.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Summary {
    /// Episodes that matched.
    pub passed: usize,
    /// Episodes that differed or could not be read (a file of the wrong variant counts once).
    pub failed: usize,
}

impl fmt::Display for Summary {
    /// The closing line of `rewardbias conform`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} passed, {} failed", self.passed, self.failed)
    }
}

/// Checks every file in order, as [`check_file`] does; a file that cannot be read is reported
/// and counts as one failure, and the others are still checked.
pub fn check_files(
    files: &[std::path::PathBuf],
    want: Option<Variant>,
    report: &mut dyn FnMut(String),
) -> Summary {
    let mut total = Summary::default();
    for f in files {
        match check_file(f, want, report) {
            Ok(s) => {
                total.passed += s.passed;
                total.failed += s.failed;
            }
            Err(e) => {
                report(e.to_string());
                total.failed += 1;
            }
        }
    }
    total
}

/// `rewardbias conform`: [`check_files`], printing each failure and then the totals; an error
/// without a message (the totals said it) when any episode failed.
pub fn run(files: &[std::path::PathBuf], want: Option<Variant>) -> Result<()> {
    let stdout = std::io::stdout();
    let total = check_files(files, want, &mut |line| {
        let _ = writeln!(stdout.lock(), "{line}");
    });
    println!("{total}");
    if total.failed > 0 {
        return Err(Error::Other(String::new()));
    }
    Ok(())
}

/// Checks every line of a trace file, reporting each failure through `report`. Each episode is
/// checked as the variant its `variant` field declares; with `want`, a file whose first episode
/// declares another variant is reported in one line and counts as one failure.
///
/// # Errors
/// A file that cannot be read, or that holds no episode (empty, or only blank lines).
pub fn check_file(
    path: &Path,
    want: Option<Variant>,
    report: &mut dyn FnMut(String),
) -> Result<Summary> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| (i + 1, l))
        .collect();
    // A run that replayed nothing must not read as a pass.
    if lines.is_empty() {
        return Err(Error::Usage(format!(
            "{}: no episode to check (the file is empty or has only blank lines): a trace has one JSON episode a line (docs/conformance.md)",
            path.display()
        )));
    }
    if let (Some(w), Some(&(n, first))) = (want, lines.first()) {
        if let Ok(v) = serde_json::from_str::<Value>(first) {
            if let Ok(got) = declared_variant(&v) {
                if got != w {
                    report(format!(
                        "{}:{}: {}",
                        path.display(),
                        n,
                        variant_mismatch(w, got)
                    ));
                    return Ok(Summary {
                        passed: 0,
                        failed: 1,
                    });
                }
            }
        }
    }
    use rayon::prelude::*;
    let results: Vec<(usize, LineResult)> = lines
        .par_iter()
        .map(|&(n, l)| (n, check_line(path, n, l, want)))
        .collect();
    let mut sum = Summary::default();
    for (n, r) in results {
        match r {
            LineResult::Passed => sum.passed += 1,
            LineResult::Failed { seed, mismatch } => {
                sum.failed += 1;
                report(format!(
                    "{}:{}: seed {}: {}",
                    path.display(),
                    n,
                    seed,
                    mismatch
                ));
            }
            LineResult::Malformed(e) => {
                sum.failed += 1;
                report(format!("{e}"));
            }
        }
    }
    Ok(sum)
}
