//! Terrain height maps `Zg(x, y)` (heights up, metres) and their gradient: analytic shapes
//! ([`analytic`]) and rasters read from ESRI ASCII grids ([`raster`]) or GeoTIFFs
//! ([`geotiff`]).
//!
//! The planner, the pilot and the SITL all read the ground through [`HeightMap`], so an
//! analytic terrain and a raster are interchangeable everywhere.

pub mod analytic;
pub mod asc;
pub mod bounded;
pub mod crs;
pub mod extent;
pub mod gdal_metadata;
pub mod geokeys;
pub mod georef;
pub mod geotiff;
pub mod kruger;
pub mod map_grid;
pub mod map_text;
pub mod prj;
pub mod raster;
pub mod raster_error;
pub mod resample;
pub mod source;
#[cfg(test)]
pub mod test_tiff;
pub mod vertical;

pub use analytic::{AnalyticTerrain, Hill};
pub use raster::Raster;
pub use raster_error::RasterError;

/// A ground height field `Zg(x, y)` in the local frame (x north, y east), heights up.
pub trait HeightMap: Send + Sync {
    /// Ground height at `(x, y)`, metres.
    fn height(&self, x: f64, y: f64) -> f64;

    /// Horizontal sample spacing of the underlying data, when it has one (a raster's cell
    /// size); `None` for analytic terrain. The designated-wind rule samples at this spacing
    /// when it is finer than 1 m.
    fn resolution(&self) -> Option<f64> {
        None
    }
}

/// Step of the central differences used for the terrain gradient (spec, eqs. 12-13).
pub const GRADIENT_STEP: f64 = 0.5;

/// `∇Zg(x, y)` by central differences: `(Zg(x+0.5) - Zg(x-0.5)) / 1.0` per axis.
pub fn gradient(map: &dyn HeightMap, x: f64, y: f64) -> [f64; 2] {
    let h = GRADIENT_STEP;
    [
        (map.height(x + h, y) - map.height(x - h, y)) / (2.0 * h),
        (map.height(x, y + h) - map.height(x, y - h)) / (2.0 * h),
    ]
}

/// A mission's terrain: either analytic shapes or a raster read from a file.
#[derive(Debug, Clone, PartialEq)]
pub enum Terrain {
    Analytic(AnalyticTerrain),
    /// An ESRI ASCII grid, already read and placed in the local frame.
    Raster(Raster),
}

impl HeightMap for Terrain {
    fn height(&self, x: f64, y: f64) -> f64 {
        match self {
            Terrain::Analytic(t) => t.height(x, y),
            Terrain::Raster(t) => t.height(x, y),
        }
    }

    fn resolution(&self) -> Option<f64> {
        match self {
            Terrain::Analytic(t) => t.resolution(),
            Terrain::Raster(t) => t.resolution(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Plane;
    impl HeightMap for Plane {
        fn height(&self, x: f64, y: f64) -> f64 {
            0.03 * x - 0.5 * y + 7.0
        }
    }

    #[test]
    fn gradient_of_a_plane_is_exact() {
        let g = gradient(&Plane, 12.0, -3.0);
        assert!((g[0] - 0.03).abs() < 1e-12);
        assert!((g[1] + 0.5).abs() < 1e-12);
    }
}
