//! Replays conformance traces recorded from the reference Python package
//! (`shared/conformance/FORMAT.md`) and compares every recorded field bit-exactly.
//!
//! Each episode is replayed twice: from `reset(seed)` (which also checks our layout RNG
//! against the recorded `initial` state and `reset_obs`), and from the recorded `initial`
//! state alone. Rewards are compared as IEEE-754 bit patterns.

use std::fmt;
use std::path::Path;

use serde_json::Value;

use crate::envs::grid::{color, obj, Cell, Grid};
use crate::envs::obs::OBS_LEN;
use crate::envs::{Action, Env, EnvKind, EnvSpec, EnvState, Pos, Variant};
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
    steps: Vec<Step>,
}

fn parse_episode(v: &Value) -> Parsed<Episode> {
    let id = as_str(get(v, "env", "")?, "env")?;
    let kind: EnvKind = match id.parse() {
        Ok(k) => k,
        Err(e) => return bad("env", e),
    };
    let seed = as_u64(get(v, "seed", "")?, "seed")?;
    let w = as_u64(get(v, "width", "")?, "width")? as usize;
    let h = as_u64(get(v, "height", "")?, "height")? as usize;
    if (w, h) != kind.grid_size(Variant::Reference) {
        return bad("width", format!("{w}x{h} is not the size of {id}"));
    }
    let max_steps = as_u64(get(v, "max_steps", "")?, "max_steps")? as u32;
    let mission = as_str(get(v, "mission", "")?, "mission")?.to_string();
    let ini = get(v, "initial", "")?;
    let grid = as_grid(get(ini, "grid", "initial")?, "initial.grid", w, h)?;
    let mut st = EnvState::blank(grid);
    st.agent_pos = as_pos(get(ini, "agent_pos", "initial")?, "initial.agent_pos")?;
    st.agent_dir = as_small(get(ini, "agent_dir", "initial")?, "initial.agent_dir", 3)?;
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
    for (i, s) in as_array(get(v, "steps", "")?, "steps", None)?
        .iter()
        .enumerate()
    {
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
        steps.push(Step {
            action: Action::from_index(a).expect("checked range"),
            reward,
            terminated: as_bool(get(s, "terminated", &p)?, &join(&p, "terminated"))?,
            truncated: as_bool(get(s, "truncated", &p)?, &join(&p, "truncated"))?,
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
        check(replay, n, "terminated", &s.terminated, &out.terminated)?;
        check(replay, n, "truncated", &s.truncated, &out.truncated)?;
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
    /// Both replays matched every field.
    Passed,
    /// A replay differed.
    Failed {
        /// The episode's seed.
        seed: u64,
        /// The first difference.
        mismatch: Mismatch,
    },
    /// The line could not be read as an episode.
    Malformed(Error),
}

/// Checks one trace line (an episode) in both replay modes.
pub fn check_line(path: &Path, line_no: usize, text: &str) -> LineResult {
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
    let ep = match parse_episode(&v) {
        Ok(ep) => ep,
        Err(e) => return malformed(e.field, e.message),
    };
    let spec = EnvSpec::new(ep.kind, Variant::Reference);
    let mut seeded = Env::new(spec);
    seeded.reset(Some(ep.seed));
    let from_state = Env::from_state(spec, ep.initial.clone());
    match replay(&ep, seeded, "seed").and_then(|()| replay(&ep, from_state, "state")) {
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
    /// Episodes that differed or could not be read.
    pub failed: usize,
}

/// Checks every line of a trace file, reporting each failure through `report`.
pub fn check_file(path: &Path, report: &mut dyn FnMut(String)) -> Result<Summary> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| (i + 1, l))
        .collect();
    use rayon::prelude::*;
    let results: Vec<(usize, LineResult)> = lines
        .par_iter()
        .map(|&(n, l)| (n, check_line(path, n, l)))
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
