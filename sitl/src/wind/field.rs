//! The gridded wind field ([`leeway::wind::gridded`], where the planner's `field:` wind reads
//! the same files) as the simulator's steady wind.

pub use leeway::wind::gridded::grid::*;

use super::MeanWind;
use nalgebra::Vector3;

/// A [`WindGrid`] as a steady wind; outside the grid it holds the nearest boundary value
/// (the simulator has checked the flight volume, and reports when the vehicle leaves it).
impl MeanWind for WindGrid {
    fn wind_ned(&self, x: f64, y: f64, z_ned: f64) -> Vector3<f64> {
        let clamp = |v: f64, a: usize| {
            let r = self.range(a);
            v.clamp(r[0], r[1])
        };
        let v = self
            .sample(clamp(x, 0), clamp(y, 1), clamp(-z_ned, 2))
            .unwrap_or([0.0; 3]);
        Vector3::new(v[0], v[1], -v[2])
    }
}

/// Sample any steady wind (e.g. the analytic model) onto a grid, to write it with
/// [`crate::wind::vtk::write`] and look at it in ParaView.
pub fn from_mean_wind(
    wind: &dyn MeanWind,
    origin: [f64; 3],
    spacing: [f64; 3],
    dims: [usize; 3],
) -> WindGrid {
    WindGrid::from_fn(origin, spacing, dims, |x, y, h| {
        let v = wind.wind_ned(x, y, -h);
        [v[0], v[1], -v[2]]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn as_a_mean_wind_up_is_minus_z_and_outside_holds_the_boundary() {
        let g = WindGrid::from_fn(
            [-10.0, -20.0, 0.0],
            [5.0, 4.0, 2.0],
            [5, 11, 6],
            |x, y, h| [0.1 * x + 0.02 * y, -0.03 * h, 0.5 + 0.001 * y],
        );
        let w = g.wind_ned(1.3, 7.7, -3.1);
        assert!((w[2] + (0.5 + 0.0077)).abs() < 1e-12);
        assert_eq!(g.wind_ned(50.0, 7.7, -3.1), g.wind_ned(10.0, 7.7, -3.1));
    }

    #[test]
    fn a_mean_wind_sampled_onto_a_grid_reads_back_the_same() {
        let u = crate::wind::UniformWind::new(0.4, 30.0);
        let g = from_mean_wind(&u, [0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [3, 3, 3]);
        let w = g.wind_ned(0.5, 1.5, -0.5);
        assert!((w - u.velocity_ned).norm() < 1e-12);
    }
}
