//! One tile exactly as the reference's `Grid.render_tile` draws it: grid lines, the object
//! (`WorldObj.render` of each class), the agent's triangle, the highlight, then a 3x3
//! supersampling average; and the cache of finished tiles (the reference's
//! `Grid.tile_cache`, keyed the same way).
//!
//! Cost: drawing a tile is O((3 t)^2 * k) for tile size t and k shapes (at most 14, lava);
//! a cached tile is one hash lookup.

use std::collections::HashMap;
use std::sync::{Arc, OnceLock, RwLock};

use super::shapes::{Line, Shape, Triangle};
use crate::envs::grid::{color, door, obj, Cell};

/// The reference's supersampling factor (`subdivs=3`).
pub const SUBDIVS: usize = 3;

/// `COLORS` by colour index (`COLOR_TO_IDX` order).
pub const COLORS: [[u8; 3]; 6] = [
    [255, 0, 0],
    [0, 255, 0],
    [0, 0, 255],
    [112, 39, 195],
    [255, 255, 0],
    [100, 100, 100],
];

/// What decides a tile: the cell's encoding (`None` for no object), the agent's direction if
/// it stands here, the highlight and the size: the reference's cache key.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub struct TileKey {
    /// The object, or `None` (an empty or unseen cell).
    pub cell: Option<Cell>,
    /// The agent's direction, if the agent is drawn here.
    pub agent_dir: Option<u8>,
    /// Whether the tile is highlighted.
    pub highlight: bool,
    /// Pixels per side.
    pub tile_size: usize,
}

/// A colour as numpy assigns a float array into a uint8 image: truncated.
fn scaled(c: [u8; 3], k: f64) -> [u8; 3] {
    c.map(|v| (k * v as f64) as u8)
}

/// The shapes `WorldObj.render` fills for an object, in order, with their colours.
pub(super) fn object_shapes(c: Cell) -> Vec<(Shape, [u8; 3])> {
    use Shape::{Circle, Rect};
    let col = COLORS[c.color.min(color::GREY) as usize];
    const BLACK: [u8; 3] = [0, 0, 0];
    match c.kind {
        obj::WALL | obj::GOAL => vec![(Rect(0.0, 1.0, 0.0, 1.0), col)],
        // `COLORS[c] / 2`.
        obj::FLOOR => vec![(Rect(0.031, 1.0, 0.031, 1.0), scaled(col, 0.5))],
        obj::LAVA => {
            let mut v = vec![(Rect(0.0, 1.0, 0.0, 1.0), [255, 128, 0])];
            for i in 0..3 {
                let ylo = 0.3 + 0.2 * i as f64;
                let yhi = 0.4 + 0.2 * i as f64;
                for (x0, y0, x1, y1) in [
                    (0.1, ylo, 0.3, yhi),
                    (0.3, yhi, 0.5, ylo),
                    (0.5, ylo, 0.7, yhi),
                    (0.7, yhi, 0.9, ylo),
                ] {
                    v.push((Shape::Line(Line::new(x0, y0, x1, y1, 0.03)), BLACK));
                }
            }
            v
        }
        obj::DOOR => match c.state {
            door::OPEN => vec![
                (Rect(0.88, 1.00, 0.00, 1.00), col),
                (Rect(0.92, 0.96, 0.04, 0.96), BLACK),
            ],
            door::LOCKED => vec![
                (Rect(0.00, 1.00, 0.00, 1.00), col),
                (Rect(0.06, 0.94, 0.06, 0.94), scaled(col, 0.45)),
                (Rect(0.52, 0.75, 0.50, 0.56), col),
            ],
            _ => vec![
                (Rect(0.00, 1.00, 0.00, 1.00), col),
                (Rect(0.04, 0.96, 0.04, 0.96), BLACK),
                (Rect(0.08, 0.92, 0.08, 0.92), col),
                (Rect(0.12, 0.88, 0.12, 0.88), BLACK),
                (Circle(0.75, 0.50, 0.08), col),
            ],
        },
        obj::KEY => vec![
            (Rect(0.50, 0.63, 0.31, 0.88), col),
            (Rect(0.38, 0.50, 0.59, 0.66), col),
            (Rect(0.38, 0.50, 0.81, 0.88), col),
            (Circle(0.56, 0.28, 0.190), col),
            (Circle(0.56, 0.28, 0.064), BLACK),
        ],
        obj::BALL => vec![(Circle(0.5, 0.5, 0.31), col)],
        obj::BOX => vec![
            (Rect(0.12, 0.88, 0.12, 0.88), col),
            (Rect(0.18, 0.82, 0.18, 0.82), BLACK),
            (Rect(0.16, 0.84, 0.47, 0.53), col),
        ],
        // Empty, unseen (and the agent code, never a grid object): nothing.
        _ => Vec::new(),
    }
}

/// `fill_coords(img, fn, color)` on a square supersampled image of side `n`.
fn fill(img: &mut [u8], n: usize, shape: &Shape, color: [u8; 3]) {
    for y in 0..n {
        let yf = (y as f64 + 0.5) / n as f64;
        for x in 0..n {
            let xf = (x as f64 + 0.5) / n as f64;
            if shape.contains(xf, yf) {
                let k = (y * n + x) * 3;
                img[k..k + 3].copy_from_slice(&color);
            }
        }
    }
}

/// The agent's triangle (`render_tile`'s corners) before rotation.
pub(super) const AGENT_TRIANGLE: [(f64, f64); 3] = [(0.12, 0.19), (0.87, 0.50), (0.12, 0.81)];

/// The tile for `key`, `tile_size^2 * 3` bytes in numpy's (row, column, channel) order,
/// drawn from scratch.
pub fn draw(key: TileKey) -> Vec<u8> {
    let t = key.tile_size;
    let n = t * SUBDIVS;
    let mut img = vec![0u8; n * n * 3];
    const GRID_LINE: [u8; 3] = [100, 100, 100];
    fill(&mut img, n, &Shape::Rect(0.0, 0.031, 0.0, 1.0), GRID_LINE);
    fill(&mut img, n, &Shape::Rect(0.0, 1.0, 0.0, 0.031), GRID_LINE);
    if let Some(c) = key.cell {
        for (s, col) in object_shapes(c) {
            fill(&mut img, n, &s, col);
        }
    }
    if let Some(d) = key.agent_dir {
        let [a, b, c] = AGENT_TRIANGLE;
        let tri = Triangle::new(a, b, c).rotated(0.5, 0.5, 0.5 * std::f64::consts::PI * d as f64);
        fill(&mut img, n, &Shape::Triangle(tri), [255, 0, 0]);
    }
    if key.highlight {
        // `img + 0.30 * (255 - img)` in float64, clipped and truncated to uint8.
        for v in img.iter_mut() {
            *v = (*v as f64 + 0.30 * (255 - *v) as f64) as u8;
        }
    }
    // `downsample`: the mean over each sub-row's 3 columns (float64), then the mean of
    // those 3 means, truncated when the tile is copied into the uint8 frame.
    let mut out = vec![0u8; t * t * 3];
    for ty in 0..t {
        for tx in 0..t {
            for ch in 0..3 {
                let mut acc = 0.0f64;
                for sy in 0..SUBDIVS {
                    let row = ty * SUBDIVS + sy;
                    let mut s = 0.0f64;
                    for sx in 0..SUBDIVS {
                        s += img[(row * n + tx * SUBDIVS + sx) * 3 + ch] as f64;
                    }
                    acc = if sy == 0 {
                        s / SUBDIVS as f64
                    } else {
                        acc + s / SUBDIVS as f64
                    };
                }
                out[(ty * t + tx) * 3 + ch] = (acc / SUBDIVS as f64) as u8;
            }
        }
    }
    out
}

type Tiles = HashMap<TileKey, Arc<[u8]>>;

/// The process-wide tile cache, like the reference's class attribute: every env and thread
/// shares its tiles.
fn cache() -> &'static RwLock<Tiles> {
    static CACHE: OnceLock<RwLock<Tiles>> = OnceLock::new();
    CACHE.get_or_init(|| RwLock::new(HashMap::new()))
}

/// The tiles for `keys` (distinct keys, a frame's handful), in order: from the shared cache,
/// drawing and caching the missing ones.
pub fn tiles(keys: &[TileKey]) -> Vec<Arc<[u8]>> {
    {
        let shared = cache().read().unwrap_or_else(|p| p.into_inner());
        let found: Option<Vec<Arc<[u8]>>> = keys.iter().map(|k| shared.get(k).cloned()).collect();
        if let Some(t) = found {
            return t;
        }
    }
    // Draw outside the lock (a large tile takes milliseconds); two threads drawing the same
    // tile draw the same bytes, and the first one inserted stays.
    let drawn: Vec<Option<Vec<u8>>> = {
        let shared = cache().read().unwrap_or_else(|p| p.into_inner());
        let absent: Vec<bool> = keys.iter().map(|k| !shared.contains_key(k)).collect();
        drop(shared);
        keys.iter()
            .zip(absent)
            .map(|(k, a)| a.then(|| draw(*k)))
            .collect()
    };
    let mut w = cache().write().unwrap_or_else(|p| p.into_inner());
    keys.iter()
        .zip(drawn)
        .map(|(k, d)| match d {
            Some(d) => w.entry(*k).or_insert_with(|| Arc::from(d)).clone(),
            None => w[k].clone(),
        })
        .collect()
}
