//! Shared helpers of the integration tests: proptest config, MDP strategies, synthetic worlds.
#![allow(dead_code)]

use std::collections::VecDeque;

use num_rational::BigRational;
use num_traits::Zero;
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, FileFailurePersistence};
use rewardbias::gail::GailConfig;
use rewardbias::mdp::pairs::Pairs;
use rewardbias::rewards::{RewardFn, RewardPair};
use rewardbias::solve::{DetMdp, Next, TerminalKind};

/// The shared proptest configuration: 64 cases, regressions in `tests/all/<suite>.regressions`.
pub fn prop_config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        cases: 64,
        ..ProptestConfig::default()
    }
}

/// The shared proptest configuration with a given number of cases.
pub fn prop_config_with(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        ..prop_config()
    }
}

pub use rewardbias::rational::q;

/// Random valid DetMdps with `1..=max_s` states, `1..=max_a` actions and rewards in
/// `{-2, -1, -1/2, 0, 1/3, 1, 2}`, built (not filtered) from drawn indices.
pub fn arb_mdp(max_s: usize, max_a: usize) -> impl Strategy<Value = DetMdp> {
    (1..=max_s, 1..=max_a).prop_flat_map(|(n, a)| {
        let pairs = n * a;
        // Successor code: 0..n is a state, n..n+3 a terminal kind.
        (
            Just((n, a)),
            proptest::collection::vec(0..n + 3, pairs),
            proptest::collection::vec(0u16..7, pairs),
            proptest::collection::vec(0u8..(1u16 << a).min(255) as u8, n),
        )
            .prop_map(|((n, a), succ, reward, expert)| DetMdp {
                n_states: n,
                n_actions: a,
                next: succ
                    .into_iter()
                    .map(|c| {
                        if c < n {
                            Next::State(c as u32)
                        } else {
                            Next::Terminal(TerminalKind::ALL[c - n])
                        }
                    })
                    .collect(),
                reward,
                reward_values: vec![
                    q(-2, 1),
                    q(-1, 1),
                    q(-1, 2),
                    q(0, 1),
                    q(1, 3),
                    q(1, 1),
                    q(2, 1),
                ],
                expert,
            })
    })
}

/// Rewrites `mdp`'s rewards as the oracle discriminator of `rf` at scale 1: the expert
/// reward on the `expert` mask's actions, the other reward elsewhere.
pub fn with_oracle(mdp: &DetMdp, rf: RewardFn) -> DetMdp {
    let pair = rf.oracle(&q(1, 1)).expect("finite oracle");
    let mut m = mdp.clone();
    m.reward_values = vec![pair.other, pair.expert];
    m.reward = (0..m.n_states * m.n_actions)
        .map(|i| ((mdp.expert[i / m.n_actions] >> (i % m.n_actions)) & 1) as u16)
        .collect();
    m
}

/// How the non-expert action of [`corridor`] behaves.
#[derive(Clone, Copy, Debug)]
pub enum Detour {
    /// Stay in place.
    Stay,
    /// Step back one state (state 0 stays).
    Back,
}

/// The paper's "expert path of length p": states `0..p`, action 0 (expert) moves forward and
/// the last one reaches success; action 1 (non-expert) stays or steps back. Rewards are
/// placeholders; use [`with_oracle`].
pub fn corridor(p: usize, detour: Detour) -> DetMdp {
    let mut next = Vec::new();
    for s in 0..p {
        next.push(if s + 1 == p {
            Next::Terminal(TerminalKind::Success)
        } else {
            Next::State(s as u32 + 1)
        });
        next.push(match detour {
            Detour::Stay => Next::State(s as u32),
            Detour::Back => Next::State(s.saturating_sub(1) as u32),
        });
    }
    DetMdp {
        n_states: p,
        n_actions: 2,
        next,
        reward: vec![0; 2 * p],
        reward_values: vec![q(0, 1)],
        expert: vec![1; p],
    }
}

/// A MiniGrid-like open room `w x h` with 4 headings and 7 actions (left, right, forward, and
/// four no-ops), goal in the bottom-right corner (entering it is success), lava on every
/// `lava_every`-th interior cell of the middle row (entering it is failure; 0 = none). The
/// expert mask marks every shortest-path action to the goal (`all = true`) or the lowest one.
pub fn grid_world(w: usize, h: usize, lava_every: usize, all: bool) -> DetMdp {
    const DIRS: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
    let goal = (w as i64 - 1, h as i64 - 1);
    let lava = |x: i64, y: i64| lava_every > 0 && y == h as i64 / 2 && x % lava_every as i64 == 1;
    let id = |x: i64, y: i64, d: usize| ((y as usize * w + x as usize) * 4 + d) as u32;
    let n = w * h * 4;
    let mut next = vec![Next::Terminal(TerminalKind::Timeout); n * 7];
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            for d in 0..4 {
                let s = id(x, y, d) as usize;
                next[s * 7] = Next::State(id(x, y, (d + 3) % 4));
                next[s * 7 + 1] = Next::State(id(x, y, (d + 1) % 4));
                let (nx, ny) = (x + DIRS[d].0, y + DIRS[d].1);
                next[s * 7 + 2] = if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    Next::State(s as u32)
                } else if (nx, ny) == goal {
                    Next::Terminal(TerminalKind::Success)
                } else if lava(nx, ny) {
                    Next::Terminal(TerminalKind::Failure)
                } else {
                    Next::State(id(nx, ny, d))
                };
                for a in 3..7 {
                    next[s * 7 + a] = Next::State(s as u32);
                }
            }
        }
    }
    let mut m = DetMdp {
        n_states: n,
        n_actions: 7,
        next,
        reward: vec![0; n * 7],
        reward_values: vec![q(0, 1)],
        expert: vec![0; n],
    };
    m.expert = shortest_path_expert(&m, all);
    m
}

/// Expert mask: actions on a shortest path to success (all of them, or the lowest-index one).
pub fn shortest_path_expert(m: &DetMdp, all: bool) -> Vec<u8> {
    let n = m.n_states;
    let mut preds: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut dist = vec![u32::MAX; n];
    let mut queue = VecDeque::new();
    for s in 0..n {
        for a in 0..m.n_actions {
            match m.next(s, a) {
                Next::State(t) => preds[t as usize].push(s as u32),
                Next::Terminal(TerminalKind::Success) => {
                    if dist[s] == u32::MAX {
                        dist[s] = 1;
                        queue.push_back(s);
                    }
                }
                _ => {}
            }
        }
    }
    while let Some(t) = queue.pop_front() {
        for &p in &preds[t] {
            if dist[p as usize] == u32::MAX {
                dist[p as usize] = dist[t] + 1;
                queue.push_back(p as usize);
            }
        }
    }
    (0..n)
        .map(|s| {
            let mut mask = 0u8;
            for a in 0..m.n_actions {
                let d = match m.next(s, a) {
                    Next::State(t) => dist[t as usize].saturating_add(1),
                    Next::Terminal(TerminalKind::Success) => 1,
                    _ => u32::MAX,
                };
                if dist[s] != u32::MAX && d == dist[s] && (all || mask == 0) {
                    mask |= 1 << a;
                }
            }
            mask
        })
        .collect()
}

/// A per-pair table (`verify --reward-table`) of the oracle discriminator: one JSONL line per
/// pair, `expert` on the oracle's expert action, `other` elsewhere.
pub fn oracle_table(pairs: &Pairs, expert: &str, other: &str) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    for s in 0..pairs.n_states() as u32 {
        let e = pairs.first_expert(s);
        for a in 0..7 {
            let v = if e == Some(a) { expert } else { other };
            writeln!(t, "{{\"id\":{},\"value\":{v}}}", Pairs::pair_id(s, a)).unwrap();
        }
    }
    t
}

/// `d` with the oracle's two rewards (index 0: non-expert, 1: expert).
pub fn with_pair(d: &DetMdp, pair: &RewardPair<BigRational>) -> DetMdp {
    let mut d = d.clone();
    d.reward_values = vec![pair.other.clone(), pair.expert.clone()];
    d
}

/// Every reward row with a finite oracle reward at R = 1, with its absorbing-state reward per
/// step (the expert reward for DAC, else 0).
pub fn oracle_rows() -> Vec<(RewardFn, RewardPair<BigRational>, BigRational)> {
    let one = BigRational::from_integer(1.into());
    RewardFn::all()
        .iter()
        .filter_map(|&row| {
            let pair = row.oracle(&one).ok()?;
            let absorbing = if row == RewardFn::Dac {
                pair.expert.clone()
            } else {
                BigRational::zero()
            };
            Some((row, pair, absorbing))
        })
        .collect()
}

/// A learner configuration small enough for a test: `updates` PPO updates of 2 envs x 64
/// steps, a small discriminator batch, two checkpoints.
pub fn tiny_config(updates: u64) -> GailConfig {
    GailConfig {
        frames: updates * 2 * 64,
        num_envs: 2,
        num_steps: 64,
        num_minibatches: 4,
        update_epochs: 2,
        disc_steps: 2,
        disc_batch_size: 32,
        checkpoints: 2,
        ..GailConfig::default()
    }
}

/// A three-state stochastic MDP file, shared by the file-MDP suites. s0: `safe` -> s1, `risky`
/// -> success or failure (1/2 each); s1: success 2/3 or back to s0 1/3, or -> s2; s2: failure,
/// or a self-loop.
pub const THREE_MDP: &str = r#"{"format": "rewardbias-mdp/1", "name": "three",
 "actions": ["safe", "risky"],
 "initial": [[0, "1"]],
 "next": [
  [1, [["success", "1/2"], ["failure", "1/2"]]],
  [[["success", "2/3"], [0, "1/3"]], 2],
  ["failure", 2]
 ]}"#;

/// `f`'s result computed on a fresh rayon pool of `threads` threads (the determinism tests run
/// the same work at several thread counts and compare).
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}
