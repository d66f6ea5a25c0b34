//! The per-cell wind field every designation rule produces and the planner reads: constant
//! over each x-y cell of a grid. Its own file below the rules (`designated`, `flow`,
//! `gridded`), which all build one (the paper's rules by hand, hence its fields are the
//! wind module's).

use crate::grid::{Axis, Grid};

/// A wind field that is constant over each x-y cell of a grid (its centre's value), in m/s
/// towards north / east.
#[derive(Debug, Clone, PartialEq)]
pub struct CellWind {
    pub(super) x: Axis,
    pub(super) y: Axis,
    /// Per x-y cell `[fx, fy]`, layout `Grid::xy_index(ix, iy) = ix*ny + iy`.
    pub(super) f: Vec<[f64; 2]>,
    /// Per x-y cell the vertical part `w` (m/s, up), same layout: 0 for the paper's rules,
    /// the sampled flow for `flow:`.
    pub(super) w: Vec<f64>,
}

impl CellWind {
    /// The same wind `f` in every cell.
    pub fn uniform(grid: &Grid, f: [f64; 2]) -> Self {
        CellWind {
            x: grid.x,
            y: grid.y,
            f: vec![f; grid.xy_len()],
            w: vec![0.0; grid.xy_len()],
        }
    }

    /// A field from per-cell values in `xy_index` layout; `None` when the length is not
    /// `nx*ny`.
    pub fn from_cells(grid: &Grid, f: Vec<[f64; 2]>) -> Option<Self> {
        let w = vec![0.0; f.len()];
        Self::with_vertical(grid, f, w)
    }

    /// A field from per-cell horizontal and vertical values in `xy_index` layout; `None`
    /// when either length is not `nx*ny`.
    pub fn with_vertical(grid: &Grid, f: Vec<[f64; 2]>, w: Vec<f64>) -> Option<Self> {
        (f.len() == grid.xy_len() && w.len() == grid.xy_len()).then_some(CellWind {
            x: grid.x,
            y: grid.y,
            f,
            w,
        })
    }

    /// The vertical part `w` (m/s, up) of every cell, layout `ix*ny + iy`.
    pub fn vertical(&self) -> &[f64] {
        &self.w
    }

    /// Number of cells along x.
    pub fn nx(&self) -> usize {
        self.x.n
    }

    /// Number of cells along y.
    pub fn ny(&self) -> usize {
        self.y.n
    }

    /// All cells, layout `ix*ny + iy`.
    pub fn cells(&self) -> &[[f64; 2]] {
        &self.f
    }

    /// The wind of cell `(ix, iy)`. Panics when the cell is outside the grid (a programming
    /// error, not an input error).
    pub fn at_cell(&self, ix: usize, iy: usize) -> [f64; 2] {
        assert!(
            ix < self.x.n && iy < self.y.n,
            "cell ({ix}, {iy}) outside the grid"
        );
        self.f[ix * self.y.n + iy]
    }

    /// The designated wind at a point: its cell's value; outside the area, the nearest cell
    /// (spec). NaN coordinates read cell 0 on that axis.
    pub fn at(&self, x: f64, y: f64) -> [f64; 2] {
        self.at_cell(self.x.clamped_index(x), self.y.clamped_index(y))
    }

    /// Whether cell `(ix, iy)` is calm (`f == 0`).
    pub fn is_calm(&self, ix: usize, iy: usize) -> bool {
        self.at_cell(ix, iy) == [0.0, 0.0]
    }

    /// Number of cells with `f == 0` (the paper scenario's `terrain` rule gives 88 of 400).
    pub fn calm_cells(&self) -> usize {
        self.f.iter().filter(|f| **f == [0.0, 0.0]).count()
    }
}
