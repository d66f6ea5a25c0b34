//! PURE: what a careful pilot does when the vehicle's telemetry misbehaves while we fly it.
//!
//! | the vehicle                                   | the daemon                                   |
//! |-----------------------------------------------|----------------------------------------------|
//! | restarts (its clock goes back > 1 s)          | stands down: its frame and estimator restarted |
//! | reports an unknown (NaN) position             | stands down: no position, no decision        |
//! | keeps moving on a stalled clock               | stands down after [`STALL_POSITIONS`] reports |
//! | jumps its clock ahead (> 10 s)                | goes on, and says so                         |
//! | stamps position and attitude > 0.5 s apart    | waits (no decision on mismatched data); stands down when that lasts a decision period |
//! | stops sending wind while positions go on      | decides on the plan's designated wind after [`WIND_STALE_S`], and says so (and when it returns) |
//!
//! "Stands down" is [`super::phase::HoldReason::Vehicle`]: setpoints stop at once and no mode is
//! commanded (a flight controller that just restarted or lost its position is in no state to
//! take one; its own failsafes — the guided-mode setpoint timeout — are in charge), and the
//! ground station is told why. A ground station may resume once the vehicle is sane again.
//! Absurd but finite values need no rule of their own: a position outside the area or a yaw
//! rate outside the plan's range allows no decision and holds with that reason.

/// The vehicle's clock going back more than this is a restart (a little less is messages
/// overtaking one another on the link).
pub const RESTART_CLOCK_BACK_S: f64 = 1.0;
/// The vehicle's clock moving ahead more than this between two reports is worth a word.
pub const CLOCK_JUMP_WARN_S: f64 = 10.0;
/// Position and attitude stamped further apart than this are not one state of the vehicle.
pub const SKEW_MAX_S: f64 = 0.5;
/// This many new positions with the same time stamp: the vehicle's clock has stalled (two
/// seconds of `LOCAL_POSITION_NED` at the 10 Hz the daemon asks for).
pub const STALL_POSITIONS: u32 = 20;
/// No wind for this long (vehicle time) while positions go on: decide on the designated wind.
pub const WIND_STALE_S: f64 = 5.0;

/// Why the daemon stands down on the vehicle's account. Times in ms of the vehicle's clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleFault {
    /// The clock went back from `from_ms` to `to_ms`.
    Restarted { from_ms: u32, to_ms: u32 },
    /// `LOCAL_POSITION_NED` says the position is unknown.
    PositionUnknown,
    /// Positions keep changing at this time stamp.
    ClockStalled { at_ms: u32 },
    /// Position and attitude stayed this far apart for a decision period.
    Skewed { apart_ms: u32 },
}

impl std::fmt::Display for VehicleFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = |ms: u32| ms as f64 / 1000.0;
        match self {
            VehicleFault::Restarted { from_ms, to_ms } => {
                write!(
                    f,
                    "vehicle restarted: clock {:.1}->{:.1} s",
                    s(*from_ms),
                    s(*to_ms)
                )
            }
            VehicleFault::PositionUnknown => f.write_str("vehicle position unknown (NaN)"),
            VehicleFault::ClockStalled { at_ms } => {
                write!(f, "vehicle clock stalled at {:.1} s", s(*at_ms))
            }
            VehicleFault::Skewed { apart_ms } => {
                write!(f, "position, attitude {:.1} s apart", s(*apart_ms))
            }
        }
    }
}

fn ms(t: f64) -> u32 {
    (t * 1000.0).round().clamp(0.0, u32::MAX as f64) as u32
}

/// What one look at the telemetry found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Verdict {
    /// Stand down now.
    pub fault: Option<VehicleFault>,
    /// Tell the ground station, and go on.
    pub warnings: Vec<String>,
    /// Do not decide on this state (position and attitude from different times).
    pub wait: bool,
    /// The wind is stale: decide on the designated wind.
    pub wind_stale: bool,
}

/// The memory the checks need across telemetry messages; one per flight
/// ([`TelemetryMonitor::default`] at each start).
#[derive(Debug, Clone, Default)]
pub struct TelemetryMonitor {
    /// The newest vehicle time seen, s.
    newest_s: Option<f64>,
    /// The last position seen and its time stamp, and how many different positions have
    /// arrived with that same stamp.
    last_position: Option<([f64; 3], f64)>,
    same_stamp_moves: u32,
    /// Vehicle time since which position and attitude have been skewed.
    skewed_since_s: Option<f64>,
    /// Whether the ground station has been told the wind is stale.
    wind_stale_said: bool,
}

impl TelemetryMonitor {
    /// Look at the telemetry after a message; `period_s` is the decision period T.
    pub fn observe(&mut self, st: &super::vehicle::VehicleState, period_s: f64) -> Verdict {
        let mut v = Verdict::default();
        let Some(now) = st.time_s else {
            return v;
        };
        if let Some(newest) = self.newest_s {
            if now < newest - RESTART_CLOCK_BACK_S {
                v.fault = Some(VehicleFault::Restarted {
                    from_ms: ms(newest),
                    to_ms: ms(now),
                });
                *self = TelemetryMonitor::default();
                self.newest_s = Some(now);
                return v;
            }
            if now > newest + CLOCK_JUMP_WARN_S {
                v.warnings
                    .push(format!("vehicle clock jumped {:.1} s ahead", now - newest));
            }
        }
        self.newest_s = Some(self.newest_s.map_or(now, |n| n.max(now)));
        if st.position_unknown {
            v.fault = Some(VehicleFault::PositionUnknown);
            return v;
        }
        if let (Some(p), Some(t)) = (st.position_ned, st.position_time_s) {
            match self.last_position {
                Some((q, u)) if u == t && q != p => self.same_stamp_moves += 1,
                Some((_, u)) if u == t => {}
                _ => self.same_stamp_moves = 0,
            }
            self.last_position = Some((p, t));
            if self.same_stamp_moves >= STALL_POSITIONS {
                v.fault = Some(VehicleFault::ClockStalled { at_ms: ms(t) });
                return v;
            }
        }
        if let (Some(tp), Some(ta)) = (st.position_time_s, st.attitude_time_s) {
            if (tp - ta).abs() > SKEW_MAX_S {
                v.wait = true;
                let since = *self.skewed_since_s.get_or_insert(now);
                if now - since >= period_s {
                    v.fault = Some(VehicleFault::Skewed {
                        apart_ms: ms((tp - ta).abs()),
                    });
                    return v;
                }
            } else {
                self.skewed_since_s = None;
            }
        }
        let stale = st.wind_ne.is_some() && st.wind_time_s.is_none_or(|t| now - t > WIND_STALE_S);
        if stale && !self.wind_stale_said {
            v.warnings.push(format!(
                "no wind for {WIND_STALE_S:.0} s: deciding on the plan's"
            ));
        } else if !stale && self.wind_stale_said {
            v.warnings.push("wind measurements back".into());
        }
        self.wind_stale_said = stale;
        v.wind_stale = stale;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pilot::vehicle::VehicleState;

    /// A sane state at vehicle time `t`: position, attitude and wind all stamped `t`.
    fn at(t: f64, x: f64) -> VehicleState {
        let mut s = VehicleState::default();
        s.time_s = Some(t);
        s.position_ned = Some([x, 0.0, -5.0]);
        s.position_time_s = Some(t);
        s.attitude_time_s = Some(t);
        s.yaw_rad = Some(0.0);
        s.wind_ne = Some([0.4, 0.0]);
        s.wind_time_s = Some(t);
        s
    }

    #[test]
    fn a_sane_vehicle_raises_nothing() {
        let mut m = TelemetryMonitor::default();
        for k in 0..600 {
            let t = 10.0 + 0.1 * k as f64;
            assert_eq!(m.observe(&at(t, t), 10.0), Verdict::default(), "{t}");
        }
    }

    #[test]
    fn a_clock_going_back_is_a_restart_but_reordering_is_not() {
        let mut m = TelemetryMonitor::default();
        m.observe(&at(100.0, 1.0), 10.0);
        // A message that overtook another: 0.3 s older.
        assert_eq!(m.observe(&at(99.7, 1.0), 10.0).fault, None);
        let v = m.observe(&at(2.5, 1.0), 10.0);
        assert_eq!(
            v.fault,
            Some(VehicleFault::Restarted {
                from_ms: 100_000,
                to_ms: 2_500
            })
        );
        assert!(v.fault.unwrap().to_string().len() <= 50);
        // From the new clock on, all is normal again.
        assert_eq!(m.observe(&at(2.6, 1.1), 10.0).fault, None);
    }

    #[test]
    fn a_clock_jump_ahead_is_said_and_flown_through() {
        let mut m = TelemetryMonitor::default();
        m.observe(&at(100.0, 1.0), 10.0);
        let v = m.observe(&at(250.0, 1.1), 10.0);
        assert_eq!(v.fault, None);
        assert_eq!(v.warnings, ["vehicle clock jumped 150.0 s ahead"]);
        assert!(m.observe(&at(250.1, 1.2), 10.0).warnings.is_empty());
    }

    #[test]
    fn an_unknown_position_stands_down() {
        let mut m = TelemetryMonitor::default();
        let mut s = at(10.0, 1.0);
        s.position_unknown = true;
        assert_eq!(
            m.observe(&s, 10.0).fault,
            Some(VehicleFault::PositionUnknown)
        );
    }

    #[test]
    fn positions_moving_on_a_stalled_clock_stand_down() {
        let mut m = TelemetryMonitor::default();
        let mut faults = 0;
        for k in 0..STALL_POSITIONS {
            let v = m.observe(&at(10.0, k as f64 * 0.1), 10.0);
            faults += v.fault.is_some() as u32;
        }
        assert_eq!(
            faults, 0,
            "the first {STALL_POSITIONS} reports are not yet a stall"
        );
        let v = m.observe(&at(10.0, 5.0), 10.0);
        assert_eq!(v.fault, Some(VehicleFault::ClockStalled { at_ms: 10_000 }));
        // The same state seen again (after another message) is no move.
        let mut m = TelemetryMonitor::default();
        for _ in 0..100 {
            assert_eq!(m.observe(&at(10.0, 1.0), 10.0).fault, None);
        }
    }

    #[test]
    fn skewed_position_and_attitude_wait_then_stand_down() {
        let mut m = TelemetryMonitor::default();
        let skewed = |t: f64| {
            let mut s = at(t, t);
            s.attitude_time_s = Some(t - 2.0);
            s
        };
        let v = m.observe(&skewed(10.0), 10.0);
        assert!(v.wait && v.fault.is_none());
        assert!(m.observe(&skewed(19.9), 10.0).fault.is_none());
        assert_eq!(
            m.observe(&skewed(20.0), 10.0).fault,
            Some(VehicleFault::Skewed { apart_ms: 2_000 })
        );
        // Skew that clears resets the wait.
        let mut m = TelemetryMonitor::default();
        m.observe(&skewed(10.0), 10.0);
        assert!(!m.observe(&at(15.0, 1.0), 10.0).wait);
        assert!(m.observe(&skewed(21.0), 10.0).fault.is_none());
    }

    #[test]
    fn wind_that_stops_falls_back_to_the_plan_and_is_said_both_ways() {
        let mut m = TelemetryMonitor::default();
        let mut s = at(10.0, 1.0);
        assert!(!m.observe(&s, 10.0).wind_stale);
        s.time_s = Some(15.0);
        s.position_time_s = s.time_s;
        s.attitude_time_s = s.time_s;
        assert!(!m.observe(&s, 10.0).wind_stale, "5 s is not yet stale");
        s.time_s = Some(15.2);
        s.position_time_s = s.time_s;
        s.attitude_time_s = s.time_s;
        let v = m.observe(&s, 10.0);
        assert!(v.wind_stale);
        assert_eq!(v.warnings, ["no wind for 5 s: deciding on the plan's"]);
        assert!(m.observe(&s, 10.0).warnings.is_empty(), "said once");
        let back = at(15.3, 1.0);
        let v = m.observe(&back, 10.0);
        assert!(!v.wind_stale);
        assert_eq!(v.warnings, ["wind measurements back"]);
    }
}
