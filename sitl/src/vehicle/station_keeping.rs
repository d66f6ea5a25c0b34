//! PURE: the SITL autopilot's hold, as a flight controller's LOITER holds: the point where the
//! hold began and the heading it had then, within the vehicle's authority, and knowing when
//! the wind beats it.
//!
//! ArduPilot Blimp's LOITER (`Blimp/mode_loiter.cpp`, `ModeLoiter::init` and `::run`) takes
//! `target_pos` and `target_yaw` from where the vehicle is when the mode starts, turns the
//! position error into a ground velocity (its position PID, limited to `MAX_VEL_XY`), rotates
//! it into the body frame and flies it with its fins forward and right, and holds the yaw on
//! its own loop. This does the same on our airship, which has no side force: it can push along
//! its heading only (forward, or backward on reversed thrust) and turn. So:
//! - the heading is held where the hold began ([`HEADING_GAIN_PER_S`], at most
//!   [`YAW_RATE_MAX_RAD_S`]): a pilot who holds the airship finds it pointing where it was, and
//!   a flight resumed from the hold starts from the heading it left;
//! - the ground velocity wanted is towards the point, proportional to the distance
//!   ([`POSITION_GAIN_PER_S`]) and at most [`APPROACH_MPS`]; its part along the heading, minus
//!   the wind along the heading (the wind the flight controller measures), is the surge
//!   airspeed, within the thrusters' steady airspeeds forward and backward
//!   ([`SurgeAuthority`], from the parameter file's thrust and drag); its part across the
//!   heading has no actuator, as Blimp's `right` output would have none;
//! - the height is the point's.
//!
//! The wind beats the hold when the part of it the hold cannot fly against is more than
//! [`DRIFT_MPS`]: along the heading, whatever exceeds the authority that way; across it, all of
//! it. Judged on the measured wind low-passed over [`WIND_TAU_S`], with [`RECOVER_RATIO`] of
//! hysteresis, so that one gust does not say so. The gains are slow on purpose: the inner loops
//! are (surge 0.05 m/s², yaw 0.023 rad/s² on the default vehicle), and a faster outer loop
//! would only wind them up.

use super::plant::{Setpoint, SurgeAuthority};

/// Ground velocity wanted per metre from the point, 1/s.
pub const POSITION_GAIN_PER_S: f64 = 0.05;
/// The fastest ground velocity wanted towards the point, m/s.
pub const APPROACH_MPS: f64 = 0.3;
/// Yaw rate per radian of heading still to turn, 1/s.
pub const HEADING_GAIN_PER_S: f64 = 0.2;
/// The fastest turn the hold asks for, rad/s (about 6 °/s).
pub const YAW_RATE_MAX_RAD_S: f64 = 0.1;
/// The wind the hold cannot fly against, m/s, above which it says it is beaten: 0.1 m/s
/// carries the vehicle a 10 m cell in under two minutes.
pub const DRIFT_MPS: f64 = 0.1;
/// Low-pass of the measured wind for judging whether it beats the hold, s.
pub const WIND_TAU_S: f64 = 5.0;
/// The wind beaten again once what it leaves uncountered is below this share of [`DRIFT_MPS`].
pub const RECOVER_RATIO: f64 = 0.5;

/// What the hold says when it changes its mind about the wind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HoldNews {
    /// The (filtered) wind leaves `drift_mps` m/s the hold cannot fly against: drifting.
    Beaten { drift_mps: f64 },
    /// The wind is within the authority again: keeping station.
    Holding,
}

impl HoldNews {
    /// The STATUSTEXT (at most 50 characters).
    pub fn text(&self) -> String {
        match self {
            HoldNews::Beaten { drift_mps } => {
                format!("hold: wind beats it, drifting {drift_mps:.2} m/s")
            }
            HoldNews::Holding => "hold: keeping station again".to_string(),
        }
    }
}

/// A hold on one point and one heading.
#[derive(Debug, Clone, PartialEq)]
pub struct StationKeeping {
    /// The point held, local NED (the plant's frame), m.
    pub point: [f64; 3],
    /// The heading held, rad.
    pub yaw: f64,
    /// What the thrusters can fly along the heading.
    pub authority: SurgeAuthority,
    wind: Option<[f64; 2]>,
    beaten: bool,
}

/// The vehicle as the hold sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// Position, local NED, m.
    pub position_ned: [f64; 3],
    /// Heading, rad.
    pub yaw: f64,
    /// The measured wind (the air's velocity), north and east, m/s.
    pub wind_ne: [f64; 2],
}

fn wrap_pi(a: f64) -> f64 {
    let t = (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI);
    t - std::f64::consts::PI
}

/// The part of `wind` (north, east, m/s) a vehicle heading `yaw` with `authority` cannot fly
/// against, m/s: along the heading what exceeds the authority, across it all of it.
pub fn uncountered_mps(wind: [f64; 2], yaw: f64, authority: &SurgeAuthority) -> f64 {
    let (s, c) = yaw.sin_cos();
    let along = wind[0] * c + wind[1] * s;
    let across = -wind[0] * s + wind[1] * c;
    // A wind from behind (along > 0) is flown against backwards, a head wind forwards.
    let excess = (along - authority.reverse_mps)
        .max(-along - authority.forward_mps)
        .max(0.0);
    excess.hypot(across)
}

impl StationKeeping {
    /// Hold `point` and heading `yaw` within `authority`.
    pub fn new(point: [f64; 3], yaw: f64, authority: SurgeAuthority) -> StationKeeping {
        StationKeeping {
            point,
            yaw,
            authority,
            wind: None,
            beaten: false,
        }
    }

    /// Whether the wind beats the hold now.
    pub fn beaten(&self) -> bool {
        self.beaten
    }

    /// The targets for this step of `dt` seconds, and news when the hold changes its mind
    /// about the wind. A non-finite wind report is ignored (the filter keeps its last).
    pub fn targets(&mut self, seen: &Seen, dt: f64) -> (Setpoint, Option<HoldNews>) {
        let finite = seen.wind_ne.iter().all(|v| v.is_finite());
        let w = match (self.wind, finite) {
            (Some(w), true) => {
                let k = (dt / WIND_TAU_S).min(1.0);
                [
                    w[0] + (seen.wind_ne[0] - w[0]) * k,
                    w[1] + (seen.wind_ne[1] - w[1]) * k,
                ]
            }
            (Some(w), false) => w,
            (None, true) => seen.wind_ne,
            (None, false) => [0.0, 0.0],
        };
        self.wind = Some(w);
        let drift = uncountered_mps(w, self.yaw, &self.authority);
        let news = if !self.beaten && drift > DRIFT_MPS {
            self.beaten = true;
            Some(HoldNews::Beaten { drift_mps: drift })
        } else if self.beaten && drift < RECOVER_RATIO * DRIFT_MPS {
            self.beaten = false;
            Some(HoldNews::Holding)
        } else {
            None
        };
        // Steer on the wind measured now (the filter is for the verdict only).
        let wind = if finite { seen.wind_ne } else { w };
        let p = seen.position_ned;
        let e = [self.point[0] - p[0], self.point[1] - p[1]];
        let dist = e[0].hypot(e[1]);
        let want = (POSITION_GAIN_PER_S * dist).min(APPROACH_MPS);
        let ground = if dist > 0.0 {
            [e[0] / dist * want, e[1] / dist * want]
        } else {
            [0.0, 0.0]
        };
        let (s, c) = seen.yaw.sin_cos();
        let air_along = (ground[0] - wind[0]) * c + (ground[1] - wind[1]) * s;
        let surge = air_along.clamp(-self.authority.reverse_mps, self.authority.forward_mps);
        let left = wrap_pi(self.yaw - seen.yaw);
        let yaw_rate = (HEADING_GAIN_PER_S * left).clamp(-YAW_RATE_MAX_RAD_S, YAW_RATE_MAX_RAD_S);
        (
            Setpoint {
                surge_mps: surge,
                yaw_rate_rad_s: yaw_rate,
                z_ned_m: self.point[2],
            },
            news,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    const AUTH: SurgeAuthority = SurgeAuthority {
        forward_mps: 1.2,
        reverse_mps: 0.6,
    };

    fn seen(x: f64, y: f64, yaw: f64, wind: [f64; 2]) -> Seen {
        Seen {
            position_ned: [x, y, -10.0],
            yaw,
            wind_ne: wind,
        }
    }

    #[test]
    fn on_the_point_in_calm_air_it_rests_at_the_points_height_and_heading() {
        let mut h = StationKeeping::new([0.0, 0.0, -12.0], 1.0, AUTH);
        let (t, news) = h.targets(&seen(0.0, 0.0, 1.0, [0.0, 0.0]), 0.01);
        assert_eq!(
            (t.surge_mps, t.yaw_rate_rad_s, t.z_ned_m),
            (0.0, 0.0, -12.0)
        );
        assert_eq!(news, None);
    }

    #[test]
    fn it_flies_against_the_wind_along_its_heading_and_towards_the_point() {
        // Heading south, a 0.4 m/s wind towards north (a head wind): 0.4 m/s of airspeed.
        let mut h = StationKeeping::new([0.0, 0.0, -10.0], PI, AUTH);
        let (t, _) = h.targets(&seen(0.0, 0.0, PI, [0.4, 0.0]), 0.01);
        assert!(
            (t.surge_mps - 0.4).abs() < 1e-12 && t.yaw_rate_rad_s.abs() < 1e-12,
            "{t:?}"
        );
        // Blown 4 m north of it: 0.2 m/s more towards the point.
        let (t, _) = h.targets(&seen(4.0, 0.0, PI, [0.4, 0.0]), 0.01);
        assert!((t.surge_mps - 0.6).abs() < 1e-12, "{t:?}");
        // 4 m south of it in calm air: backwards, 0.2 m/s.
        let (t, _) = h.targets(&seen(-4.0, 0.0, PI, [0.0, 0.0]), 0.01);
        assert!((t.surge_mps + 0.2).abs() < 1e-12, "{t:?}");
        // A 0.4 m/s tail wind (towards south) is flown against backwards.
        let (t, _) = h.targets(&seen(0.0, 0.0, PI, [-0.4, 0.0]), 0.01);
        assert!((t.surge_mps + 0.4).abs() < 1e-12, "{t:?}");
    }

    #[test]
    fn it_keeps_the_heading_it_began_with_whatever_the_wind() {
        // Held heading east; turned 0.5 rad left of it by a gust: back right, capped; a cross
        // wind does not turn it.
        let mut h = StationKeeping::new([0.0, 0.0, -10.0], FRAC_PI_2, AUTH);
        let (t, _) = h.targets(&seen(0.0, 0.0, FRAC_PI_2 - 0.5, [0.5, 0.0]), 0.01);
        assert_eq!(t.yaw_rate_rad_s, YAW_RATE_MAX_RAD_S);
        let (t, _) = h.targets(&seen(0.0, 0.0, FRAC_PI_2 + 0.2, [0.5, 0.0]), 0.01);
        assert!(
            (t.yaw_rate_rad_s + HEADING_GAIN_PER_S * 0.2).abs() < 1e-12,
            "{t:?}"
        );
        // Across the heading there is nothing to push with: no surge for a pure cross wind.
        let (t, _) = h.targets(&seen(0.0, 0.0, FRAC_PI_2, [0.5, 0.0]), 0.01);
        assert!(t.surge_mps.abs() < 1e-12, "{t:?}");
        // Across the wrap: held at 179 deg, at -179 deg: turn 2 deg back left (negative).
        let mut h = StationKeeping::new([0.0; 3], 179f64.to_radians(), AUTH);
        let (t, _) = h.targets(&seen(0.0, 0.0, -179f64.to_radians(), [0.0; 2]), 0.01);
        assert!(
            (t.yaw_rate_rad_s + HEADING_GAIN_PER_S * 2f64.to_radians()).abs() < 1e-12,
            "{t:?}"
        );
    }

    #[test]
    fn far_from_it_the_approach_is_capped_and_the_airspeed_is_the_authority() {
        let mut h = StationKeeping::new([0.0, 0.0, -10.0], 0.0, AUTH);
        // 100 m south of the point, facing north, calm: the capped approach speed.
        let (t, _) = h.targets(&seen(-100.0, 0.0, 0.0, [0.0, 0.0]), 0.01);
        assert!((t.surge_mps - APPROACH_MPS).abs() < 1e-12, "{t:?}");
        // Into a 1.5 m/s head wind: no more than the forward authority; with 1.5 m/s from
        // behind, no more than the reverse one.
        let (t, _) = h.targets(&seen(-100.0, 0.0, 0.0, [-1.5, 0.0]), 0.01);
        assert_eq!(t.surge_mps, AUTH.forward_mps);
        let (t, _) = h.targets(&seen(100.0, 0.0, 0.0, [1.5, 0.0]), 0.01);
        assert_eq!(t.surge_mps, -AUTH.reverse_mps);
    }

    #[test]
    fn what_the_wind_leaves_uncountered_is_the_excess_along_and_all_across() {
        let north = 0.0;
        assert_eq!(uncountered_mps([-1.0, 0.0], north, &AUTH), 0.0);
        assert!((uncountered_mps([-1.5, 0.0], north, &AUTH) - 0.3).abs() < 1e-12);
        assert!((uncountered_mps([0.8, 0.0], north, &AUTH) - 0.2).abs() < 1e-12);
        assert!((uncountered_mps([0.0, 0.3], north, &AUTH) - 0.3).abs() < 1e-12);
        let both = uncountered_mps([-1.5, 0.4], north, &AUTH);
        assert!((both - 0.5).abs() < 1e-12, "{both}");
    }

    #[test]
    fn a_wind_it_cannot_fly_against_is_said_once_and_its_end_too() {
        let mut h = StationKeeping::new([0.0, 0.0, -10.0], 0.0, AUTH);
        let mut said = Vec::new();
        let step = |h: &mut StationKeeping, w: f64, n: usize, said: &mut Vec<HoldNews>| {
            for _ in 0..n {
                if let (_, Some(news)) = h.targets(&seen(0.0, 0.0, 0.0, [w, 0.0]), 0.1) {
                    said.push(news);
                }
            }
        };
        // Calm at first, then a one-second gust from behind beyond the reverse authority:
        // not said.
        step(&mut h, 0.0, 10, &mut said);
        step(&mut h, 1.5, 10, &mut said);
        assert!(said.is_empty() && !h.beaten(), "{said:?}");
        // A steady 0.9 m/s from behind: said once, with the filtered excess.
        step(&mut h, 0.9, 600, &mut said);
        assert_eq!(said.len(), 1, "{said:?}");
        let HoldNews::Beaten { drift_mps } = said[0] else {
            panic!("{said:?}")
        };
        assert!(
            drift_mps > DRIFT_MPS && drift_mps <= 0.3 + 1e-9,
            "{drift_mps}"
        );
        assert!(said[0].text().len() <= 50, "{}", said[0].text());
        // Down to 0.68 (0.08 uncountered): still beaten (hysteresis); to 0.5: holding again,
        // said once.
        step(&mut h, 0.68, 600, &mut said);
        assert_eq!(said.len(), 1);
        step(&mut h, 0.5, 600, &mut said);
        assert_eq!(said, vec![said[0], HoldNews::Holding]);
        // A NaN wind report changes nothing.
        let (t, news) = h.targets(&seen(0.0, 0.0, 0.0, [f64::NAN, 0.0]), 0.1);
        assert!(t.surge_mps.is_finite() && t.yaw_rate_rad_s.is_finite() && news.is_none());
    }
}
