//! The paper's actuators: two vectoring main thrusters (total thrust `M_th`, vector angle `δ`)
//! and tail rotors (`T_th`), with limits and first-order lags, and the body forces they give.

use super::params::Params;
use nalgebra::Vector6;

/// Actuator values: commands, or the lagged actual values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuators {
    /// Total thrust of both main thrusters, N (negative = reversed).
    pub thrust_n: f64,
    /// Vector angle δ, rad: the thrust axis is `(cos δ, 0, −sin δ)` in body axes, so a positive
    /// δ tilts the thrust upwards.
    pub vector_rad: f64,
    /// Tail-rotor side force, N, signed so that positive yaws the nose right (positive r).
    pub tail_n: f64,
}

impl Actuators {
    /// The command clamped to the actuator limits.
    pub fn clamped(&self, p: &Params) -> Actuators {
        let vmax = p.thrusters.vector_max_deg.to_radians();
        Actuators {
            thrust_n: clamp_nan0(
                self.thrust_n,
                p.thrusters.thrust_min_n,
                p.thrusters.thrust_max_n,
            ),
            vector_rad: clamp_nan0(self.vector_rad, -vmax, vmax),
            tail_n: clamp_nan0(self.tail_n, -p.tail.force_max_n, p.tail.force_max_n),
        }
    }

    /// First-order lags: the rate of change of the actual values towards a (clamped) command.
    pub fn lag_rates(&self, command: &Actuators, p: &Params) -> [f64; 3] {
        [
            (command.thrust_n - self.thrust_n) / p.thrusters.thrust_time_constant_s,
            (command.vector_rad - self.vector_rad) / p.thrusters.vector_time_constant_s,
            (command.tail_n - self.tail_n) / p.tail.time_constant_s,
        ]
    }

    /// Generalised body force `τ = [X, Y, Z, K, M, N]` about the centre of buoyancy.
    pub fn body_force(&self, p: &Params) -> Vector6<f64> {
        self.body_force_sc(p, self.vector_rad.sin_cos())
    }

    /// [`Actuators::body_force`] with `(sin δ, cos δ)` of the vector angle already known.
    pub fn body_force_sc(&self, p: &Params, (s, c): (f64, f64)) -> Vector6<f64> {
        let fx = self.thrust_n * c;
        let fz = -self.thrust_n * s;
        let t = &p.thrusters;
        // Tail at (x_tail, 0, 0): side force -tail gives yaw moment -x_tail * tail > 0.
        let fy = -self.tail_n;
        Vector6::new(fx, fy, fz, 0.0, t.z_m * fx - t.x_m * fz, p.tail.x_m * fy)
    }
}

/// Clamp, mapping NaN to 0 so a bad command can never poison the state.
fn clamp_nan0(v: f64, lo: f64, hi: f64) -> f64 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forces_and_limits() {
        let p = Params::default();
        let a = Actuators {
            thrust_n: 5.0,
            vector_rad: 3.0,
            tail_n: f64::NAN,
        }
        .clamped(&p);
        assert_eq!(a.thrust_n, 1.0);
        assert!((a.vector_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(a.tail_n, 0.0);
        // Straight up: thrust 1 N at δ = 90° lifts (negative body z).
        let f = a.body_force(&p);
        assert!(f[0].abs() < 1e-12 && (f[2] + 1.0).abs() < 1e-12);
        // Positive tail force yaws right.
        let t = Actuators {
            tail_n: 0.2,
            ..Default::default()
        };
        let f = t.body_force(&p);
        assert!((f[5] - 0.5).abs() < 1e-12 && (f[1] + 0.2).abs() < 1e-12);
        // Forward thrust below the CB pitches the nose up.
        let f = Actuators {
            thrust_n: 1.0,
            ..Default::default()
        }
        .body_force(&p);
        assert!((f[4] - 1.2).abs() < 1e-12);
    }

    #[test]
    fn lag_moves_towards_the_command() {
        let p = Params::default();
        let now = Actuators::default();
        let cmd = Actuators {
            thrust_n: 0.6,
            vector_rad: -0.5,
            tail_n: 0.1,
        };
        let r = now.lag_rates(&cmd, &p);
        assert!((r[0] - 2.0).abs() < 1e-12);
        assert!((r[1] + 1.0).abs() < 1e-12);
        assert!(r[2] > 0.0);
    }
}
