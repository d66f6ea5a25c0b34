//! PURE: what a GeoTIFF's heights are measured in, from its vertical GeoKeys, as the factor
//! that turns them into metres.
//!
//! `VerticalUnitsGeoKey` names the unit when it is there (metre, foot, US survey foot).
//! When it is not, the unit is the one the vertical CRS in `VerticalCSTypeGeoKey` is defined
//! in: GDAL writes `EPSG:26917+6360` (NAD83 / UTM 17N + NAVD88 height (ftUS)) as
//! `VerticalCSTypeGeoKey` 6360 and no `VerticalUnitsGeoKey`, so heights in US survey feet
//! would otherwise be read as metres (536 m for 163 m).
//!
//! Heights above a geoid or mean sea level (the vertical CRSs in [`HEIGHTS`]) are taken as
//! AMSL: the geoids and national datums differ from each other by a metre or two, less than
//! the planner's clearance margins. Heights above the ellipsoid (a geographic 3-D CRS such as
//! EPSG:4979 as the vertical CRS) are refused: they differ from AMSL by the geoid undulation,
//! tens of metres (about −30 m over the eastern United States), and leeway bundles no geoid.
//! A vertical CRS or unit not listed is refused by name, never guessed.

/// Metres in an international foot (EPSG:9002).
pub const FOOT: f64 = 0.3048;
/// Metres in a US survey foot (EPSG:9003): exactly 1200/3937.
pub const US_SURVEY_FOOT: f64 = 1200.0 / 3937.0;

const METRE_CODE: u16 = 9001;
const FOOT_CODE: u16 = 9002;
const US_SURVEY_FOOT_CODE: u16 = 9003;
const USER_DEFINED: u16 = 32767;

/// The EPSG linear units a height may be in: code, name, metres per unit.
const UNITS: [(u16, &str, f64); 3] = [
    (METRE_CODE, "metre", 1.0),
    (FOOT_CODE, "foot", FOOT),
    (US_SURVEY_FOOT_CODE, "US survey foot", US_SURVEY_FOOT),
];

/// Vertical CRSs of heights above a geoid or mean sea level (up): EPSG code, name, the EPSG
/// code of their unit (names and units as PROJ 9.5's EPSG database gives them).
pub const HEIGHTS: [(u16, &str, u16); 17] = [
    (3855, "EGM2008 height", METRE_CODE),
    (5613, "RH2000 height", METRE_CODE),
    (5621, "EVRF2007 height", METRE_CODE),
    (5701, "ODN height", METRE_CODE),
    (5702, "NGVD29 height (ftUS)", US_SURVEY_FOOT_CODE),
    (5703, "NAVD88 height", METRE_CODE),
    (5705, "Baltic 1977 height", METRE_CODE),
    (5709, "NAP height", METRE_CODE),
    (5711, "AHD height", METRE_CODE),
    (5714, "MSL height", METRE_CODE),
    (5730, "EVRF2000 height", METRE_CODE),
    (5773, "EGM96 height", METRE_CODE),
    (5783, "DHHN92 height", METRE_CODE),
    (6360, "NAVD88 height (ftUS)", US_SURVEY_FOOT_CODE),
    (6647, "CGVD2013(CGG2013) height", METRE_CODE),
    (7837, "DHHN2016 height", METRE_CODE),
    (8228, "NAVD88 height (ft)", FOOT_CODE),
];

/// Geographic 3-D CRSs, whose third axis is the height above the ellipsoid: GDAL writes
/// `EPSG:4979` as `GeographicTypeGeoKey` 4326 and `VerticalCSTypeGeoKey` 4979.
pub const ELLIPSOIDAL: [(u16, &str); 7] = [
    (4937, "ETRS89"),
    (4957, "NAD83(HARN)"),
    (4959, "NZGD2000"),
    (4979, "WGS 84"),
    (6319, "NAD83(2011)"),
    (7665, "WGS 84 (G1762)"),
    (7912, "ITRF2014"),
];

fn unit(code: u16) -> Option<(&'static str, f64)> {
    UNITS
        .iter()
        .find(|u| u.0 == code)
        .map(|&(_, name, m)| (name, m))
}

/// Why heights above the ellipsoid of the geographic 3-D CRS `code` (`name`) are refused,
/// and how to convert them; `key` is the GeoKey that named it.
pub fn ellipsoidal_refusal(key: &str, code: u16, name: &str) -> String {
    format!(
        "{key} is EPSG:{code} ({name} geographic 3-D): heights above the ellipsoid, which differ \
         from heights above mean sea level by the geoid undulation (tens of metres: about -30 m \
         over the eastern United States), and leeway has no geoid model; convert the raster \
         to heights above a geoid first, e.g. `gdalwarp -t_srs EPSG:4326+5773 in.tif out.tif` \
         (EGM96 height; for UTM, EPSG:326ZZ+5773 with the zone ZZ), with PROJ's geoid grids \
         installed or PROJ_NETWORK=ON"
    )
}

/// Metres per height unit, from `VerticalCSTypeGeoKey` (`cs`) and `VerticalUnitsGeoKey`
/// (`units`) when present (module doc); an error naming the key and value otherwise.
pub fn metres_per_unit(cs: Option<u16>, units: Option<u16>) -> Result<f64, String> {
    let supported_units = "9001 (metre), 9002 (foot) or 9003 (US survey foot)";
    let from_units =
        match units {
            None => None,
            Some(code) => Some(unit(code).ok_or_else(|| {
                format!("VerticalUnitsGeoKey is {code}, expected {supported_units}")
            })?),
        };
    let from_cs = match cs {
        None => None,
        Some(code) => {
            if let Some(&(_, name)) = ELLIPSOIDAL.iter().find(|e| e.0 == code) {
                return Err(ellipsoidal_refusal("VerticalCSTypeGeoKey", code, name));
            }
            let Some(&(_, name, unit_code)) = HEIGHTS.iter().find(|h| h.0 == code) else {
                let what = if code == USER_DEFINED {
                    "32767 (a user-defined vertical CRS)".to_string()
                } else {
                    format!("EPSG:{code}")
                };
                let known: Vec<String> = HEIGHTS
                    .iter()
                    .map(|(c, n, _)| format!("{c} ({n})"))
                    .collect();
                return Err(format!(
                    "VerticalCSTypeGeoKey is {what}, expected heights above a geoid or mean \
                     sea level in one of EPSG {}",
                    known.join(", ")
                ));
            };
            let (unit_name, m) = unit(unit_code).unwrap_or(("metre", 1.0));
            Some((code, name, unit_name, m))
        }
    };
    match (from_cs, from_units) {
        (Some((code, name, unit_name, m)), Some((units_name, mu))) if m != mu => Err(format!(
            "VerticalUnitsGeoKey is {} ({units_name}), but VerticalCSTypeGeoKey EPSG:{code} \
             ({name}) is in {unit_name}s; expected the two to agree",
            units.unwrap_or_default()
        )),
        (Some((.., m)), _) => Ok(m),
        (None, Some((_, m))) => Ok(m),
        (None, None) => Ok(1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_the_units_key_or_the_vertical_crs() {
        assert_eq!(metres_per_unit(None, None), Ok(1.0));
        assert_eq!(metres_per_unit(None, Some(9001)), Ok(1.0));
        assert_eq!(metres_per_unit(None, Some(9002)), Ok(0.3048));
        assert_eq!(metres_per_unit(None, Some(9003)), Ok(1200.0 / 3937.0));
        // GDAL's EPSG:26917+6360: the vertical CRS alone says US survey feet.
        assert_eq!(metres_per_unit(Some(6360), None), Ok(US_SURVEY_FOOT));
        assert_eq!(metres_per_unit(Some(8228), None), Ok(FOOT));
        assert_eq!(metres_per_unit(Some(5703), None), Ok(1.0));
        assert_eq!(metres_per_unit(Some(5773), Some(9001)), Ok(1.0));
        assert_eq!(metres_per_unit(Some(6360), Some(9003)), Ok(US_SURVEY_FOOT));
        // 163.49 m is 536.38 US survey feet.
        assert!((536.38 * US_SURVEY_FOOT - 163.49).abs() < 0.005);
    }

    #[test]
    fn unknown_conflicting_and_ellipsoidal_heights_are_refused_by_name() {
        let e = metres_per_unit(None, Some(9036)).unwrap_err();
        assert!(
            e.contains("VerticalUnitsGeoKey is 9036, expected 9001 (metre)"),
            "{e}"
        );
        let e = metres_per_unit(Some(5715), None).unwrap_err();
        assert!(
            e.contains("VerticalCSTypeGeoKey is EPSG:5715, expected heights"),
            "{e}"
        );
        assert!(e.contains("6360 (NAVD88 height (ftUS))"), "{e}");
        let e = metres_per_unit(Some(32767), Some(9001)).unwrap_err();
        assert!(e.contains("32767 (a user-defined vertical CRS)"), "{e}");
        let e = metres_per_unit(Some(6360), Some(9001)).unwrap_err();
        assert!(
            e.contains("VerticalUnitsGeoKey is 9001 (metre), but"),
            "{e}"
        );
        let e = metres_per_unit(Some(4979), None).unwrap_err();
        assert!(e.contains("EPSG:4979 (WGS 84 geographic 3-D)"), "{e}");
        assert!(e.contains("geoid undulation"), "{e}");
        assert!(e.contains("gdalwarp -t_srs EPSG:4326+5773"), "{e}");
    }
}
