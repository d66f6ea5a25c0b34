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

/// Fraction of the force magnitude by which the surge force must point the other way before
/// the thrust reverses: hysteresis, so a hovering vehicle does not flip its thrusters through
/// 180° at every sign change of a tiny surge force.
const REVERSE_HYSTERESIS: f64 = 0.2;

/// Thrust and vector angle giving body force `(fx, fz)` (N; z down), or its best approximation
/// within the limits (direction kept, magnitude cut). `previous` is the last allocation's
/// `direction` and `vector_rad` (kept when no force is wanted, so the servo does not move).
pub fn allocate(fx: f64, fz: f64, previous: &Allocation, lim: &ThrustLimits) -> Allocation {
    let mag = fx.hypot(fz);
    if !mag.is_finite() || mag < 1e-9 {
        return Allocation {
            thrust_n: 0.0,
            ..*previous
        };
    }
    let direction = if lim.thrust_min_n >= 0.0 || fx > REVERSE_HYSTERESIS * mag {
        1.0
    } else if fx < -REVERSE_HYSTERESIS * mag {
        -1.0
    } else {
        previous.direction
    };
    // Point the thrust axis along ±F, within the servo's range.
    let vector_rad = (-direction * fz)
        .atan2(direction * fx)
        .clamp(-lim.vector_max_rad, lim.vector_max_rad);
    let (s, c) = vector_rad.sin_cos();
    // Thrust along the axis: the projection of F on it.
    let along = fx * c - fz * s;
    let thrust_n = along.clamp(lim.thrust_min_n, lim.thrust_max_n);
    Allocation {
        thrust_n,
        vector_rad,
        direction,
    }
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
}
