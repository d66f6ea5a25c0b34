//! PURE: a GeoTIFF's `GeoKeyDirectoryTag` (OGC GeoTIFF 1.1, section 7.1) read into its
//! inline SHORT keys, and the coordinate reference system they name.
//!
//! The directory is a header of four SHORTs (version 1, revision, minor revision, key count),
//! then one entry of four SHORTs per key: the key's id, where its value is (0: inline, the
//! fourth SHORT; otherwise a TIFF tag holding doubles or ASCII), the value count, and the
//! value or offset. The keys that name a CRS are all inline SHORTs, so only those are kept.

use super::crs::Crs;
use super::vertical;
use std::collections::BTreeMap;

/// `GTModelTypeGeoKey`: 1 projected, 2 geographic, 3 geocentric, 32767 user-defined.
pub const MODEL_TYPE: u16 = 1024;
/// `GTRasterTypeGeoKey`: 1 PixelIsArea, 2 PixelIsPoint.
pub const RASTER_TYPE: u16 = 1025;
/// `GeographicTypeGeoKey` (GeodeticCRSGeoKey in 1.1): an EPSG geographic CRS code.
pub const GEOGRAPHIC_TYPE: u16 = 2048;
/// `GeogAngularUnitsGeoKey`: 9102 is the degree.
pub const ANGULAR_UNITS: u16 = 2054;
/// `ProjectedCSTypeGeoKey` (ProjectedCRSGeoKey in 1.1): an EPSG projected CRS code.
pub const PROJECTED_TYPE: u16 = 3072;
/// `ProjLinearUnitsGeoKey`: 9001 is the metre.
pub const LINEAR_UNITS: u16 = 3076;
/// `VerticalCSTypeGeoKey` (VerticalGeoKey in 1.1): the EPSG vertical CRS of the heights.
pub const VERTICAL_CS_TYPE: u16 = 4096;
/// `VerticalUnitsGeoKey`: the unit of the heights; 9001 is the metre.
pub const VERTICAL_UNITS: u16 = 4099;

/// `RasterPixelIsPoint`.
pub const PIXEL_IS_POINT: u16 = 2;
/// The "user-defined" value of every key.
pub const USER_DEFINED: u16 = 32767;
const METRE: u16 = 9001;
const DEGREE: u16 = 9102;

/// The inline SHORT keys of a GeoKey directory.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct GeoKeys(BTreeMap<u16, u16>);

impl GeoKeys {
    /// Reads a directory. Keys stored outside it (doubles, ASCII) are skipped; a directory
    /// shorter than its header says is an error naming what was found.
    pub fn parse(dir: &[u16]) -> Result<GeoKeys, String> {
        if dir.len() < 4 {
            return Err(format!(
                "GeoKeyDirectoryTag has {} values, expected a header of 4",
                dir.len()
            ));
        }
        if dir[0] != 1 {
            return Err(format!("GeoKeyDirectoryTag version {}, expected 1", dir[0]));
        }
        let n = dir[3] as usize;
        if dir.len() < 4 + 4 * n {
            return Err(format!(
                "GeoKeyDirectoryTag says {n} keys in {} values, expected {}",
                dir.len(),
                4 + 4 * n
            ));
        }
        let keys = dir[4..4 + 4 * n]
            .chunks_exact(4)
            .filter(|e| e[1] == 0)
            .map(|e| (e[0], e[3]))
            .collect();
        Ok(GeoKeys(keys))
    }

    /// The inline value of a key.
    pub fn get(&self, key: u16) -> Option<u16> {
        self.0.get(&key).copied()
    }

    /// Whether pixel values belong to points (`RasterPixelIsPoint`) rather than areas.
    pub fn pixel_is_point(&self) -> bool {
        self.get(RASTER_TYPE) == Some(PIXEL_IS_POINT)
    }

    /// Metres per unit of the heights, from `VerticalCSTypeGeoKey` and `VerticalUnitsGeoKey`
    /// ([`vertical::metres_per_unit`]): 1 when neither is given.
    pub fn metres_per_height_unit(&self) -> Result<f64, String> {
        vertical::metres_per_unit(self.get(VERTICAL_CS_TYPE), self.get(VERTICAL_UNITS))
    }

    /// The CRS the keys name: `Ok(None)` when they name none (no model type, or GDAL's
    /// user-defined model with no CRS code: a raster in plain local metres, placed by the
    /// mission's `origin_north`/`origin_east`); an error saying what was read when it is a
    /// CRS we do not read.
    pub fn crs(&self) -> Result<Option<Crs>, String> {
        let expected_projected =
            "a WGS 84 / UTM zone (EPSG:32601-32660, 32701-32760) or NAD83 / UTM zone (EPSG:26901-26923)";
        let expected_geographic = "WGS 84 (EPSG:4326) or NAD83 (EPSG:4269)";
        let model = self.get(MODEL_TYPE);
        let projected = self.get(PROJECTED_TYPE);
        let geographic = self.get(GEOGRAPHIC_TYPE);
        match model {
            None | Some(USER_DEFINED) if projected.is_none() && geographic.is_none() => Ok(None),
            Some(1) | None if projected.is_some() => {
                if let Some(u) = self.get(LINEAR_UNITS) {
                    if u != METRE {
                        return Err(format!(
                            "ProjLinearUnitsGeoKey is {u}, expected metres (9001)"
                        ));
                    }
                }
                let code = projected.unwrap_or(USER_DEFINED);
                match Crs::from_epsg(code as u32) {
                    Some(crs @ Crs::Utm { .. }) => Ok(Some(crs)),
                    _ if code == USER_DEFINED => Err(format!(
                        "a user-defined projected CRS (ProjectedCSTypeGeoKey 32767), expected \
                         {expected_projected}"
                    )),
                    _ => Err(format!(
                        "ProjectedCSTypeGeoKey is EPSG:{code}, expected {expected_projected}"
                    )),
                }
            }
            Some(1) => Err(format!(
                "a projected model with no ProjectedCSTypeGeoKey, expected {expected_projected}"
            )),
            Some(2) | None => {
                if let Some(u) = self.get(ANGULAR_UNITS) {
                    if u != DEGREE {
                        return Err(format!(
                            "GeogAngularUnitsGeoKey is {u}, expected degrees (9102)"
                        ));
                    }
                }
                match geographic {
                    Some(code) if vertical::ELLIPSOIDAL.iter().any(|e| e.0 == code) => {
                        let name = vertical::ELLIPSOIDAL
                            .iter()
                            .find(|e| e.0 == code)
                            .map_or("", |e| e.1);
                        Err(vertical::ellipsoidal_refusal(
                            "GeographicTypeGeoKey",
                            code,
                            name,
                        ))
                    }
                    Some(code) => match Crs::from_epsg(code as u32) {
                        Some(crs @ Crs::Geographic { .. }) => Ok(Some(crs)),
                        _ => Err(format!(
                            "GeographicTypeGeoKey is EPSG:{code}, expected {expected_geographic}"
                        )),
                    },
                    None => Err(format!(
                        "a geographic model with no GeographicTypeGeoKey, expected \
                         {expected_geographic}"
                    )),
                }
            }
            Some(3) => Err(format!(
                "a geocentric model (GTModelTypeGeoKey 3), expected a geographic \
                 ({expected_geographic}) or UTM CRS"
            )),
            Some(m) => Err(format!(
                "GTModelTypeGeoKey is {m}, expected 1 (projected) or 2 (geographic)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(keys: &[(u16, u16)]) -> Vec<u16> {
        let mut d = vec![1, 1, 0, keys.len() as u16];
        for &(k, v) in keys {
            d.extend([k, 0, 1, v]);
        }
        d
    }

    #[test]
    fn names_the_crs_of_utm_and_geographic_rasters() {
        let k = GeoKeys::parse(&dir(&[(1024, 1), (1025, 1), (3072, 32617), (3076, 9001)])).unwrap();
        assert_eq!(k.crs().unwrap(), Crs::from_epsg(32617));
        assert!(!k.pixel_is_point());
        let k = GeoKeys::parse(&dir(&[(1024, 2), (1025, 2), (2048, 4269), (2054, 9102)])).unwrap();
        assert_eq!(k.crs().unwrap(), Crs::from_epsg(4269));
        assert!(k.pixel_is_point());
        // No CRS at all, or GDAL's LOCAL_CS: a local raster.
        assert_eq!(
            GeoKeys::parse(&dir(&[(1025, 1)])).unwrap().crs().unwrap(),
            None
        );
        assert_eq!(
            GeoKeys::parse(&dir(&[(1024, 32767), (1025, 1)]))
                .unwrap()
                .crs()
                .unwrap(),
            None
        );
    }

    #[test]
    fn crs_we_do_not_read_are_named() {
        let e = |keys: &[(u16, u16)]| GeoKeys::parse(&dir(keys)).unwrap().crs().unwrap_err();
        assert!(e(&[(1024, 1), (3072, 27700)]).contains("ProjectedCSTypeGeoKey is EPSG:27700"));
        assert!(e(&[(1024, 1), (3072, 4326)]).contains("EPSG:4326, expected a WGS 84 / UTM"));
        assert!(e(&[(1024, 1), (3072, 32767)]).contains("user-defined projected CRS"));
        assert!(e(&[(1024, 1)]).contains("no ProjectedCSTypeGeoKey"));
        assert!(e(&[(1024, 2), (2048, 4258)]).contains("GeographicTypeGeoKey is EPSG:4258"));
        assert!(e(&[(1024, 2), (2048, 4326), (2054, 9105)]).contains("GeogAngularUnitsGeoKey"));
        assert!(e(&[(1024, 1), (3072, 32617), (3076, 9002)]).contains("ProjLinearUnitsGeoKey"));
        assert!(e(&[(1024, 2), (2048, 4979)]).contains("EPSG:4979 (WGS 84 geographic 3-D)"));
        assert!(e(&[(1024, 3)]).contains("geocentric"));
        assert!(e(&[(1024, 9)]).contains("GTModelTypeGeoKey is 9"));
    }

    /// The vertical keys as GDAL writes them (`EPSG:26917+6360`: VerticalCSTypeGeoKey only).
    #[test]
    fn height_units_come_from_the_vertical_keys() {
        let m = |keys: &[(u16, u16)]| GeoKeys::parse(&dir(keys)).unwrap().metres_per_height_unit();
        let utm = [(1024, 1), (3072, 26917)];
        assert_eq!(m(&utm), Ok(1.0));
        assert_eq!(m(&[utm[0], utm[1], (4096, 6360)]), Ok(1200.0 / 3937.0));
        assert_eq!(m(&[utm[0], utm[1], (4099, 9002)]), Ok(0.3048));
        let e = m(&[(1024, 2), (2048, 4326), (4096, 4979)]).unwrap_err();
        assert!(e.contains("VerticalCSTypeGeoKey is EPSG:4979"), "{e}");
        assert!(m(&[utm[0], utm[1], (4099, 9036)])
            .unwrap_err()
            .contains("VerticalUnitsGeoKey is 9036"));
    }

    #[test]
    fn malformed_directories_are_errors() {
        assert!(GeoKeys::parse(&[1, 1]).unwrap_err().contains("header of 4"));
        assert!(GeoKeys::parse(&[2, 1, 0, 0])
            .unwrap_err()
            .contains("version 2"));
        assert!(GeoKeys::parse(&[1, 1, 0, 5, 1025, 0])
            .unwrap_err()
            .contains("says 5 keys"));
        // A key stored in GeoDoubleParams (location 34736) is skipped, not misread.
        let k = GeoKeys::parse(&[1, 1, 0, 2, 3072, 34736, 1, 0, 1025, 0, 1, 2]).unwrap();
        assert_eq!(k.get(PROJECTED_TYPE), None);
        assert!(k.pixel_is_point());
    }
}
