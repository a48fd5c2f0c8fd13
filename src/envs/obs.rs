//! Observations: the egocentric 7x7x3 image exactly as `MiniGridEnv.gen_obs` computes it,
//! and the full-grid encoding of `FullyObsWrapper`.
//!
//! # How it is made fast
//! The reference slices a 7x7 window out of the grid, rotates it, runs a row-by-row flood fill
//! (`Grid.process_vis`) and encodes the visible cells. Here there are two paths, both exact:
//!
//! - **Prepared grid** (the usual case: many steps on one grid). A cache (`Cache`) keeps the
//!   last grid it saw laid out once per direction (`Rotation`): rotated so that every view column
//!   is 21 contiguous bytes, bordered with walls so the window never leaves it, and with its
//!   transparency as one bit mask per view row. An observation is then seven 21-byte copies.
//!   With occlusion, the sweep runs on the bit masks (below) and its result is remembered per
//!   pose until transparency changes, and the copies are masked. The prepared grid is
//!   compared with the whole grid on every call and patched when a few cells changed (a step
//!   changes at most one); a grid that differs more (a new episode, another env stepped on the
//!   same thread) is observed directly until that has cost as much as preparing it would (see
//!   `Cache`). Each [`super::Env`] owns such a cache (`EnvCache`, used by `Env::obs_image`
//!   without a thread-local lookup); [`egocentric`], which has only the state, uses one per
//!   thread.
//! - **Direct** (everything else): the direction is a const generic, so each rotation is its
//!   own code, and only the world cells inside both the window and the grid are read. Without
//!   occlusion the image starts as an all-wall window and the in-grid cells are written over
//!   it; with occlusion the image starts unseen, the view is swept row by row from the agent
//!   outwards, only visible cells are written, and the sweep stops at the first row nothing
//!   reaches.
//!
//! **The sweep on bits.** A row's transparent cells form a 7-bit mask `t`, and the cells it
//! starts with visible a mask `m`; what the reference's two passes over the row (left to
//! right, then right to left) make visible in the row above is one lookup, `ABOVE[t][m]`, and
//! the row itself ends up visible exactly on `m | ABOVE[t][m]` (checked exhaustively in the
//! tests).
//!
//! Both paths are checked against a direct transcription of the reference (kept under
//! `#[cfg(test)]`) by proptests here and in `tests/all/env_props.rs`.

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

// ---------------------------------------------------------------------------------------------
// The prepared grid: the last grid its cache saw, laid out once per direction so that
// an observation is seven 21-byte copies (plus the sweep when occlusion is on, itself
// remembered per pose until the grid changes).
// ---------------------------------------------------------------------------------------------

/// The cells as their encoding bytes, `(type, color, state)` per cell.
#[inline(always)]
fn cell_bytes(cells: &[Cell]) -> &[u8] {
    const _: () = assert!(std::mem::size_of::<Cell>() == 3 && std::mem::align_of::<Cell>() == 1);
    let len = std::mem::size_of_val(cells);
    // SAFETY: `Cell` is `#[repr(C)]` with three `u8` fields and (checked above) size 3 and
    // alignment 1, so it has no padding: `cells` is `len = 3 * cells.len()` initialised bytes,
    // and every byte value is a valid `u8`. The result borrows `cells`, which cannot change
    // meanwhile.
    unsafe { std::slice::from_raw_parts(cells.as_ptr().cast::<u8>(), len) }
}

/// `a == b` for byte strings, without a call or an early exit: 16 bytes at a time (the last
/// block overlapping its predecessor), straight-line code for the grid sizes of the tasks.
#[inline(always)]
fn same_bytes(a: &[u8], b: &[u8]) -> bool {
    #[inline(always)]
    fn fixed<const N: usize>(a: &[u8], b: &[u8]) -> bool {
        let (a, b): (&[u8; N], &[u8; N]) = (a.try_into().expect("N"), b.try_into().expect("N"));
        let mut acc = [0u8; 16];
        let mut i = 0;
        while i < N {
            let j = i.min(N - 16);
            for k in 0..16 {
                acc[k] |= a[j + k] ^ b[j + k];
            }
            i += 16;
        }
        acc == [0; 16]
    }
    if a.len() != b.len() {
        return false;
    }
    match a.len() {
        108 => fixed::<108>(a, b), // 6 x 6
        147 => fixed::<147>(a, b), // 7 x 7
        189 => fixed::<189>(a, b), // 9 x 7
        216 => fixed::<216>(a, b), // 12 x 6
        _ => a == b,
    }
}

/// Up to `limit <= N` indices of the cells where the encodings `a` and `b` (same length)
/// differ, in increasing order, and how many differ, counting no further than `limit + 1`.
fn changed_cells<const N: usize>(a: &[u8], b: &[u8], limit: usize) -> ([usize; N], usize) {
    let limit = limit.min(N);
    let mut found = [0usize; N];
    let mut n = 0;
    // The differing bytes, in increasing order, eight at a time then the tail; each adds its
    // cell unless it is the last one added.
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail = a.len() - ca.remainder().len();
    let words = ca.zip(cb).enumerate().map(|(k, (x, y))| {
        let word = |c: &[u8]| u64::from_le_bytes(c.try_into().expect("8 bytes"));
        (8 * k, word(x) ^ word(y))
    });
    let last = std::iter::once((tail, {
        let mut d = 0u64;
        for (j, (x, y)) in a[tail..].iter().zip(&b[tail..]).enumerate() {
            d |= ((x ^ y) as u64) << (8 * j);
        }
        d
    }));
    for (base, mut d) in words.chain(last) {
        while d != 0 {
            let byte = d.trailing_zeros() as usize / 8;
            d &= !(0xff << (8 * byte));
            let cell = (base + byte) / 3;
            if n > 0 && found[n - 1] == cell {
                continue;
            }
            if n == limit {
                return (found, limit + 1);
            }
            found[n] = cell;
            n += 1;
        }
    }
    (found, n)
}

/// How many cells differ between the encodings `a` and `b` (same length).
fn count_changed(a: &[u8], b: &[u8]) -> usize {
    let cell = |c: &[u8]| -> [u8; 3] { c.try_into().expect("3 bytes") };
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .filter(|(x, y)| cell(x) != cell(y))
        .count()
}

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
const MAX_PREPARED_SIDE: usize = 58;

/// How many cells are worth patching into the prepared grid instead of one direct
/// observation, without and with occlusion (set by timing the random-policy benchmark: a
/// patch is about 100 instructions, a direct observation about 400 and 1100, but the direct
/// path also branches much more).
const PATCHES_PER_DIRECT: [usize; 2] = [8, 11];

/// The largest of [`PATCHES_PER_DIRECT`].
const MAX_PATCH: usize = 11;

/// The prepared grid of one size, mirroring the grid whose bytes are `key`.
#[derive(Clone, Debug)]
struct Prepared {
    width: usize,
    height: usize,
    key: Vec<u8>,
    rotations: [Rotation; 4],
    /// Bumped whenever a cell changes; never 0.
    generation: u32,
    /// Per pose `(d * height + y) * width + x`: the visible cells (image order) and the
    /// generation they were computed at (0: never).
    visible: Vec<(u32, u64)>,
}

impl Prepared {
    fn new(g: &Grid) -> Prepared {
        let mut p = Prepared {
            width: g.width,
            height: g.height,
            key: Cell::WALL.encode().repeat(g.width * g.height),
            rotations: std::array::from_fn(|d| Rotation::new(d, g.width, g.height)),
            generation: 1,
            visible: vec![(0, 0); 4 * g.width * g.height],
        };
        for (i, &c) in g.cells.iter().enumerate() {
            p.patch(i, c);
        }
        p
    }

    /// Sets cell `i` (row-major) to `c`; if that changes whether light passes there, every
    /// remembered sweep goes stale.
    fn patch(&mut self, i: usize, c: Cell) {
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
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            // After 2^32 changes: forget everything rather than trust an old generation.
            self.visible.fill((0, 0));
            self.generation = 1;
        }
    }

    /// Brings the prepared grid to `g` (same size) by patching every cell that differs.
    fn sync(&mut self, g: &Grid) {
        for (i, &c) in g.cells.iter().enumerate() {
            if self.key[3 * i..3 * i + 3] != c.encode() {
                self.patch(i, c);
            }
        }
    }
}

/// Per thread or per env: the prepared grid, and the grid of the last calls if they did not
/// match it.
///
/// A grid that differs from the prepared one in a few cells (what a step does) is patched in
/// at once. A grid that differs more (a new episode; another env stepped on the same thread)
/// is observed directly, and taken on (the prepared grid patched to it, or rebuilt) only once
/// the direct observations it has had in a row cost as much as taking it on would: a
/// ski-rental rule, so neither short episodes nor envs stepped in turn pay for preparations
/// they do not use, and a long episode pays at most about twice the cheaper of the two.
struct Cache {
    prepared: Option<Prepared>,
    pending: Vec<u8>,
    pending_dims: (usize, usize),
    /// How many calls in a row (the last ones) had the grid `pending`; 0 if the last call hit.
    pending_seen: usize,
    /// What taking `pending` on would cost, in patches: exact, or (before it is needed) a
    /// lower bound.
    pending_cost: usize,
    pending_cost_exact: bool,
}

thread_local! {
    static CACHE: std::cell::RefCell<Cache> = const { std::cell::RefCell::new(Cache::EMPTY) };
}

/// A [`Cache`] owned by one [`super::Env`] (so that [`super::Env::obs_image`] needs no
/// thread-local lookup, and envs stepped in turn on one thread do not evict each other).
/// Like the thread's cache it is checked against the whole grid on every call, so it can
/// never be stale; a clone starts empty.
pub(crate) struct EnvCache(std::cell::RefCell<Cache>);

impl EnvCache {
    /// An empty cache.
    pub(crate) const fn new() -> EnvCache {
        EnvCache(std::cell::RefCell::new(Cache::EMPTY))
    }
}

impl Clone for EnvCache {
    fn clone(&self) -> EnvCache {
        EnvCache::new()
    }
}

impl std::fmt::Debug for EnvCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("EnvCache")
    }
}

impl Cache {
    /// Nothing prepared, nothing pending.
    const EMPTY: Cache = Cache {
        prepared: None,
        pending: Vec::new(),
        pending_dims: (0, 0),
        pending_seen: 0,
        pending_cost: 0,
        pending_cost_exact: false,
    };

    /// The prepared grid for `g`, patched or rebuilt when that pays (see [`Cache`]); `None`
    /// if the caller should compute directly. `occluded` says which observation the caller
    /// would compute otherwise (its cost sets what a preparation may cost).
    #[inline(always)]
    fn get(&mut self, g: &Grid, occluded: bool) -> Option<&mut Prepared> {
        let bytes = cell_bytes(&g.cells);
        if let Some(p) = &self.prepared {
            if p.width == g.width && p.height == g.height && same_bytes(&p.key, bytes) {
                self.pending_seen = 0;
                return self.prepared.as_mut();
            }
        }
        self.refresh(g, occluded)
    }

    #[cold]
    fn refresh(&mut self, g: &Grid, occluded: bool) -> Option<&mut Prepared> {
        let bytes = cell_bytes(&g.cells);
        let dims = (g.width, g.height);
        if g.width > MAX_PREPARED_SIDE
            || g.height > MAX_PREPARED_SIDE
            || bytes.len() != g.width * g.height * 3
        {
            return None;
        }
        let per_direct = PATCHES_PER_DIRECT[occluded as usize];
        let same_size = matches!(&self.prepared, Some(p) if (p.width, p.height) == dims);
        if self.pending_seen > 0 && self.pending_dims == dims && same_bytes(&self.pending, bytes) {
            // The grid of the last call again: the prepared grid has not changed since, so it
            // is still more than `per_direct` patches away.
            self.pending_seen += 1;
            let paid = (self.pending_seen - 1) * per_direct;
            if !self.pending_cost_exact && paid >= self.pending_cost {
                self.pending_cost = match &self.prepared {
                    Some(p) if same_size => count_changed(&p.key, bytes),
                    _ => g.width * g.height,
                };
                self.pending_cost_exact = true;
            }
            if paid < self.pending_cost {
                return None;
            }
        } else {
            // A grid unlike the last call's: patch it in if it is close, else start counting.
            let mut bound = g.width * g.height;
            if let (true, Some(p)) = (same_size, &mut self.prepared) {
                let (cells, n) = changed_cells::<MAX_PATCH>(&p.key, bytes, per_direct);
                if n <= per_direct {
                    for &i in &cells[..n] {
                        p.patch(i, g.cells[i]);
                    }
                    self.pending_seen = 0;
                    return self.prepared.as_mut();
                }
                bound = n;
            }
            self.pending.clear();
            self.pending.extend_from_slice(bytes);
            self.pending_dims = dims;
            self.pending_seen = 1;
            self.pending_cost = bound;
            self.pending_cost_exact = !same_size;
            return None;
        }
        match &mut self.prepared {
            Some(p) if (p.width, p.height) == dims => p.sync(g),
            _ => self.prepared = Some(Prepared::new(g)),
        }
        self.pending_seen = 0;
        self.prepared.as_mut()
    }
}

/// The observation from the prepared grid, without the agent's own cell (the agent must be
/// inside the grid). One code path for the four directions: the direction only picks the
/// rotation and the agent's coordinates in it.
#[inline(always)]
fn from_prepared(p: &mut Prepared, s: &EnvState, see_through: bool, out: &mut [u8; OBS_LEN]) {
    let d = s.agent_dir as usize & 3;
    let r = &p.rotations[d];
    let (ax, ay) = (s.agent_pos.0 as i32, s.agent_pos.1 as i32);
    let (fx, fy) = DIR_TO_VEC[d];
    let (rx, ry) = (-fy, fx);
    let su = (rx * ax + ry * ay - r.sigma_min) as usize;
    let v0 = (r.alpha_max - (fx * ax + fy * ay)) as usize;
    let stride = 3 * r.v_len;
    // View column vx: row su + vx of the rotation, 21 bytes from column v0. (A local slice, so
    // that the stores to `out` do not make the compiler reload the image's address.)
    let image: &[u8] = &r.image;
    let mut o = su * stride + 3 * v0;
    if see_through {
        for col in out.chunks_exact_mut(21) {
            let src = &image[o..][..21];
            col[..16].copy_from_slice(&src[..16]);
            col[13..].copy_from_slice(&src[13..]);
            o += stride;
        }
        return;
    }
    let pose = (d * p.height + ay as usize) * p.width + ax as usize;
    let visible = match p.visible[pose] {
        (g, v) if g == p.generation => v,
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
            p.visible[pose] = (p.generation, visible);
            visible
        }
    };
    for (vx, col) in out.chunks_exact_mut(21).enumerate() {
        let src = &image[o..][..21];
        let mask = &COLUMN_MASKS[(visible >> (7 * vx)) as usize & 0x7f];
        // Bytes 0..16 as one 16-byte block (the loop is one vector `and`), then 13..21.
        let lo: &[u8; 16] = src[..16].try_into().expect("16");
        let mut x = [0u8; 16];
        for k in 0..16 {
            x[k] = lo[k] & mask.lo[k];
        }
        col[..16].copy_from_slice(&x);
        let hi = u64::from_le_bytes(src[13..21].try_into().expect("8")) & mask.hi;
        col[13..].copy_from_slice(&hi.to_le_bytes());
        o += stride;
    }
}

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

/// A view column's byte mask as [`from_prepared`] applies it: bytes 0..16, then 13..21.
#[repr(C, align(16))]
struct ColumnMask {
    lo: [u8; 16],
    hi: u64,
}

/// [`COLUMN_BYTES`] in the layout of [`ColumnMask`].
static COLUMN_MASKS: [ColumnMask; 128] = {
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
const COLUMN_BYTES: [[u64; 3]; 128] = {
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

/// Writes the egocentric observation image of `s` into `out` (byte `(vx*7+vy)*3+c`).
///
/// `see_through_walls` switches the occlusion sweep off, as in Empty, DistShift and GoToDoor.
/// Panics if `s.agent_dir > 3`.
///
/// The result depends on `s` alone. To be fast when it is called step after step on one grid,
/// each thread keeps the last grid it saw prepared (see the module documentation); that cache
/// is checked against the whole grid on every call, so it can never be stale.
#[inline]
pub fn egocentric(s: &EnvState, see_through_walls: bool, out: &mut [u8; OBS_LEN]) {
    let d = s.agent_dir as usize;
    assert!(d < 4, "agent_dir {d} is not a direction (0..=3)");
    CACHE.with(|c| egocentric_in(&mut c.borrow_mut(), s, see_through_walls, out));
}

/// [`egocentric`] with the env's own cache instead of the thread's.
#[inline(always)]
pub(crate) fn egocentric_cached(
    cache: &EnvCache,
    s: &EnvState,
    see_through_walls: bool,
    out: &mut [u8; OBS_LEN],
) {
    let d = s.agent_dir as usize;
    assert!(d < 4, "agent_dir {d} is not a direction (0..=3)");
    egocentric_in(&mut cache.0.borrow_mut(), s, see_through_walls, out);
}

/// [`egocentric`] with the given cache (`agent_dir` already checked).
#[inline(always)]
fn egocentric_in(
    cache: &mut Cache,
    s: &EnvState,
    see_through_walls: bool,
    out: &mut [u8; OBS_LEN],
) {
    let (x, y) = (s.agent_pos.0 as usize, s.agent_pos.1 as usize);
    let inside = x < s.grid.width && y < s.grid.height;
    let done = inside
        && match cache.get(&s.grid, !see_through_walls) {
            Some(p) => {
                from_prepared(p, s, see_through_walls, out);
                true
            }
            None => false,
        };
    if !done {
        direct(s, see_through_walls, out);
    }
    // The sweep saw the world content under the agent (always transparent); the carried object
    // replaces that cell only afterwards, as in `gen_obs_grid`.
    let c = s.carrying.unwrap_or(Cell::EMPTY);
    out[AGENT_BYTE..AGENT_BYTE + 3].copy_from_slice(&c.encode());
}

/// The observation computed from the grid directly, without the agent's own cell.
fn direct(s: &EnvState, see_through_walls: bool, out: &mut [u8; OBS_LEN]) {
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

/// The direct transcription of the reference's `gen_obs` (no fast-path tricks), the oracle
/// both the unit tests here and `tests/all/env_props.rs` check the fast path against.
#[doc(hidden)]
pub mod scalar {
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

    /// The image of `s`: the 7x7 window, `process_vis` (unless `see_through_walls`), then
    /// the carried object (or empty) in the agent's cell.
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

    /// What a sequence of calls does to the grid and the agent.
    #[derive(Clone, Debug)]
    enum Op {
        /// Set one cell (a step's pickup, drop or toggle).
        Set(usize, Cell),
        /// Set a handful of cells (a new episode of the same task).
        SetMany(Vec<(usize, Cell)>),
        /// Move and turn the agent.
        Pose(u8, u8, u8),
        /// Swap in the other grid (another env on the same thread), possibly of another size.
        Swap,
        /// Change nothing.
        Same,
    }

    fn op() -> impl Strategy<Value = Op> {
        prop_oneof![
            3 => (0usize..144, random_cell()).prop_map(|(i, c)| Op::Set(i, c)),
            1 => proptest::collection::vec((0usize..144, random_cell()), 2..12).prop_map(Op::SetMany),
            3 => (0u8..13, 0u8..13, 0u8..4).prop_map(|(x, y, d)| Op::Pose(x, y, d)),
            1 => Just(Op::Swap),
            2 => Just(Op::Same),
        ]
    }

    fn grid_of(w: usize, h: usize, cells: &[Cell]) -> Grid {
        let mut g = Grid::new(w, h);
        g.cells.copy_from_slice(&cells[..w * h]);
        g
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 512,
            failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
            ..ProptestConfig::default()
        })]

        /// Call after call on grids that change by a cell, by many, or are swapped for another
        /// one: every observation equals the transcription. Each state is observed once, a
        /// few times or many times in a row, so the direct path, the patched prepared grid
        /// and the rebuilt one all serve.
        #[test]
        fn cached_path_follows_every_change(
            sizes in ((1usize..13, 1usize..13), (1usize..13, 1usize..13)),
            cells in (proptest::collection::vec(random_cell(), 144), proptest::collection::vec(random_cell(), 144)),
            ops in proptest::collection::vec(op(), 1..40),
            carrying in proptest::option::of(random_cell()),
            see_through in any::<bool>(),
            repeats in prop_oneof![Just(1usize), Just(2), Just(3), Just(40)],
        ) {
            let mut grids = [grid_of(sizes.0 .0, sizes.0 .1, &cells.0), grid_of(sizes.1 .0, sizes.1 .1, &cells.1)];
            let mut s = EnvState::blank(grids[0].clone());
            s.carrying = carrying;
            for op in ops {
                match op {
                    Op::Set(i, c) => {
                        let n = s.grid.cells.len();
                        s.grid.cells[i % n] = c;
                    }
                    Op::SetMany(v) => {
                        let n = s.grid.cells.len();
                        for (i, c) in v {
                            s.grid.cells[i % n] = c;
                        }
                    }
                    Op::Pose(x, y, d) => {
                        s.agent_pos = (x, y);
                        s.agent_dir = d;
                    }
                    Op::Swap => {
                        std::mem::swap(&mut grids[0], &mut s.grid);
                        grids.swap(0, 1);
                    }
                    Op::Same => {}
                }
                let mut want = [0u8; OBS_LEN];
                scalar::egocentric(&s, see_through, &mut want);
                // Enough calls for the cache to take the grid on even from scratch (a rebuild
                // costs one patch per cell, a direct call PATCHES_PER_DIRECT of them).
                for _ in 0..repeats {
                    let mut got = [0u8; OBS_LEN];
                    egocentric(&s, see_through, &mut got);
                    prop_assert_eq!(want.to_vec(), got.to_vec(), "state {:?}", s);
                }
            }
        }
    }

    #[test]
    fn changed_cells_finds_every_difference() {
        let a: Vec<u8> = (0..108).map(|i| i as u8).collect();
        for i in 0..36 {
            for j in i..36 {
                let mut b = a.clone();
                b[3 * i + 2] ^= 1;
                b[3 * j] ^= 1;
                let (found, n) = changed_cells::<4>(&a, &b, 4);
                let want: Vec<usize> = if i == j { vec![i] } else { vec![i, j] };
                assert_eq!(&found[..n], &want[..]);
            }
        }
        let b = vec![0u8; 108];
        assert_eq!(changed_cells::<4>(&a, &b, 4).1, 5);
        assert_eq!(changed_cells::<4>(&a, &b, 2).1, 3);
        assert_eq!(changed_cells::<4>(&a, &a, 4).1, 0);
    }

    #[test]
    fn same_bytes_at_every_size() {
        for n in 0..250 {
            let a: Vec<u8> = (0..n).map(|i| (i * 7) as u8).collect();
            assert!(same_bytes(&a, &a.clone()));
            for k in 0..n {
                let mut b = a.clone();
                b[k] ^= 0x80;
                assert!(!same_bytes(&a, &b), "n={n} k={k}");
            }
            assert!(!same_bytes(&a, &a[..n.saturating_sub(1)]) || n == 0);
        }
    }

    #[test]
    fn doorkey_reset_seed0_test_vector() {
        // docs/minigrid.md §5: type channel rows vy = 4..6 of DoorKey-6x6 reset(seed=0).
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
        let rows: [[u8; 7]; 3] = [
            [0, 2, 2, 2, 2, 0, 0],
            [0, 2, 1, 1, 2, 0, 0],
            [0, 2, 5, 1, 2, 0, 0],
        ];
        for (r, want) in rows.iter().enumerate() {
            let got: Vec<u8> = (0..7).map(|vx| kind(vx, 4 + r)).collect();
            assert_eq!(&got[..], &want[..], "row vy={}", 4 + r);
        }
        for vy in 0..4 {
            assert!((0..7).all(|vx| kind(vx, vy) == 0));
        }
    }
}
