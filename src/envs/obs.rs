//! Observations: the egocentric 7x7x3 image exactly as `MiniGridEnv.gen_obs` computes it,
//! and the full-grid encoding of `FullyObsWrapper`.
//!
//! # How the fast path works
//! The reference slices a 7x7 window out of the grid, rotates it, runs a row-by-row flood fill
//! (`Grid.process_vis`) and encodes the visible cells. Here the direction is a const generic,
//! so each of the four rotations is its own straight-line code, and only the world cells that
//! lie inside both the window and the grid are read (cells outside the grid are walls):
//! - **No occlusion** (Empty, DistShift1, GoToDoor): the image starts as an all-wall window and
//!   the in-grid cells are written over it, one view column (a world line) at a time in
//!   increasing image order, each cell with one 4-byte store whose fourth byte (the next
//!   cell's type) is the wall's type 2, so it is either correct or rewritten next.
//! - **Occlusion** (DoorKey, RedBlueDoors): the image starts all unseen and the view is swept
//!   row by row from the agent's row outwards, as the reference does. A row's transparent
//!   cells form a 7-bit mask; what the reference's two passes over the row make visible in the
//!   row above is one table lookup, [`ABOVE`]`[t][m]`, and the row itself ends up visible
//!   exactly on `m | ABOVE[t][m]` (checked exhaustively in the tests). Only the visible cells of
//!   a row are written, and the sweep stops at the first row that nothing reaches.
//!
//! The result is identical to the direct transcription of the reference (kept under
//! `#[cfg(test)]` and checked against it by proptests here and in `tests/env_props.rs`).

use super::grid::{door, obj, Cell, Grid, DIR_TO_VEC};
use super::EnvState;

/// Side of the agent's view.
pub const VIEW: usize = 7;
/// Bytes in one observation image (7 x 7 x 3).
pub const OBS_LEN: usize = VIEW * VIEW * 3;

/// Byte offset of the agent's view cell `(3, 6)`.
const AGENT_BYTE: usize = 3 * (3 * VIEW + 6);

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

/// `ROW[t][m]` packed as `ABOVE[t << 7 | m]`: for one row of the view whose transparent cells
/// are the bits `t` (bit `vx`) and which starts with the visible cells `m`, the cells of the
/// row above that the reference's two passes over this row make visible. (This row itself
/// ends up visible exactly on `m | ABOVE[..]`.)
static ABOVE: [u8; 1 << 14] = {
    let mut table = [0u8; 1 << 14];
    let mut t = 0;
    while t < 128 {
        let mut m = 0;
        while m < 128 {
            table[t << 7 | m] = row_passes(t as u8, m as u8).1;
            m += 1;
        }
        t += 1;
    }
    table
};

/// The reference's two passes over one row, literally: returns `(row, above)` visibility for
/// transparency `t` and starting visibility `m` (bit `i` = view column `vx = i`).
const fn row_passes(t: u8, m: u8) -> (u8, u8) {
    let (mut row, mut above) = (m, 0u8);
    let mut i = 0;
    while i < VIEW - 1 {
        if row >> i & 1 == 1 && t >> i & 1 == 1 {
            row |= 1 << (i + 1);
            above |= 1 << (i + 1) | 1 << i;
        }
        i += 1;
    }
    let mut i = VIEW - 1;
    while i >= 1 {
        if row >> i & 1 == 1 && t >> i & 1 == 1 {
            row |= 1 << (i - 1);
            above |= 1 << (i - 1) | 1 << i;
        }
        i -= 1;
    }
    (row, above)
}

/// [`Cell::see_behind`] without branches (a mispredicted branch per cell would cost more than
/// the rest of the observation).
#[inline(always)]
fn see_behind(c: Cell) -> u32 {
    ((c.kind != obj::WALL) & ((c.kind != obj::DOOR) | (c.state == door::OPEN))) as u32
}

/// The cell as its three bytes in a little-endian word (fourth byte 0).
#[inline(always)]
fn word(c: Cell) -> u32 {
    c.kind as u32 | (c.color as u32) << 8 | (c.state as u32) << 16
}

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

/// Writes the egocentric observation image of `s` into `out` (byte `(vx*7+vy)*3+c`).
///
/// `see_through_walls` switches the occlusion sweep off, as in Empty, DistShift and GoToDoor.
/// Panics if `s.agent_dir > 3`.
#[inline]
pub fn egocentric(s: &EnvState, see_through_walls: bool, out: &mut [u8; OBS_LEN]) {
    match (see_through_walls, s.agent_dir) {
        (true, 0) => see_through::<0>(s, out),
        (true, 1) => see_through::<1>(s, out),
        (true, 2) => see_through::<2>(s, out),
        (true, 3) => see_through::<3>(s, out),
        (false, 0) => occluded::<0>(s, out),
        (false, 1) => occluded::<1>(s, out),
        (false, 2) => occluded::<2>(s, out),
        (false, 3) => occluded::<3>(s, out),
        (_, d) => panic!("agent_dir {d} is not a direction (0..=3)"),
    }
    // The sweep saw the world content under the agent (always transparent); the carried object
    // replaces that cell only afterwards, as in `gen_obs_grid`.
    let c = s.carrying.unwrap_or(Cell::EMPTY);
    out[AGENT_BYTE..AGENT_BYTE + 3].copy_from_slice(&c.encode());
}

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
    use super::super::grid::{door, Grid};
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::FileFailurePersistence;

    /// The whole sweep through [`ABOVE`]: `transparent` and the result hold view row `vy = j`
    /// in bits `7j..7j+7` (bit `vx` of the row).
    fn sweep_rows(transparent: u64) -> u64 {
        let mut visible = 0u64;
        let mut m = 1u32 << 3;
        for j in (0..VIEW).rev() {
            let t = (transparent >> (7 * j)) as u32 & 0x7f;
            let above = ABOVE[(t << 7 | m) as usize] as u32;
            visible |= ((m | above) as u64) << (7 * j);
            m = above;
        }
        visible
    }

    #[test]
    fn a_row_ends_visible_on_m_or_above() {
        for t in 0..128u8 {
            for m in 0..128u8 {
                let (row, above) = row_passes(t, m);
                assert_eq!(row, m | above, "t={t:#09b} m={m:#09b}");
                assert_eq!(ABOVE[(t as usize) << 7 | m as usize], above);
            }
        }
    }

    /// The table sweep equals the scalar sweep on the 7x7 transparency pattern `bits`.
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
