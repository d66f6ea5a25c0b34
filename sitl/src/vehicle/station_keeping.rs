//! PURE: the SITL autopilot's hold, as a flight controller's LOITER holds: keep station on the
//! point where the hold began, within the vehicle's authority, and know when the wind beats it.
//!
//! Our airship has no side force: it can only push along its heading and turn. So it holds a
//! point as a moored balloon's tug would, nose into the air it must fly through:
//! - the ground velocity wanted is towards the point, proportional to the distance
//!   ([`POSITION_GAIN_PER_S`]) and at most [`APPROACH_MPS`];
//! - the air velocity that gives it is that minus the wind (the wind the flight controller
//!   measures); the heading is turned towards it ([`HEADING_GAIN_PER_S`], at most
//!   [`YAW_RATE_MAX_RAD_S`]) and the surge airspeed is its size times the cosine of what is
//!   left to turn (nothing while facing away), at most the vehicle's top airspeed;
//! - the height is the point's.
//!
//! Close to the point in calm air ([`DEADBAND_MPS`] of air velocity wanted) it rests where it
//! is, heading kept. The gains are slow on purpose: the inner loops are (surge 0.05 m/s², yaw
//! 0.023 rad/s² on the default vehicle), and a faster outer loop would only wind them up.
//!
//! The wind beats the hold when it is stronger than the top airspeed
//! ([`crate::controller::FlightController::top_airspeed_mps`], from the parameter file's
//! thrust and drag): then no heading holds the point and the vehicle drifts downwind, nose
//! into the wind, losing as little as it can. Judged on the measured wind low-passed over
//! [`WIND_TAU_S`], with [`RECOVER_RATIO`] of hysteresis, so that one gust does not say so.

use super::plant::Setpoint;

/// Ground velocity wanted per metre from the point, 1/s.
pub const POSITION_GAIN_PER_S: f64 = 0.05;
/// The fastest ground velocity wanted towards the point, m/s.
pub const APPROACH_MPS: f64 = 0.3;
/// Yaw rate per radian of heading still to turn, 1/s.
pub const HEADING_GAIN_PER_S: f64 = 0.2;
/// The fastest turn the hold asks for, rad/s (about 6 °/s).
pub const YAW_RATE_MAX_RAD_S: f64 = 0.1;
/// Below this air velocity wanted, m/s, the vehicle rests (no turning to chase centimetres).
pub const DEADBAND_MPS: f64 = 0.03;
/// Low-pass of the measured wind for judging whether it beats the hold, s.
pub const WIND_TAU_S: f64 = 5.0;
/// The wind beaten again once its filtered speed is below this share of the top airspeed.
pub const RECOVER_RATIO: f64 = 0.9;

/// What the hold says when it changes its mind about the wind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HoldNews {
    /// The (filtered) wind, m/s, is stronger than the top airspeed, m/s: drifting.
    Beaten { wind_mps: f64, top_mps: f64 },
    /// The wind is within the authority again: keeping station.
    Holding,
}

impl HoldNews {
    /// The STATUSTEXT (at most 50 characters).
    pub fn text(&self) -> String {
        match self {
            HoldNews::Beaten { wind_mps, top_mps } => {
                format!("hold: wind {wind_mps:.1} m/s beats {top_mps:.1} m/s: drifting")
            }
            HoldNews::Holding => "hold: keeping station again".to_string(),
        }
    }
}

/// A hold on one point.
#[derive(Debug, Clone, PartialEq)]
pub struct StationKeeping {
    /// The point held, local NED (the plant's frame), m.
    pub point: [f64; 3],
    /// The top airspeed, m/s.
    pub top_mps: f64,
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

impl StationKeeping {
    /// Hold `point` with at most `top_mps` of airspeed.
    pub fn new(point: [f64; 3], top_mps: f64) -> StationKeeping {
        StationKeeping {
            point,
            top_mps,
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
        let w = match (self.wind, seen.wind_ne.iter().all(|v| v.is_finite())) {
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
        let speed = w[0].hypot(w[1]);
        let news = if !self.beaten && speed > self.top_mps {
            self.beaten = true;
            Some(HoldNews::Beaten {
                wind_mps: speed,
                top_mps: self.top_mps,
            })
        } else if self.beaten && speed < RECOVER_RATIO * self.top_mps {
            self.beaten = false;
            Some(HoldNews::Holding)
        } else {
            None
        };
        // Steer on the wind measured now (the filter is for the verdict only).
        let wind = if seen.wind_ne.iter().all(|v| v.is_finite()) {
            seen.wind_ne
        } else {
            w
        };
        let p = seen.position_ned;
        let e = [self.point[0] - p[0], self.point[1] - p[1]];
        let dist = e[0].hypot(e[1]);
        let want = (POSITION_GAIN_PER_S * dist).min(APPROACH_MPS);
        let ground = if dist > 0.0 {
            [e[0] / dist * want, e[1] / dist * want]
        } else {
            [0.0, 0.0]
        };
        let air = [ground[0] - wind[0], ground[1] - wind[1]];
        let air_speed = air[0].hypot(air[1]);
        let (surge, yaw_rate) = if air_speed < DEADBAND_MPS {
            (0.0, 0.0)
        } else {
            let left = wrap_pi(air[1].atan2(air[0]) - seen.yaw);
            let rate = (HEADING_GAIN_PER_S * left).clamp(-YAW_RATE_MAX_RAD_S, YAW_RATE_MAX_RAD_S);
            ((air_speed * left.cos()).clamp(0.0, self.top_mps), rate)
        };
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

    fn seen(x: f64, y: f64, yaw: f64, wind: [f64; 2]) -> Seen {
        Seen {
            position_ned: [x, y, -10.0],
            yaw,
            wind_ne: wind,
        }
    }

    #[test]
    fn on_the_point_in_calm_air_it_rests_at_the_points_height() {
        let mut h = StationKeeping::new([0.0, 0.0, -12.0], 1.2);
        let (t, news) = h.targets(&seen(0.0, 0.0, 1.0, [0.0, 0.0]), 0.01);
        assert_eq!(
            (t.surge_mps, t.yaw_rate_rad_s, t.z_ned_m),
            (0.0, 0.0, -12.0)
        );
        assert_eq!(news, None);
    }

    #[test]
    fn in_a_wind_it_faces_the_wind_and_flies_its_speed() {
        // 0.4 m/s towards north: the air must be flown south; on the point, facing south.
        let mut h = StationKeeping::new([0.0, 0.0, -10.0], 1.2);
        let (t, _) = h.targets(&seen(0.0, 0.0, std::f64::consts::PI, [0.4, 0.0]), 0.01);
        assert!(
            (t.surge_mps - 0.4).abs() < 1e-12 && t.yaw_rate_rad_s.abs() < 1e-12,
            "{t:?}"
        );
        // Blown 4 m north of it: 0.2 m/s more towards the point.
        let (t, _) = h.targets(&seen(4.0, 0.0, std::f64::consts::PI, [0.4, 0.0]), 0.01);
        assert!((t.surge_mps - 0.6).abs() < 1e-12, "{t:?}");
        // Heading 0.5 rad instead: turn right towards south (positive rate, capped); facing
        // away (north) exactly: no surge until turned.
        let (t, _) = h.targets(&seen(0.0, 0.0, 0.5, [0.4, 0.0]), 0.01);
        assert_eq!(t.yaw_rate_rad_s, YAW_RATE_MAX_RAD_S);
        let (t, _) = h.targets(&seen(0.0, 0.0, 0.0, [0.4, 0.0]), 0.01);
        assert_eq!(t.surge_mps, 0.0);
    }

    #[test]
    fn far_from_it_the_approach_is_capped_and_the_airspeed_is_the_authority() {
        let mut h = StationKeeping::new([0.0, 0.0, -10.0], 1.0);
        // 100 m south of the point, facing north, calm: the capped approach speed.
        let (t, _) = h.targets(&seen(-100.0, 0.0, 0.0, [0.0, 0.0]), 0.01);
        assert!((t.surge_mps - APPROACH_MPS).abs() < 1e-12, "{t:?}");
        // Into a 1.5 m/s wind: no more than the top airspeed.
        let mut h = StationKeeping::new([0.0, 0.0, -10.0], 1.0);
        let (t, _) = h.targets(&seen(-100.0, 0.0, 0.0, [-1.5, 0.0]), 0.01);
        assert_eq!(t.surge_mps, 1.0);
    }

    #[test]
    fn a_wind_stronger_than_the_top_airspeed_is_said_once_and_its_end_too() {
        let mut h = StationKeeping::new([0.0, 0.0, -10.0], 1.0);
        let mut said = Vec::new();
        let step = |h: &mut StationKeeping, w: f64, n: usize, said: &mut Vec<HoldNews>| {
            for _ in 0..n {
                if let (_, Some(news)) = h.targets(&seen(0.0, 0.0, 0.0, [w, 0.0]), 0.1) {
                    said.push(news);
                }
            }
        };
        // Calm at first, then a gust of one second above the authority: not said.
        step(&mut h, 0.0, 10, &mut said);
        step(&mut h, 1.5, 10, &mut said);
        assert!(said.is_empty() && !h.beaten(), "{said:?}");
        // A steady 1.3 m/s: said once, with the filtered wind.
        step(&mut h, 1.3, 600, &mut said);
        assert_eq!(said.len(), 1, "{said:?}");
        let HoldNews::Beaten { wind_mps, top_mps } = said[0] else {
            panic!("{said:?}")
        };
        assert!(wind_mps > 1.0 && wind_mps <= 1.3 && top_mps == 1.0);
        assert!(said[0].text().len() <= 50, "{}", said[0].text());
        // Down to 0.95: still beaten (hysteresis); to 0.5: holding again, said once.
        step(&mut h, 0.95, 600, &mut said);
        assert_eq!(said.len(), 1);
        step(&mut h, 0.5, 600, &mut said);
        assert_eq!(said, vec![said[0], HoldNews::Holding]);
        // A NaN wind report changes nothing.
        let (t, news) = h.targets(&seen(0.0, 0.0, 0.0, [f64::NAN, 0.0]), 0.1);
        assert!(t.surge_mps.is_finite() && t.yaw_rate_rad_s.is_finite() && news.is_none());
    }
}
