//! Raster terrain from a single-band GeoTIFF (as GDAL writes it), read with the pure-Rust
//! `tiff` crate and placed in the local frame exactly like an ESRI ASCII grid (see
//! [`super::raster`]: easting is our `y`, northing our `x`, minus the mission's origin).
//!
//! Supported: one band of any integer or float sample type, uncompressed, Deflate or LZW,
//! in strips or tiles; georeferencing by `ModelPixelScaleTag` + `ModelTiepointTag` or by a
//! `ModelTransformationTag` without rotation or shear, in any axis direction (GDAL writes a
//! bottom-up raster as a transformation with a positive Y term, a right-to-left one as a
//! negative X scale); `GTRasterTypeGeoKey` PixelIsArea (the default) or PixelIsPoint; the
//! `GDAL_NODATA` tag; heights in metres, feet or US survey feet ([`super::vertical`]) with
//! GDAL's scale and offset ([`super::gdal_metadata`]). Refused with a clear message: several
//! bands, a rotated or sheared transformation, missing georeferencing; for a local raster
//! also non-square pixels and pixels without data. The GeoKeys ([`super::geokeys`]) say
//! whether the raster is in a coordinate reference system we read (then
//! [`super::resample`] places it by the mission's `[site]`) or in plain local metres (placed
//! by the mission's `origin_north`/`origin_east`).
//!
//! Reading is in two steps: [`Header`] (the tags, no pixels), then [`read_window`], which
//! decodes only the strips or tiles under a window of pixels, so a one-degree tile of
//! 10 812² pixels for a mission of 2 km costs what the 2 km cost. A window of more than
//! [`MAX_WINDOW_PIXELS`], or a strip or tile bigger than the decoder's limit, is refused
//! naming the limit and the GDAL command that crops or re-tiles the file.

use super::gdal_metadata::{self, BandScaling};
use super::geokeys::{self, GeoKeys};
use super::map_grid::{FileIndex, MapGrid};
use super::raster::Raster;
use super::raster_error::RasterError;
use std::ops::Range;
use std::path::Path;
use tiff::decoder::{ChunkType, Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::ColorType;

/// `ModelTransformationTag`.
const MODEL_TRANSFORMATION: u16 = 34264;
/// `GDAL_METADATA`: GDAL's XML of band scale, offset and unit ([`gdal_metadata`]).
const GDAL_METADATA: u16 = 42112;

/// The most pixels read from one file: 2^25 (256 MiB of heights as f64), a 5.8 km square of
/// 1 m pixels or a 58 km square of 10 m ones; beyond it the file must be cropped or coarsened.
pub const MAX_WINDOW_PIXELS: usize = 1 << 25;

/// Metres per height unit: the vertical GeoKeys' unit, or GDAL's band unit type when the keys
/// name none; the two must agree when both are given.
fn height_unit(keys: &GeoKeys, scaling: &BandScaling) -> Result<f64, String> {
    let from_keys = keys.metres_per_height_unit()?;
    let keys_say = keys.get(geokeys::VERTICAL_CS_TYPE).is_some()
        || keys.get(geokeys::VERTICAL_UNITS).is_some();
    match scaling.metres_per_unit {
        Some(m) if keys_say && m != from_keys => Err(format!(
            "the vertical GeoKeys give heights in units of {from_keys} m, but GDAL_METADATA's \
             unittype gives {m} m; expected the two to agree"
        )),
        Some(m) => Ok(m),
        None => Ok(from_keys),
    }
}

/// Reads a GeoTIFF height raster in local map metres; `origin = [origin_north, origin_east]`
/// as for [`Raster::read_asc`].
pub fn read_geotiff(path: &Path, origin: [f64; 2]) -> Result<Raster, RasterError> {
    let (file, _) = super::bounded::open_file(path, super::bounded::MAX_RASTER_BYTES)?;
    read_geotiff_from(std::io::BufReader::new(file), path, origin)
}

/// [`read_geotiff`] from any seekable reader; `path` only names the source in errors.
pub fn read_geotiff_from<R: std::io::Read + std::io::Seek>(
    reader: R,
    path: &Path,
    origin: [f64; 2],
) -> Result<Raster, RasterError> {
    decode(reader, path)?.into_local(path, origin)
}

/// Opens a GeoTIFF file and reads its [`Header`].
pub fn header_file(path: &Path) -> Result<Header, RasterError> {
    let (file, _) = super::bounded::open_file(path, super::bounded::MAX_RASTER_BYTES)?;
    let mut dec = decoder(std::io::BufReader::new(file), path)?;
    Header::read(&mut dec, path)
}

/// Opens a GeoTIFF file and reads the pixels of `window` ([`read_window`]), checking that
/// the file still has the header it was opened with.
pub fn read_window_file(
    path: &Path,
    header: &Header,
    window: &Window,
) -> Result<Decoded, RasterError> {
    let (file, _) = super::bounded::open_file(path, super::bounded::MAX_RASTER_BYTES)?;
    let mut dec = decoder(std::io::BufReader::new(file), path)?;
    if Header::read(&mut dec, path)? != *header {
        return Err(RasterError::Format {
            path: path.to_path_buf(),
            message: "changed while it was being read".to_string(),
        });
    }
    read_window(&mut dec, header, window, path)
}

/// A decoded window of a GeoTIFF: its pixels in the raster's own map coordinates, its
/// GeoKeys, and its first pixel without data.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// Heights in metres, NaN where `GDAL_NODATA` or a non-finite value is.
    pub grid: MapGrid,
    pub keys: GeoKeys,
    /// The first pixel without data (in file order): row, column (from 1) and what it holds.
    first_nodata: Option<(usize, usize, String)>,
}

impl Decoded {
    /// The raster in local map metres (the CRS, if any, is not interpreted): square pixels
    /// and every value present, or an error naming the first that is not.
    pub fn into_local(self, path: &Path, origin: [f64; 2]) -> Result<Raster, RasterError> {
        if let Some((row, col, text)) = self.first_nodata {
            return Err(RasterError::NoDataPixel {
                path: path.to_path_buf(),
                row,
                col,
                text,
            });
        }
        let (sx, sy) = (self.grid.dx, self.grid.dy);
        if (sx - sy).abs() > 1e-9 * sx.max(sy) {
            return Err(RasterError::Format {
                path: path.to_path_buf(),
                message: format!("pixels of {sx} x {sy}, expected square pixels"),
            });
        }
        self.grid
            .into_local(origin)
            .ok_or_else(|| RasterError::Format {
                path: path.to_path_buf(),
                message: "georeferencing is not finite".to_string(),
            })
    }
}

/// Decodes a whole single-band GeoTIFF from any seekable reader; `path` only names the
/// source in errors. Pixels may be non-square here (a geographic raster's often are).
pub fn decode<R: std::io::Read + std::io::Seek>(
    reader: R,
    path: &Path,
) -> Result<Decoded, RasterError> {
    let mut dec = decoder(reader, path)?;
    let header = Header::read(&mut dec, path)?;
    let all = header.all();
    read_window(&mut dec, &header, &all, path)
}

fn format_err(path: &Path) -> impl Fn(String) -> RasterError + '_ {
    move |message| RasterError::Format {
        path: path.to_path_buf(),
        message,
    }
}

fn tiff_err(path: &Path) -> impl Fn(tiff::TiffError) -> RasterError + '_ {
    move |e| format_err(path)(format!("not a readable TIFF: {e}"))
}

fn decoder<R: std::io::Read + std::io::Seek>(
    reader: R,
    path: &Path,
) -> Result<Decoder<R>, RasterError> {
    Ok(Decoder::new(reader)
        .map_err(tiff_err(path))?
        .with_limits(Limits::default()))
}

/// Where pixel centres are in map coordinates: the centre of the file's pixel `(c, r)`
/// (column `c` from the first written, row `r` from the first written, both from 0) is
/// `X = x0 + c * dx`, `Y = y0 + r * dy`. `dx < 0` is a raster written east to west, `dy > 0`
/// one written south to north (bottom-up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub x0: f64,
    pub dx: f64,
    pub y0: f64,
    pub dy: f64,
}

/// A rectangle of a file's pixels: columns and rows from 0 in file order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Window {
    pub cols: Range<usize>,
    pub rows: Range<usize>,
}

impl Window {
    /// Its pixel count.
    pub fn pixels(&self) -> usize {
        self.cols.len().saturating_mul(self.rows.len())
    }
}

/// A GeoTIFF's tags: what is needed to place and scale its pixels, before any is read.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    pub rows: usize,
    pub cols: usize,
    pub place: Placement,
    pub keys: GeoKeys,
    nodata: Option<f64>,
    scaling: BandScaling,
    metres_per_unit: f64,
}

impl Header {
    /// Reads the tags of the decoder's image.
    pub fn read<R: std::io::Read + std::io::Seek>(
        dec: &mut Decoder<R>,
        path: &Path,
    ) -> Result<Header, RasterError> {
        let bad = format_err(path);
        let tiff_err = tiff_err(path);
        let (cols, rows) = dec.dimensions().map_err(&tiff_err)?;
        let (cols, rows) = (cols as usize, rows as usize);
        if rows < 2 || cols < 2 {
            return Err(bad(format!(
                "{cols} x {rows} pixels, expected at least 2 x 2"
            )));
        }
        match dec.colortype().map_err(&tiff_err)? {
            ColorType::Gray(_) => {}
            other => {
                return Err(bad(format!(
                    "colour type {other:?}, expected a single band of heights"
                )))
            }
        }
        let keys = match dec.find_tag(Tag::GeoKeyDirectoryTag).map_err(&tiff_err)? {
            Some(v) => GeoKeys::parse(&v.into_u16_vec().map_err(&tiff_err)?).map_err(&bad)?,
            None => GeoKeys::default(),
        };
        let doubles = |dec: &mut Decoder<R>, tag: Tag| -> Result<Option<Vec<f64>>, RasterError> {
            match dec.find_tag(tag).map_err(&tiff_err)? {
                Some(v) => Ok(Some(v.into_f64_vec().map_err(&tiff_err)?)),
                None => Ok(None),
            }
        };
        let transformation = doubles(dec, Tag::Unknown(MODEL_TRANSFORMATION))?;
        let scale = doubles(dec, Tag::ModelPixelScaleTag)?;
        let tie = doubles(dec, Tag::ModelTiepointTag)?;
        // Raster space (I, J) of the centre of pixel (c, r) is (c + off, r + off).
        let off = if keys.pixel_is_point() { 0.0 } else { 0.5 };
        let place = match (transformation, scale, tie) {
            (Some(m), ..) => placement_of_transformation(&m, off).map_err(&bad)?,
            (None, Some(scale), Some(tie)) => {
                placement_of_tiepoint(&scale, &tie, off).map_err(&bad)?
            }
            (None, None, _) => {
                return Err(bad(
                    "no ModelPixelScaleTag or ModelTransformationTag, expected a \
                     georeferenced GeoTIFF"
                        .into(),
                ))
            }
            (None, Some(_), None) => {
                return Err(bad(
                    "no ModelTiepointTag, expected a georeferenced GeoTIFF".into()
                ))
            }
        };
        let corner = |c: f64, r: f64| [place.x0 + c * place.dx, place.y0 + r * place.dy];
        let far = corner(cols as f64, rows as f64);
        if !corner(0.0, 0.0).iter().chain(&far).all(|v| v.is_finite()) {
            return Err(bad("georeferencing is not finite".to_string()));
        }
        let nodata = match dec.find_tag(Tag::GdalNodata).map_err(&tiff_err)? {
            Some(v) => {
                let s = v.into_string().map_err(&tiff_err)?;
                let t = s.trim_matches(|c: char| c == '\0' || c.is_whitespace());
                Some(
                    t.parse::<f64>()
                        .map_err(|_| bad(format!("GDAL_NODATA `{t}` is not a number")))?,
                )
            }
            None => None,
        };
        let scaling = match dec
            .find_tag(Tag::Unknown(GDAL_METADATA))
            .map_err(&tiff_err)?
        {
            Some(v) => gdal_metadata::parse(&v.into_string().map_err(&tiff_err)?).map_err(&bad)?,
            None => BandScaling::default(),
        };
        let metres_per_unit = height_unit(&keys, &scaling).map_err(|message| RasterError::Crs {
            path: path.to_path_buf(),
            message,
        })?;
        Ok(Header {
            rows,
            cols,
            place,
            keys,
            nodata,
            scaling,
            metres_per_unit,
        })
    }

    /// Every pixel of the file.
    pub fn all(&self) -> Window {
        Window {
            cols: 0..self.cols,
            rows: 0..self.rows,
        }
    }

    /// Pixel sizes along X and Y, map units.
    pub fn pixel(&self) -> [f64; 2] {
        [self.place.dx.abs(), self.place.dy.abs()]
    }

    /// `[x_lo, x_hi, y_lo, y_hi]`: the raster's extent, corner to corner, in map units.
    pub fn extent(&self) -> [f64; 4] {
        let p = &self.place;
        let xs = [p.x0 - p.dx / 2.0, p.x0 + (self.cols as f64 - 0.5) * p.dx];
        let ys = [p.y0 - p.dy / 2.0, p.y0 + (self.rows as f64 - 0.5) * p.dy];
        [
            xs[0].min(xs[1]),
            xs[0].max(xs[1]),
            ys[0].min(ys[1]),
            ys[0].max(ys[1]),
        ]
    }

    /// The pixels whose centres a bilinear sample anywhere in `[x_lo, x_hi, y_lo, y_hi]` (map
    /// units) may need: the rectangle plus one pixel each side, clipped to the file. `None`
    /// when the rectangle misses the raster.
    pub fn window(&self, bbox: [f64; 4]) -> Option<Window> {
        let p = &self.place;
        let range = |lo: f64, hi: f64, a0: f64, d: f64, n: usize| -> Option<Range<usize>> {
            let (u, v) = ((lo - a0) / d, (hi - a0) / d);
            let (u, v) = (u.min(v).floor() - 1.0, u.max(v).ceil() + 1.0);
            if !(u.is_finite() && v.is_finite()) || v < 0.0 || u > (n - 1) as f64 {
                return None;
            }
            let first = u.max(0.0) as usize;
            let last = (v.min((n - 1) as f64) as usize).max(first + 1).min(n - 1);
            let first = first.min(last - 1);
            Some(first..last + 1)
        };
        Some(Window {
            cols: range(bbox[0], bbox[1], p.x0, p.dx, self.cols)?,
            rows: range(bbox[2], bbox[3], p.y0, p.dy, self.rows)?,
        })
    }
}

/// The placement of a `ModelTransformationTag` (a 4 x 4 matrix, row-major: `X = m0 I + m1 J
/// + m3`, `Y = m4 I + m5 J + m7`): only an axis-aligned one, a rotation or shear refused.
fn placement_of_transformation(m: &[f64], off: f64) -> Result<Placement, String> {
    if m.len() < 16 {
        return Err(format!(
            "ModelTransformationTag has {} values, expected 16",
            m.len()
        ));
    }
    if m[1] != 0.0 || m[4] != 0.0 {
        return Err(format!(
            "ModelTransformationTag rotates or shears the raster (X = {} I + {} J + {}, Y = {} \
             I + {} J + {}), expected an axis-aligned raster (warp it north-up first: \
             `gdalwarp in.tif out.tif`)",
            m[0], m[1], m[3], m[4], m[5], m[7]
        ));
    }
    pixel_sizes(m[0], m[5], "ModelTransformationTag")?;
    Ok(Placement {
        x0: m[3] + off * m[0],
        dx: m[0],
        y0: m[7] + off * m[5],
        dy: m[5],
    })
}

/// The placement of `ModelPixelScaleTag` + `ModelTiepointTag`: raster point `(I, J)` = `(t0,
/// t1)` is map point `(t3, t4)`, X grows with I by `s0` and Y falls with J by `s1` (a negative
/// scale flips the axis, as GDAL writes a raster stored east to west or south to north).
fn placement_of_tiepoint(scale: &[f64], tie: &[f64], off: f64) -> Result<Placement, String> {
    if scale.len() < 2 || tie.len() < 6 {
        return Err(format!(
            "ModelPixelScaleTag has {} and ModelTiepointTag {} values, expected 3 and 6",
            scale.len(),
            tie.len()
        ));
    }
    let (dx, dy) = (scale[0], -scale[1]);
    pixel_sizes(dx, dy, "ModelPixelScaleTag")?;
    Ok(Placement {
        x0: tie[3] + (off - tie[0]) * dx,
        dx,
        y0: tie[4] + (off - tie[1]) * dy,
        dy,
    })
}

fn pixel_sizes(dx: f64, dy: f64, tag: &str) -> Result<(), String> {
    if dx.is_finite() && dx != 0.0 && dy.is_finite() && dy != 0.0 {
        Ok(())
    } else {
        Err(format!(
            "{tag}: pixel scale {} x {}, expected sizes other than 0",
            dx.abs(),
            dy.abs()
        ))
    }
}

/// The gdal_translate crop to a window: `-srcwin XOFF YOFF XSIZE YSIZE`.
fn srcwin(w: &Window) -> String {
    format!(
        "gdal_translate -srcwin {} {} {} {} in.tif out.tif",
        w.cols.start,
        w.rows.start,
        w.cols.len(),
        w.rows.len()
    )
}

/// Decodes the strips or tiles under `window` (and no others) into heights in metres.
pub fn read_window<R: std::io::Read + std::io::Seek>(
    dec: &mut Decoder<R>,
    header: &Header,
    window: &Window,
    path: &Path,
) -> Result<Decoded, RasterError> {
    let bad = format_err(path);
    let (nc, nr) = (window.cols.len(), window.rows.len());
    if nc < 2 || nr < 2 || window.cols.end > header.cols || window.rows.end > header.rows {
        return Err(bad(format!(
            "a window of {nc} x {nr} pixels at column {}, row {} of a {} x {} raster, expected \
             at least 2 x 2 inside it",
            window.cols.start, window.rows.start, header.cols, header.rows
        )));
    }
    if window.pixels() > MAX_WINDOW_PIXELS {
        let k = (window.pixels() as f64 / MAX_WINDOW_PIXELS as f64)
            .sqrt()
            .ceil();
        let [px, py] = header.pixel();
        return Err(bad(format!(
            "the mission needs {nc} x {nr} pixels of it (columns {}-{}, rows {}-{}), more \
             than the {MAX_WINDOW_PIXELS} read from one file; crop it to the area or coarsen \
             it (`{}`, adding `-tr {} {}` to coarsen it {k} times)",
            window.cols.start + 1,
            window.cols.end,
            window.rows.start + 1,
            window.rows.end,
            srcwin(window),
            px * k,
            py * k
        )));
    }
    let (cw, ch) = dec.chunk_dimensions();
    let (cw, ch) = (cw as usize, ch as usize);
    if cw == 0 || ch == 0 {
        return Err(bad(format!("strips or tiles of {cw} x {ch} pixels")));
    }
    let tiled = dec.get_chunk_type() == ChunkType::Tile;
    let across = if tiled { header.cols.div_ceil(cw) } else { 1 };
    let (cols_per_chunk, rows_per_chunk) = if tiled { (cw, ch) } else { (header.cols, ch) };
    let p = &header.place;
    // Grid (south first, west first) indices of file pixel (c, r).
    let flip_cols = p.dx < 0.0;
    let flip_rows = p.dy < 0.0;
    let gj = |c: usize| {
        if flip_cols {
            window.cols.end - 1 - c
        } else {
            c - window.cols.start
        }
    };
    let gi = |r: usize| {
        if flip_rows {
            window.rows.end - 1 - r
        } else {
            r - window.rows.start
        }
    };
    let mut z = vec![f64::NAN; nc * nr];
    let mut first_nodata: Option<(usize, usize, String)> = None;
    let chunk_rows = window.rows.start / rows_per_chunk..(window.rows.end - 1) / rows_per_chunk + 1;
    let chunk_cols = window.cols.start / cols_per_chunk..(window.cols.end - 1) / cols_per_chunk + 1;
    for tr in chunk_rows {
        for tc in chunk_cols.clone() {
            let index = tr * across + tc;
            let what = if tiled { "tile" } else { "strip" };
            let data = dec.read_chunk(index as u32).map_err(|e| match e {
                tiff::TiffError::LimitsExceeded => bad(format!(
                    "{what} {} is larger than the decoder's limit of {} MiB; rewrite the \
                     file in tiles (`gdal_translate -co TILED=YES in.tif out.tif`) or crop it \
                     (`{}`)",
                    index + 1,
                    Limits::default().decoding_buffer_size >> 20,
                    srcwin(window)
                )),
                e => tiff_err(path)(e),
            })?;
            let values = samples(data);
            let (w, _) = dec.chunk_data_dimensions(index as u32);
            let w = w as usize;
            let (c0, r0) = (tc * cols_per_chunk, tr * rows_per_chunk);
            let h = values.len().checked_div(w).unwrap_or(0);
            for dr in 0..h {
                let r = r0 + dr;
                if !window.rows.contains(&r) {
                    continue;
                }
                for dc in 0..w {
                    let c = c0 + dc;
                    if !window.cols.contains(&c) {
                        continue;
                    }
                    let v = values[dr * w + dc];
                    let is_nodata = header
                        .nodata
                        .is_some_and(|nd| v == nd || (nd.is_nan() && v.is_nan()));
                    let height =
                        (v * header.scaling.scale + header.scaling.offset) * header.metres_per_unit;
                    let missing = is_nodata || !height.is_finite();
                    let (i, j) = (gi(r), gj(c));
                    if missing {
                        let text = if is_nodata {
                            format!("GDAL_NODATA {}", header.nodata.unwrap_or(f64::NAN))
                        } else {
                            format!("{v}")
                        };
                        let earlier = first_nodata
                            .as_ref()
                            .is_none_or(|(fr, fc, _)| (r + 1, c + 1) < (*fr, *fc));
                        if earlier {
                            first_nodata = Some((r + 1, c + 1, text));
                        }
                    } else {
                        z[i * nc + j] = height;
                    }
                }
            }
        }
    }
    // The grid's south-west centre and how its indices map back to the file.
    let c_west = if flip_cols {
        window.cols.end - 1
    } else {
        window.cols.start
    };
    let r_south = if flip_rows {
        window.rows.end - 1
    } else {
        window.rows.start
    };
    let step = |flip: bool| if flip { -1 } else { 1 };
    Ok(Decoded {
        grid: MapGrid {
            rows: nr,
            cols: nc,
            dx: p.dx.abs(),
            dy: p.dy.abs(),
            x0: p.x0 + c_west as f64 * p.dx,
            y0: p.y0 + r_south as f64 * p.dy,
            z,
            file: FileIndex {
                row0: r_south as i64 + 1,
                row_step: step(flip_rows),
                col0: c_west as i64 + 1,
                col_step: step(flip_cols),
            },
        },
        keys: header.keys.clone(),
        first_nodata,
    })
}

/// Every sample as f64.
fn samples(d: DecodingResult) -> Vec<f64> {
    fn all<T: Copy + Into<f64>>(v: Vec<T>) -> Vec<f64> {
        v.into_iter().map(Into::into).collect()
    }
    match d {
        DecodingResult::U8(v) => all(v),
        DecodingResult::U16(v) => all(v),
        DecodingResult::U32(v) => all(v),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::F16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F32(v) => all(v),
        DecodingResult::F64(v) => v,
        DecodingResult::I8(v) => all(v),
        DecodingResult::I16(v) => all(v),
        DecodingResult::I32(v) => all(v),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f64).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::HeightMap;
    use std::path::PathBuf;

    fn data(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("mission")
            .join(name)
    }

    /// `ridge.tif` and `fixtures/ridge-int16-point.tif` were written by GDAL 3.6
    /// (`gdal_translate`) from `ridge.asc`: the first Float32 with Deflate, PixelIsArea; the
    /// second Int16 with LZW and PixelIsPoint (GDAL moves the tiepoint half a pixel).
    #[test]
    fn gdal_geotiffs_match_the_ascii_grid_they_came_from() {
        let origin = [5000.0, 3000.0];
        let asc = Raster::read_asc(&data("ridge.asc"), origin).unwrap();
        let tif = read_geotiff(&data("ridge.tif"), origin).unwrap();
        assert_eq!(tif.shape(), asc.shape());
        assert_eq!(tif.cell_size(), asc.cell_size());
        assert_eq!(tif.first_centre(), asc.first_centre());
        assert_eq!(tif.extent(), asc.extent());
        for (a, b) in asc.values().iter().zip(tif.values()) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        let point = read_geotiff(&data("fixtures/ridge-int16-point.tif"), origin).unwrap();
        assert_eq!(point.first_centre(), asc.first_centre());
        assert_eq!(point.extent(), asc.extent());
        for (a, b) in asc.values().iter().zip(point.values()) {
            assert!((a.round() - b).abs() <= 1.0, "{a} vs {b}");
        }
        assert_eq!(tif.resolution(), Some(5.0));
    }

    /// `fixtures/nodata.tif`: GDAL's translation of a 4 x 3 grid whose row 2, column 2 is
    /// NODATA (-9999).
    #[test]
    fn nodata_pixel_names_row_and_column() {
        let e = read_geotiff(&data("fixtures/nodata.tif"), [0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("row 2, column 2 has no data (GDAL_NODATA -9999)"),
            "{e}"
        );
    }

    #[test]
    fn not_a_tiff_and_missing_files_are_clear() {
        let e = read_geotiff(&data("ridge.asc"), [0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a readable TIFF"), "{e}");
        let e = read_geotiff(&data("missing.tif"), [0.0; 2]).unwrap_err();
        assert!(matches!(e, RasterError::Io { .. }));
    }

    /// GDAL's `EPSG:26917+6360` (VerticalCSTypeGeoKey 6360, no VerticalUnitsGeoKey): heights
    /// in US survey feet, read as metres; EPSG:4979's ellipsoidal heights refused.
    #[test]
    fn heights_in_feet_are_metres_and_ellipsoidal_heights_are_refused() {
        use crate::terrain::test_tiff::{geotiff, Tags};
        let z = [536.38f32, 100.0, 0.0, -10.0];
        let read = |keys: &[(u16, u16)]| {
            let b = geotiff(
                2,
                2,
                &z,
                &Tags::north_up(500_000.0, 4_000_000.0, 10.0, keys),
            );
            decode(std::io::Cursor::new(b), Path::new("v.tif"))
        };
        let d = read(&[(1024, 1), (3072, 26917), (4096, 6360)]).unwrap();
        // The file's first row (north) is the grid's last.
        assert!((d.grid.z[2] - 163.49).abs() < 0.005, "{}", d.grid.z[2]);
        assert!((d.grid.z[1] + 10.0 * 1200.0 / 3937.0).abs() < 1e-9);
        let d = read(&[(1024, 1), (3072, 26917), (4096, 8228)]).unwrap();
        assert!((d.grid.z[3] - 30.48).abs() < 1e-9);
        let d = read(&[(1024, 1), (3072, 26917), (4096, 5703)]).unwrap();
        assert_eq!(d.grid.z[3], 100.0);
        let e = read(&[(1024, 2), (2048, 4326), (4096, 4979)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("v.tif: coordinate system: VerticalCSTypeGeoKey is EPSG:4979"),
            "{e}"
        );
        let e = read(&[(1024, 1), (3072, 26917), (4096, 5715)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("VerticalCSTypeGeoKey is EPSG:5715"), "{e}");
    }

    /// GDAL's scale and offset (tag 42112, as rasterio writes `scales`/`offsets`): height =
    /// raw * scale + offset, the no-data value compared with the raw value; then the unit.
    #[test]
    fn gdal_scale_and_offset_are_applied_and_bad_ones_named() {
        use crate::terrain::test_tiff::{geotiff, Tags};
        let xml = |scale: &str, offset: &str| {
            format!(
                "<GDALMetadata>\n  <Item name=\"OFFSET\" sample=\"0\" role=\"offset\">{offset}\
                 </Item>\n  <Item name=\"SCALE\" sample=\"0\" role=\"scale\">{scale}</Item>\n\
                 </GDALMetadata>\n"
            )
        };
        let read = |meta: String, keys: &[(u16, u16)]| {
            let mut tags = Tags::north_up(500_000.0, 4_000_000.0, 10.0, keys);
            tags.gdal_metadata = Some(meta);
            tags.nodata = Some("-9999".into());
            let b = geotiff(2, 2, &[5364.0, -9999.0, 0.0, 10.0], &tags);
            decode(std::io::Cursor::new(b), Path::new("s.tif"))
        };
        let utm = [(1024, 1), (3072, 32617)];
        let d = read(xml("0.10000000000000001", "0"), &utm).unwrap();
        assert!((d.grid.z[2] - 536.4).abs() < 1e-9, "{:?}", d.grid.z);
        assert!(d.grid.z[3].is_nan(), "raw -9999 is no data: {:?}", d.grid.z);
        let d = read(xml("0.5", "100"), &[(1024, 1), (3072, 26917), (4096, 6360)]).unwrap();
        assert!((d.grid.z[1] - 105.0 * 1200.0 / 3937.0).abs() < 1e-9);
        let e = read(xml("0.1", "x"), &utm).unwrap_err().to_string();
        assert!(
            e.contains("s.tif: GDAL_METADATA item role=\"offset\" sample=\"0\" is `x`"),
            "{e}"
        );
        let unit = "<GDALMetadata><Item name=\"UNITTYPE\" sample=\"0\" role=\"unittype\">ft\
                    </Item></GDALMetadata>";
        let d = read(unit.to_string(), &utm).unwrap();
        assert!((d.grid.z[1] - 3.048).abs() < 1e-9);
        let e = read(unit.to_string(), &[utm[0], utm[1], (4096, 5703)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected the two to agree"), "{e}");
    }

    /// The same heights written north-up (scale + tiepoint), bottom-up (a transformation
    /// with a positive Y term, as GDAL writes it) and right to left (a negative X scale):
    /// one grid, and a pixel without data named by its row and column in its own file.
    #[test]
    fn bottom_up_and_right_to_left_rasters_read_as_north_up() {
        use crate::terrain::test_tiff::{geotiff, Tags};
        let utm = [(1024, 1), (3072, 32617)];
        // 3 columns x 2 rows, north row first: 1 2 3 / 4 5 6; NW corner (500000, 4000020).
        let north_up = Tags::north_up(500_000.0, 4_000_020.0, 10.0, &utm);
        let mut bottom_up = Tags::north_up(0.0, 0.0, 0.0, &utm);
        bottom_up.pixel_scale = None;
        bottom_up.tiepoint = None;
        let mut m = [0.0; 16];
        (m[0], m[3], m[5], m[7], m[15]) = (10.0, 500_000.0, 10.0, 4_000_000.0, 1.0);
        bottom_up.transformation = Some(m);
        let mut right_to_left = north_up.clone();
        right_to_left.pixel_scale = Some([-10.0, 10.0, 0.0]);
        right_to_left.tiepoint = Some([0.0, 0.0, 0.0, 500_030.0, 4_000_020.0, 0.0]);
        let read = |z: &[f32], tags: &Tags| {
            decode(
                std::io::Cursor::new(geotiff(3, 2, z, tags)),
                Path::new("o.tif"),
            )
        };
        let a = read(&[1., 2., 3., 4., 5., 6.], &north_up).unwrap().grid;
        let b = read(&[4., 5., 6., 1., 2., 3.], &bottom_up).unwrap().grid;
        let c = read(&[3., 2., 1., 6., 5., 4.], &right_to_left)
            .unwrap()
            .grid;
        assert_eq!(
            (a.x0, a.y0, a.dx, a.dy),
            (500_005.0, 4_000_005.0, 10.0, 10.0)
        );
        assert_eq!(a.z, [4., 5., 6., 1., 2., 3.]);
        for g in [&b, &c] {
            assert_eq!(
                (g.x0, g.y0, g.dx, g.dy, &g.z),
                (a.x0, a.y0, a.dx, a.dy, &a.z)
            );
        }
        // The pixel holding 5 (south row, middle column) without data, in each file's order.
        let nodata = |z: [f32; 6], tags: &Tags| {
            let mut t = tags.clone();
            t.nodata = Some("5".into());
            let e = read(&z, &t)
                .unwrap()
                .into_local(Path::new("o.tif"), [0.0; 2]);
            e.unwrap_err().to_string()
        };
        let e = nodata([1., 2., 3., 4., 5., 6.], &north_up);
        assert!(e.contains("row 2, column 2 has no data"), "{e}");
        let e = nodata([4., 5., 6., 1., 2., 3.], &bottom_up);
        assert!(e.contains("row 1, column 2 has no data"), "{e}");
        let mut shear = bottom_up.clone();
        m[1] = 1.0;
        shear.transformation = Some(m);
        let e = read(&[0.0; 6], &shear).unwrap_err().to_string();
        assert!(
            e.contains("ModelTransformationTag rotates or shears"),
            "{e}"
        );
        let mut flat = north_up.clone();
        flat.pixel_scale = Some([10.0, 0.0, 0.0]);
        let e = read(&[0.0; 6], &flat).unwrap_err().to_string();
        assert!(e.contains("expected sizes other than 0"), "{e}");
    }

    /// A window decodes only the strips under it: with the last strip's compressed bytes
    /// broken, the whole file is refused but a window of the first rows reads, the same
    /// heights as the whole file gave before.
    #[test]
    fn only_the_strips_under_a_window_are_decoded() {
        let (cols, rows) = (8u32, 6u32);
        let z: Vec<f32> = (0..cols * rows).map(|k| k as f32).collect();
        let mut out = std::io::Cursor::new(Vec::new());
        let mut enc = tiff::encoder::TiffEncoder::new(&mut out)
            .unwrap()
            .with_compression(tiff::encoder::Compression::Deflate(
                tiff::encoder::DeflateLevel::Balanced,
            ));
        let mut img = enc
            .new_image::<tiff::encoder::colortype::Gray32Float>(cols, rows)
            .unwrap();
        img.rows_per_strip(1).unwrap();
        let e = img.encoder();
        e.write_tag(Tag::ModelPixelScaleTag, &[1.0f64, 1.0, 0.0][..])
            .unwrap();
        e.write_tag(
            Tag::ModelTiepointTag,
            &[0.0f64, 0.0, 0.0, 0.0, 6.0, 0.0][..],
        )
        .unwrap();
        img.write_data(&z).unwrap();
        let good = out.into_inner();
        let whole = decode(std::io::Cursor::new(good.clone()), Path::new("w.tif")).unwrap();
        let mut dec = Decoder::new(std::io::Cursor::new(good.clone())).unwrap();
        let offsets = dec.get_tag_u64_vec(Tag::StripOffsets).unwrap();
        let mut broken = good;
        let last = offsets[offsets.len() - 1] as usize;
        broken[last..last + 4].copy_from_slice(&[0xff; 4]);
        let e = decode(std::io::Cursor::new(broken.clone()), Path::new("w.tif")).unwrap_err();
        assert!(e.to_string().contains("not a readable TIFF"), "{e}");
        let mut dec = decoder(std::io::Cursor::new(broken), Path::new("w.tif")).unwrap();
        let header = Header::read(&mut dec, Path::new("w.tif")).unwrap();
        // Map rows 2-5 (Y 4 down to 1): the window of file rows 0-3, not row 5.
        let w = header.window([2.5, 4.5, 2.5, 4.5]).unwrap();
        assert_eq!(
            w,
            Window {
                cols: 1..6,
                rows: 0..5
            }
        );
        let part = read_window(&mut dec, &header, &w, Path::new("w.tif")).unwrap();
        let (g, a) = (&part.grid, &whole.grid);
        assert_eq!((g.rows, g.cols, g.x0, g.y0), (5, 5, 1.5, 1.5));
        for i in 0..5 {
            for j in 0..5 {
                assert_eq!(g.z[i * 5 + j], a.z[(i + 1) * 8 + j + 1]);
            }
        }
        assert_eq!(g.file.of(0, 0), (5, 2));
        assert_eq!(header.window([100.0, 101.0, 2.0, 3.0]), None);
    }

    /// A window of more than MAX_WINDOW_PIXELS is refused before a strip is read, with the
    /// limit and the GDAL command to crop or coarsen the file.
    #[test]
    fn a_window_beyond_the_limit_names_it_and_the_crop() {
        use crate::terrain::test_tiff::{geotiff, Tags};
        let b = geotiff(2, 2, &[0.0; 4], &Tags::north_up(0.0, 0.0, 1.0, &[]));
        let mut dec = decoder(std::io::Cursor::new(b), Path::new("big.tif")).unwrap();
        let mut header = Header::read(&mut dec, Path::new("big.tif")).unwrap();
        (header.rows, header.cols) = (10_812, 10_812);
        let e = read_window(&mut dec, &header, &header.all(), Path::new("big.tif"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("10812 x 10812 pixels of it"), "{e}");
        assert!(
            e.contains("more than the 33554432 read from one file"),
            "{e}"
        );
        assert!(e.contains("gdal_translate -srcwin 0 0 10812 10812"), "{e}");
        assert!(e.contains("-tr 2 2"), "{e}");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        /// Corrupted GeoTIFF bytes give a raster or an error, never a panic.
        #[test]
        fn corrupted_bytes_never_panic(at in 0usize..2100, bytes in proptest::collection::vec(0u8..=255, 1..6)) {
            let mut b = std::fs::read(data("ridge.tif")).unwrap();
            let at = at.min(b.len() - 1);
            for (k, v) in bytes.iter().enumerate() {
                if at + k < b.len() {
                    b[at + k] = *v;
                }
            }
            let _ = read_geotiff_from(std::io::Cursor::new(b), Path::new("x.tif"), [0.0; 2]);
        }
    }
}
