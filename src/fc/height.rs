//! PURE: the companion's height loop for flight controllers whose guided mode takes a
//! vertical VELOCITY on the throttle stick (ArduPilot Blimp VELOCITY: up = f·MAX_VEL_Z; at
//! neutral it holds vz = 0 and so keeps whatever height it has, it cannot follow terrain).
//!
//! `up = clamp(k·(h_target − h) + ḣ_target, ±max_up)`: a proportional loop on the height
//! error with the target's own rate of change (the terrain slope along the track) fed
//! forward. `k = 0.3 /s` (an outer time constant of 3.3 s against the FC's measured inner
//! 1.2-1.7 s) held ±0.02 m on ArduPilot's Blimp SITL (probe run 7); `max_up = 0.8·MAX_VEL_Z`
//! leaves the FC a margin on its own limit.

/// The loop's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightLoop {
    /// Proportional gain, 1/s.
    pub gain_per_s: f64,
    /// The largest climb or sink rate asked, m/s (> 0).
    pub max_up_mps: f64,
}

/// The gain flown against ArduPilot's Blimp SITL.
pub const GAIN_PER_S: f64 = 0.3;
/// The share of the FC's `MAX_VEL_Z` the loop may ask.
pub const Z_SHARE: f64 = 0.8;

impl HeightLoop {
    /// The loop for a flight controller whose full throttle stick is `max_vel_z` m/s.
    pub fn for_max_vel_z(max_vel_z: f64) -> Self {
        HeightLoop {
            gain_per_s: GAIN_PER_S,
            max_up_mps: Z_SHARE * max_vel_z,
        }
    }

    /// The climb rate (up positive, m/s) to ask for: the target height `target_up_m` and the
    /// height `up_m` (both up positive, same datum), the target's rate `target_rate_up_mps`.
    /// A non-finite input asks for nothing (0: hold the height the FC has). A target moving
    /// faster than the loop may climb is a step (the terrain guard's climb target set or
    /// released), not ground rising under the track: it is not fed forward, or its release
    /// would ask a full sink for a tick.
    pub fn climb_rate(&self, target_up_m: f64, up_m: f64, target_rate_up_mps: f64) -> f64 {
        let ff = if target_rate_up_mps.is_finite() && target_rate_up_mps.abs() <= self.max_up_mps {
            target_rate_up_mps
        } else {
            0.0
        };
        let up = self.gain_per_s * (target_up_m - up_m) + ff;
        if up.is_finite() {
            up.clamp(-self.max_up_mps, self.max_up_mps)
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fly the loop against a first-order vertical-velocity response (time constant `tau`),
    /// as the FC's VELOCITY mode does, for `secs` at 10 Hz; the terrain rises at `slope_rate`.
    fn fly(l: &HeightLoop, h0: f64, target0: f64, slope_rate: f64, secs: f64) -> (f64, f64) {
        let (dt, tau) = (0.1, 1.5);
        let (mut h, mut vz, mut target) = (h0, 0.0, target0);
        let mut peak_up: f64 = 0.0;
        for _ in 0..(secs / dt) as usize {
            let cmd = l.climb_rate(target, h, slope_rate);
            peak_up = peak_up.max(cmd.abs());
            vz += (cmd - vz) * dt / tau;
            h += vz * dt;
            target += slope_rate * dt;
        }
        (target - h, peak_up)
    }

    #[test]
    fn climbs_to_the_target_and_holds_it() {
        let l = HeightLoop::for_max_vel_z(0.2);
        let (err, peak) = fly(&l, 0.0, 2.0, 0.0, 60.0);
        assert!(err.abs() < 0.02, "height error after 60 s: {err}");
        assert!(
            (peak - 0.16).abs() < 1e-12,
            "saturates at 0.8·MAX_VEL_Z: {peak}"
        );
    }

    #[test]
    fn feeds_the_terrain_slope_forward() {
        let l = HeightLoop::for_max_vel_z(0.2);
        // 3 % slope at 1 m/s: the target rises 0.03 m/s. With the feed-forward the lag error
        // is small; without it a P loop trails by rate/k = 0.1 m.
        let (err, _) = fly(&l, 5.0, 5.0, 0.03, 120.0);
        assert!(err.abs() < 0.01, "with feed-forward: {err}");
        let p_only = HeightLoop { ..l };
        let mut h = 5.0;
        let mut target = 5.0;
        for _ in 0..1200 {
            h += p_only.climb_rate(target, h, 0.0) * 0.1;
            target += 0.003;
        }
        assert!(
            (target - h - 0.1).abs() < 0.01,
            "P only trails by 0.1 m: {}",
            target - h
        );
    }

    #[test]
    fn saturates_and_ignores_nonsense() {
        let l = HeightLoop::for_max_vel_z(0.5);
        assert_eq!(l.climb_rate(100.0, 0.0, 0.0), 0.4);
        assert_eq!(l.climb_rate(-100.0, 0.0, 0.0), -0.4);
        assert_eq!(l.climb_rate(2.0, 2.0, f64::NAN), 0.0);
        assert_eq!(l.climb_rate(f64::NAN, 2.0, 0.0), 0.0);
    }

    #[test]
    fn the_terrain_guards_climb_saturates_and_its_release_asks_no_sink() {
        use crate::pilot::terrain_guard::CLIMB_TARGET_ABOVE_M;
        // Over every MAX_VEL_Z up to 3.5 m/s (ArduPilot's Blimp SITL flies 0.2), the guard's
        // target above the vehicle asks the loop's full climb.
        for max_vel_z in [0.1, 0.2, 0.5, 1.0, 2.0, 3.5] {
            let l = HeightLoop::for_max_vel_z(max_vel_z);
            assert_eq!(
                l.climb_rate(10.0 + CLIMB_TARGET_ABOVE_M, 10.0, 0.0),
                l.max_up_mps
            );
            // Released 0.1 s later: the target fell 8 m (a rate of -80 m/s), the vehicle is
            // 2 m below its new target: a climb, not a sink.
            let up = l.climb_rate(12.0, 10.0, -80.0);
            assert!(up > 0.0, "{max_vel_z}: {up}");
        }
        // A slope's rate within the loop's range is still fed forward.
        let l = HeightLoop::for_max_vel_z(0.5);
        assert!((l.climb_rate(5.0, 5.0, 0.1) - 0.1).abs() < 1e-12);
        assert!((l.climb_rate(2.0, 1.0, 0.0) - 0.3).abs() < 1e-12);
    }
}
