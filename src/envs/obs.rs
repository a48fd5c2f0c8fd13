//! Observations: the egocentric 7x7x3 image exactly as `MiniGridEnv.gen_obs` computes it,
//! and the full-grid encoding of `FullyObsWrapper`.
//!
//! # How the fast path works
//! The reference slices a 7x7 window out of the grid, rotates it, runs a row-by-row flood fill
//! (`Grid.process_vis`) and encodes the visible cells. Here, instead:
//! 1. The image starts as a copy of an all-wall window (cells outside the grid read as walls).
//! 2. Only the world cells inside both the window and the grid are visited, row by row in the
//!    grid's memory order; each one is written to its view cell, whose index is an affine
//!    function of the world offset (one add per cell, no bounds test per cell).
//! 3. With occlusion on, a first visit collects the transparent cells as seven 7-bit row
//!    masks, and the reference's two passes per row are computed with bit operations: the
//!    left-to-right pass is a carry-propagating add, the right-to-left one a 3-step
//!    Kogge-Stone fill (see [`sweep_rows`]). The image is then written once: the visible
//!    part of the all-wall window a view column at a time from a table, then the visible
//!    in-grid cells (the image is only stored to, never read back, so no store has to wait
//!    to be forwarded to a load).
//!
//! The result is identical to the direct transcription of the reference (kept under
//! `#[cfg(test)]` and checked against it by proptests here and in `tests/env_props.rs`).

use super::grid::{door, obj, Cell, DIR_TO_VEC};
use super::EnvState;

/// Side of the agent's view.
pub const VIEW: usize = 7;
/// Bytes in one observation image (7 x 7 x 3).
pub const OBS_LEN: usize = VIEW * VIEW * 3;

/// View cell index of the agent, `3 * 7 + 6`.
const AGENT_K: usize = 3 * VIEW + 6;

/// The image of a window that lies entirely outside the grid: every cell a wall `(2, 5, 0)`.
const ALL_WALLS: [u8; OBS_LEN] = {
    let mut a = [0u8; OBS_LEN];
    let w = Cell::WALL.encode();
    let mut k = 0;
    while k < VIEW * VIEW {
        a[3 * k] = w[0];
        a[3 * k + 1] = w[1];
        a[3 * k + 2] = w[2];
        k += 1;
    }
    a
};

/// Per direction, the geometry of the window in world offsets `d = p - agent_pos`:
/// the window spans `dx in [x_lo, x_hi]`, `dy in [y_lo, y_hi]`; the view cell of `d` is
/// `k = 27 + kx*dx + ky*dy` (image order, `vx*7 + vy`) and its sweep index is
/// `r = 45 + rx*dx + ry*dy` (row-major order `vy*7 + vx`, so a view row is 7 contiguous bits).
#[derive(Clone, Copy)]
struct Geometry {
    x_lo: i32,
    x_hi: i32,
    y_lo: i32,
    y_hi: i32,
    kx: i32,
    ky: i32,
    rx: i32,
    ry: i32,
}

/// From the window formula `p = a + F*(6 - vy) + R*(vx - 3)` with `R = (-fy, fx)`:
/// `vx = 3 + d.R`, `vy = 6 - d.F`.
const GEOMETRY: [Geometry; 4] = {
    let mut g = [Geometry {
        x_lo: 0,
        x_hi: 0,
        y_lo: 0,
        y_hi: 0,
        kx: 0,
        ky: 0,
        rx: 0,
        ry: 0,
    }; 4];
    let mut d = 0;
    while d < 4 {
        let (fx, fy) = DIR_TO_VEC[d];
        let (rx, ry) = (-fy, fx);
        // The window's corners: ahead 0..=6 along F, side -3..=3 along R.
        let xa = 6 * fx;
        let xs = 3 * if rx < 0 { -rx } else { rx };
        let ya = 6 * fy;
        let ys = 3 * if ry < 0 { -ry } else { ry };
        g[d] = Geometry {
            x_lo: (if xa < 0 { xa } else { 0 }) - xs,
            x_hi: (if xa > 0 { xa } else { 0 }) + xs,
            y_lo: (if ya < 0 { ya } else { 0 }) - ys,
            y_hi: (if ya > 0 { ya } else { 0 }) + ys,
            // k = 7*vx + vy = 27 + 7*(d.R) - d.F
            kx: 7 * rx - fx,
            ky: 7 * ry - fy,
            // r = 7*vy + vx = 45 - 7*(d.F) + d.R
            rx: -7 * fx + rx,
            ry: -7 * fy + ry,
        };
        d += 1;
    }
    g
};

/// `EXPAND[m]`: the 7-bit row mask `m` (bit `vx`) spread to image order (bit `7*vx`).
const EXPAND: [u64; 128] = {
    let mut t = [0u64; 128];
    let mut m = 0;
    while m < 128 {
        let mut i = 0;
        while i < VIEW {
            if m >> i & 1 == 1 {
                t[m] |= 1 << (7 * i);
            }
            i += 1;
        }
        m += 1;
    }
    t
};

/// `WALL_COLUMNS[m]`: the 21 image bytes of an all-wall view column whose visible cells are
/// the bits `m` (bit `vy`), every other cell `(0, 0, 0)`; padded to 24 bytes.
const WALL_COLUMNS: [[u8; 24]; 128] = {
    let mut t = [[0u8; 24]; 128];
    let w = Cell::WALL.encode();
    let mut m = 0;
    while m < 128 {
        let mut j = 0;
        while j < VIEW {
            if m >> j & 1 == 1 {
                t[m][3 * j] = w[0];
                t[m][3 * j + 1] = w[1];
                t[m][3 * j + 2] = w[2];
            }
            j += 1;
        }
        m += 1;
    }
    t
};

/// [`Cell::see_behind`] without branches (a mispredicted branch per cell costs more than the
/// whole rest of the sweep).
#[inline(always)]
fn see_behind(c: Cell) -> bool {
    (c.kind != obj::WALL) & ((c.kind != obj::DOOR) | (c.state == door::OPEN))
}

/// Calls `f(cell, k, r)` for every world cell inside both the window and the grid, row by row
/// in memory order, with its image index `k = 7*vx + vy` and sweep index `r = 7*vy + vx`.
#[inline(always)]
fn for_each_in_grid(s: &EnvState, mut f: impl FnMut(Cell, i32, i32)) {
    let geo = &GEOMETRY[s.agent_dir as usize];
    let (ax, ay) = (s.agent_pos.0 as i32, s.agent_pos.1 as i32);
    let (w, h) = (s.grid.width as i32, s.grid.height as i32);
    // The window's world rectangle clipped to the grid, as offsets from the agent.
    let dx0 = geo.x_lo.max(-ax);
    let dx1 = geo.x_hi.min(w - 1 - ax);
    let dy0 = geo.y_lo.max(-ay);
    let dy1 = geo.y_hi.min(h - 1 - ay);
    if dx0 > dx1 {
        return;
    }
    let n = (dx1 - dx0 + 1) as usize;
    for dy in dy0..=dy1 {
        let start = ((ay + dy) * w + ax + dx0) as usize;
        let row = &s.grid.cells[start..start + n];
        let mut k = 27 + geo.kx * dx0 + geo.ky * dy;
        let mut r = 45 + geo.rx * dx0 + geo.ry * dy;
        for &c in row {
            f(c, k, r);
            k += geo.kx;
            r += geo.rx;
        }
    }
}

/// `Grid.process_vis` on bit rows: `transparent` holds row `j` (view row `vy = j`) in bits
/// `7j..7j+7`, bit `i` of a row being view column `vx = i`. Returns the visible rows in the
/// same layout.
///
/// Within row `j`, given the mask `m` it starts with (set by row `j + 1`):
/// - left to right, cell `i < 6` passes visibility to `i + 1` (and to `i`, `i + 1` of the row
///   above) iff it is visible and transparent. The cells that pass form, in each run of
///   transparent cells, the stretch from the run's first visible cell to its end: with seeds
///   `s = m & t`, that is `(t & !(t + s)) | s` (the add's carry runs along the run and stops
///   at its end).
/// - right to left, the same leftwards from the mask left by the first pass (cells `i >= 1`),
///   computed with shifts by 1, 2 and 4.
#[inline(always)]
pub(crate) fn sweep_rows(transparent: u64) -> u64 {
    const ROW: u32 = 0x7f;
    let mut visible = 0u64;
    let mut m: u32 = 1 << 3; // the agent's cell
    for j in (0..VIEW).rev() {
        let t = (transparent >> (7 * j)) as u32 & ROW;
        // Left-to-right pass (cells 0..=5 pass on).
        let s = m & t;
        let u = ((t & !(t.wrapping_add(s))) | s) & 0x3f;
        let r = m | (u << 1);
        let mut above = u | (u << 1);
        // Right-to-left pass (cells 6..=1 pass on).
        let mut v = r & t;
        let mut p = t;
        v |= (v >> 1) & p;
        p &= p >> 1;
        v |= (v >> 2) & p;
        p &= p >> 2;
        v |= (v >> 4) & p;
        let v = v & 0x7e;
        let row = r | (v >> 1);
        above |= v | (v >> 1);
        visible |= (row as u64) << (7 * j);
        m = above;
    }
    visible
}

/// Writes the egocentric observation image of `s` into `out` (byte `(vx*7+vy)*3+c`).
///
/// `see_through_walls` switches the occlusion sweep off, as in Empty, DistShift and GoToDoor.
#[inline]
pub fn egocentric(s: &EnvState, see_through_walls: bool, out: &mut [u8; OBS_LEN]) {
    if see_through_walls {
        *out = ALL_WALLS;
        for_each_in_grid(s, |c, k, _| {
            let o = 3 * k as usize;
            out[o..o + 3].copy_from_slice(&c.encode());
        });
    } else {
        // Pass 1: the transparent cells, in sweep order. Out-of-grid cells are opaque walls.
        // The sweep sees the world content under the agent (always transparent); the carried
        // object replaces that cell only afterwards, as in `gen_obs_grid`.
        let mut transparent = 0u64;
        for_each_in_grid(s, |c, _, r| transparent |= (see_behind(c) as u64) << r);
        let visible = sweep_rows(transparent);
        // Sweep order (7*vy + vx) to image order (7*vx + vy).
        let mut image_order = 0u64;
        for j in 0..VIEW {
            image_order |= EXPAND[(visible >> (7 * j)) as usize & 0x7f] << j;
        }
        // Pass 2: the visible part of an all-wall window, then the visible in-grid cells over
        // it (stores only: nothing written here is read back).
        for (vx, col) in out.chunks_exact_mut(3 * VIEW).enumerate() {
            let walls = &WALL_COLUMNS[(image_order >> (7 * vx)) as usize & 0x7f];
            col[..16].copy_from_slice(&walls[..16]);
            col[13..21].copy_from_slice(&walls[13..21]);
        }
        for_each_in_grid(s, |c, k, _| {
            let keep = 0u8.wrapping_sub((image_order >> k) as u8 & 1);
            let o = 3 * k as usize;
            out[o..o + 3].copy_from_slice(&c.encode().map(|b| b & keep));
        });
    }
    let c = s.carrying.unwrap_or(Cell::EMPTY);
    out[3 * AGENT_K..3 * AGENT_K + 3].copy_from_slice(&c.encode());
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

/// The direct transcription of the reference, kept to check the fast path against.
#[cfg(test)]
mod scalar {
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
}

#[cfg(test)]
mod tests {
    use super::super::grid::Grid;
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::FileFailurePersistence;

    /// The bit sweep equals the scalar sweep on every 7x7 transparency pattern drawn.
    fn sweep_matches(bits: u64) {
        let mut sb = [false; VIEW * VIEW];
        for vx in 0..VIEW {
            for vy in 0..VIEW {
                sb[vx * VIEW + vy] = bits >> (7 * vy + vx) & 1 == 1;
            }
        }
        let want = scalar::visibility(&sb);
        let got = sweep_rows(bits);
        for vx in 0..VIEW {
            for vy in 0..VIEW {
                assert_eq!(
                    got >> (7 * vy + vx) & 1 == 1,
                    want[vx * VIEW + vy],
                    "pattern {bits:#x}, cell ({vx}, {vy})"
                );
            }
        }
    }

    #[test]
    fn sweep_fully_open_and_closed() {
        sweep_matches(0);
        sweep_matches((1 << 49) - 1);
        // Every single row pattern in the agent's row, the rest open.
        for m in 0..128u64 {
            sweep_matches(((1 << 42) - 1) | m << 42);
            sweep_matches(m << 42);
        }
    }

    fn random_cell() -> impl Strategy<Value = Cell> {
        prop_oneof![
            4 => Just(Cell::EMPTY),
            3 => Just(Cell::WALL),
            1 => Just(Cell::GOAL),
            1 => Just(Cell::LAVA),
            1 => Just(Cell::key(4)),
            2 => (0u8..6, 0u8..3).prop_map(|(c, s)| Cell::door(c, s)),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 4096,
            failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
            ..ProptestConfig::default()
        })]

        /// Random windows, biased towards mostly-open rows so the sweep gets far.
        #[test]
        fn sweep_equals_scalar(bits in any::<u64>(), open in any::<u64>(), dense in any::<bool>()) {
            let bits = if dense { bits | open } else { bits };
            sweep_matches(bits & ((1 << 49) - 1));
        }

        /// The whole fast observation equals the transcription on random grids, poses and
        /// carried objects, including agents near or beyond the edge of the grid.
        #[test]
        fn egocentric_equals_scalar(
            w in 1usize..13,
            h in 1usize..13,
            cells in proptest::collection::vec(random_cell(), 144),
            x in 0u8..14,
            y in 0u8..14,
            dir in 0u8..4,
            carrying in proptest::option::of(random_cell()),
            see_through in any::<bool>(),
        ) {
            let mut g = Grid::new(w, h);
            g.cells.copy_from_slice(&cells[..w * h]);
            let mut s = EnvState::blank(g);
            s.agent_pos = (x, y);
            s.agent_dir = dir;
            s.carrying = carrying;
            let mut want = [0u8; OBS_LEN];
            let mut got = [0u8; OBS_LEN];
            scalar::egocentric(&s, see_through, &mut want);
            egocentric(&s, see_through, &mut got);
            prop_assert_eq!(want.to_vec(), got.to_vec());
        }
    }

    #[test]
    fn doorkey_reset_seed0_test_vector() {
        // minigrid.md §5: type channel rows vy = 4..6 of DoorKey-6x6 reset(seed=0).
        let mut g = Grid::new(6, 6);
        g.wall_rect(0, 0, 6, 6);
        for y in 0..6 {
            g.set(3, y, Cell::WALL);
        }
        g.set(3, 1, Cell::door(4, door::LOCKED));
        g.set(2, 3, Cell::key(4));
        g.set(4, 4, Cell::GOAL);
        let mut s = EnvState::blank(g);
        s.agent_pos = (1, 3);
        s.agent_dir = 1;
        let mut img = [0u8; OBS_LEN];
        egocentric(&s, false, &mut img);
        let kind = |vx: usize, vy: usize| img[(vx * 7 + vy) * 3];
        let rows: [[u8; 7]; 3] = [[0, 2, 2, 2, 2, 0, 0], [0, 2, 1, 1, 2, 0, 0], [0, 2, 5, 1, 2, 0, 0]];
        for (r, want) in rows.iter().enumerate() {
            let got: Vec<u8> = (0..7).map(|vx| kind(vx, 4 + r)).collect();
            assert_eq!(&got[..], &want[..], "row vy={}", 4 + r);
        }
        for vy in 0..4 {
            assert!((0..7).all(|vx| kind(vx, vy) == 0));
        }
    }
}
