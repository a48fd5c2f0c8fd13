//! [`EnvState`], everything that defines where an episode stands, and one step of a task's
//! dynamics on it ([`EnvState::step`]).
//!
//! # Complexity
//! A step is O(1): it reads the cell in front of the agent and, for RedBlueDoors, the two
//! doors.

use super::grid::{color, door, obj, Cell, Grid, DIR_TO_VEC};
use super::{Action, EnvKind, EnvSpec, Pos, Variant};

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

/// How a step ends the episode: `paid` = the success reward is paid (only ever with
/// `terminated`).
#[derive(Clone, Copy, Default)]
struct Ending {
    terminated: bool,
    paid: bool,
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
        self.step_noting(spec, action).0
    }

    /// [`EnvState::step`], also returning the cell it changed (see
    /// [`EnvState::step_noting_as`]).
    #[inline]
    pub(super) fn step_noting(
        &mut self,
        spec: EnvSpec,
        action: Action,
    ) -> (StepOutcome, Option<usize>) {
        // One copy of the dynamics per task and rules, each with its constants folded in.
        use EnvKind as K;
        use Variant as V;
        match (spec.kind, spec.variant) {
            (K::Empty, V::Paper) => self.step_noting_as(K::Empty, V::Paper, action),
            (K::Empty, V::Reference) => self.step_noting_as(K::Empty, V::Reference, action),
            (K::DoorKey, V::Paper) => self.step_noting_as(K::DoorKey, V::Paper, action),
            (K::DoorKey, V::Reference) => self.step_noting_as(K::DoorKey, V::Reference, action),
            (K::DistShift1, V::Paper) => self.step_noting_as(K::DistShift1, V::Paper, action),
            (K::DistShift1, V::Reference) => {
                self.step_noting_as(K::DistShift1, V::Reference, action)
            }
            (K::GoToDoor, V::Paper) => self.step_noting_as(K::GoToDoor, V::Paper, action),
            (K::GoToDoor, V::Reference) => self.step_noting_as(K::GoToDoor, V::Reference, action),
            (K::RedBlueDoors, V::Paper) => self.step_noting_as(K::RedBlueDoors, V::Paper, action),
            (K::RedBlueDoors, V::Reference) => {
                self.step_noting_as(K::RedBlueDoors, V::Reference, action)
            }
        }
    }

    /// [`EnvState::step`] for a task known at compile time (every call site passes
    /// constants, so the step limit and the task's rules fold away), also returning the index
    /// (row-major) of the grid cell the step changed, if any (a step changes at most the cell
    /// in front of the agent). Why the cell: the env's observation cache takes the change from
    /// here, where it is known, rather than from reading the front cell before and after the
    /// step. In three parts: what the action does ([`EnvState::act`]), how the task's rules
    /// end the episode ([`EnvState::task_end`]), and the step limit.
    #[inline(always)]
    pub(super) fn step_noting_as(
        &mut self,
        kind: EnvKind,
        variant: Variant,
        action: Action,
    ) -> (StepOutcome, Option<usize>) {
        let max_steps = EnvSpec::new(kind, variant).max_steps();
        self.step_count += 1;
        // During an episode the front cell is always inside the grid. Only after GoToDoor's
        // toggle has ended an episode can a caller that keeps stepping walk into a doorway on
        // the edge (the reference asserts there); outside cells read as walls, which no
        // action can change, so `step` stays total.
        let (fx, fy) = self.front_pos();
        let fwd = self.grid.get_or_wall(fx, fy);
        // A door's state changes only when the agent toggles the door in front of it (picking
        // up and dropping never touch a door cell, and toggling a box empties a cell that is
        // no door), so RedBlueDoors reads the doors before the step only then.
        let doors_may_change = action == Action::Toggle && fwd.kind == obj::DOOR;
        let doors_before = if kind == EnvKind::RedBlueDoors && doors_may_change {
            (
                self.door_open(self.red_door),
                self.door_open(self.blue_door),
            )
        } else {
            (false, false)
        };
        let (mut end, changed) = self.act(action, fwd, (fx as usize, fy as usize));
        self.task_end(
            kind,
            variant,
            action,
            doors_may_change,
            doors_before,
            &mut end,
        );
        let sc = self.step_count;
        let out = StepOutcome {
            reward: if end.paid {
                1.0 - 0.9 * (sc as f64 / max_steps as f64)
            } else {
                0.0
            },
            terminated: end.terminated,
            truncated: sc >= max_steps,
        };
        (out, changed)
    }

    /// What `action` does to the agent and the grid, `fwd` being the cell in front at `f`:
    /// the rules every task shares (reaching the goal pays, lava ends the episode). Also the
    /// index of the cell it changed, if any (only `fwd`'s, which is then inside the grid:
    /// outside cells read as walls, which no action changes).
    #[inline(always)]
    fn act(&mut self, action: Action, fwd: Cell, f: (usize, usize)) -> (Ending, Option<usize>) {
        let (fx, fy) = f;
        let mut end = Ending::default();
        let mut changed = None;
        let mut set = |grid: &mut Grid, c: Cell| {
            grid.set(fx, fy, c);
            if c != fwd {
                changed = Some(fy * grid.width + fx);
            }
        };
        match action {
            Action::Left => self.agent_dir = (self.agent_dir + 3) % 4,
            Action::Right => self.agent_dir = (self.agent_dir + 1) % 4,
            Action::Forward => {
                if fwd.can_overlap() {
                    self.agent_pos = (fx as u8, fy as u8);
                }
                if fwd.kind == obj::GOAL {
                    end = Ending {
                        terminated: true,
                        paid: true,
                    };
                } else if fwd.kind == obj::LAVA {
                    end.terminated = true;
                }
            }
            Action::Pickup => {
                if fwd.can_pickup() && self.carrying.is_none() {
                    self.carrying = Some(fwd);
                    set(&mut self.grid, Cell::EMPTY);
                }
            }
            Action::Drop => {
                if fwd.is_empty() {
                    if let Some(c) = self.carrying.take() {
                        set(&mut self.grid, c);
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
                    set(&mut self.grid, Cell::door(fwd.color, next));
                }
                // An empty box opens to nothing; no task here puts anything in a box.
                obj::BOX => set(&mut self.grid, Cell::EMPTY),
                _ => {}
            },
            Action::Done => {}
        }
        (end, changed)
    }

    /// The task's own ending rules after the action (GoToDoor's `done` and `toggle`,
    /// RedBlueDoors' doors), added to `end`; `doors_before` is whether the red and the blue
    /// door were open before the step (read only when `doors_may_change`).
    #[inline(always)]
    fn task_end(
        &self,
        kind: EnvKind,
        variant: Variant,
        action: Action,
        doors_may_change: bool,
        doors_before: (bool, bool),
        end: &mut Ending,
    ) {
        let (red_before, blue_before) = doors_before;
        match (kind, variant) {
            (EnvKind::GoToDoor, Variant::Reference) => match action {
                Action::Toggle => end.terminated = true,
                Action::Done => {
                    end.terminated = true;
                    if self.target.is_some_and(|t| adjacent(self.agent_pos, t)) {
                        end.paid = true;
                    }
                }
                _ => {}
            },
            (EnvKind::GoToDoor, Variant::Paper) => {
                if action == Action::Done {
                    // The fork ends the episode next to *any* door and pays only at the target.
                    if let Some(d) = self.adjacent_door() {
                        end.terminated = true;
                        if Some(d) == self.target {
                            end.paid = true;
                        }
                    }
                }
            }
            (EnvKind::RedBlueDoors, _) => {
                if doors_may_change {
                    if self.door_open(self.blue_door) {
                        end.terminated = true;
                        if red_before {
                            end.paid = true;
                        }
                    } else if self.door_open(self.red_door) && blue_before {
                        end.terminated = true;
                    }
                } else if self.door_open(self.blue_door) {
                    // Both doors as they were: the blue one open ends the episode (again, for
                    // a caller stepping on after the end), paying if the red one is open.
                    end.terminated = true;
                    if self.door_open(self.red_door) {
                        end.paid = true;
                    }
                }
            }
            _ => {}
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
