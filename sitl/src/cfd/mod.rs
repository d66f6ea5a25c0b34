//! The CFD wind of a mission's scenario with OpenFOAM (simpleFoam, k-ε, neutral atmospheric
//! boundary layer), sampled onto the SITL's gridded wind format ([`crate::wind::vtk`]).
//!
//! The pipeline ([`crate::cfd`] holds the pure parts; the `leeway-cfd` binary runs the tools):
//! 1. [`case::CaseSpec::for_mission`]: domain, mesh, inflow and sampling grid from the mission.
//! 2. [`case::write_case`]: the OpenFOAM dictionaries, rendered from the templates under
//!    `sitl/cfd/templates` (compiled in), plus the sampling points.
//! 3. `blockMesh` makes a box of unit height; [`points::follow_terrain`] moves every point
//!    vertically so the bottom follows the terrain and the top stays flat.
//! 4. `simpleFoam` to convergence ([`residuals`] reads its log).
//! 5. `postProcess -dict system/sampleDict -latestTime` samples `U` at the points
//!    ([`sample`]), which become a [`crate::wind::field::WindGrid`] (absolute heights, as the
//!    VTK format stores them; points below the ground hold zero, the no-slip value).
//!
//! 6. [`figures`]: the section at y = 15 m (the paper's Fig. 1) and the 5 m-above-ground
//!    wind per mission cell beside the designated wind (the paper's Fig. 8).
//!
//! Frames: the case is in ENU (OpenFOAM x east, y north, z up, right-handed, as blockMesh
//! needs), the same axes as the VTK file; the mission's `x` north is OpenFOAM `y`. The mesh
//! box is turned to the mission's wind ([`ground::WindFrame`]): inlet upstream, outlet
//! downstream, slip sides along the wind.

pub mod case;
pub mod figures;
pub mod ground;
pub mod points;
pub mod residuals;
pub mod sample;
pub mod wide;

/// Errors of the CFD generator's pure parts.
#[derive(Debug, thiserror::Error)]
pub enum CfdError {
    #[error("mission wind direction {towards_deg}: expected a finite number of degrees")]
    Direction { towards_deg: f64 },
    #[error("mission wind speed {0} m/s: the CFD inflow needs a speed > 0")]
    Speed(f64),
    #[error("cannot write {path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}, line {line}: {message}")]
    Parse {
        path: String,
        line: usize,
        message: String,
    },
    #[error("{path}: no sample at x = {x:.1} m, y = {y:.1} m, height {h:.1} m ({agl:.1} m above ground): the point is outside the mesh")]
    Missing {
        path: String,
        x: f64,
        y: f64,
        h: f64,
        agl: f64,
    },
}
