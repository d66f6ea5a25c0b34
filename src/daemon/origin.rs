//! PURE: what the daemon learns of the flight controller's EKF origin, and whether the FC's
//! frame checks out against the mission's site before anything flies on it.
//!
//! - [`FcGeo`] folds `GPS_GLOBAL_ORIGIN` (the origin), `HOME_POSITION` (reported, not
//!   trusted: ArduPilot sends its local x, y, z as zeros), `GLOBAL_POSITION_INT` and
//!   `LOCAL_POSITION_NED`. Each `GLOBAL_POSITION_INT` is compared with the local position of
//!   the same moment (the newest one, moved on by its velocity over the stamps' difference of
//!   at most [`PAIR_WINDOW_S`]) through the origin ([`crate::pilot::frames`]).
//! - [`FcGeo::verdict`]: the [`FrameMap`] to fly on, or why not ([`FrameFault`]): no origin,
//!   no recent comparison (none within [`CHECK_AGE_S`] of vehicle time of the newest local
//!   position), or the two positions apart by more than the tolerance (`frame_tolerance_m`,
//!   default [`DEFAULT_TOLERANCE_M`]) horizontally or vertically. A mission without a site
//!   always flies as today ([`FrameMap::Same`]).
//! - [`OriginAsk`]: the requests (`MAV_CMD_REQUEST_MESSAGE` for `GPS_GLOBAL_ORIGIN` and
//!   `HOME_POSITION`, retried) and, only when configured (`set_origin`), the one
//!   `SET_GPS_GLOBAL_ORIGIN` a GPS-less vehicle needs, after the FC has had its chance to
//!   answer with an origin of its own (an origin the FC has is never overwritten).
//!
//! Why 2 m: both messages are the same EKF's estimate (ArduPilot computes the global one as
//! the origin offset by the local one), so when the origin is the FC's they agree to the
//! wire's rounding (1 cm, 1 mm) plus the motion between their stamps, which is extrapolated;
//! a wrong or moved origin, or an FC whose frame is not the flat earth assumed, shows as a
//! disagreement growing with the distance from the origin. 2 m is a fifth of the paper
//! mission's 10 m cell and well above what the two messages' timing leaves (a blimp at
//! 1 m/s, stamps up to 0.5 s apart, extrapolated); a bigger error would misplace the
//! decisions' cells.

use crate::link::dialect::*;
use crate::link::messages;
use crate::mission::Site;
use crate::pilot::frames::{geodetic_to_fc_local, FrameFault, FrameMap, Geodetic};

/// The default tolerance between the global and the local position, m.
pub const DEFAULT_TOLERANCE_M: f64 = 2.0;
/// The tolerances a config may set, m: below 0.1 m the wire's own rounding and the stamps'
/// timing would refuse a sound frame; above 20 m (two paper cells) a check means nothing.
pub const TOLERANCE_RANGE_M: (f64, f64) = (0.1, 20.0);
/// The most a `GLOBAL_POSITION_INT`'s stamp may differ from the local position it is
/// compared with, s of vehicle time.
pub const PAIR_WINDOW_S: f64 = 0.5;
/// How old (vehicle time, behind the newest local position) the newest comparison may be.
pub const CHECK_AGE_S: f64 = 3.0;

/// Message ids asked for.
pub const GPS_GLOBAL_ORIGIN_ID: u32 = 49;
pub const HOME_POSITION_ID: u32 = 242;
/// `GLOBAL_POSITION_INT`, streamed beside the local position when the mission has a site.
pub const GLOBAL_POSITION_INT_ID: u32 = 33;

/// The newest comparison of the two positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Vehicle time of the `GLOBAL_POSITION_INT`, s.
    pub time_s: f64,
    pub horizontal_m: f64,
    pub vertical_m: f64,
}

/// What the flight controller has said about where it is on the Earth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FcGeo {
    /// The EKF origin (`GPS_GLOBAL_ORIGIN`).
    pub origin: Option<Geodetic>,
    /// `HOME_POSITION`'s latitude, longitude and altitude.
    pub home: Option<Geodetic>,
    /// The newest `GLOBAL_POSITION_INT`: vehicle time s, where.
    global: Option<(f64, Geodetic)>,
    /// The newest `LOCAL_POSITION_NED`: vehicle time s, position, velocity (0 if unknown).
    local: Option<(f64, [f64; 3], [f64; 3])>,
    pub comparison: Option<Comparison>,
}

fn finite3(v: [f32; 3]) -> Option<[f64; 3]> {
    v.iter().all(|c| c.is_finite()).then(|| v.map(|c| c as f64))
}

impl FcGeo {
    /// Fold one message from the flight controller in. Returns true when it took a new
    /// origin, home or global position (a `LOCAL_POSITION_NED` returns false: the vehicle
    /// state already counts it).
    pub fn apply(&mut self, msg: &MavMessage) -> bool {
        match msg {
            MavMessage::GPS_GLOBAL_ORIGIN(o) => {
                let g = Geodetic::from_mavlink(o.latitude, o.longitude, o.altitude);
                if !g.is_valid() || self.origin == Some(g) {
                    return false;
                }
                self.origin = Some(g);
                self.compare();
                true
            }
            MavMessage::HOME_POSITION(h) => {
                let g = Geodetic::from_mavlink(h.latitude, h.longitude, h.altitude);
                let new = g.is_valid() && self.home != Some(g);
                if new {
                    self.home = Some(g);
                }
                new
            }
            MavMessage::GLOBAL_POSITION_INT(p) => {
                let g = Geodetic::from_mavlink(p.lat, p.lon, p.alt);
                // (0, 0) is what a vehicle without a position sends.
                if !g.is_valid() || (p.lat == 0 && p.lon == 0) {
                    return false;
                }
                self.global = Some((p.time_boot_ms as f64 / 1000.0, g));
                self.compare();
                true
            }
            MavMessage::LOCAL_POSITION_NED(p) => {
                if let Some(pos) = finite3([p.x, p.y, p.z]) {
                    let vel = finite3([p.vx, p.vy, p.vz]).unwrap_or([0.0; 3]);
                    self.local = Some((p.time_boot_ms as f64 / 1000.0, pos, vel));
                    self.compare();
                }
                false
            }
            _ => false,
        }
    }

    /// Compare the newest global position with the local one of its moment, if both are
    /// there, close enough in time, and the origin is known. Returns whether it compared.
    fn compare(&mut self) -> bool {
        let (Some(origin), Some((tg, g)), Some((tl, p, v))) =
            (self.origin, self.global, self.local)
        else {
            return false;
        };
        let dt = tg - tl;
        if dt.abs() > PAIR_WINDOW_S {
            return false;
        }
        let at = [p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt];
        let from_global = geodetic_to_fc_local(&origin, &g);
        let c = Comparison {
            time_s: tg,
            horizontal_m: (from_global[0] - at[0]).hypot(from_global[1] - at[1]),
            vertical_m: (from_global[2] - at[2]).abs(),
        };
        if self.comparison == Some(c) {
            return false;
        }
        self.comparison = Some(c);
        true
    }

    /// The frame to fly `site`'s mission on, or why not. No site: the FC's frame is the
    /// mission's, as it always was.
    pub fn verdict(&self, site: Option<Site>, tolerance_m: f64) -> Result<FrameMap, FrameFault> {
        let Some(site) = site else {
            return Ok(FrameMap::Same);
        };
        let Some(origin) = self.origin else {
            return Err(FrameFault::NoOrigin);
        };
        let newest = self.local.map(|l| l.0);
        let c = match (self.comparison, newest) {
            (Some(c), Some(t)) if t - c.time_s <= CHECK_AGE_S => c,
            _ => return Err(FrameFault::NoGlobal),
        };
        let worst = c.horizontal_m.max(c.vertical_m);
        if worst > tolerance_m || worst.is_nan() {
            let cm = (worst * 100.0).round().clamp(0.0, u32::MAX as f64) as u32;
            return Err(FrameFault::Disagree { cm });
        }
        Ok(FrameMap::Site { site, origin })
    }
}

/// Seconds (companion clock) between requests for the origin while it is unknown: every
/// [`ASK_EVERY_S`] for the first [`QUICK_ASKS`], then every [`ASK_SLOW_S`] (an FC without a
/// position yet may take minutes; asking costs one small command).
pub const ASK_EVERY_S: f64 = 2.0;
pub const QUICK_ASKS: u32 = 10;
pub const ASK_SLOW_S: f64 = 10.0;
/// With `set_origin`: unanswered requests before the daemon sets the origin itself (the FC
/// had 6 s to say it has one), and the most `SET_GPS_GLOBAL_ORIGIN`s it sends.
pub const ASKS_BEFORE_SET: u32 = 3;
pub const MAX_SETS: u32 = 3;
/// Requests for `HOME_POSITION` (reported only; an FC without home does not answer).
pub const HOME_ASKS: u32 = 3;

/// The daemon's requests for the origin (and its setting, when configured).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OriginAsk {
    /// The origin to set on a vehicle that has none (`set_origin`): `None` never sets.
    pub set_to: Option<Geodetic>,
    asks: u32,
    home_asks: u32,
    last_s: Option<f64>,
    /// `SET_GPS_GLOBAL_ORIGIN`s sent, and the asks when the last went.
    sets: u32,
    asks_at_set: u32,
}

impl OriginAsk {
    pub fn new(set_to: Option<Geodetic>) -> Self {
        OriginAsk {
            set_to,
            ..Default::default()
        }
    }

    /// Whether the daemon has set the origin itself.
    pub fn sets(&self) -> u32 {
        self.sets
    }

    /// What to send the flight controller `fc` now (companion clock `now_s`), given what it
    /// said so far and the current verdict: the origin is asked for while unknown or while
    /// the positions disagree (the FC may have moved it).
    pub fn due(
        &mut self,
        now_s: f64,
        fc: (u8, u8),
        geo: &FcGeo,
        verdict: &Result<FrameMap, FrameFault>,
    ) -> Vec<MavMessage> {
        let want_origin =
            geo.origin.is_none() || matches!(verdict, Err(FrameFault::Disagree { .. }));
        let want_home = geo.home.is_none() && self.home_asks < HOME_ASKS;
        if !(want_origin || want_home) {
            return Vec::new();
        }
        let every = if self.asks < QUICK_ASKS {
            ASK_EVERY_S
        } else {
            ASK_SLOW_S
        };
        if self.last_s.is_some_and(|t| now_s - t < every && now_s >= t) {
            return Vec::new();
        }
        self.last_s = Some(now_s);
        let mut out = Vec::new();
        if geo.origin.is_none() {
            if let Some(o) = self.set_to {
                let unanswered = self.asks - self.asks_at_set;
                if unanswered >= ASKS_BEFORE_SET && self.sets < MAX_SETS {
                    self.sets += 1;
                    self.asks_at_set = self.asks;
                    out.push(set_gps_global_origin(fc.0, &o));
                }
            }
        }
        if want_origin {
            self.asks += 1;
            out.push(messages::request_message(fc, GPS_GLOBAL_ORIGIN_ID));
        }
        if want_home {
            self.home_asks += 1;
            out.push(messages::request_message(fc, HOME_POSITION_ID));
        }
        out
    }
}

/// What the daemon says once when the flight controller has left its quick requests for the
/// origin unanswered ([`QUICK_ASKS`], 20 s) and the daemon will not set one: that a mission
/// with a `[site]` does not fly without it, and the three ways out. `None` otherwise (the
/// origin known, still asking quickly, or `set_origin` about to set it).
pub fn no_origin_hint(ask: &OriginAsk, geo: &FcGeo) -> Option<&'static str> {
    (geo.origin.is_none() && ask.set_to.is_none() && ask.asks >= QUICK_ASKS).then_some(
        "leeway: the FC sends no EKF origin (GPS_GLOBAL_ORIGIN): a mission with a [site] \
         will not fly; give it a GPS fix or an origin, set set_origin = true, or fly a \
         mission without [site]",
    )
}

/// `SET_GPS_GLOBAL_ORIGIN` to system `target` for origin `o`. MAVLink marks the message
/// superseded (2025-04) by `MAV_CMD_DO_SET_GLOBAL_ORIGIN`; ArduPilot's firmware (and the
/// bundled SITL) read the message, which every version that has an EKF origin understands.
#[allow(deprecated)]
pub fn set_gps_global_origin(target: u8, o: &Geodetic) -> MavMessage {
    let (latitude, longitude, altitude) = o.to_mavlink();
    MavMessage::SET_GPS_GLOBAL_ORIGIN(SET_GPS_GLOBAL_ORIGIN_DATA {
        latitude,
        longitude,
        altitude,
        target_system: target,
        time_usec: 0,
    })
}

/// What the daemon says at start about the frame (log and `STATUSTEXT`, once).
pub fn start_text(site: Option<&Site>, set_to: Option<&Geodetic>) -> String {
    match (site, set_to) {
        (None, _) => "leeway: no [site]: FC frame is the mission's".into(),
        (Some(_), None) => "leeway: site: waiting for the FC's EKF origin".into(),
        (Some(_), Some(_)) => "leeway: site: will set the EKF origin if none".into(),
    }
}

/// What the daemon says when the frame becomes usable: where the origin lies in the
/// mission's frame.
pub fn origin_text(map: &FrameMap) -> Option<String> {
    match map {
        FrameMap::Same => None,
        FrameMap::Site { site, origin } => {
            let [x, y] = site.to_local(origin.lat_deg, origin.lon_deg);
            // (+ 0.0: a rounded −0 reads 0.)
            let (x, y) = (x.round() + 0.0, y.round() + 0.0);
            Some(format!(
                "leeway: EKF origin at x {x:.0} y {y:.0} m, {:.1} m AMSL",
                origin.alt_m
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pilot::frames::fc_local_to_geodetic;

    const SITE: Site = Site {
        lat_deg: -35.363261,
        lon_deg: 149.165230,
    };

    fn origin() -> Geodetic {
        let (lat_deg, lon_deg) = SITE.to_geodetic([300.0, 200.0]);
        Geodetic {
            lat_deg,
            lon_deg,
            alt_m: 554.0,
        }
    }

    fn origin_msg(o: &Geodetic) -> MavMessage {
        let (latitude, longitude, altitude) = o.to_mavlink();
        MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
            latitude,
            longitude,
            altitude,
            time_usec: 0,
        })
    }

    fn local(ms: u32, p: [f64; 3], v: [f64; 3]) -> MavMessage {
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: ms,
            x: p[0] as f32,
            y: p[1] as f32,
            z: p[2] as f32,
            vx: v[0] as f32,
            vy: v[1] as f32,
            vz: v[2] as f32,
        })
    }

    /// The `GLOBAL_POSITION_INT` an FC with origin `o` sends at local position `p`.
    fn global(ms: u32, o: &Geodetic, p: [f64; 3]) -> MavMessage {
        let (lat, lon, alt) = fc_local_to_geodetic(o, p).to_mavlink();
        MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: ms,
            lat,
            lon,
            alt,
            ..Default::default()
        })
    }

    #[test]
    fn a_mission_without_a_site_flies_as_today() {
        assert_eq!(FcGeo::default().verdict(None, 2.0), Ok(FrameMap::Same));
    }

    #[test]
    fn the_frame_is_usable_once_the_origin_is_known_and_the_positions_agree() {
        let o = origin();
        let mut g = FcGeo::default();
        assert_eq!(g.verdict(Some(SITE), 2.0), Err(FrameFault::NoOrigin));
        g.apply(&local(10_000, [-250.0, -180.0, -40.0], [1.0, 0.0, 0.0]));
        assert!(g.apply(&global(10_000, &o, [-250.0, -180.0, -40.0])));
        assert_eq!(g.verdict(Some(SITE), 2.0), Err(FrameFault::NoOrigin));
        assert!(
            g.apply(&origin_msg(&o)),
            "the origin compares the pair at once"
        );
        assert!(
            !g.apply(&origin_msg(&o)),
            "the same origin again changes nothing"
        );
        let c = g.comparison.unwrap();
        assert!(c.horizontal_m < 0.02 && c.vertical_m < 0.002, "{c:?}");
        let Ok(map) = g.verdict(Some(SITE), 2.0) else {
            panic!("{:?}", g.verdict(Some(SITE), 2.0))
        };
        let p = map.to_mission([-250.0, -180.0, -40.0]);
        assert!(
            (p[0] - 50.0).abs() < 1.2 && (p[1] - 20.0).abs() < 0.8,
            "{p:?}"
        );
        assert!((p[2] + 594.0).abs() < 1e-6, "594 m AMSL: {p:?}");
        assert_eq!(
            origin_text(&map).unwrap(),
            "leeway: EKF origin at x 300 y 200 m, 554.0 m AMSL"
        );
        // A global position 0.3 s older than the local one: the local one is moved back by
        // its velocity (1 m/s north) before the comparison.
        g.apply(&local(10_300, [-249.7, -180.0, -40.0], [1.0, 0.0, 0.0]));
        g.apply(&global(10_000, &o, [-250.0, -180.0, -40.0]));
        assert!(g.comparison.unwrap().horizontal_m < 0.02);
        // Stale: no comparison within 3 s of the newest local position.
        g.apply(&local(13_400, [-246.6, -180.0, -40.0], [1.0, 0.0, 0.0]));
        assert_eq!(g.verdict(Some(SITE), 2.0), Err(FrameFault::NoGlobal));
    }

    #[test]
    fn positions_that_disagree_refuse_the_frame() {
        let o = origin();
        let mut g = FcGeo::default();
        g.apply(&origin_msg(&o));
        g.apply(&local(5_000, [10.0, 10.0, -5.0], [0.0; 3]));
        // The FC's global position is 3 m east of what its local one and the origin say.
        g.apply(&global(5_000, &o, [10.0, 13.0, -5.0]));
        assert_eq!(
            g.verdict(Some(SITE), 2.0),
            Err(FrameFault::Disagree { cm: 300 })
        );
        assert!(
            g.verdict(Some(SITE), 3.5).is_ok(),
            "within a wider tolerance"
        );
        // Vertically as well.
        g.apply(&global(5_000, &o, [10.0, 10.0, -8.5]));
        assert_eq!(
            g.verdict(Some(SITE), 2.0),
            Err(FrameFault::Disagree { cm: 350 })
        );
        // A pair too far apart in time is not compared (the last verdict stands until
        // it grows stale).
        g.apply(&local(6_000, [10.0, 10.0, -5.0], [0.0; 3]));
        g.apply(&global(5_100, &o, [10.0, 10.0, -5.0]));
        assert_eq!(g.comparison.unwrap().time_s, 5.0, "not compared");
        // Nonsense is not folded.
        assert!(
            !g.apply(&MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                lat: 0,
                lon: 0,
                ..Default::default()
            }))
        );
        assert!(
            !g.apply(&MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
                latitude: 950_000_000,
                ..Default::default()
            }))
        );
    }

    #[test]
    fn home_is_folded_and_reported() {
        let mut g = FcGeo::default();
        assert!(g.apply(&MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: -353_632_610,
            longitude: 1_491_652_300,
            altitude: 584_000,
            ..Default::default()
        })));
        assert_eq!(g.home.unwrap().alt_m, 584.0);
    }

    fn requested(out: &[MavMessage]) -> Vec<u32> {
        out.iter()
            .map(|m| match m {
                MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE => {
                    c.param1 as u32
                }
                #[allow(deprecated)]
                MavMessage::SET_GPS_GLOBAL_ORIGIN(_) => 48,
                other => panic!("{other:?}"),
            })
            .collect()
    }

    #[test]
    fn an_fc_that_leaves_the_quick_asks_unanswered_is_told_what_to_do_unless_it_will_be_set() {
        let mut ask = OriginAsk::new(None);
        let mut g = FcGeo::default();
        let v = g.verdict(Some(SITE), 2.0);
        for k in 0..QUICK_ASKS {
            assert_eq!(no_origin_hint(&ask, &g), None, "ask {k}");
            ask.due(k as f64 * ASK_EVERY_S, (1, 1), &g, &v);
        }
        let hint = no_origin_hint(&ask, &g).expect("after the quick asks");
        assert!(
            hint.contains("set_origin = true") && hint.contains("without [site]"),
            "{hint}"
        );
        // The daemon that will set the origin itself says that instead.
        let mut setting = OriginAsk::new(Some(origin()));
        for k in 0..2 * QUICK_ASKS {
            setting.due(k as f64 * ASK_SLOW_S, (1, 1), &g, &v);
        }
        assert_eq!(no_origin_hint(&setting, &g), None);
        // Known: nothing to say.
        g.apply(&origin_msg(&origin()));
        assert_eq!(no_origin_hint(&ask, &g), None);
    }

    #[test]
    fn the_origin_is_asked_for_until_known_and_never_set_unless_configured() {
        let mut ask = OriginAsk::new(None);
        let mut g = FcGeo::default();
        let v = g.verdict(Some(SITE), 2.0);
        assert_eq!(requested(&ask.due(0.0, (1, 1), &g, &v)), vec![49, 242]);
        assert!(ask.due(1.0, (1, 1), &g, &v).is_empty(), "2 s apart");
        let mut sent = 2;
        for k in 1..60 {
            let out = ask.due(k as f64 * 2.0, (1, 1), &g, &v);
            assert!(
                !requested(&out).contains(&48),
                "never set unless configured"
            );
            sent += out.len();
        }
        // 10 quick asks, then one every 10 s: 10 + (118 - 18) / 10 origins, 3 homes.
        assert_eq!(sent, 10 + 10 + 3, "bounded asking");
        g.apply(&origin_msg(&origin()));
        g.apply(&MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: 1,
            longitude: 1,
            ..Default::default()
        }));
        let v = g.verdict(Some(SITE), 2.0);
        assert!(ask.due(500.0, (1, 1), &g, &v).is_empty(), "known: quiet");
        // Disagreeing positions: ask again (the FC may have moved its origin).
        let v = Err(FrameFault::Disagree { cm: 500 });
        assert_eq!(requested(&ask.due(600.0, (1, 1), &g, &v)), vec![49]);
    }

    #[test]
    #[allow(deprecated)]
    fn a_configured_origin_is_set_after_the_fc_had_its_chance_and_boundedly() {
        let o = Geodetic {
            lat_deg: SITE.lat_deg,
            lon_deg: SITE.lon_deg,
            alt_m: 584.0,
        };
        let mut ask = OriginAsk::new(Some(o));
        let g = FcGeo::default();
        let v = g.verdict(Some(SITE), 2.0);
        let mut seen = Vec::new();
        for k in 0..40 {
            seen.push(requested(&ask.due(k as f64 * 2.0, (1, 1), &g, &v)));
        }
        // Three unanswered asks first, then the set before the fourth; at most 3 sets.
        assert_eq!(seen[3], vec![48, 49]);
        assert!(seen[..3].iter().all(|s| !s.contains(&48)));
        assert_eq!(ask.sets(), MAX_SETS);
        let MavMessage::SET_GPS_GLOBAL_ORIGIN(s) = set_gps_global_origin(1, &o) else {
            panic!()
        };
        assert_eq!(
            (s.latitude, s.longitude, s.altitude, s.target_system),
            (-353_632_610, 1_491_652_300, 584_000, 1)
        );
        // An FC that has an origin is never set.
        let mut ask = OriginAsk::new(Some(o));
        let mut g = FcGeo::default();
        g.apply(&origin_msg(&origin()));
        let v = g.verdict(Some(SITE), 2.0);
        for k in 0..20 {
            let out = ask.due(k as f64 * 2.0, (1, 1), &g, &v);
            assert!(!requested(&out).contains(&48));
        }
        assert_eq!(ask.sets(), 0);
    }
}
