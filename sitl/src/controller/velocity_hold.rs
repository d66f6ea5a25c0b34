//! PURE: the ground-velocity hold of the SITL's `ardupilot-blimp` profile (ArduPilot Blimp's
//! VELOCITY and LOITER modes, imitated on our airship).
//!
//! ArduPilot Blimp's VELOCITY mode turns the pilot's sticks into a body-frame GROUND velocity
//! (forward, right, up) and a yaw rate, and its loiter controller holds that ground velocity:
//! the thrust absorbs the wind until it saturates. Our flight controller tracks an AIRSPEED
//! surge, a yaw rate and a height ([`super::FlightController`]). This hold sits on top of it:
//! - forward: the airspeed target is the commanded ground velocity minus the wind along the
//!   body x axis, as the flight controller measures it (ground velocity minus its measured air
//!   velocity, i.e. the reported wind, with its air-data errors), low-passed over
//!   [`WIND_TAU_S`]. So the ground velocity is held to within the air-data error, and the
//!   inner surge loop's limits (acceleration, thrust) are the saturation.
//! - up: the height target is placed where the inner height cascade's climb-rate target is the
//!   commanded climb rate ([`super::FlightController::height_error_for`]), so the climb rate is
//!   exactly the stick's (up to the vehicle's own `climb_max_mps`), without a wound-up target.
//! - yaw rate: passed through.
//! - right: NOT held. The firmware pushes sideways with its fins; our airship has no side
//!   force, so a crosswind still drifts it sideways. That is the one difference from the
//!   firmware's VELOCITY this hold cannot remove.

use super::Targets;

/// What the sticks command, in the body frame (SIMPLE_MODE 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// Forward ground velocity along the heading, m/s.
    pub forward_mps: f64,
    /// Right ground velocity, m/s (not held by our airship, see the module doc).
    pub right_mps: f64,
    /// Climb rate, up positive, m/s.
    pub up_mps: f64,
    /// Yaw rate, rad/s, positive turning right (north → east).
    pub yaw_rate_rad_s: f64,
}

/// Time constant of the low-pass on the measured wind along the body, s: smooths the
/// reported wind's noise; short against the inner surge loop's response (several seconds at
/// the paper's 0.05 m/s² surge acceleration).
pub const WIND_TAU_S: f64 = 1.0;

/// The largest airspeed target the hold asks of the inner loop, m/s (beyond it the vehicle
/// saturates anyway; the bound keeps a nonsense wind report from asking for more).
pub const MAX_AIR_SURGE_MPS: f64 = 3.0;

/// The hold's state: the filtered wind along the body x axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityHold {
    wind_forward: Option<f64>,
}

impl VelocityHold {
    /// Forget the filter (on arming or a mode change).
    pub fn reset(&mut self) {
        self.wind_forward = None;
    }

    /// The filtered wind along the body x axis, m/s (none before the first update).
    pub fn wind_forward(&self) -> Option<f64> {
        self.wind_forward
    }

    /// The inner loop's targets for `cmd`, the vehicle at heading `yaw` rad and local NED
    /// height `z_ned`, the flight controller measuring the wind `wind_ned` (towards, m/s);
    /// `height_error_for(climb_ned)` is the inner height cascade's inverse (the height error
    /// `z_target − z` whose climb-rate target is `climb_ned`, down positive).
    pub fn targets(
        &mut self,
        cmd: &VelocityCommand,
        wind_ned: [f64; 3],
        yaw: f64,
        z_ned: f64,
        dt: f64,
        height_error_for: impl Fn(f64) -> f64,
    ) -> Targets {
        let (s, c) = yaw.sin_cos();
        let along = wind_ned[0] * c + wind_ned[1] * s;
        let w = match self.wind_forward {
            Some(w) if along.is_finite() => w + (along - w) * (dt / WIND_TAU_S).min(1.0),
            Some(w) => w,
            None if along.is_finite() => along,
            None => 0.0,
        };
        self.wind_forward = Some(w);
        let surge = (cmd.forward_mps - w).clamp(-MAX_AIR_SURGE_MPS, MAX_AIR_SURGE_MPS);
        Targets {
            surge_mps: surge,
            yaw_rate_rad_s: cmd.yaw_rate_rad_s,
            z_ned_m: z_ned + height_error_for(-cmd.up_mps),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p_only(climb_ned: f64) -> f64 {
        climb_ned / 0.5
    }

    #[test]
    fn a_headwind_raises_the_airspeed_target_by_its_along_track_part() {
        let mut h = VelocityHold::default();
        let cmd = VelocityCommand {
            forward_mps: 1.0,
            yaw_rate_rad_s: 0.05,
            ..Default::default()
        };
        // Heading south (yaw π), wind 0.4 m/s towards north: a 0.4 m/s headwind.
        let t = h.targets(
            &cmd,
            [0.4, 0.0, 0.0],
            std::f64::consts::PI,
            -10.0,
            0.01,
            p_only,
        );
        assert!((t.surge_mps - 1.4).abs() < 1e-12, "{t:?}");
        assert_eq!(t.yaw_rate_rad_s, 0.05);
        assert_eq!(t.z_ned_m, -10.0, "no climb commanded: the height stays");
        // A crosswind has no along-track part.
        let mut h = VelocityHold::default();
        let t = h.targets(&cmd, [0.0, 0.4, 0.0], 0.0, -10.0, 0.01, p_only);
        assert!((t.surge_mps - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_wind_is_low_passed_and_a_climb_places_the_target_above() {
        let mut h = VelocityHold::default();
        let cmd = VelocityCommand {
            forward_mps: 0.5,
            up_mps: 0.2,
            ..Default::default()
        };
        h.targets(&cmd, [0.0; 3], 0.0, -10.0, 0.01, p_only);
        // A step of tailwind: after one time constant 63 % of it is in the target.
        let mut t = h.targets(&cmd, [0.3, 0.0, 0.0], 0.0, -10.0, 0.01, p_only);
        for _ in 1..100 {
            t = h.targets(&cmd, [0.3, 0.0, 0.0], 0.0, -10.0, 0.01, p_only);
        }
        let w = h.wind_forward().unwrap();
        assert!((w - 0.3 * (1.0 - (0.99f64).powi(100))).abs() < 1e-9, "{w}");
        assert!((t.surge_mps - (0.5 - w)).abs() < 1e-12);
        // Up 0.2 m/s: the target 0.4 m above (NED z 0.4 smaller) with this inverse.
        assert!((t.z_ned_m + 10.4).abs() < 1e-12, "{t:?}");
        // A non-finite wind report does not poison the target.
        let t = h.targets(&cmd, [f64::NAN, 0.0, 0.0], 0.0, -10.0, 0.01, p_only);
        assert!(t.surge_mps.is_finite());
    }
}
