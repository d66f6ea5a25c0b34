//! PURE: the calibration manoeuvre (`leeway fly --calibrate`, `leeway eval --calibrate`):
//! before a mission's first decision, the airship flies reciprocal legs near its start so
//! that the air-data calibration ([`super::air_data`]) can tell its sensor's bias from the
//! wind, then steers back to the start and the mission begins there.
//!
//! # Why
//! A mission's own headings may not separate the two: the paper mission turns slowly from one
//! heading band, and the wind changing along its track looks to the filter like a bias
//! (`results/sensitivity/air-data`). Four headings a quarter turn apart (north-south and
//! east-west pairs, as a survey pilot flies them), and the turns between them, sweep every
//! heading within a few hundred metres of track.
//!
//! # What it flies
//! [`legs`]: a square, repeated to fill [`CalibrateSettings::max_s`]: a straight leg of half
//! the mission's decision period at `v_x0` (long enough for the yaw rate to settle, short
//! enough that the wind has not walked far before the reciprocal heading), then a quarter
//! turn at the top rate level, four times a square. The identification flight's [`Script`] flies them, with its box (a circle of
//! [`CalibrateSettings::radius_m`] round the start and the mission's grid: a leg that would
//! leave it is cut and the script turns back), at the mission's cruise height, judged by the
//! same clearance guard as a mission. Any pilot action ends it as it ends a mission (the
//! guidance's takeover checks run before any script).
//!
//! # When it ends ([`Manoeuvre::step`])
//! - the bias is known: identified ([`AirDataEstimate::identified`]) and its 1-σ on both axes
//!   below [`CalibrateSettings::bias_sd_mps`]; the script then steers for the start and the
//!   mission begins within a turn radius of it ([`CalEnd::Known`]);
//! - [`CalibrateSettings::max_s`] has passed, bias known or not ([`CalEnd::OutOfTime`]): the
//!   mission begins from where the airship is;
//! - the script ends of itself (its box left in a wind stronger than the airship, or out of
//!   legs): the mission begins from there ([`CalEnd::Script`]). The box bounds the manoeuvre,
//!   not the flight: the mission that follows is planned for that wind and leaves the box
//!   anyway.
//!
//! None of these holds: the manoeuvre never ends a flight the mission could fly on.

use super::air_data::{AirDataEstimate, CalibrationSettings};
use super::identification::{self as ident, Area, Flown, IdentEnd, Leg, Script, ScriptSetpoint};
use crate::grid::Axis;
use crate::mission::Vehicle;

/// What the manoeuvre is asked to do (the daemon's `calibrate_*` config keys).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrateSettings {
    /// The box: the circle round the start the legs keep to, m.
    pub radius_m: f64,
    /// The manoeuvre ends once the bias 1-σ is below this on both axes, m/s.
    pub bias_sd_mps: f64,
    /// The longest it flies, s (the return to the start included).
    pub max_s: f64,
}

/// The default box, m: three turn radii of the paper's airship at its top rate (57 m at 1 m/s
/// and 3 deg/s: the least a turn back needs, [`ident::IdentifySettings::check`]), rounded up.
pub const DEFAULT_RADIUS_M: f64 = 60.0;
/// The default bound on the bias 1-σ, m/s: what the filter can reach here. Its wind walks
/// 0.05 m/s per √s ([`CalibrationSettings::wind_walk`]), so a wind a minute old is known to
/// 0.4 m/s and reciprocal headings a leg apart cannot pin the bias closer than about
/// 0.055 m/s (its covariance on these squares levels off there); 0.07 m/s, reached after
/// about 240 s of squares, is 0.7 of the realistic preset's drawn σ (0.1 m/s,
/// `sitl/params/blimp-5m-realistic.toml`), half its variance taken out.
pub const DEFAULT_BIAS_SD_MPS: f64 = 0.07;
/// The default time limit, s: the 240 s the default bound takes, and the way back from the
/// edge of the box (60 m at a metre a second) with room for a head wind.
pub const DEFAULT_MAX_S: f64 = 420.0;

impl Default for CalibrateSettings {
    fn default() -> Self {
        CalibrateSettings {
            radius_m: DEFAULT_RADIUS_M,
            bias_sd_mps: DEFAULT_BIAS_SD_MPS,
            max_s: DEFAULT_MAX_S,
        }
    }
}

impl CalibrateSettings {
    /// Whether the manoeuvre can be flown with `vehicle` on `rate`, naming the key that cannot.
    pub fn check(&self, vehicle: &Vehicle, rate: &Axis) -> Result<(), String> {
        let turn = ident::turn_radius_m(vehicle, rate);
        if self.radius_m.is_nan() || self.radius_m < 3.0 * turn {
            return Err(format!(
                "calibrate_radius_m {} m is less than three turn radii ({:.0} m at {} m/s): a turn back needs room",
                self.radius_m,
                3.0 * turn,
                vehicle.v_x0
            ));
        }
        if !(self.bias_sd_mps.is_finite() && self.bias_sd_mps > 0.0) {
            return Err(format!(
                "calibrate_bias_sd_mps {} m/s must be a positive number",
                self.bias_sd_mps
            ));
        }
        if !(self.max_s.is_finite() && self.max_s > 0.0) {
            return Err(format!(
                "calibrate_max_s {} s must be a positive number",
                self.max_s
            ));
        }
        Ok(())
    }

    /// Whether `e` knows the bias well enough to stop.
    pub fn known(&self, e: &AirDataEstimate, filter: &CalibrationSettings) -> bool {
        e.identified(filter) && e.bias_sd_mps[0].max(e.bias_sd_mps[1]) < self.bias_sd_mps
    }
}

/// The legs (the module doc): squares of straight legs and quarter turns, enough of them to
/// fill `s.max_s`.
pub fn legs(rate: &Axis, vehicle: &Vehicle, s: &CalibrateSettings) -> Vec<Leg> {
    let top = ident::top_rate(rate);
    let v = vehicle.v_x0;
    let straight = Leg {
        what: "calibration leg",
        yaw_rate_deg_s: 0.0,
        surge_mps: v,
        above_cruise_m: 0.0,
        duration_s: vehicle.period_s / 2.0,
    };
    let turn = Leg {
        what: "calibration turn",
        yaw_rate_deg_s: top,
        surge_mps: v,
        above_cruise_m: 0.0,
        duration_s: 90.0 / top,
    };
    let mut out = Vec::new();
    let mut planned = 0.0;
    while planned < s.max_s {
        out.extend([straight, turn]);
        planned += straight.duration_s + turn.duration_s;
    }
    out
}

/// Why the manoeuvre ended (and the mission began).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CalEnd {
    /// The bias known, back at the start.
    Known {
        bias_mps: [f64; 2],
        sd_mps: [f64; 2],
    },
    /// The time limit passed; `identified`: whether the bias was identified by then.
    OutOfTime { identified: bool },
    /// The script ended of itself (its box left, or out of legs).
    Script(IdentEnd),
}

impl std::fmt::Display for CalEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CalEnd::Known { bias_mps, sd_mps } => write!(
                f,
                "calibrated: bias {:+.2} {:+.2} m/s, sd {:.2}",
                bias_mps[0],
                bias_mps[1],
                sd_mps[0].max(sd_mps[1])
            ),
            CalEnd::OutOfTime { identified: true } => {
                f.write_str("calibration out of time: bias identified")
            }
            CalEnd::OutOfTime { identified: false } => {
                f.write_str("calibration out of time: bias unknown")
            }
            CalEnd::Script(IdentEnd::LeftBox { radius_m }) => {
                write!(f, "calibration left its {radius_m} m box")
            }
            CalEnd::Script(_) => f.write_str("calibration: legs done, bias unknown"),
        }
    }
}

/// The manoeuvre's answer at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CalStep {
    Fly(ScriptSetpoint),
    /// It is over: the mission begins now.
    Mission(CalEnd),
}

/// The manoeuvre flying.
#[derive(Debug, Clone, PartialEq)]
pub struct Manoeuvre {
    script: Script,
    settings: CalibrateSettings,
    started_s: f64,
    /// Within this of the start, a return ends, m: a turn radius (closer, a vehicle that
    /// overshoots would circle).
    home_m: f64,
    /// The bias became known at this estimate: steering for the start.
    known: Option<AirDataEstimate>,
}

impl Manoeuvre {
    /// The manoeuvre from `seen` (its start, the box's centre).
    pub fn new(
        rate: &Axis,
        vehicle: &Vehicle,
        settings: CalibrateSettings,
        area: Area,
        seen: &ident::Seen,
    ) -> Self {
        let flown = Flown {
            name: "calibration",
            legs: legs(rate, vehicle, &settings),
            radius_m: settings.radius_m,
        };
        Manoeuvre {
            script: Script::flying(flown, rate, vehicle, area, seen),
            settings,
            started_s: seen.time_s,
            home_m: ident::turn_radius_m(vehicle, rate),
            known: None,
        }
    }

    /// The setpoint at `seen` given the calibration's `estimate` (filter settings `filter`),
    /// and what to tell the ground station.
    pub fn step(
        &mut self,
        seen: &ident::Seen,
        estimate: Option<&AirDataEstimate>,
        filter: &CalibrationSettings,
    ) -> (CalStep, Option<String>) {
        let elapsed = seen.time_s - self.started_s;
        if elapsed >= self.settings.max_s || elapsed < 0.0 {
            let identified = estimate.is_some_and(|e| e.identified(filter));
            return (CalStep::Mission(CalEnd::OutOfTime { identified }), None);
        }
        let mut said = None;
        if self.known.is_none() {
            if let Some(e) = estimate.filter(|e| self.settings.known(e, filter)) {
                self.known = Some(*e);
                said = Some("calibration: bias known, back to the start".to_string());
            }
        }
        if let Some(e) = self.known {
            if self.script.distance_home_m(seen.x, seen.y) <= self.home_m {
                let end = CalEnd::Known {
                    bias_mps: e.bias,
                    sd_mps: e.bias_sd_mps,
                };
                return (CalStep::Mission(end), said);
            }
            return (CalStep::Fly(self.script.steer_home(seen)), said);
        }
        match self.script.step(seen) {
            (ident::Step::Fly(sp), text) => (CalStep::Fly(sp), text),
            (ident::Step::End(end), text) => (CalStep::Mission(CalEnd::Script(end)), text),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pilot::air_data::AirDataCalibration;
    use crate::pilot::identification::tests::{area, rate};

    #[test]
    fn the_legs_are_squares_of_the_period_and_quarter_turns_filling_the_time() {
        let v = Vehicle::PAPER;
        let l = legs(&rate(), &v, &CalibrateSettings::default());
        // 10 s legs, 30 s quarter turns at 3 deg/s: 40 s a pair, 11 pairs to cover 420 s.
        assert_eq!(l.len(), 22);
        for pair in l.chunks(2) {
            assert_eq!((pair[0].yaw_rate_deg_s, pair[0].duration_s), (0.0, 10.0));
            assert_eq!((pair[1].yaw_rate_deg_s, pair[1].duration_s), (3.0, 30.0));
            assert!(pair
                .iter()
                .all(|l| l.surge_mps == 1.0 && l.above_cruise_m == 0.0));
        }
        let turned: f64 = l.iter().map(|l| l.yaw_rate_deg_s * l.duration_s).sum();
        assert_eq!(turned, 11.0 * 90.0);
    }

    #[test]
    fn a_small_box_or_a_bad_bound_is_refused_naming_the_key() {
        let v = Vehicle::PAPER;
        assert!(CalibrateSettings::default().check(&v, &rate()).is_ok());
        let bad = |s: CalibrateSettings| s.check(&v, &rate()).unwrap_err();
        let d = CalibrateSettings::default();
        assert!(bad(CalibrateSettings {
            radius_m: 40.0,
            ..d
        })
        .contains("calibrate_radius_m"));
        assert!(bad(CalibrateSettings {
            bias_sd_mps: 0.0,
            ..d
        })
        .contains("calibrate_bias_sd_mps"));
        assert!(bad(CalibrateSettings {
            max_s: f64::NAN,
            ..d
        })
        .contains("calibrate_max_s"));
    }

    /// A kinematic airship (heading follows the commanded rate at once, surge along it plus
    /// the wind) flying the manoeuvre from the origin, heading south, with the air-data
    /// calibration fed at 10 Hz the wind it would report with a sensor bias `b`. Returns the
    /// end, when, where, and the farthest from the start.
    fn fly(wind: [f64; 2], b: [f64; 2], s: CalibrateSettings) -> (CalEnd, f64, [f64; 2], f64) {
        let v = Vehicle::PAPER;
        let filter = CalibrationSettings::default();
        let mut cal = AirDataCalibration::new(filter);
        let dt = 0.1;
        let (mut x, mut y, mut yaw) = (0.0, 0.0, std::f64::consts::PI);
        let mut vel = wind;
        let seen = |t, x, y, yaw, vel| ident::Seen {
            time_s: t,
            x,
            y,
            yaw_rad: yaw,
            velocity_ne: vel,
            wind_ne: wind,
        };
        let mut t = 5.0;
        let mut m = Manoeuvre::new(&rate(), &v, s, area(), &seen(t, x, y, yaw, vel));
        let mut far: f64 = 0.0;
        loop {
            let (sn, c) = yaw.sin_cos();
            // The reported wind: w - R(yaw) b.
            let reported = [
                wind[0] - (c * b[0] - sn * b[1]),
                wind[1] - (sn * b[0] + c * b[1]),
            ];
            cal.observe(t, yaw, reported);
            let (step, _) = m.step(&seen(t, x, y, yaw, vel), cal.estimate().as_ref(), &filter);
            let sp = match step {
                CalStep::Fly(sp) => sp,
                CalStep::Mission(end) => return (end, t - 5.0, [x, y], far),
            };
            yaw += sp.yaw_rate_deg_s.to_radians() * dt;
            vel = [
                sp.surge_mps * yaw.cos() + wind[0],
                sp.surge_mps * yaw.sin() + wind[1],
            ];
            x += vel[0] * dt;
            y += vel[1] * dt;
            far = far.max(x.hypot(y));
            t += dt;
        }
    }

    #[test]
    fn in_a_steady_wind_the_bias_is_known_in_time_and_the_mission_starts_home() {
        for wind in [[0.0, 0.0], [0.4, 0.0], [-0.3, 0.3]] {
            let b = [0.1, -0.08];
            let (end, took, at, far) = fly(wind, b, CalibrateSettings::default());
            let CalEnd::Known { bias_mps, sd_mps } = end else {
                panic!("{wind:?}: {end:?}");
            };
            assert!(took < DEFAULT_MAX_S, "{wind:?}: {took} s");
            assert!(sd_mps[0].max(sd_mps[1]) < DEFAULT_BIAS_SD_MPS, "{end:?}");
            assert!(
                (bias_mps[0] - b[0]).abs() < 0.03 && (bias_mps[1] - b[1]).abs() < 0.03,
                "{wind:?}: {end:?}"
            );
            assert!(at[0].hypot(at[1]) <= 20.0, "{wind:?}: ended at {at:?}");
            assert!(far <= DEFAULT_RADIUS_M, "{wind:?}: {far} m from the start");
        }
    }

    #[test]
    fn an_unreachable_bound_ends_at_the_time_limit_and_the_mission_flies_on() {
        let s = CalibrateSettings {
            bias_sd_mps: 1e-6,
            max_s: 200.0,
            ..Default::default()
        };
        let (end, took, _, far) = fly([0.2, 0.0], [0.1, 0.0], s);
        assert_eq!(end, CalEnd::OutOfTime { identified: true });
        assert!((took - 200.0).abs() < 0.2, "{took}");
        assert!(far <= DEFAULT_RADIUS_M, "{far}");
    }

    #[test]
    fn a_wind_stronger_than_the_airship_ends_it_and_the_mission_begins() {
        let (end, _, _, _) = fly([1.5, 0.0], [0.1, 0.0], CalibrateSettings::default());
        assert_eq!(end, CalEnd::Script(IdentEnd::LeftBox { radius_m: 60 }));
    }

    #[test]
    fn the_ending_texts_fit_one_statustext() {
        for e in [
            CalEnd::Known {
                bias_mps: [-0.123, 0.456],
                sd_mps: [0.029, 0.011],
            },
            CalEnd::OutOfTime { identified: false },
            CalEnd::OutOfTime { identified: true },
            CalEnd::Script(IdentEnd::LeftBox { radius_m: u16::MAX }),
            CalEnd::Script(IdentEnd::Done { skipped: 3 }),
        ] {
            assert!(e.to_string().len() <= 50, "{e}");
        }
        assert_eq!(
            CalEnd::Known {
                bias_mps: [0.1, -0.08],
                sd_mps: [0.02, 0.024]
            }
            .to_string(),
            "calibrated: bias +0.10 -0.08 m/s, sd 0.02"
        );
    }
}
