//! The direct transcription of the reference's `gen_obs` (no fast-path tricks), the oracle
//! both the unit tests of [`super`] and `tests/all/env_props.rs` check the fast path against.
//!
//! # Complexity
//! O(49) per observation, with branches everywhere: a test oracle, not a fast path.

use super::super::grid::{Cell, DIR_TO_VEC};
use super::super::EnvState;
use super::{OBS_LEN, VIEW};

/// The world content of the 7x7 window, indexed `[vx * 7 + vy]`; cells outside the grid
/// read as walls, as the reference's `Grid.slice` makes them.
pub fn window(s: &EnvState) -> [Cell; VIEW * VIEW] {
    let (fx, fy) = DIR_TO_VEC[s.agent_dir as usize];
    let (rx, ry) = (-fy, fx);
    let (ax, ay) = (s.agent_pos.0 as i32, s.agent_pos.1 as i32);
    let mut cells = [Cell::UNSEEN; VIEW * VIEW];
    for vx in 0..VIEW as i32 {
        for vy in 0..VIEW as i32 {
            let ahead = 6 - vy;
            let side = vx - 3;
            let x = ax + fx * ahead + rx * side;
            let y = ay + fy * ahead + ry * side;
            cells[(vx * 7 + vy) as usize] = s.grid.get_or_wall(x, y);
        }
    }
    cells
}

/// `Grid.process_vis`, scalar, mask indexed `[i * 7 + j]` (i = vx, j = vy).
pub fn visibility(see_behind: &[bool; VIEW * VIEW]) -> [bool; VIEW * VIEW] {
    let mut mask = [false; VIEW * VIEW];
    let at = |i: usize, j: usize| i * VIEW + j;
    mask[at(3, 6)] = true;
    for j in (0..VIEW).rev() {
        for i in 0..VIEW - 1 {
            if !mask[at(i, j)] || !see_behind[at(i, j)] {
                continue;
            }
            mask[at(i + 1, j)] = true;
            if j > 0 {
                mask[at(i + 1, j - 1)] = true;
                mask[at(i, j - 1)] = true;
            }
        }
        for i in (1..VIEW).rev() {
            if !mask[at(i, j)] || !see_behind[at(i, j)] {
                continue;
            }
            mask[at(i - 1, j)] = true;
            if j > 0 {
                mask[at(i - 1, j - 1)] = true;
                mask[at(i, j - 1)] = true;
            }
        }
    }
    mask
}

/// The image of `s`: the 7x7 window, `process_vis` (unless `see_through_walls`), then
/// the carried object (or empty) in the agent's cell.
pub fn egocentric(s: &EnvState, see_through_walls: bool, out: &mut [u8; OBS_LEN]) {
    let mut cells = window(s);
    let mask = if see_through_walls {
        [true; VIEW * VIEW]
    } else {
        let mut sb = [false; VIEW * VIEW];
        for k in 0..VIEW * VIEW {
            sb[k] = cells[k].see_behind();
        }
        visibility(&sb)
    };
    cells[3 * VIEW + 6] = s.carrying.unwrap_or(Cell::EMPTY);
    for k in 0..VIEW * VIEW {
        let c = if mask[k] { cells[k] } else { Cell::UNSEEN };
        out[3 * k..3 * k + 3].copy_from_slice(&c.encode());
    }
}
