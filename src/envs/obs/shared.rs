//! Prepared grids shared by the envs of one thread ([`Shared`]), for vector envs whose
//! tasks have few distinct grids (RedBlueDoors: 64, for 4 x 4 door rows and 2 x 2 door
//! states). An env's own prepared grid (about 6 KB for a 12x6 grid) has left the core's
//! caches by the env's next turn when a thousand envs are stepped in turn; one copy per
//! distinct grid, used by every env that has that grid, stays in them.
//!
//! Each env remembers the slot it used last ([`super::cache::Cache`]'s `hint`); a call
//! compares the env's whole grid with that slot's, so a slot that was replaced meanwhile is
//! never trusted. A grid not in the table is observed directly; it is prepared on its second
//! sighting (by any env of the thread), so grids seen once (a task with many layouts) cost one
//! hash each and no preparation.
//!
//! # Complexity
//! A hit: one comparison of the grid's bytes. A miss: a hash of the grid's bytes and a probe
//! of at most [`PROBES`] slots, plus a preparation (O(W H)) on a grid's second sighting.

use super::super::grid::Grid;
use super::bytes::{cell_bytes, same_bytes};
use super::cache::preparable;
use super::prepared::Prepared;

/// Slots in the table (a power of two).
const SLOTS: usize = 256;
/// Slots probed from a grid's home slot.
const PROBES: usize = 4;
/// Entries of the filter that remembers grids seen once (a power of two).
const SEEN: usize = 1024;

/// One prepared grid and the hash of its bytes.
struct Slot {
    hash: u64,
    grid: Prepared,
}

/// The table of one thread.
pub(super) struct Shared {
    slots: Vec<Option<Box<Slot>>>,
    /// Hashes of grids seen once and not prepared (0: none).
    seen: Vec<u64>,
    /// The slot replaced next when a grid's probe sequence is full.
    victim: usize,
}

thread_local! {
    pub(super) static SHARED: std::cell::RefCell<Shared> = const {
        std::cell::RefCell::new(Shared { slots: Vec::new(), seen: Vec::new(), victim: 0 })
    };
}

/// A 64-bit hash of the grid's size and bytes (never 0).
fn hash(dims: (usize, usize), bytes: &[u8]) -> u64 {
    const K: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut h = (dims.0 as u64) << 32 ^ dims.1 as u64;
    let words = bytes.chunks_exact(8);
    let tail = words.remainder();
    for w in words {
        h = (h.rotate_left(5) ^ u64::from_le_bytes(w.try_into().expect("8 bytes"))).wrapping_mul(K);
    }
    for &b in tail {
        h = (h.rotate_left(5) ^ b as u64).wrapping_mul(K);
    }
    let h = h ^ h >> 29;
    h | (h == 0) as u64
}

impl Shared {
    /// The prepared grid for `g`, through the env's `hint` (updated); `None` if the caller
    /// should compute directly.
    #[inline(always)]
    pub(super) fn get(&mut self, hint: &mut usize, g: &Grid) -> Option<&mut Prepared> {
        let bytes = cell_bytes(&g.cells);
        if let Some(Some(s)) = self.slots.get(*hint) {
            let p = &s.grid;
            if p.width == g.width && p.height == g.height && same_bytes(&p.key, bytes) {
                return self.slots[*hint].as_mut().map(|s| &mut s.grid);
            }
        }
        self.lookup(hint, g)
    }

    #[cold]
    fn lookup(&mut self, hint: &mut usize, g: &Grid) -> Option<&mut Prepared> {
        let bytes = preparable(g)?;
        let dims = (g.width, g.height);
        if self.slots.is_empty() {
            self.slots.resize_with(SLOTS, || None);
            self.seen = vec![0; SEEN];
        }
        let h = hash(dims, bytes);
        let home = h as usize % SLOTS;
        let mut free = None;
        for k in 0..PROBES {
            let i = (home + k) % SLOTS;
            match &self.slots[i] {
                Some(s) => {
                    let p = &s.grid;
                    if s.hash == h && (p.width, p.height) == dims && same_bytes(&p.key, bytes) {
                        *hint = i;
                        return self.slots[i].as_mut().map(|s| &mut s.grid);
                    }
                }
                None => {
                    free.get_or_insert(i);
                }
            }
        }
        let seen = &mut self.seen[(h >> 32) as usize % SEEN];
        if *seen != h {
            // First sighting: remember it, observe directly.
            *seen = h;
            return None;
        }
        *seen = 0;
        let i = free.unwrap_or_else(|| {
            // Every probed slot holds another grid: replace them in turn.
            self.victim = (self.victim + 1) % PROBES;
            (home + self.victim) % SLOTS
        });
        self.slots[i] = Some(Box::new(Slot {
            hash: h,
            grid: Prepared::new(g),
        }));
        *hint = i;
        self.slots[i].as_mut().map(|s| &mut s.grid)
    }
}
