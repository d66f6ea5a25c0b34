//! PURE: the series a fit needs, read from a tlog's bytes.
//!
//! A tlog (the daemon's `--tlog`, a ground station's, MAVProxy's) records the companion's
//! setpoints and the flight controller's telemetry in the order they crossed the link. The
//! fits need each response beside the command in force when it was measured, on the
//! vehicle's clock — not the tlog's wall-clock stamps, which run 20 times slower than the
//! vehicle in an accelerated SITL. So every `ATTITUDE` (stamped `time_boot_ms` by the flight
//! controller) becomes one [`Sample`] with the newest yaw-rate setpoint logged before it as its
//! command, while that setpoint is fresh: a setpoint older than [`STALE_S`] of vehicle time
//! (the companion stopped commanding: a hold, a pilot's takeover, a lost link) ends the
//! segment rather than being taken as still asked for.
//!
//! Setpoints are the `leeway` profile's `SET_POSITION_TARGET_LOCAL_NED` (body frame,
//! `yaw_rate`, [`crate::link::setpoint`]); the `ardupilot-blimp` profile's RC overrides carry
//! a stick, not a rate, and are not read here.

use super::series::Sample;
use crate::link::dialect::MavMessage;
use crate::link::frame::{parse_datagram, Content};
use crate::link::tlog::read_tlog;

/// Vehicle seconds after which a setpoint no longer counts as the command in force: a few
/// periods of the slowest setpoint stream the daemon sends (`setpoint_hz` ≥ 2).
pub const STALE_S: f64 = 1.5;

/// The yaw-rate samples of a tlog (command and response in degrees per second, time in the
/// flight controller's seconds since boot), or why the log has none.
pub fn yaw_rate_samples(bytes: &[u8]) -> Result<Vec<Sample>, String> {
    let records = read_tlog(bytes)?;
    let mut command: Option<f64> = None;
    // The vehicle time of the newest ATTITUDE when the command was last refreshed.
    let mut refreshed_at: Option<f64> = None;
    let mut last_t: Option<f64> = None;
    let (mut samples, mut setpoints) = (Vec::new(), 0usize);
    for (_, frame) in &records {
        for f in parse_datagram(frame, None).0 {
            match f.content {
                Content::Message(MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp))
                    if sp.yaw_rate.is_finite() =>
                {
                    command = Some((sp.yaw_rate as f64).to_degrees());
                    refreshed_at = last_t;
                    setpoints += 1;
                }
                Content::Message(MavMessage::ATTITUDE(a)) if a.yawspeed.is_finite() => {
                    let t = a.time_boot_ms as f64 / 1000.0;
                    if last_t.is_some_and(|l| t < l) {
                        // The flight controller restarted: what came before is another flight.
                        command = None;
                    }
                    last_t = Some(t);
                    let fresh = refreshed_at.is_none_or(|r| t - r <= STALE_S);
                    match command {
                        Some(c) if fresh => samples.push(Sample {
                            t,
                            command: c,
                            response: (a.yawspeed as f64).to_degrees(),
                        }),
                        _ => command = None,
                    }
                }
                _ => {}
            }
        }
    }
    if samples.is_empty() {
        return Err(format!(
            "no yaw-rate samples in {} records ({setpoints} yaw-rate setpoints): expected \
             SET_POSITION_TARGET_LOCAL_NED setpoints (the leeway profile) followed by the \
             flight controller's ATTITUDE",
            records.len()
        ));
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::{ATTITUDE_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA};
    use crate::link::MavHeader;

    fn record(us: u64, msg: &MavMessage) -> Vec<u8> {
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let mut bytes = us.to_be_bytes().to_vec();
        bytes.extend(crate::link::frame::encode(header, msg, None));
        bytes
    }

    fn attitude(ms: u32, yawspeed_deg: f64) -> MavMessage {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            yawspeed: yawspeed_deg.to_radians() as f32,
            ..Default::default()
        })
    }

    fn setpoint(yaw_rate_deg: f64) -> MavMessage {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            yaw_rate: yaw_rate_deg.to_radians() as f32,
            ..Default::default()
        })
    }

    #[test]
    fn each_attitude_takes_the_setpoint_in_force_until_it_goes_stale() {
        let mut log = Vec::new();
        // Wall-clock stamps run slower than the vehicle's: only time_boot_ms counts.
        log.extend(record(0, &attitude(1000, 0.0)));
        log.extend(record(10, &setpoint(2.0)));
        log.extend(record(20, &attitude(1100, 0.5)));
        log.extend(record(30, &attitude(1200, 1.0)));
        log.extend(record(40, &setpoint(-1.0)));
        log.extend(record(50, &attitude(1300, 0.8)));
        // No setpoint for 2 s of vehicle time: the command is stale, the segment ends.
        log.extend(record(60, &attitude(3300, 0.0)));
        log.extend(record(70, &attitude(3400, 0.0)));
        let s = yaw_rate_samples(&log).unwrap();
        let got: Vec<(f64, f64, f64)> = s
            .iter()
            .map(|s| {
                (
                    s.t,
                    (s.command * 1e3).round() / 1e3,
                    (s.response * 1e3).round() / 1e3,
                )
            })
            .collect();
        assert_eq!(got, [(1.1, 2.0, 0.5), (1.2, 2.0, 1.0), (1.3, -1.0, 0.8)]);
    }

    #[test]
    fn a_log_without_setpoints_is_refused_naming_what_it_lacks() {
        let mut log = Vec::new();
        for k in 0..5u32 {
            log.extend(record(k as u64, &attitude(1000 + 100 * k, 0.0)));
        }
        let e = yaw_rate_samples(&log).unwrap_err();
        assert!(e.contains("0 yaw-rate setpoints"), "{e}");
        assert!(e.contains("5 records"), "{e}");
    }
}
