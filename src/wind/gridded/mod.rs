//! Gridded 3-D wind fields read from VTK files (a CFD run, ours from `leeway-cfd` or the
//! user's, or a WindNinja output converted to VTK): the reader and writer ([`vtk`]), the grid
//! and its sampling ([`grid`]), and the planning wind `field:FILE` sampled from one
//! ([`planning`]). The SITL flies in the same fields (`leeway_sitl::wind`, which re-exports
//! these), so the planner and the simulator read one file one way.

pub mod grid;
pub mod planning;
pub mod vtk;

pub use grid::{Columns, WindGrid};
pub use planning::{cell_wind_from_field, PlanningWind};

use super::truth::TruthWindError;

/// Why a wind field (or a truth-wind spec naming one) cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum WindError {
    #[error(transparent)]
    Spec(#[from] TruthWindError),
    #[error("cannot read wind field {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("wind field {path}, line {line}: {message}")]
    Vtk {
        path: String,
        line: usize,
        message: String,
    },
    #[error("wind field {path} does not cover the flight volume: no data at x = {x:.1} m, y = {y:.1} m, height {h:.1} m (grid covers x {x_range:?}, y {y_range:?}, height {h_range:?})")]
    NotCovered {
        path: String,
        x: f64,
        y: f64,
        h: f64,
        x_range: [f64; 2],
        y_range: [f64; 2],
        h_range: [f64; 2],
    },
    #[error("cannot write wind field {path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}
