//! What a mission's raster file is: heights in plain local metres (placed by the mission's
//! `origin_north`/`origin_east`), or heights in a coordinate reference system we read (placed
//! by the mission's `[site]`, [`super::resample`]).
//!
//! An ESRI ASCII grid is georeferenced when a `.prj` with the same stem lies beside it (as
//! GDAL writes one), a GeoTIFF when its GeoKeys name a CRS ([`super::geokeys`]).

use super::bounded;
use super::crs::Crs;
use super::geotiff::decode_file;
use super::map_grid::MapGrid;
use super::prj::parse_prj;
use super::raster::{parse_asc_grid, Raster, RasterError};
use std::path::{Path, PathBuf};

/// The raster file formats read, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    EsriAscii,
    GeoTiff,
}

impl Format {
    /// The format of a file by its extension (`.asc`; `.tif`, `.tiff`), case-insensitive.
    pub fn of(path: &Path) -> Option<Format> {
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .as_deref()
        {
            Some("asc") => Some(Format::EsriAscii),
            Some("tif" | "tiff") => Some(Format::GeoTiff),
            _ => None,
        }
    }
}

/// A raster file, read.
#[derive(Debug, Clone)]
pub enum Opened {
    /// In local map metres: [`LocalRaster::place`] makes the [`Raster`].
    Local(LocalRaster),
    /// In a CRS we read.
    Georeferenced {
        grid: MapGrid,
        crs: Crs,
        /// The file that named the CRS (the `.prj`, or the GeoTIFF itself).
        crs_from: PathBuf,
    },
}

/// A raster in local map metres, not yet placed.
#[derive(Debug, Clone)]
pub enum LocalRaster {
    Ascii { text: String },
    Tiff(Box<super::geotiff::Decoded>),
}

impl LocalRaster {
    /// The raster with its map point `origin = [north, east]` at the local origin.
    pub fn place(self, path: &Path, origin: [f64; 2]) -> Result<Raster, RasterError> {
        match self {
            LocalRaster::Ascii { text } => Raster::parse_asc(&text, path, origin),
            LocalRaster::Tiff(d) => d.into_local(path, origin),
        }
    }
}

/// Reads `path` as `format`.
pub fn open(path: &Path, format: Format) -> Result<Opened, RasterError> {
    match format {
        Format::EsriAscii => {
            let text = bounded::read_text(path, bounded::MAX_RASTER_BYTES)?;
            let prj = path.with_extension("prj");
            if !prj.exists() {
                return Ok(Opened::Local(LocalRaster::Ascii { text }));
            }
            let wkt = bounded::read_text(&prj, bounded::MAX_PRJ_BYTES)?;
            let crs = parse_prj(&wkt).map_err(|message| RasterError::Crs {
                path: prj.clone(),
                message,
            })?;
            Ok(Opened::Georeferenced {
                grid: parse_asc_grid(&text, path, true)?,
                crs,
                crs_from: prj,
            })
        }
        Format::GeoTiff => {
            let d = decode_file(path)?;
            match d.keys.crs().map_err(|message| RasterError::Crs {
                path: path.to_path_buf(),
                message,
            })? {
                None => Ok(Opened::Local(LocalRaster::Tiff(Box::new(d)))),
                Some(crs) => Ok(Opened::Georeferenced {
                    grid: d.grid,
                    crs,
                    crs_from: path.to_path_buf(),
                }),
            }
        }
    }
}
