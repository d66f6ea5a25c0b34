//! The map frame every figure shares: north (x) up, east (y) right, terrain shading and
//! contours, obstacles, destination and starts, and a colour bar.

use super::colour::{nice_step, normalise, terrain as terrain_colour};
use super::contour::Lattice;
use super::{draw_err, PlotError};
use crate::grid::Grid;
use crate::mission::{Obstacle, Start};
use crate::terrain::HeightMap;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

pub type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Samples per axis for shading and contours.
const LATTICE: usize = 121;

/// A tick label: no decimals for whole numbers, else up to three significant decimals.
pub fn tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{:.0}", v.round() + 0.0)
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Chart coordinates of a local point: horizontal = y (east), vertical = x (north).
pub fn at(x: f64, y: f64) -> (f64, f64) {
    (y, x)
}

/// Pixel size of a map figure for the area: about 760 px across the plot, the height set
/// by the area's aspect ratio, plus room for axes, caption and colour bar.
pub fn figure_size(grid: &Grid) -> (u32, u32) {
    let aspect = (grid.x.span() / grid.y.span()).clamp(0.3, 1.6);
    let plot_w = 760.0;
    (plot_w as u32 + 230, (plot_w * aspect) as u32 + 120)
}

/// Splits the root into the map area and a colour-bar strip on the right.
pub fn split<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let (w, _) = root.dim_in_pixel();
    root.split_horizontally(w.saturating_sub(130))
}

/// The chart over the grid's area with axes and a caption.
pub fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    grid: &Grid,
    caption: &str,
) -> Result<Chart<'a, DB>, PlotError> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(grid.y.lo..grid.y.hi, grid.x.lo..grid.x.hi)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .x_desc("y, east [m]")
        .y_desc("x, north [m]")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(draw_err)?;
    Ok(chart)
}

/// Heights of the terrain over the area.
pub fn lattice(grid: &Grid, terrain: &dyn HeightMap) -> Lattice {
    Lattice::sample(
        |x, y| terrain.height(x, y),
        (grid.x.lo, grid.x.hi, LATTICE),
        (grid.y.lo, grid.y.hi, LATTICE),
    )
}

/// Fills the plot with the pale hypsometric terrain colours.
pub fn shade<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    l: &Lattice,
) -> Result<(), PlotError> {
    let (lo, hi) = l.range();
    let mut rects = Vec::with_capacity((l.nx - 1) * (l.ny - 1));
    for i in 0..l.nx - 1 {
        for j in 0..l.ny - 1 {
            let z = (l.z[i * l.ny + j] + l.z[(i + 1) * l.ny + j + 1]) / 2.0;
            let (x0, y0) = (l.x0 + i as f64 * l.dx, l.y0 + j as f64 * l.dy);
            rects.push(Rectangle::new(
                [at(x0, y0), at(x0 + l.dx, y0 + l.dy)],
                terrain_colour(normalise(z, lo, hi)).filled(),
            ));
        }
    }
    chart.draw_series(rects).map_err(draw_err)?;
    Ok(())
}

/// Contour step for a height range: about ten lines.
pub fn contour_step(l: &Lattice) -> f64 {
    let (lo, hi) = l.range();
    nice_step(hi - lo, 10.0)
}

/// Draws contour lines every [`contour_step`], every fifth one heavier and labelled in the
/// legend as "contours every N m".
pub fn contours<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    l: &Lattice,
    colour: RGBAColor,
) -> Result<(), PlotError> {
    let (lo, hi) = l.range();
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return Ok(());
    }
    let step = contour_step(l);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    for k in first..=last {
        let level = k as f64 * step;
        let width = if k % 5 == 0 { 2 } else { 1 };
        let style = ShapeStyle::from(colour).stroke_width(width);
        chart
            .draw_series(
                l.contour(level)
                    .into_iter()
                    .map(|[a, b]| PathElement::new(vec![at(a[0], a[1]), at(b[0], b[1])], style)),
            )
            .map_err(draw_err)?;
    }
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
        .map_err(draw_err)?
        .label(format!("contours every {step} m"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(1)));
    Ok(())
}

/// Obstacles as hatched dark shapes.
pub fn obstacles<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    obstacles: &[Obstacle],
) -> Result<(), PlotError> {
    if obstacles.is_empty() {
        return Ok(());
    }
    let fill = RGBColor(60, 60, 60).mix(0.55);
    for o in obstacles {
        let outline: Vec<(f64, f64)> = match o {
            Obstacle::Circle { x, y, radius } => (0..=72)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 72.0;
                    at(x + radius * a.cos(), y + radius * a.sin())
                })
                .collect(),
            Obstacle::Polygon { vertices } => {
                let mut v: Vec<(f64, f64)> = vertices.iter().map(|p| at(p[0], p[1])).collect();
                v.push(v[0]);
                v
            }
        };
        chart
            .draw_series([Polygon::new(outline.clone(), fill.filled())])
            .map_err(draw_err)?;
        chart
            .draw_series([PathElement::new(outline, BLACK.stroke_width(2))])
            .map_err(draw_err)?;
    }
    chart
        .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
        .map_err(draw_err)?
        .label("obstacle")
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], fill.filled()));
    Ok(())
}

/// The destination (red target) and the start points (labelled black triangles).
pub fn marks<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    destination: [f64; 2],
    starts: &[Start],
) -> Result<(), PlotError> {
    let red = RGBColor(200, 20, 20);
    let d = at(destination[0], destination[1]);
    chart
        .draw_series([
            Circle::new(d, 9, red.stroke_width(3)),
            Circle::new(d, 3, red.filled()),
        ])
        .map_err(draw_err)?
        .label("destination")
        .legend(move |(x, y)| Circle::new((x + 10, y), 6, red.stroke_width(2)));
    if starts.is_empty() {
        return Ok(());
    }
    let font = ("sans-serif", 16).into_font().color(&BLACK);
    let range = chart.y_range();
    let (x_lo, x_hi) = (range.start, range.end);
    for s in starts {
        let p = at(s.x, s.y);
        chart
            .draw_series([TriangleMarker::new(p, 8, BLACK.filled())])
            .map_err(draw_err)?;
        // Label above-right of the marker, or below-right near the top edge.
        let near_top = s.x > x_hi - 0.08 * (x_hi - x_lo);
        let (offset, v) = if near_top {
            ((9, 5), VPos::Top)
        } else {
            ((9, -5), VPos::Bottom)
        };
        let style = font.clone().pos(Pos::new(HPos::Left, v));
        chart
            .draw_series([EmptyElement::at(p) + Text::new(s.name.clone(), offset, style)])
            .map_err(draw_err)?;
    }
    chart
        .draw_series(std::iter::empty::<TriangleMarker<(f64, f64), i32>>())
        .map_err(draw_err)?
        .label("start")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLACK.filled()));
    Ok(())
}

/// The legend box, upper right, semi-opaque.
pub fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.75))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(draw_err)
}

/// A vertical colour bar for `[lo, hi]` with a label.
pub fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lo: f64,
    hi: f64,
    label: &str,
    scale: fn(f64) -> RGBColor,
) -> Result<(), PlotError> {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    let mut bar = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(57)
        .margin_right(40)
        .y_label_area_size(50)
        .caption(label, ("sans-serif", 14))
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(draw_err)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(8)
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(draw_err)?;
    let n = 120;
    let dz = (hi - lo) / n as f64;
    bar.draw_series((0..n).map(|k| {
        let z0 = lo + k as f64 * dz;
        Rectangle::new(
            [(0.0, z0), (1.0, z0 + dz)],
            scale(normalise(z0 + dz / 2.0, lo, hi)).filled(),
        )
    }))
    .map_err(draw_err)?;
    Ok(())
}
