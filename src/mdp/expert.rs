//! The exact expert: shortest paths to success.
//!
//! The env pays `1 - 0.9 t / T` on success at step t, so the env-optimal behaviour from a
//! state is a shortest path to a success transition; every action on some shortest path is
//! optimal for the env reward. Backward breadth-first search over the reversed transition
//! graph gives the distances.
//!
//! # Complexity
//! O(|S| · |A|) time and space.

use std::collections::VecDeque;

use super::Transition;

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
