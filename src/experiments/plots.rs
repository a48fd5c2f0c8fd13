//! SVG learning curves (plotters, SVG backend): a pure function of the points, so the same
//! CSVs give byte-identical files.

use plotters::prelude::*;

use crate::error::{Error, Result};

/// One point of a curve: the mean over seeds and the band (min and max over seeds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandPoint {
    /// Frames.
    pub x: f64,
    /// Mean over the seeds with a value at this update.
    pub mean: f64,
    /// Lowest seed.
    pub lo: f64,
    /// Highest seed.
    pub hi: f64,
}

/// One reward row's curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points in increasing `x`.
    pub points: Vec<BandPoint>,
}

/// Colour of the `i`-th row (a fixed, colour-blind-friendly palette: Okabe-Ito).
fn color(i: usize) -> RGBColor {
    const P: [RGBColor; 8] = [
        RGBColor(230, 159, 0),
        RGBColor(86, 180, 233),
        RGBColor(0, 158, 115),
        RGBColor(213, 94, 0),
        RGBColor(0, 114, 178),
        RGBColor(204, 121, 167),
        RGBColor(0, 0, 0),
        RGBColor(240, 228, 66),
    ];
    P[i % P.len()]
}

/// `2.5M`, `200k`, `0`.
pub fn frames_label(x: f64) -> String {
    if x >= 1e6 {
        format!("{}M", trim(x / 1e6))
    } else if x >= 1e3 {
        format!("{}k", trim(x / 1e3))
    } else {
        trim(x)
    }
}

fn trim(v: f64) -> String {
    let s = format!("{v:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The learning curves of one env: success rate against frames, a line (mean over seeds)
/// and a band (min to max over seeds) per row.
pub fn learning_curves(title: &str, y_desc: &str, x_max: f64, series: &[Series]) -> Result<String> {
    let mut svg = String::new();
    draw(&mut svg, title, y_desc, x_max.max(1.0), series)
        .map_err(|e| Error::Other(format!("plotting {title}: {e}")))?;
    Ok(svg)
}

fn draw(
    svg: &mut String,
    title: &str,
    y_desc: &str,
    x_max: f64,
    series: &[Series],
) -> std::result::Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::with_string(svg, (800, 460)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(52)
        .build_cartesian_2d(0f64..x_max, 0f64..1.02)?;
    chart
        .configure_mesh()
        .x_desc("frames")
        .y_desc(y_desc)
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|x| frames_label(*x))
        .y_label_formatter(&|y| format!("{y:.1}"))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for (i, s) in series.iter().enumerate() {
        let c = color(i);
        if s.points.is_empty() {
            // Keep the row in the legend (and the colours of the rows the same in every plot):
            // no run finished, or no training episode ended.
            chart
                .draw_series(LineSeries::new(
                    std::iter::empty::<(f64, f64)>(),
                    c.stroke_width(2),
                ))?
                .label(format!("{} (no data)", s.label))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
            continue;
        }
        let mut band: Vec<(f64, f64)> = s.points.iter().map(|p| (p.x, p.hi)).collect();
        band.extend(s.points.iter().rev().map(|p| (p.x, p.lo)));
        chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.15).filled())))?;
        chart
            .draw_series(LineSeries::new(
                s.points.iter().map(|p| (p.x, p.mean)),
                c.stroke_width(2),
            ))?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels() {
        assert_eq!(frames_label(0.0), "0");
        assert_eq!(frames_label(200_000.0), "200k");
        assert_eq!(frames_label(2_500_000.0), "2.5M");
        assert_eq!(frames_label(10_000_000.0), "10M");
    }

    #[test]
    fn same_points_same_bytes() {
        let s = vec![Series {
            label: "log(D)-log(1-D) <&>".into(),
            points: vec![
                BandPoint {
                    x: 0.0,
                    mean: 0.1,
                    lo: 0.0,
                    hi: 0.2,
                },
                BandPoint {
                    x: 5.0,
                    mean: 0.8,
                    lo: 0.7,
                    hi: 0.9,
                },
            ],
        }];
        let a = learning_curves("Empty", "success rate", 5.0, &s).unwrap();
        let b = learning_curves("Empty", "success rate", 5.0, &s).unwrap();
        assert_eq!(a, b);
        assert!(a.starts_with("<svg") && a.contains("&lt;&amp;&gt;"));
    }
}
