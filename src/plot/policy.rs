//! One slice of a solved policy: the value as a heat map and the greedy action per x-y cell,
//! for one heading cell and one yaw-rate cell, over the terrain contours.

use super::map::{self, at};
use super::{colour, draw_err, render, Figure, PlotError};
use crate::grid::Grid;
use crate::terrain::HeightMap;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Draws the value `values[s]` and the action `actions[s]` (each indexed by the grid's state
/// index, `grid.len()` long; actions in `{-1, 0, +1}`) of the states in ψ cell `psi_cell`
/// and ψ̇ cell `rate_cell`, over `terrain`'s contours, with the goal cell `(ix, iy)`
/// outlined, and writes the figure to `path` (`.png` or `.svg`).
///
/// Glyphs: `↺` is `a = -1` (yaw rate decreases: turning towards the left, anticlockwise seen
/// from above), `·` is `a = 0`, `↻` is `a = +1`.
#[allow(clippy::too_many_arguments)]
pub fn plot_policy(
    grid: &Grid,
    terrain: &dyn HeightMap,
    values: &[f64],
    actions: &[i8],
    psi_cell: usize,
    rate_cell: usize,
    goal: (usize, usize),
    path: &Path,
) -> Result<(), PlotError> {
    if values.len() != grid.len() || actions.len() != grid.len() {
        return Err(PlotError::Input(format!(
            "expected {} values and actions (one per state), got {} and {}",
            grid.len(),
            values.len(),
            actions.len()
        )));
    }
    if psi_cell >= grid.psi.n || rate_cell >= grid.rate.n {
        return Err(PlotError::Input(format!(
            "cell psi {psi_cell}, rate {rate_cell} outside the grid's {} x {}",
            grid.psi.n, grid.rate.n
        )));
    }
    if goal.0 >= grid.x.n || goal.1 >= grid.y.n {
        return Err(PlotError::Input(format!(
            "goal cell ({}, {}) outside the grid's {} x {}",
            goal.0, goal.1, grid.x.n, grid.y.n
        )));
    }
    if let Some(a) = actions.iter().find(|a| !(-1..=1).contains(*a)) {
        return Err(PlotError::Input(format!(
            "action {a}, expected -1, 0 or +1"
        )));
    }
    render(
        &PolicyFigure {
            grid,
            terrain,
            values,
            actions,
            psi_cell,
            rate_cell,
            goal,
        },
        path,
    )
}

struct PolicyFigure<'a> {
    grid: &'a Grid,
    terrain: &'a dyn HeightMap,
    values: &'a [f64],
    actions: &'a [i8],
    psi_cell: usize,
    rate_cell: usize,
    goal: (usize, usize),
}

/// The glyph of an action.
fn glyph(a: i8) -> &'static str {
    match a {
        -1 => "↺",
        1 => "↻",
        _ => "·",
    }
}

impl Figure for PolicyFigure<'_> {
    fn size(&self) -> (u32, u32) {
        map::figure_size(self.grid)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let g = self.grid;
        let (main, bar) = map::split(root);
        let psi = g.psi.centre(self.psi_cell);
        let rate = g.rate.centre(self.rate_cell);
        let caption = format!(
            "value and action at heading {psi:.1}° (ψ cell {}), yaw rate {rate:.2} °/s (cell {})",
            self.psi_cell, self.rate_cell
        );
        let mut chart = map::chart(&main, g, &caption)?;
        let (lo, hi) = self.value_range();
        self.draw_values(&mut chart, (lo, hi))?;
        let l = map::lattice(g, self.terrain);
        map::contours(&mut chart, &l, WHITE.mix(0.55))?;
        self.draw_glyphs(&mut chart, (lo, hi))?;
        self.draw_marks(&mut chart, psi)?;
        map::legend(&mut chart)?;
        map::colour_bar(&bar, lo, hi, "value V", colour::viridis)?;
        Ok(())
    }
}

impl PolicyFigure<'_> {
    /// The state index of x-y cell `(ix, iy)` in this slice.
    fn state(&self, ix: usize, iy: usize) -> usize {
        self.grid.index([ix, iy, self.psi_cell, self.rate_cell])
    }

    /// The lowest and highest finite value of the slice (0, 0 when none is finite): the
    /// colour scale.
    fn value_range(&self) -> (f64, f64) {
        let g = self.grid;
        let state = |ix: usize, iy: usize| self.state(ix, iy);
        let slice: Vec<f64> = (0..g.x.n)
            .flat_map(|ix| (0..g.y.n).map(move |iy| (ix, iy)))
            .map(|(ix, iy)| self.values[state(ix, iy)])
            .filter(|v| v.is_finite())
            .collect();
        let lo = slice.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = slice.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() {
            (lo, hi)
        } else {
            (0.0, 0.0)
        }
    }

    /// The value of each x-y cell as its colour on the scale (grey where it is not finite).
    fn draw_values<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut map::Chart<'a, DB>,
        (lo, hi): (f64, f64),
    ) -> Result<(), PlotError> {
        let g = self.grid;
        let state = |ix: usize, iy: usize| self.state(ix, iy);
        let (wx, wy) = (g.x.width(), g.y.width());
        let mut cells = Vec::with_capacity(g.xy_len());
        for ix in 0..g.x.n {
            for iy in 0..g.y.n {
                let (x0, y0) = (g.x.cell_lo(ix), g.y.cell_lo(iy));
                let v = self.values[state(ix, iy)];
                let c = if v.is_finite() {
                    colour::viridis(colour::normalise(v, lo, hi))
                } else {
                    RGBColor(200, 200, 200)
                };
                cells.push(Rectangle::new(
                    [at(x0, y0), at(x0 + wx, y0 + wy)],
                    c.filled(),
                ));
            }
        }
        chart.draw_series(cells).map_err(draw_err)?;
        Ok(())
    }

    /// The action of each x-y cell but the goal's as its glyph, white on the dark half of the
    /// scale and black on the light half.
    fn draw_glyphs<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut map::Chart<'a, DB>,
        (lo, hi): (f64, f64),
    ) -> Result<(), PlotError> {
        let g = self.grid;
        let state = |ix: usize, iy: usize| self.state(ix, iy);
        // Glyph size: half a cell in pixels, at least 10 px.
        let (w_px, h_px) = chart.plotting_area().dim_in_pixel();
        let cell_px = (w_px as f64 / g.y.n as f64).min(h_px as f64 / g.x.n as f64);
        let size = (cell_px * 0.55).clamp(10.0, 40.0);
        let centre = Pos::new(HPos::Center, VPos::Center);
        let glyph_style = |v: f64| {
            // White glyphs on the dark half of viridis, black on the light half.
            let dark = !v.is_finite() || colour::normalise(v, lo, hi) < 0.6;
            ("sans-serif", size)
                .into_font()
                .color(if dark { &WHITE } else { &BLACK })
                .pos(centre)
        };
        let mut texts = Vec::new();
        for ix in 0..g.x.n {
            for iy in 0..g.y.n {
                if (ix, iy) == self.goal {
                    continue;
                }
                let s = state(ix, iy);
                texts.push(Text::new(
                    glyph(self.actions[s]),
                    at(g.x.centre(ix), g.y.centre(iy)),
                    glyph_style(self.values[s]),
                ));
            }
        }
        chart.draw_series(texts).map_err(draw_err)?;
        Ok(())
    }

    /// The goal cell's outline, the glyphs' legend and the slice's heading `psi` as an arrow.
    fn draw_marks<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut map::Chart<'a, DB>,
        psi: f64,
    ) -> Result<(), PlotError> {
        let g = self.grid;
        let (wx, wy) = (g.x.width(), g.y.width());
        let centre = Pos::new(HPos::Center, VPos::Center);
        let (gx, gy) = (g.x.cell_lo(self.goal.0), g.y.cell_lo(self.goal.1));
        let red = RGBColor(230, 30, 30);
        chart
            .draw_series([Rectangle::new(
                [at(gx, gy), at(gx + wx, gy + wy)],
                red.stroke_width(3),
            )])
            .map_err(draw_err)?
            .label("goal cell")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], red.stroke_width(2))
            });
        let legend_font = ("sans-serif", 16).into_font().color(&BLACK).pos(centre);
        for (a, text) in [
            (-1i8, "a = -1: yaw rate down"),
            (0, "a = 0: hold yaw rate"),
            (1, "a = +1: yaw rate up"),
        ] {
            let f = legend_font.clone();
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(draw_err)?
                .label(text)
                .legend(move |(x, y)| Text::new(glyph(a), (x + 10, y), f.clone()));
        }
        // The heading of this slice as an arrow in the lower-left corner.
        let len = 0.12 * g.x.span().min(g.y.span());
        let (hx, hy) = (g.x.lo + 0.1 * g.x.span(), g.y.lo + 0.1 * g.y.span());
        let d = crate::wind::unit_towards(psi);
        let d = [len * d[0], len * d[1]];
        chart
            .draw_series([PathElement::new(
                super::wind::arrow([hx - d[0] / 2.0, hy - d[1] / 2.0], d),
                RGBColor(255, 120, 0).stroke_width(4),
            )])
            .map_err(draw_err)?
            .label(format!("heading {psi:.1}°"))
            .legend(|(x, y)| {
                PathElement::new(
                    vec![
                        (x, y),
                        (x + 20, y),
                        (x + 15, y - 4),
                        (x + 20, y),
                        (x + 15, y + 4),
                    ],
                    RGBColor(255, 120, 0).stroke_width(3),
                )
            });
        Ok(())
    }
}
