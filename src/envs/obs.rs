//! Observations: the egocentric 7x7x3 image exactly as `MiniGridEnv.gen_obs` computes it,
//! and the full-grid encoding of `FullyObsWrapper`.

use super::grid::{obj, Cell, DIR_TO_VEC};
use super::EnvState;

/// Side of the agent's view.
pub const VIEW: usize = 7;
/// Bytes in one observation image (7 x 7 x 3).
pub const OBS_LEN: usize = VIEW * VIEW * 3;

/// The world content of the 7x7 window, indexed `[vx * 7 + vy]`; cells outside the grid read
/// as walls, as the reference's `Grid.slice` makes them.
#[inline]
fn window(s: &EnvState) -> [Cell; VIEW * VIEW] {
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

/// `Grid.process_vis`: the reference's row-by-row flood fill from the agent's cell. It is not
/// true line of sight; the order of the two passes within a row matters and is kept.
#[inline]
fn visibility(cells: &[Cell; VIEW * VIEW]) -> [bool; VIEW * VIEW] {
    let mut mask = [false; VIEW * VIEW];
    let at = |i: usize, j: usize| i * VIEW + j;
    mask[at(3, 6)] = true;
    for j in (0..VIEW).rev() {
        for i in 0..VIEW - 1 {
            if !mask[at(i, j)] || !cells[at(i, j)].see_behind() {
                continue;
            }
            mask[at(i + 1, j)] = true;
            if j > 0 {
                mask[at(i + 1, j - 1)] = true;
                mask[at(i, j - 1)] = true;
            }
        }
        for i in (1..VIEW).rev() {
            if !mask[at(i, j)] || !cells[at(i, j)].see_behind() {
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

/// Writes the egocentric observation image of `s` into `out` (byte `(vx*7+vy)*3+c`).
///
/// `see_through_walls` switches the occlusion sweep off, as in Empty, DistShift and GoToDoor.
pub fn egocentric(s: &EnvState, see_through_walls: bool, out: &mut [u8; OBS_LEN]) {
    let mut cells = window(s);
    // The sweep sees the world content under the agent (always transparent); the carried
    // object replaces that cell only afterwards, as in `gen_obs_grid`.
    let mask = if see_through_walls {
        [true; VIEW * VIEW]
    } else {
        visibility(&cells)
    };
    cells[3 * VIEW + 6] = s.carrying.unwrap_or(Cell::EMPTY);
    for k in 0..VIEW * VIEW {
        let c = if mask[k] { cells[k] } else { Cell::UNSEEN };
        out[3 * k] = c.kind;
        out[3 * k + 1] = c.color;
        out[3 * k + 2] = c.state;
    }
}

/// The `FullyObsWrapper` encoding: `W x H x 3` indexed `[x][y]`, with the agent's cell set to
/// `(10, 0, agent_dir)`; the carried object is not shown.
pub fn full_grid(s: &EnvState) -> Vec<u8> {
    let g = &s.grid;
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
