//! The prepared grid: the last grid a cache saw, laid out once per direction (`Rotation`):
//! rotated so that every view column is 21 contiguous bytes, bordered with walls so the window
//! never leaves it, and with its transparency as one bit mask per view row. An observation is
//! then seven 21-byte copies; with occlusion the sweep runs on the bit masks and its result is
//! remembered per pose until transparency changes, and the copies are masked. The last few
//! observations are remembered whole, by pose, until the next patch: a pose seen again since
//! is one 147-byte copy (a random policy keeps or regains its pose on most steps).
//!
//! # Complexity
//! Building: O(W H) patches of 4 rotations each. Patching a cell: O(1). An observation: one
//! 147-byte copy if remembered, else 7 copies of 21 bytes (stored twice: to the caller and to
//! the memory), plus a 7-lookup sweep when the pose's remembered one is stale.

use super::super::grid::{Cell, Grid, DIR_TO_VEC};
use super::super::EnvState;
use super::sweep::{see_behind, ABOVE, COLUMN_MASKS, EXPAND};
use super::{OBS_LEN, VIEW};

/// The grid as seen by an agent facing `d`, rotated so that every view column is 21
/// contiguous bytes. With `F = DIR_TO_VEC[d]` and `R = (-F.y, F.x)`, world cell `p` sits at
/// row `u = p.R - sigma_min + 3` and column `v = alpha_max - p.F + 6`; a border of walls
/// (3 rows on each side, 6 columns on the far side) stands for everything outside the grid.
/// An agent at `A` sees view column `vx` in row `su + vx`, columns `v0..v0 + 7`, where
/// `su = A.R - sigma_min` and `v0 = alpha_max - A.F`.
#[derive(Clone, Debug)]
struct Rotation {
    /// Cells per row.
    v_len: usize,
    sigma_min: i32,
    alpha_max: i32,
    /// `(side + 6) x (ahead + 6)` cells, 3 bytes each, row-major.
    image: Vec<u8>,
    /// `transparent[v]`: bit `u` set iff cell `(u, v)` lets light through (the border is
    /// opaque).
    transparent: Vec<u64>,
    /// `u`, `v` of world cell `(x, y)` as `c[0] * x + c[1] * y + c[2]`.
    u_of: [i32; 3],
    v_of: [i32; 3],
}

impl Rotation {
    fn new(d: usize, w: usize, h: usize) -> Rotation {
        let (fx, fy) = DIR_TO_VEC[d];
        let (rx, ry) = (-fy, fx);
        let (w1, h1) = (w as i32 - 1, h as i32 - 1);
        let (s_len, a_len) = if rx != 0 { (w, h) } else { (h, w) };
        let (u_len, v_len) = (s_len + 6, a_len + 6);
        let sigma_min = (rx * w1).min(0) + (ry * h1).min(0);
        let alpha_max = (fx * w1).max(0) + (fy * h1).max(0);
        Rotation {
            v_len,
            sigma_min,
            alpha_max,
            image: Cell::WALL.encode().repeat(u_len * v_len),
            transparent: vec![0; v_len],
            u_of: [rx, ry, 3 - sigma_min],
            v_of: [-fx, -fy, alpha_max + 6],
        }
    }

    #[inline(always)]
    fn set(&mut self, x: usize, y: usize, c: Cell) {
        let (x, y) = (x as i32, y as i32);
        let u = (self.u_of[0] * x + self.u_of[1] * y + self.u_of[2]) as usize;
        let v = (self.v_of[0] * x + self.v_of[1] * y + self.v_of[2]) as usize;
        let o = (u * self.v_len + v) * 3;
        self.image[o..o + 3].copy_from_slice(&c.encode());
        let t = &mut self.transparent[v];
        *t = (*t & !(1u64 << u)) | (see_behind(c) as u64) << u;
    }
}

/// Grids up to this many cells per side are prepared (a rotation's rows, the side plus 6, are
/// the bits of one `u64`).
pub(super) const MAX_PREPARED_SIDE: usize = 58;

/// The prepared grid of one size, mirroring the grid whose bytes are `key`.
#[derive(Clone, Debug)]
pub(super) struct Prepared {
    pub(super) width: usize,
    pub(super) height: usize,
    pub(super) key: Vec<u8>,
    rotations: [Rotation; 4],
    /// Bumped whenever a cell's transparency changes; in `1..=GENERATIONS`.
    generation: u64,
    /// Per pose `(d * height + y) * width + x`: the visible cells (image order, the low 49
    /// bits) and, above them, the generation they were computed at (0: never). One word a
    /// pose rather than two keeps a thousand envs' caches small enough to stay in the CPU's
    /// caches.
    visible: Vec<u64>,
    /// Bumped by every patch: an observation read from this prepared grid depends on nothing
    /// but its bytes (the same since the last bump), the pose and the occlusion flag.
    epoch: u64,
    /// The last observations, by slot of their pose ([`recent_slot`]).
    recent: [Recent; RECENT],
}

/// How many recent observations a prepared grid keeps (direct-mapped by pose): a random
/// policy keeps its pose on about half of the steps (pickup, drop, toggle, done, a blocked
/// forward) and comes back to a recent one on many others.
const RECENT: usize = 8;

/// One remembered observation (without the agent's own cell).
#[derive(Clone, Debug)]
struct Recent {
    /// `epoch << 16 | (pose << 1 | see_through) + 1`; 0: nothing.
    tag: u64,
    image: [u8; OBS_LEN],
}

/// The slot of pose `(d, x, y)` among the [`RECENT`] ones: the poses one turn or one move
/// apart get different slots.
#[inline(always)]
fn recent_slot(d: usize, x: usize, y: usize) -> usize {
    (x + 3 * y + 5 * d) % RECENT
}

/// `*dst = *src` as ten 16-byte moves (the last two overlapping), inline. Why not `*dst =
/// *src`: that is a call of `memcpy` (more than 128 bytes), which costs more than the copy.
/// Straight-line integer moves, every load before any store, so that the compiler does not
/// merge them back into that call.
#[inline(always)]
fn copy_image(dst: &mut [u8; OBS_LEN], src: &[u8; OBS_LEN]) {
    #[inline(always)]
    fn get(src: &[u8; OBS_LEN], o: usize) -> u128 {
        u128::from_le_bytes(src[o..o + 16].try_into().expect("16"))
    }
    #[inline(always)]
    fn put(dst: &mut [u8; OBS_LEN], o: usize, v: u128) {
        dst[o..o + 16].copy_from_slice(&v.to_le_bytes());
    }
    let last = OBS_LEN - 16;
    let (b0, b1, b2, b3, b4) = (
        get(src, 0),
        get(src, 16),
        get(src, 32),
        get(src, 48),
        get(src, 64),
    );
    let (b5, b6, b7, b8, b9) = (
        get(src, 80),
        get(src, 96),
        get(src, 112),
        get(src, 128),
        get(src, last),
    );
    put(dst, 0, b0);
    put(dst, 16, b1);
    put(dst, 32, b2);
    put(dst, 48, b3);
    put(dst, 64, b4);
    put(dst, 80, b5);
    put(dst, 96, b6);
    put(dst, 112, b7);
    put(dst, 128, b8);
    put(dst, last, b9);
}

/// The largest epoch a tag can hold (then every remembered observation is forgotten).
const MAX_EPOCH: u64 = (1 << 47) - 1;

impl Prepared {
    pub(super) fn new(g: &Grid) -> Prepared {
        let mut p = Prepared {
            width: g.width,
            height: g.height,
            key: Cell::WALL.encode().repeat(g.width * g.height),
            rotations: std::array::from_fn(|d| Rotation::new(d, g.width, g.height)),
            generation: 1,
            visible: vec![0; 4 * g.width * g.height],
            epoch: 0,
            recent: std::array::from_fn(|_| Recent {
                tag: 0,
                image: [0; OBS_LEN],
            }),
        };
        for (i, &c) in g.cells.iter().enumerate() {
            p.patch(i, c);
        }
        p
    }

    /// Sets cell `i` (row-major) to `c`; if that changes whether light passes there, every
    /// remembered sweep goes stale.
    pub(super) fn patch(&mut self, i: usize, c: Cell) {
        self.epoch += 1;
        if self.epoch > MAX_EPOCH {
            for r in &mut self.recent {
                r.tag = 0;
            }
            self.epoch = 0;
        }
        let k = &mut self.key[3 * i..3 * i + 3];
        let was = see_behind(Cell {
            kind: k[0],
            color: k[1],
            state: k[2],
        });
        k.copy_from_slice(&c.encode());
        let (x, y) = (i % self.width, i / self.width);
        for r in &mut self.rotations {
            r.set(x, y, c);
        }
        if was == see_behind(c) {
            // The sweep only sees transparency: picking up or dropping a key changes nothing.
            return;
        }
        self.generation += 1;
        if self.generation > GENERATIONS {
            // Generations run out: forget everything rather than trust an old one.
            self.visible.fill(0);
            self.generation = 1;
        }
    }

    /// Brings the prepared grid to `g` (same size) by patching every cell that differs.
    pub(super) fn sync(&mut self, g: &Grid) {
        for (i, &c) in g.cells.iter().enumerate() {
            if self.key[3 * i..3 * i + 3] != c.encode() {
                self.patch(i, c);
            }
        }
    }
}

/// The bits of a 7x7 visibility mask.
const VISIBLE_BITS: u32 = 49;
/// The generations a remembered sweep can be tagged with (the bits above the mask).
pub(super) const GENERATIONS: u64 = (1 << (64 - VISIBLE_BITS)) - 1;

/// The observation from the prepared grid, without the agent's own cell (the agent must be
/// inside the grid). One code path for the four directions: the direction only picks the
/// rotation and the agent's coordinates in it.
#[inline(always)]
pub(super) fn from_prepared(
    p: &mut Prepared,
    s: &EnvState,
    see_through: bool,
    out: &mut [u8; OBS_LEN],
) {
    let d = s.agent_dir as usize & 3;
    let (x, y) = (s.agent_pos.0 as usize, s.agent_pos.1 as usize);
    let pose = (d * p.height + y) * p.width + x;
    let tag = p.epoch << 16 | ((pose << 1 | see_through as usize) + 1) as u64;
    let slot = recent_slot(d, x, y);
    if p.recent[slot].tag == tag {
        copy_image(out, &p.recent[slot].image);
        return;
    }
    let r = &p.rotations[d];
    let (ax, ay) = (x as i32, y as i32);
    let (fx, fy) = DIR_TO_VEC[d];
    let (rx, ry) = (-fy, fx);
    let su = (rx * ax + ry * ay - r.sigma_min) as usize;
    let v0 = (r.alpha_max - (fx * ax + fy * ay)) as usize;
    let stride = 3 * r.v_len;
    // View column vx: row su + vx of the rotation, 21 bytes from column v0. (A local slice, so
    // that the stores to `out` do not make the compiler reload the image's address, and one
    // bounds check for the seven columns instead of two a column.)
    let o = su * stride + 3 * v0;
    let window: &[u8] = &r.image[o..o + (VIEW - 1) * stride + 21];
    let column = |vx: usize| -> &[u8; 21] {
        // Folds away: the callers' loops run `vx` over `0..VIEW`.
        assert!(vx < VIEW);
        // SAFETY: `vx <= 6`, so `vx * stride + 21 <= 6 * stride + 21 = window.len()`.
        unsafe { &*window.as_ptr().add(vx * stride).cast::<[u8; 21]>() }
    };
    // Each column goes to `out` and to the slot: written twice rather than copied after,
    // because a copy's 16-byte loads would straddle the columns' stores just made.
    let recent = &mut p.recent[slot];
    recent.tag = tag;
    let kept = &mut recent.image;
    if see_through {
        for (vx, (col, keep)) in out
            .chunks_exact_mut(21)
            .zip(kept.chunks_exact_mut(21))
            .enumerate()
        {
            let src = column(vx);
            col[..16].copy_from_slice(&src[..16]);
            col[13..].copy_from_slice(&src[13..]);
            keep[..16].copy_from_slice(&src[..16]);
            keep[13..].copy_from_slice(&src[13..]);
        }
        return;
    }
    let memo = p.visible[pose];
    let visible = match memo >> VISIBLE_BITS {
        g if g == p.generation => memo & ((1 << VISIBLE_BITS) - 1),
        _ => {
            let rows = &r.transparent[v0..v0 + VIEW];
            let mut m: u32 = 1 << 3; // the agent's cell
            let mut visible = 0u64; // image order
            for j in (0..VIEW).rev() {
                let t = (rows[j] >> su) as u32 & 0x7f;
                let above = ABOVE[(t << 7 | m) as usize] as u32;
                visible |= EXPAND[(m | above) as usize] << j;
                m = above;
            }
            p.visible[pose] = p.generation << VISIBLE_BITS | visible;
            visible
        }
    };
    for (vx, (col, keep)) in out
        .chunks_exact_mut(21)
        .zip(kept.chunks_exact_mut(21))
        .enumerate()
    {
        let src = column(vx);
        let mask = &COLUMN_MASKS[(visible >> (7 * vx)) as usize & 0x7f];
        // Bytes 0..16 as one 16-byte block (the loop is one vector `and`), then 13..21.
        let lo: &[u8; 16] = src[..16].try_into().expect("16");
        let mut x = [0u8; 16];
        for k in 0..16 {
            x[k] = lo[k] & mask.lo[k];
        }
        col[..16].copy_from_slice(&x);
        keep[..16].copy_from_slice(&x);
        let hi = u64::from_le_bytes(src[13..21].try_into().expect("8")) & mask.hi;
        col[13..].copy_from_slice(&hi.to_le_bytes());
        keep[13..].copy_from_slice(&hi.to_le_bytes());
    }
}
