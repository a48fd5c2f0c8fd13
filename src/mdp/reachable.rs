//! The one enumerator of reachable states, used by the MDP builder, the expert planner and the
//! learner's feature map.
//!
//! Two parts: [`layout_classes`] groups the exact support of `reset` into layouts (the initial
//! state without the agent's pose), optionally merging layouts that are equal up to a
//! consistent renaming of colours; [`explore`] runs a breadth-first search over the states
//! reachable from some start states of one layout, actions in index order, with `step_count`
//! zeroed (time is not part of the state). Within one layout only the grid, the pose and the
//! carried object change, so states are told apart by [`state_key`].
//!
//! # Complexity
//! [`layout_classes`]: O(L · g) for L initial states and a generator of g steps.
//! [`explore`]: O(|S| · |A| · c) for |S| reachable states and a step-and-key cost c (grid copy
//! and hash), O(|S|) space.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::ops::ControlFlow;

use num_bigint::BigInt;
use num_rational::BigRational;

use super::Transition;
use crate::envs::grid::{obj, Cell};
use crate::envs::{initial_states, Action, EnvSpec, EnvState};

/// An agent pose: position and direction.
pub type Pose = ((u8, u8), u8);

/// Renames colours in order of first appearance (grid row-major, then the carried object),
/// so colour-equivalent layouts get one key. The renaming is consistent, so every colour
/// comparison the dynamics make (key fits door) is preserved; positions are untouched.
/// Returns the renaming, real colour -> canonical colour (`u8::MAX` for colours not renamed).
fn canonical_colors(s: &mut EnvState) -> [u8; 6] {
    let mut map = [u8::MAX; 6];
    let mut next = 0u8;
    let mut rename = |c: &mut Cell| {
        // Walls, goals and lava have fixed colours that are part of their type.
        if matches!(c.kind, obj::DOOR | obj::KEY | obj::BALL | obj::BOX) {
            let k = c.color as usize;
            if map[k] == u8::MAX {
                map[k] = next;
                next += 1;
            }
            c.color = map[k];
        }
    };
    for c in s.grid.cells.iter_mut() {
        rename(c);
    }
    if let Some(c) = s.carrying.as_mut() {
        rename(c);
    }
    if map[s.target_color as usize] != u8::MAX {
        s.target_color = map[s.target_color as usize];
    }
    map
}

/// Recolours a state of a class's component into the state of one raw layout of that class:
/// the inverse of [`canonical_colors`] (`colors[canonical] = real`) on every recoloured
/// object, grid and carried, and the layout's own target colour.
pub fn real_colors(s: &mut EnvState, colors: &[u8; 6], target_color: u8) {
    let paint = |c: &mut Cell| {
        if matches!(c.kind, obj::DOOR | obj::KEY | obj::BALL | obj::BOX) {
            c.color = colors[c.color as usize];
        }
    };
    for c in s.grid.cells.iter_mut() {
        paint(c);
    }
    if let Some(c) = s.carrying.as_mut() {
        paint(c);
    }
    s.target_color = target_color;
}

/// One initial layout of `reset` as it really is (with its own colours), inside the class
/// that [`layout_classes`] merged it into.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RawLayout {
    /// Index of its class (= its component in [`super::TaskMdp::components`]).
    pub component: usize,
    /// Canonical colour -> this layout's colour (`u8::MAX` where the class uses no such
    /// colour); see [`real_colors`].
    pub colors: [u8; 6],
    /// This layout's target colour (GoToDoor's mission; the state's field elsewhere).
    pub target_color: u8,
    /// Its initial agent poses with their exact probability under `reset` (not conditional
    /// on the layout), sorted by pose.
    pub poses: Vec<(Pose, BigRational)>,
}

/// Adds probability `1 / den` to the exact fraction `e = (numerator, denominator)`.
fn add_inverse(e: &mut (u64, u64), den: u64) {
    if e.1 == den {
        e.0 += 1;
    } else {
        // Through a common denominator (not needed by the five tasks, whose denominators are
        // equal within a class, but kept exact regardless).
        let l = num_integer::lcm(e.1, den);
        e.0 = e.0 * (l / e.1) + l / den;
        e.1 = l;
    }
}

/// Initial agent poses with their probability as `(numerator, denominator)`.
type PoseMap = FxMap<Pose, (u64, u64)>;

/// Pose probabilities as exact rationals, sorted by pose.
fn sorted_poses(m: &PoseMap) -> Vec<(Pose, BigRational)> {
    let mut poses: Vec<(Pose, BigRational)> = m
        .iter()
        .map(|(&pose, &(num, den))| {
            // Reduced in u64: a big-integer gcd per pose was a tenth of the enumeration.
            let g = num_integer::gcd(num, den).max(1);
            (
                pose,
                BigRational::new_raw(BigInt::from(num / g), BigInt::from(den / g)),
            )
        })
        .collect();
    poses.sort_by_key(|a| a.0);
    poses
}

/// One layout (or class of colour-equivalent layouts) with its initial agent poses.
#[derive(Clone, Debug)]
pub struct LayoutClass {
    /// The layout: an initial state with the pose set to `((0, 0), 0)`.
    pub layout: EnvState,
    /// The initial poses, sorted, each with its exact probability under `reset`.
    pub poses: Vec<(Pose, BigRational)>,
    /// How many distinct raw layouts the class merges (1 without colour merging).
    pub merged: usize,
}

impl LayoutClass {
    /// The initial states of the class, in the order of `poses`.
    pub fn starts(&self) -> impl Iterator<Item = EnvState> + '_ {
        self.poses.iter().map(|&((pos, dir), _)| {
            let mut s = self.layout.clone();
            s.agent_pos = pos;
            s.agent_dir = dir;
            s
        })
    }
}

/// The bytes that tell two raw layouts apart (grid and GoToDoor's target), only to count how
/// many layouts a class merges.
fn raw_layout_key(s: &EnvState, out: &mut Vec<u8>) {
    out.clear();
    for c in &s.grid.cells {
        out.extend_from_slice(&c.encode());
    }
    let (t, (x, y)) = (s.target.is_some(), s.target.unwrap_or((0, 0)));
    out.extend_from_slice(&[u8::from(t), x, y, s.target_color]);
}

/// Groups the support of `reset` into layout classes, in order of first appearance, and
/// returns them with the number of initial states. With `merge_colours`, layouts equal up to
/// a consistent renaming of colours form one class (whose layout has the canonical colours).
pub fn layout_classes(spec: EnvSpec, merge_colours: bool) -> (Vec<LayoutClass>, usize) {
    let (classes, n, _) = classes_inner(spec, merge_colours, false);
    (classes, n)
}

/// [`layout_classes`] with colour merging, also listing every raw layout (with its real
/// colours) in order of first appearance: how each class's states look to a user.
pub fn layout_classes_with_raw(spec: EnvSpec) -> (Vec<LayoutClass>, usize, Vec<RawLayout>) {
    classes_inner(spec, true, true)
}

/// Raw layouts keyed by (class, canonical -> real colours, target colour).
type RawIndex = FxMap<(usize, [u8; 6], u8), usize>;

fn classes_inner(
    spec: EnvSpec,
    merge_colours: bool,
    record_raw: bool,
) -> (Vec<LayoutClass>, usize, Vec<RawLayout>) {
    let mut index: FxMap<EnvState, usize> = FxMap::default();
    let mut classes: Vec<LayoutClass> = Vec::new();
    let mut raw_layouts: Vec<FxMap<Vec<u8>, ()>> = Vec::new();
    let mut pose_p: Vec<PoseMap> = Vec::new();
    let mut raw_index: RawIndex = FxMap::default();
    let mut raw_poses: Vec<(usize, [u8; 6], u8, PoseMap)> = Vec::new();
    let mut n = 0usize;
    let mut raw_key = Vec::new();
    let mut last: Option<(EnvState, usize)> = None;
    let mut last_raw: (usize, Vec<u8>) = (usize::MAX, Vec::new());
    initial_states::for_each_initial_state(spec, |init| {
        n += 1;
        // With raw recording the raw layouts are counted exactly below; the key is only
        // needed without it.
        if !record_raw {
            raw_layout_key(&init.state, &mut raw_key);
        }
        let real_target = init.state.target_color;
        let mut key = init.state;
        let map = if merge_colours {
            canonical_colors(&mut key)
        } else {
            [0, 1, 2, 3, 4, 5]
        };
        let pose = (key.agent_pos, key.agent_dir);
        key.agent_pos = (0, 0);
        key.agent_dir = 0;
        key.step_count = 0;
        // The generators draw the agent's pose last (GoToDoor's reference rules: then the
        // target), so most states repeat the last one's layout: an equality test then
        // stands in for a hash look-up.
        let c = match last.as_ref().filter(|(k, _)| *k == key) {
            Some(&(_, c)) => c,
            None => match index.get(&key) {
                Some(&c) => {
                    last = Some((key.clone(), c));
                    c
                }
                None => {
                    index.insert(key.clone(), classes.len());
                    last = Some((key.clone(), classes.len()));
                    classes.push(LayoutClass {
                        layout: key,
                        poses: Vec::new(),
                        merged: 0,
                    });
                    raw_layouts.push(FxMap::default());
                    pose_p.push(PoseMap::default());
                    classes.len() - 1
                }
            },
        };
        // The same raw layout as the last state's (of the same class) is listed already.
        let repeat = last_raw.0 == c && last_raw.1 == raw_key;
        if !record_raw && !repeat {
            if !raw_layouts[c].contains_key(raw_key.as_slice()) {
                raw_layouts[c].insert(raw_key.clone(), ());
            }
            last_raw.0 = c;
            last_raw.1.clone_from(&raw_key);
        }
        add_inverse(
            pose_p[c].entry(pose).or_insert((0, init.denominator)),
            init.denominator,
        );
        if record_raw {
            let mut colors = [u8::MAX; 6];
            for (real, &canon) in map.iter().enumerate() {
                if canon != u8::MAX {
                    colors[canon as usize] = real as u8;
                }
            }
            let r = *raw_index
                .entry((c, colors, real_target))
                .or_insert_with(|| {
                    raw_poses.push((c, colors, real_target, PoseMap::default()));
                    raw_poses.len() - 1
                });
            add_inverse(
                raw_poses[r].3.entry(pose).or_insert((0, init.denominator)),
                init.denominator,
            );
        }
    });
    let mut raw_count = vec![0usize; classes.len()];
    for r in &raw_poses {
        raw_count[r.0] += 1;
    }
    for (c, class) in classes.iter_mut().enumerate() {
        class.merged = if record_raw {
            raw_count[c]
        } else {
            raw_layouts[c].len()
        };
        class.poses = sorted_poses(&pose_p[c]);
    }
    let raws = raw_poses
        .iter()
        .map(|(c, colors, t, poses)| RawLayout {
            component: *c,
            colors: *colors,
            target_color: *t,
            poses: sorted_poses(poses),
        })
        .collect();
    (classes, n, raws)
}

/// What [`explore`] found.
#[derive(Clone, Debug)]
pub struct Explored {
    /// Every state reached, in breadth-first order (ids are indices).
    pub states: Vec<EnvState>,
    /// The id of each start state, in the order given.
    pub start_ids: Vec<u32>,
}

/// Breadth-first search over the states reachable from `starts` (states of one layout):
/// states are expanded in id order, actions in index order, and `edge(from, action, to,
/// new)` is called for every transition, `new` when `to` is a state seen for the first time.
/// The search stops early when `edge` returns [`ControlFlow::Break`].
pub fn explore(
    spec: EnvSpec,
    starts: impl IntoIterator<Item = EnvState>,
    mut edge: impl FnMut(u32, Action, Transition, bool) -> ControlFlow<()>,
) -> Explored {
    let mut seen: FxMap<Vec<u8>, u32> = FxMap::default();
    let mut states: Vec<EnvState> = Vec::new();
    let mut key = Vec::new();
    let mut intern = |s: EnvState, states: &mut Vec<EnvState>, key: &mut Vec<u8>| {
        state_key(&s, key);
        if let Some(&id) = seen.get(key.as_slice()) {
            return (id, false);
        }
        let id = states.len() as u32;
        seen.insert(key.clone(), id);
        states.push(s);
        (id, true)
    };
    let start_ids = starts
        .into_iter()
        .map(|mut s| {
            s.step_count = 0;
            intern(s, &mut states, &mut key).0
        })
        .collect();
    let mut i = 0;
    'search: while i < states.len() {
        for a in Action::ALL {
            let mut s = states[i].clone();
            let out = s.step(spec, a);
            let (t, new) = if out.terminated {
                let t = if out.reward > 0.0 {
                    Transition::Success
                } else {
                    Transition::Failure
                };
                (t, false)
            } else {
                s.step_count = 0;
                let (id, new) = intern(s, &mut states, &mut key);
                (Transition::State(id), new)
            };
            if edge(i as u32, a, t, new).is_break() {
                break 'search;
            }
        }
        i += 1;
    }
    Explored { states, start_ids }
}

/// Calls `f` once for every non-terminal state reachable from every initial state of `spec`,
/// layout by layout (no colour merging), with `step_count` zeroed. A state reachable from two
/// layouts is visited once per layout.
pub fn for_each_reachable_state(spec: EnvSpec, mut f: impl FnMut(&EnvState)) {
    let (classes, _) = layout_classes(spec, false);
    for class in classes {
        let found = explore(spec, class.starts(), |_, _, _, _| ControlFlow::Continue(()));
        found.states.iter().for_each(&mut f);
    }
}

/// The bytes that tell two states of one layout apart: grid, pose, carried object.
pub fn state_key(s: &EnvState, out: &mut Vec<u8>) {
    out.clear();
    for c in &s.grid.cells {
        out.extend_from_slice(&c.encode());
    }
    out.extend_from_slice(&[s.agent_pos.0, s.agent_pos.1, s.agent_dir]);
    match s.carrying {
        Some(c) => out.extend_from_slice(&c.encode()),
        None => out.extend_from_slice(&[0xFF; 3]),
    }
}

/// A HashMap with the Fx hash (rustc's): byte keys of a few hundred bytes hash in a few
/// nanoseconds instead of SipHash's byte-at-a-time cost. Not DoS resistant; the keys are ours.
pub type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// rustc's Fx hash (multiply-rotate over 8-byte words), for [`FxMap`].
#[derive(Default, Clone, Copy)]
pub struct FxHasher(u64);

impl Hasher for FxHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            self.add(u64::from_le_bytes(c.try_into().unwrap()));
        }
        for &b in chunks.remainder() {
            self.add(u64::from(b));
        }
    }
    #[inline]
    fn write_usize(&mut self, n: usize) {
        self.add(n as u64);
    }
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }
}

impl FxHasher {
    #[inline]
    fn add(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}
