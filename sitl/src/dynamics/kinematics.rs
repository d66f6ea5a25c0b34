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
        Trig::of_pairs([euler[0].sin_cos(), euler[1].sin_cos(), euler[2].sin_cos()])
    }

    /// From the `(sin, cos)` of roll, pitch and yaw.
    fn of_pairs([(sf, cf), (st, ct), (sp, cp)]: [(f64, f64); 3]) -> Trig {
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

/// Largest `|a − b|` for which [`sin_cos_near`] uses the angle sums, rad: 1/64, some 30 times
/// the most an RK4 stage turns (2 rad/s for half of a 0.01 s step), where the series below are
/// exact to far below a rounding error (the first term left out is `δ⁹/9!`, 1e-22 of `δ`).
pub const NEAR_RAD: f64 = 1.0 / 64.0;

/// `(sin a, cos a)` from the sine and cosine `(sb, cb)` of a nearby angle `b`, by the angle
/// sums `sin(b + δ) = sb + (sb (cos δ − 1) + cb sin δ)` (and the cosine's likewise) with `δ =
/// a − b` and short Taylor series for `sin δ` and `cos δ − 1`: a dozen multiplications instead
/// of a library `sin_cos`, which the RK4 stages called three times each for angles within a
/// few thousandths of a radian of the step's start. Within a rounding error of `a.sin_cos()`
/// (both are within one unit in the last place of the true values; they differ in the last bit
/// now and then); falls back to it when `|δ|` exceeds [`NEAR_RAD`] or is not finite.
pub fn sin_cos_near(a: f64, b: f64, (sb, cb): (f64, f64)) -> (f64, f64) {
    let d = a - b;
    if d.is_nan() || d.abs() > NEAR_RAD {
        return a.sin_cos();
    }
    // Horner forms of δ − δ³/3! + δ⁵/5! − δ⁷/7! and −δ²/2! + δ⁴/4! − δ⁶/6! + δ⁸/8!, by
    // multiplications only (a division costs as much as a dozen).
    let d2 = d * d;
    let sin_d = d + d * d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0)));
    let cos_d_1 = d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40320.0))));
    (
        sb + (sb * cos_d_1 + cb * sin_d),
        cb + (cb * cos_d_1 - sb * sin_d),
    )
}

impl Trig {
    /// The sines and cosines of `euler` from those (`of`) of a nearby attitude `from`, angle
    /// by angle with [`sin_cos_near`]: an angle whose bits did not change keeps its values
    /// exactly, one that moved a little gets them to a rounding error of the library's, one
    /// that moved far (a yaw wrapped through ±π) the library's own.
    pub fn near(euler: &Vector3<f64>, from: &Vector3<f64>, of: &Trig) -> Trig {
        let angle = |a: f64, b: f64, sc: (f64, f64)| {
            if a.to_bits() == b.to_bits() {
                sc
            } else {
                sin_cos_near(a, b, sc)
            }
        };
        Trig::of_pairs([
            angle(euler[0], from[0], (of.sf, of.cf)),
            angle(euler[1], from[1], (of.st, of.ct)),
            angle(euler[2], from[2], (of.sp, of.cp)),
        ])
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

    /// The angle sums agree with the library's `sin_cos` to a rounding error over every
    /// angle a state holds and every offset a stage makes, and fall back to it beyond.
    #[test]
    fn sin_cos_near_is_sin_cos_to_a_rounding_error() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut worst = 0.0f64;
        let mut differ = 0;
        for i in 0..200_000 {
            let b: f64 = rng.random_range(-3.5..3.5);
            let d: f64 = if i % 4 == 0 {
                rng.random_range(-1e-6..1e-6)
            } else {
                rng.random_range(-NEAR_RAD..NEAR_RAD)
            };
            let a = b + d;
            let (s, c) = sin_cos_near(a, b, b.sin_cos());
            let (ws, wc) = a.sin_cos();
            let err = (s - ws).abs().max((c - wc).abs());
            differ += usize::from(err > 0.0);
            worst = worst.max(err);
        }
        assert!(worst <= 2.3e-16, "worst {worst:e}");
        assert!(
            differ > 0,
            "a series this short cannot be bit-exact everywhere"
        );
        // Same angle: the same bits back; far: the library's own.
        assert_eq!(sin_cos_near(0.3, 0.3, 0.3f64.sin_cos()), 0.3f64.sin_cos());
        assert_eq!(sin_cos_near(1.0, 0.9, 0.9f64.sin_cos()), 1.0f64.sin_cos());
        assert!(sin_cos_near(f64::NAN, 0.9, 0.9f64.sin_cos()).0.is_nan());
    }

    #[test]
    fn level_euler_rates_are_body_rates() {
        let w = Vector3::new(0.01, 0.02, 0.03);
        assert!((euler_rates(&Vector3::new(0.0, 0.0, 1.0), &w) - w).norm() < 1e-15);
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-15);
    }
}
