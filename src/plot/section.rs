//! A vertical section of a value over distance and height, like the paper's Fig. 1 (the CFD
//! wind speed over the hills in a Y-section): a heat map above the ground profile.

use super::map::{colour_bar, tick};
use super::{colour, draw_err, render, Figure, PlotError};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Plain data of a section: values at the points of a regular (distance, height) lattice,
/// `None` where there is no air (below the ground).
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    pub title: String,
    /// Axis label of the distance, e.g. "x, north [m]".
    pub s_label: String,
    /// Label of the value, for the colour bar, e.g. "u [m/s]".
    pub value_label: String,
    /// First distance, spacing and number of lattice points along the section.
    pub s: (f64, f64, usize),
    /// First height, spacing and number of lattice points, absolute m.
    pub h: (f64, f64, usize),
    /// `values[k * s.2 + i]` at distance `i`, height `k`.
    pub values: Vec<Option<f64>>,
    /// The ground profile `(distance, height)`, in order of distance.
    pub ground: Vec<[f64; 2]>,
}

/// Draws `section` and writes it to `path` (`.png` or `.svg`).
pub fn plot_section(section: &Section, path: &Path) -> Result<(), PlotError> {
    let (ns, nh) = (section.s.2, section.h.2);
    if ns < 2 || nh < 2 || section.values.len() != ns * nh {
        return Err(PlotError::Input(format!(
            "section has {} values for a {ns} x {nh} lattice (each at least 2)",
            section.values.len()
        )));
    }
    render(&SectionFigure(section), path)
}

struct SectionFigure<'a>(&'a Section);

/// The ground: a mid brown.
const GROUND: RGBColor = RGBColor(150, 110, 70);

impl Figure for SectionFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let sec = self.0;
        let (s0, ds, ns) = sec.s;
        let (h0, dh, nh) = sec.h;
        let (lo, hi) = sec
            .values
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let (w, _) = root.dim_in_pixel();
        let (main, bar) = root.split_horizontally(w.saturating_sub(130));
        let s1 = s0 + ds * (ns - 1) as f64;
        let h1 = h0 + dh * (nh - 1) as f64;
        let mut chart = ChartBuilder::on(&main)
            .caption(&sec.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(s0..s1, h0..h1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .x_desc(sec.s_label.as_str())
            .y_desc("height [m]")
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(draw_err)?;
        let mut cells = Vec::new();
        for k in 0..nh {
            for i in 0..ns {
                if let Some(v) = sec.values[k * ns + i] {
                    let (s, h) = (s0 + ds * i as f64, h0 + dh * k as f64);
                    cells.push(Rectangle::new(
                        [
                            ((s - ds / 2.0).max(s0), (h - dh / 2.0).max(h0)),
                            ((s + ds / 2.0).min(s1), (h + dh / 2.0).min(h1)),
                        ],
                        colour::viridis(colour::normalise(v, lo, hi)).filled(),
                    ));
                }
            }
        }
        chart.draw_series(cells).map_err(draw_err)?;
        let mut poly: Vec<(f64, f64)> = sec
            .ground
            .iter()
            .map(|g| (g[0], g[1].clamp(h0, h1)))
            .collect();
        if let (Some(first), Some(last)) = (sec.ground.first(), sec.ground.last()) {
            poly.push((last[0], h0));
            poly.push((first[0], h0));
        }
        chart
            .draw_series(std::iter::once(Polygon::new(poly, GROUND.filled())))
            .map_err(draw_err)?;
        colour_bar(&bar, lo, hi, &sec.value_label, colour::viridis)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section() -> Section {
        let (ns, nh) = (21, 11);
        let mut values = Vec::new();
        for k in 0..nh {
            for i in 0..ns {
                values.push((k > i / 5).then_some(0.05 * k as f64 - 0.1));
            }
        }
        Section {
            title: "test section".into(),
            s_label: "x, north [m]".into(),
            value_label: "u [m/s]".into(),
            s: (-10.0, 1.0, ns),
            h: (0.0, 1.0, nh),
            values,
            ground: (0..ns).map(|i| [i as f64 - 10.0, (i / 5) as f64]).collect(),
        }
    }

    #[test]
    fn writes_png_and_svg_and_refuses_a_bad_lattice() {
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("s.png");
        plot_section(&section(), &png).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let svg = dir.path().join("s.svg");
        plot_section(&section(), &svg).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("test section") && text.contains("height [m]"));
        let mut bad = section();
        bad.values.pop();
        let e = plot_section(&bad, &png).unwrap_err().to_string();
        assert!(e.contains("230 values"), "{e}");
    }
}
