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
//!   pose until transparency changes, and the copies are masked. The last 8 observations are
//!   remembered whole by pose until the next patch, so a pose seen again is one copy. The prepared grid is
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
//! Both paths are checked against a direct transcription of the reference ([`scalar`]) by
//! proptests here and in `tests/all/env_props.rs`.
//!
//! Two modes for vector envs, where a thousand envs' own prepared grids do not stay in the
//! core's caches: prepared grids shared by a thread's envs (`shared`, for tasks with few
//! distinct grids), and, without occlusion, a shared image of the grid's plan with its few
//! objects written over it (`overlay`, for tasks with a new layout every few steps).
//!
//! **Files.** `bytes` (the grid as bytes and the comparisons the caches make), `sweep` (the
//! bit sweep and its tables), `direct` (the direct path), `prepared`
//! (the rotated grid and the observation read from it), `cache` (when to use which, per
//! thread and per env), `shared` and `overlay` (the two vector-env modes), `full` (the
//! `FullyObsWrapper` grid), `scalar` (the reference transcription, the tests' oracle).

mod bytes;
mod cache;
mod direct;
mod full;
mod overlay;
mod prepared;
#[doc(hidden)]
pub mod scalar;
mod shared;
mod sweep;
#[cfg(test)]
mod tests;

pub(crate) use cache::EnvCache;
pub use full::full_grid;

use super::grid::Cell;
use super::EnvState;
use cache::{Cache, CACHE};
use direct::direct;
use prepared::from_prepared;

/// Side of the agent's view.
pub const VIEW: usize = 7;
/// Bytes in one observation image (7 x 7 x 3).
pub const OBS_LEN: usize = VIEW * VIEW * 3;

/// Byte offset of the agent's view cell `(3, 6)`.
const AGENT_BYTE: usize = 3 * (3 * VIEW + 6);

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
        && if see_through_walls && cache.overlay_see_through {
            cache.overlay.observe(s, out)
        } else if see_through_walls && cache.direct_see_through {
            false
        } else if cache.shared {
            shared::SHARED.with(|t| match t.borrow_mut().get(&mut cache.hint, &s.grid) {
                Some(p) => {
                    from_prepared(p, s, see_through_walls, out);
                    true
                }
                None => false,
            })
        } else {
            match cache.get(&s.grid, !see_through_walls) {
                Some(p) => {
                    from_prepared(p, s, see_through_walls, out);
                    true
                }
                None => false,
            }
        };
    if !done {
        direct(s, see_through_walls, out);
    }
    // The sweep saw the world content under the agent (always transparent); the carried object
    // replaces that cell only afterwards, as in `gen_obs_grid`.
    let c = s.carrying.unwrap_or(Cell::EMPTY);
    out[AGENT_BYTE..AGENT_BYTE + 3].copy_from_slice(&c.encode());
}
