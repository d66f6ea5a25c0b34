//! PURE: why a raster could not be read, for every format and step (the file, its header,
//! its values, its georeferencing), so the readers, the resampler and the mission's checks
//! share one error without reaching into each other.

use super::crs::Crs;
use super::extent::Extent;
use super::map_text::{map_extent, map_point};
use std::path::PathBuf;

/// Why an ESRI ASCII grid could not be read. Rows and columns count from 1 as a GIS shows
/// them, row 1 the northernmost (the first written).
#[derive(Debug, thiserror::Error)]
pub enum RasterError {
    #[error("cannot read raster {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("raster {path}, line {line}: {message}")]
    Header {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("raster {path}: header key `{key}` is missing ({expected})")]
    MissingKey {
        path: PathBuf,
        key: &'static str,
        expected: &'static str,
    },
    #[error("raster {path}, line {line}: row {row}, column {col}: `{text}` is not a number")]
    Value {
        path: PathBuf,
        line: usize,
        row: usize,
        col: usize,
        text: String,
    },
    #[error(
        "raster {path}, line {line}: row {row}, column {col} has no data ({text}); \
         expected a finite height in metres"
    )]
    NoData {
        path: PathBuf,
        line: usize,
        row: usize,
        col: usize,
        text: String,
    },
    #[error(
        "raster {path} covers {extent} of the local frame, expected it to cover the area \
         plus a {margin} m margin: {needed}"
    )]
    NotCovering {
        path: PathBuf,
        extent: Extent,
        needed: Extent,
        margin: f64,
    },
    #[error("raster {path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("raster {path} is {kind}, expected a regular file")]
    NotAFile { path: PathBuf, kind: &'static str },
    #[error("raster {path} is {bytes} bytes, expected at most {max} bytes")]
    TooLarge { path: PathBuf, bytes: u64, max: u64 },
    #[error(
        "raster {path}: row {row}, column {col} has no data ({text}); expected a finite \
         height in metres"
    )]
    NoDataPixel {
        path: PathBuf,
        row: usize,
        col: usize,
        text: String,
    },
    #[error("raster {path}: coordinate system: {message}")]
    Crs { path: PathBuf, message: String },
    #[error(
        "raster {path} ({crs}): the mission area leaves the raster: local (x, y) = ({:.2}, \
         {:.2}) m, at {lat:.7}, {lon:.7}, is {} in the raster's CRS, outside its extent {}",
        local[0], local[1], map_point(crs, *map), map_extent(crs, extent)
    )]
    Leaves {
        path: PathBuf,
        crs: Crs,
        local: [f64; 2],
        lat: f64,
        lon: f64,
        map: [f64; 2],
        extent: [f64; 4],
    },
    #[error(
        "raster {path}: row {row}, column {col} has no data, and the mission area needs it \
         under local (x, y) = ({:.2}, {:.2}) m, at {lat:.7}, {lon:.7}; expected heights \
         everywhere under the area plus 0.5 m",
        local[0], local[1]
    )]
    NoDataUnder {
        path: PathBuf,
        row: usize,
        col: usize,
        local: [f64; 2],
        lat: f64,
        lon: f64,
    },
    #[error("raster {path}: expected {expected} values (nrows x ncols), found {found}")]
    Count {
        path: PathBuf,
        expected: usize,
        found: usize,
    },
}
