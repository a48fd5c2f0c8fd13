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
fn canonical_colors(s: &mut EnvState) {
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

/// Groups the support of `reset` into colour-equivalence classes of layouts.
fn layout_classes(spec: EnvSpec) -> (Vec<LayoutClass>, usize) {
    let mut index: HashMap<EnvState, usize> = HashMap::new();
    let mut classes: Vec<LayoutClass> = Vec::new();
    let mut raw_layouts: Vec<std::collections::HashSet<u64>> = Vec::new();
    // Per class: pose -> probability as (numerator, denominator).
    let mut pose_p: Vec<HashMap<((u8, u8), u8), (u64, u64)>> = Vec::new();
    let mut n = 0usize;
    support::for_each_initial_state(spec, |init| {
        n += 1;
        let raw = fingerprint(&init.state);
        let mut key = init.state;
        canonical_colors(&mut key);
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
        raw_layouts[c].insert(raw);
        let e = pose_p[c].entry(pose).or_insert((0, init.denominator));
        if e.1 == init.denominator {
            e.0 += 1;
        } else {
            // Exact addition through a common denominator (not needed by the five tasks,
            // whose denominators are equal within a class, but kept exact regardless).
            let l = num_integer::lcm(e.1, init.denominator);
            e.0 = e.0 * (l / e.1) + l / init.denominator;
            e.1 = l;
        }
    });
    for (c, class) in classes.iter_mut().enumerate() {
        class.merged = raw_layouts[c].len();
        let mut poses: Vec<_> = pose_p[c]
            .iter()
            .map(|(&(p, d), &(num, den))| {
                (p, d, BigRational::new(BigInt::from(num), BigInt::from(den)))
            })
            .collect();
        poses.sort_by(|a, b| (a.0, a.1).cmp(&(b.0, b.1)));
        class.poses = poses;
    }
    (classes, n)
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
    let (classes, initial_states) = layout_classes(spec);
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
    TaskMdp {
        spec,
        components,
        initial_states,
    }
}
