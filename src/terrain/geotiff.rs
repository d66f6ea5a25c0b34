//! Raster terrain from a single-band GeoTIFF (as GDAL writes it), read with the pure-Rust
//! `tiff` crate and placed in the local frame exactly like an ESRI ASCII grid (see
//! [`super::raster`]: easting is our `y`, northing our `x`, minus the mission's origin).
//!
//! Supported: one band of any integer or float sample type, uncompressed, Deflate or LZW;
//! georeferencing by `ModelPixelScaleTag` + `ModelTiepointTag` (north-up, square pixels);
//! `GTRasterTypeGeoKey` PixelIsArea (the default) or PixelIsPoint; the `GDAL_NODATA` tag.
//! Refused with a clear message: several bands, `ModelTransformationTag` (rotated or
//! sheared rasters), missing georeferencing; for a local raster also non-square pixels and
//! pixels without data. The GeoKeys ([`super::geokeys`]) say whether the raster is in a
//! coordinate reference system we read (then [`super::resample`] places it by the mission's
//! `[site]`) or in plain local metres (placed by the mission's `origin_north`/`origin_east`).

use super::gdal_metadata::{self, BandScaling};
use super::geokeys::{self, GeoKeys};
use super::map_grid::MapGrid;
use super::raster::{Raster, RasterError};
use std::path::Path;
use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;
use tiff::ColorType;

/// `ModelTransformationTag`.
const MODEL_TRANSFORMATION: u16 = 34264;
/// `GDAL_METADATA`: GDAL's XML of band scale, offset and unit ([`gdal_metadata`]).
const GDAL_METADATA: u16 = 42112;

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

/// Opens and decodes a GeoTIFF file ([`decode`]).
pub fn decode_file(path: &Path) -> Result<Decoded, RasterError> {
    let (file, _) = super::bounded::open_file(path, super::bounded::MAX_RASTER_BYTES)?;
    decode(std::io::BufReader::new(file), path)
}

/// A decoded GeoTIFF: its pixels in its own map coordinates, its GeoKeys, and the first
/// pixel without data.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// Heights, NaN where `GDAL_NODATA` or a non-finite value is.
    pub grid: MapGrid,
    pub keys: GeoKeys,
    /// The first pixel without data (north first): row, column (from 1) and what it holds.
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

/// Decodes a single-band GeoTIFF from any seekable reader; `path` only names the source in
/// errors. Pixels may be non-square here (a geographic raster's often are).
pub fn decode<R: std::io::Read + std::io::Seek>(
    reader: R,
    path: &Path,
) -> Result<Decoded, RasterError> {
    let bad = |message: String| RasterError::Format {
        path: path.to_path_buf(),
        message,
    };
    let tiff_err = |e: tiff::TiffError| bad(format!("not a readable TIFF: {e}"));
    let mut dec = Decoder::new(reader).map_err(tiff_err)?;
    let (cols, rows) = dec.dimensions().map_err(tiff_err)?;
    let (cols, rows) = (cols as usize, rows as usize);
    if rows < 2 || cols < 2 {
        return Err(bad(format!(
            "{cols} x {rows} pixels, expected at least 2 x 2"
        )));
    }
    match dec.colortype().map_err(tiff_err)? {
        ColorType::Gray(_) => {}
        other => {
            return Err(bad(format!(
                "colour type {other:?}, expected a single band of heights"
            )))
        }
    }
    if dec
        .find_tag(Tag::Unknown(MODEL_TRANSFORMATION))
        .map_err(tiff_err)?
        .is_some()
    {
        return Err(bad(
            "ModelTransformationTag (a rotated or sheared raster) is not supported, expected \
             a north-up raster with ModelPixelScaleTag and ModelTiepointTag"
                .to_string(),
        ));
    }
    let scale = dec
        .find_tag(Tag::ModelPixelScaleTag)
        .map_err(tiff_err)?
        .ok_or_else(|| bad("no ModelPixelScaleTag, expected a georeferenced GeoTIFF".into()))?
        .into_f64_vec()
        .map_err(tiff_err)?;
    let tie = dec
        .find_tag(Tag::ModelTiepointTag)
        .map_err(tiff_err)?
        .ok_or_else(|| bad("no ModelTiepointTag, expected a georeferenced GeoTIFF".into()))?
        .into_f64_vec()
        .map_err(tiff_err)?;
    if scale.len() < 2 || tie.len() < 6 {
        return Err(bad(format!(
            "ModelPixelScaleTag has {} and ModelTiepointTag {} values, expected 3 and 6",
            scale.len(),
            tie.len()
        )));
    }
    let (sx, sy) = (scale[0], scale[1]);
    if !(sx.is_finite() && sx > 0.0 && sy.is_finite() && sy > 0.0) {
        return Err(bad(format!("pixel scale {sx} x {sy}, expected sizes > 0")));
    }
    let keys = match dec.find_tag(Tag::GeoKeyDirectoryTag).map_err(tiff_err)? {
        Some(v) => GeoKeys::parse(&v.into_u16_vec().map_err(tiff_err)?).map_err(bad)?,
        None => GeoKeys::default(),
    };
    let scaling = match dec.find_tag(Tag::Unknown(GDAL_METADATA)).map_err(tiff_err)? {
        Some(v) => gdal_metadata::parse(&v.into_string().map_err(tiff_err)?).map_err(bad)?,
        None => BandScaling::default(),
    };
    let metres_per_unit = height_unit(&keys, &scaling).map_err(|message| RasterError::Crs {
        path: path.to_path_buf(),
        message,
    })?;
    let nodata = match dec.find_tag(Tag::GdalNodata).map_err(tiff_err)? {
        Some(v) => {
            let s = v.into_string().map_err(tiff_err)?;
            let t = s.trim_matches(|c: char| c == '\0' || c.is_whitespace());
            Some(
                t.parse::<f64>()
                    .map_err(|_| bad(format!("GDAL_NODATA `{t}` is not a number")))?,
            )
        }
        None => None,
    };
    let values = samples(dec.read_image().map_err(tiff_err)?);
    if values.len() != rows * cols {
        return Err(bad(format!(
            "{} samples for {cols} x {rows} pixels, expected one band",
            values.len()
        )));
    }
    // Centre of pixel (c, r) (r = 0 the top, north) in map coordinates.
    let off = if keys.pixel_is_point() { 0.0 } else { 0.5 };
    let (ti, tj, tx, ty) = (tie[0], tie[1], tie[3], tie[4]);
    let east = |c: usize| tx + (c as f64 + off - ti) * sx;
    let north = |r: usize| ty - (r as f64 + off - tj) * sy;
    let mut z = vec![0.0; rows * cols];
    let mut first_nodata = None;
    for r in 0..rows {
        for c in 0..cols {
            let v = values[r * cols + c];
            let is_nodata = nodata.is_some_and(|nd| v == nd || (nd.is_nan() && v.is_nan()));
            let missing = is_nodata || !v.is_finite();
            if missing && first_nodata.is_none() {
                let text = if is_nodata {
                    format!("GDAL_NODATA {}", nodata.unwrap_or(f64::NAN))
                } else {
                    format!("{v}")
                };
                first_nodata = Some((r + 1, c + 1, text));
            }
            z[(rows - 1 - r) * cols + c] = if missing {
                f64::NAN
            } else {
                (v * scaling.scale + scaling.offset) * metres_per_unit
            };
        }
    }
    let (x0, y0) = (east(0), north(rows - 1));
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(bad("georeferencing is not finite".to_string()));
    }
    Ok(Decoded {
        grid: MapGrid {
            rows,
            cols,
            dx: sx,
            dy: sy,
            x0,
            y0,
            z,
        },
        keys,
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
            let b = geotiff(2, 2, &z, &Tags::north_up(500_000.0, 4_000_000.0, 10.0, keys));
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
