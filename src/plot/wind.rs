//! The designated wind over the terrain, like the paper's Fig. 8: an arrow per free-stream
//! cell, calm cells shaded blue with a ring, destination and starts marked.

use super::map::{self, at};
use super::{colour, draw_err, render, Figure, PlotError};
use crate::mission::Mission;
use crate::wind::CellWind;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Draws `wind` (on `mission`'s grid) over the mission's terrain and writes it to `path`
/// (`.png` or `.svg`), captioned "NAME: designated wind, N of M cells calm".
pub fn plot_wind(mission: &Mission, wind: &CellWind, path: &Path) -> Result<(), PlotError> {
    plot_wind_titled(mission, wind, None, path)
}

/// [`plot_wind`] with a caption of the caller's (for example naming the wind rule); `None`
/// gives the default caption.
pub fn plot_wind_titled(
    mission: &Mission,
    wind: &CellWind,
    title: Option<&str>,
    path: &Path,
) -> Result<(), PlotError> {
    let g = &mission.grid;
    if wind.nx() != g.x.n || wind.ny() != g.y.n {
        return Err(PlotError::Input(format!(
            "wind field has {} x {} cells, the mission grid {} x {}",
            wind.nx(),
            wind.ny(),
            g.x.n,
            g.y.n
        )));
    }
    render(
        &WindFigure {
            mission,
            wind,
            title,
            scale_max: None,
        },
        path,
    )
}

/// Two wind fields side by side with one arrow scale (the longest arrow is the faster field's
/// fastest cell), each with its caption: the paper's Fig. 8 as designated (left) against the
/// actual wind (right).
pub fn plot_wind_pair<'a>(
    mission: &'a Mission,
    left: (&'a CellWind, &'a str),
    right: (&'a CellWind, &'a str),
    path: &Path,
) -> Result<(), PlotError> {
    let g = &mission.grid;
    for (w, _) in [left, right] {
        if w.nx() != g.x.n || w.ny() != g.y.n {
            return Err(PlotError::Input(format!(
                "wind field has {} x {} cells, the mission grid {} x {}",
                w.nx(),
                w.ny(),
                g.x.n,
                g.y.n
            )));
        }
    }
    let fmax = [left.0, right.0]
        .iter()
        .flat_map(|w| w.cells().iter())
        .map(|f| f[0].hypot(f[1]))
        .fold(0.0, f64::max);
    let fig = |(wind, title): (&'a CellWind, &'a str)| WindFigure {
        mission,
        wind,
        title: Some(title),
        scale_max: Some(fmax),
    };
    render(
        &PairFigure {
            left: fig(left),
            right: fig(right),
        },
        path,
    )
}

struct PairFigure<'a> {
    left: WindFigure<'a>,
    right: WindFigure<'a>,
}

impl Figure for PairFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.left.size();
        (2 * w, h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let (w, _) = root.dim_in_pixel();
        let (l, r) = root.split_horizontally(w / 2);
        self.left.draw(&l)?;
        self.right.draw(&r)
    }
}

struct WindFigure<'a> {
    mission: &'a Mission,
    wind: &'a CellWind,
    title: Option<&'a str>,
    /// Arrow length scale (m/s of the longest arrow); the field's own maximum when `None`.
    scale_max: Option<f64>,
}

/// Calm cells: a translucent blue.
const CALM: RGBColor = RGBColor(40, 110, 220);
/// Wind arrows: dark blue.
const ARROW: RGBColor = RGBColor(10, 40, 120);

impl Figure for WindFigure<'_> {
    fn size(&self) -> (u32, u32) {
        map::figure_size(&self.mission.grid)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let m = self.mission;
        let g = &m.grid;
        let (main, bar) = map::split(root);
        let calm = self.wind.calm_cells();
        let mut chart = map::chart(&main, g, &self.caption())?;
        let l = map::lattice(g, &m.terrain);
        map::shade(&mut chart, &l)?;

        // Calm cells under the contours, so the terrain stays readable.
        let (wx, wy) = (g.x.width(), g.y.width());
        let mut calm_rects = Vec::new();
        let mut rings = Vec::new();
        let mut arrows = Vec::new();
        let fmax = self.arrow_scale();
        for ix in 0..g.x.n {
            for iy in 0..g.y.n {
                let (x0, y0) = (g.x.cell_lo(ix), g.y.cell_lo(iy));
                let (cx, cy) = (g.x.centre(ix), g.y.centre(iy));
                let f = self.wind.at_cell(ix, iy);
                if f == [0.0, 0.0] {
                    calm_rects.push(Rectangle::new(
                        [at(x0, y0), at(x0 + wx, y0 + wy)],
                        CALM.mix(0.28).filled(),
                    ));
                    rings.push(Circle::new(at(cx, cy), 4, CALM.stroke_width(2)));
                } else if fmax > 0.0 {
                    // Longest arrow: 80 % of a cell, centred on the cell centre.
                    let s = 0.8 * wx.min(wy) / fmax;
                    let (dx, dy) = (f[0] * s, f[1] * s);
                    arrows.push(arrow([cx - dx / 2.0, cy - dy / 2.0], [dx, dy]));
                }
            }
        }
        chart.draw_series(calm_rects).map_err(draw_err)?;
        map::contours(&mut chart, &l, RGBColor(120, 80, 40).mix(0.75))?;
        map::obstacles(&mut chart, &m.obstacles)?;
        chart
            .draw_series(rings)
            .map_err(draw_err)?
            .label(format!("calm (f = 0), {calm} cells"))
            .legend(|(x, y)| {
                EmptyElement::at((x + 10, y))
                    + Rectangle::new([(-10, -7), (10, 7)], CALM.mix(0.28).filled())
                    + Circle::new((0, 0), 4, CALM.stroke_width(2))
            });
        chart
            .draw_series(
                arrows
                    .into_iter()
                    .map(|a| PathElement::new(a, ARROW.stroke_width(2))),
            )
            .map_err(draw_err)?
            .label(format!("wind, longest arrow {fmax:.2} m/s"))
            .legend(|(x, y)| {
                PathElement::new(
                    vec![
                        (x, y),
                        (x + 20, y),
                        (x + 15, y - 4),
                        (x + 20, y),
                        (x + 15, y + 4),
                    ],
                    ARROW.stroke_width(2),
                )
            });
        cell_lines(&mut chart, g)?;
        map::marks(&mut chart, m.destination, &m.starts)?;
        map::legend(&mut chart)?;
        let (lo, hi) = l.range();
        map::colour_bar(&bar, lo, hi, "ground [m]", colour::terrain)?;
        Ok(())
    }
}

impl WindFigure<'_> {
    /// The title asked for, or the mission's name with the count of calm cells.
    fn caption(&self) -> String {
        let (m, g) = (self.mission, &self.mission.grid);
        let calm = self.wind.calm_cells();
        match self.title {
            Some(t) => t.to_string(),
            None => format!(
                "{}: designated wind, {calm} of {} cells calm",
                m.name,
                g.xy_len()
            ),
        }
    }

    /// The wind speed of the longest arrow, m/s: the field's own largest, or the scale
    /// asked for when larger (so that figures side by side share it).
    fn arrow_scale(&self) -> f64 {
        let own_max = self
            .wind
            .cells()
            .iter()
            .map(|f| f[0].hypot(f[1]))
            .fold(0.0, f64::max);
        self.scale_max.unwrap_or(own_max).max(own_max)
    }
}

/// The cell lines, faint, so the designation's granularity shows.
fn cell_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut map::Chart<'a, DB>,
    g: &crate::grid::Grid,
) -> Result<(), PlotError> {
    let grid_style = BLACK.mix(0.12);
    chart
        .draw_series((1..g.x.n).map(|i| {
            let x = g.x.cell_lo(i);
            PathElement::new(vec![at(x, g.y.lo), at(x, g.y.hi)], grid_style)
        }))
        .map_err(draw_err)?;
    chart
        .draw_series((1..g.y.n).map(|j| {
            let y = g.y.cell_lo(j);
            PathElement::new(vec![at(g.x.lo, y), at(g.x.hi, y)], grid_style)
        }))
        .map_err(draw_err)?;
    Ok(())
}

/// An arrow from `p` along `d` (local x, y) as a chart polyline with a two-stroke head.
pub(super) fn arrow(p: [f64; 2], d: [f64; 2]) -> Vec<(f64, f64)> {
    let tip = [p[0] + d[0], p[1] + d[1]];
    let len = d[0].hypot(d[1]);
    let (ux, uy) = (d[0] / len, d[1] / len);
    let h = 0.3 * len;
    // Head strokes at ±25° back from the tip.
    let (c, s) = (25f64.to_radians().cos(), 25f64.to_radians().sin());
    let left = [
        tip[0] - h * (ux * c - uy * s),
        tip[1] - h * (uy * c + ux * s),
    ];
    let right = [
        tip[0] - h * (ux * c + uy * s),
        tip[1] - h * (uy * c - ux * s),
    ];
    vec![
        at(p[0], p[1]),
        at(tip[0], tip[1]),
        at(left[0], left[1]),
        at(tip[0], tip[1]),
        at(right[0], right[1]),
    ]
}
