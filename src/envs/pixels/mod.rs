//! RGB frames pixel for pixel equal to minigrid 3.2.0's renderer: `get_frame(highlight,
//! tile_size, agent_pov)` (`get_full_render` and `get_pov_render`), the frame of
//! `render_mode="rgb_array"`.
//!
//! - [`shapes`]: the reference's point tests with numpy's float32/float64 arithmetic.
//! - [`tile`]: one tile (`Grid.render_tile`: 3x3 supersampling, the agent's triangle, the
//!   highlight) and the process-wide tile cache.
//! - [`view`]: `gen_obs_grid` for any view size (the highlight of the agent's view, the
//!   point-of-view frame, `ViewSizeWrapper`).
//! - [`png`], [`svg`]: a frame as a PNG file; a layout (and a trajectory over it) as SVG.
//! - [`witness`]: each witness of a `verify` report drawn over its start.
//!
//! A frame is then tile copies: O(W * H * t^2) bytes for a W x H grid at tile size t, plus
//! drawing each tile the cache has not seen yet (once per process).

pub mod png;
pub mod shapes;
pub mod svg;
pub mod tile;
pub mod view;
pub mod witness;

use crate::envs::grid::{obj, Cell};
use crate::envs::EnvState;
use tile::TileKey;
pub use view::{gen_obs_grid, View};

/// The reference's default tile size (`TILE_PIXELS`).
pub const TILE_PIXELS: usize = 32;
/// The largest tile size accepted: a frame of a 12x6 grid at 256 is already 1536x3072.
pub const MAX_TILE_SIZE: usize = 256;
/// The reference's `agent_view_size` (all five tasks).
pub const AGENT_VIEW_SIZE: usize = 7;

/// What `get_frame` draws.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct FrameOpts {
    /// Lighten the cells the agent sees (whole-grid frames only).
    pub highlight: bool,
    /// Pixels per cell side, 1..=[`MAX_TILE_SIZE`].
    pub tile_size: usize,
    /// Draw the agent's 7x7 point of view instead of the whole grid.
    pub agent_pov: bool,
}

impl Default for FrameOpts {
    /// The reference env's defaults: `highlight=True`, `tile_size=32`, `agent_pov=False`.
    fn default() -> Self {
        FrameOpts {
            highlight: true,
            tile_size: TILE_PIXELS,
            agent_pov: false,
        }
    }
}

impl FrameOpts {
    /// Checks the tile size, with a message naming the fix.
    pub fn check(&self) -> Result<(), String> {
        if self.tile_size == 0 || self.tile_size > MAX_TILE_SIZE {
            return Err(format!(
                "tile_size {} is out of range: use 1 <= tile_size <= {MAX_TILE_SIZE} (the \
                 reference's default is {TILE_PIXELS})",
                self.tile_size
            ));
        }
        Ok(())
    }
}

/// `(height, width)` in pixels of a frame of a `width x height` grid.
pub fn frame_shape(grid_size: (usize, usize), o: FrameOpts) -> (usize, usize) {
    let (w, h) = if o.agent_pov {
        (AGENT_VIEW_SIZE, AGENT_VIEW_SIZE)
    } else {
        grid_size
    };
    (h * o.tile_size, w * o.tile_size)
}

/// A grid cell as the reference's renderer sees it: `None` for no object.
fn object(c: Cell) -> Option<Cell> {
    (c.kind != obj::EMPTY && c.kind != obj::UNSEEN).then_some(c)
}

/// `get_frame(highlight, tile_size, agent_pov)` into `out`, `height * width * 3` bytes of
/// [`frame_shape`] in numpy's (row, column, channel) order. `o` must pass [`FrameOpts::check`].
pub fn get_frame(s: &EnvState, see_through_walls: bool, o: FrameOpts, out: &mut [u8]) {
    let view = gen_obs_grid(s, see_through_walls, AGENT_VIEW_SIZE);
    let t = o.tile_size;
    if o.agent_pov {
        // `get_pov_render`: the view grid, the agent facing up at (n/2, n-1), every visible
        // cell highlighted (the `highlight` flag plays no part).
        let n = view.size;
        let agent = (n / 2, n - 1);
        render_grid(n, n, t, out, |i, j| TileKey {
            cell: object(view.cell(i, j)),
            agent_dir: ((i, j) == agent).then_some(3),
            highlight: view.visible(i, j),
            tile_size: t,
        });
    } else {
        let g = &s.grid;
        let lit = if o.highlight {
            view::world_highlight(s, &view)
        } else {
            vec![false; g.width * g.height]
        };
        let agent = (s.agent_pos.0 as usize, s.agent_pos.1 as usize);
        render_grid(g.width, g.height, t, out, |i, j| TileKey {
            cell: object(g.get(i, j)),
            agent_dir: ((i, j) == agent).then_some(s.agent_dir),
            highlight: lit[i + j * g.width],
            tile_size: t,
        });
    }
}

/// `get_frame` as a new buffer, with its `(height, width)`.
pub fn frame(s: &EnvState, see_through_walls: bool, o: FrameOpts) -> (Vec<u8>, (usize, usize)) {
    let shape = frame_shape((s.grid.width, s.grid.height), o);
    let mut out = vec![0u8; shape.0 * shape.1 * 3];
    get_frame(s, see_through_walls, o, &mut out);
    (out, shape)
}

/// `Grid.render`: each cell's tile copied to its place.
fn render_grid(
    w: usize,
    h: usize,
    t: usize,
    out: &mut [u8],
    key: impl Fn(usize, usize) -> TileKey,
) {
    assert_eq!(out.len(), w * h * t * t * 3, "frame buffer size");
    // A frame has a handful of distinct tiles: index them once, look each up once.
    let mut distinct: Vec<TileKey> = Vec::new();
    let mut which = Vec::with_capacity(w * h);
    for j in 0..h {
        for i in 0..w {
            let k = key(i, j);
            let idx = match distinct.iter().position(|d| *d == k) {
                Some(p) => p,
                None => {
                    distinct.push(k);
                    distinct.len() - 1
                }
            };
            which.push(idx);
        }
    }
    let tiles = tile::tiles(&distinct);
    let row = t * 3;
    let stride = w * row;
    for j in 0..h {
        for i in 0..w {
            let tile = &tiles[which[i + j * w]];
            for r in 0..t {
                let dst = (j * t + r) * stride + i * row;
                out[dst..dst + row].copy_from_slice(&tile[r * row..(r + 1) * row]);
            }
        }
    }
}
