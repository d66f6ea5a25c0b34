//! PURE: where a mission lies on the Earth. A mission with a `[site]` is anchored at a WGS84
//! latitude and longitude, and its local frame is the **local tangent plane (NED) at the
//! anchor**: x metres north, y metres east, on the plane that touches the WGS84 ellipsoid
//! there (`map_3d`'s `geodetic2ned` / `ned2geodetic`, the pymap3d formulas). The terrain's
//! heights are metres above mean sea level (the datum `amsl`, the one a flight controller's
//! `GPS_GLOBAL_ORIGIN` and `GLOBAL_POSITION_INT.alt` use).
//!
//! Points are converted at height 0 on the ellipsoid: a point at height H seen from the anchor
//! d metres away moves by about H·d/R in the plane (0.16 m for H = 1000 m, d = 1 km), small
//! against a planning cell of 10 m; the plane itself drops below the ellipsoid by d²/2R
//! (0.08 m at 1 km), which the terrain-relative height targets do not see.

use map_3d::{geodetic2ned, ned2geodetic, Ellipsoid};
use serde::{Deserialize, Serialize};

/// The anchor of a mission's local frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Site {
    /// WGS84 latitude of the local frame's origin (x = y = 0), degrees north.
    pub lat_deg: f64,
    /// WGS84 longitude of the local frame's origin, degrees east.
    pub lon_deg: f64,
}

impl Site {
    /// The local `[x north, y east]` metres of a WGS84 latitude and longitude.
    pub fn to_local(&self, lat_deg: f64, lon_deg: f64) -> [f64; 2] {
        let (n, e, _) = geodetic2ned(
            lat_deg.to_radians(),
            lon_deg.to_radians(),
            0.0,
            self.lat_deg.to_radians(),
            self.lon_deg.to_radians(),
            0.0,
            Ellipsoid::WGS84,
        );
        [n, e]
    }

    /// The WGS84 `(latitude, longitude)` in degrees of a local `[x north, y east]` point: the
    /// inverse of [`Site::to_local`] (to well under a millimetre).
    ///
    /// `ned2geodetic` of the plane's point lands d²/2R above the ellipsoid, where the point's
    /// latitude differs slightly from that of its foot at height 0; a few corrections by the
    /// local metres per degree take it onto the exact inverse.
    pub fn to_geodetic(&self, p: [f64; 2]) -> (f64, f64) {
        let (lat, lon, _) = ned2geodetic(
            p[0],
            p[1],
            0.0,
            self.lat_deg.to_radians(),
            self.lon_deg.to_radians(),
            0.0,
            Ellipsoid::WGS84,
        );
        let (mut lat, mut lon) = (lat.to_degrees(), lon.to_degrees());
        let r = Ellipsoid::WGS84.parameters().0;
        for _ in 0..4 {
            let q = self.to_local(lat, lon);
            lat += ((p[0] - q[0]) / r).to_degrees();
            lon += ((p[1] - q[1]) / (r * lat.to_radians().cos())).to_degrees();
        }
        (lat, lon)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GeographicLib's own `LocalCartesian` example (Paris to Calais, published output
    /// `-37518.6 229949.65 -4260.43` east, north, up); PROJ's `topocentric` conversion gives
    /// -37518.639, 229949.653 (checked here with pyproj 3, PROJ 9).
    #[test]
    fn paris_to_calais_matches_geographiclib() {
        let paris = Site {
            lat_deg: 48.0 + 50.0 / 60.0,
            lon_deg: 2.0 + 20.0 / 60.0,
        };
        let [n, e] = paris.to_local(50.9, 1.8);
        assert!((n - 229_949.653).abs() < 0.01, "north {n}");
        assert!((e - -37_518.639).abs() < 0.01, "east {e}");
    }

    /// ArduPilot's default SITL home (Canberra model flying club), points a few hundred metres
    /// away, against PROJ's `topocentric` conversion (pyproj 3, PROJ 9): within a millimetre.
    #[test]
    fn a_field_sized_offset_matches_proj() {
        let cmac = Site {
            lat_deg: -35.363261,
            lon_deg: 149.165230,
        };
        for (lat, lon, n, e) in [
            (
                -35.363261 + 0.002,
                149.165230 + 0.001,
                221.893_988,
                90.885_136,
            ),
            (-35.36, 149.17, 361.788_413, 433.528_839),
        ] {
            let p = cmac.to_local(lat, lon);
            assert!((p[0] - n).abs() < 1e-3 && (p[1] - e).abs() < 1e-3, "{p:?}");
        }
    }

    #[test]
    fn local_and_geodetic_round_trip() {
        let s = Site {
            lat_deg: 36.2,
            lon_deg: -84.1,
        };
        for p in [[0.0, 0.0], [1000.0, -2500.0], [-3000.0, 4000.0]] {
            let (lat, lon) = s.to_geodetic(p);
            let q = s.to_local(lat, lon);
            assert!(
                (q[0] - p[0]).abs() < 1e-6 && (q[1] - p[1]).abs() < 1e-6,
                "{p:?} → {q:?}"
            );
        }
        let (lat, lon) = s.to_geodetic([0.0, 0.0]);
        assert!((lat - 36.2).abs() < 1e-12 && (lon - -84.1).abs() < 1e-12);
    }
}
