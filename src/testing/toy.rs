//! A tiny grid env for tests and throughput measurements, with MiniGrid-sized feature
//! vectors, while the real MiniGrid envs live elsewhere.
//!
//! Width x height cells; goal at the top-right cell (x = w-1, y = 0), lava at the top-left
//! cell (0, 0). Actions: 0 left, 1 right, 2 up, 3 down, 4-6 do nothing (MiniGrid has 7
//! actions, several of which are no-ops in most states). Moving into the border stays.
//! Reaching the goal pays 1 - 0.9 * t / max_steps and terminates; lava terminates with 0;
//! `max_steps` truncates. Starts uniformly on the other cells (layout drawn from the seed).
//!
//! Features: a one-hot of the agent's cell, plus `filler_active` pseudo-random "distractor"
//! features (one per block of `filler_block` indices, chosen by hashing the cell) to mimic
//! the ~40-200 active features of the real observation.

use crate::gail::{Demos, LearnEnv};

/// See the module docs.
#[derive(Clone, Debug)]
pub struct ToyGrid {
    width: u32,
    height: u32,
    max_steps: u32,
    filler_active: u32,
    filler_block: u32,
    /// Feature list of each cell, computed once so stepping costs no hashing.
    cell_features: Vec<Vec<u32>>,
    pos: (u32, u32),
    steps: u32,
}

impl ToyGrid {
    /// A `width` x `height` grid (width >= 2) with `filler_active` distractor features, each
    /// drawn from its own block of `filler_block` indices.
    pub fn new(
        width: u32,
        height: u32,
        max_steps: u32,
        filler_active: u32,
        filler_block: u32,
    ) -> Self {
        assert!(width >= 2 && width * height >= 3 && (filler_active == 0 || filler_block >= 1));
        let mut g = Self {
            width,
            height,
            max_steps,
            filler_active,
            filler_block,
            cell_features: Vec::new(),
            pos: (1, 0),
            steps: 0,
        };
        g.cell_features = (0..width * height)
            .map(|c| g.cell_features_uncached(c))
            .collect();
        g.reset(0);
        g
    }

    /// The agent's cell (x, y).
    pub fn pos(&self) -> (u32, u32) {
        self.pos
    }

    /// The optimal action: right until the last column, then up (never passes the lava).
    pub fn expert_action(&self) -> u8 {
        if self.pos.0 + 1 < self.width {
            1
        } else {
            2
        }
    }

    /// `n_episodes` expert episodes from layouts seeded `seed, seed + 1, ...`.
    pub fn expert_demos(&mut self, n_episodes: usize, seed: u64) -> Demos {
        let mut demos = Demos::new();
        for k in 0..n_episodes {
            self.reset(seed + k as u64);
            let mut ep: Vec<(Vec<u32>, u8)> = Vec::new();
            loop {
                let mut f = Vec::new();
                self.features(&mut f);
                let a = self.expert_action();
                ep.push((f, a));
                let (_, term, trunc) = self.step(a);
                if term || trunc {
                    break;
                }
            }
            demos.push_episode(ep.iter().map(|(f, a)| (f.as_slice(), *a)));
        }
        demos
    }

    fn cell(&self) -> u32 {
        self.pos.1 * self.width + self.pos.0
    }

    fn cell_features_uncached(&self, c: u32) -> Vec<u32> {
        let mut out = vec![c];
        let base = self.width * self.height;
        for k in 0..self.filler_active {
            let h = crate::envs::rng::splitmix64(u64::from(c) << 32 | u64::from(k))
                % u64::from(self.filler_block);
            out.push(base + k * self.filler_block + h as u32);
        }
        out
    }
}

impl LearnEnv for ToyGrid {
    fn n_features(&self) -> usize {
        (self.width * self.height + self.filler_active * self.filler_block) as usize
    }

    fn reset(&mut self, seed: u64) {
        // Cells 1..w-1 of row 0 and every cell of the lower rows: all but lava and goal.
        let n_start = self.width * self.height - 2;
        let k = (crate::envs::rng::splitmix64(seed) % u64::from(n_start)) as u32 + 1;
        let c = if k >= self.width - 1 { k + 1 } else { k };
        self.pos = (c % self.width, c / self.width);
        self.steps = 0;
    }

    fn step(&mut self, action: u8) -> (f64, bool, bool) {
        let (x, y) = self.pos;
        self.pos = match action {
            0 => (x.saturating_sub(1), y),
            1 => ((x + 1).min(self.width - 1), y),
            2 => (x, y.saturating_sub(1)),
            3 => (x, (y + 1).min(self.height - 1)),
            _ => (x, y),
        };
        self.steps += 1;
        let truncated = self.steps >= self.max_steps;
        match self.pos {
            (0, 0) => (0.0, true, truncated),
            (gx, 0) if gx == self.width - 1 => (
                1.0 - 0.9 * f64::from(self.steps) / f64::from(self.max_steps),
                true,
                truncated,
            ),
            _ => (0.0, false, truncated),
        }
    }

    fn features(&self, out: &mut Vec<u32>) {
        out.extend_from_slice(&self.cell_features[self.cell() as usize]);
    }

    fn max_steps(&self) -> u32 {
        self.max_steps
    }
}
