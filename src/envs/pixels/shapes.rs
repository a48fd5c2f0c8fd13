//! The reference's point tests (`minigrid/utils/rendering.py`: `point_in_rect`,
//! `point_in_circle`, `point_in_triangle`, `point_in_line`, `rotate_fn`), with numpy's exact
//! arithmetic: which values are `float32` and which `float64`, and in which order they are
//! rounded. A pixel's colour depends on these tests at sample points that can sit exactly on
//! a shape's edge, so a test computed "the same but in f64" differs on a few pixels.
//!
//! What numpy does, checked against numpy 2.4 (and on every tile by the Python differential
//! tests): the triangle's and the line's end points are `float32` arrays; a dot product of two
//! length-2 vectors is `x0*y0 + x1*y1` rounded after each operation in the arrays' common type
//! (OpenBLAS's `sdot`/`ddot`, no fused multiply-add); a `float32` scalar meeting a Python float
//! or a `float64` array is widened first. Cost: O(1) a test.

/// A shape of the reference's drawing code, in tile coordinates (0..1, y downwards).
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// `point_in_rect(xmin, xmax, ymin, ymax)`: closed on all four sides.
    Rect(f64, f64, f64, f64),
    /// `point_in_circle(cx, cy, r)`: closed.
    Circle(f64, f64, f64),
    /// `point_in_triangle(a, b, c)`, optionally under `rotate_fn`.
    Triangle(Triangle),
    /// `point_in_line(x0, y0, x1, y1, r)`: a capsule of radius `r`.
    Line(Line),
}

impl Shape {
    /// Whether the sample point `(x, y)` is inside.
    #[inline]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Shape::Rect(xmin, xmax, ymin, ymax) => {
                x >= *xmin && x <= *xmax && y >= *ymin && y <= *ymax
            }
            Shape::Circle(cx, cy, r) => (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r,
            Shape::Triangle(t) => t.contains(x, y),
            Shape::Line(l) => l.contains(x, y),
        }
    }
}

/// `dot` of two `float32` pairs as OpenBLAS's `sdot` computes it.
#[inline]
fn sdot(a: [f32; 2], b: [f32; 2]) -> f32 {
    a[0] * b[0] + a[1] * b[1]
}

/// The reference's barycentric triangle test, with its `float32` corner arithmetic done once.
#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    a: [f32; 2],
    v0: [f32; 2],
    v1: [f32; 2],
    dot00: f32,
    dot01: f32,
    dot11: f32,
    inv_denom: f32,
    /// `rotate_fn`'s centre and `(cos(-theta), sin(-theta))`, if rotated.
    rotation: Option<(f64, f64, f64, f64)>,
}

impl Triangle {
    /// `point_in_triangle(a, b, c)`.
    pub fn new(a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> Triangle {
        let a = [a.0 as f32, a.1 as f32];
        let b = [b.0 as f32, b.1 as f32];
        let c = [c.0 as f32, c.1 as f32];
        let v0 = [c[0] - a[0], c[1] - a[1]];
        let v1 = [b[0] - a[0], b[1] - a[1]];
        let (dot00, dot01, dot11) = (sdot(v0, v0), sdot(v0, v1), sdot(v1, v1));
        // `1 / (f32 * f32 - f32 * f32)`: numpy keeps float32 scalars float32 against a Python int.
        let inv_denom = 1.0f32 / (dot00 * dot11 - dot01 * dot01);
        Triangle {
            a,
            v0,
            v1,
            dot00,
            dot01,
            dot11,
            inv_denom,
            rotation: None,
        }
    }

    /// `rotate_fn(self, cx, cy, theta)`.
    pub fn rotated(mut self, cx: f64, cy: f64, theta: f64) -> Triangle {
        self.rotation = Some((cx, cy, (-theta).cos(), (-theta).sin()));
        self
    }

    #[inline]
    fn contains(&self, x: f64, y: f64) -> bool {
        let (x, y) = match self.rotation {
            None => (x, y),
            Some((cx, cy, c, s)) => {
                let (x, y) = (x - cx, y - cy);
                (cx + x * c - y * s, cy + y * c + x * s)
            }
        };
        // `np.array((x, y)) - a` is float64; dots with it widen the float32 side.
        let v2 = [x - self.a[0] as f64, y - self.a[1] as f64];
        let dot02 = self.v0[0] as f64 * v2[0] + self.v0[1] as f64 * v2[1];
        let dot12 = self.v1[0] as f64 * v2[0] + self.v1[1] as f64 * v2[1];
        let inv = self.inv_denom as f64;
        let u = (self.dot11 as f64 * dot02 - self.dot01 as f64 * dot12) * inv;
        let v = (self.dot00 as f64 * dot12 - self.dot01 as f64 * dot02) * inv;
        u >= 0.0 && v >= 0.0 && (u + v) < 1.0
    }
}

/// The reference's capsule test around a segment.
#[derive(Clone, Copy, Debug)]
pub struct Line {
    /// The segment and radius as given, for vector output.
    pub segment: (f64, f64, f64, f64, f64),
    p0: [f32; 2],
    dir: [f32; 2],
    dist: f32,
    r: f64,
    bounds: (f64, f64, f64, f64),
}

impl Line {
    /// `point_in_line(x0, y0, x1, y1, r)`.
    pub fn new(x0: f64, y0: f64, x1: f64, y1: f64, r: f64) -> Line {
        let p0 = [x0 as f32, y0 as f32];
        let p1 = [x1 as f32, y1 as f32];
        let d = [p1[0] - p0[0], p1[1] - p0[1]];
        // `np.linalg.norm` of a float32 vector: `sqrt(x.dot(x))` in float32.
        let dist = sdot(d, d).sqrt();
        Line {
            segment: (x0, y0, x1, y1, r),
            p0,
            dir: [d[0] / dist, d[1] / dist],
            dist,
            r,
            bounds: (
                x0.min(x1) - r,
                x0.max(x1) + r,
                y0.min(y1) - r,
                y0.max(y1) + r,
            ),
        }
    }

    #[inline]
    fn contains(&self, x: f64, y: f64) -> bool {
        let (xmin, xmax, ymin, ymax) = self.bounds;
        if x < xmin || x > xmax || y < ymin || y > ymax {
            return false;
        }
        let (p0x, p0y) = (self.p0[0] as f64, self.p0[1] as f64);
        let (dx, dy) = (self.dir[0] as f64, self.dir[1] as f64);
        let (pqx, pqy) = (x - p0x, y - p0y);
        // `np.clip(a, 0, dist)`: maximum with 0, then minimum with the widened float32 length.
        let a = (pqx * dx + pqy * dy).max(0.0).min(self.dist as f64);
        let (px, py) = (p0x + a * dx, p0y + a * dy);
        let (qx, qy) = (x - px, y - py);
        (qx * qx + qy * qy).sqrt() <= self.r
    }
}
