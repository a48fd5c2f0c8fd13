//! The exact support of `reset`: every initial state a task can start in, with its exact
//! probability, computed from the generator's draws rather than by sampling seeds.
//!
//! The enumerator runs the task's own `_gen_grid` ([`super::layout::generate`]) with a
//! [`Draw`] that, instead of drawing, walks every branch of the decision tree (an odometer
//! over the choices, depth first). A rejection loop is one uniform decision over the accepted
//! cells, which is exactly its distribution, so the tree is finite. Every leaf's probability is
//! the product of `1 / arity` along its path; distinct paths give distinct states (checked in
//! the tests), so no merging is needed.
//!
//! # Complexity
//! O(L · g) time for L initial states and a generator of g steps; O(depth) extra space, as the
//! states are streamed to a callback.

use num_bigint::BigInt;
use num_rational::BigRational;

use super::grid::{color, Grid};
use super::layout::{generate, Draw};
use super::{EnvSpec, EnvState, Pos};

/// One initial state and its exact probability `1 / denominator`.
#[derive(Clone, Debug)]
pub struct InitialState {
    /// The state right after `reset`.
    pub state: EnvState,
    /// The probability is exactly `1 / denominator`.
    pub denominator: u64,
}

impl InitialState {
    /// The probability as an exact rational.
    pub fn probability(&self) -> BigRational {
        BigRational::new(BigInt::from(1), BigInt::from(self.denominator))
    }
}

struct Odometer {
    /// (chosen index, arity) per decision of the current path.
    choices: Vec<(u32, u32)>,
    depth: usize,
    denominator: u64,
    /// [`Draw::place`]'s candidate cells, kept between calls (one allocation a call was a
    /// tenth of GoToDoor's enumeration).
    ok: Vec<Pos>,
}

impl Odometer {
    fn choose(&mut self, arity: usize) -> usize {
        assert!(arity > 0, "a generator decision with no options");
        if arity == 1 {
            return 0;
        }
        if self.depth == self.choices.len() {
            self.choices.push((0, arity as u32));
        }
        let (c, a) = self.choices[self.depth];
        debug_assert_eq!(
            a as usize, arity,
            "the decision tree must not change shape under a fixed prefix"
        );
        self.depth += 1;
        self.denominator *= arity as u64;
        c as usize
    }

    /// Moves to the next leaf; false when every leaf has been visited.
    fn advance(&mut self) -> bool {
        self.choices.truncate(self.depth);
        while let Some(last) = self.choices.last_mut() {
            last.0 += 1;
            if last.0 < last.1 {
                return true;
            }
            self.choices.pop();
        }
        false
    }
}

impl Draw for Odometer {
    fn int(&mut self, low: i64, high: i64) -> i64 {
        low + self.choose((high - low) as usize) as i64
    }
    fn place(&mut self, grid: &Grid, agent: Option<Pos>, top: Pos, size: (usize, usize)) -> Pos {
        let xe = (top.0 as usize + size.0).min(grid.width);
        let ye = (top.1 as usize + size.1).min(grid.height);
        let mut ok = std::mem::take(&mut self.ok);
        ok.clear();
        for x in top.0 as usize..xe {
            for y in top.1 as usize..ye {
                let p = (x as u8, y as u8);
                if grid.get(x, y).is_empty() && agent != Some(p) {
                    ok.push(p);
                }
            }
        }
        let p = ok[self.choose(ok.len())];
        self.ok = ok;
        p
    }
    fn door_colors(&mut self, need_red: bool) -> [u8; 4] {
        let perms = &color_perms()[need_red as usize];
        perms[self.choose(perms.len())]
    }
}

/// The ordered 4-permutations of the 6 colours (index 0), and those containing red (index 1),
/// computed once: GoToDoor's enumeration asks for them at every one of its 2 million leaves.
fn color_perms() -> &'static [Vec<[u8; 4]>; 2] {
    static PERMS: std::sync::OnceLock<[Vec<[u8; 4]>; 2]> = std::sync::OnceLock::new();
    PERMS.get_or_init(|| {
        let c = color::ALPHABETICAL;
        let mut all = Vec::with_capacity(360);
        for a in c {
            for b in c {
                for d in c {
                    for e in c {
                        let p = [a, b, d, e];
                        if (0..4).all(|i| (i + 1..4).all(|j| p[i] != p[j])) {
                            all.push(p);
                        }
                    }
                }
            }
        }
        let red = all
            .iter()
            .copied()
            .filter(|p| p.contains(&color::RED))
            .collect();
        [all, red]
    })
}

/// Calls `f` once for every initial state of `spec`, in a fixed order.
pub fn for_each_initial_state(spec: EnvSpec, mut f: impl FnMut(InitialState)) {
    let mut od = Odometer {
        choices: Vec::new(),
        depth: 0,
        denominator: 1,
        ok: Vec::new(),
    };
    loop {
        od.depth = 0;
        od.denominator = 1;
        let state = generate(spec.kind, spec.variant, &mut od);
        f(InitialState {
            state,
            denominator: od.denominator,
        });
        if !od.advance() {
            break;
        }
    }
}

/// All initial states of `spec` (for the small tasks; GoToDoor-reference has 2,079,360, so
/// prefer [`for_each_initial_state`] there).
pub fn initial_states(spec: EnvSpec) -> Vec<InitialState> {
    let mut v = Vec::new();
    for_each_initial_state(spec, |s| v.push(s));
    v
}

/// The number of initial states.
pub fn count(spec: EnvSpec) -> usize {
    let mut n = 0;
    for_each_initial_state(spec, |_| n += 1);
    n
}

/// A state as `states` lists it and as witnesses show it: the grid (`[type, colour, state]`
/// per cell, column-major as `encode_xy`), the agent's pose and the mission.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StateRecord {
    /// `grid[x][y]` = the cell's `[type, colour, state]`.
    pub grid: Vec<Vec<[u8; 3]>>,
    /// `[x, y]`.
    pub agent_pos: Pos,
    /// 0 = east, 1 = south, 2 = west, 3 = north.
    pub agent_dir: u8,
    /// The mission text.
    pub mission: String,
}

impl StateRecord {
    /// The record of `s`, a state of a task of `kind`.
    pub fn of(kind: super::EnvKind, s: &EnvState) -> StateRecord {
        StateRecord {
            grid: s.grid.encode_xy(),
            agent_pos: s.agent_pos,
            agent_dir: s.agent_dir,
            mission: s.mission(kind),
        }
    }
}

/// How [`write_initial_states`] lists the states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ListFormat {
    /// One JSON object a line: the [`StateRecord`] fields, then `p` (`"1/N"`).
    Jsonl,
    /// `grid,agent_x,agent_y,agent_dir,mission,p` with a header; the grid is a JSON string.
    Csv,
}

/// Every initial state of `spec` listed as [`write_initial_states`] writes them, in memory.
pub fn listing(spec: EnvSpec, format: ListFormat) -> Vec<u8> {
    let mut buf = Vec::new();
    write_initial_states(spec, format, &mut buf).expect("writing to memory cannot fail");
    buf
}

/// Writes every initial state of `spec` with its exact probability, one a line, streamed.
pub fn write_initial_states(
    spec: EnvSpec,
    format: ListFormat,
    out: &mut impl std::io::Write,
) -> std::io::Result<()> {
    #[derive(serde::Serialize)]
    struct Line {
        #[serde(flatten)]
        state: StateRecord,
        p: String,
    }
    if format == ListFormat::Csv {
        writeln!(out, "grid,agent_x,agent_y,agent_dir,mission,p")?;
    }
    let mut res = Ok(());
    for_each_initial_state(spec, |s| {
        if res.is_err() {
            return;
        }
        let p = format!("1/{}", s.denominator);
        let rec = StateRecord::of(spec.kind, &s.state);
        res = match format {
            ListFormat::Jsonl => {
                let line =
                    serde_json::to_string(&Line { state: rec, p }).expect("a state serialises");
                writeln!(out, "{line}")
            }
            ListFormat::Csv => {
                let g = serde_json::to_string(&rec.grid).expect("a grid serialises");
                let (x, y) = rec.agent_pos;
                writeln!(
                    out,
                    "\"{}\",{x},{y},{},{},{p}",
                    g.replace('"', "\"\""),
                    rec.agent_dir,
                    rec.mission
                )
            }
        };
    });
    res
}
