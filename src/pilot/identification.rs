//! PURE: the identification flight's script (`leeway fly --identify`, or a ground station's
//! `MAV_CMD_USER_1`): a bounded sequence of held setpoints that excites what
//! `leeway identify` fits from the flight's tlog — yaw-rate steps and doublets at the
//! mission's rate levels (each sign), surge steps, a climb step — flown inside a box around
//! where it started, and ending in a hold that says `identification done`.
//!
//! The legs ([`legs`]), each held for `hold_s` (by default the mission's decision period: the
//! stretch a plan holds a rate for, many times the yaw-rate lag of the SITL's or ArduPilot
//! Blimp's loop, so every held rate settles and its transient shows whole):
//!
//! 1. settle: 0 deg/s at `v_x0`;
//! 2. for each rate level `k = 1..m` (`m` the rate axis' cells of one sign, the level
//!    `hi·k/m` one way and `lo·k/m` the other: ±1, ±2, ±3 deg/s on the paper's axis):
//!    step up `+k` then 0, step down `−k` then 0, a doublet `+k`, `−k`, then 0;
//! 3. surge steps: 0 m/s, `v_x0`, 0 m/s (yaw rate 0);
//! 4. the climb step: `climb_m` above the cruise height and back, each held for `hold_s`
//!    plus the time the vehicle's `climb_mps` takes for it.
//!
//! The box: the script's [`Script::step`] predicts where the vehicle will be after the leg it
//! flies and a turn back (its ground velocity, wind included, held for the rest of the leg,
//! then half a turn's drift in the wind); a leg that would end outside the circle of
//! `radius_m` round the start or the mission's grid, less a turn's diameter, is cut short,
//! and the script turns back: it steers for the start at up to the top rate level, at
//! `v_x0`, until it heads for the start and the cut leg fits again, then flies that leg
//! afresh (a leg cut twice is skipped, and the end says how many were). A vehicle outside the circle anyway (a wind
//! stronger than it can fly against) ends the script in a hold that says so; so does a
//! script that has run twice its planned duration. Heights are the mission's: the cruise
//! height over the ground ahead, plus the climb step; the guidance's clearance guard judges
//! them as it judges a mission's, so the script never flies into the ground.

use crate::grid::Axis;
use crate::mission::Vehicle;

/// What the identification flight is asked to do (the daemon's config keys
/// `identify_radius_m`, `identify_hold_s`, `identify_climb_m`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifySettings {
    /// The box: the circle round the start the script keeps to, m.
    pub radius_m: f64,
    /// How long each leg holds its setpoint, s; `None`: the mission's decision period.
    pub hold_s: Option<f64>,
    /// The climb step above the cruise height, m; `None`: the mission's cruise height (the
    /// step doubles the height above the ground, within what the mission flies over hills).
    pub climb_m: Option<f64>,
}

/// The default box radius, m: half the paper's 200 m area, room for a level's seven legs
/// (140 m of track at 1 m/s) with two turns back.
pub const DEFAULT_RADIUS_M: f64 = 100.0;

impl Default for IdentifySettings {
    fn default() -> Self {
        IdentifySettings {
            radius_m: DEFAULT_RADIUS_M,
            hold_s: None,
            climb_m: None,
        }
    }
}

impl IdentifySettings {
    /// The hold of each leg for `vehicle`, s.
    pub fn hold_s(&self, vehicle: &Vehicle) -> f64 {
        self.hold_s.unwrap_or(vehicle.period_s)
    }

    /// The climb step for `vehicle`, m.
    pub fn climb_m(&self, vehicle: &Vehicle) -> f64 {
        self.climb_m.unwrap_or(vehicle.cruise_agl)
    }

    /// Whether the box can be flown with `vehicle` on `rate`: a radius of at least three
    /// turn radii at the top rate level (a turn back needs one, and the return ends at half
    /// the radius).
    pub fn check(&self, vehicle: &Vehicle, rate: &Axis) -> Result<(), String> {
        let turn = turn_radius_m(vehicle, rate);
        if self.radius_m.is_nan() || self.radius_m < 3.0 * turn {
            return Err(format!(
                "identify_radius_m {} m is less than three turn radii ({:.0} m at {} m/s and {} deg/s): a turn back needs room",
                self.radius_m,
                3.0 * turn,
                vehicle.v_x0,
                top_rate(rate)
            ));
        }
        if self.hold_s(vehicle) <= 0.0 || !self.hold_s(vehicle).is_finite() {
            return Err(format!(
                "identify_hold_s {} s must be a positive number",
                self.hold_s(vehicle)
            ));
        }
        if self.climb_m(vehicle) < 0.0 || !self.climb_m(vehicle).is_finite() {
            return Err(format!(
                "identify_climb_m {} m must be zero or more",
                self.climb_m(vehicle)
            ));
        }
        Ok(())
    }
}

/// The largest yaw rate of either sign on the rate axis, deg/s.
pub(crate) fn top_rate(rate: &Axis) -> f64 {
    rate.hi.abs().max(rate.lo.abs())
}

/// The radius of a turn at `v_x0` and the top rate level, m.
pub(crate) fn turn_radius_m(vehicle: &Vehicle, rate: &Axis) -> f64 {
    vehicle.v_x0 / top_rate(rate).to_radians()
}

/// What one leg holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// What the leg is for, as the ground station reads it when the leg is cut.
    pub what: &'static str,
    pub yaw_rate_deg_s: f64,
    pub surge_mps: f64,
    /// Height above the cruise height, m.
    pub above_cruise_m: f64,
    pub duration_s: f64,
}

/// The number of rate levels of each sign: the rate axis' cell centres of that sign (3 on
/// the paper's 7-cell ±3 deg/s axis), at least one.
pub fn level_count(rate: &Axis) -> usize {
    let pos = (0..rate.n).filter(|&i| rate.centre(i) > 1e-9).count();
    let neg = (0..rate.n).filter(|&i| rate.centre(i) < -1e-9).count();
    pos.max(neg).max(1)
}

/// The script's legs, in order (the module doc lists them).
pub fn legs(rate: &Axis, vehicle: &Vehicle, s: &IdentifySettings) -> Vec<Leg> {
    let hold = s.hold_s(vehicle);
    let v = vehicle.v_x0;
    let leg = |what, yaw_rate_deg_s, surge_mps, above_cruise_m, duration_s| Leg {
        what,
        yaw_rate_deg_s,
        surge_mps,
        above_cruise_m,
        duration_s,
    };
    let mut out = vec![leg("settle", 0.0, v, 0.0, hold)];
    let m = level_count(rate);
    for k in 1..=m {
        let f = k as f64 / m as f64;
        let (up, down) = (rate.hi.max(0.0) * f, rate.lo.min(0.0) * f);
        out.extend([
            leg("yaw step up", up, v, 0.0, hold),
            leg("yaw step back", 0.0, v, 0.0, hold),
            leg("yaw step down", down, v, 0.0, hold),
            leg("yaw step back", 0.0, v, 0.0, hold),
            leg("yaw doublet", up, v, 0.0, hold),
            leg("yaw doublet", down, v, 0.0, hold),
            leg("yaw doublet back", 0.0, v, 0.0, hold),
        ]);
    }
    let climb = s.climb_m(vehicle);
    let climb_hold = hold + climb / vehicle.climb_mps.max(1e-3);
    out.extend([
        leg("surge step down", 0.0, 0.0, 0.0, hold),
        leg("surge step up", 0.0, v, 0.0, hold),
        leg("surge step down", 0.0, 0.0, 0.0, hold),
        leg("climb step up", 0.0, v, climb, climb_hold),
        leg("climb step down", 0.0, v, 0.0, climb_hold),
    ]);
    out
}

/// The planned duration of `legs`, s (without turns back).
pub fn duration_s(legs: &[Leg]) -> f64 {
    legs.iter().map(|l| l.duration_s).sum()
}

/// How an identification flight ended (each a hold: the guidance commands the hold mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdentEnd {
    /// Every leg flown; `skipped` legs were cut twice by the box and not flown whole.
    Done { skipped: u8 },
    /// The vehicle was outside the box (this radius, m) anyway.
    LeftBox { radius_m: u16 },
    /// Twice the planned duration passed (turns back that did not get back).
    OutOfTime,
}

impl std::fmt::Display for IdentEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IdentEnd::Done { skipped: 0 } => f.write_str("identification done"),
            IdentEnd::Done { skipped } => {
                write!(f, "identification done, {skipped} legs skipped")
            }
            IdentEnd::LeftBox { radius_m } => {
                write!(f, "hold: identification left its {radius_m} m box")
            }
            IdentEnd::OutOfTime => f.write_str("hold: identification out of time"),
        }
    }
}

/// The setpoints to stream now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScriptSetpoint {
    pub yaw_rate_deg_s: f64,
    pub surge_mps: f64,
    /// Height above the cruise height, m.
    pub above_cruise_m: f64,
}

/// The script's answer at one instant.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Fly(ScriptSetpoint),
    End(IdentEnd),
}

/// Where the vehicle is, as the script sees it (the mission's frame: x north, y east).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    pub time_s: f64,
    pub x: f64,
    pub y: f64,
    pub yaw_rad: f64,
    /// Ground velocity, north and east, m/s.
    pub velocity_ne: [f64; 2],
    /// The wind the flight flies on (the air's velocity, towards), north and east, m/s.
    pub wind_ne: [f64; 2],
}

/// The area the mission's grid covers, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Area {
    pub x: [f64; 2],
    pub y: [f64; 2],
}

/// What a script flies: its legs in order, in a circle of `radius_m` round its start, named
/// `name` in what it tells the ground station.
#[derive(Debug, Clone, PartialEq)]
pub struct Flown {
    pub name: &'static str,
    pub legs: Vec<Leg>,
    pub radius_m: f64,
}

/// How strongly a turn back steers for the start: deg/s of yaw rate per degree of heading
/// error (saturating at the top rate level beyond a few degrees, so a turn back is mostly a
/// held top rate and then a held zero, as the legs are).
const RETURN_GAIN_PER_S: f64 = 0.5;
/// A turn back ends once the heading is within this of the start's bearing (and the leg to
/// fly fits the box), degrees.
const BACK_HEADING_DEG: f64 = 30.0;
/// Cuts a leg takes before it is skipped.
const CUTS_BEFORE_SKIP: u8 = 2;

/// The script flying: which leg, since when, and whether it is turning back.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    legs: Vec<Leg>,
    /// What the ground station's texts call the script (`identification`, `calibration`).
    name: &'static str,
    /// The box: the circle round the start the script keeps to, m.
    radius_m: f64,
    /// Where it started (the box's centre), m.
    centre: [f64; 2],
    /// Where a turn back steers for: the start, moved inside the grid by two turn diameters
    /// (at most to the grid's middle) where it lies nearer an edge, so that a start near an
    /// edge still has a home the legs fit round.
    home: [f64; 2],
    area: Area,
    /// The room a turn back needs besides the wind's drift: a turn's diameter, m.
    margin_m: f64,
    /// How long a turn back's half turn takes at the top rate level, s.
    half_turn_s: f64,
    top_rate_deg_s: f64,
    v_x0: f64,
    started_s: f64,
    leg: usize,
    leg_started_s: f64,
    /// Cuts of the leg being flown.
    cuts: u8,
    skipped: u8,
    returning: bool,
}

impl Script {
    /// The identification script from `seen` (its start, the box's centre).
    pub fn new(
        rate: &Axis,
        vehicle: &Vehicle,
        settings: IdentifySettings,
        area: Area,
        seen: &Seen,
    ) -> Self {
        let flown = Flown {
            name: "identification",
            legs: legs(rate, vehicle, &settings),
            radius_m: settings.radius_m,
        };
        Script::flying(flown, rate, vehicle, area, seen)
    }

    /// Any script of `flown`'s legs, in its box round `seen`: the same cuts, turns back and
    /// ends as the identification flight's.
    pub fn flying(flown: Flown, rate: &Axis, vehicle: &Vehicle, area: Area, seen: &Seen) -> Self {
        let margin_m = 2.0 * turn_radius_m(vehicle, rate);
        let inside = |v: f64, [lo, hi]: [f64; 2]| {
            let q = (2.0 * margin_m).min((hi - lo) / 2.0);
            if v.is_finite() {
                v.clamp(lo + q, hi - q)
            } else {
                (lo + hi) / 2.0
            }
        };
        Script {
            legs: flown.legs,
            name: flown.name,
            radius_m: flown.radius_m,
            centre: [seen.x, seen.y],
            home: [inside(seen.x, area.x), inside(seen.y, area.y)],
            area,
            margin_m,
            half_turn_s: 180.0 / top_rate(rate),
            top_rate_deg_s: top_rate(rate),
            v_x0: vehicle.v_x0,
            started_s: seen.time_s,
            leg: 0,
            leg_started_s: seen.time_s,
            cuts: 0,
            skipped: 0,
            returning: false,
        }
    }

    /// The leg flown now, and whether the script is turning back.
    pub fn leg(&self) -> (usize, bool) {
        (self.leg, self.returning)
    }

    /// The distance from `(x, y)` to where a turn back steers for (the start, or inside the
    /// grid from it), m.
    pub fn distance_home_m(&self, x: f64, y: f64) -> f64 {
        (x - self.home[0]).hypot(y - self.home[1])
    }

    /// The setpoint that steers for home as a turn back does (ends a script where it began).
    pub fn steer_home(&self, seen: &Seen) -> ScriptSetpoint {
        self.turn_back(seen).0
    }

    fn distance_to_start(&self, x: f64, y: f64) -> f64 {
        (x - self.centre[0]).hypot(y - self.centre[1])
    }

    /// Whether `(x, y)` is inside the box less `margin` (the circle and the grid).
    fn inside(&self, x: f64, y: f64, margin: f64) -> bool {
        let a = &self.area;
        self.distance_to_start(x, y) <= self.radius_m - margin
            && x >= a.x[0] + margin
            && x <= a.x[1] - margin
            && y >= a.y[0] + margin
            && y <= a.y[1] - margin
    }

    /// The setpoint at `seen`, and what to tell the ground station (a leg cut, a turn back
    /// ended). Time that goes back (a restart) is the vehicle checks' to judge: here it only
    /// holds the leg.
    pub fn step(&mut self, seen: &Seen) -> (Step, Option<String>) {
        let Seen {
            time_s: now, x, y, ..
        } = *seen;
        let planned = duration_s(&self.legs);
        if now - self.started_s > 2.0 * planned {
            return (Step::End(IdentEnd::OutOfTime), None);
        }
        if self.distance_to_start(x, y) > self.radius_m {
            let radius_m = self.radius_m.round().clamp(0.0, 65535.0) as u16;
            return (Step::End(IdentEnd::LeftBox { radius_m }), None);
        }
        let mut said = None;
        if self.returning {
            let (sp, err_deg) = self.turn_back(seen);
            let full = self.legs.get(self.leg).map_or(0.0, |l| l.duration_s);
            if err_deg.abs() <= BACK_HEADING_DEG && self.fits(seen, full) {
                self.returning = false;
                self.leg_started_s = now;
                said = Some(format!("{}: back, leg {} again", self.name, self.leg + 1));
            } else {
                return (Step::Fly(sp), None);
            }
        }
        // The legs done by now.
        while self.leg < self.legs.len()
            && now - self.leg_started_s >= self.legs[self.leg].duration_s
        {
            self.leg_started_s += self.legs[self.leg].duration_s;
            self.leg += 1;
            self.cuts = 0;
        }
        let Some(&leg) = self.legs.get(self.leg) else {
            return (
                Step::End(IdentEnd::Done {
                    skipped: self.skipped,
                }),
                said,
            );
        };
        let left = (leg.duration_s - (now - self.leg_started_s)).max(0.0);
        if !self.fits(seen, left) {
            self.cuts += 1;
            let n = self.leg + 1;
            let text = if self.cuts >= CUTS_BEFORE_SKIP {
                self.skipped = self.skipped.saturating_add(1);
                self.leg += 1;
                self.cuts = 0;
                format!("{}: leg {n} skipped, turning back", self.name)
            } else {
                format!("{}: leg {n} cut, turning back", self.name)
            };
            self.returning = true;
            return (Step::Fly(self.turn_back(seen).0), Some(text));
        }
        (
            Step::Fly(ScriptSetpoint {
                yaw_rate_deg_s: leg.yaw_rate_deg_s,
                surge_mps: leg.surge_mps,
                above_cruise_m: leg.above_cruise_m,
            }),
            said,
        )
    }

    /// Whether `left` more seconds of the ground velocity `seen` flies, and then a turn back
    /// (half a turn's drift in the wind, and a turn's diameter of room), stay in the box.
    fn fits(&self, seen: &Seen, left: f64) -> bool {
        let ([vn, ve], [wn, we]) = (seen.velocity_ne, seen.wind_ne);
        let t = self.half_turn_s;
        let (px, py) = (seen.x + vn * left + wn * t, seen.y + ve * left + we * t);
        px.is_finite() && py.is_finite() && self.inside(px, py, self.margin_m)
    }

    /// Steer for home (the start, or inside the grid from it) at `v_x0`, the yaw rate proportional to the heading error and
    /// saturating at the top rate level; and that error, degrees.
    fn turn_back(&self, seen: &Seen) -> (ScriptSetpoint, f64) {
        let bearing = (self.home[1] - seen.y).atan2(self.home[0] - seen.x);
        let err = (bearing - seen.yaw_rad).to_degrees();
        let err = (err + 540.0).rem_euclid(360.0) - 180.0;
        let r = (RETURN_GAIN_PER_S * err).clamp(-self.top_rate_deg_s, self.top_rate_deg_s);
        let sp = ScriptSetpoint {
            yaw_rate_deg_s: if r.is_finite() { r } else { 0.0 },
            surge_mps: self.v_x0,
            above_cruise_m: 0.0,
        };
        (sp, if err.is_finite() { err } else { 180.0 })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The paper's rate axis, ±3 deg/s in 7 levels (also the calibration manoeuvre's tests').
    pub(crate) fn rate() -> Axis {
        Axis::new(-3.0, 3.0, 7)
    }

    /// A 200 m square round the origin (also the calibration manoeuvre's tests').
    pub(crate) fn area() -> Area {
        Area {
            x: [-100.0, 100.0],
            y: [-100.0, 100.0],
        }
    }

    #[test]
    fn the_legs_are_the_documented_order_and_levels() {
        let v = Vehicle::PAPER;
        let l = legs(&rate(), &v, &IdentifySettings::default());
        assert_eq!(level_count(&rate()), 3);
        assert_eq!(l.len(), 1 + 3 * 7 + 5);
        let rates: Vec<f64> = l.iter().map(|l| l.yaw_rate_deg_s).collect();
        let level = |k: f64| [k, 0.0, -k, 0.0, k, -k, 0.0];
        let mut want = vec![0.0];
        for k in [1.0, 2.0, 3.0] {
            want.extend(level(k));
        }
        want.extend([0.0; 5]);
        for (got, want) in rates.iter().zip(&want) {
            assert!((got - want).abs() < 1e-12, "{rates:?}");
        }
        let surges: Vec<f64> = l[22..].iter().map(|l| l.surge_mps).collect();
        assert_eq!(surges, [0.0, 1.0, 0.0, 1.0, 1.0]);
        let climbs: Vec<f64> = l.iter().map(|l| l.above_cruise_m).collect();
        assert_eq!(climbs[25], 5.0, "the climb step is the cruise height");
        assert!(climbs.iter().enumerate().all(|(i, &c)| c == 0.0 || i == 25));
        // Every leg holds the period (20 s); the climb legs also the climb's 20 s.
        assert!(l[..25].iter().all(|l| l.duration_s == 20.0));
        assert!(l[25..].iter().all(|l| l.duration_s == 40.0));
        assert_eq!(duration_s(&l), 25.0 * 20.0 + 2.0 * 40.0);
        // An asymmetric axis: each sign at its own bound.
        let lop = legs(
            &Axis::new(-2.0, 4.0, 6),
            &v,
            &IdentifySettings {
                hold_s: Some(8.0),
                ..Default::default()
            },
        );
        assert!((lop.iter().map(|l| l.yaw_rate_deg_s).fold(0.0, f64::max) - 4.0).abs() < 1e-12);
        assert!((lop.iter().map(|l| l.yaw_rate_deg_s).fold(0.0, f64::min) + 2.0).abs() < 1e-12);
        assert_eq!(lop[1].duration_s, 8.0);
    }

    #[test]
    fn a_small_box_or_a_bad_hold_is_refused_naming_the_key() {
        let v = Vehicle::PAPER;
        let tiny = IdentifySettings {
            radius_m: 40.0,
            ..Default::default()
        };
        assert!(tiny
            .check(&v, &rate())
            .unwrap_err()
            .contains("identify_radius_m"));
        assert!(IdentifySettings::default().check(&v, &rate()).is_ok());
        let neg = IdentifySettings {
            hold_s: Some(-1.0),
            ..Default::default()
        };
        assert!(neg
            .check(&v, &rate())
            .unwrap_err()
            .contains("identify_hold_s"));
        let nan = IdentifySettings {
            climb_m: Some(f64::NAN),
            ..Default::default()
        };
        assert!(nan
            .check(&v, &rate())
            .unwrap_err()
            .contains("identify_climb_m"));
    }

    /// A kinematic airship: heading follows the commanded rate at once, surge along it plus
    /// the wind. Returns the largest distance from the start and the end.
    fn fly(wind: [f64; 2], s: IdentifySettings, limit_s: f64) -> (f64, Option<IdentEnd>, usize) {
        let v = Vehicle::PAPER;
        let dt = 0.5;
        let (mut x, mut y, mut yaw) = (0.0, 0.0, std::f64::consts::PI);
        let seen = |t, x, y, yaw, vel| Seen {
            time_s: t,
            x,
            y,
            yaw_rad: yaw,
            velocity_ne: vel,
            wind_ne: wind,
        };
        let mut script = Script::new(&rate(), &v, s, area(), &seen(10.0, x, y, yaw, wind));
        let mut far: f64 = 0.0;
        let mut vel = wind;
        let mut texts = 0;
        let mut t = 10.0;
        while t < limit_s {
            let (step, said) = script.step(&seen(t, x, y, yaw, vel));
            texts += usize::from(said.is_some());
            let sp = match step {
                Step::Fly(sp) => sp,
                Step::End(e) => return (far, Some(e), texts),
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
        (far, None, texts)
    }

    #[test]
    fn calm_air_flies_every_leg_inside_the_box() {
        let (far, end, turns) = fly([0.0, 0.0], IdentifySettings::default(), 5000.0);
        assert_eq!(end, Some(IdentEnd::Done { skipped: 0 }));
        assert!(far <= 100.0, "{far}");
        assert!(turns > 0, "the legs' track needs turns back in a 100 m box");
    }

    #[test]
    fn a_drift_is_turned_back_and_the_box_kept() {
        // The paper's 0.4 m/s north, and the same across.
        for wind in [[0.4, 0.0], [0.0, -0.4], [-0.3, 0.3]] {
            let (far, end, _) = fly(wind, IdentifySettings::default(), 5000.0);
            assert!(
                matches!(end, Some(IdentEnd::Done { .. })),
                "{wind:?}: {end:?}"
            );
            assert!(far <= 100.0, "{wind:?}: {far} m");
        }
    }

    #[test]
    fn a_wind_stronger_than_the_airship_ends_in_a_hold_that_says_so() {
        let (far, end, _) = fly([1.5, 0.0], IdentifySettings::default(), 5000.0);
        assert_eq!(end, Some(IdentEnd::LeftBox { radius_m: 100 }));
        assert!(far <= 100.0 + 1.5, "held at the edge: {far}");
        assert_eq!(
            IdentEnd::LeftBox { radius_m: 100 }.to_string(),
            "hold: identification left its 100 m box"
        );
    }

    #[test]
    fn a_start_at_the_grids_edge_turns_back_inside_it() {
        // ArduPilot Blimp's SITL mission: a 33 m x 30 m grid, home 3.75 m from its north edge,
        // 0.15 m/s; the kinematic airship starts heading south at the start.
        let v = Vehicle {
            v_x0: 0.15,
            cruise_agl: 2.0,
            ..Vehicle::PAPER
        };
        let area = Area {
            x: [-29.25, 3.75],
            y: [-15.75, 14.25],
        };
        let seen = |t, x: f64, y: f64, yaw: f64, vel| Seen {
            time_s: t,
            x,
            y,
            yaw_rad: yaw,
            velocity_ne: vel,
            wind_ne: [0.0, 0.0],
        };
        let s = IdentifySettings::default();
        let (mut x, mut y, mut yaw) = (0.0f64, 0.0f64, std::f64::consts::PI);
        let mut script = Script::new(&rate(), &v, s, area, &seen(0.0, x, y, yaw, [0.0; 2]));
        let (mut t, dt, mut vel) = (0.0, 0.5, [0.0; 2]);
        let end = loop {
            let (step, _) = script.step(&seen(t, x, y, yaw, vel));
            let sp = match step {
                Step::Fly(sp) => sp,
                Step::End(e) => break e,
            };
            yaw += sp.yaw_rate_deg_s.to_radians() * dt;
            vel = [sp.surge_mps * yaw.cos(), sp.surge_mps * yaw.sin()];
            x += vel[0] * dt;
            y += vel[1] * dt;
            assert!(
                (area.x[0]..=area.x[1]).contains(&x) && (area.y[0]..=area.y[1]).contains(&y),
                "left the grid at {t} s: ({x:.1}, {y:.1})"
            );
            t += dt;
        };
        assert!(matches!(end, IdentEnd::Done { .. }), "{end:?}");
    }

    #[test]
    fn the_script_is_bounded_in_time() {
        // A wind just under the airspeed: turns back crawl home; the script ends whatever.
        let s = IdentifySettings::default();
        let planned = duration_s(&legs(&rate(), &Vehicle::PAPER, &s));
        let (_, end, _) = fly([0.0, 0.95], s, 10.0 + 2.0 * planned + 10.0);
        assert!(end.is_some(), "ended within twice the plan");
    }

    #[test]
    fn the_ending_texts_fit_one_statustext() {
        for e in [
            IdentEnd::Done { skipped: 0 },
            IdentEnd::Done { skipped: 255 },
            IdentEnd::LeftBox { radius_m: u16::MAX },
            IdentEnd::OutOfTime,
        ] {
            assert!(e.to_string().len() <= 50, "{e}");
        }
        assert_eq!(
            IdentEnd::Done { skipped: 0 }.to_string(),
            "identification done"
        );
    }
}
