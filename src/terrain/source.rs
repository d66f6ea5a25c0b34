//! What a mission's raster file is: heights in plain local metres (placed by the mission's
//! `origin_north`/`origin_east`), or heights in a coordinate reference system we read (placed
//! by the mission's `[site]`, [`super::resample`]).
//!
//! An ESRI ASCII grid is georeferenced when a `.prj` with the same stem lies beside it (as
//! GDAL writes one), a GeoTIFF when its GeoKeys name a CRS ([`super::geokeys`]).

use super::asc::parse_asc_grid;
use super::bounded;
use super::crs::Crs;
use super::georef::MAX_NODES;
use super::geotiff::{header_file, read_window_file, Decoded, Header, MAX_WINDOW_PIXELS};
use super::map_grid::MapGrid;
use super::prj::parse_prj;
use super::raster::Raster;
use super::raster_error::RasterError;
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
        grid: GeoGrid,
        crs: Crs,
        /// The file that named the CRS (the `.prj`, or the GeoTIFF itself).
        crs_from: PathBuf,
    },
}

/// A georeferenced raster's pixels: all read (an ESRI ASCII grid), or a GeoTIFF whose tags
/// are read and whose pixels are read by window, only those under the mission area.
#[derive(Debug, Clone)]
pub enum GeoGrid {
    Read(MapGrid),
    Tiff { path: PathBuf, header: Box<Header> },
}

impl GeoGrid {
    /// Rows and columns of the whole raster.
    pub fn shape(&self) -> (usize, usize) {
        match self {
            GeoGrid::Read(g) => (g.rows, g.cols),
            GeoGrid::Tiff { header, .. } => (header.rows, header.cols),
        }
    }

    /// Pixel sizes along X and Y, map units.
    pub fn pixel(&self) -> [f64; 2] {
        match self {
            GeoGrid::Read(g) => [g.dx, g.dy],
            GeoGrid::Tiff { header, .. } => header.pixel(),
        }
    }

    /// The whole raster's extent `[x_lo, x_hi, y_lo, y_hi]`, corner to corner, map units.
    pub fn extent(&self) -> [f64; 4] {
        match self {
            GeoGrid::Read(g) => g.extent(),
            GeoGrid::Tiff { header, .. } => header.extent(),
        }
    }

    /// The pixels under the map rectangle `bbox` (`[x_lo, x_hi, y_lo, y_hi]`) and a pixel
    /// round it, read; `None` when the rectangle misses the raster.
    pub fn read_under(&self, bbox: [f64; 4]) -> Result<Option<MapGrid>, RasterError> {
        match self {
            GeoGrid::Read(g) => Ok(Some(g.clone())),
            GeoGrid::Tiff { path, header } => match header.window(bbox) {
                None => Ok(None),
                Some(w) => {
                    let d: Decoded = read_window_file(path, header, &w)?;
                    Ok(Some(d.grid))
                }
            },
        }
    }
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

/// An upper bound on the bytes that reading `path` as `format` ([`open`], then placing or
/// resampling it) holds, from the file's size or header alone, before any height is read:
/// - an ESRI ASCII grid: its text, and its heights as `f64` (a height takes at least two
///   characters, a digit and a separator, so at most four bytes of heights per byte of text);
/// - a GeoTIFF in local metres: all its pixels as `f64`;
/// - a georeferenced GeoTIFF: the pixels of one window, at most [`MAX_WINDOW_PIXELS`] and at
///   most the file's;
/// - a georeferenced raster of either kind: its resampled lattice, at most [`MAX_NODES`].
pub fn read_bound(path: &Path, format: Format) -> Result<u64, RasterError> {
    let f = std::mem::size_of::<f64>() as u64;
    let lattice = MAX_NODES as u64 * f;
    match format {
        Format::EsriAscii => {
            let (_, len) = bounded::open_file(path, bounded::MAX_RASTER_BYTES)?;
            let georeferenced = path.with_extension("prj").exists();
            Ok(len.saturating_mul(5) + if georeferenced { lattice } else { 0 })
        }
        Format::GeoTiff => {
            let header = header_file(path)?;
            let pixels = (header.rows as u64).saturating_mul(header.cols as u64);
            let crs = header.keys.crs().map_err(|message| RasterError::Crs {
                path: path.to_path_buf(),
                message,
            })?;
            Ok(match crs {
                None => pixels.saturating_mul(f),
                Some(_) => pixels.min(MAX_WINDOW_PIXELS as u64) * f + lattice,
            })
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
                grid: GeoGrid::Read(parse_asc_grid(&text, path, true)?),
                crs,
                crs_from: prj,
            })
        }
        Format::GeoTiff => {
            let header = header_file(path)?;
            match header.keys.crs().map_err(|message| RasterError::Crs {
                path: path.to_path_buf(),
                message,
            })? {
                None => {
                    let d = read_window_file(path, &header, &header.all())?;
                    Ok(Opened::Local(LocalRaster::Tiff(Box::new(d))))
                }
                Some(crs) => Ok(Opened::Georeferenced {
                    grid: GeoGrid::Tiff {
                        path: path.to_path_buf(),
                        header: Box::new(header),
                    },
                    crs,
                    crs_from: path.to_path_buf(),
                }),
            }
        }
    }
}
