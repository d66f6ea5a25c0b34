//! Kinematics: body ↔ local NED rotation and Euler-angle rates (ZYX convention: yaw ψ, pitch θ,
//! roll φ, as MAVLink `ATTITUDE`).

use nalgebra::{Matrix3, Vector3};

/// Sines and cosines of `(φ, θ, ψ)`, computed once per state and shared by the rotation, the
/// Euler rates and the restoring forces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trig {
    pub sf: f64,
    pub cf: f64,
    pub st: f64,
    pub ct: f64,
    pub sp: f64,
    pub cp: f64,
}

impl Trig {
    pub fn new(euler: &Vector3<f64>) -> Trig {
        let (sf, cf) = euler[0].sin_cos();
        let (st, ct) = euler[1].sin_cos();
        let (sp, cp) = euler[2].sin_cos();
        Trig {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        }
    }
}

/// `R = Rz(ψ) Ry(θ) Rx(φ)`: body-frame vectors to NED (`v_ned = R v_body`).
pub fn body_to_ned(euler: &Vector3<f64>) -> Matrix3<f64> {
    rotation(&Trig::new(euler))
}

/// [`body_to_ned`] from precomputed [`Trig`].
pub fn rotation(t: &Trig) -> Matrix3<f64> {
    let Trig {
        sf,
        cf,
        st,
        ct,
        sp,
        cp,
    } = *t;
    Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// Euler-angle rates `(φ̇, θ̇, ψ̇)` from body rates `(p, q, r)`.
pub fn euler_rates(euler: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    euler_rates_trig(&Trig::new(euler), w)
}

/// [`euler_rates`] from precomputed [`Trig`].
pub fn euler_rates_trig(t: &Trig, w: &Vector3<f64>) -> Vector3<f64> {
    let Trig { sf, cf, st, ct, .. } = *t;
    let tt = st / ct;
    Vector3::new(
        w[0] + sf * tt * w[1] + cf * tt * w[2],
        cf * w[1] - sf * w[2],
        (sf * w[1] + cf * w[2]) / ct,
    )
}

/// Wrap an angle to `(-π, π]`.
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut x = a.rem_euclid(two_pi);
    if x > std::f64::consts::PI {
        x -= two_pi;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn rotation_matches_nalgebra_and_is_orthonormal() {
        let e = Vector3::new(0.1, -0.2, 2.5);
        let r = body_to_ned(&e);
        let n = Rotation3::from_euler_angles(e[0], e[1], e[2]);
        assert!((r - n.matrix()).norm() < 1e-12);
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
        // Heading 90°: body forward is east.
        let r = body_to_ned(&Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        let v = r * Vector3::new(1.0, 0.0, 0.0);
        assert!((v - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn level_euler_rates_are_body_rates() {
        let w = Vector3::new(0.01, 0.02, 0.03);
        assert!((euler_rates(&Vector3::new(0.0, 0.0, 1.0), &w) - w).norm() < 1e-15);
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-15);
    }
}
