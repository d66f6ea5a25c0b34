//! Wind for the simulated vehicle (the "actual" wind, as opposed to the planner's designated
//! wind in `leeway::wind`): `uniform`, `analytic` terrain-disturbed, or a gridded `field` read
//! from a VTK file, plus optional Dryden turbulence. Velocities are of the air, towards, in the
//! local NED frame.

pub mod analytic;
pub mod dryden;
pub mod field;
pub mod profile;

pub use leeway::wind::gridded::vtk;

pub use analytic::{AnalyticConfig, AnalyticWind};
pub use dryden::Dryden;
pub use field::WindGrid;
pub use leeway::wind::truth::{TruthWind, TruthWindError};

use nalgebra::Vector3;

/// A steady wind field.
pub trait MeanWind: Send + Sync {
    /// Air velocity (towards) in local NED at `(x, y, z_ned)`.
    fn wind_ned(&self, x: f64, y: f64, z_ned: f64) -> Vector3<f64>;
}

/// The same wind everywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformWind {
    pub velocity_ned: Vector3<f64>,
}

impl UniformWind {
    /// `speed` m/s towards `towards_deg` (from north towards east), horizontal.
    pub fn new(speed: f64, towards_deg: f64) -> UniformWind {
        let (s, c) = towards_deg.to_radians().sin_cos();
        UniformWind {
            velocity_ned: Vector3::new(speed * c, speed * s, 0.0),
        }
    }
}

impl MeanWind for UniformWind {
    fn wind_ned(&self, _x: f64, _y: f64, _z: f64) -> Vector3<f64> {
        self.velocity_ned
    }
}

/// Errors of the wind models (with the gridded field's reader, in `leeway::wind::gridded`).
pub use leeway::wind::gridded::WindError;
