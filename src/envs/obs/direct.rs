//! The observation computed from the grid directly (no cache): the direction is a const
//! generic, so each rotation is its own code, and only the world cells inside both the window
//! and the grid are read. Without occlusion the image starts as an all-wall window and the
//! in-grid cells are written over it; with occlusion the image starts unseen, the view is
//! swept row by row from the agent outwards ([`super::sweep`]), only visible cells are
//! written, and the sweep stops at the first row nothing reaches.
//!
//! # Complexity
//! O(49) per observation: about 400 instructions without occlusion, 1100 with it.

use super::super::grid::{obj, Cell, DIR_TO_VEC};
use super::super::EnvState;
use super::sweep::{see_behind, word, ABOVE};
use super::{OBS_LEN, VIEW};

/// 48 bytes of walls `(2, 5, 0)` repeated: the all-wall image is three of these and one more
/// wall.
const WALLS_48: [u8; 48] = {
    let mut a = [0u8; 48];
    let w = Cell::WALL.encode();
    let mut i = 0;
    while i < 48 {
        a[i] = w[i % 3];
        i += 1;
    }
    a
};

/// `lo..=hi` clipped to the `t` with `0 <= base + sign * t < dim`.
#[inline(always)]
fn clip(base: i32, sign: i32, dim: i32, lo: i32, hi: i32) -> (i32, i32) {
    if sign > 0 {
        (lo.max(-base), hi.min(dim - 1 - base))
    } else {
        (lo.max(base - (dim - 1)), hi.min(base))
    }
}

/// The window of an agent facing `D`, in "ahead" `a` (0..=6, view row `vy = 6 - a`) and
/// "side" `s` (-3..=3, view column `vx = s + 3`): world cell `agent + a*F + s*R`.
#[derive(Clone, Copy)]
struct Window {
    /// Ahead values inside the grid, inclusive (empty if `a_lo > a_hi`).
    a_lo: i32,
    a_hi: i32,
    /// Side values inside the grid, inclusive (empty if `s_lo > s_hi`).
    s_lo: i32,
    s_hi: i32,
    /// Index in `grid.cells` of the agent's cell (possibly outside the grid).
    origin: i32,
    /// Index steps for `a + 1` and `s + 1`.
    step_a: i32,
    step_s: i32,
}

impl Window {
    #[inline(always)]
    fn new<const D: usize>(s: &EnvState) -> Window {
        let (fx, fy) = DIR_TO_VEC[D];
        let (rx, ry) = (-fy, fx);
        let (ax, ay) = (s.agent_pos.0 as i32, s.agent_pos.1 as i32);
        let (w, h) = (s.grid.width as i32, s.grid.height as i32);
        let (a_lo, a_hi) = if fx != 0 {
            clip(ax, fx, w, 0, 6)
        } else {
            clip(ay, fy, h, 0, 6)
        };
        let (s_lo, s_hi) = if rx != 0 {
            clip(ax, rx, w, -3, 3)
        } else {
            clip(ay, ry, h, -3, 3)
        };
        Window {
            a_lo,
            a_hi,
            s_lo,
            s_hi,
            origin: ay * w + ax,
            step_a: fx + fy * w,
            step_s: rx + ry * w,
        }
    }
}

/// Writes the all-wall image.
#[inline(always)]
fn fill_walls(out: &mut [u8; OBS_LEN]) {
    for chunk in out[..144].chunks_exact_mut(48) {
        chunk.copy_from_slice(&WALLS_48);
    }
    out[144..].copy_from_slice(&Cell::WALL.encode());
}

/// No occlusion: every cell of the window is shown.
#[inline(always)]
fn see_through<const D: usize>(s: &EnvState, out: &mut [u8; OBS_LEN]) {
    fill_walls(out);
    let win = Window::new::<D>(s);
    if win.a_lo > win.a_hi || win.s_lo > win.s_hi {
        return;
    }
    let cells = &s.grid.cells[..];
    // Cells with a >= 1 take one 4-byte store each; the agent's row (a = 0, vy = 6) three
    // bytes, since a 4-byte store there could run past the image.
    let far = win.a_lo.max(1);
    let n_far = (win.a_hi - far + 1).max(0) as usize;
    let mut line = win.origin + win.s_lo * win.step_s + win.a_hi * win.step_a;
    let mut line_o = 3 * (7 * (win.s_lo + 3) + 6 - win.a_hi) as usize;
    for _ in 0..(win.s_hi - win.s_lo + 1) as usize {
        // View column vx = side + 3, from the far end (vy = 6 - a_hi) towards the agent.
        let mut i = line;
        let mut o = line_o;
        for _ in 0..n_far {
            let v = word(cells[i as usize]) | (obj::WALL as u32) << 24;
            out[o..o + 4].copy_from_slice(&v.to_le_bytes());
            i -= win.step_a;
            o += 3;
        }
        if win.a_lo == 0 {
            out[o..o + 3].copy_from_slice(&cells[i as usize].encode());
        }
        line += win.step_s;
        line_o += 21;
    }
}

/// With occlusion: the reference's sweep, row by row from the agent outwards.
#[inline(always)]
fn occluded<const D: usize>(s: &EnvState, out: &mut [u8; OBS_LEN]) {
    *out = [0; OBS_LEN];
    let win = Window::new::<D>(s);
    let cells = &s.grid.cells[..];
    let in_grid_sides: u32 = if win.s_lo <= win.s_hi {
        ((1u32 << (win.s_hi - win.s_lo + 1)) - 1) << (win.s_lo + 3)
    } else {
        0
    };
    let mut m: u32 = 1 << 3; // the agent's cell
    for a in 0..VIEW as i32 {
        let vy = 6 - a;
        let row_in_grid = win.a_lo <= a && a <= win.a_hi;
        let first = win.origin + a * win.step_a + win.s_lo * win.step_s;
        let mut t = 0u32;
        if row_in_grid {
            let mut i = first;
            for side in win.s_lo..=win.s_hi {
                t |= see_behind(cells[i as usize]) << (side + 3);
                i += win.step_s;
            }
        }
        let above = ABOVE[(t << 7 | m) as usize] as u32;
        let visible = m | above;
        let mut walls = visible; // visible cells outside the grid
        if row_in_grid {
            walls &= !in_grid_sides;
            let mut i = first;
            for side in win.s_lo..=win.s_hi {
                let vx = side + 3;
                let keep = 0u32.wrapping_sub(visible >> vx & 1);
                let v = word(cells[i as usize]) & keep;
                let k = (7 * vx + vy) as usize;
                if vy > 0 {
                    // A 4-byte store from the byte before the cell; that byte is the state of
                    // the cell one row further out, written (or left unseen, 0) later.
                    out[3 * k - 1..3 * k + 3].copy_from_slice(&(v << 8).to_le_bytes());
                } else {
                    out[3 * k..3 * k + 3].copy_from_slice(&v.to_le_bytes()[..3]);
                }
                i += win.step_s;
            }
        }
        while walls != 0 {
            let vx = walls.trailing_zeros() as usize;
            walls &= walls - 1;
            let k = 7 * vx + vy as usize;
            out[3 * k..3 * k + 3].copy_from_slice(&Cell::WALL.encode());
        }
        m = above;
        if m == 0 {
            break;
        }
    }
}

/// The observation computed from the grid directly, without the agent's own cell.
pub(super) fn direct(s: &EnvState, see_through_walls: bool, out: &mut [u8; OBS_LEN]) {
    match (see_through_walls, s.agent_dir) {
        (true, 0) => see_through::<0>(s, out),
        (true, 1) => see_through::<1>(s, out),
        (true, 2) => see_through::<2>(s, out),
        (true, _) => see_through::<3>(s, out),
        (false, 0) => occluded::<0>(s, out),
        (false, 1) => occluded::<1>(s, out),
        (false, 2) => occluded::<2>(s, out),
        (false, _) => occluded::<3>(s, out),
    }
}
