//! Allocation of the wanted surge and heave body forces to the vectoring thrusters' total
//! thrust `M_th` and vector angle `δ` (thrust axis `(cos δ, 0, −sin δ)`).

/// Limits of the vectoring thrusters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustLimits {
    pub thrust_max_n: f64,
    pub thrust_min_n: f64,
    pub vector_max_rad: f64,
}

/// The allocated thrust, vector angle, and the thrust direction in use (`+1` forward, `−1`
/// reversed) to feed back into the next allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    pub thrust_n: f64,
    pub vector_rad: f64,
    pub direction: f64,
}

/// How much closer (as a fraction of the wanted force's magnitude) the other thrust direction
/// must bring the delivered force to the wanted one before the thrust reverses: hysteresis, so
/// a hovering vehicle does not flip its thrusters through 180° at every sign change of a tiny
/// surge force, nor when air-data noise swings the surge force about while it climbs.
const REVERSE_HYSTERESIS: f64 = 0.2;

/// Thrust and vector angle giving body force `(fx, fz)` (N; z down), or the closest force the
/// limits allow. `previous` is the last allocation's `direction` and `vector_rad` (kept when no
/// force is wanted, so the servo does not move).
///
/// Each thrust direction points the thrust axis along `±F` within the servo's range and thrusts
/// the projection of `F` on that axis within the thrust limits; the direction in use is kept
/// unless the other one delivers a force closer to `F` by [`REVERSE_HYSTERESIS`] of `|F|`.
/// While both meet `F` exactly that is the surge force pointing the other way by more than
/// that fraction (the servo cannot point the thrust backwards, so the current direction misses
/// by all of the surge force); when the force is more than the reverse limit gives, e.g. a
/// climb demanded while hovering with the thrust reversed, it is the forward thrust's larger
/// force, which a hysteresis on the surge force's sign alone never chose.
pub fn allocate(fx: f64, fz: f64, previous: &Allocation, lim: &ThrustLimits) -> Allocation {
    let mag = fx.hypot(fz);
    if !mag.is_finite() || mag < 1e-9 {
        return Allocation {
            thrust_n: 0.0,
            ..*previous
        };
    }
    let forward = along(fx, fz, mag, 1.0, lim);
    if lim.thrust_min_n >= 0.0 {
        return forward.0;
    }
    let reversed = along(fx, fz, mag, -1.0, lim);
    let (keep, other) = if previous.direction < 0.0 {
        (reversed, forward)
    } else {
        (forward, reversed)
    };
    if miss(&other, fx, fz) < miss(&keep, fx, fz) - REVERSE_HYSTERESIS * mag {
        other.0
    } else {
        keep.0
    }
}

/// The allocation for one thrust `direction` (`+1` forward, `−1` reversed): the thrust axis
/// along `direction × F` within the servo's range, the thrust the projection of `F` on it
/// within the thrust limits; with the vector angle's `(sin, cos)`, which [`miss`] needs again.
///
/// `mag` is `|F|`: the sine and cosine of an angle the servo's range did not clip are those of
/// `F` itself, `(−d fz, d fx) / |F|` (to a rounding error of `sin_cos` of the angle), and cost
/// no library call.
fn along(
    fx: f64,
    fz: f64,
    mag: f64,
    direction: f64,
    lim: &ThrustLimits,
) -> (Allocation, (f64, f64)) {
    let (y, x) = (-direction * fz, direction * fx);
    let pointed = y.atan2(x);
    let vector_rad = pointed.clamp(-lim.vector_max_rad, lim.vector_max_rad);
    let (s, c) = if vector_rad == pointed {
        (y / mag, x / mag)
    } else {
        vector_rad.sin_cos()
    };
    let thrust_n = (fx * c - fz * s).clamp(lim.thrust_min_n, lim.thrust_max_n);
    let a = Allocation {
        thrust_n,
        vector_rad,
        direction,
    };
    (a, (s, c))
}

/// How far the force an allocation (and its vector angle's `(sin, cos)`) delivers is from the
/// wanted `(fx, fz)`, N.
fn miss(&(a, (s, c)): &(Allocation, (f64, f64)), fx: f64, fz: f64) -> f64 {
    (a.thrust_n * c - fx).hypot(-a.thrust_n * s - fz)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: ThrustLimits = ThrustLimits {
        thrust_max_n: 1.0,
        thrust_min_n: -0.5,
        vector_max_rad: std::f64::consts::FRAC_PI_2,
    };
    const FWD: Allocation = Allocation {
        thrust_n: 0.0,
        vector_rad: 0.0,
        direction: 1.0,
    };

    fn force(a: &Allocation) -> (f64, f64) {
        (
            a.thrust_n * a.vector_rad.cos(),
            -a.thrust_n * a.vector_rad.sin(),
        )
    }

    /// The sine and cosine `along` takes from the force are those of its angle, to a
    /// rounding error, whether the servo's range clips the angle or not.
    #[test]
    fn the_vector_angles_sine_and_cosine_are_the_forces_direction() {
        let narrow = ThrustLimits {
            vector_max_rad: 0.6,
            ..LIM
        };
        let mut differ = 0;
        for i in 0..2000 {
            let a = f64::from(i) * 0.00314 - std::f64::consts::PI;
            let (fx, fz) = (0.7 * a.cos(), -0.7 * a.sin());
            let mag = fx.hypot(fz);
            for lim in [&LIM, &narrow] {
                for d in [1.0, -1.0] {
                    let (al, (s, c)) = along(fx, fz, mag, d, lim);
                    let (ws, wc) = al.vector_rad.sin_cos();
                    assert!(
                        (s - ws).abs() <= 4e-16 && (c - wc).abs() <= 4e-16,
                        "{a} {d}"
                    );
                    differ += usize::from(s != ws || c != wc);
                }
            }
        }
        assert!(differ > 0, "never took the force's direction");
    }

    #[test]
    fn reachable_forces_are_met_exactly() {
        for (fx, fz) in [
            (0.3, 0.0),
            (0.3, -0.4),
            (0.1, 0.4),
            (0.0, -0.5),
            (-0.3, 0.1),
        ] {
            let a = allocate(fx, fz, &FWD, &LIM);
            let (gx, gz) = force(&a);
            assert!(
                (gx - fx).abs() < 1e-12 && (gz - fz).abs() < 1e-12,
                "{fx},{fz} -> {a:?}"
            );
        }
        // Climb at cruise: tilt upwards.
        let a = allocate(0.12, -0.44, &FWD, &LIM);
        assert!(a.vector_rad > 1.0 && a.thrust_n > 0.0);
    }

    #[test]
    fn limits_cut_magnitude_and_keep_direction() {
        let a = allocate(3.0, -4.0, &FWD, &LIM);
        assert!((a.thrust_n - 1.0).abs() < 1e-12);
        let (gx, gz) = force(&a);
        assert!((gz / gx - (-4.0 / 3.0)).abs() < 1e-9);
        // Reverse thrust is weaker.
        let a = allocate(-2.0, 0.0, &FWD, &LIM);
        assert!((a.thrust_n + 0.5).abs() < 1e-12 && a.direction == -1.0);
    }

    #[test]
    fn hysteresis_keeps_the_direction_near_pure_heave() {
        let rev = Allocation {
            direction: -1.0,
            ..FWD
        };
        // Slightly forward surge while reversed: stays reversed; the heave force is met and the
        // small surge force waits until it leaves the hysteresis band.
        let a = allocate(0.05, -0.4, &rev, &LIM);
        assert_eq!(a.direction, -1.0);
        let (gx, gz) = force(&a);
        assert!(gx.abs() < 1e-9 && (gz + 0.4).abs() < 1e-9, "{a:?}");
        let a = allocate(0.2, -0.4, &rev, &LIM);
        assert_eq!(a.direction, 1.0);
        // No force wanted: no thrust, servo left where it was.
        let keep = Allocation {
            thrust_n: 0.4,
            vector_rad: 0.7,
            direction: 1.0,
        };
        let a = allocate(0.0, 0.0, &keep, &LIM);
        assert_eq!((a.thrust_n, a.vector_rad), (0.0, 0.7));
    }

    const REV: Allocation = Allocation {
        thrust_n: -0.3,
        vector_rad: 0.0,
        direction: -1.0,
    };

    /// "Slow down and climb": hovering with the thrust reversed (it braked), a climb asks more
    /// than the 0.5 N reverse limit; the forward thrust gives all of it.
    #[test]
    fn a_large_heave_force_turns_the_thrust_forward() {
        let a = allocate(0.02, -0.9, &REV, &LIM);
        assert_eq!(a.direction, 1.0);
        let (gx, gz) = force(&a);
        assert!((gx - 0.02).abs() < 1e-9 && (gz + 0.9).abs() < 1e-9, "{a:?}");
        // Beyond the forward limit too: all of the forward thrust, pointed along the force.
        let a = allocate(0.0, -1.5, &REV, &LIM);
        assert!(
            a.direction == 1.0 && (a.thrust_n - 1.0).abs() < 1e-12,
            "{a:?}"
        );
        // A heave force the reversed thrust meets, or nearly meets, stays reversed: no flip of
        // the thrusters for 0.1 N.
        let a = allocate(0.02, -0.45, &REV, &LIM);
        assert_eq!(a.direction, -1.0);
        let (gx, gz) = force(&a);
        assert!(gx.abs() < 1e-9 && (gz + 0.45).abs() < 1e-9, "{a:?}");
        assert_eq!(allocate(0.0, -0.6, &REV, &LIM).direction, -1.0);
        assert_eq!(allocate(0.0, -0.7, &REV, &LIM).direction, 1.0);
    }

    /// Climbing at full thrust, a surge force swinging backwards (air-data noise on the
    /// airspeed) does not reverse the thrust: reversed, the climb would lose half its force.
    #[test]
    fn a_backward_surge_force_in_a_full_climb_keeps_the_thrust_forward() {
        let a = allocate(-0.3, -1.0, &FWD, &LIM);
        assert_eq!(a.direction, 1.0);
        let (gx, gz) = force(&a);
        assert!(gx.abs() < 1e-9 && (gz + 1.0).abs() < 1e-9, "{a:?}");
        // Braking with little heave still reverses.
        assert_eq!(allocate(-0.3, -0.1, &FWD, &LIM).direction, -1.0);
    }

    /// Over a sweep of wanted forces from either direction: the force delivered is within the
    /// limits, and never further from the wanted one than the other direction's by more than
    /// the hysteresis.
    #[test]
    fn the_delivered_force_is_the_closer_within_the_hysteresis() {
        for prev in [FWD, REV] {
            for i in -12..=12 {
                for j in -12..=12 {
                    let (fx, fz) = (0.1 * i as f64, 0.1 * j as f64);
                    let mag = fx.hypot(fz);
                    if mag == 0.0 {
                        continue;
                    }
                    let a = allocate(fx, fz, &prev, &LIM);
                    assert!(
                        (LIM.thrust_min_n..=LIM.thrust_max_n).contains(&a.thrust_n)
                            && a.vector_rad.abs() <= LIM.vector_max_rad,
                        "{fx},{fz} -> {a:?}"
                    );
                    let best = miss(&along(fx, fz, mag, 1.0, &LIM), fx, fz).min(miss(
                        &along(fx, fz, mag, -1.0, &LIM),
                        fx,
                        fz,
                    ));
                    let got = miss(&(a, a.vector_rad.sin_cos()), fx, fz);
                    assert!(
                        got <= best + REVERSE_HYSTERESIS * mag + 1e-12,
                        "{fx},{fz} from {prev:?}: misses by {got}, {best} possible"
                    );
                }
            }
        }
    }
}
