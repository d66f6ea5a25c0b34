//! The setpoint profile during one action (paper eq. 6; spec "Setpoints during an action").
//!
//! For `t ∈ [0, T)` after a decision: target yaw rate `clamp(r0 + a α t, r_lo, r_hi)`, target
//! air-relative surge `v_x0`, target height `h_agl` above the ground the caller names: the
//! paper's `Zg(x, y)` under the current position, or the highest ground along the look-ahead
//! track ([`super::terrain_lookahead`]).

use crate::grid::Axis;
use crate::mdp::displacement::yaw_rate_at;
use crate::mission::Vehicle;

/// One decided action and where its yaw-rate ramp starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveAction {
    /// The action `a ∈ {-1, 0, +1}`.
    pub action: i8,
    /// Target yaw rate when the action starts, deg/s (the previous action's final target).
    pub r0_deg_s: f64,
    /// Vehicle time at which the action started, seconds.
    pub started_s: f64,
}

/// Setpoints to stream at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoints {
    /// Target yaw rate, deg/s.
    pub yaw_rate_deg_s: f64,
    /// Target air-relative surge speed, m/s.
    pub surge_mps: f64,
    /// Target height above the datum, metres (up positive).
    pub height_m: f64,
}

/// Paper eq. 6: target yaw rate `t` seconds into an action, saturated at the ψ̇ axis bounds
/// (the planner's [`yaw_rate_at`], so flight and plan ramp identically).
pub fn yaw_rate_target(action: i8, r0_deg_s: f64, alpha_deg_s2: f64, t: f64, rate: &Axis) -> f64 {
    yaw_rate_at(
        r0_deg_s,
        f64::from(action) * alpha_deg_s2,
        t,
        rate.lo,
        rate.hi,
    )
}

impl ActiveAction {
    /// Target yaw rate at the end of this action (`t = T`): the next decision's `r0`.
    pub fn final_rate(&self, vehicle: &Vehicle, rate: &Axis) -> f64 {
        yaw_rate_target(
            self.action,
            self.r0_deg_s,
            vehicle.alpha_deg_s2,
            vehicle.period_s,
            rate,
        )
    }

    /// The setpoints at vehicle time `now_s`, `cruise_agl` above the ground height `ground_m`.
    /// Time is clamped into `[0, T]`, so a late decision holds the ramp's end value instead of
    /// running past it.
    pub fn setpoints(
        &self,
        now_s: f64,
        ground_m: f64,
        vehicle: &Vehicle,
        rate: &Axis,
    ) -> Setpoints {
        let t = (now_s - self.started_s).clamp(0.0, vehicle.period_s);
        Setpoints {
            yaw_rate_deg_s: yaw_rate_target(
                self.action,
                self.r0_deg_s,
                vehicle.alpha_deg_s2,
                t,
                rate,
            ),
            surge_mps: vehicle.v_x0,
            height_m: ground_m + vehicle.cruise_agl,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::HeightMap;

    fn vehicle() -> Vehicle {
        Vehicle::PAPER
    }

    struct Slope;
    impl HeightMap for Slope {
        fn height(&self, x: f64, _y: f64) -> f64 {
            0.03 * (x + 100.0)
        }
    }

    #[test]
    fn ramp_follows_eq_6_and_saturates() {
        let rate = Axis::new(-3.0, 3.0, 7);
        assert_eq!(yaw_rate_target(1, 0.0, 0.05, 10.0, &rate), 0.5);
        assert_eq!(yaw_rate_target(-1, 0.5, 0.05, 20.0, &rate), -0.5);
        assert_eq!(yaw_rate_target(0, -1.2, 0.05, 20.0, &rate), -1.2);
        assert_eq!(yaw_rate_target(1, 2.5, 0.05, 20.0, &rate), 3.0);
        assert_eq!(yaw_rate_target(-1, -2.5, 0.05, 20.0, &rate), -3.0);
    }

    #[test]
    fn setpoints_hold_surge_and_follow_terrain() {
        let rate = Axis::new(-3.0, 3.0, 7);
        let act = ActiveAction {
            action: 1,
            r0_deg_s: 0.0,
            started_s: 100.0,
        };
        let sp = act.setpoints(105.0, Slope.height(0.0, 0.0), &vehicle(), &rate);
        assert_eq!(sp.yaw_rate_deg_s, 0.25);
        assert_eq!(sp.surge_mps, 1.0);
        assert!((sp.height_m - 8.0).abs() < 1e-12);
        // Past T the ramp holds its end value; the next r0 is that value.
        let late = act.setpoints(130.0, Slope.height(0.0, 0.0), &vehicle(), &rate);
        assert_eq!(late.yaw_rate_deg_s, 1.0);
        assert_eq!(act.final_rate(&vehicle(), &rate), 1.0);
    }
}
