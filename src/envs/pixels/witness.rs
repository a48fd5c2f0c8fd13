//! Pictures of the bias: each witness of a `verify --format json` report drawn as SVG. The
//! witness's start is replayed with its actions (the task's own `step`), and the cells it
//! visits are drawn over the initial layout: the way in (orange), the repeating cycle of a
//! loop (thick red, closed), and the expert's trajectory from the same start (dashed green);
//! the caption gives the row, the end and both returns, and the action words.
//!
//! Cost: O(actions) steps per witness plus the SVG.

pub mod command;

use serde_json::Value;

use super::svg::{self, Path};
use crate::envs::grid::{color, obj, Cell, Grid};
use crate::envs::{Action, EnvKind, EnvSpec, EnvState, Pos, Variant};

/// One picture: a file name (`<env>-<reward>.svg`) and the SVG.
pub struct Picture {
    /// The file name.
    pub name: String,
    /// The document.
    pub svg: String,
}

fn field<'a>(v: &'a Value, k: &str, at: &str) -> Result<&'a Value, String> {
    v.get(k).ok_or_else(|| format!("{at}: missing field `{k}`"))
}

/// The state a witness starts in, from its `initial_state` record (`at` names it in errors).
///
/// # Errors
/// A record that is not a grid, pose and mission, naming the field.
pub fn start_state(kind: EnvKind, rec: &Value, at: &str) -> Result<EnvState, String> {
    let cols: Vec<Vec<[u8; 3]>> = serde_json::from_value(field(rec, "grid", at)?.clone())
        .map_err(|e| format!("{at}.grid: {e}"))?;
    let w = cols.len();
    let h = cols.first().map_or(0, Vec::len);
    if w == 0 || h == 0 || cols.iter().any(|c| c.len() != h) {
        return Err(format!("{at}.grid: not a rectangular grid[x][y]"));
    }
    let mut g = Grid::new(w, h);
    for (x, col) in cols.iter().enumerate() {
        for (y, &t) in col.iter().enumerate() {
            let c =
                Cell::decode(t).ok_or_else(|| format!("{at}.grid[{x}][{y}]: {t:?} is no cell"))?;
            g.set(x, y, c);
        }
    }
    let pos: (u8, u8) = serde_json::from_value(field(rec, "agent_pos", at)?.clone())
        .map_err(|e| format!("{at}.agent_pos: {e}"))?;
    let dir: u8 = serde_json::from_value(field(rec, "agent_dir", at)?.clone())
        .map_err(|e| format!("{at}.agent_dir: {e}"))?;
    if pos.0 as usize >= w || pos.1 as usize >= h || dir > 3 {
        return Err(format!(
            "{at}: agent pose {pos:?} dir {dir} is outside the grid"
        ));
    }
    let mut s = EnvState::blank(g);
    s.agent_pos = pos;
    s.agent_dir = dir;
    let door = |c: u8| -> Option<Pos> {
        (0..w * h).map(|k| (k % w, k / w)).find_map(|(x, y)| {
            let cell = s.grid.get(x, y);
            (cell.kind == obj::DOOR && cell.color == c).then_some((x as u8, y as u8))
        })
    };
    match kind {
        EnvKind::GoToDoor => {
            let mission = field(rec, "mission", at)?.as_str().unwrap_or("");
            let c = (0..color::NAMES.len() as u8)
                .find(|&c| mission == format!("go to the {} door", color::NAMES[c as usize]))
                .ok_or_else(|| format!("{at}.mission: {mission:?} names no door colour"))?;
            s.target = door(c);
            s.target_color = c;
        }
        EnvKind::RedBlueDoors => {
            s.red_door = door(color::RED);
            s.blue_door = door(color::BLUE);
        }
        _ => {}
    }
    Ok(s)
}

/// The cells visited by `actions` from `s` (the start included), one per action.
fn replay(spec: EnvSpec, s: &EnvState, actions: &[String], at: &str) -> Result<Vec<Pos>, String> {
    let mut st = s.clone();
    let mut cells = vec![st.agent_pos];
    for (i, a) in actions.iter().enumerate() {
        let act = Action::ALL
            .into_iter()
            .find(|x| x.name() == a)
            .ok_or_else(|| format!("{at}.actions[{i}]: unknown action {a:?}"))?;
        st.step(spec, act);
        cells.push(st.agent_pos);
    }
    Ok(cells)
}

fn strings(v: Option<&Value>) -> Vec<String> {
    v.and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

/// Breaks `text` into lines of at most `n` characters at spaces.
fn wrap(text: &str, n: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last_mut().expect("one line");
        if !last.is_empty() && last.len() + 1 + word.len() > n {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

/// Every witness of a `verify --format json` report, drawn at `tile` pixels a cell.
///
/// # Errors
/// A report that is not `verify`'s JSON, naming the field.
pub fn pictures(report: &str, tile: usize) -> Result<Vec<Picture>, String> {
    let v: Value = serde_json::from_str(report).map_err(|e| format!("not JSON: {e}"))?;
    let variant: Variant = field(&v, "variant", "report")?
        .as_str()
        .unwrap_or("")
        .parse()?;
    let rows = field(&v, "rows", "report")?
        .as_array()
        .ok_or("report.rows: not a list")?;
    let mut out: Vec<Picture> = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let at = format!("rows[{i}]");
        let Some(w) = row.get("witness").filter(|w| !w.is_null()) else {
            continue;
        };
        let env = field(row, "env", &at)?.as_str().unwrap_or("");
        let kind: EnvKind = env.parse().map_err(|e| format!("{at}.env: {e}"))?;
        let spec = EnvSpec::new(kind, variant);
        let reward = row.get("reward").and_then(Value::as_str).unwrap_or("row");
        let at = format!("{at}.witness");
        let s = start_state(
            kind,
            field(w, "initial_state", &at)?,
            &format!("{at}.initial_state"),
        )?;
        let actions = strings(w.get("actions"));
        let expert = strings(w.get("expert_actions"));
        let cells = replay(spec, &s, &actions, &at)?;
        let expert_cells = replay(spec, &s, &expert, &format!("{at}.expert"))?;
        let cycle = w
            .get("cycle_start")
            .and_then(Value::as_u64)
            .map(|c| c as usize);
        let mut paths = vec![Path {
            cells: expert_cells,
            color: "#33cc33".into(),
            width: 0.12,
            dashed: true,
        }];
        match cycle {
            Some(c) if c < cells.len() => {
                paths.push(Path {
                    cells: cells[..=c].to_vec(),
                    color: "#ff9900".into(),
                    width: 0.14,
                    dashed: false,
                });
                let mut lp = cells[c..].to_vec();
                lp.push(cells[c]);
                paths.push(Path {
                    cells: lp,
                    color: "#ff2222".into(),
                    width: 0.22,
                    dashed: false,
                });
            }
            _ => paths.push(Path {
                cells: cells.clone(),
                color: "#ff9900".into(),
                width: 0.14,
                dashed: false,
            }),
        }
        let end = w.get("end").and_then(Value::as_str).unwrap_or("?");
        let num = |k: &str| {
            w.get(k)
                .and_then(Value::as_f64)
                .map_or("?".into(), |x| format!("{x:.4}"))
        };
        let mut words: Vec<&str> = actions.iter().map(String::as_str).collect();
        if let Some(c) = cycle.filter(|&c| c <= words.len()) {
            words.insert(c, "[cycle:");
            words.push("]");
        }
        // The caption's monospace font is 0.3 of a tile (svg::layout): about 0.6 of that a
        // character.
        let font = (tile as f64 * 0.3).max(9.0);
        let width_chars = (((s.grid.width * tile) as f64 / (0.6 * font)) as usize).max(20);
        let mut caption = vec![
            format!("{} {} ({})", kind.short_name(), reward, variant.name()),
            format!(
                "end {end}; return {} vs expert {}",
                num("witness_return"),
                num("expert_return")
            ),
        ];
        caption.extend(wrap(&format!("agent: {}", words.join(" ")), width_chars));
        caption.extend(wrap(&format!("expert: {}", expert.join(" ")), width_chars));
        let mut name = format!("{}-{}.svg", kind.short_name(), reward);
        if out.iter().any(|p| p.name == name) {
            name = format!("{}-{}-{i}.svg", kind.short_name(), reward);
        }
        out.push(Picture {
            name,
            svg: svg::layout(&s, tile, &paths, &caption),
        });
    }
    Ok(out)
}
