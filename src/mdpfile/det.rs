//! A deterministic file as `verify`'s solver inputs: one [`DetMdp`] per independent component
//! (the file's `components` blocks, or its weakly connected components ordered by their
//! lowest state), with the expert's actions marked as [`crate::verify::prepare`] marks a
//! task's. Components without an initial state contribute nothing and are left out.
//!
//! States with fewer actions than the most any state has are padded with copies of their
//! action 0 (same successor, same reward): a copy is optimal exactly when action 0 is and
//! leads to the same place, so no success range, outcome or value changes, and the canonical
//! (lowest-index) optimal policy never takes it.
//!
//! The default expert is the shortest paths to success (backward breadth-first search), the
//! `--expert first`/`all` tie-breaks of `verify`.
//!
//! # Complexity
//! O(|S| · |A|) time and space (union-find with path halving for the components).

use std::collections::VecDeque;

use num_rational::BigRational;
use num_traits::Zero;

use super::{Expert, FileMdp, Step, Target};
use crate::solve::{DetMdp, Next, TerminalKind};
use crate::verify::{Discriminator, ExpertMode, Solvable};

/// A deterministic file, ready for the rows (see the module docs).
pub struct DetFile {
    /// The file.
    pub mdp: FileMdp,
    /// One solver input per component.
    pub dets: Vec<DetMdp>,
    /// Per component, its initial states (local ids) with their probabilities.
    pub initial: Vec<Vec<(u32, BigRational)>>,
    /// Per component, local id -> file state index.
    pub global: Vec<Vec<u32>>,
}

impl Solvable for DetFile {
    fn dets(&self) -> &[DetMdp] {
        &self.dets
    }
    fn initial(&self, c: usize) -> &[(u32, BigRational)] {
        &self.initial[c]
    }
    fn state_label(&self, c: usize, s: usize) -> serde_json::Value {
        self.mdp.label(self.global[c][s] as usize)
    }
    fn action_names(&self, actions: &[u8]) -> Vec<String> {
        actions
            .iter()
            .map(|&a| self.mdp.action_name(a as usize))
            .collect()
    }
}

fn det_target(m: &FileMdp, s: usize, a: usize) -> Target {
    match m.step(s, a) {
        Step::Det(t) => *t,
        Step::Stoch { .. } => unreachable!("a deterministic file"),
    }
}

/// Bitmask of the actions on a shortest path to success, per state (0: unreachable).
pub fn shortest_masks(m: &FileMdp) -> Vec<u8> {
    let n = m.n_states();
    let mut rev: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut dist = vec![u32::MAX; n];
    let mut queue = VecDeque::new();
    for s in 0..n {
        for a in 0..m.n_actions(s) {
            match det_target(m, s, a) {
                Target::State(j) => rev[j as usize].push(s as u32),
                Target::Success if dist[s] == u32::MAX => {
                    dist[s] = 1;
                    queue.push_back(s);
                }
                _ => {}
            }
        }
    }
    while let Some(j) = queue.pop_front() {
        for &s in &rev[j] {
            if dist[s as usize] == u32::MAX {
                dist[s as usize] = dist[j] + 1;
                queue.push_back(s as usize);
            }
        }
    }
    (0..n)
        .map(|s| {
            (0..m.n_actions(s)).fold(0u8, |mask, a| {
                let on = match det_target(m, s, a) {
                    Target::Success => dist[s] == 1,
                    Target::State(j) => dist[s] != u32::MAX && dist[j as usize] == dist[s] - 1,
                    Target::Failure => false,
                };
                mask | (on as u8) << a
            })
        })
        .collect()
}

/// The expert's action sets per state as the file gives them (a policy, or the pairs of its
/// demonstrations), `None` for the default expert (deterministic and stochastic files alike).
pub(super) fn given_masks(m: &FileMdp) -> Option<Vec<u8>> {
    match &m.expert {
        Expert::Default => None,
        Expert::Policy(p) => Some(p.clone()),
        Expert::Demonstrations(d) => {
            let mut mask = vec![0u8; m.n_states()];
            for &(s, a) in d {
                mask[s as usize] |= 1 << a;
            }
            Some(mask)
        }
    }
}

/// The lowest action of each set (`--expert first`; an empty set stays empty).
pub(super) fn first_actions(full: &[u8]) -> Vec<u8> {
    full.iter()
        .map(|&x| if x == 0 { 0 } else { 1 << x.trailing_zeros() })
        .collect()
}

/// The expert's action sets per state, under `mode`, and a check that its first-action
/// policy reaches success from every initial state.
///
/// # Errors
/// An initial state from which the expert does not reach success, naming the state where it
/// goes wrong and the fix.
pub fn expert_masks(m: &FileMdp, mode: ExpertMode) -> Result<Vec<u8>, String> {
    let full = given_masks(m).unwrap_or_else(|| shortest_masks(m));
    let first = first_actions(&full);
    for (s0, _) in &m.initial {
        let mut s = *s0 as usize;
        for _ in 0..=m.n_states() {
            if first[s] == 0 {
                return Err(match m.expert {
                    Expert::Default => format!(
                        "field `initial`: success is unreachable from initial state {s0}: drop it from `initial`, or make success reachable from it"
                    ),
                    _ => format!(
                        "field `expert`: the expert has no action at state {s}, on its way from initial state {s0}: give it one that leads to success"
                    ),
                });
            }
            match det_target(m, s, first[s].trailing_zeros() as usize) {
                Target::Success => break,
                Target::Failure => {
                    return Err(format!(
                        "field `expert`: the expert never reaches success from initial state {s0}: its action at state {s} fails; give it one that leads to success"
                    ))
                }
                Target::State(j) => s = j as usize,
            }
        }
        if !matches!(
            det_target(m, s, first[s].trailing_zeros() as usize),
            Target::Success
        ) {
            return Err(format!(
                "field `expert`: the expert never reaches success from initial state {s0}: it loops through state {s}; give it actions that lead to success"
            ));
        }
    }
    Ok(match mode {
        ExpertMode::All => full,
        ExpertMode::First => first,
    })
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

/// Component of each state (ids in order of each component's lowest state).
fn component_ids(m: &FileMdp) -> (Vec<u32>, usize) {
    component_ids_of(m.n_states(), m.components.as_deref(), |s, edge| {
        for a in 0..m.n_actions(s) {
            if let Target::State(j) = det_target(m, s, a) {
                edge(j);
            }
        }
    })
}

/// Component id of each of `n` states: the file's `components` blocks when it gives them,
/// else the weakly connected components of the graph whose edges out of `s` are the states
/// `successors(s, edge)` passes to `edge` (union-find; ids in order of each component's lowest
/// state). Deterministic and stochastic files alike.
pub(super) fn component_ids_of(
    n: usize,
    blocks: Option<&[usize]>,
    mut successors: impl FnMut(usize, &mut dyn FnMut(u32)),
) -> (Vec<u32>, usize) {
    if let Some(sizes) = blocks {
        let mut id = Vec::with_capacity(n);
        for (c, &len) in sizes.iter().enumerate() {
            id.extend(std::iter::repeat(c as u32).take(len));
        }
        return (id, sizes.len());
    }
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for s in 0..n {
        successors(s, &mut |j| {
            let (x, y) = (find(&mut parent, s as u32), find(&mut parent, j));
            if x != y {
                // The lower root stays: a component's root is its lowest state.
                let (lo, hi) = if x < y { (x, y) } else { (y, x) };
                parent[hi as usize] = lo;
            }
        });
    }
    let mut id = vec![u32::MAX; n];
    let mut count = 0;
    for s in 0..n {
        let r = find(&mut parent, s as u32) as usize;
        if id[r] == u32::MAX {
            id[r] = count;
            count += 1;
        }
        id[s] = id[r];
    }
    (id, count as usize)
}

/// The solver inputs of a deterministic file under the oracle's `mode` and `disc`.
///
/// # Errors
/// The expert does not reach success (see [`expert_masks`]).
pub fn prepare(m: FileMdp, mode: ExpertMode, disc: Discriminator) -> Result<DetFile, String> {
    let expert = expert_masks(&m, mode)?;
    let (comp, count) = component_ids(&m);
    let n = m.n_states();
    let mut global: Vec<Vec<u32>> = vec![Vec::new(); count];
    let mut local = vec![0u32; n];
    for s in 0..n {
        let g = &mut global[comp[s] as usize];
        local[s] = g.len() as u32;
        g.push(s as u32);
    }
    let mut initial: Vec<Vec<(u32, BigRational)>> = vec![Vec::new(); count];
    for (s, p) in &m.initial {
        initial[comp[*s as usize] as usize].push((local[*s as usize], p.clone()));
    }
    let paid = match disc {
        // The equilibrium's D = 1/2 region is the occupancy support.
        Discriminator::Occupancy | Discriminator::Equilibrium => visited(&m, &expert),
        _ => vec![true; n],
    };
    let width = m.max_actions();
    let keep: Vec<usize> = (0..count).filter(|&c| !initial[c].is_empty()).collect();
    let dets = keep
        .iter()
        .map(|&c| {
            let states = &global[c];
            let mut next = Vec::with_capacity(states.len() * width);
            let mut reward = Vec::with_capacity(states.len() * width);
            let mut ex = Vec::with_capacity(states.len());
            for &g in states {
                let g = g as usize;
                for a in 0..width {
                    // Padding: a copy of action 0 (see the module docs).
                    let b = if a < m.n_actions(g) { a } else { 0 };
                    next.push(match det_target(&m, g, b) {
                        Target::State(j) => Next::State(local[j as usize]),
                        Target::Success => Next::Terminal(TerminalKind::Success),
                        Target::Failure => Next::Terminal(TerminalKind::Failure),
                    });
                    reward.push((paid[g] && expert[g] >> b & 1 == 1) as u16);
                }
                ex.push(expert[g]);
            }
            DetMdp {
                n_states: states.len(),
                n_actions: width,
                next,
                reward,
                reward_values: vec![BigRational::zero(), BigRational::zero()],
                expert: ex,
            }
        })
        .collect();
    let initial = keep
        .iter()
        .map(|&c| std::mem::take(&mut initial[c]))
        .collect();
    let global = keep
        .iter()
        .map(|&c| std::mem::take(&mut global[c]))
        .collect();
    Ok(DetFile {
        mdp: m,
        dets,
        initial,
        global,
    })
}

/// The states the expert's trajectories visit from the initial states (breadth first along
/// its actions): the occupancy discriminator pays only their expert pairs.
fn visited(m: &FileMdp, expert: &[u8]) -> Vec<bool> {
    let mut seen = vec![false; m.n_states()];
    let mut queue: VecDeque<usize> = VecDeque::new();
    for (s, _) in &m.initial {
        if !seen[*s as usize] {
            seen[*s as usize] = true;
            queue.push_back(*s as usize);
        }
    }
    while let Some(s) = queue.pop_front() {
        for a in 0..m.n_actions(s) {
            if expert[s] >> a & 1 == 1 {
                if let Target::State(j) = det_target(m, s, a) {
                    if !seen[j as usize] {
                        seen[j as usize] = true;
                        queue.push_back(j as usize);
                    }
                }
            }
        }
    }
    seen
}
