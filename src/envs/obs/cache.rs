//! The caches that decide when an observation is read from a prepared grid
//! ([`super::prepared`]) and when it is computed directly ([`super::direct`]): one per thread
//! (for [`super::egocentric`], which has only the state) and one per env ([`EnvCache`]).
//!
//! The prepared grid is compared with the whole grid on every call and patched when a few
//! cells changed (a step changes at most one); a grid that differs more (a new episode,
//! another env stepped on the same thread) is observed directly until that has cost as much
//! as preparing it would (see `Cache`).
//!
//! # Complexity
//! A hit: one comparison of the grid's bytes. A miss: O(W H) to find the changed cells, then
//! their patches or a direct observation.

use super::super::grid::Grid;
use super::bytes::{cell_bytes, changed_cells, count_changed, same_bytes};
use super::overlay::Overlay;
use super::prepared::{Prepared, MAX_PREPARED_SIDE};

/// The grid's cell bytes, if a prepared grid can hold it (at most [`MAX_PREPARED_SIDE`] a side).
#[inline]
pub(super) fn preparable(g: &Grid) -> Option<&[u8]> {
    let bytes = cell_bytes(&g.cells);
    let fits = g.width <= MAX_PREPARED_SIDE
        && g.height <= MAX_PREPARED_SIDE
        && bytes.len() == g.width * g.height * 3;
    fits.then_some(bytes)
}

/// How many cells are worth patching into the prepared grid instead of one direct
/// observation, without and with occlusion (set by timing the random-policy benchmark: a
/// patch is about 100 instructions, a direct observation about 400 and 1100, but the direct
/// path also branches much more).
const PATCHES_PER_DIRECT: [usize; 2] = [8, 11];

/// The largest of [`PATCHES_PER_DIRECT`].
const MAX_PATCH: usize = 11;

/// Per thread or per env: the prepared grid, and the grid of the last calls if they did not
/// match it.
///
/// A grid that differs from the prepared one in a few cells (what a step does) is patched in
/// at once. A grid that differs more (a new episode; another env stepped on the same thread)
/// is observed directly, and taken on (the prepared grid patched to it, or rebuilt) only once
/// the direct observations it has had in a row cost as much as taking it on would: a
/// ski-rental rule, so neither short episodes nor envs stepped in turn pay for preparations
/// they do not use, and a long episode pays at most about twice the cheaper of the two.
pub(super) struct Cache {
    prepared: Option<Prepared>,
    pending: Vec<u8>,
    pending_dims: (usize, usize),
    /// How many calls in a row (the last ones) had the grid `pending`; 0 if the last call hit.
    pending_seen: usize,
    /// What taking `pending` on would cost, in patches: exact, or (before it is needed) a
    /// lower bound.
    pending_cost: usize,
    pending_cost_exact: bool,
    /// Observations without occlusion are always computed directly (see
    /// [`EnvCache::set_direct_see_through`]).
    pub(super) direct_see_through: bool,
    /// Prepared grids are taken from the thread's table ([`super::shared`]) instead of this
    /// cache (see [`EnvCache::set_shared`]).
    pub(super) shared: bool,
    /// With `shared`: the table slot this env used last.
    pub(super) hint: usize,
    /// Observations without occlusion are a shared base plus this env's objects
    /// ([`super::overlay`], see [`EnvCache::set_overlay_see_through`]).
    pub(super) overlay_see_through: bool,
    pub(super) overlay: Overlay,
}

thread_local! {
    pub(super) static CACHE: std::cell::RefCell<Cache> = const { std::cell::RefCell::new(Cache::EMPTY) };
}

/// A [`Cache`] owned by one [`crate::envs::Env`] (so that [`crate::envs::Env::obs_image`] needs no
/// thread-local lookup, and envs stepped in turn on one thread do not evict each other).
/// Like the thread's cache it is checked against the whole grid on every call, so it can
/// never be stale; a clone starts empty.
pub(crate) struct EnvCache(pub(super) std::cell::RefCell<Cache>);

impl EnvCache {
    /// An empty cache.
    pub(crate) const fn new() -> EnvCache {
        EnvCache(std::cell::RefCell::new(Cache::EMPTY))
    }

    /// With `on`, observations without occlusion are always computed from the grid directly
    /// and nothing is prepared for them. Why: the prepared grid pays off while it stays in
    /// the core's caches between calls; with many envs stepped in turn (a vector env) it does
    /// not, and the direct path reads only the grid, which the step has just read. Measured
    /// at 1024 envs (`cargo bench --bench vec_obs_bench`): GoToDoor about 2.2x, DistShift1
    /// 1.4x, Empty 1.1x faster; with occlusion the prepared grid stays faster, so it is kept.
    pub(crate) fn set_direct_see_through(&self, on: bool) {
        let mut c = self.0.borrow_mut();
        c.direct_see_through = on;
        if on {
            // Nothing prepared is read again: give the memory back.
            c.prepared = None;
            c.pending = Vec::new();
            c.pending_seen = 0;
        }
    }
}

impl EnvCache {
    /// Cell `i` of `g` has just changed (a step's pickup, drop or toggle); see
    /// [`Cache::cell_changed`].
    #[inline]
    pub(crate) fn cell_changed(&self, g: &Grid, i: usize) {
        self.0.borrow_mut().cell_changed(g, i);
    }
}

impl EnvCache {
    /// With `on`, prepared grids come from the thread's table of them ([`super::shared`]),
    /// shared by every env of the thread in this mode, instead of this cache. Why: with many
    /// envs stepped in turn, each env's own prepared grid leaves the core's caches before its
    /// next turn, while a task with few distinct grids (RedBlueDoors) keeps the shared ones in
    /// them.
    pub(crate) fn set_shared(&self, on: bool) {
        let mut c = self.0.borrow_mut();
        c.shared = on;
        if on {
            c.prepared = None;
            c.pending = Vec::new();
            c.pending_seen = 0;
        }
    }
}

impl EnvCache {
    /// With `on`, observations without occlusion are the thread's shared prepared image of
    /// the grid's walls with the grid's other objects written over it ([`super::overlay`]).
    /// Why: a task with a new layout every few steps on a few wall plans (GoToDoor) never
    /// pays for preparing its grids, and the direct path reads and writes every cell.
    pub(crate) fn set_overlay_see_through(&self, on: bool) {
        let mut c = self.0.borrow_mut();
        c.overlay_see_through = on;
        c.overlay = Overlay::EMPTY;
        if on {
            c.prepared = None;
            c.pending = Vec::new();
            c.pending_seen = 0;
        }
    }
}

impl Clone for EnvCache {
    /// An empty cache in the same mode.
    fn clone(&self) -> EnvCache {
        let c = EnvCache::new();
        let (direct, shared, overlay) = {
            let s = self.0.borrow();
            (s.direct_see_through, s.shared, s.overlay_see_through)
        };
        c.set_direct_see_through(direct);
        c.set_shared(shared);
        c.set_overlay_see_through(overlay);
        c
    }
}

impl std::fmt::Debug for EnvCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("EnvCache")
    }
}

impl Cache {
    /// Nothing prepared, nothing pending.
    pub(super) const EMPTY: Cache = Cache {
        prepared: None,
        pending: Vec::new(),
        pending_dims: (0, 0),
        pending_seen: 0,
        pending_cost: 0,
        pending_cost_exact: false,
        direct_see_through: false,
        shared: false,
        hint: 0,
        overlay_see_through: false,
        overlay: Overlay::EMPTY,
    };

    /// The prepared grid for `g`, patched or rebuilt when that pays (see [`Cache`]); `None`
    /// if the caller should compute directly. `occluded` says which observation the caller
    /// would compute otherwise (its cost sets what a preparation may cost).
    #[inline(always)]
    pub(super) fn get(&mut self, g: &Grid, occluded: bool) -> Option<&mut Prepared> {
        let bytes = cell_bytes(&g.cells);
        if let Some(p) = &self.prepared {
            if p.width == g.width && p.height == g.height && same_bytes(&p.key, bytes) {
                self.pending_seen = 0;
                return self.prepared.as_mut();
            }
        }
        self.refresh(g, occluded)
    }

    /// Cell `i` of `g` has just changed: patched into the prepared grid now if the last call
    /// hit it (so it mirrored `g` but for this cell), which spares the next call the scan for
    /// the change. Only a shortcut: whatever the prepared grid holds, the next call compares it
    /// with the whole grid.
    #[inline]
    pub(super) fn cell_changed(&mut self, g: &Grid, i: usize) {
        if self.pending_seen > 0 {
            return;
        }
        if let Some(p) = &mut self.prepared {
            if (p.width, p.height) == (g.width, g.height) && i < g.cells.len() {
                p.patch(i, g.cells[i]);
            }
        }
    }

    #[cold]
    fn refresh(&mut self, g: &Grid, occluded: bool) -> Option<&mut Prepared> {
        let bytes = preparable(g)?;
        let dims = (g.width, g.height);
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
