//! The reference's occlusion sweep (`Grid.process_vis`) on bits: a row's transparent cells
//! form a 7-bit mask `t`, and the cells it starts with visible a mask `m`; what the two
//! passes over the row (left to right, then right to left) make visible in the row above is
//! one lookup, `ABOVE[t][m]`, and the row itself ends up visible exactly on `m | ABOVE[t][m]`
//! (checked exhaustively in the tests). Also the tables that turn the resulting visibility
//! bits into byte masks of the image.
//!
//! # Complexity
//! The tables are built at compile time (2^14 + 2 x 128 entries); a sweep is 7 lookups.

use super::super::grid::{door, obj, Cell};
use super::VIEW;

/// `ROW[t][m]` packed as `ABOVE[t << 7 | m]`: for one row of the view whose transparent cells
/// are the bits `t` (bit `vx`) and which starts with the visible cells `m`, the cells of the
/// row above that the reference's two passes over this row make visible. (This row itself
/// ends up visible exactly on `m | ABOVE[..]`.)
pub(super) static ABOVE: [u8; 1 << 14] = {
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
pub(super) const fn row_passes(t: u8, m: u8) -> (u8, u8) {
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
pub(super) fn see_behind(c: Cell) -> u32 {
    ((c.kind != obj::WALL) & ((c.kind != obj::DOOR) | (c.state == door::OPEN))) as u32
}

/// The cell as its three bytes in a little-endian word (fourth byte 0).
#[inline(always)]
pub(super) fn word(c: Cell) -> u32 {
    c.kind as u32 | (c.color as u32) << 8 | (c.state as u32) << 16
}

/// `EXPAND[m]`: the 7-bit row mask `m` (bit `vx`) spread to image order (bit `7*vx`).
pub(super) const EXPAND: [u64; 128] = {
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

/// A view column's byte mask as [`from_prepared`] applies it: bytes 0..16, then 13..21.
#[repr(C, align(16))]
pub(super) struct ColumnMask {
    pub(super) lo: [u8; 16],
    pub(super) hi: u64,
}

/// [`COLUMN_BYTES`] in the layout of [`ColumnMask`].
pub(super) static COLUMN_MASKS: [ColumnMask; 128] = {
    const Z: ColumnMask = ColumnMask { lo: [0; 16], hi: 0 };
    let mut t = [Z; 128];
    let mut m = 0;
    while m < 128 {
        let w = COLUMN_BYTES[m];
        let mut b = 0;
        while b < 16 {
            // Bytes 0..8 are word 0, bytes 8..16 word 1.
            t[m].lo[b] = (w[b / 8] >> (8 * (b % 8))) as u8;
            b += 1;
        }
        t[m].hi = w[2];
        m += 1;
    }
    t
};

/// `COLUMN_BYTES[m]`: for a view column with visibility bits `m` (bit `vy`), the byte mask of
/// its 21 image bytes, as three little-endian words at byte offsets 0, 8 and 13.
pub(super) const COLUMN_BYTES: [[u64; 3]; 128] = {
    let mut t = [[0u64; 3]; 128];
    let mut m = 0;
    while m < 128 {
        let mut bytes = [0u8; 21];
        let mut j = 0;
        while j < VIEW {
            if m >> j & 1 == 1 {
                bytes[3 * j] = 0xff;
                bytes[3 * j + 1] = 0xff;
                bytes[3 * j + 2] = 0xff;
            }
            j += 1;
        }
        let offs = [0, 8, 13];
        let mut w = 0;
        while w < 3 {
            let mut b = 0;
            while b < 8 {
                t[m][w] |= (bytes[offs[w] + b] as u64) << (8 * b);
                b += 1;
            }
            w += 1;
        }
        m += 1;
    }
    t
};
