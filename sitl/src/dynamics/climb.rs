//! PURE: the airframe's steady climb rate through the air at a given airspeed, from the
//! parameter file alone: how fast this airship can climb when it holds that airspeed and puts
//! everything else its thrusters have into the climb.
//!
//! It is the heave force balance of the nonlinear model ([`super::nonlinear`]) in steady,
//! level-attitude flight: the thrust left after the surge drag at that airspeed, pointed as
//! far up as the vectoring servo allows, against the hull's cross-flow drag
//! `crossflow_k w|w| + Z_w w`, the tail fins' normal force on the heave cross flow (the same
//! [`fin_normal_force`] the dynamics use, so stall is included) and the heaviness (weight less
//! buoyancy). The result is also limited by the flight controller's `climb_max_mps`, which it
//! never asks beyond. The pitch trim the climb needs (a degree or so on the default vehicle)
//! and the added-mass coupling it brings are left out; the SITL's measured climb agrees within
//! a few per cent (`tests/climb.rs`).

use super::fins::fin_normal_force;
use super::params::Derived;

/// Steps of the scan for the first balance point between no climb and `climb_max_mps`: the fin
/// force past the stall falls as the climb steepens, so the needed force need not rise
/// monotonically, and the airship settles at the FIRST climb rate where it runs out of thrust.
const SCAN_STEPS: usize = 500;

/// The steady climb rate through the air, m/s (positive up), when holding `airspeed_mps` of
/// air-relative surge, at the weigh-off buoyancy (the parameter file's `hull.heaviness_n`).
/// 0 when nothing is left for the climb (the surge drag takes all the thrust, or the hull is
/// too heavy), `controller.climb_max_mps` when the thrust would give more.
pub fn steady_climb_mps(d: &Derived, airspeed_mps: f64) -> f64 {
    steady_climb_with_heaviness(d, airspeed_mps, d.params.hull.heaviness_n)
}

/// [`steady_climb_mps`] with the hull `heaviness_n` heavier than buoyant (N; negative:
/// lighter), e.g. after climbing in a lapsing atmosphere, where the envelope has lost lift.
pub fn steady_climb_with_heaviness(d: &Derived, airspeed_mps: f64, heaviness_n: f64) -> f64 {
    let p = &d.params;
    let climb_max = p.controller.climb_max_mps;
    let u = airspeed_mps;
    if !u.is_finite() || !heaviness_n.is_finite() {
        return 0.0;
    }
    let up = vertical_thrust_left(d, u) - heaviness_n;
    if up <= 0.0 {
        return 0.0;
    }
    let lin_w = p.drag.linear[2];
    // The upward force a steady climb at `c` m/s needs (body z is down: the air flows at
    // w_r = −c, and the fins' normal force pushes down).
    let needed = |c: f64| d.crossflow_k * c * c + lin_w * c + fin_normal_force(&d.fin_plane, u, -c);
    let step = climb_max / SCAN_STEPS as f64;
    let mut lo = 0.0;
    for k in 1..=SCAN_STEPS {
        let hi = k as f64 * step;
        if needed(hi) >= up {
            // Bisect the balance inside [lo, hi]: needed(lo) < up <= needed(hi).
            let (mut a, mut b) = (lo, hi);
            for _ in 0..60 {
                let mid = 0.5 * (a + b);
                if needed(mid) >= up {
                    b = mid;
                } else {
                    a = mid;
                }
            }
            return 0.5 * (a + b);
        }
        lo = hi;
    }
    climb_max
}

/// The upward force the main thrusters have left while they hold airspeed `u` against the surge
/// drag `axial_k u|u| + X_u u`: the thrust vector `(D, −up)` within the thrust limit (the
/// forward limit for a forward drag, the reverse one for a backward drag) and within the
/// vectoring servo's range (`up <= |D| tan δ_max`). 0 when the drag alone takes all the thrust.
pub fn vertical_thrust_left(d: &Derived, u: f64) -> f64 {
    let t = &d.params.thrusters;
    let drag = d.axial_k * u * u.abs() + d.params.drag.linear[0] * u;
    let limit = if drag >= 0.0 {
        t.thrust_max_n
    } else {
        -t.thrust_min_n
    };
    if drag.abs() >= limit {
        return 0.0;
    }
    let by_thrust = (limit * limit - drag * drag).sqrt();
    let vector_max = t.vector_max_deg.to_radians();
    if vector_max >= std::f64::consts::FRAC_PI_2 {
        by_thrust
    } else {
        by_thrust.min(drag.abs() * vector_max.tan())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Params;

    fn derived(overrides: &[(&str, &str)]) -> Derived {
        let o: Vec<(String, String)> = overrides
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        Derived::new(Params::default().with_overrides(&o).unwrap())
    }

    /// The default vehicle at 1 m/s by hand: surge drag 0.117 + 0.02 = 0.137 N leaves
    /// √(1 − 0.137²) = 0.9906 N; 2.405 c² + (0.05 + 2.468) c = 0.9906 gives c = 0.3048 m/s.
    #[test]
    fn the_default_vehicle_at_cruise_by_hand() {
        let d = derived(&[]);
        let drag = d.axial_k + 0.02;
        let up = (1.0 - drag * drag).sqrt();
        let b = 0.05 + d.fin_k;
        let c = (-b + (b * b + 4.0 * d.crossflow_k * up).sqrt()) / (2.0 * d.crossflow_k);
        let got = steady_climb_mps(&d, 1.0);
        assert!((got - c).abs() < 1e-9, "{got} vs {c}");
        assert!((got - 0.305).abs() < 0.005, "{got}");
    }

    /// Hovering in the air the fins give nothing (attached flow, no surge) and all of the
    /// thrust climbs: 2.405 c² + 0.05 c = 1 gives 0.63 m/s, more than the controller's
    /// 0.5 m/s, which is what binds.
    #[test]
    fn hovering_the_controller_limit_binds() {
        let d = derived(&[]);
        assert_eq!(steady_climb_mps(&d, 0.0), 0.5);
        let d = derived(&[("controller.climb_max_mps", "1.0")]);
        let c = steady_climb_mps(&d, 0.0);
        let want = (-0.05 + (0.0025f64 + 4.0 * d.crossflow_k).sqrt()) / (2.0 * d.crossflow_k);
        assert!((c - want).abs() < 1e-9 && (c - 0.63).abs() < 0.01, "{c}");
    }

    #[test]
    fn faster_is_flatter_and_heavier_is_slower() {
        let d = derived(&[]);
        let mut prev = f64::INFINITY;
        for u in [0.25, 0.5, 1.0, 1.5, 2.0] {
            let c = steady_climb_mps(&d, u);
            assert!(c > 0.0 && c < prev, "{u} m/s: {c}");
            prev = c;
        }
        let neutral = steady_climb_mps(&d, 1.0);
        let heavy = steady_climb_with_heaviness(&d, 1.0, 0.3);
        let light = steady_climb_with_heaviness(&d, 1.0, -0.3);
        assert!(
            heavy < neutral && neutral < light,
            "{heavy} {neutral} {light}"
        );
        // Too heavy to climb, or too fast to have thrust left: no climb.
        assert_eq!(steady_climb_with_heaviness(&d, 1.0, 1.0), 0.0);
        assert_eq!(steady_climb_mps(&d, 3.0), 0.0);
        assert_eq!(steady_climb_mps(&d, f64::NAN), 0.0);
    }

    /// With stall the fin's push falls past the stall angle, so the needed force is not
    /// monotone in the climb rate; the airship settles where it first runs out of thrust.
    #[test]
    fn with_stall_the_first_balance_is_the_steady_climb() {
        let d = derived(&[("fins.stall_deg", "12")]);
        let c = steady_climb_mps(&d, 1.0);
        let up = vertical_thrust_left(&d, 1.0);
        let needed =
            |c: f64| d.crossflow_k * c * c + 0.05 * c + fin_normal_force(&d.fin_plane, 1.0, -c);
        assert!((needed(c) - up).abs() < 1e-6, "{c}: {} vs {up}", needed(c));
        for k in 0..100 {
            let below = c * k as f64 / 100.0;
            assert!(needed(below) < up, "{below} already balances");
        }
        // The stalled fins resist less than the linear fins would at that angle.
        assert!(fin_normal_force(&d.fin_plane, 1.0, -c) < d.fin_k * c);
    }

    /// A servo that cannot tilt the thrust all the way up limits the climb at low airspeed.
    #[test]
    fn the_vector_range_limits_the_upward_thrust() {
        let d = derived(&[("thrusters.vector_max_deg", "45")]);
        let drag = d.axial_k * 0.25 + 0.02 * 0.5;
        assert!((vertical_thrust_left(&d, 0.5) - drag).abs() < 1e-12);
        assert_eq!(vertical_thrust_left(&d, 0.0), 0.0);
        let full = derived(&[]);
        assert!(steady_climb_mps(&d, 0.5) < steady_climb_mps(&full, 0.5));
        // Backwards the reverse limit applies.
        let back = vertical_thrust_left(&full, -1.0);
        let drag = full.axial_k + 0.02;
        assert!((back - (0.25 - drag * drag).sqrt()).abs() < 1e-12);
    }
}
