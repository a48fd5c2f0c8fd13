//! `_gen_grid` of the five tasks, written once against the [`Draw`] trait so that the same
//! code both samples a layout from a seed (bit-exact with the reference) and enumerates the
//! exact support of `reset` (see [`super::support`]).

use super::grid::{color, door, Cell, Grid};
use super::rng::NumpyRng;
use super::{EnvKind, EnvState, Pos, Variant};

/// The random choices a layout generator makes.
///
/// Each method is one *decision* of the reference generator, at the granularity where the
/// sampler and the enumerator differ: a rejection loop is one decision (uniform over the
/// accepted cells), not an unbounded run of draws.
pub trait Draw {
    /// `integers(low, high)`: uniform in `[low, high)`.
    fn int(&mut self, low: i64, high: i64) -> i64;
    /// `place_obj(top, size)`: a cell uniform over the rectangle's cells that hold no object
    /// and are not the agent's.
    fn place(&mut self, grid: &Grid, agent: Option<Pos>, top: Pos, size: (usize, usize)) -> Pos;
    /// GoToDoor's colour loop: 4 distinct colours, uniform over ordered 4-permutations of the
    /// 6 colours; with `need_red`, redrawn until one of them is red (the paper's fork).
    fn door_colors(&mut self, need_red: bool) -> [u8; 4];
}

/// The reference sampler: the exact draws of minigrid 3.2.0 from numpy's generator.
impl Draw for NumpyRng {
    fn int(&mut self, low: i64, high: i64) -> i64 {
        self.integers(low, high)
    }
    fn place(&mut self, grid: &Grid, agent: Option<Pos>, top: Pos, size: (usize, usize)) -> Pos {
        let (tx, ty) = (top.0 as i64, top.1 as i64);
        let xe = (tx + size.0 as i64).min(grid.width as i64);
        let ye = (ty + size.1 as i64).min(grid.height as i64);
        loop {
            let x = self.integers(tx, xe) as u8;
            let y = self.integers(ty, ye) as u8;
            if !grid.get(x as usize, y as usize).is_empty() || agent == Some((x, y)) {
                continue;
            }
            return (x, y);
        }
    }
    fn door_colors(&mut self, need_red: bool) -> [u8; 4] {
        loop {
            // The colours drawn so far as a bit set, so that a repeat costs no branch: every
            // draw is written to the next free slot, which only a new colour then claims.
            let mut got = [0u8; 4];
            let mut n = 0;
            let mut seen = 0u32;
            while n < 4 {
                let c = color::ALPHABETICAL[self.integers(0, 6) as usize];
                got[n] = c;
                n += (seen >> c & 1 ^ 1) as usize;
                seen |= 1 << c;
            }
            if !need_red || seen >> color::RED & 1 == 1 {
                return got;
            }
        }
    }
}

/// `place_agent(top, size)`: the position (with the agent not yet on the grid), then the
/// direction, in that order.
fn place_agent<D: Draw>(d: &mut D, g: &Grid, top: Pos, size: (usize, usize)) -> (Pos, u8) {
    let pos = d.place(g, None, top, size);
    let dir = d.int(0, 4) as u8;
    (pos, dir)
}

/// Makes `g` an empty grid of size `dims` with `wall_rect(0, 0, room.0, room.1)` drawn on it.
/// 6x6 grids (all of GoToDoor's, whose room is 5 or 6 a side, and Empty's) are copied
/// whole from [`ROOMS_6X6`]: GoToDoor makes a new layout every few steps, and the cell loop
/// and `wall_rect` were about a fifth of one.
fn walled_room(g: &mut Grid, dims: (usize, usize), room: (usize, usize)) {
    (g.width, g.height) = dims;
    g.cells.clear();
    match (dims, room) {
        ((6, 6), (rw @ 5..=6, rh @ 5..=6)) => {
            g.cells.extend_from_slice(&ROOMS_6X6[2 * (rw - 5) + rh - 5]);
        }
        _ => {
            g.cells.resize(dims.0 * dims.1, Cell::EMPTY);
            g.wall_rect(0, 0, room.0, room.1);
        }
    }
}

/// A 6x6 grid with `wall_rect(0, 0, rw, rh)` drawn on it, for `(rw, rh)` in
/// `(5, 5), (5, 6), (6, 5), (6, 6)` (what [`Grid::wall_rect`] draws; checked in the tests).
const ROOMS_6X6: [[Cell; 36]; 4] = [
    walled_6x6(5, 5),
    walled_6x6(5, 6),
    walled_6x6(6, 5),
    walled_6x6(6, 6),
];

const fn walled_6x6(rw: usize, rh: usize) -> [Cell; 36] {
    let mut cells = [Cell::EMPTY; 36];
    let mut i = 0;
    while i < 36 {
        let (x, y) = (i % 6, i / 6);
        if x < rw && y < rh && (x == 0 || y == 0 || x == rw - 1 || y == rh - 1) {
            cells[i] = Cell::WALL;
        }
        i += 1;
    }
    cells
}

/// Runs the task's `_gen_grid` with the choices of `d`.
pub fn generate<D: Draw>(kind: EnvKind, variant: Variant, d: &mut D) -> EnvState {
    let mut st = EnvState::blank(Grid::new(0, 0));
    generate_into(kind, variant, d, &mut st);
    st
}

/// [`generate`] into an existing state, reusing its grid's memory: `reset` runs between every
/// two episodes, and an allocation there is a visible share of a short episode's cost.
pub fn generate_into<D: Draw>(kind: EnvKind, variant: Variant, d: &mut D, out: &mut EnvState) {
    let (w, h) = kind.grid_size(variant);
    let full = (w, h);
    let mut g = std::mem::replace(&mut out.grid, Grid::new(0, 0));
    *out = EnvState::blank(Grid::new(0, 0));
    let st = out;
    match kind {
        EnvKind::Empty => {
            walled_room(&mut g, full, full);
            g.set(w - 2, h - 2, Cell::GOAL);
            (st.agent_pos, st.agent_dir) = place_agent(d, &g, (0, 0), full);
        }
        EnvKind::DoorKey => {
            walled_room(&mut g, full, full);
            g.set(w - 2, h - 2, Cell::GOAL);
            let split = d.int(2, w as i64 - 2) as usize;
            for y in 0..h {
                g.set(split, y, Cell::WALL);
            }
            (st.agent_pos, st.agent_dir) = place_agent(d, &g, (0, 0), (split, h));
            let door_y = d.int(1, h as i64 - 2) as usize;
            g.set(split, door_y, Cell::door(color::YELLOW, door::LOCKED));
            let k = d.place(&g, Some(st.agent_pos), (0, 0), (split, h));
            g.set(k.0 as usize, k.1 as usize, Cell::key(color::YELLOW));
        }
        EnvKind::DistShift1 => {
            walled_room(&mut g, full, full);
            st.agent_pos = (1, 1);
            st.agent_dir = 0;
            g.set(w - 2, 1, Cell::GOAL);
            for i in 0..w - 6 {
                g.set(3 + i, 1, Cell::LAVA);
                g.set(3 + i, 2, Cell::LAVA);
            }
        }
        EnvKind::GoToDoor => {
            let paper = variant == Variant::Paper;
            // The fork never resizes the room; the reference draws each side in {5, 6}.
            let (rw, rh) = if paper {
                (w, h)
            } else {
                (
                    d.int(5, w as i64 + 1) as usize,
                    d.int(5, h as i64 + 1) as usize,
                )
            };
            walled_room(&mut g, full, (rw, rh));
            let doors: [Pos; 4] = [
                (d.int(2, rw as i64 - 2) as u8, 0),
                (d.int(2, rw as i64 - 2) as u8, rh as u8 - 1),
                (0, d.int(2, rh as i64 - 2) as u8),
                (rw as u8 - 1, d.int(2, rh as i64 - 2) as u8),
            ];
            let colors = d.door_colors(paper);
            let state = if paper { door::LOCKED } else { door::CLOSED };
            for (p, &c) in doors.iter().zip(colors.iter()) {
                g.set(p.0 as usize, p.1 as usize, Cell::door(c, state));
            }
            (st.agent_pos, st.agent_dir) = place_agent(d, &g, (0, 0), (rw, rh));
            let t = if paper {
                colors
                    .iter()
                    .position(|&c| c == color::RED)
                    .expect("a red door was drawn")
            } else {
                d.int(0, 4) as usize
            };
            st.target = Some(doors[t]);
            st.target_color = colors[t];
        }
        EnvKind::RedBlueDoors => {
            walled_room(&mut g, full, full);
            let s = h; // the room is `size` x `size`, starting at x = size / 2
            g.wall_rect(s / 2, 0, s, s);
            (st.agent_pos, st.agent_dir) = place_agent(d, &g, (s as u8 / 2, 0), (s, s));
            let ry = d.int(1, s as i64 - 1) as u8;
            let red = (s as u8 / 2, ry);
            g.set(
                red.0 as usize,
                ry as usize,
                Cell::door(color::RED, door::CLOSED),
            );
            let by = d.int(1, s as i64 - 1) as u8;
            let blue = (s as u8 / 2 + s as u8 - 1, by);
            g.set(
                blue.0 as usize,
                by as usize,
                Cell::door(color::BLUE, door::CLOSED),
            );
            st.red_door = Some(red);
            st.blue_door = Some(blue);
        }
    }
    st.grid = g;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walled_rooms_are_wall_rect() {
        for (dims, room) in [
            ((6, 6), (5, 5)),
            ((6, 6), (5, 6)),
            ((6, 6), (6, 5)),
            ((6, 6), (6, 6)),
            ((9, 7), (9, 7)),
            ((12, 6), (12, 6)),
        ] {
            let mut want = Grid::new(dims.0, dims.1);
            want.wall_rect(0, 0, room.0, room.1);
            let mut g = Grid::new(3, 2);
            g.cells[0] = Cell::GOAL;
            walled_room(&mut g, dims, room);
            assert_eq!(g, want, "{dims:?} {room:?}");
        }
    }
}
