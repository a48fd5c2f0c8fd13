//! The state features of the linear learner on the MiniGrid tasks: one definition for every
//! env and every reward row.
//!
//! # Definition
//! The input is the fully observed grid of protocol §2 (`FullyObsWrapper`: the grid with the
//! agent's cell replaced by `(agent, 0, direction)`; the carried object and the mission are not
//! shown). Write `(ax, ay, d)` for the agent's pose and `content(c) = (class, colour, state)`
//! for cell `c` of that encoding. All features are binary; four groups:
//!
//! - **A. base one-hot (protocol §2)**, per cell `c`: `class(c) = k` for every class `k` but
//!   *empty*; `colour(c) = col` for door cells, in the two colour envs (GoToDoor,
//!   RedBlueDoors) only; `state(c) = s` for `s` in 1..=3 (door closed/locked, agent direction
//!   south/west/north). Exact reductions of the one-hot, for a linear model with a bias:
//!   *empty* and state 0 are the dropped reference categories of their one-hots, and the
//!   colour of every non-door cell is fixed by its class (walls grey, goal green, lava red,
//!   empty and agent 0), so its colour slots are linear combinations of class slots.
//! - **B. egocentric objects x phase**: for every cell `c` that holds an *object* (any class
//!   but empty, wall and agent: goal, lava, key, door here), the conjunction of its content
//!   `(class, colour in the colour envs, state)`, its offset from the agent in the agent's frame
//!   `(forward, right) = ((c - a) . f, (c - a) . r)` with `f = DIR_TO_VEC[d]` and `r = (-f.y,
//!   f.x)` (so "one ahead" is `(1, 0)` whatever the direction), and the phase below. This is
//!   what lets a linear policy steer towards (or away from) a goal, key or door wherever it is.
//! - **C. pose x phase**: the agent's absolute `(ax, ay, d)` crossed with the phase.
//! - **D. front x phase**: the content of the cell in front of the agent (any class, empty and
//!   wall included) crossed with the phase.
//!
//! The **phase** summarises the progress of the task as seen on the grid, in three bits:
//! `p = k + 2 o + 4 u` with `k` = the env has keys and none is on the grid (the key is
//! carried), `o` = an open door is visible, `u` = fewer doors are visible than the env has
//! (the agent stands in a doorway, hiding it).
//!
//! Nothing here depends on the reward row; the feature vector of a state is a function of the
//! full-grid observation only.
//!
//! # Instantiation (exact, per env)
//! The definition gives a *virtual* index space per env, sized by its grid (W x H cells,
//! offsets in `[-R, R]^2` with `R = max(W, H) - 1`). [`FeatureMap::new`] enumerates every
//! state the env can reach from its exact initial distribution (all layouts, breadth first
//! with [`EnvState::step`], time excluded) and keeps the virtual features that are active in
//! some but not all of them, numbered in virtual order. Both reductions are exact for a linear
//! model with a per-action bias: a feature that is never active has no effect, and one that is
//! always active (outer walls, the fixed goal of Empty and DoorKey, DistShift's lava) is the
//! bias. The DAC absorbing input is the learner's extra index `n_features` (not part of the map).
//!
//! Sizes and active counts per env (paper variant; see the `learn_features` test and the
//! README, "The learner, measured", for the measured table).

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use crate::envs::grid::{obj, DIR_TO_VEC};
use crate::envs::{initial_states, Cell, EnvKind, EnvSpec, EnvState};

/// Number of phases (3 bits).
pub const N_PHASES: usize = 8;
/// Number of MiniGrid object classes (indices 0..=10).
const N_CLASSES: usize = 11;
/// Colours.
const N_COLOURS: usize = 6;
/// Base class slots: every class from wall (2) to agent (10); unseen and empty have none.
const N_BASE_CLASSES: usize = 9;
/// Object classes of group B, by class index (FLOOR..=LAVA minus WALL/EMPTY/AGENT).
const OBJECT_CLASSES: [u8; 7] = [
    obj::FLOOR,
    obj::DOOR,
    obj::KEY,
    obj::BALL,
    obj::BOX,
    obj::GOAL,
    obj::LAVA,
];
/// States of an object (door open/closed/locked; 0 for the others).
const N_OBJ_STATES: usize = 3;

/// The four feature groups, in virtual-index order.
pub const GROUPS: [&str; 4] = [
    "base",
    "ego_object_x_phase",
    "pose_x_phase",
    "front_x_phase",
];

/// The feature map of one env: the definition (module docs) instantiated on its grid and
/// reduced to the features its reachable states use.
#[derive(Debug)]
pub struct FeatureMap {
    spec: EnvSpec,
    width: usize,
    height: usize,
    colour_env: bool,
    n_cols: usize,
    env_has_key: bool,
    env_doors: u8,
    radius: i32,
    obj_slot: [u8; N_CLASSES],
    /// Start of each virtual group: base class, base colour, base state, ego, pose, front, end.
    off: [usize; 7],
    /// Virtual index -> feature index, `u32::MAX` for dropped features.
    remap: Vec<u32>,
    n_features: usize,
    /// Kept features per group (base, ego, pose, front).
    group_sizes: [usize; 4],
    /// Reachable non-terminal states enumerated.
    n_states: usize,
    /// Virtual features dropped because they are active in every reachable state.
    constant: Vec<usize>,
    /// Every cell `(x, y, y * width + x)`, in scan order.
    all_cells: Vec<(u8, u8, u16)>,
    /// The cells [`Self::features`] scans: every cell but those that are a wall in every
    /// reachable state or hold nothing (not even the agent) in every one, whose features
    /// are all dropped and which count no key, door or object (see [`Self::new`]).
    live_cells: Vec<(u8, u8, u16)>,
}

/// Summary of a feature map, for documentation and reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FeatureSummary {
    /// Short env name.
    pub env: String,
    /// Variant name.
    pub variant: String,
    /// Kept features (the learner's `n_features`).
    pub n_features: usize,
    /// Kept features per group, in [`GROUPS`] order.
    pub group_sizes: [usize; 4],
    /// Size of the virtual index space before the exact reductions.
    pub n_virtual: usize,
    /// Reachable non-terminal states enumerated.
    pub n_states: usize,
    /// Fewest active features of a reachable state.
    pub active_min: usize,
    /// Mean active features over the reachable states (each counted once per layout it is
    /// reached from).
    pub active_mean: f64,
    /// Most active features of a reachable state.
    pub active_max: usize,
}

impl FeatureMap {
    /// The map of `spec`, built once per process and shared.
    pub fn for_spec(spec: EnvSpec) -> Arc<FeatureMap> {
        static CACHE: OnceLock<Mutex<HashMap<EnvSpec, Arc<FeatureMap>>>> = OnceLock::new();
        let cache = CACHE.get_or_init(Default::default);
        if let Some(m) = cache.lock().expect("feature cache").get(&spec) {
            return m.clone();
        }
        // Built outside the lock: two threads may both build, with identical results.
        let m = Arc::new(FeatureMap::new(spec));
        cache
            .lock()
            .expect("feature cache")
            .entry(spec)
            .or_insert(m)
            .clone()
    }

    /// Instantiates the definition on `spec` (enumerating its reachable states).
    pub fn new(spec: EnvSpec) -> FeatureMap {
        let (width, height) = spec.grid_size();
        let colour_env = matches!(spec.kind, EnvKind::GoToDoor | EnvKind::RedBlueDoors);
        let n_cols = if colour_env { N_COLOURS } else { 1 };
        let radius = width.max(height) as i32 - 1;
        let side = (2 * radius + 1) as usize;
        let mut obj_slot = [u8::MAX; N_CLASSES];
        for (i, &k) in OBJECT_CLASSES.iter().enumerate() {
            obj_slot[k as usize] = i as u8;
        }
        let cells = width * height;
        let sizes = [
            cells * N_BASE_CLASSES,
            if colour_env { cells * N_COLOURS } else { 0 },
            cells * 3,
            OBJECT_CLASSES.len() * n_cols * N_OBJ_STATES * side * side * N_PHASES,
            cells * 4 * N_PHASES,
            N_CLASSES * n_cols * N_OBJ_STATES * N_PHASES,
        ];
        let mut off = [0usize; 7];
        for g in 0..6 {
            off[g + 1] = off[g] + sizes[g];
        }
        let n_virtual = off[6];
        let mut map = FeatureMap {
            spec,
            width,
            height,
            colour_env,
            n_cols,
            env_has_key: false,
            env_doors: 0,
            radius,
            obj_slot,
            off,
            remap: (0..n_virtual as u32).collect(),
            n_features: n_virtual,
            group_sizes: [0; 4],
            n_states: 0,
            constant: Vec::new(),
            all_cells: (0..height)
                .flat_map(|y| (0..width).map(move |x| (x as u8, y as u8, (y * width + x) as u16)))
                .collect(),
            live_cells: Vec::new(),
        };

        // The env's object set, from its initial layouts.
        let mut keys = 0u8;
        let mut doors = 0u8;
        // Cells that are a wall in every initial layout are a wall in every reachable state
        // (no action makes or removes a wall).
        let mut wall_everywhere = vec![true; cells];
        initial_states::for_each_initial_state(spec, |init| {
            let count = |k: u8| init.state.grid.cells.iter().filter(|c| c.kind == k).count() as u8;
            keys = keys.max(count(obj::KEY));
            doors = doors.max(count(obj::DOOR));
            for (w, c) in wall_everywhere.iter_mut().zip(&init.state.grid.cells) {
                *w &= c.kind == obj::WALL;
            }
        });
        map.env_has_key = keys > 0;
        map.env_doors = doors;

        // Count, per virtual feature, the reachable states where it is active. A wall cell
        // of every state emits its wall slot and nothing else in each of them, so it is
        // counted once at the end instead of scanned in every state.
        let scanned: Vec<(u8, u8, u16)> = map
            .all_cells
            .iter()
            .copied()
            .filter(|&(_, _, cell)| !wall_everywhere[cell as usize])
            .collect();
        let mut counts = vec![0u32; n_virtual];
        let mut n_states = 0usize;
        for_each_reachable_state(spec, |s| {
            map.virtual_features(s, &scanned, |v| counts[v] += 1);
            n_states += 1;
        });
        let wall_slot = (obj::WALL - obj::WALL) as usize;
        for (cell, _) in wall_everywhere.iter().enumerate().filter(|(_, &w)| w) {
            counts[off[0] + cell * N_BASE_CLASSES + wall_slot] += n_states as u32;
        }
        let mut next = 0u32;
        let mut group_sizes = [0usize; 4];
        for (v, &c) in counts.iter().enumerate() {
            if c > 0 && (c as usize) < n_states {
                map.remap[v] = next;
                next += 1;
                group_sizes[map.group_of(v)] += 1;
            } else {
                map.remap[v] = u32::MAX;
                if c as usize == n_states {
                    map.constant.push(v);
                }
            }
        }
        map.n_features = next as usize;
        map.group_sizes = group_sizes;
        map.n_states = n_states;
        map.live_cells = map.live_cells_of(&counts, n_states);
        map
    }

    /// The cells some reachable state needs scanned. A cell whose base class feature is
    /// *wall* in all `n_states` states, or which has no base class feature in any (never
    /// anything, never the agent), emits only dropped features (the wall slot is always
    /// active, so constant) and is never a key, door or object: skipping it changes no
    /// feature vector of a reachable state. Walls never change, and a state outside the
    /// enumeration (a terminal one) differs from an enumerated one only by a move into a goal
    /// or lava cell, which is live, so the skip holds there too (test
    /// `features_equal_the_full_scan`).
    fn live_cells_of(&self, counts: &[u32], n_states: usize) -> Vec<(u8, u8, u16)> {
        let wall = (obj::WALL - obj::WALL) as usize;
        self.all_cells
            .iter()
            .copied()
            .filter(|&(_, _, cell)| {
                let base = self.off[0] + cell as usize * N_BASE_CLASSES;
                let slots = &counts[base..base + N_BASE_CLASSES];
                let always_wall = slots[wall] as usize == n_states;
                let never_anything = slots.iter().all(|&c| c == 0);
                !(always_wall || never_anything)
            })
            .collect()
    }

    /// The env this map belongs to.
    pub fn spec(&self) -> EnvSpec {
        self.spec
    }

    /// Number of kept features (indices `0..n_features`).
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Sizes, state count and active counts (enumerates the reachable states again).
    pub fn summary(&self) -> FeatureSummary {
        let (mut amin, mut asum, mut amax) = (usize::MAX, 0usize, 0usize);
        let mut f = Vec::new();
        for_each_reachable_state(self.spec, |s| {
            f.clear();
            self.features(s, &mut f);
            amin = amin.min(f.len());
            amax = amax.max(f.len());
            asum += f.len();
        });
        FeatureSummary {
            env: self.spec.kind.short_name().to_string(),
            variant: self.spec.variant.name().to_string(),
            n_features: self.n_features,
            group_sizes: self.group_sizes,
            n_virtual: self.off[6],
            n_states: self.n_states,
            active_min: amin,
            active_mean: asum as f64 / self.n_states.max(1) as f64,
            active_max: amax,
        }
    }

    /// The active *virtual* indices of `s` (before the reductions), for checks.
    pub fn virtual_indices(&self, s: &EnvState) -> Vec<usize> {
        let mut v = Vec::new();
        self.virtual_features(s, &self.all_cells, |i| v.push(i));
        v
    }

    /// The feature index of virtual index `v`, `None` when it was dropped.
    pub fn index_of(&self, v: usize) -> Option<u32> {
        self.remap.get(v).copied().filter(|&i| i != u32::MAX)
    }

    /// The virtual indices dropped because they are active in every reachable state
    /// (equivalent to the bias), in increasing order.
    pub fn constant_indices(&self) -> &[usize] {
        &self.constant
    }

    /// Which group ([`GROUPS`]) virtual index `v` belongs to.
    pub fn group_of(&self, v: usize) -> usize {
        match v {
            _ if v < self.off[3] => 0,
            _ if v < self.off[4] => 1,
            _ if v < self.off[5] => 2,
            _ => 3,
        }
    }

    /// The active features of every state of `states` (an exact analysis reads them for all
    /// states at once), in parallel, in order.
    pub fn features_of_all(&self, states: &[EnvState]) -> Vec<Vec<u32>> {
        use rayon::prelude::*;
        states
            .par_iter()
            .map(|s| {
                let mut v = Vec::new();
                self.features(s, &mut v);
                v
            })
            .collect()
    }

    /// Appends the active feature indices of `s` to `out`, in increasing group order, without
    /// duplicates (each index below [`Self::n_features`]).
    #[inline]
    pub fn features(&self, s: &EnvState, out: &mut Vec<u32>) {
        let remap = &self.remap;
        self.virtual_features(s, &self.live_cells, |v| {
            // Every state the env can reach was enumerated, so a feature the enumeration never
            // saw is never active: skipping an unknown one is the same as it being dropped.
            if let Some(&i) = remap.get(v) {
                if i != u32::MAX {
                    out.push(i);
                }
            }
        });
    }

    /// Calls `emit` with every active virtual index of `s` (see the module docs) that comes
    /// from `cells` (scan order; the agent's, front and egocentric features from any cell).
    #[inline]
    fn virtual_features(&self, s: &EnvState, cells: &[(u8, u8, u16)], mut emit: impl FnMut(usize)) {
        let w = self.width;
        let (ax, ay) = (s.agent_pos.0 as usize, s.agent_pos.1 as usize);
        let agent_cell = ay * w + ax;
        let d = s.agent_dir as usize;
        let agent = Cell {
            kind: obj::AGENT,
            color: 0,
            state: s.agent_dir,
        };
        // Objects seen, for group B (at most a handful per state in these tasks).
        let mut objects: [(u8, u8, Cell); 16] = [(0, 0, Cell::EMPTY); 16];
        let mut n_obj = 0usize;
        let (mut keys, mut doors, mut open_doors) = (0u8, 0u8, 0u8);
        let grid = &s.grid.cells[..w * self.height];
        for &(x, y, cell) in cells {
            let cell = cell as usize;
            let c = if cell == agent_cell {
                agent
            } else {
                grid[cell]
            };
            if c.kind <= obj::EMPTY {
                continue;
            }
            // A. base one-hot.
            emit(self.off[0] + cell * N_BASE_CLASSES + (c.kind - obj::WALL) as usize);
            if self.colour_env && c.kind == obj::DOOR {
                emit(self.off[1] + cell * N_COLOURS + c.color as usize);
            }
            if c.state > 0 {
                emit(self.off[2] + cell * 3 + (c.state - 1) as usize);
            }
            match c.kind {
                obj::KEY => keys += 1,
                obj::DOOR => {
                    doors += 1;
                    open_doors += u8::from(c.state == crate::envs::grid::door::OPEN);
                }
                _ => {}
            }
            if self.obj_slot[c.kind as usize] != u8::MAX && n_obj < objects.len() {
                objects[n_obj] = (x, y, c);
                n_obj += 1;
            }
        }
        let phase = usize::from(self.env_has_key && keys == 0)
            + 2 * usize::from(open_doors > 0)
            + 4 * usize::from(doors < self.env_doors);

        // B. egocentric objects x phase.
        let (fx, fy) = DIR_TO_VEC[d];
        let (rx, ry) = (-fy, fx);
        let r = self.radius;
        let side = (2 * r + 1) as usize;
        for &(x, y, c) in &objects[..n_obj] {
            let (dx, dy) = (x as i32 - ax as i32, y as i32 - ay as i32);
            let fwd = dx * fx + dy * fy;
            let right = dx * rx + dy * ry;
            let offset = (fwd + r) as usize * side + (right + r) as usize;
            let col = if self.colour_env { c.color as usize } else { 0 };
            let ty = (self.obj_slot[c.kind as usize] as usize * self.n_cols + col) * N_OBJ_STATES
                + (c.state as usize).min(N_OBJ_STATES - 1);
            emit(self.off[3] + (ty * side * side + offset) * N_PHASES + phase);
        }

        // C. pose x phase.
        emit(self.off[4] + ((ay * w + ax) * 4 + d) * N_PHASES + phase);

        // D. front x phase.
        let front = s.grid.get_or_wall(ax as i32 + fx, ay as i32 + fy);
        let col = if self.colour_env {
            front.color as usize
        } else {
            0
        };
        let ty = (front.kind as usize * self.n_cols + col) * N_OBJ_STATES
            + (front.state as usize).min(N_OBJ_STATES - 1);
        emit(self.off[5] + ty * N_PHASES + phase);
    }
}

/// Every non-terminal state reachable from every initial state, layout by layout: the
/// shared enumerator, without colour merging.
pub use crate::mdp::reachable::for_each_reachable_state;
