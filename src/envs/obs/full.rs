//! The full-grid encoding of `FullyObsWrapper`.
//!
//! # Complexity
//! O(W H).

use super::super::grid::{obj, Cell, Grid};
use super::super::EnvState;

/// The `FullyObsWrapper` encoding: `W x H x 3` indexed `[x][y]`, with the agent's cell set to
/// `(10, 0, agent_dir)`; the carried object is not shown.
pub fn full_grid(s: &EnvState) -> Vec<u8> {
    let g: &Grid = &s.grid;
    let mut out = vec![0u8; g.width * g.height * 3];
    for x in 0..g.width {
        for y in 0..g.height {
            let c = if (x as u8, y as u8) == s.agent_pos {
                Cell {
                    kind: obj::AGENT,
                    color: 0,
                    state: s.agent_dir,
                }
            } else {
                g.get(x, y)
            };
            let k = (x * g.height + y) * 3;
            out[k..k + 3].copy_from_slice(&c.encode());
        }
    }
    out
}
