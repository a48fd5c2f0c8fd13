//! MiniGrid in Rust: the grid, its objects, and the five tasks of the paper, with the exact
//! semantics of the reference Python package (minigrid 3.2.0) and the paper's own variants.
//!
//! How the pieces fit:
//! - [`grid`]: [`Cell`] (a cell *is* its `(type, color, state)` encoding) and [`Grid`].
//! - [`EnvState`]: everything that changes during an episode (grid, agent pose, carried
//!   object, step count) plus the task's fixed facts (target door, red and blue doors).
//!   It is plain data: `step` is a pure function of it, which is what the exact MDP builder
//!   enumerates.
//! - [`Env`]: an [`EnvSpec`] (task + [`Variant`]) with its state and the reference RNG;
//!   `reset(seed)` is bit-exact with `gymnasium.make(id).reset(seed=seed)`.
//! - [`layout`]: each task's `_gen_grid`, written once over a [`layout::Draw`] trait that is
//!   implemented both by the numpy sampler ([`rng::NumpyRng`]) and by the exact support
//!   enumerator ([`initial_states`]).
//! - [`obs`]: the egocentric 7x7x3 observation with the reference's occlusion sweep, and the
//!   full-grid encoding.

pub mod args;
pub mod grid;
pub mod initial_states;
pub mod layout;
pub mod obs;
pub mod pixels;
pub mod render;
pub mod rng;

use std::fmt;
use std::str::FromStr;

use grid::{color, door, obj, DIR_TO_VEC};
pub use grid::{Cell, Grid};
use rng::NumpyRng;

/// A grid position `(x, y)`: x is the column, y the row (growing downwards).
pub type Pos = (u8, u8);

/// The five tasks.
#[derive(
    Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum EnvKind {
    /// MiniGrid-Empty-Random-6x6-v0: reach the goal from a random pose.
    Empty,
    /// MiniGrid-DoorKey-6x6-v0: pick up the key, unlock the door, reach the goal.
    DoorKey,
    /// MiniGrid-DistShift1-v0: reach the goal, avoiding lava.
    DistShift1,
    /// MiniGrid-GoToDoor-6x6-v0: go to the door named by the mission.
    GoToDoor,
    /// MiniGrid-RedBlueDoors-6x6-v0: open the red door, then the blue one.
    RedBlueDoors,
}

impl EnvKind {
    /// All five, in the paper's column order of the analysis.
    pub const ALL: [EnvKind; 5] = [
        EnvKind::Empty,
        EnvKind::DoorKey,
        EnvKind::DistShift1,
        EnvKind::GoToDoor,
        EnvKind::RedBlueDoors,
    ];

    /// The gymnasium id.
    pub fn gym_id(self) -> &'static str {
        match self {
            EnvKind::Empty => "MiniGrid-Empty-Random-6x6-v0",
            EnvKind::DoorKey => "MiniGrid-DoorKey-6x6-v0",
            EnvKind::DistShift1 => "MiniGrid-DistShift1-v0",
            EnvKind::GoToDoor => "MiniGrid-GoToDoor-6x6-v0",
            EnvKind::RedBlueDoors => "MiniGrid-RedBlueDoors-6x6-v0",
        }
    }
    /// The short name accepted on the command line.
    pub fn short_name(self) -> &'static str {
        match self {
            EnvKind::Empty => "empty",
            EnvKind::DoorKey => "doorkey",
            EnvKind::DistShift1 => "distshift1",
            EnvKind::GoToDoor => "gotodoor",
            EnvKind::RedBlueDoors => "redbluedoors",
        }
    }
    /// Width and height of the grid object.
    #[inline]
    pub fn grid_size(self, v: Variant) -> (usize, usize) {
        match (self, v) {
            (EnvKind::DistShift1, Variant::Reference) => (9, 7),
            (EnvKind::DistShift1, Variant::Paper) => (7, 7),
            (EnvKind::RedBlueDoors, _) => (12, 6),
            _ => (6, 6),
        }
    }
    /// The episode's step limit.
    #[inline]
    pub fn max_steps(self, v: Variant) -> u32 {
        let (w, h) = self.grid_size(v);
        let area = (w * h) as u32;
        match (self, v) {
            (EnvKind::Empty, _) => 4 * area,
            (EnvKind::DoorKey, _) => 10 * area,
            (EnvKind::DistShift1, _) => 4 * area,
            (EnvKind::GoToDoor, Variant::Reference) => 4 * area,
            // gym-minigrid 2020 used 5 * size^2 (docs/minigrid.md §9).
            (EnvKind::GoToDoor, Variant::Paper) => 5 * area,
            // 20 * size^2 with size = 6 (the grid is 2 * size wide).
            (EnvKind::RedBlueDoors, _) => 20 * 36,
        }
    }
    /// Whether occlusion is off (`see_through_walls`).
    #[inline]
    pub fn see_through_walls(self) -> bool {
        !matches!(self, EnvKind::DoorKey | EnvKind::RedBlueDoors)
    }
}

impl fmt::Display for EnvKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.short_name())
    }
}

impl FromStr for EnvKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        EnvKind::ALL
            .into_iter()
            .find(|k| k.short_name().eq_ignore_ascii_case(s) || k.gym_id() == s)
            .ok_or_else(|| {
                format!(
                    "unknown env '{s}': use one of empty, doorkey, distshift1, gotodoor, redbluedoors \
                     (or their gymnasium ids, e.g. MiniGrid-DoorKey-6x6-v0)"
                )
            })
    }
}

/// Which rules a task follows.
#[derive(
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Debug,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The paper authors' fork (`docs/protocol.md` §1): `done` is a no-op except in GoToDoor;
    /// GoToDoor has a fixed room, locked doors, a red target and `done` ending next to any
    /// door; DistShift1 is 7x7.
    #[default]
    #[value(help = "The paper authors' fork (docs/protocol.md §1)")]
    Paper,
    /// minigrid 3.2.0 exactly.
    Reference,
}

impl Variant {
    /// The lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Paper => "paper",
            Variant::Reference => "reference",
        }
    }
}

impl FromStr for Variant {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(Variant::Paper),
            "reference" => Ok(Variant::Reference),
            _ => Err(format!("unknown variant '{s}': use paper or reference")),
        }
    }
}

/// A task together with the rules it follows.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct EnvSpec {
    /// The task.
    pub kind: EnvKind,
    /// Its rules.
    pub variant: Variant,
}

impl EnvSpec {
    /// A task with the given rules.
    pub fn new(kind: EnvKind, variant: Variant) -> EnvSpec {
        EnvSpec { kind, variant }
    }
    /// The episode's step limit.
    #[inline]
    pub fn max_steps(self) -> u32 {
        self.kind.max_steps(self.variant)
    }
    /// Width and height of the grid.
    #[inline]
    pub fn grid_size(self) -> (usize, usize) {
        self.kind.grid_size(self.variant)
    }
}

/// The 7 actions.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
#[repr(u8)]
pub enum Action {
    /// Turn counter-clockwise.
    Left = 0,
    /// Turn clockwise.
    Right = 1,
    /// Move forward.
    Forward = 2,
    /// Pick up the object in front.
    Pickup = 3,
    /// Drop the carried object in front.
    Drop = 4,
    /// Toggle (open, close, unlock) the object in front.
    Toggle = 5,
    /// Declare the task done.
    Done = 6,
}

impl Action {
    /// All seven, by index.
    pub const ALL: [Action; 7] = [
        Action::Left,
        Action::Right,
        Action::Forward,
        Action::Pickup,
        Action::Drop,
        Action::Toggle,
        Action::Done,
    ];
    /// Number of actions.
    pub const COUNT: usize = 7;
    /// The action with index `i` (0..7).
    pub fn from_index(i: u8) -> Option<Action> {
        Action::ALL.get(i as usize).copied()
    }
    /// The reference's name.
    pub fn name(self) -> &'static str {
        [
            "left", "right", "forward", "pickup", "drop", "toggle", "done",
        ][self as usize]
    }
}

/// What one step returns.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct StepOutcome {
    /// The env's reward: `1 - 0.9 * step_count / max_steps` on success, else 0.
    pub reward: f64,
    /// The episode ended by the task's rules.
    pub terminated: bool,
    /// The step limit was reached.
    pub truncated: bool,
}

/// Everything that defines where an episode stands.
///
/// The task's fixed facts (`target`, `red_door`, `blue_door`) travel with the state so that
/// `step` needs nothing else.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub struct EnvState {
    /// The grid; the agent is not in it.
    pub grid: Grid,
    /// The agent's cell.
    pub agent_pos: Pos,
    /// 0 = east, 1 = south, 2 = west, 3 = north.
    pub agent_dir: u8,
    /// The carried object.
    pub carrying: Option<Cell>,
    /// Steps taken in this episode.
    pub step_count: u32,
    /// GoToDoor: the target door's cell.
    pub target: Option<Pos>,
    /// GoToDoor: the target door's colour index.
    pub target_color: u8,
    /// RedBlueDoors: the red door's cell.
    pub red_door: Option<Pos>,
    /// RedBlueDoors: the blue door's cell.
    pub blue_door: Option<Pos>,
}

impl EnvState {
    /// A state with the given grid, the agent at (0, 0) facing east, nothing else set.
    pub fn blank(grid: Grid) -> EnvState {
        EnvState {
            grid,
            agent_pos: (0, 0),
            agent_dir: 0,
            carrying: None,
            step_count: 0,
            target: None,
            target_color: 0,
            red_door: None,
            blue_door: None,
        }
    }

    /// The mission string of the task in this state.
    pub fn mission(&self, kind: EnvKind) -> String {
        match kind {
            EnvKind::Empty | EnvKind::DistShift1 => "get to the green goal square".into(),
            EnvKind::DoorKey => "use the key to open the door and then get to the goal".into(),
            EnvKind::GoToDoor => format!(
                "go to the {} door",
                color::NAMES[self.target_color as usize]
            ),
            EnvKind::RedBlueDoors => "open the red door then the blue door".into(),
        }
    }

    /// The cell in front of the agent.
    #[inline]
    pub fn front_pos(&self) -> (i32, i32) {
        let (dx, dy) = DIR_TO_VEC[self.agent_dir as usize];
        (self.agent_pos.0 as i32 + dx, self.agent_pos.1 as i32 + dy)
    }

    fn door_open(&self, p: Option<Pos>) -> bool {
        p.is_some_and(|p| {
            let c = self.grid.get(p.0 as usize, p.1 as usize);
            c.kind == obj::DOOR && c.state == door::OPEN
        })
    }

    /// One step of the task's dynamics, in place. Pure in the sense that the result depends
    /// on nothing but `self`, the spec and the action: no step draws random numbers.
    #[inline]
    pub fn step(&mut self, spec: EnvSpec, action: Action) -> StepOutcome {
        // One copy of the dynamics per task and rules, each with its constants folded in.
        use EnvKind as K;
        use Variant as V;
        match (spec.kind, spec.variant) {
            (K::Empty, V::Paper) => self.step_as(K::Empty, V::Paper, action),
            (K::Empty, V::Reference) => self.step_as(K::Empty, V::Reference, action),
            (K::DoorKey, V::Paper) => self.step_as(K::DoorKey, V::Paper, action),
            (K::DoorKey, V::Reference) => self.step_as(K::DoorKey, V::Reference, action),
            (K::DistShift1, V::Paper) => self.step_as(K::DistShift1, V::Paper, action),
            (K::DistShift1, V::Reference) => self.step_as(K::DistShift1, V::Reference, action),
            (K::GoToDoor, V::Paper) => self.step_as(K::GoToDoor, V::Paper, action),
            (K::GoToDoor, V::Reference) => self.step_as(K::GoToDoor, V::Reference, action),
            (K::RedBlueDoors, V::Paper) => self.step_as(K::RedBlueDoors, V::Paper, action),
            (K::RedBlueDoors, V::Reference) => self.step_as(K::RedBlueDoors, V::Reference, action),
        }
    }

    /// [`EnvState::step`] for a task known at compile time (every call site passes
    /// constants, so the step limit and the task's rules fold away).
    #[inline(always)]
    fn step_as(&mut self, kind: EnvKind, variant: Variant, action: Action) -> StepOutcome {
        let spec = EnvSpec::new(kind, variant);
        let max_steps = spec.max_steps();
        self.step_count += 1;
        let success = |sc: u32| 1.0 - 0.9 * (sc as f64 / max_steps as f64);
        let mut reward = 0.0;
        let mut terminated = false;
        // During an episode the front cell is always inside the grid. Only after GoToDoor's
        // toggle has ended an episode can a caller that keeps stepping walk into a doorway on
        // the edge (the reference asserts there); outside cells read as walls, which no
        // action can change, so `step` stays total.
        let (fx, fy) = self.front_pos();
        let fwd = self.grid.get_or_wall(fx, fy);
        let (fx, fy) = (fx as usize, fy as usize);
        // A door's state changes only when the agent toggles the door in front of it (picking
        // up and dropping never touch a door cell, and toggling a box empties a cell that is
        // no door), so RedBlueDoors reads the doors before the step only then.
        let doors_may_change = action == Action::Toggle && fwd.kind == obj::DOOR;
        let (red_before, blue_before) = if spec.kind == EnvKind::RedBlueDoors && doors_may_change {
            (
                self.door_open(self.red_door),
                self.door_open(self.blue_door),
            )
        } else {
            (false, false)
        };
        match action {
            Action::Left => self.agent_dir = (self.agent_dir + 3) % 4,
            Action::Right => self.agent_dir = (self.agent_dir + 1) % 4,
            Action::Forward => {
                if fwd.can_overlap() {
                    self.agent_pos = (fx as u8, fy as u8);
                }
                if fwd.kind == obj::GOAL {
                    terminated = true;
                    reward = success(self.step_count);
                } else if fwd.kind == obj::LAVA {
                    terminated = true;
                }
            }
            Action::Pickup => {
                if fwd.can_pickup() && self.carrying.is_none() {
                    self.carrying = Some(fwd);
                    self.grid.set(fx, fy, Cell::EMPTY);
                }
            }
            Action::Drop => {
                if fwd.is_empty() {
                    if let Some(c) = self.carrying.take() {
                        self.grid.set(fx, fy, c);
                    }
                }
            }
            Action::Toggle => match fwd.kind {
                obj::DOOR => {
                    let next = match fwd.state {
                        door::LOCKED => match self.carrying {
                            Some(k) if k.kind == obj::KEY && k.color == fwd.color => door::OPEN,
                            _ => door::LOCKED,
                        },
                        door::OPEN => door::CLOSED,
                        _ => door::OPEN,
                    };
                    self.grid.set(fx, fy, Cell::door(fwd.color, next));
                }
                // An empty box opens to nothing; no task here puts anything in a box.
                obj::BOX => self.grid.set(fx, fy, Cell::EMPTY),
                _ => {}
            },
            Action::Done => {}
        }

        match (spec.kind, spec.variant) {
            (EnvKind::GoToDoor, Variant::Reference) => match action {
                Action::Toggle => terminated = true,
                Action::Done => {
                    terminated = true;
                    if self.target.is_some_and(|t| adjacent(self.agent_pos, t)) {
                        reward = success(self.step_count);
                    }
                }
                _ => {}
            },
            (EnvKind::GoToDoor, Variant::Paper) => {
                if action == Action::Done {
                    // The fork ends the episode next to *any* door and pays only at the target.
                    if let Some(d) = self.adjacent_door() {
                        terminated = true;
                        if Some(d) == self.target {
                            reward = success(self.step_count);
                        }
                    }
                }
            }
            (EnvKind::RedBlueDoors, _) => {
                if doors_may_change {
                    if self.door_open(self.blue_door) {
                        terminated = true;
                        if red_before {
                            reward = success(self.step_count);
                        }
                    } else if self.door_open(self.red_door) && blue_before {
                        terminated = true;
                    }
                } else if self.door_open(self.blue_door) {
                    // Both doors as they were: the blue one open ends the episode (again, for
                    // a caller stepping on after the end), paying if the red one is open.
                    terminated = true;
                    if self.door_open(self.red_door) {
                        reward = success(self.step_count);
                    }
                }
            }
            _ => {}
        }
        let truncated = self.step_count >= max_steps;
        StepOutcome {
            reward,
            terminated,
            truncated,
        }
    }

    /// The door 4-adjacent to the agent, if any (no cell of these rooms touches two doors).
    #[inline]
    pub fn adjacent_door(&self) -> Option<Pos> {
        let (w, h) = (self.grid.width, self.grid.height);
        let (ux, uy) = (self.agent_pos.0 as usize, self.agent_pos.1 as usize);
        if ux >= 1 && uy >= 1 && ux + 1 < w && uy + 1 < h {
            // All four neighbours inside the grid (always, during an episode): read them
            // directly, in the order of `DIR_TO_VEC` (east, south, west, north).
            let i = uy * w + ux;
            let cells = &self.grid.cells;
            let door = |k: usize| cells[k].kind == obj::DOOR;
            let (x, y) = (self.agent_pos.0, self.agent_pos.1);
            return if door(i + 1) {
                Some((x + 1, y))
            } else if door(i + w) {
                Some((x, y + 1))
            } else if door(i - 1) {
                Some((x - 1, y))
            } else if door(i - w) {
                Some((x, y - 1))
            } else {
                None
            };
        }
        let (x, y) = (self.agent_pos.0 as i32, self.agent_pos.1 as i32);
        DIR_TO_VEC
            .iter()
            .map(|&(dx, dy)| (x + dx, y + dy))
            .find_map(|(px, py)| {
                let c = self.grid.get_or_wall(px, py);
                (c.kind == obj::DOOR).then_some((px as u8, py as u8))
            })
    }
}

/// 4-adjacency: same column and one row apart, or same row and one column apart.
pub fn adjacent(a: Pos, b: Pos) -> bool {
    (a.0 == b.0 && a.1.abs_diff(b.1) == 1) || (a.1 == b.1 && a.0.abs_diff(b.0) == 1)
}

/// A MiniGrid environment: a spec, its current state and the layout RNG.
#[derive(Clone, Debug)]
pub struct Env {
    /// Task and rules.
    pub spec: EnvSpec,
    /// The current state.
    pub state: EnvState,
    rng: NumpyRng,
    /// The observation cache of this env (see [`obs`]).
    obs_cache: obs::EnvCache,
}

impl Env {
    /// A new env, reset with seed 0 (so it is in a valid state from the start).
    pub fn new(spec: EnvSpec) -> Env {
        let mut rng = NumpyRng::new(0);
        let state = layout::generate(spec.kind, spec.variant, &mut rng);
        Env {
            spec,
            state,
            rng,
            obs_cache: obs::EnvCache::new(),
        }
    }

    /// An env placed in a given state (for replaying a recorded trace).
    pub fn from_state(spec: EnvSpec, state: EnvState) -> Env {
        Env {
            spec,
            state,
            rng: NumpyRng::new(0),
            obs_cache: obs::EnvCache::new(),
        }
    }

    /// `reset(seed=seed)`: a fresh RNG from `seed`, or the current stream continued for
    /// `None`, exactly as gymnasium does.
    pub fn reset(&mut self, seed: Option<u64>) {
        if let Some(s) = seed {
            self.rng = NumpyRng::new(s);
        }
        layout::generate_into(
            self.spec.kind,
            self.spec.variant,
            &mut self.rng,
            &mut self.state,
        );
    }

    /// The layout RNG's numpy state ([`NumpyRng::numpy_state`]), for a Python env that keeps
    /// gymnasium's `np_random` on the same stream as the reference's.
    pub fn rng_state(&self) -> (u128, u128, Option<u32>) {
        self.rng.numpy_state()
    }

    /// Continues the layout RNG from a numpy `PCG64` state; `false` (and nothing changed) for
    /// an even increment, which numpy never has.
    pub fn set_rng_state(&mut self, state: u128, inc: u128, buffered: Option<u32>) -> bool {
        match NumpyRng::from_numpy_state(state, inc, buffered) {
            Some(r) => {
                self.rng = r;
                true
            }
            None => false,
        }
    }

    /// Applies an action.
    #[inline]
    pub fn step(&mut self, action: Action) -> StepOutcome {
        self.state.step(self.spec, action)
    }

    /// [`Env::step`] for a caller that passes the env's spec as a constant (a loop
    /// specialised per task, as the vector env's is), so that the task's rules fold in and the
    /// step is inlined; any other spec is ignored (the env steps by its own).
    #[inline(always)]
    pub fn step_as(&mut self, spec: EnvSpec, action: Action) -> StepOutcome {
        if spec == self.spec {
            self.state.step_as(spec.kind, spec.variant, action)
        } else {
            self.step(action)
        }
    }

    /// The egocentric observation image, byte `(vx * 7 + vy) * 3 + c` (numpy's C order).
    #[inline]
    pub fn obs_image(&self, out: &mut [u8; obs::OBS_LEN]) {
        obs::egocentric_cached(
            &self.obs_cache,
            &self.state,
            self.spec.kind.see_through_walls(),
            out,
        )
    }

    /// With `on`, observations of tasks without occlusion (Empty, DistShift, GoToDoor) are
    /// always computed from the grid directly instead of from this env's prepared copy of it:
    /// the same bytes, faster when many envs are stepped in turn (a vector env), slower for
    /// one env stepped alone (see `obs::EnvCache::set_direct_see_through`). Off by default.
    pub fn set_direct_see_through_obs(&mut self, on: bool) {
        self.obs_cache.set_direct_see_through(on);
    }

    /// With `on`, this env's observations read prepared grids from a table shared by the
    /// envs of the calling thread that have this mode on, instead of this env's own prepared
    /// grid: the same bytes, faster for many envs of a task with few distinct grids stepped in
    /// turn (RedBlueDoors in a vector env; see `obs::EnvCache::set_shared`). Off by default.
    pub fn set_shared_obs(&mut self, on: bool) {
        self.obs_cache.set_shared(on);
    }

    /// With `on`, observations of tasks without occlusion are a prepared image of the grid's
    /// walls, shared by the envs of the calling thread, with the grid's other objects written
    /// over it: the same bytes, faster for many envs of a task with few wall plans and a new
    /// layout every few steps (GoToDoor in a vector env; see
    /// `obs::EnvCache::set_overlay_see_through`). Off by default.
    pub fn set_overlay_see_through_obs(&mut self, on: bool) {
        self.obs_cache.set_overlay_see_through(on);
    }

    /// The mission string.
    pub fn mission(&self) -> String {
        self.state.mission(self.spec.kind)
    }
}
