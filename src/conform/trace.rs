//! Reading a trace line: every recorded field checked for presence, type and range, into an
//! [`Episode`] to replay; a malformed field is named by its path (e.g. `steps[3].grid`).

use serde_json::Value;

use crate::envs::grid::{color, obj, Cell, Grid};
use crate::envs::obs::OBS_LEN;
use crate::envs::{Action, EnvKind, EnvState, Pos, Variant};

/// A malformed field: where it is and what is wrong.
#[derive(Debug)]
pub(super) struct FieldError {
    pub(super) field: String,
    pub(super) message: String,
}

pub(super) type Parsed<T> = std::result::Result<T, FieldError>;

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
pub(super) struct Step {
    pub(super) action: Action,
    pub(super) reward: f64,
    pub(super) terminated: bool,
    pub(super) truncated: bool,
    /// Paper traces: the fork's single flag.
    pub(super) done: Option<bool>,
    /// Paper traces, last step: whether the action ends the episode without the step limit.
    pub(super) terminated_without_limit: Option<bool>,
    pub(super) image: [u8; OBS_LEN],
    pub(super) direction: u8,
    pub(super) agent_pos: Pos,
    pub(super) agent_dir: u8,
    pub(super) carrying: Option<Cell>,
    pub(super) grid: Grid,
}

/// One recorded episode.
#[derive(Debug)]
pub(super) struct Episode {
    pub(super) kind: EnvKind,
    pub(super) seed: u64,
    pub(super) mission: String,
    pub(super) max_steps: u32,
    pub(super) initial: EnvState,
    pub(super) reset_image: [u8; OBS_LEN],
    pub(super) reset_direction: u8,
    /// GoToDoor paper traces: the fork's `doorPos` (top, bottom, left, right).
    pub(super) door_pos: Option<[Pos; 4]>,
    pub(super) steps: Vec<Step>,
}

/// The variant an episode declares: its `variant` field, or reference when it has none (the
/// reference traces carry no such field).
pub(super) fn declared_variant(v: &Value) -> Parsed<Variant> {
    match v.get("variant") {
        None => Ok(Variant::Reference),
        Some(x) => match as_str(x, "variant")?.parse() {
            Ok(var) => Ok(var),
            Err(e) => bad("variant", e),
        },
    }
}

/// Reads one episode line, in the order of its sections: the header (task, seed, size,
/// limit, mission), the initial state with the task's fixed facts, the reset observation,
/// then the recorded steps.
pub(super) fn parse_episode(v: &Value, variant: Variant) -> Parsed<Episode> {
    let (kind, seed, (w, h)) = parse_header(v, variant)?;
    let max_steps = as_u64(get(v, "max_steps", "")?, "max_steps")? as u32;
    let mission = as_str(get(v, "mission", "")?, "mission")?.to_string();
    let (initial, door_pos) = parse_initial(v, kind, variant, (w, h))?;
    let ro = get(v, "reset_obs", "")?;
    let reset_image = as_image(get(ro, "image", "reset_obs")?, "reset_obs.image")?;
    let reset_direction = as_small(get(ro, "direction", "reset_obs")?, "reset_obs.direction", 3)?;
    let recorded = as_array(get(v, "steps", "")?, "steps", None)?;
    let n_steps = recorded.len();
    let steps = recorded
        .iter()
        .enumerate()
        .map(|(i, s)| parse_step(s, i, i + 1 == n_steps, variant, (w, h)))
        .collect::<Parsed<Vec<Step>>>()?;
    Ok(Episode {
        kind,
        seed,
        mission,
        max_steps,
        initial,
        reset_image,
        reset_direction,
        door_pos,
        steps,
    })
}

/// The task, the seed and the grid size, checked to be the task's under `variant`.
fn parse_header(v: &Value, variant: Variant) -> Parsed<(EnvKind, u64, (usize, usize))> {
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
    Ok((kind, seed, (w, h)))
}

/// The initial state (`initial`) with the task's fixed facts: GoToDoor's target (and, in
/// paper traces, the fork's `door_pos`), RedBlueDoors' two doors found in the grid.
fn parse_initial(
    v: &Value,
    kind: EnvKind,
    variant: Variant,
    (w, h): (usize, usize),
) -> Parsed<(EnvState, Option<[Pos; 4]>)> {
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
    Ok((st, door_pos))
}

/// Recorded step `i` (`last`: the episode's last, where paper traces say whether the action
/// ended the episode without the step limit).
fn parse_step(
    s: &Value,
    i: usize,
    last: bool,
    variant: Variant,
    (w, h): (usize, usize),
) -> Parsed<Step> {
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
    let paper = variant == Variant::Paper;
    Ok(Step {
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
    })
}
