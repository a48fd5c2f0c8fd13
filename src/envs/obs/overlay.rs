//! Observations without occlusion as a shared base image plus a few cells
//! ([`Overlay`]), for vector envs of tasks whose grids differ in a few objects on one of a few
//! plans (GoToDoor: 4 room sizes, 4 doors of random positions and colours, a new layout
//! every few steps, so that no grid lives long enough to be prepared for itself).
//!
//! A grid splits into its *plan*, which cells are not empty, and its *objects*, the cells
//! that are neither empty nor walls ([`Cell::WALL`]). Per thread and per plan ([`Base`]) the
//! observation of the plan's cells all made walls is kept for every pose, with, per pose,
//! where each grid cell lands in the view. Without occlusion an observation is then the
//! pose's base image with each object written over it (so an object in a wall, such as a
//! door, does not make a plan of its own). The split is redone only when the grid changes (the env
//! keeps a copy of the grid it split).
//!
//! # Complexity
//! Unchanged grid: one comparison of the grid's bytes, a 147-byte copy and one lookup and
//! 3-byte store per object. Changed grid: O(W H) to split it, plus O(W H) observations for a
//! plan new to the thread.

use std::sync::Arc;

use super::super::grid::{Cell, Grid, DIR_TO_VEC};
use super::super::EnvState;
use super::bytes::{cell_bytes, same_bytes};
use super::direct::direct;
use super::{AGENT_BYTE, OBS_LEN, VIEW};

/// Objects an overlaid grid may have (more: the caller observes directly).
const MAX_OBJECTS: usize = 8;
/// Cells an overlaid grid may have (a plan is 3 bits a cell of one `u128`).
const MAX_CELLS: usize = 42;
/// Bytes of an env's copy of its grid: whole 16-byte blocks for [`byte_matches_in`].
const KEY_LEN: usize = 128;
/// Entries per pose of [`Base::window`]: a power of two above [`MAX_CELLS`].
const WINDOW_ROW: usize = 64;
const _: () = assert!(MAX_CELLS <= WINDOW_ROW && WINDOW_ROW.is_power_of_two());
/// Wall plans kept per thread.
const MAX_BASES: usize = 16;
/// The view cell (`7 * vx + vy`) of a grid cell outside the window: the agent's own, which
/// the caller overwrites afterwards, so that objects need no branch.
const OUTSIDE: u8 = (AGENT_BYTE / 3) as u8;

/// One plan's observations, for every pose.
pub(super) struct Base {
    dims: (usize, usize),
    /// Bit `3i` set iff cell `i` is empty.
    empty: u128,
    /// Per pose `(d * h + y) * w + x`: the observation of the plan's cells all made walls.
    images: Vec<[u8; OBS_LEN]>,
    /// Per pose, per grid cell (row-major): its view cell `7 * vx + vy`, or [`OUTSIDE`]
    /// (a row of [`WINDOW_ROW`] entries per pose, so that a cell index needs no bounds check).
    window: Vec<[u8; WINDOW_ROW]>,
}

impl Base {
    fn new(dims: (usize, usize), empty: u128) -> Base {
        let (w, h) = dims;
        let mut g = Grid::new(w, h);
        for (i, c) in g.cells.iter_mut().enumerate() {
            if empty >> (3 * i) & 1 == 0 {
                *c = Cell::WALL;
            }
        }
        let mut s = EnvState::blank(g);
        let poses = 4 * w * h;
        let mut images = vec![[0u8; OBS_LEN]; poses];
        let mut window = vec![[OUTSIDE; WINDOW_ROW]; poses];
        for (d, &(fx, fy)) in DIR_TO_VEC.iter().enumerate() {
            let (rx, ry) = (-fy, fx);
            for y in 0..h {
                for x in 0..w {
                    let pose = (d * h + y) * w + x;
                    s.agent_pos = (x as u8, y as u8);
                    s.agent_dir = d as u8;
                    direct(&s, true, &mut images[pose]);
                    for (i, k) in window[pose][..w * h].iter_mut().enumerate() {
                        let (dx, dy) = ((i % w) as i32 - x as i32, (i / w) as i32 - y as i32);
                        let ahead = dx * fx + dy * fy;
                        let vx = dx * rx + dy * ry + 3;
                        if (0..VIEW as i32).contains(&ahead) && (0..VIEW as i32).contains(&vx) {
                            *k = (VIEW as i32 * vx + 6 - ahead) as u8;
                        }
                    }
                }
            }
        }
        Base {
            dims,
            empty,
            images,
            window,
        }
    }
}

/// The plans of one thread (built once, then only read: envs hold them by [`Arc`]).
struct Bases {
    bases: Vec<Arc<Base>>,
    /// The entry replaced next once [`MAX_BASES`] are kept.
    victim: usize,
}

thread_local! {
    static BASES: std::cell::RefCell<Bases> = const {
        std::cell::RefCell::new(Bases { bases: Vec::new(), victim: 0 })
    };
}

/// The base of the plan, made now if it is new to this thread.
fn find(dims: (usize, usize), empty: u128) -> Arc<Base> {
    BASES.with(|t| {
        let t = &mut *t.borrow_mut();
        if let Some(b) = t.bases.iter().find(|b| b.dims == dims && b.empty == empty) {
            return b.clone();
        }
        let b = Arc::new(Base::new(dims, empty));
        if t.bases.len() < MAX_BASES {
            t.bases.push(b.clone());
        } else {
            t.victim = (t.victim + 1) % MAX_BASES;
            t.bases[t.victim] = b.clone();
        }
        b
    })
}

/// Bases an env keeps itself, the one in use first: a new layout usually has one of the
/// last few plans (GoToDoor: 4 in all), found then without the thread's table (a
/// thread-local lookup and two atomic reference-count updates).
const RECENT: usize = 4;

/// One env's split of its grid.
pub(super) struct Overlay {
    /// The grid split last (its bytes, then arbitrary ones) and its size.
    key: [u8; KEY_LEN],
    dims: (usize, usize),
    /// Whether `recent[0]` is the base of the grid split last; false: observe directly.
    active: bool,
    /// The last plans' bases, most recent first.
    recent: [Option<Arc<Base>>; RECENT],
    /// The objects: the cell's index (row-major) in the low byte, its encoding above (one
    /// load per object).
    objects: [u32; MAX_OBJECTS],
    count: usize,
}

impl Overlay {
    pub(super) const EMPTY: Overlay = Overlay {
        key: [0; KEY_LEN],
        dims: (0, 0),
        active: false,
        recent: [const { None }; RECENT],
        objects: [0; MAX_OBJECTS],
        count: 0,
    };

    /// Writes the observation of `s` without occlusion and without the agent's own cell;
    /// false if the caller must compute it directly. The agent must be inside the grid.
    #[inline(always)]
    pub(super) fn observe(&mut self, s: &EnvState, out: &mut [u8; OBS_LEN]) -> bool {
        let g = &s.grid;
        let bytes = cell_bytes(&g.cells);
        if bytes.len() > 3 * MAX_CELLS {
            return false;
        }
        if self.dims != (g.width, g.height) || !same_bytes(&self.key[..bytes.len()], bytes) {
            self.split(g);
        }
        let (true, Some(b)) = (self.active, &self.recent[0]) else {
            return false;
        };
        let (w, h) = self.dims;
        let (x, y) = (s.agent_pos.0 as usize, s.agent_pos.1 as usize);
        let pose = ((s.agent_dir as usize & 3) * h + y) * w + x;
        copy_image(out, &b.images[pose]);
        let window = &b.window[pose];
        let cells = as_cells(out);
        for &o in &self.objects[..self.count] {
            let [_, kind, color, state] = o.to_le_bytes();
            cells[window[o as usize % WINDOW_ROW] as usize] = [kind, color, state];
        }
        true
    }

    /// Splits `g` into plan and objects and finds (or makes) the plan's base.
    #[cold]
    fn split(&mut self, g: &Grid) {
        let bytes = cell_bytes(&g.cells);
        match bytes.len() {
            // 6 x 6 (GoToDoor): straight-line moves (the compiler would call `memcpy`).
            108 => copy_prefix::<108>(&mut self.key, bytes),
            n => self.key[..n].copy_from_slice(bytes),
        }
        self.dims = (g.width, g.height);
        self.active = false;
        self.count = 0;
        let n = g.cells.len();
        if n > MAX_CELLS || n != g.width * g.height {
            return;
        }
        let (empty, wall) = byte_matches_in(&self.key, bytes.len());
        // Bit 3i for cell i: its three bytes all match.
        let cells = CELL_BITS & ((1u128 << (3 * n)) - 1);
        let all3 = |m: u128| m & m >> 1 & m >> 2 & cells;
        let (empty, wall) = (all3(empty), all3(wall));
        let objects = cells & !empty & !wall;
        // The objects, low half of the mask then high half (plain 64-bit loops), counted in
        // a local (a store through `self` per object was reloaded each time).
        let mut found = [0u32; MAX_OBJECTS];
        let mut count = 0;
        for (offset, mut m) in [(0, objects as u64), (64, (objects >> 64) as u64)] {
            while m != 0 {
                if count == MAX_OBJECTS {
                    return;
                }
                let i = (offset + m.trailing_zeros() as usize) / 3;
                m &= m - 1;
                let c = &self.key[3 * i..3 * i + 3];
                found[count] = u32::from_le_bytes([i as u8, c[0], c[1], c[2]]);
                count += 1;
            }
        }
        self.objects = found;
        self.count = count;
        let dims = self.dims;
        // Which of the recent bases is the plan's, as a bit set: every slot compared without
        // an early exit (the plans of random layouts make a search's exit unpredictable).
        let mut hits = 0u32;
        for (j, b) in self.recent.iter().enumerate() {
            let is_plan = b
                .as_ref()
                .is_some_and(|b| (b.dims == dims) & (b.empty == empty));
            hits |= (is_plan as u32) << j;
        }
        match hits.trailing_zeros() as usize {
            j if j < RECENT => self.recent.swap(0, j),
            _ => {
                // The new base first, the others one slot down, the last one dropped.
                let mut carry = Some(find(dims, empty));
                for slot in &mut self.recent {
                    carry = std::mem::replace(slot, carry);
                }
            }
        }
        self.active = true;
    }
}

/// Bits `3i` for `i` in `0..42`.
const CELL_BITS: u128 = {
    let mut m = 0u128;
    let mut i = 0;
    while i < 42 {
        m |= 1 << (3 * i);
        i += 1;
    }
    m
};

/// The 16-byte pattern of `c` repeated, starting at byte `phase` of its encoding.
const fn pattern(c: Cell, phase: usize) -> [u8; 16] {
    let e = c.encode();
    let mut p = [0u8; 16];
    let mut b = 0;
    while b < 16 {
        p[b] = e[(phase + b) % 3];
        b += 1;
    }
    p
}

/// The patterns of the empty cell and the wall at the three phases.
const PATTERNS: [[[u8; 16]; 3]; 2] = [
    [
        pattern(Cell::EMPTY, 0),
        pattern(Cell::EMPTY, 1),
        pattern(Cell::EMPTY, 2),
    ],
    [
        pattern(Cell::WALL, 0),
        pattern(Cell::WALL, 1),
        pattern(Cell::WALL, 2),
    ],
];

/// For grid bytes `bytes` (at most `3 * MAX_CELLS`): bit `b` set where byte `b` equals byte
/// `b % 3` of the empty cell's encoding, and of the wall's. Bits past the end are arbitrary.
#[cfg(test)]
pub(super) fn byte_matches(bytes: &[u8]) -> (u128, u128) {
    let mut buf = [0u8; KEY_LEN];
    buf[..bytes.len()].copy_from_slice(bytes);
    byte_matches_in(&buf, bytes.len())
}

/// [`byte_matches`] of the first `len` bytes of `buf` (all of `buf` is compared: a loop of
/// constant length unrolls with constant shifts, which a `len`-long one did not).
#[inline(always)]
fn byte_matches_in(buf: &[u8; KEY_LEN], len: usize) -> (u128, u128) {
    debug_assert!(len <= KEY_LEN);
    let (mut empty, mut wall) = (0u128, 0u128);
    for k in 0..KEY_LEN / 16 {
        let chunk: &[u8; 16] = buf[16 * k..16 * k + 16].try_into().expect("16 bytes");
        // A chunk starts at byte 16k, which is byte (16k) % 3 = k % 3 of its cell.
        let (e, w) = (
            eq_mask(chunk, &PATTERNS[0][k % 3]),
            eq_mask(chunk, &PATTERNS[1][k % 3]),
        );
        empty |= (e as u128) << (16 * k);
        wall |= (w as u128) << (16 * k);
    }
    (empty, wall)
}

/// Bit `b` set where `a[b] == p[b]`.
#[inline(always)]
fn eq_mask(a: &[u8; 16], p: &[u8; 16]) -> u16 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_cmpeq_epi8, _mm_loadu_si128, _mm_movemask_epi8};
        // SAFETY: SSE2 is part of x86_64; both loads read 16 bytes of 16-byte arrays.
        unsafe {
            let x = _mm_loadu_si128(a.as_ptr().cast());
            let y = _mm_loadu_si128(p.as_ptr().cast());
            _mm_movemask_epi8(_mm_cmpeq_epi8(x, y)) as u16
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let mut m = 0u16;
        for b in 0..16 {
            m |= ((a[b] == p[b]) as u16) << b;
        }
        m
    }
}

/// The image as its 49 cells of 3 bytes.
#[inline(always)]
fn as_cells(out: &mut [u8; OBS_LEN]) -> &mut [[u8; 3]; OBS_LEN / 3] {
    let (cells, rest) = out.as_chunks_mut::<3>();
    debug_assert!(rest.is_empty());
    cells.try_into().expect("49 cells")
}

/// `out[..N] = src` (`N >= 16`), as straight-line 16-byte moves, the last overlapping.
#[inline(always)]
fn copy_prefix<const N: usize>(out: &mut [u8; KEY_LEN], src: &[u8]) {
    let src: &[u8; N] = src.try_into().expect("N bytes");
    let mut i = 0;
    while i < N {
        let j = i.min(N - 16);
        out[j..j + 16].copy_from_slice(&src[j..j + 16]);
        i += 16;
    }
}

/// `*out = *src`, as straight-line 16-byte moves (the compiler would call `memcpy`).
#[inline(always)]
fn copy_image(out: &mut [u8; OBS_LEN], src: &[u8; OBS_LEN]) {
    for k in 0..OBS_LEN / 16 {
        out[16 * k..16 * k + 16].copy_from_slice(&src[16 * k..16 * k + 16]);
    }
    out[OBS_LEN - 16..].copy_from_slice(&src[OBS_LEN - 16..]);
}
