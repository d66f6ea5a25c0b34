//! How the in-process flights' setpoints reach the simulator ([`crate::inprocess`]): either
//! directly (leeway's own contract: an airspeed surge, a yaw rate and a height, and the
//! measured wind in the decisions), or through ArduPilot Blimp's interface, modelled on both
//! sides exactly as over UDP:
//! - the daemon's side is the daemon's own code: its `ardupilot-blimp` wire
//!   ([`leeway::fc::Wire`]) turns each setpoint into an `RC_CHANNELS_OVERRIDE`
//!   (the surge and yaw rate quantised to whole microseconds through the FC's calibration,
//!   the height by the companion's loop on the throttle), after checking the FC's parameters
//!   as the daemon does, and the decisions see the policy's DESIGNATED wind (the firmware
//!   sends no wind measurement);
//! - the flight controller's side is the SITL's `ardupilot-blimp` profile
//!   ([`crate::vehicle::blimp`]): the same parameters, the firmware's stick scaling, the
//!   override lapse, and the ground-velocity hold, commanded every simulation step.
//!
//! What the in-process path does not have that UDP has: message loss and latency (none in
//! lockstep either), and the parameter read itself (the parameters are the SITL's defaults).

use crate::controller::VelocityCommand;
use crate::vehicle::blimp::{self, BlimpFc};
use leeway::fc::{self, ardupilot, Sent, Wire};
use leeway::link::dialect::MavMessage;
use leeway::link::setpoint::BodySetpoint;
use leeway::link::telemetry::VehicleState;
use leeway::mission::Mission;

/// Which interface the in-process pilot flies through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interface {
    /// Setpoints straight into the simulator; the measured wind.
    #[default]
    Leeway,
    /// ArduPilot Blimp's RC overrides in VELOCITY; the designated wind.
    ArdupilotBlimp,
}

/// Our system id, as the daemon's default (the checks refuse an override id equal to it).
const SYSTEM_ID: u8 = 1;
/// The flight controller's ids, as the SITL's.
const FC: (u8, u8) = (1, 1);

/// The ArduPilot side of one in-process flight.
pub struct BlimpLink {
    fc: BlimpFc,
    wire: Wire,
    /// LOITER asked (the guidance's hold): zero ground velocity.
    loiter: bool,
}

impl BlimpLink {
    /// The interface for `mission` at `setpoint_hz`, the flight controller with the SITL's
    /// default `ardupilot-blimp` parameters; `wind_ff`: the policy's designated wind when it
    /// is fed forward onto the sticks (the daemon's `wind_feed_forward`). An error is the
    /// daemon's refusal (naming the parameter).
    pub fn new(
        mission: &Mission,
        setpoint_hz: f64,
        wind_ff: Option<&[[f64; 2]]>,
    ) -> Result<BlimpLink, String> {
        let params = blimp::default_params();
        let d = fc::demands(mission, setpoint_hz, SYSTEM_ID, wind_ff.unwrap_or(&[]));
        let map = ardupilot::check(&params, &d)
            .map_err(|e| format!("ardupilot-blimp profile refused: {e}"))?;
        Ok(BlimpLink {
            fc: BlimpFc::new(params),
            wire: Wire::Ardupilot(fc::Overrides::new(map, 191, wind_ff.is_some())),
            loiter: false,
        })
    }

    /// The telemetry as the daemon's guidance sees it in this profile: the designated wind
    /// `designated(x, y)` instead of a measurement.
    pub fn state(
        &mut self,
        st: &VehicleState,
        designated: impl Fn(f64, f64) -> [f64; 2],
    ) -> VehicleState {
        let mut st = *st;
        // The firmware sends no WIND_COV and a WIND of zeros the daemon does not read.
        st.wind_ne = None;
        self.wire.state(&st, designated)
    }

    /// Setpoint `sp` at simulation time `now_s`, the vehicle in `st`: out as the daemon's
    /// override frame, into the flight controller as it would arrive.
    pub fn setpoint(&mut self, sp: &BodySetpoint, st: &VehicleState, now_s: f64) {
        let ms = (now_s * 1000.0).round() as u32;
        for s in self.wire.setpoint(sp, ms, st, FC) {
            if let Sent::FcAs(h, MavMessage::RC_CHANNELS_OVERRIDE(r)) = s {
                self.fc
                    .take_override(h.system_id as u8, blimp::override_channels(&r), now_s);
            }
        }
    }

    /// The guidance commanded its hold: LOITER.
    pub fn hold(&mut self) {
        self.loiter = true;
    }

    /// What the flight controller commands the plant at `now_s` (every step).
    pub fn command(&self, now_s: f64) -> VelocityCommand {
        if self.loiter {
            VelocityCommand::default()
        } else {
            self.fc.command(now_s)
        }
    }

    /// RC overrides the flight controller took and dropped.
    pub fn overrides(&self) -> (u64, u64) {
        (self.fc.taken, self.fc.dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_mission_flies_through_the_firmwares_quantised_sticks() {
        let m = leeway::mission::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../mission/paper-hills.toml"),
        )
        .unwrap();
        let mut b = BlimpLink::new(&m, 10.0, None).unwrap();
        let mut st = VehicleState::default();
        st.position_ned = Some([95.0, 5.0, -10.85]);
        st.time_s = Some(40.0);
        st.wind_ne = Some([0.3, 0.0]);
        let seen = b.state(&st, |_, _| [0.4, 0.0]);
        assert_eq!(
            seen.wind_ne,
            Some([0.4, 0.0]),
            "the designated wind, not the measured"
        );
        let sp = BodySetpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.03,
            z_ned_m: -10.85,
        };
        b.setpoint(&sp, &st, 40.0);
        let c = b.command(40.0);
        // 1.0 of MAX_VEL_XY 1.6 is 1820 µs, read back as 300/480 × 1.6 = 1.0 m/s exactly;
        // 0.03 rad/s of 0.4 is 1520 + 0.075 × 480 = 1556 µs: 36/480 × 0.4 = 0.03.
        assert!((c.forward_mps - 1.0).abs() < 1e-6, "{c:?}");
        assert!((c.yaw_rate_rad_s - 0.03).abs() < 1e-6, "{c:?}");
        // 0.031 rad/s quantises to the same microsecond or the next (0.83 mrad/s a step).
        b.setpoint(
            &BodySetpoint {
                yaw_rate_rad_s: 0.0312,
                ..sp
            },
            &st,
            40.1,
        );
        let q = b.command(40.1).yaw_rate_rad_s;
        assert!(
            (q - 0.0312).abs() <= 0.4 / 480.0 / 2.0 + 1e-6 && q != 0.0312,
            "{q}"
        );
        // The override lapses 3 s after the last frame: the sticks centre.
        assert_eq!(b.command(43.2), VelocityCommand::default());
        assert_eq!(b.overrides(), (2, 0));
        b.hold();
        assert_eq!(b.command(40.1), VelocityCommand::default());
    }
}
