//! PURE: where a resampled raster came from (the file, its CRS, its pixels), which `leeway
//! check` prints, and how many nodes a resampling may make.

use super::crs::Crs;
use std::path::PathBuf;

/// The most lattice nodes a resampled raster may have (32 MB of heights).
pub const MAX_NODES: usize = 4_000_000;

/// Where a resampled raster came from, for `leeway check`.
#[derive(Debug, Clone, PartialEq)]
pub struct Georef {
    /// The raster file.
    pub file: PathBuf,
    pub crs: Crs,
    /// The source raster's rows and columns.
    pub rows: usize,
    pub cols: usize,
    /// Its pixel size along X and Y, in the CRS's units.
    pub pixel: [f64; 2],
    /// Its extent `[x_lo, x_hi, y_lo, y_hi]` in the CRS's units, corner to corner.
    pub extent: [f64; 4],
    /// Its pixels' sides on the ground at the site, metres (along X, along Y).
    pub ground: [f64; 2],
    /// Its pixels without data among those read (the window under the area, and a pixel
    /// round it; all of an ESRI ASCII grid), needed or not.
    pub nodata: usize,
    /// The pixels read (that window; all of an ESRI ASCII grid), for the resource budget.
    pub read: usize,
}
