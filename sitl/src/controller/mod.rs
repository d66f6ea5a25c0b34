//! The simulated flight controller: what the autopilot on the blimp does with a setpoint.
//! It tracks air-relative surge speed, yaw rate and height (sway is not controlled: the blimp
//! has no side thruster), each with a PI loop on an acceleration with the vehicle's limits, plus
//! a feed-forward of the modelled drag, then allocates forces to the actuators. In yaw the
//! limit `yaw_accel_max` bounds feed-forward and PI together (the tail's authority), so the
//! PI can undo a feed-forward that a biased airspeed made wrong.
//!
//! Height hold is a cascade: height error → climb-rate target (limited to `climb_max_mps` and
//! to the braking curve `sqrt(a_h |e|)` so it can stop in time) → heave-acceleration PI limited
//! to `heave_accel_max` (the paper's `a_h`) → heave force, with every modelled heave force fed
//! forward (the hull's cross-flow drag and the tail fins' normal force on the heave cross flow),
//! so `a_h` limits the vertical acceleration and not the steady climb: a climb then runs until
//! `climb_max_mps` or the thrust binds. The steady force it does not model (lost lift) is
//! learnt by the PI's integral and moved into a trim outside the `a_h` limit. Body axes stand in for the local vertical: the pendulum
//! keeps pitch and roll within a few degrees.

pub mod allocation;
pub mod pi;
pub mod velocity_hold;

pub use allocation::{allocate, Allocation, ThrustLimits};
pub use pi::Pi;
pub use velocity_hold::{VelocityCommand, VelocityHold};

use crate::dynamics::fins::{fin_normal_force, FinPlane};
use crate::dynamics::{Actuators, Derived};

/// What the controller measures: the true state, except the air-relative surge and sway, which
/// carry the vehicle's air-data errors (`[air_data]` of the parameter file; none by default).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measured {
    /// Air-relative surge `u_r`, m/s.
    pub surge_air: f64,
    /// Air-relative sway `v_r` and heave `w_r`, m/s (body y right, z down).
    pub sway_air: f64,
    pub heave_air: f64,
    /// Pitch rate `q`, rad/s (the tail fins' heave cross flow is `w_r − x_f q`).
    pub pitch_rate: f64,
    /// Yaw rate `r`, rad/s.
    pub yaw_rate: f64,
    /// Local NED z (down) and its rate, m and m/s.
    pub z_ned: f64,
    pub vz_ned: f64,
}

/// What the controller tracks: the setpoint contract's type (in hold, the hold targets).
pub use leeway::link::setpoint::BodySetpoint as Targets;

/// Model knowledge the controller uses for feed-forward and to turn accelerations into forces.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Plant {
    surge_mass: f64,
    /// `a22 − a11`: the Munk moment is `−(a22 − a11) u_r v_r`.
    munk: f64,
    heave_mass: f64,
    yaw_inertia: f64,
    axial_k: f64,
    axial_lin: f64,
    crossflow_k: f64,
    heave_lin: f64,
    rate_k: f64,
    yaw_lin: f64,
    fin_k: f64,
    /// The fin plane with its stall, as the dynamics model it (the heave feed-forward's).
    fin_plane: FinPlane,
    fin_x: f64,
    tail_arm: f64,
    tail_max: f64,
}

/// Time constant, s, over which the heave PI's integral moves into the heave trim: several
/// times the PI's own integral time (`heave_kp / heave_ki` = 10 s for both presets), so the
/// trim follows only what the integral holds for long.
const HEAVE_TRIM_TIME_S: f64 = 30.0;

/// How far the yaw PI's integral term may reach, in units of `yaw_accel_max`: far enough to
/// cancel the feed-forward of a steady sway-airspeed error of 0.4 m/s on the realistic preset
/// (four σ of its drawn bias; each 0.08 m/s of sway bias moves the feed-forward by about the
/// tail's whole authority at 1 m/s). The output is limited to the tail each step, and the
/// integral does not grow while it is saturated, so the reach does not wind it up.
const YAW_INTEGRAL_SPAN: f64 = 5.0;

/// The steady airspeeds along the heading the thrusters can hold, m/s (both non-negative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurgeAuthority {
    /// Nose first, all the forward thrust spent on the drag.
    pub forward_mps: f64,
    /// Tail first, on the reversed thrust.
    pub reverse_mps: f64,
}

/// The flight controller's loops and allocation state.
#[derive(Debug, Clone)]
pub struct FlightController {
    surge: Pi,
    yaw: Pi,
    heave: Pi,
    /// The heave trim, m/s²: the steady part of the heave PI's integral moved out of its
    /// `a_h` limit ([`HEAVE_TRIM_TIME_S`]), within what the thrusters can give.
    heave_trim: f64,
    heave_trim_max: f64,
    height_kp: f64,
    climb_max: f64,
    heave_accel_max: f64,
    /// The yaw acceleration the feed-forward and the PI together may command, rad/s² (what
    /// the tail gives over the yaw inertia).
    yaw_accel_max: f64,
    plant: Plant,
    limits: ThrustLimits,
    last: Allocation,
}

impl FlightController {
    pub fn new(d: &Derived) -> FlightController {
        let p = &d.params;
        let c = &p.controller;
        FlightController {
            surge: Pi::new(
                c.surge_kp,
                c.surge_ki,
                -c.surge_accel_max,
                c.surge_accel_max,
            ),
            // Each step's output is limited to what the feed-forward leaves of the tail
            // (`yaw_ff_share`); the integral may reach further, to cancel a wrong one.
            yaw: Pi::new(
                c.yaw_rate_kp,
                c.yaw_rate_ki,
                -YAW_INTEGRAL_SPAN * c.yaw_accel_max,
                YAW_INTEGRAL_SPAN * c.yaw_accel_max,
            ),
            heave: Pi::new(
                c.heave_kp,
                c.heave_ki,
                -c.heave_accel_max,
                c.heave_accel_max,
            ),
            heave_trim: 0.0,
            heave_trim_max: p.thrusters.thrust_max_n / (d.mass + d.added_linear[2]),
            height_kp: c.height_kp,
            climb_max: c.climb_max_mps,
            heave_accel_max: c.heave_accel_max,
            yaw_accel_max: c.yaw_accel_max,
            plant: Plant {
                surge_mass: d.mass + d.added_linear[0],
                munk: d.added_linear[1] - d.added_linear[0],
                heave_mass: d.mass + d.added_linear[2],
                yaw_inertia: d.inertia[2] + d.added_angular[2],
                axial_k: d.axial_k,
                axial_lin: p.drag.linear[0],
                crossflow_k: d.crossflow_k,
                heave_lin: p.drag.linear[2],
                rate_k: d.rate_k,
                yaw_lin: p.drag.linear[5],
                fin_k: d.fin_k,
                fin_plane: d.fin_plane,
                fin_x: p.fins.x_m,
                tail_arm: -p.tail.x_m,
                tail_max: p.tail.force_max_n,
            },
            limits: ThrustLimits {
                thrust_max_n: p.thrusters.thrust_max_n,
                thrust_min_n: p.thrusters.thrust_min_n,
                vector_max_rad: p.thrusters.vector_max_deg.to_radians(),
            },
            last: Allocation {
                thrust_n: 0.0,
                vector_rad: 0.0,
                direction: 1.0,
            },
        }
    }

    /// Forget the integrals (on disarm, or when the mode changes).
    pub fn reset(&mut self) {
        self.surge.reset();
        self.yaw.reset();
        self.heave.reset();
        self.heave_trim = 0.0;
    }

    /// The climb-rate target (NED, down positive) for a height error `e = z_target − z`.
    pub fn climb_target(&self, e: f64) -> f64 {
        let mag = (self.height_kp * e.abs())
            .min(self.climb_max)
            .min((self.heave_accel_max * e.abs()).sqrt());
        mag.copysign(e)
    }

    /// The inverse of [`FlightController::climb_target`]: the height error `e = z_target − z`
    /// whose climb-rate target is `climb_ned` (NED, down positive). Beyond `climb_max_mps`
    /// the error that saturates the climb (the vehicle cannot climb faster).
    pub fn height_error_for(&self, climb_ned: f64) -> f64 {
        let v = climb_ned.abs().min(self.climb_max);
        if v == 0.0 || !v.is_finite() {
            return 0.0;
        }
        let e = (v / self.height_kp).max(v * v / self.heave_accel_max);
        e.copysign(climb_ned)
    }

    /// The steady airspeeds the thrusters hold against the hull's axial drag, forward
    /// (`thrust_max_n`) and backward (`thrust_min_n`, reversed thrust): what a hold can fly
    /// against the wind along its heading.
    pub fn surge_authority(&self) -> SurgeAuthority {
        SurgeAuthority {
            forward_mps: self.steady_airspeed_mps(self.limits.thrust_max_n),
            reverse_mps: self.steady_airspeed_mps(-self.limits.thrust_min_n.min(0.0)),
        }
    }

    /// The airspeed, m/s, at which the modelled axial drag (`axial_k u² + linear u`) takes
    /// `thrust_n` of thrust.
    fn steady_airspeed_mps(&self, thrust_n: f64) -> f64 {
        let (k, lin, t) = (self.plant.axial_k, self.plant.axial_lin, thrust_n.max(0.0));
        if k > 0.0 {
            (-lin + (lin * lin + 4.0 * k * t).sqrt()) / (2.0 * k)
        } else if lin > 0.0 {
            t / lin
        } else if t > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }

    /// The yaw acceleration, rad/s², that the feed-forward moment `n_ff` takes of the tail's:
    /// the yaw PI may command `±yaw_accel_max` less this, so feed-forward and PI together stay
    /// within the tail, as an autopilot's rate loop spans its output. Limiting the PI alone to
    /// `±yaw_accel_max` left it unable to undo a feed-forward made wrong by a sway-airspeed
    /// bias (0.08 m/s on the realistic preset is more than the PI's whole range, and the yaw
    /// rate ran off). A non-finite moment (a lost air-data reading) takes nothing.
    fn yaw_ff_share(&self, n_ff: f64) -> f64 {
        let a = n_ff / self.plant.yaw_inertia;
        if a.is_finite() {
            a
        } else {
            0.0
        }
    }

    /// One control period of `dt` seconds: actuator commands for the targets.
    pub fn update(&mut self, m: &Measured, t: &Targets, dt: f64) -> Actuators {
        let pl = self.plant;
        // Surge.
        let a_x = self.surge.update(t.surge_mps - m.surge_air, dt);
        let fx = pl.surge_mass * a_x
            + pl.axial_k * m.surge_air * m.surge_air.abs()
            + pl.axial_lin * m.surge_air;
        // Height → climb rate → heave acceleration.
        // The feed-forward cancels the hull's cross-flow drag and the horizontal fins' normal
        // force on their local cross flow `w_r − x_f q`, with the dynamics' own fin model (stall
        // included: past the stall the linear form would overstate the fins' push several
        // times, and hovering in the air, where the linear form gives nothing, the stalled fin
        // is a flat plate broadside to the climb). Without the fin term `a_h` × heave mass is
        // spent holding the fins and the steady climb at 1 m/s tops out at ~0.18 m/s.
        let vz_target = self.climb_target(t.z_ned_m - m.z_ned);
        let a_z = self.heave.update(vz_target - m.vz_ned, dt) + self.heave_trim;
        // The integral's steady part moves into the trim, outside the `a_h` limit: the sum is
        // unchanged, so the loop flies as before until the PI would saturate holding a steady
        // force (the lift lost climbing in the `isa` atmosphere: 0.33 N 30 m up, most of the
        // 0.45 N that `a_h` × heave mass allows), which now leaves `a_h` for the acceleration.
        let moved = self.heave.take_integral((dt / HEAVE_TRIM_TIME_S).min(1.0));
        self.heave_trim =
            (self.heave_trim + moved).clamp(-self.heave_trim_max, self.heave_trim_max);
        let w = m.heave_air;
        let fin_z = fin_normal_force(&pl.fin_plane, m.surge_air, w - pl.fin_x * m.pitch_rate);
        let fz = pl.heave_mass * a_z + pl.crossflow_k * w * w.abs() + pl.heave_lin * w - fin_z;
        // Yaw rate → yaw acceleration → tail force, with the modelled aerodynamic yaw moment
        // (Munk, fins on the local cross flow, damping) cancelled by feed-forward: in a turn
        // the sideslip's Munk moment and the fins nearly balance, and feeding forward only the
        // rate damping would push the turn on.
        let (u, v, r) = (m.surge_air, m.sway_air, m.yaw_rate);
        let n_ff = pl.munk * u * v
            + pl.fin_k * u.abs() * pl.fin_x * (v + pl.fin_x * r)
            + pl.rate_k * r * r.abs()
            + pl.yaw_lin * r;
        let ff_share = self.yaw_ff_share(n_ff);
        let a_r = self.yaw.update_within(
            t.yaw_rate_rad_s - r,
            dt,
            -self.yaw_accel_max - ff_share,
            self.yaw_accel_max - ff_share,
        );
        let n = pl.yaw_inertia * a_r + n_ff;
        let tail_n = (n / pl.tail_arm).clamp(-pl.tail_max, pl.tail_max);
        self.last = allocate(fx, fz, &self.last, &self.limits);
        Actuators {
            thrust_n: self.last.thrust_n,
            vector_rad: self.last.vector_rad,
            tail_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Params;

    #[test]
    fn the_surge_authority_spends_all_the_thrust_on_the_drag() {
        for p in [Params::default(), Params::vehicle("realistic").unwrap()] {
            let d = Derived::new(p);
            let fc = FlightController::new(&d);
            let a = fc.surge_authority();
            let drag = |u: f64| d.axial_k * u * u + d.params.drag.linear[0] * u;
            let t = &d.params.thrusters;
            assert!((drag(a.forward_mps) - t.thrust_max_n).abs() < 1e-9, "{a:?}");
            assert!((drag(a.reverse_mps) + t.thrust_min_n).abs() < 1e-9, "{a:?}");
            assert!(a.forward_mps > 0.5 && a.forward_mps < 5.0, "{a:?}");
            assert!(
                a.reverse_mps > 0.0 && a.reverse_mps < a.forward_mps,
                "{a:?}"
            );
        }
    }

    #[test]
    fn height_error_for_inverts_the_climb_target() {
        let fc = FlightController::new(&Derived::new(Params::default()));
        for v in [-0.45, -0.2, -0.01, 0.0, 0.03, 0.3] {
            let e = fc.height_error_for(v);
            assert!((fc.climb_target(e) - v).abs() < 1e-12, "{v} -> {e}");
        }
        // Beyond the vehicle's climb limit: the limit.
        assert!((fc.climb_target(fc.height_error_for(-2.0)) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn climb_target_respects_limits_and_braking() {
        let fc = FlightController::new(&Derived::new(Params::default()));
        // Far below the target (target above: negative e): climb at most climb_max.
        assert!((fc.climb_target(-100.0) + 0.5).abs() < 1e-12);
        // Near the target the braking curve sqrt(a_h e) governs: 1 m → sqrt(0.02) ≈ 0.141 m/s,
        // which a_h stops in v²/(2 a_h) = 0.5 m.
        assert!((fc.climb_target(1.0) - 0.02f64.sqrt()).abs() < 1e-12);
        assert_eq!(fc.climb_target(0.0), 0.0);
    }

    #[test]
    fn steady_cruise_commands_trim_thrust() {
        let d = Derived::new(Params::default());
        let mut fc = FlightController::new(&d);
        let m = Measured {
            surge_air: 1.0,
            z_ned: -10.0,
            ..Default::default()
        };
        let t = Targets {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: -10.0,
        };
        let a = fc.update(&m, &t, 0.01);
        // Only the drag feed-forward: ½ ρ V^(2/3) C_D + linear.
        assert!((a.thrust_n - (d.axial_k + 0.02)).abs() < 1e-9, "{a:?}");
        assert!(a.vector_rad.abs() < 1e-12 && a.tail_n == 0.0);
        // A yaw-rate demand saturates the tail at first.
        let t2 = Targets {
            yaw_rate_rad_s: 0.05,
            ..t
        };
        let a = fc.update(&m, &t2, 0.01);
        assert!(a.tail_n > 0.15, "{a:?}");
    }

    /// Climbing steadily at cruise (at the climb-rate target, so the PI asks no acceleration)
    /// the heave force is the whole modelled resistance: cross-flow drag plus the fins' push on
    /// their cross flow `w_r − x_f q`, the pitch rate included.
    #[test]
    fn steady_climb_feeds_forward_the_fin_force() {
        let d = Derived::new(Params::default());
        for q in [0.0, 0.02] {
            let mut fc = FlightController::new(&d);
            let climb = -0.25;
            let m = Measured {
                surge_air: 1.0,
                heave_air: climb,
                pitch_rate: q,
                z_ned: -10.0,
                vz_ned: climb,
                ..Default::default()
            };
            let t = Targets {
                surge_mps: 1.0,
                yaw_rate_rad_s: 0.0,
                z_ned_m: -10.0 + fc.height_error_for(climb),
            };
            let a = fc.update(&m, &t, 0.01);
            let fz = -a.thrust_n * a.vector_rad.sin();
            let fin_flow = climb - d.params.fins.x_m * q;
            let want = -(d.crossflow_k * 0.25 * 0.25 + 0.05 * 0.25) + d.fin_k * fin_flow;
            assert!((fz - want).abs() < 1e-9, "q {q}: {fz} vs {want}");
            assert!(want < -0.6, "the fins dominate: {want}");
        }
    }
}
