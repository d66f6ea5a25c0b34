//! PURE: the flight controller's local frame and the mission's, both ways.
//!
//! A flight controller reports `LOCAL_POSITION_NED` about its **EKF origin** (where GPS first
//! locked, or where the operator put it with `SET_GPS_GLOBAL_ORIGIN`), its z down from the
//! origin's altitude. A mission with a `[site]` lives in the local tangent plane at its anchor
//! ([`Site`]), its terrain in metres above mean sea level. [`FrameMap`] carries positions from
//! the one to the other (telemetry in) and height targets back (setpoints out):
//!
//! ```text
//! FC local (n, e, d) ──origin──▶ (lat, lon, alt AMSL) ──site──▶ mission (x, y, z = −alt)
//! height target up, FC frame = terrain AMSL + cruise AGL − origin altitude
//! ```
//!
//! **The FC's own arithmetic, not a geodesy textbook's.** ArduPilot turns a latitude and
//! longitude into its local frame (and back: `GLOBAL_POSITION_INT` is the origin offset by
//! the EKF's position) with a flat earth of radius 6 378 100 m (`LOCATION_SCALING_FACTOR`),
//! north = Δlat · 111 318.845 m/°, east = Δlon · 111 318.845 m/° · cos(mean latitude)
//! (`Location::get_distance_NE`, `Location::offset`). That is not the WGS84 tangent plane:
//! its north is 0.34 % long at 35° latitude (1 m at 300 m from the origin). To land on the
//! point the FC means, the FC's local position is undone with the FC's own formula (these
//! few lines are that formula: no geodesy crate models a flight controller), and only the
//! resulting latitude and longitude go through the WGS84 tangent plane of the site
//! ([`Site::to_local`], `map_3d`, checked against PROJ). The bundled SITL uses the same
//! formula for its `GLOBAL_POSITION_INT`, as ArduPilot does; the interop test checks it
//! against the real firmware's pair of messages.
//!
//! Velocities, yaw and wind pass unchanged: the two frames' norths differ by the meridian
//! convergence Δλ·sin φ, 0.006° at 1 km east at 45°, against a 9° heading cell. Heights are
//! converted without the tangent plane's drop below the ellipsoid (d²/2R, 8 cm at 1 km; the
//! terrain-relative height targets follow the terrain the FC flies over, in the FC's datum).

use super::vehicle::{BodySetpoint, VehicleState};
use crate::mission::Site;

/// ArduPilot's metres per degree of latitude (and of longitude at the equator): its
/// `LOCATION_SCALING_FACTOR` × 10⁷, from `RADIUS_OF_EARTH` = 6 378 100 m.
pub const FC_METRES_PER_DEG: f64 = 6_378_100.0 * std::f64::consts::PI / 180.0;

/// A point on the Earth as a flight controller gives it: WGS84 latitude and longitude in
/// degrees, altitude in metres above mean sea level (`GPS_GLOBAL_ORIGIN.altitude`,
/// `GLOBAL_POSITION_INT.alt`, both in mm AMSL on the wire).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub alt_m: f64,
}

impl Geodetic {
    /// From MAVLink's integers: degrees × 10⁷ and millimetres.
    pub fn from_mavlink(lat_e7: i32, lon_e7: i32, alt_mm: i32) -> Self {
        Geodetic {
            lat_deg: lat_e7 as f64 * 1e-7,
            lon_deg: lon_e7 as f64 * 1e-7,
            alt_m: alt_mm as f64 * 1e-3,
        }
    }

    /// MAVLink's integers (degrees × 10⁷, millimetres), rounded and saturated.
    pub fn to_mavlink(&self) -> (i32, i32, i32) {
        let i = |v: f64| v.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32;
        (
            i(self.lat_deg * 1e7),
            i(self.lon_deg * 1e7),
            i(self.alt_m * 1e3),
        )
    }

    /// Whether latitude and longitude lie in WGS84's ranges and every value is finite.
    pub fn is_valid(&self) -> bool {
        self.lat_deg.abs() <= 90.0
            && self.lon_deg.abs() <= 180.0
            && self.alt_m.is_finite()
            && self.lat_deg.is_finite()
            && self.lon_deg.is_finite()
    }
}

/// ArduPilot's `longitude_scale`: the cosine of the latitude, never below 0.01.
fn longitude_scale(lat_deg: f64) -> f64 {
    lat_deg.to_radians().cos().max(0.01)
}

/// A longitude difference wrapped into (−180, 180].
fn wrap_deg(d: f64) -> f64 {
    let w = (d + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 {
        180.0
    } else {
        w
    }
}

/// The FC's local NED position (m) of `p`, its EKF origin at `origin` (ArduPilot's
/// `get_distance_NE` and the altitude difference).
pub fn geodetic_to_fc_local(origin: &Geodetic, p: &Geodetic) -> [f64; 3] {
    let mean_lat = (origin.lat_deg + p.lat_deg) / 2.0;
    [
        (p.lat_deg - origin.lat_deg) * FC_METRES_PER_DEG,
        wrap_deg(p.lon_deg - origin.lon_deg) * FC_METRES_PER_DEG * longitude_scale(mean_lat),
        origin.alt_m - p.alt_m,
    ]
}

/// The point at the FC's local NED position `ned` (m) about `origin` (ArduPilot's
/// `Location::offset`, which scales the longitude at the mean latitude): the exact inverse
/// of [`geodetic_to_fc_local`].
pub fn fc_local_to_geodetic(origin: &Geodetic, ned: [f64; 3]) -> Geodetic {
    let dlat = ned[0] / FC_METRES_PER_DEG;
    let lat = origin.lat_deg + dlat;
    let dlon = ned[1] / (FC_METRES_PER_DEG * longitude_scale(origin.lat_deg + dlat / 2.0));
    Geodetic {
        lat_deg: lat,
        lon_deg: origin.lon_deg + wrap_deg(dlon),
        alt_m: origin.alt_m - ned[2],
    }
}

/// How the flight controller's local frame maps onto the mission's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrameMap {
    /// A mission without a site: the FC's local frame IS the mission's (its origin the
    /// mission's (0, 0), the terrain's heights above the origin's altitude).
    Same,
    /// A mission with a site, flown by a flight controller whose EKF origin is `origin`.
    Site { site: Site, origin: Geodetic },
}

impl FrameMap {
    /// The mission position (x north, y east of the anchor; z down, −altitude AMSL) of the
    /// FC's local NED position `fc`.
    pub fn to_mission(&self, fc: [f64; 3]) -> [f64; 3] {
        match self {
            FrameMap::Same => fc,
            FrameMap::Site { site, origin } => {
                let g = fc_local_to_geodetic(origin, fc);
                let [x, y] = site.to_local(g.lat_deg, g.lon_deg);
                [x, y, -g.alt_m]
            }
        }
    }

    /// The FC's local NED position of the mission position `m` (the inverse of
    /// [`FrameMap::to_mission`]).
    pub fn to_fc(&self, m: [f64; 3]) -> [f64; 3] {
        match self {
            FrameMap::Same => m,
            FrameMap::Site { site, origin } => {
                let (lat_deg, lon_deg) = site.to_geodetic([m[0], m[1]]);
                let g = Geodetic {
                    lat_deg,
                    lon_deg,
                    alt_m: -m[2],
                };
                geodetic_to_fc_local(origin, &g)
            }
        }
    }

    /// The FC's local z of the mission's z (down): `z + origin altitude`. A height target of
    /// H m AMSL (terrain AMSL + cruise AGL) is z_fc = −(H − origin altitude).
    pub fn z_to_fc(&self, z_mission: f64) -> f64 {
        match self {
            FrameMap::Same => z_mission,
            FrameMap::Site { origin, .. } => z_mission + origin.alt_m,
        }
    }

    /// The mission's z of the FC's local z (the inverse of [`FrameMap::z_to_fc`]).
    pub fn z_to_mission(&self, z_fc: f64) -> f64 {
        match self {
            FrameMap::Same => z_fc,
            FrameMap::Site { origin, .. } => z_fc - origin.alt_m,
        }
    }

    /// The telemetry as the guidance must see it: the position in the mission's frame.
    pub fn state_to_mission(&self, st: &VehicleState) -> VehicleState {
        let mut s = *st;
        s.position_ned = st.position_ned.map(|p| self.to_mission(p));
        s
    }

    /// The guidance's setpoint as the flight controller must get it: only its z target is
    /// in a frame (surge and yaw rate are body quantities).
    pub fn setpoint_to_fc(&self, sp: &BodySetpoint) -> BodySetpoint {
        BodySetpoint {
            z_ned_m: self.z_to_fc(sp.z_ned_m),
            ..*sp
        }
    }
}

/// Why the flight controller's frame cannot be trusted now (a mission with a site refuses to
/// fly, and a flight holds). Distances in centimetres so that the reason is a plain value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameFault {
    /// No `GPS_GLOBAL_ORIGIN` from the flight controller yet.
    NoOrigin,
    /// No recent `GLOBAL_POSITION_INT` beside a `LOCAL_POSITION_NED` to check the origin by.
    NoGlobal,
    /// `GLOBAL_POSITION_INT` and `LOCAL_POSITION_NED` (through the origin) place the vehicle
    /// this far apart (the larger of the horizontal and the vertical distance).
    Disagree { cm: u32 },
}

impl std::fmt::Display for FrameFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameFault::NoOrigin => f.write_str("EKF origin unknown"),
            FrameFault::NoGlobal => f.write_str("no GLOBAL_POSITION_INT to check"),
            FrameFault::Disagree { cm } => {
                write!(f, "GLOBAL/LOCAL differ {:.1} m", *cm as f64 / 100.0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ArduPilot's default SITL home (Canberra model flying club), as the interop test flies.
    const CMAC: Geodetic = Geodetic {
        lat_deg: -35.363261,
        lon_deg: 149.165230,
        alt_m: 584.0,
    };

    #[test]
    fn the_fc_frame_is_ardupilots_flat_earth() {
        // 6 378 100 m · π/180 = 111 318.845 m per degree (ArduPilot's LATLON_TO_M · 1e7).
        assert!((FC_METRES_PER_DEG - 111_318.845).abs() < 1e-3);
        // 0.001° north and east of CMAC, 10 m lower: north 111.318845 m; east at the mean
        // latitude −35.3627610°, cos = 0.815504… → 90.781 m; down 10 m.
        let p = Geodetic {
            lat_deg: CMAC.lat_deg + 0.001,
            lon_deg: CMAC.lon_deg + 0.001,
            alt_m: 574.0,
        };
        let [n, e, d] = geodetic_to_fc_local(&CMAC, &p);
        assert!((n - 111.318_845).abs() < 1e-5, "{n}");
        let cos = (-35.362_761f64).to_radians().cos();
        assert!((cos - 0.815_504).abs() < 1e-6, "{cos}");
        assert!((e - 111.318_845 * cos).abs() < 1e-5, "{e}");
        assert!((e - 90.781).abs() < 1e-3, "{e}");
        assert!((d - 10.0).abs() < 1e-9);
        // And back.
        let q = fc_local_to_geodetic(&CMAC, [n, e, d]);
        assert!((q.lat_deg - p.lat_deg).abs() < 1e-12 && (q.lon_deg - p.lon_deg).abs() < 1e-12);
        assert!((q.alt_m - 574.0).abs() < 1e-9);
    }

    #[test]
    fn local_and_geodetic_round_trip_across_the_antimeridian() {
        let o = Geodetic {
            lat_deg: 10.0,
            lon_deg: 179.999,
            alt_m: 0.0,
        };
        for ned in [
            [0.0, 0.0, 0.0],
            [250.0, 400.0, -12.0],
            [-3000.0, -2000.0, 5.0],
        ] {
            let g = fc_local_to_geodetic(&o, ned);
            assert!(g.lon_deg.abs() <= 180.0 || (g.lon_deg - 180.0).abs() < 1.0);
            let back = geodetic_to_fc_local(&o, &g);
            for k in 0..3 {
                assert!((back[k] - ned[k]).abs() < 1e-6, "{ned:?} → {back:?}");
            }
        }
    }

    /// The FC's flat earth against the WGS84 tangent plane at 35°: north 0.34 % long, which
    /// is why the FC's position is undone with the FC's formula.
    #[test]
    fn the_fc_frame_is_not_the_tangent_plane() {
        let o = Geodetic {
            lat_deg: 35.0,
            lon_deg: 136.0,
            alt_m: 85.0,
        };
        let site = Site {
            lat_deg: 35.0,
            lon_deg: 136.0,
        };
        let g = fc_local_to_geodetic(&o, [300.0, 0.0, 0.0]);
        let [x, _] = site.to_local(g.lat_deg, g.lon_deg);
        assert!((300.0 - x - 1.02).abs() < 0.02, "tangent-plane north {x}");
        let m = FrameMap::Site { site, origin: o };
        let p = m.to_mission([300.0, 0.0, -5.0]);
        assert!((p[0] - x).abs() < 1e-9 && (p[2] + 90.0).abs() < 1e-9);
    }

    /// The EKF origin 300 m north, 200 m east of the anchor and 30 m below the ground there:
    /// the FC's local (0, 0, 0) is the origin itself, found at the anchor's tangent-plane
    /// point of the origin's latitude and longitude; a height target of terrain 115 m AMSL
    /// + 5 m cruise is 90 m above the 30 m-lower origin.
    #[test]
    fn an_offset_origin_maps_both_ways() {
        let site = Site {
            lat_deg: -35.363261,
            lon_deg: 149.165230,
        };
        let anchor_ground = 114.0;
        let (lat, lon) = site.to_geodetic([300.0, 200.0]);
        let origin = Geodetic {
            lat_deg: lat,
            lon_deg: lon,
            alt_m: anchor_ground - 30.0,
        };
        let m = FrameMap::Site { site, origin };
        let p = m.to_mission([0.0, 0.0, 0.0]);
        assert!((p[0] - 300.0).abs() < 1e-6 && (p[1] - 200.0).abs() < 1e-6);
        assert!((p[2] + 84.0).abs() < 1e-9);
        // The mission's anchor, 5 m above its ground, in the FC's frame: about 300 m south,
        // 200 m west (the FC's flat earth: within 0.4 %), 35 m above the origin.
        let fc = m.to_fc([0.0, 0.0, -(anchor_ground + 5.0)]);
        assert!(
            (fc[0] + 300.0).abs() < 1.2 && (fc[1] + 200.0).abs() < 0.8,
            "{fc:?}"
        );
        assert!((fc[2] + 35.0).abs() < 1e-9);
        // Round trips, both ways, well under a millimetre.
        for q in [
            [12.0, -40.0, -119.0],
            [-95.0, -5.0, -100.0],
            [95.0, 5.0, -140.0],
        ] {
            let back = m.to_mission(m.to_fc(q));
            for k in 0..3 {
                assert!((back[k] - q[k]).abs() < 1e-6, "{q:?} → {back:?}");
            }
        }
        // Height targets out: terrain AMSL + cruise AGL − origin altitude, z down.
        let terrain = 115.0;
        let sp = BodySetpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.01,
            z_ned_m: -(terrain + 5.0),
        };
        let out = m.setpoint_to_fc(&sp);
        assert!((out.z_ned_m - -(terrain + 5.0 - origin.alt_m)).abs() < 1e-12);
        assert!((m.z_to_mission(out.z_ned_m) - sp.z_ned_m).abs() < 1e-12);
        assert_eq!((out.surge_mps, out.yaw_rate_rad_s), (1.0, 0.01));
        // Without a site nothing moves.
        assert_eq!(FrameMap::Same.setpoint_to_fc(&sp), sp);
        assert_eq!(FrameMap::Same.to_mission([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
    }

    #[test]
    fn states_convert_their_position_only() {
        let site = Site {
            lat_deg: 35.0,
            lon_deg: 136.0,
        };
        let m = FrameMap::Site {
            site,
            origin: Geodetic {
                lat_deg: 35.0,
                lon_deg: 136.0,
                alt_m: 20.0,
            },
        };
        let mut st = VehicleState::default();
        st.position_ned = Some([10.0, -20.0, -5.0]);
        st.velocity_ned = Some([1.0, 0.0, 0.0]);
        st.yaw_rad = Some(3.0);
        let s = m.state_to_mission(&st);
        let p = s.position_ned.unwrap();
        assert!((p[0] - 10.0).abs() < 0.05 && (p[1] + 20.0).abs() < 0.05);
        assert!((p[2] + 25.0).abs() < 1e-9, "25 m AMSL");
        assert_eq!((s.velocity_ned, s.yaw_rad), (st.velocity_ned, st.yaw_rad));
        st.position_ned = None;
        assert_eq!(m.state_to_mission(&st).position_ned, None);
    }

    #[test]
    fn mavlink_integers_round_trip_and_faults_read_well() {
        let g = Geodetic::from_mavlink(-353_632_610, 1_491_652_300, 584_000);
        assert!((g.lat_deg - CMAC.lat_deg).abs() < 1e-9 && g.alt_m == 584.0);
        assert_eq!(g.to_mavlink(), (-353_632_610, 1_491_652_300, 584_000));
        assert!(g.is_valid());
        assert!(!Geodetic { lat_deg: 91.0, ..g }.is_valid());
        assert_eq!(
            FrameFault::Disagree { cm: 1234 }.to_string(),
            "GLOBAL/LOCAL differ 12.3 m"
        );
        for f in [
            FrameFault::NoOrigin,
            FrameFault::NoGlobal,
            FrameFault::Disagree { cm: u32::MAX },
        ] {
            assert!(format!("hold: {f}").len() <= 50, "{f}");
        }
    }
}
