//! Enumerates a task's MDP from its exact initial distribution.
//!
//! # Complexity
//! O(L + Σ_c |S_c| · |A| · g) time for L initial states, components of |S_c| states and a
//! step of cost g (grid copy and hash), O(Σ_c |S_c|) space.

use std::collections::HashMap;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::{expert, Component, TaskMdp, Transition};
use crate::envs::grid::{obj, Cell};
use crate::envs::{support, Action, EnvSpec, EnvState};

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
/// that [`build`] merged it into.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RawLayout {
    /// Index of its component in [`TaskMdp::components`].
    pub component: usize,
    /// Canonical colour -> this layout's colour (`u8::MAX` where the class uses no such
    /// colour); see [`real_colors`].
    pub colors: [u8; 6],
    /// This layout's target colour (GoToDoor's mission; the state's field elsewhere).
    pub target_color: u8,
    /// Its initial agent poses with their exact probability under `reset` (not conditional
    /// on the layout): `(pos, dir, p)`, sorted by pose.
    pub poses: Vec<((u8, u8), u8, BigRational)>,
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

/// Initial agent poses `(pos, dir)` with their probability as `(numerator, denominator)`.
type PoseMap = HashMap<((u8, u8), u8), (u64, u64)>;

/// Pose probabilities as sorted exact rationals.
fn sorted_poses(m: &PoseMap) -> Vec<((u8, u8), u8, BigRational)> {
    let mut poses: Vec<_> = m
        .iter()
        .map(|(&(p, d), &(num, den))| {
            (p, d, BigRational::new(BigInt::from(num), BigInt::from(den)))
        })
        .collect();
    poses.sort_by_key(|p| (p.0, p.1));
    poses
}

/// One layout class with its initial agent poses and their probabilities.
struct LayoutClass {
    layout: EnvState,
    poses: Vec<((u8, u8), u8, BigRational)>,
    merged: usize,
}

/// A cheap 64-bit fingerprint of a raw layout, only to count how many layouts a class merges.
fn fingerprint(s: &EnvState) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    s.grid.cells.hash(&mut h);
    (s.target, s.target_color).hash(&mut h);
    h.finish()
}

/// Raw layouts keyed by (class, canonical -> real colours, target colour), with their poses.
type RawIndex = HashMap<(usize, [u8; 6], u8), usize>;

/// Groups the support of `reset` into colour-equivalence classes of layouts; with `raw`, also
/// lists every raw layout in order of first appearance.
fn layout_classes(spec: EnvSpec, raw: bool) -> (Vec<LayoutClass>, usize, Vec<RawLayout>) {
    let mut index: HashMap<EnvState, usize> = HashMap::new();
    let mut classes: Vec<LayoutClass> = Vec::new();
    let mut raw_layouts: Vec<std::collections::HashSet<u64>> = Vec::new();
    // Per class: pose -> probability as (numerator, denominator).
    let mut pose_p: Vec<PoseMap> = Vec::new();
    let mut raw_index: RawIndex = HashMap::new();
    let mut raw_poses: Vec<(usize, [u8; 6], u8, PoseMap)> = Vec::new();
    let mut n = 0usize;
    support::for_each_initial_state(spec, |init| {
        n += 1;
        let print = fingerprint(&init.state);
        let real_target = init.state.target_color;
        let mut key = init.state;
        let map = canonical_colors(&mut key);
        let pose = (key.agent_pos, key.agent_dir);
        key.agent_pos = (0, 0);
        key.agent_dir = 0;
        let c = match index.get(&key) {
            Some(&c) => c,
            None => {
                index.insert(key.clone(), classes.len());
                classes.push(LayoutClass {
                    layout: key,
                    poses: Vec::new(),
                    merged: 0,
                });
                raw_layouts.push(Default::default());
                pose_p.push(HashMap::new());
                classes.len() - 1
            }
        };
        raw_layouts[c].insert(print);
        add_inverse(
            pose_p[c].entry(pose).or_insert((0, init.denominator)),
            init.denominator,
        );
        if raw {
            let mut colors = [u8::MAX; 6];
            for (real, &canon) in map.iter().enumerate() {
                if canon != u8::MAX {
                    colors[canon as usize] = real as u8;
                }
            }
            let r = *raw_index
                .entry((c, colors, real_target))
                .or_insert_with(|| {
                    raw_poses.push((c, colors, real_target, HashMap::new()));
                    raw_poses.len() - 1
                });
            add_inverse(
                raw_poses[r].3.entry(pose).or_insert((0, init.denominator)),
                init.denominator,
            );
        }
    });
    for (c, class) in classes.iter_mut().enumerate() {
        class.merged = raw_layouts[c].len();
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

/// Breadth-first enumeration of one layout class.
fn build_component(spec: EnvSpec, class: LayoutClass) -> Component {
    let mut ids: HashMap<EnvState, u32> = HashMap::new();
    let mut states: Vec<EnvState> = Vec::new();
    let mut initial = Vec::new();
    for (pos, dir, p) in class.poses {
        let mut s = class.layout.clone();
        s.agent_pos = pos;
        s.agent_dir = dir;
        let id = *ids.entry(s.clone()).or_insert_with(|| {
            states.push(s);
            states.len() as u32 - 1
        });
        initial.push((id, p));
    }
    let mut next = Vec::new();
    let mut i = 0;
    while i < states.len() {
        for a in Action::ALL {
            let mut s = states[i].clone();
            let out = s.step(spec, a);
            s.step_count = 0;
            let t = if out.terminated {
                if out.reward > 0.0 {
                    Transition::Success
                } else {
                    Transition::Failure
                }
            } else {
                let id = match ids.get(&s) {
                    Some(&id) => id,
                    None => {
                        let id = states.len() as u32;
                        ids.insert(s.clone(), id);
                        states.push(s);
                        id
                    }
                };
                Transition::State(id)
            };
            next.push(t);
        }
        i += 1;
    }
    let (dist, shortest) = expert::shortest_paths(states.len(), &next);
    Component {
        states,
        next,
        initial,
        dist,
        shortest,
        merged_layouts: class.merged,
    }
}

/// Builds the task's MDP: every state reachable from its exact initial distribution, one
/// component per colour-equivalence class of initial layouts, built in parallel.
pub fn build(spec: EnvSpec) -> TaskMdp {
    build_inner(spec, false).0
}

/// [`build`], also returning every raw initial layout (in order of first appearance in the
/// support enumeration), which says how each component's states look with their real colours.
pub fn build_with_layouts(spec: EnvSpec) -> (TaskMdp, Vec<RawLayout>) {
    build_inner(spec, true)
}

fn build_inner(spec: EnvSpec, raw: bool) -> (TaskMdp, Vec<RawLayout>) {
    let (classes, initial_states, raws) = layout_classes(spec, raw);
    let components: Vec<Component> = classes
        .into_par_iter()
        .map(|c| build_component(spec, c))
        .collect();
    debug_assert!({
        let total: BigRational = components
            .iter()
            .flat_map(|c| c.initial.iter().map(|(_, p)| p.clone()))
            .sum();
        total == BigRational::from_integer(1.into()) || total.is_zero()
    });
    let mdp = TaskMdp {
        spec,
        components,
        initial_states,
    };
    (mdp, raws)
}
