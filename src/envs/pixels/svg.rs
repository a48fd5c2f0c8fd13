//! A layout as SVG: the same shapes the frames are drawn from ([`super::tile`]), as vector
//! elements (rectangles, circles, round-capped lines for lava's waves, the agent's triangle),
//! with optional paths over it (a witness's trajectory, its cycle highlighted) and a caption.
//!
//! Cost: O(W * H) elements plus the paths.

use std::fmt::Write;

use super::shapes::Shape;
use super::tile::{object_shapes, AGENT_TRIANGLE, COLORS};
use crate::envs::grid::{obj, Cell};
use crate::envs::{EnvState, Pos};

/// A polyline through cell centres drawn over the layout.
#[derive(Clone, Debug)]
pub struct Path {
    /// The cells, in order.
    pub cells: Vec<Pos>,
    /// An SVG colour.
    pub color: String,
    /// Stroke width as a fraction of the tile size.
    pub width: f64,
    /// Dashed (for a second trajectory beside the first).
    pub dashed: bool,
}

fn rgb(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Escapes text for XML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn shape(out: &mut String, s: &Shape, color: [u8; 3], ox: f64, oy: f64, t: f64) {
    let fill = rgb(color);
    match *s {
        Shape::Rect(x0, x1, y0, y1) => {
            let _ = writeln!(
                out,
                r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="{fill}"/>"#,
                ox + x0 * t,
                oy + y0 * t,
                (x1 - x0) * t,
                (y1 - y0) * t
            );
        }
        Shape::Circle(cx, cy, r) => {
            let _ = writeln!(
                out,
                r#"<circle cx="{:.2}" cy="{:.2}" r="{:.2}" fill="{fill}"/>"#,
                ox + cx * t,
                oy + cy * t,
                r * t
            );
        }
        Shape::Line(l) => {
            let (x0, y0, x1, y1, r) = l.segment;
            let _ = writeln!(
                out,
                r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="{fill}" stroke-width="{:.2}" stroke-linecap="round"/>"#,
                ox + x0 * t,
                oy + y0 * t,
                ox + x1 * t,
                oy + y1 * t,
                2.0 * r * t
            );
        }
        Shape::Triangle(_) => {}
    }
}

/// The agent's triangle at `p` facing `dir`, as a polygon.
fn agent(out: &mut String, p: Pos, dir: u8, t: f64, fill: &str) {
    let (ox, oy) = (p.0 as f64 * t, p.1 as f64 * t);
    let th = 0.5 * std::f64::consts::PI * dir as f64;
    let pts: Vec<String> = AGENT_TRIANGLE
        .iter()
        .map(|&(x, y)| {
            let (dx, dy) = (x - 0.5, y - 0.5);
            let (rx, ry) = (
                0.5 + dx * th.cos() - dy * th.sin(),
                0.5 + dx * th.sin() + dy * th.cos(),
            );
            format!("{:.2},{:.2}", ox + rx * t, oy + ry * t)
        })
        .collect();
    let _ = writeln!(
        out,
        r#"<polygon points="{}" fill="{fill}"/>"#,
        pts.join(" ")
    );
}

/// The SVG document of `s` at `tile` pixels a cell, with `paths` over it and `caption` lines
/// under it.
pub fn layout(s: &EnvState, tile: usize, paths: &[Path], caption: &[String]) -> String {
    let g = &s.grid;
    let t = tile as f64;
    let (w, h) = (g.width as f64 * t, g.height as f64 * t);
    let line_h = (t * 0.3).max(9.0);
    let total_h = h
        + caption.len() as f64 * line_h * 1.3
        + if caption.is_empty() {
            0.0
        } else {
            line_h * 0.5
        };
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{total_h:.0}" viewBox="0 0 {w} {total_h:.0}">"#
    );
    let _ = writeln!(
        out,
        r#"<rect width="{w}" height="{total_h:.0}" fill="black"/>"#
    );
    for y in 0..g.height {
        for x in 0..g.width {
            let (ox, oy) = (x as f64 * t, y as f64 * t);
            let grey = [100, 100, 100];
            shape(
                &mut out,
                &Shape::Rect(0.0, 0.031, 0.0, 1.0),
                grey,
                ox,
                oy,
                t,
            );
            shape(
                &mut out,
                &Shape::Rect(0.0, 1.0, 0.0, 0.031),
                grey,
                ox,
                oy,
                t,
            );
            let c: Cell = g.get(x, y);
            if c.kind != obj::EMPTY && c.kind != obj::UNSEEN {
                for (sh, col) in object_shapes(c) {
                    shape(&mut out, &sh, col, ox, oy, t);
                }
            }
        }
    }
    for p in paths {
        let pts: Vec<String> = p
            .cells
            .iter()
            .map(|c| {
                format!(
                    "{:.1},{:.1}",
                    (c.0 as f64 + 0.5) * t,
                    (c.1 as f64 + 0.5) * t
                )
            })
            .collect();
        let dash = if p.dashed {
            format!(r#" stroke-dasharray="{:.1} {:.1}""#, t * 0.2, t * 0.12)
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{:.2}" stroke-linejoin="round" stroke-linecap="round" opacity="0.85"{dash}/>"#,
            pts.join(" "),
            escape(&p.color),
            p.width * t
        );
    }
    agent(&mut out, s.agent_pos, s.agent_dir, t, &rgb(COLORS[0]));
    for (i, line) in caption.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" font-family="monospace" font-size="{:.1}" fill="white">{}</text>"#,
            t * 0.1,
            h + line_h * 1.3 * (i as f64 + 1.0),
            line_h,
            escape(line)
        );
    }
    out.push_str("</svg>\n");
    out
}
