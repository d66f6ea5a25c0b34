//! The `leeway` profile's wind when the flight controller reports none (no `WIND_COV`, no
//! `WIND`): the companion's own estimate ([`crate::wind::estimate`]) from the ground
//! velocity, the heading and the airspeed surge our setpoints hold; until it has one, the
//! policy's designated wind.
//!
//! Which it is, is decided once per run: a flight controller that reports any wind within
//! [`GRACE_S`] of vehicle time after its first position report is a measuring one, and its
//! telemetry is never touched (its staleness checks stay as they are); one that has not is
//! flown on the companion's wind for the rest of the run (a wind report arriving later
//! still wins over it). The daemon folds every telemetry message into one state and hands it
//! back to the wire, so the wind this wire put in is in the next state it sees: it remembers
//! what it put in and tells it from a measurement by that.

use crate::link::telemetry::VehicleState;
use crate::wind::estimate::{CompanionWind, Settings};

/// Vehicle time after the first position report within which a measuring flight controller
/// has reported a wind, s (its streams run at the setpoint rate, 10 Hz: 20 reports).
pub const GRACE_S: f64 = 2.0;

/// The estimator fed from the telemetry, and what went out.
#[derive(Debug, Clone)]
pub struct Companion {
    estimator: CompanionWind,
    /// The surge our setpoints hold (none before the first, or after the flight).
    surge: Option<f64>,
    /// Vehicle time of the last position fed, s.
    fed_s: f64,
    /// The wind this wire last put into the state.
    injected: Option<[f64; 2]>,
    /// Vehicle time of the first position report.
    first_position_s: Option<f64>,
    /// Decided: `Some(true)` the FC measures the wind, `Some(false)` it does not.
    fc_measures: Option<bool>,
    /// The estimate's readiness has been announced.
    announced: bool,
}

impl Default for Companion {
    fn default() -> Self {
        Companion {
            estimator: CompanionWind::new(Settings::default()),
            surge: None,
            fed_s: f64::NEG_INFINITY,
            injected: None,
            first_position_s: None,
            fc_measures: None,
            announced: false,
        }
    }
}

impl Companion {
    /// Whether `st` carries a wind the flight controller measured (not ours).
    pub fn measured(&self, st: &VehicleState) -> bool {
        st.wind_from_cov() || (st.wind_ne.is_some() && st.wind_ne != self.injected)
    }

    /// Whether the companion's wind is flown (the FC reported none in its grace time).
    pub fn active(&self) -> bool {
        self.fc_measures == Some(false)
    }

    /// Whether the estimate is ready.
    pub fn ready(&self) -> bool {
        self.estimator.estimate().is_some()
    }

    /// Whether the estimate has just become the wind flown (once per run).
    pub fn newly_ready(&mut self, st: &VehicleState) -> bool {
        let now = self.active() && !self.measured(st) && self.ready() && !self.announced;
        self.announced |= now;
        now
    }

    /// The surge being held from now (`None`: not flying).
    pub fn hold_surge(&mut self, surge: Option<f64>) {
        self.surge = surge;
    }

    /// The telemetry with the companion's wind in it (unchanged when the FC measures one):
    /// the estimate once ready, else `designated(x, y)`.
    pub fn state(
        &mut self,
        st: &VehicleState,
        designated: impl Fn(f64, f64) -> [f64; 2],
    ) -> VehicleState {
        if self.measured(st) {
            self.injected = None;
            if self.fc_measures.is_none() {
                self.fc_measures = Some(true);
            }
            return *st;
        }
        if self.first_position_s.is_none() {
            self.first_position_s = st.position_time_s;
        }
        if self.fc_measures.is_none() {
            match (self.first_position_s, st.time_s) {
                (Some(t0), Some(t)) if t - t0 >= GRACE_S => self.fc_measures = Some(false),
                _ => return *st,
            }
        }
        if self.fc_measures == Some(true) {
            return *st;
        }
        if let (Some(t), Some(v), Some(yaw), Some(r), Some(surge)) = (
            st.position_time_s,
            st.velocity_ned,
            st.yaw_rad,
            st.yaw_rate_rad_s,
            self.surge,
        ) {
            if t > self.fed_s {
                self.fed_s = t;
                self.estimator.observe(t, [v[0], v[1]], yaw, r, surge);
            }
        }
        let wind = match (self.estimator.estimate(), st.position_ned) {
            (Some(e), _) => Some(e.wind_ne),
            (None, Some([x, y, _])) => Some(designated(x, y)),
            (None, None) => None,
        };
        let mut s = *st;
        if wind.is_some() {
            s.wind_ne = wind;
            s.wind_time_s = s.time_s;
        }
        self.injected = s.wind_ne;
        s
    }
}

#[cfg(test)]
mod tests {
    use super::super::{WindSource, Wire};
    use super::*;
    use crate::link::dialect::*;

    /// Telemetry at vehicle time `ms`: flying south (yaw π) at 1 m/s airspeed in a 0.4 m/s
    /// wind towards north: 0.6 m/s over ground, south.
    fn at(st: &mut VehicleState, ms: u32) {
        st.apply(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: ms,
            x: 50.0,
            y: 5.0,
            z: -10.0,
            vx: -0.6,
            ..Default::default()
        }));
        st.apply(&MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            yaw: std::f32::consts::PI,
            ..Default::default()
        }));
    }

    #[test]
    fn a_silent_fc_is_flown_on_the_designated_wind_then_on_the_estimate() {
        let mut w = Wire::Leeway(Companion::default());
        let mut st = VehicleState::default();
        let designated = |_: f64, _: f64| [0.1, 0.0];
        let sp = crate::link::setpoint::BodySetpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: -10.0,
        };
        let mut announced = Vec::new();
        for k in 0..300u32 {
            at(&mut st, 40_000 + 100 * k);
            st = w.state(&st, designated);
            if k < 20 {
                assert_eq!(st.wind_ne, None, "{k}: within the grace time, untouched");
                assert_eq!(w.wind_source(&st), None);
            }
            for s in w.setpoint(&sp, 40_000 + 100 * k, &st, (1, 1)) {
                if let super::super::Sent::Gcs(MavMessage::STATUSTEXT(t)) = s {
                    announced.push((k, t.text.to_str().unwrap().to_string()));
                }
            }
            if k == 25 {
                assert_eq!(st.wind_ne, Some([0.1, 0.0]), "designated until ready");
                assert_eq!(w.wind_source(&st), Some(WindSource::Designated));
            }
        }
        let wind = st.wind_ne.unwrap();
        assert!(
            (wind[0] - 0.4).abs() < 1e-6 && wind[1].abs() < 1e-6,
            "{wind:?}"
        );
        assert_eq!(w.wind_source(&st), Some(WindSource::Estimate));
        assert_eq!(announced.len(), 1, "{announced:?}");
        assert_eq!(announced[0].1, "leeway: wind source: estimate");
        // A wind report arriving later wins.
        st.apply(&MavMessage::WIND_COV(WIND_COV_DATA {
            wind_x: 0.3,
            ..Default::default()
        }));
        let seen = w.state(&st, designated);
        assert_eq!(seen.wind_ne, Some([0.3f32 as f64, 0.0]));
        assert_eq!(w.wind_source(&seen), Some(WindSource::WindCov));
    }

    #[test]
    fn a_measuring_fc_is_never_touched() {
        let mut c = Companion::default();
        let mut st = VehicleState::default();
        at(&mut st, 40_000);
        st.apply(&MavMessage::WIND(WIND_DATA {
            direction: 180.0,
            speed: 0.4,
            speed_z: 0.0,
        }));
        let w0 = st.wind_ne;
        for k in 1..100u32 {
            at(&mut st, 40_000 + 100 * k);
            c.hold_surge(Some(1.0));
            st = c.state(&st, |_, _| [9.0, 9.0]);
            assert_eq!(st.wind_ne, w0, "{k}");
        }
        assert!(!c.active());
    }
}
