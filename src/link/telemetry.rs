//! PURE: telemetry messages → a plain [`VehicleState`], for the daemon. Only the messages the
//! guidance needs are read; everything else is ignored. Wind: `WIND_COV` gives the velocity
//! of the air directly; ArduPilot's `WIND` gives where it comes FROM and is converted with the
//! spec's `fx = -speed*cos(dir)`, `fy = -speed*sin(dir)` ([`wind_from_to_vector`]). When both
//! arrive, `WIND_COV` wins (it is the measurement, `WIND` a display form). The state itself is
//! plain data the pilot owns ([`crate::pilot::vehicle`]); reading MAVLink into it is here.

use super::dialect::*;

pub use crate::pilot::vehicle::{RcChannels, VehicleState};

/// ArduPilot `WIND` (direction FROM, degrees; speed) → the air's velocity (north, east).
pub fn wind_from_to_vector(direction_deg: f64, speed: f64) -> [f64; 2] {
    let d = direction_deg.to_radians();
    [-speed * d.cos(), -speed * d.sin()]
}

fn finite3(a: [f32; 3]) -> Option<[f64; 3]> {
    a.iter()
        .all(|v| v.is_finite())
        .then(|| [a[0] as f64, a[1] as f64, a[2] as f64])
}

/// A report stamped before the newest of its kind by at most this much was overtaken on the
/// link (a radio's jitter, a reordering); further back is the vehicle's clock restarting,
/// which is folded in for the guidance's checks to judge (`pilot::vehicle_checks`'
/// `RESTART_CLOCK_BACK_S`, the same second).
pub const OVERTAKEN_MAX_S: f64 = 1.0;

/// Whether a report stamped `ms` is older than the newest of its kind (`newest_s`) by no more
/// than [`OVERTAKEN_MAX_S`]: stale news, dropped rather than folded over the newer state
/// (before this, a late position put the state back in time, and the guidance decided again
/// on it: a bad radio's jitter doubled the decisions).
fn overtaken(newest_s: Option<f64>, ms: u32) -> bool {
    let t = ms as f64 / 1000.0;
    newest_s.is_some_and(|n| t < n && n - t <= OVERTAKEN_MAX_S)
}

/// The vehicle's clock after a report stamped `ms`: the newest stamp seen, so a report later
/// than its kind's newest but older than the other kind's (an attitude overtaken by a
/// position) does not turn the clock back; one more than [`OVERTAKEN_MAX_S`] back is a
/// restart and is the clock.
fn newest(clock_s: Option<f64>, ms: u32) -> Option<f64> {
    let t = ms as f64 / 1000.0;
    Some(match clock_s {
        Some(n) if t < n && n - t <= OVERTAKEN_MAX_S => n,
        _ => t,
    })
}

/// Channels 1-18 of an `RC_CHANNELS` or an `RC_CHANNELS_OVERRIDE` (the same field names),
/// as an array.
macro_rules! channels_18 {
    ($r:expr) => {
        [
            $r.chan1_raw,
            $r.chan2_raw,
            $r.chan3_raw,
            $r.chan4_raw,
            $r.chan5_raw,
            $r.chan6_raw,
            $r.chan7_raw,
            $r.chan8_raw,
            $r.chan9_raw,
            $r.chan10_raw,
            $r.chan11_raw,
            $r.chan12_raw,
            $r.chan13_raw,
            $r.chan14_raw,
            $r.chan15_raw,
            $r.chan16_raw,
            $r.chan17_raw,
            $r.chan18_raw,
        ]
    };
}
pub(crate) use channels_18;

/// An `RC_CHANNELS` as plain data (the stick watch's input; not part of [`VehicleState`]:
/// every report counts, none may be folded over by the next).
pub fn rc_channels(r: &RC_CHANNELS_DATA) -> RcChannels {
    RcChannels {
        time_ms: r.time_boot_ms,
        pulses: channels_18!(r),
    }
}

impl VehicleState {
    /// Fold one message from the vehicle in. Returns true if it changed anything.
    /// Non-finite values (NaN means "unknown" in MAVLink) leave the field as it was.
    pub fn apply(&mut self, msg: &MavMessage) -> bool {
        match msg {
            MavMessage::HEARTBEAT(h) => {
                self.armed = Some(
                    h.base_mode
                        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                );
                self.custom_mode = Some(h.custom_mode);
                self.emergency = Some(matches!(
                    h.system_status,
                    MavState::MAV_STATE_EMERGENCY
                        | MavState::MAV_STATE_FLIGHT_TERMINATION
                        | MavState::MAV_STATE_POWEROFF
                ));
                true
            }
            MavMessage::LOCAL_POSITION_NED(p) => {
                if overtaken(self.position_time_s, p.time_boot_ms) {
                    return false;
                }
                self.position_time_s = Some(p.time_boot_ms as f64 / 1000.0);
                self.time_s = newest(self.time_s, p.time_boot_ms);
                let pos = finite3([p.x, p.y, p.z]);
                self.position_unknown = pos.is_none();
                if let Some(pos) = pos {
                    self.position_ned = Some(pos);
                }
                if let Some(v) = finite3([p.vx, p.vy, p.vz]) {
                    self.velocity_ned = Some(v);
                }
                true
            }
            MavMessage::ATTITUDE(a) => {
                if overtaken(self.attitude_time_s, a.time_boot_ms) {
                    return false;
                }
                self.attitude_time_s = Some(a.time_boot_ms as f64 / 1000.0);
                self.time_s = newest(self.time_s, a.time_boot_ms);
                if a.yaw.is_finite() {
                    self.yaw_rad = Some(a.yaw as f64);
                }
                if a.yawspeed.is_finite() {
                    self.yaw_rate_rad_s = Some(a.yawspeed as f64);
                }
                true
            }
            MavMessage::WIND_COV(w) => {
                if w.wind_x.is_finite() && w.wind_y.is_finite() {
                    self.wind_ne = Some([w.wind_x as f64, w.wind_y as f64]);
                    self.wind_time_s = self.time_s;
                    self.set_wind_from_cov(true);
                    return true;
                }
                false
            }
            MavMessage::WIND(w) => {
                if self.wind_from_cov() || !(w.direction.is_finite() && w.speed.is_finite()) {
                    return false;
                }
                self.wind_ne = Some(wind_from_to_vector(w.direction as f64, w.speed as f64));
                self.wind_time_s = self.time_s;
                true
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn position(ms: u32, x: f32) -> MavMessage {
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: ms,
            x,
            ..Default::default()
        })
    }

    fn attitude(ms: u32, yaw: f32) -> MavMessage {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            yaw,
            ..Default::default()
        })
    }

    #[test]
    fn reports_overtaken_on_the_link_are_dropped_and_a_restart_is_folded_in() {
        let mut s = VehicleState::default();
        assert!(s.apply(&position(10_000, 1.0)));
        assert!(s.apply(&attitude(10_000, 0.5)));
        // A position and an attitude from 0.3 s before arrive late: nothing changes.
        assert!(!s.apply(&position(9_700, 9.0)));
        assert!(!s.apply(&attitude(9_700, 2.0)));
        assert_eq!(s.position_ned.unwrap()[0], 1.0);
        assert_eq!(s.yaw_rad, Some(0.5));
        assert_eq!(s.time_s, Some(10.0));
        // An attitude newer than the last attitude but older than the newest position is
        // folded, and the clock stays at the newest stamp.
        assert!(s.apply(&attitude(10_050, 0.6)));
        assert!(s.apply(&position(10_200, 1.5)));
        assert!(s.apply(&attitude(10_100, 0.7)));
        assert_eq!(s.time_s, Some(10.2));
        assert_eq!(s.attitude_time_s, Some(10.1));
        // The same stamp again (a duplicate) and newer ones are folded.
        assert!(s.apply(&position(10_200, 1.5)));
        assert!(s.apply(&position(10_300, 2.0)));
        assert_eq!(s.position_ned.unwrap()[0], 2.0);
        // Exactly one second back is still overtaken; more is a restart, folded in so the
        // guidance's vehicle checks see it.
        assert!(!s.apply(&position(9_300, 3.0)));
        assert!(s.apply(&position(400, 4.0)));
        assert_eq!(s.time_s, Some(0.4));
        assert_eq!(
            OVERTAKEN_MAX_S,
            crate::pilot::vehicle_checks::RESTART_CLOCK_BACK_S
        );
    }

    #[test]
    fn wind_from_the_south_blows_north() {
        let [n, e] = wind_from_to_vector(180.0, 0.4);
        assert!((n - 0.4).abs() < 1e-12 && e.abs() < 1e-12);
        let [n, e] = wind_from_to_vector(90.0, 0.3); // from the east: towards west
        assert!(n.abs() < 1e-12 && (e + 0.3).abs() < 1e-12);
    }

    #[test]
    fn folds_telemetry_and_prefers_wind_cov() {
        let mut s = VehicleState::default();
        assert!(s.apply(&MavMessage::WIND(WIND_DATA {
            direction: 180.0,
            speed: 0.2,
            speed_z: 0.0
        })));
        assert!((s.wind_ne.unwrap()[0] - 0.2).abs() < 1e-6);
        assert!(s.apply(&MavMessage::WIND_COV(WIND_COV_DATA {
            wind_x: 0.4,
            wind_y: 0.1,
            var_horiz: f32::NAN,
            ..Default::default()
        })));
        assert!(!s.apply(&MavMessage::WIND(WIND_DATA {
            direction: 0.0,
            speed: 1.0,
            speed_z: 0.0
        })));
        assert_eq!(s.wind_ne, Some([0.4f32 as f64, 0.1f32 as f64]));
        s.apply(&MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 1500,
            yaw: 0.5,
            yawspeed: 0.05,
            ..Default::default()
        }));
        s.apply(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 1600,
            x: 10.0,
            y: f32::NAN,
            z: -5.0,
            ..Default::default()
        }));
        assert_eq!(s.time_s, Some(1.6));
        assert_eq!(s.yaw_rad, Some(0.5));
        assert_eq!(s.position_ned, None, "a NaN position is not a position");
        assert!(s.position_unknown);
        assert_eq!(
            (s.position_time_s, s.attitude_time_s),
            (Some(1.6), Some(1.5))
        );
        s.apply(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 1700,
            x: 10.0,
            y: 2.0,
            z: -5.0,
            ..Default::default()
        }));
        assert!(!s.position_unknown);
        s.apply(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 1800,
            x: f32::NAN,
            ..Default::default()
        }));
        assert!(
            s.position_unknown,
            "the old position is kept but no longer current"
        );
        assert_eq!(s.position_ned, Some([10.0, 2.0, -5.0]));
        assert_eq!(
            s.wind_time_s, None,
            "the winds came before any timed message"
        );
        s.apply(&MavMessage::WIND_COV(WIND_COV_DATA {
            wind_x: 0.3,
            wind_y: 0.1,
            ..Default::default()
        }));
        assert_eq!(s.wind_time_s, Some(1.8));
        s.apply(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 2,
            base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_EMERGENCY,
            ..Default::default()
        }));
        assert_eq!(s.armed, Some(true));
        assert_eq!(s.custom_mode, Some(2));
        assert_eq!(s.emergency, Some(true));
        assert!(!s.apply(&MavMessage::SYS_STATUS(Default::default())));
    }
}
