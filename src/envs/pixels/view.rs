//! The reference's `MiniGridEnv.gen_obs_grid(agent_view_size)` for any odd view size, as a
//! direct transcription (slice, rotate left `dir + 1` times, `process_vis`, the carried
//! object at the agent's cell): what the frames' highlight and the agent's point of view are
//! drawn from, and what `ViewSizeWrapper` reads. The 7x7 observation has its own fast paths
//! in `envs::obs`; this one is checked against them in the tests.
//!
//! Cost: O(n^2) for view size n.

use crate::envs::grid::{Cell, DIR_TO_VEC};
use crate::envs::EnvState;

/// The agent's view: cells and visibility, `n x n`, indexed `[i + j * n]` for view column `i`
/// (0 = far left) and row `j` (0 = farthest ahead; the agent is at `(n / 2, n - 1)`).
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct View {
    /// The side.
    pub size: usize,
    /// The view grid after `process_vis`: invisible cells are empty (the reference sets them
    /// to `None`), the agent's cell holds what it carries (or is empty).
    pub cells: Vec<Cell>,
    /// Which cells are visible.
    pub mask: Vec<bool>,
}

impl View {
    /// The view cell `(i, j)`.
    pub fn cell(&self, i: usize, j: usize) -> Cell {
        self.cells[i + j * self.size]
    }
    /// Whether view cell `(i, j)` is visible.
    pub fn visible(&self, i: usize, j: usize) -> bool {
        self.mask[i + j * self.size]
    }
}

/// `get_view_exts`: the top-left world cell of the (unrotated) window.
fn view_top(s: &EnvState, n: i32) -> (i32, i32) {
    let (ax, ay) = (s.agent_pos.0 as i32, s.agent_pos.1 as i32);
    match s.agent_dir {
        0 => (ax, ay - n / 2),
        1 => (ax - n / 2, ay),
        2 => (ax - n + 1, ay - n / 2),
        _ => (ax - n / 2, ay - n + 1),
    }
}

/// `gen_obs_grid(n)` of the reference (`n` odd, at least 3).
pub fn gen_obs_grid(s: &EnvState, see_through_walls: bool, n: usize) -> View {
    let (tx, ty) = view_top(s, n as i32);
    // `grid.slice`: outside cells are walls.
    let mut cells: Vec<Cell> = (0..n * n)
        .map(|k| {
            let (i, j) = ((k % n) as i32, (k / n) as i32);
            s.grid.get_or_wall(tx + i, ty + j)
        })
        .collect();
    // `rotate_left`, `dir + 1` times: (i, j) goes to (j, n - 1 - i).
    for _ in 0..s.agent_dir as usize + 1 {
        let mut r = vec![Cell::EMPTY; n * n];
        for i in 0..n {
            for j in 0..n {
                r[j + (n - 1 - i) * n] = cells[i + j * n];
            }
        }
        cells = r;
    }
    let mask = if see_through_walls {
        vec![true; n * n]
    } else {
        process_vis(&mut cells, n)
    };
    cells[n / 2 + (n - 1) * n] = s.carrying.unwrap_or(Cell::EMPTY);
    View {
        size: n,
        cells,
        mask,
    }
}

/// `Grid.process_vis` from the agent's view cell `(n / 2, n - 1)`: the row-by-row spread,
/// left-to-right then right-to-left; invisible cells are emptied.
fn process_vis(cells: &mut [Cell], n: usize) -> Vec<bool> {
    let mut mask = vec![false; n * n];
    mask[n / 2 + (n - 1) * n] = true;
    let at = |i: usize, j: usize| i + j * n;
    for j in (0..n).rev() {
        for i in 0..n - 1 {
            if !mask[at(i, j)] || !cells[at(i, j)].see_behind() {
                continue;
            }
            mask[at(i + 1, j)] = true;
            if j > 0 {
                mask[at(i + 1, j - 1)] = true;
                mask[at(i, j - 1)] = true;
            }
        }
        for i in (1..n).rev() {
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
    for (c, &m) in cells.iter_mut().zip(&mask) {
        if !m {
            *c = Cell::EMPTY;
        }
    }
    mask
}

/// The world cells the agent sees (`get_full_render`'s highlight mask), row-major
/// `[x + y * width]`.
pub fn world_highlight(s: &EnvState, view: &View) -> Vec<bool> {
    let (w, h) = (s.grid.width as i32, s.grid.height as i32);
    let n = view.size as i32;
    let (fx, fy) = DIR_TO_VEC[s.agent_dir as usize];
    let (rx, ry) = (-fy, fx);
    let top = (
        s.agent_pos.0 as i32 + fx * (n - 1) - rx * (n / 2),
        s.agent_pos.1 as i32 + fy * (n - 1) - ry * (n / 2),
    );
    let mut out = vec![false; (w * h) as usize];
    for vj in 0..n {
        for vi in 0..n {
            if !view.visible(vi as usize, vj as usize) {
                continue;
            }
            let x = top.0 - fx * vj + rx * vi;
            let y = top.1 - fy * vj + ry * vi;
            if (0..w).contains(&x) && (0..h).contains(&y) {
                out[(x + y * w) as usize] = true;
            }
        }
    }
    out
}
