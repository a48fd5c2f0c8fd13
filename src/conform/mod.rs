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
use std::path::Path;
use std::sync::OnceLock;

use serde_json::Value;

use crate::envs::grid::{color, obj, Cell, Grid};
use crate::envs::obs::OBS_LEN;
use crate::envs::{
    initial_states, Action, Env, EnvKind, EnvSpec, EnvState, Pos, StepOutcome, Variant,
};
use crate::error::{Error, Result};

/// A malformed field: where it is and what is wrong.
#[derive(Debug)]
struct FieldError {
    field: String,
    message: String,
}

type Parsed<T> = std::result::Result<T, FieldError>;

fn bad<T>(field: &str, message: impl Into<String>) -> Parsed<T> {
    Err(FieldError {
        field: field.to_string(),
        message: message.into(),
    })
}

fn get<'a>(v: &'a Value, key: &str, path: &str) -> Parsed<&'a Value> {
    match v.get(key) {
        Some(x) => Ok(x),
        None => bad(&join(path, key), "missing"),
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn as_u64(v: &Value, path: &str) -> Parsed<u64> {
    v.as_u64().map_or_else(
        || bad(path, format!("expected a non-negative integer, got {v}")),
        Ok,
    )
}

fn as_small(v: &Value, path: &str, max: u64) -> Parsed<u8> {
    let x = as_u64(v, path)?;
    if x > max {
        return bad(path, format!("{x} is out of range 0..={max}"));
    }
    Ok(x as u8)
}

fn as_bool(v: &Value, path: &str) -> Parsed<bool> {
    v.as_bool()
        .map_or_else(|| bad(path, format!("expected true or false, got {v}")), Ok)
}

fn as_str<'a>(v: &'a Value, path: &str) -> Parsed<&'a str> {
    v.as_str()
        .map_or_else(|| bad(path, format!("expected a string, got {v}")), Ok)
}

fn as_array<'a>(v: &'a Value, path: &str, len: Option<usize>) -> Parsed<&'a Vec<Value>> {
    let a = match v.as_array() {
        Some(a) => a,
        None => return bad(path, format!("expected an array, got {}", short(v))),
    };
    if let Some(n) = len {
        if a.len() != n {
            return bad(path, format!("expected {n} entries, got {}", a.len()));
        }
    }
    Ok(a)
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 40 {
        format!("{}...", &s[..40])
    } else {
        s
    }
}

fn as_pos(v: &Value, path: &str) -> Parsed<Pos> {
    let a = as_array(v, path, Some(2))?;
    Ok((
        as_small(&a[0], &format!("{path}[0]"), 255)?,
        as_small(&a[1], &format!("{path}[1]"), 255)?,
    ))
}

fn as_cell(v: &Value, path: &str) -> Parsed<Cell> {
    let a = as_array(v, path, Some(3))?;
    let mut t = [0u8; 3];
    for (i, x) in a.iter().enumerate() {
        t[i] = as_small(x, &format!("{path}[{i}]"), 255)?;
    }
    match Cell::decode(t) {
        Some(c) => Ok(c),
        None => bad(
            path,
            format!("{t:?} is not a valid (type, color, state) triple"),
        ),
    }
}

/// `G[x][y]` of shape `w x h x 3`.
fn as_grid(v: &Value, path: &str, w: usize, h: usize) -> Parsed<Grid> {
    let cols = as_array(v, path, Some(w))?;
    let mut g = Grid::new(w, h);
    for (x, col) in cols.iter().enumerate() {
        let p = format!("{path}[{x}]");
        let rows = as_array(col, &p, Some(h))?;
        for (y, cell) in rows.iter().enumerate() {
            g.set(x, y, as_cell(cell, &format!("{p}[{y}]"))?);
        }
    }
    Ok(g)
}

fn as_image(v: &Value, path: &str) -> Parsed<[u8; OBS_LEN]> {
    let g = as_grid(v, path, 7, 7)?;
    let mut img = [0u8; OBS_LEN];
    // Grid stores [y * w + x]; the image wants (vx * 7 + vy) * 3.
    for vx in 0..7 {
        for vy in 0..7 {
            img[(vx * 7 + vy) * 3..(vx * 7 + vy) * 3 + 3].copy_from_slice(&g.get(vx, vy).encode());
        }
    }
    Ok(img)
}

/// One recorded step: the action and the state and outputs after it.
#[derive(Debug)]
struct Step {
    action: Action,
    reward: f64,
    terminated: bool,
    truncated: bool,
    /// Paper traces: the fork's single flag.
    done: Option<bool>,
    /// Paper traces, last step: whether the action ends the episode without the step limit.
    terminated_without_limit: Option<bool>,
    image: [u8; OBS_LEN],
    direction: u8,
    agent_pos: Pos,
    agent_dir: u8,
    carrying: Option<Cell>,
    grid: Grid,
}

/// One recorded episode.
#[derive(Debug)]
struct Episode {
    kind: EnvKind,
    seed: u64,
    mission: String,
    max_steps: u32,
    initial: EnvState,
    reset_image: [u8; OBS_LEN],
    reset_direction: u8,
    /// GoToDoor paper traces: the fork's `doorPos` (top, bottom, left, right).
    door_pos: Option<[Pos; 4]>,
    steps: Vec<Step>,
}

/// The variant an episode declares: its `variant` field, or reference when it has none (the
/// reference traces carry no such field).
fn declared_variant(v: &Value) -> Parsed<Variant> {
    match v.get("variant") {
        None => Ok(Variant::Reference),
        Some(x) => match as_str(x, "variant")?.parse() {
            Ok(var) => Ok(var),
            Err(e) => bad("variant", e),
        },
    }
}

fn parse_episode(v: &Value, variant: Variant) -> Parsed<Episode> {
    let id = as_str(get(v, "env", "")?, "env")?;
    let kind: EnvKind = match id.parse() {
        Ok(k) => k,
        Err(e) => return bad("env", e),
    };
    let seed = as_u64(get(v, "seed", "")?, "seed")?;
    let w = as_u64(get(v, "width", "")?, "width")? as usize;
    let h = as_u64(get(v, "height", "")?, "height")? as usize;
    if (w, h) != kind.grid_size(variant) {
        let (ew, eh) = kind.grid_size(variant);
        return bad(
            "width",
            format!(
                "{w}x{h} is not the size of {id} in the {} variant ({ew}x{eh})",
                variant.name()
            ),
        );
    }
    let max_steps = as_u64(get(v, "max_steps", "")?, "max_steps")? as u32;
    let mission = as_str(get(v, "mission", "")?, "mission")?.to_string();
    let ini = get(v, "initial", "")?;
    let grid = as_grid(get(ini, "grid", "initial")?, "initial.grid", w, h)?;
    let mut st = EnvState::blank(grid);
    st.agent_pos = as_pos(get(ini, "agent_pos", "initial")?, "initial.agent_pos")?;
    st.agent_dir = as_small(get(ini, "agent_dir", "initial")?, "initial.agent_dir", 3)?;
    let mut door_pos = None;
    if kind == EnvKind::GoToDoor && variant == Variant::Paper {
        let a = as_array(get(v, "door_pos", "")?, "door_pos", Some(4))?;
        let mut d = [(0, 0); 4];
        for (i, p) in a.iter().enumerate() {
            d[i] = as_pos(p, &format!("door_pos[{i}]"))?;
        }
        door_pos = Some(d);
    }
    if kind == EnvKind::GoToDoor {
        st.target = Some(as_pos(get(v, "target_pos", "")?, "target_pos")?);
        let name = as_str(get(v, "target_color", "")?, "target_color")?;
        st.target_color = match color::NAMES.iter().position(|&n| n == name) {
            Some(i) => i as u8,
            None => return bad("target_color", format!("unknown colour '{name}'")),
        };
    }
    if kind == EnvKind::RedBlueDoors {
        let find = |c: u8| {
            (0..w)
                .flat_map(|x| (0..h).map(move |y| (x, y)))
                .find_map(|(x, y)| {
                    let cell = st.grid.get(x, y);
                    (cell.kind == obj::DOOR && cell.color == c).then_some((x as u8, y as u8))
                })
        };
        st.red_door = find(color::RED);
        st.blue_door = find(color::BLUE);
        if st.red_door.is_none() || st.blue_door.is_none() {
            return bad(
                "initial.grid",
                "a RedBlueDoors grid needs a red and a blue door",
            );
        }
    }
    let ro = get(v, "reset_obs", "")?;
    let reset_image = as_image(get(ro, "image", "reset_obs")?, "reset_obs.image")?;
    let reset_direction = as_small(get(ro, "direction", "reset_obs")?, "reset_obs.direction", 3)?;
    let mut steps = Vec::new();
    let recorded = as_array(get(v, "steps", "")?, "steps", None)?;
    let n_steps = recorded.len();
    for (i, s) in recorded.iter().enumerate() {
        let p = format!("steps[{i}]");
        let a = as_small(get(s, "action", &p)?, &join(&p, "action"), 6)?;
        let reward = match get(s, "reward", &p)?.as_f64() {
            Some(r) => r,
            None => return bad(&join(&p, "reward"), "expected a number"),
        };
        let o = get(s, "obs", &p)?;
        let op = join(&p, "obs");
        let carrying = match get(s, "carrying", &p)? {
            Value::Null => None,
            c => Some(as_cell(c, &join(&p, "carrying"))?),
        };
        let flag = |key: &str| as_bool(get(s, key, &p)?, &join(&p, key));
        let last = i + 1 == n_steps;
        let paper = variant == Variant::Paper;
        steps.push(Step {
            action: Action::from_index(a).expect("checked range"),
            reward,
            terminated: flag("terminated")?,
            truncated: flag("truncated")?,
            done: if paper { Some(flag("done")?) } else { None },
            terminated_without_limit: if paper && last {
                Some(flag("terminated_without_limit")?)
            } else {
                None
            },
            image: as_image(get(o, "image", &op)?, &join(&op, "image"))?,
            direction: as_small(get(o, "direction", &op)?, &join(&op, "direction"), 3)?,
            agent_pos: as_pos(get(s, "agent_pos", &p)?, &join(&p, "agent_pos"))?,
            agent_dir: as_small(get(s, "agent_dir", &p)?, &join(&p, "agent_dir"), 3)?,
            carrying,
            grid: as_grid(get(s, "grid", &p)?, &join(&p, "grid"), w, h)?,
        });
    }
    Ok(Episode {
        kind,
        seed,
        mission,
        max_steps,
        initial: st,
        reset_image,
        reset_direction,
        door_pos,
        steps,
    })
}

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

/// Checks every line of a trace file, reporting each failure through `report`. Each episode is
/// checked as the variant its `variant` field declares; with `want`, a file whose first episode
/// declares another variant is reported in one line and counts as one failure.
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
