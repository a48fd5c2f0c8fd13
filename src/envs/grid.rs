//! The static vocabulary of MiniGrid: cells, colours, directions, the grid itself.
//!
//! A [`Cell`] *is* its reference encoding `(type, color, state)`, so encoding a grid or an
//! observation is a copy, and two states are equal exactly when their encodings are.

/// Object type indices (`OBJECT_TO_IDX` in the reference).
pub mod obj {
    /// Not visible (observation only).
    pub const UNSEEN: u8 = 0;
    /// No object.
    pub const EMPTY: u8 = 1;
    /// Wall.
    pub const WALL: u8 = 2;
    /// Floor tile.
    pub const FLOOR: u8 = 3;
    /// Door.
    pub const DOOR: u8 = 4;
    /// Key.
    pub const KEY: u8 = 5;
    /// Ball.
    pub const BALL: u8 = 6;
    /// Box.
    pub const BOX: u8 = 7;
    /// Goal square.
    pub const GOAL: u8 = 8;
    /// Lava.
    pub const LAVA: u8 = 9;
    /// The agent (full-grid encoding only).
    pub const AGENT: u8 = 10;
}

/// Colour indices (`COLOR_TO_IDX`).
pub mod color {
    /// red
    pub const RED: u8 = 0;
    /// green
    pub const GREEN: u8 = 1;
    /// blue
    pub const BLUE: u8 = 2;
    /// purple
    pub const PURPLE: u8 = 3;
    /// yellow
    pub const YELLOW: u8 = 4;
    /// grey
    pub const GREY: u8 = 5;
    /// Names by colour index.
    pub const NAMES: [&str; 6] = ["red", "green", "blue", "purple", "yellow", "grey"];
    /// The reference's `COLOR_NAMES` list that random colour draws index into. It is
    /// alphabetical, so index `i` of a draw is colour `ALPHABETICAL[i]`, not colour `i`.
    pub const ALPHABETICAL: [u8; 6] = [BLUE, GREEN, GREY, PURPLE, RED, YELLOW];
}

/// Door states (`STATE_TO_IDX`).
pub mod door {
    /// Open.
    pub const OPEN: u8 = 0;
    /// Closed, not locked.
    pub const CLOSED: u8 = 1;
    /// Locked.
    pub const LOCKED: u8 = 2;
}

/// `DIR_TO_VEC`: 0 = +x (east), 1 = +y (down), 2 = -x, 3 = -y.
pub const DIR_TO_VEC: [(i32, i32); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];

/// One grid cell, stored as its reference encoding `(type, color, state)`.
///
/// `repr(C)`: three bytes in this order with no padding, so a slice of cells can be read as
/// its encoding bytes (the observation code does, see `obs`).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug, Default)]
#[repr(C)]
pub struct Cell {
    /// Object type index ([`obj`]).
    pub kind: u8,
    /// Colour index ([`color`]).
    pub color: u8,
    /// State: door state ([`door`]), 0 for every other object.
    pub state: u8,
}

impl Cell {
    /// The empty cell, `(1, 0, 0)`.
    pub const EMPTY: Cell = Cell {
        kind: obj::EMPTY,
        color: 0,
        state: 0,
    };
    /// A grey wall, `(2, 5, 0)`.
    pub const WALL: Cell = Cell {
        kind: obj::WALL,
        color: color::GREY,
        state: 0,
    };
    /// The green goal, `(8, 1, 0)`.
    pub const GOAL: Cell = Cell {
        kind: obj::GOAL,
        color: color::GREEN,
        state: 0,
    };
    /// Lava, `(9, 0, 0)`.
    pub const LAVA: Cell = Cell {
        kind: obj::LAVA,
        color: color::RED,
        state: 0,
    };
    /// The hidden cell of an observation, `(0, 0, 0)`.
    pub const UNSEEN: Cell = Cell {
        kind: obj::UNSEEN,
        color: 0,
        state: 0,
    };

    /// A door of colour `c` in state `s`.
    pub const fn door(c: u8, s: u8) -> Cell {
        Cell {
            kind: obj::DOOR,
            color: c,
            state: s,
        }
    }
    /// A key of colour `c`.
    pub const fn key(c: u8) -> Cell {
        Cell {
            kind: obj::KEY,
            color: c,
            state: 0,
        }
    }
    /// The `(type, color, state)` triple.
    pub const fn encode(self) -> [u8; 3] {
        [self.kind, self.color, self.state]
    }
    /// Parses a triple, rejecting codes outside the reference tables.
    pub fn decode(t: [u8; 3]) -> Option<Cell> {
        let c = Cell {
            kind: t[0],
            color: t[1],
            state: t[2],
        };
        let ok = t[0] <= obj::AGENT && t[1] <= color::GREY && t[2] <= door::LOCKED;
        ok.then_some(c)
    }
    /// No object here (an empty cell).
    pub const fn is_empty(self) -> bool {
        self.kind == obj::EMPTY
    }
    /// The agent may stand here (`can_overlap`, or no object).
    pub const fn can_overlap(self) -> bool {
        match self.kind {
            obj::EMPTY | obj::FLOOR | obj::GOAL | obj::LAVA => true,
            obj::DOOR => self.state == door::OPEN,
            _ => false,
        }
    }
    /// Light passes through (`see_behind`, or no object).
    pub const fn see_behind(self) -> bool {
        match self.kind {
            obj::WALL => false,
            obj::DOOR => self.state == door::OPEN,
            _ => true,
        }
    }
    /// The object can be picked up.
    pub const fn can_pickup(self) -> bool {
        matches!(self.kind, obj::KEY | obj::BALL | obj::BOX)
    }
}

/// A rectangular grid of cells, row-major: `cells[y * width + x]`.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct Grid {
    /// Number of columns.
    pub width: usize,
    /// Number of rows.
    pub height: usize,
    /// The cells, row-major.
    pub cells: Vec<Cell>,
}

/// The cells' bytes go to the hasher in one slice per 16 cells: the derived hash fed it one
/// byte at a time, three calls a cell, and was the largest cost of enumerating GoToDoor's
/// initial states into layout classes.
impl std::hash::Hash for Grid {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        h.write_usize(self.width);
        h.write_usize(self.height);
        let mut buf = [0u8; 48];
        for cells in self.cells.chunks(16) {
            for (b, c) in buf.chunks_exact_mut(3).zip(cells) {
                b.copy_from_slice(&[c.kind, c.color, c.state]);
            }
            h.write(&buf[..3 * cells.len()]);
        }
    }
}

impl Grid {
    /// An all-empty grid.
    pub fn new(width: usize, height: usize) -> Grid {
        Grid {
            width,
            height,
            cells: vec![Cell::EMPTY; width * height],
        }
    }
    /// The cell at `(x, y)`; panics outside the grid (callers check bounds).
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> Cell {
        self.cells[y * self.width + x]
    }
    /// The cell at signed `(x, y)`, with cells outside the grid reading as walls, as the
    /// reference's `Grid.slice` does.
    #[inline]
    pub fn get_or_wall(&self, x: i32, y: i32) -> Cell {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            Cell::WALL
        } else {
            self.cells[y as usize * self.width + x as usize]
        }
    }
    /// Sets the cell at `(x, y)`.
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, c: Cell) {
        self.cells[y * self.width + x] = c;
    }
    /// `wall_rect(x, y, w, h)`: the outline of a rectangle, in walls.
    pub fn wall_rect(&mut self, x: usize, y: usize, w: usize, h: usize) {
        for i in x..x + w {
            self.set(i, y, Cell::WALL);
            self.set(i, y + h - 1, Cell::WALL);
        }
        for j in y..y + h {
            self.set(x, j, Cell::WALL);
            self.set(x + w - 1, j, Cell::WALL);
        }
    }
    /// The reference's `grid.encode().tolist()` layout: `G[x][y] = [type, color, state]`.
    pub fn encode_xy(&self) -> Vec<Vec<[u8; 3]>> {
        (0..self.width)
            .map(|x| (0..self.height).map(|y| self.get(x, y).encode()).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_inverts_encode() {
        for c in [
            Cell::EMPTY,
            Cell::WALL,
            Cell::GOAL,
            Cell::LAVA,
            Cell::door(4, 2),
            Cell::key(4),
        ] {
            assert_eq!(Cell::decode(c.encode()), Some(c));
        }
        assert_eq!(Cell::decode([11, 0, 0]), None);
    }
}
