//! PURE: the coordinate reference systems a georeferenced DEM may be in, and the one
//! conversion the resampler needs: WGS84 latitude/longitude → the raster's own map
//! coordinates `(X, Y)` (longitude/latitude degrees for a geographic CRS, easting/northing
//! metres for UTM).
//!
//! Read: geographic WGS 84 (EPSG:4326) and NAD83 (EPSG:4269); WGS 84 / UTM zones
//! (EPSG:32601-32660 north, 32701-32760 south) and NAD83 / UTM zones 1-23 north
//! (EPSG:26901-26923). NAD83 coordinates are taken as WGS84: the two datums agree to about
//! 1-2 m in North America (NAD83(2011) against WGS 84(G1762)), less than a DEM's cell and far
//! less than a planning cell; a mission that needs better must bring a WGS84 raster.
//!
//! UTM is Krüger's transverse Mercator series ([`super::kruger`], Karney 2011: under a
//! millimetre within 35° of the central meridian), always in the zone the CRS names, whichever
//! zone the point would naturally fall in, the longitude from its central meridian wrapped
//! into [-180°, 180°) (an area across the antimeridian in zone 60 or 1).

use super::kruger;
use std::fmt;

/// The horizontal datum of a CRS (both on ellipsoids that agree to 0.1 mm; see the module
/// doc for the datum shift we ignore).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Datum {
    Wgs84,
    Nad83,
}

impl Datum {
    fn name(self) -> &'static str {
        match self {
            Datum::Wgs84 => "WGS 84",
            Datum::Nad83 => "NAD83",
        }
    }
}

/// A coordinate reference system we read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crs {
    /// Longitude (X) and latitude (Y) in degrees.
    Geographic { datum: Datum },
    /// Universal Transverse Mercator: easting (X) and northing (Y) in metres, false easting
    /// 500 000 m, false northing 0 (north) or 10 000 000 m (south).
    Utm { datum: Datum, zone: u8, north: bool },
}

impl Crs {
    /// The CRS of an EPSG code, when it is one we read.
    pub fn from_epsg(code: u32) -> Option<Crs> {
        let utm = |datum, zone: u32, north| {
            (1..=60).contains(&zone).then_some(Crs::Utm {
                datum,
                zone: zone as u8,
                north,
            })
        };
        match code {
            4326 => Some(Crs::Geographic {
                datum: Datum::Wgs84,
            }),
            4269 => Some(Crs::Geographic {
                datum: Datum::Nad83,
            }),
            32601..=32660 => utm(Datum::Wgs84, code - 32600, true),
            32701..=32760 => utm(Datum::Wgs84, code - 32700, false),
            26901..=26923 => utm(Datum::Nad83, code - 26900, true),
            _ => None,
        }
    }

    /// The EPSG code of this CRS.
    pub fn epsg(&self) -> u32 {
        match *self {
            Crs::Geographic {
                datum: Datum::Wgs84,
            } => 4326,
            Crs::Geographic {
                datum: Datum::Nad83,
            } => 4269,
            Crs::Utm {
                datum: Datum::Wgs84,
                zone,
                north,
            } => (if north { 32600 } else { 32700 }) + zone as u32,
            Crs::Utm {
                datum: Datum::Nad83,
                zone,
                ..
            } => 26900 + zone as u32,
        }
    }

    /// Whether map units are degrees (else metres).
    pub fn is_geographic(&self) -> bool {
        matches!(self, Crs::Geographic { .. })
    }

    /// The map coordinates `[X, Y]` of a WGS84 latitude and longitude (degrees).
    pub fn from_wgs84(&self, lat_deg: f64, lon_deg: f64) -> [f64; 2] {
        match *self {
            Crs::Geographic { .. } => [lon_deg, lat_deg],
            Crs::Utm { zone, north, .. } => {
                let lon0 = 6.0 * zone as f64 - 183.0;
                let [x, y] = kruger::forward(lat_deg, lon_deg, lon0, kruger::UTM_K0);
                // The CRS, not the point's hemisphere, decides the false northing (a point
                // south of the equator has a negative northing in a northern zone, as PROJ
                // gives it).
                [500_000.0 + x, if north { y } else { y + 10_000_000.0 }]
            }
        }
    }

    /// The names of the map axes, e.g. `("lon", "lat")` or `("E", "N")`.
    pub fn axes(&self) -> (&'static str, &'static str) {
        if self.is_geographic() {
            ("lon", "lat")
        } else {
            ("E", "N")
        }
    }

    /// The unit of the map axes.
    pub fn unit(&self) -> &'static str {
        if self.is_geographic() {
            "deg"
        } else {
            "m"
        }
    }
}

impl fmt::Display for Crs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Crs::Geographic { datum } => {
                write!(f, "EPSG:{} ({} geographic)", self.epsg(), datum.name())
            }
            Crs::Utm { datum, zone, north } => write!(
                f,
                "EPSG:{} ({} / UTM zone {zone}{})",
                self.epsg(),
                datum.name(),
                if north { "N" } else { "S" }
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GeographicLib's documented `GeoConvert -u` example: 33.3 N 44.4 E is
    /// `38n 444140.54 3684706.36`.
    #[test]
    fn utm_matches_geoconvert_example() {
        let crs = Crs::from_epsg(32638).unwrap();
        let [e, n] = crs.from_wgs84(33.3, 44.4);
        assert!((e - 444_140.54).abs() < 0.01, "{e}");
        assert!((n - 3_684_706.36).abs() < 0.01, "{n}");
    }

    /// Against PROJ 9.5 (pyproj 3.7, `Transformer.from_crs(4326, EPSG)`): within 5 mm, in both
    /// hemispheres, on either side of the equator in a southern zone, and south of the equator
    /// in a northern zone (negative northing, as PROJ gives it).
    #[test]
    #[allow(clippy::excessive_precision)]
    fn utm_matches_proj_in_both_hemispheres() {
        for (epsg, lat, lon, e, n) in [
            (32734, -33.92487, 18.42406, 261877.8164, 6243185.5892),
            (32617, 36.0, -84.0, 229578.6300, 3988111.9623),
            (32733, 0.5, 15.0, 500000.0, 10055265.0371),
            (32617, -0.1, -81.0, 500000.0, -11053.0047),
            (32616, 36.33, -84.18, 753127.5136, 4024243.4418),
            (32616, 36.331, -84.181, 753034.4933, 4024351.7833),
            (32616, 36.33, -86.9, 508975.0649, 4020555.9273),
        ] {
            let p = Crs::from_epsg(epsg).unwrap().from_wgs84(lat, lon);
            assert!(
                (p[0] - e).abs() < 5e-3 && (p[1] - n).abs() < 5e-3,
                "EPSG:{epsg} {lat} {lon}: {p:?}"
            );
        }
    }

    #[test]
    fn epsg_codes_round_trip_and_others_are_refused() {
        for code in [4326, 4269, 32601, 32660, 32701, 32760, 26901, 26917, 26923] {
            assert_eq!(Crs::from_epsg(code).unwrap().epsg(), code);
        }
        for code in [3857, 27700, 32600, 32661, 32700, 26924, 4258, 0] {
            assert_eq!(Crs::from_epsg(code), None, "{code}");
        }
        assert_eq!(
            Crs::from_epsg(32717).unwrap().to_string(),
            "EPSG:32717 (WGS 84 / UTM zone 17S)"
        );
        assert_eq!(
            Crs::from_epsg(4269).unwrap().to_string(),
            "EPSG:4269 (NAD83 geographic)"
        );
        assert_eq!(
            Crs::from_epsg(4326).unwrap().from_wgs84(36.5, -84.25),
            [-84.25, 36.5]
        );
    }
}
