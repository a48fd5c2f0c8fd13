//! Enumerates a task's MDP from its exact initial distribution, one component per
//! colour-equivalence class of layouts ([`super::reachable`] does the enumeration).
//!
//! # Complexity
//! O(L + Σ_c |S_c| · |A| · g) time for L initial states, components of |S_c| states and a
//! step of cost g (grid copy and hash), O(Σ_c |S_c|) space.

use std::ops::ControlFlow;

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::reachable::{self, LayoutClass, RawLayout};
use super::{expert, Component, TaskMdp};
use crate::envs::EnvSpec;

/// Breadth-first enumeration of one layout class.
fn build_component(spec: EnvSpec, class: LayoutClass) -> Component {
    let mut next = Vec::new();
    let found = reachable::explore(spec, class.starts(), |_, _, t, _| {
        next.push(t);
        ControlFlow::Continue(())
    });
    let initial = found
        .start_ids
        .iter()
        .zip(&class.poses)
        .map(|(&id, (_, p))| (id, p.clone()))
        .collect();
    let states = found.states;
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
    let (classes, initial_states) = reachable::layout_classes(spec, true);
    assemble(spec, classes, initial_states)
}

/// [`build`], also returning every raw initial layout (in order of first appearance in the
/// support enumeration), which says how each component's states look with their real colours.
pub fn build_with_layouts(spec: EnvSpec) -> (TaskMdp, Vec<RawLayout>) {
    let (classes, initial_states, raws) = reachable::layout_classes_with_raw(spec);
    (assemble(spec, classes, initial_states), raws)
}

fn assemble(spec: EnvSpec, classes: Vec<LayoutClass>, initial_states: usize) -> TaskMdp {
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
