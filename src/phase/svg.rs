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

use plotters::coord::types::RangedCoordf64;

use super::overlay::OverlayPath;
use super::{Phase, TaskPhase};
use crate::error::{Error, Result};
use crate::rational::to_f64;
use crate::solve::step_fn::SuccessRange;

fn colour(r: &SuccessRange) -> RGBColor {
    let s = (0.5 * (to_f64(&r.min) + to_f64(&r.max))).clamp(0.0, 1.0);
    let mix = |a: f64, b: f64| (a + (b - a) * s).round() as u8;
    RGBColor(mix(215.0, 60.0), mix(60.0, 170.0), mix(50.0, 80.0))
}

/// The file name of a task's diagram (a file's name with every character other than a
/// letter, digit, `-` or `_` as `_`).
pub fn file_name(t: &TaskPhase) -> String {
    let name = match t.env_name {
        None => t.env.short_name().to_string(),
        Some(n) => n
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect(),
    };
    format!("phase-{name}-{}.svg", t.support.name())
}

/// Writes one SVG per task and support into `dir` (created if needed), each with the overlay
/// paths of its task and support; returns the paths.
///
/// # Errors
/// The directory or a file cannot be written.
pub fn write_all(
    ph: &Phase,
    dir: &Path,
    overlay: &[OverlayPath],
) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut out = Vec::new();
    for t in &ph.tasks {
        let path = dir.join(file_name(t));
        let mine: Vec<&OverlayPath> = overlay
            .iter()
            .filter(|o| t.env_name.is_none() && o.env == t.env && o.support == t.support)
            .collect();
        let svg = render_with(ph, t, &mine)?;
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
    render_with(ph, t, &[])
}

/// The SVG text of one task and support with learned runs drawn over it.
///
/// # Errors
/// Only a drawing failure (a bug).
pub fn render_with(ph: &Phase, t: &TaskPhase, overlay: &[&OverlayPath]) -> Result<String> {
    let mut svg = String::new();
    draw(&mut svg, ph, t, overlay)
        .map_err(|e| Error::Other(format!("plotting the phase diagram: {e}")))?;
    Ok(svg)
}

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type Drawn = std::result::Result<(), Box<dyn std::error::Error>>;

fn draw(svg: &mut String, ph: &Phase, t: &TaskPhase, overlay: &[&OverlayPath]) -> Drawn {
    let root = SVGBackend::with_string(svg, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!(
        "{} / support {}: optimal success (red 0, green 1), exact on the grid lines",
        t.name(),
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
    strips(&mut chart, t, &g)?;
    boundaries(&mut chart, t, &g)?;
    rows(&mut chart, ph)?;
    if !overlay.is_empty() {
        learned(&mut chart, overlay)?;
    }
    root.present()?;
    Ok(())
}

/// The colour strips, one per gamma line, from the exact breakpoints.
fn strips(chart: &mut Chart, t: &TaskPhase, g: &[f64]) -> Drawn {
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
    Ok(())
}

/// The boundary curves from their exact formulas, over the grid gammas where each was found.
fn boundaries(chart: &mut Chart, t: &TaskPhase, g: &[f64]) -> Drawn {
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
    Ok(())
}

/// The rows' oracle directions (blue lines) and equilibrium segments (purple bars).
fn rows(chart: &mut Chart, ph: &Phase) -> Drawn {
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
    Ok(())
}

/// The learned runs: one colour per reward row, each checkpoint a small dot joined in order,
/// the final point a larger ringed dot; the legend names the rows.
fn learned<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, overlay: &[&OverlayPath]) -> Drawn {
    const PALETTE: [RGBColor; 7] = [
        RGBColor(0, 0, 0),
        RGBColor(255, 140, 0),
        RGBColor(0, 150, 220),
        RGBColor(230, 0, 160),
        RGBColor(255, 230, 0),
        RGBColor(100, 60, 20),
        RGBColor(255, 255, 255),
    ];
    let mut seen: Vec<crate::rewards::RewardFn> = Vec::new();
    for o in overlay {
        let (k, first) = match seen.iter().position(|r| *r == o.reward) {
            Some(k) => (k, false),
            None => {
                seen.push(o.reward);
                (seen.len() - 1, true)
            }
        };
        let c = PALETTE[k % PALETTE.len()];
        chart.draw_series(LineSeries::new(o.points.iter().copied(), c.stroke_width(1)))?;
        chart.draw_series(o.points.iter().map(|&p| Circle::new(p, 2, c.filled())))?;
        if let Some(&last) = o.points.last() {
            chart.draw_series(std::iter::once(Circle::new(last, 5, BLACK.stroke_width(1))))?;
            let s = chart.draw_series(std::iter::once(Circle::new(last, 4, c.filled())))?;
            if first {
                s.label(format!("learned {}", o.reward.name()))
                    .legend(move |(x, y)| Circle::new((x + 6, y), 4, c.filled()));
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 11))
        .draw()?;
    Ok(())
}
