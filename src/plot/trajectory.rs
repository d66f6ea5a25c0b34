//! Flown or simulated tracks over the terrain (paper Figs. 9 and 10).

use super::map::{self, at};
use super::{colour, draw_err, render, Figure, PlotError};
use crate::mission::Mission;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Track colours, distinct on the pale terrain shading.
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// Draws each track (a label and local `[x, y]` points in flight order) over the mission's
/// terrain, obstacles, destination and starts, and writes it to `path` (`.png` or `.svg`).
/// A track starts at a ring and ends at a cross. Tracks may leave the area; they are
/// clipped to it.
pub fn plot_trajectory<L: AsRef<str>>(
    mission: &Mission,
    tracks: &[(L, Vec<[f64; 2]>)],
    path: &Path,
) -> Result<(), PlotError> {
    for (label, points) in tracks {
        if let Some(p) = points
            .iter()
            .find(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(PlotError::Input(format!(
                "track `{}` has a non-finite point {p:?}",
                label.as_ref()
            )));
        }
    }
    let tracks: Vec<(&str, &[[f64; 2]])> = tracks
        .iter()
        .map(|(l, p)| (l.as_ref(), p.as_slice()))
        .collect();
    render(&TrackFigure { mission, tracks }, path)
}

struct TrackFigure<'a> {
    mission: &'a Mission,
    tracks: Vec<(&'a str, &'a [[f64; 2]])>,
}

impl Figure for TrackFigure<'_> {
    fn size(&self) -> (u32, u32) {
        map::figure_size(&self.mission.grid)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let m = self.mission;
        let g = &m.grid;
        let (main, bar) = map::split(root);
        let mut chart = map::chart(&main, g, &format!("{}: tracks", m.name))?;
        let l = map::lattice(g, &m.terrain);
        map::shade(&mut chart, &l)?;
        map::contours(&mut chart, &l, RGBColor(120, 80, 40).mix(0.75))?;
        map::obstacles(&mut chart, &m.obstacles)?;
        for (k, (label, points)) in self.tracks.iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            let line: Vec<(f64, f64)> = points.iter().map(|p| at(p[0], p[1])).collect();
            chart
                .draw_series([PathElement::new(line.clone(), c.stroke_width(3))])
                .map_err(draw_err)?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                });
            if let (Some(first), Some(last)) = (line.first(), line.last()) {
                chart
                    .draw_series([
                        Circle::new(*first, 6, c.stroke_width(2)).into_dyn(),
                        Cross::new(*last, 7, c.stroke_width(3)).into_dyn(),
                    ])
                    .map_err(draw_err)?;
            }
        }
        map::marks(&mut chart, m.destination, &m.starts)?;
        map::legend(&mut chart)?;
        let (lo, hi) = l.range();
        map::colour_bar(&bar, lo, hi, "ground [m]", colour::terrain)?;
        Ok(())
    }
}
