//! The phase diagram as SVG (plotters, SVG backend): gamma across, theta up, colour = the
//! optimal success (red 0 to green 1, the midpoint of the range where the optimal policies
//! disagree) painted strip by strip from the exact gamma lines, the boundary curves drawn from
//! their exact formulas over the grid gammas where they were found, and each reward row of the
//! plane as its oracle direction (a horizontal line) and its equilibrium segment (a vertical
//! bar at the right, `d_off` over `(0, 1/2)`).
//!
//! # Complexity
//! O(gamma lines x breakpoints + boundaries x samples + rows) drawing primitives.

use std::f64::consts::PI;
use std::path::Path;

use plotters::prelude::*;

use super::{Phase, TaskPhase};
use crate::error::{Error, Result};
use crate::rational::to_f64;
use crate::solve::step_fn::SuccessRange;

fn colour(r: &SuccessRange) -> RGBColor {
    let s = (0.5 * (to_f64(&r.min) + to_f64(&r.max))).clamp(0.0, 1.0);
    let mix = |a: f64, b: f64| (a + (b - a) * s).round() as u8;
    RGBColor(mix(215.0, 60.0), mix(60.0, 170.0), mix(50.0, 80.0))
}

/// The file name of a task's diagram.
pub fn file_name(t: &TaskPhase) -> String {
    format!("phase-{}-{}.svg", t.env.short_name(), t.support.name())
}

/// Writes one SVG per task and support into `dir` (created if needed); returns the paths.
///
/// # Errors
/// The directory or a file cannot be written.
pub fn write_all(ph: &Phase, dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut out = Vec::new();
    for t in &ph.tasks {
        let path = dir.join(file_name(t));
        let svg = render(ph, t)?;
        crate::fsutil::write(&path, svg.as_bytes())?;
        out.push(path);
    }
    Ok(out)
}

/// The SVG text of one task and support.
///
/// # Errors
/// Only a drawing failure (a bug).
pub fn render(ph: &Phase, t: &TaskPhase) -> Result<String> {
    let mut svg = String::new();
    draw(&mut svg, ph, t).map_err(|e| Error::Other(format!("plotting the phase diagram: {e}")))?;
    Ok(svg)
}

fn draw(
    svg: &mut String,
    ph: &Phase,
    t: &TaskPhase,
) -> std::result::Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::with_string(svg, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!(
        "{} / support {}: optimal success (red 0, green 1), exact on the grid lines",
        t.env.gym_id(),
        t.support.name()
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .right_y_label_area_size(110)
        .build_cartesian_2d(0f64..1f64, -PI..PI)?;
    chart
        .configure_mesh()
        .x_desc("gamma")
        .y_desc("theta = atan2(q, p) (deg)")
        .x_labels(11)
        .y_labels(9)
        .y_label_formatter(&|y| format!("{:.0}", y.to_degrees()))
        .disable_mesh()
        .draw()?;
    let g: Vec<f64> = ph.opts.gammas.iter().map(|x| to_f64(x)).collect();
    for (i, line) in t.gamma_lines.iter().enumerate() {
        let x0 = if i == 0 { 0.0 } else { 0.5 * (g[i - 1] + g[i]) };
        let x1 = if i + 1 == g.len() {
            1.0
        } else {
            0.5 * (g[i] + g[i + 1])
        };
        let mut bands: Vec<(f64, f64, RGBColor)> = Vec::new();
        match &line.everywhere {
            Some(e) => bands.push((-PI, PI, colour(e))),
            None => {
                let th: Vec<f64> = line.points.iter().map(|p| p.dir.theta()).collect();
                bands.push((-PI, th[0], colour(&line.points[0].before)));
                for (k, p) in line.points.iter().enumerate() {
                    let hi = th.get(k + 1).copied().unwrap_or(PI);
                    bands.push((th[k], hi, colour(&p.after)));
                }
            }
        }
        chart.draw_series(
            bands
                .into_iter()
                .map(|(lo, hi, c)| Rectangle::new([(x0, lo), (x1, hi)], c.filled())),
        )?;
    }
    let step = if g.len() > 1 {
        (g[g.len() - 1] - g[0]) / (g.len() - 1) as f64
    } else {
        0.05
    };
    for b in &t.boundaries {
        let lo = (g[b.gamma_lines[0]] - step).max(1e-3);
        let hi = (g[*b.gamma_lines.last().expect("found once")] + step).min(1.0 - 1e-3);
        let mut seg: Vec<(f64, f64)> = Vec::new();
        for k in 0..=100 {
            let x = lo + (hi - lo) * k as f64 / 100.0;
            let y = b.tie.theta_at(x);
            if let Some(&(_, py)) = seg.last() {
                if (y - py).abs() > PI {
                    chart.draw_series(LineSeries::new(seg.drain(..), BLACK.stroke_width(1)))?;
                }
            }
            if y.is_finite() {
                seg.push((x, y));
            }
        }
        chart.draw_series(LineSeries::new(seg, BLACK.stroke_width(1)))?;
    }
    let blue = RGBColor(30, 60, 200);
    for (i, r) in ph.rows.iter().enumerate() {
        let y = r.oracle.theta;
        chart.draw_series(LineSeries::new(
            vec![(0.0, y), (1.0, y)],
            blue.mix(0.6).stroke_width(1),
        ))?;
        chart.draw_series(std::iter::once(Text::new(
            format!("{} {}:{}", r.reward, r.oracle.p, r.oracle.q),
            (1.005, y + 0.02 + 0.09 * (i % 2) as f64),
            ("sans-serif", 11).into_font().color(&blue),
        )))?;
        let x = 0.985 - 0.012 * i as f64;
        let [lo, hi] = r.equilibrium_theta;
        let purple = RGBColor(120, 20, 150);
        chart.draw_series(LineSeries::new(
            vec![(x, lo), (x, hi)],
            purple.stroke_width(4),
        ))?;
        chart.draw_series(std::iter::once(Circle::new((x, lo), 3, purple.filled())))?;
    }
    root.present()?;
    Ok(())
}
