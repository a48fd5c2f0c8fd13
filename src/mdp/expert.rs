//! The exact expert: shortest paths to success.
//!
//! The env pays `1 - 0.9 t / T` on success at step t, so the env-optimal behaviour from a
//! state is a shortest path to a success transition; every action on some shortest path is
//! optimal for the env reward. Backward breadth-first search over the reversed transition
//! graph gives the distances. [`shortest_actions`] plans one episode from any state (forward
//! search, same tie-break as the lowest set bit of [`super::Component::shortest`]), and
//! [`expert_episode`] plays it from a seeded layout: the demonstrations of the learner.
//!
//! # Complexity
//! O(|S| · |A|) time and space.

use std::collections::VecDeque;
use std::ops::ControlFlow;

use super::{reachable, Transition};
use crate::envs::{Action, Env, EnvSpec, EnvState};

/// Distances to success and, per state, the bitmask of actions on a shortest path.
pub fn shortest_paths(n: usize, next: &[Transition]) -> (Vec<u32>, Vec<u8>) {
    let mut dist = vec![u32::MAX; n];
    let mut rev_start = vec![0u32; n + 1];
    for t in next {
        if let Transition::State(j) = t {
            rev_start[*j as usize + 1] += 1;
        }
    }
    for i in 0..n {
        rev_start[i + 1] += rev_start[i];
    }
    let mut fill = rev_start.clone();
    let mut rev = vec![0u32; rev_start[n] as usize];
    let mut queue = VecDeque::new();
    for (k, t) in next.iter().enumerate() {
        let s = k / 7;
        match t {
            Transition::State(j) => {
                rev[fill[*j as usize] as usize] = s as u32;
                fill[*j as usize] += 1;
            }
            Transition::Success => {
                if dist[s] == u32::MAX {
                    dist[s] = 1;
                    queue.push_back(s);
                }
            }
            Transition::Failure => {}
        }
    }
    while let Some(j) = queue.pop_front() {
        for &s in &rev[rev_start[j] as usize..rev_start[j + 1] as usize] {
            if dist[s as usize] == u32::MAX {
                dist[s as usize] = dist[j] + 1;
                queue.push_back(s as usize);
            }
        }
    }
    let mask = (0..n)
        .map(|s| {
            let mut m = 0u8;
            for a in 0..7 {
                let on_path = match next[s * 7 + a] {
                    Transition::Success => dist[s] == 1,
                    Transition::State(j) => dist[s] != u32::MAX && dist[j as usize] == dist[s] - 1,
                    Transition::Failure => false,
                };
                if on_path {
                    m |= 1 << a;
                }
            }
            m
        })
        .collect();
    (dist, mask)
}

/// The exact expert of one episode: the shortest path to success from `start`, with the
/// `--expert first` tie-break (at every state, the lowest-index action among the optimal
/// ones), or `None` when success is unreachable.
///
/// The env pays `1 - 0.9 t / T` on success at step t, so maximising the env reward is
/// reaching success in the fewest steps. Among the shortest paths this returns the
/// lexicographically smallest action sequence, which is exactly the path of the policy
/// "take the lowest-index action `a` with `dist(next(s, a)) = dist(s) - 1`" (the lowest set
/// bit of [`super::Component::shortest`]), because that greedy choice is lexicographic
/// minimisation one step at a time.
///
/// Method: breadth-first search ([`reachable::explore`]) forward from `start` over the states
/// reachable in its layout,
/// expanding each state's actions in index order and stopping at the first success
/// transition. Nodes of each BFS level are dequeued in lexicographic order of their smallest
/// path (by induction: level k+1 is discovered from level k in order, actions in order), so
/// the first success found is at the smallest depth and, among those, lexicographically
/// smallest. States are compared with `step_count` zeroed (time is not part of the state, as
/// in [`super::builder`]); the path is shorter than any of the five tasks' `max_steps`.
///
/// # Complexity
/// O(|S_reach| · |A|) steps and hashes of the layout's reachable states, in the worst case.
pub fn shortest_actions(spec: EnvSpec, start: &EnvState) -> Option<Vec<Action>> {
    // parent[i] = (predecessor id, action index); the root's entry is unused.
    let mut parent: Vec<(u32, u8)> = vec![(u32::MAX, 0)];
    let mut last = None;
    reachable::explore(spec, [start.clone()], |from, a, t, new| match t {
        Transition::Success => {
            last = Some((from, a as u8));
            ControlFlow::Break(())
        }
        Transition::State(_) if new => {
            parent.push((from, a as u8));
            ControlFlow::Continue(())
        }
        _ => ControlFlow::Continue(()),
    });
    let (mut i, last) = last?;
    let mut rev = vec![last];
    while i != 0 {
        let (p, a) = parent[i as usize];
        rev.push(a);
        i = p;
    }
    rev.reverse();
    Some(
        rev.into_iter()
            .map(|a| Action::from_index(a).expect("an action index below 7"))
            .collect(),
    )
}

/// One expert episode played from `reset(seed)` by [`shortest_actions`]: the actions and
/// the env reward of the last step (positive: every expert episode succeeds), or `None` when
/// success is unreachable from that layout (never the case in the five tasks).
pub fn expert_episode(spec: EnvSpec, seed: u64) -> Option<(EnvState, Vec<Action>, f64)> {
    let mut env = Env::new(spec);
    env.reset(Some(seed));
    let start = env.state.clone();
    let actions = shortest_actions(spec, &start)?;
    let mut reward = 0.0;
    for (t, &a) in actions.iter().enumerate() {
        let out = env.step(a);
        reward = out.reward;
        let last = t + 1 == actions.len();
        debug_assert_eq!(
            out.terminated, last,
            "the plan terminates exactly at its end"
        );
        if out.truncated && !last {
            return None;
        }
    }
    (reward > 0.0).then_some((start, actions, reward))
}
