//! Added mass of a prolate spheroid: Lamb's k-factors (Lamb 1918, "The inertia coefficients
//! of an ellipsoid moving in fluid"), as given in the project's blimp-model notes.

/// Lamb's inertia coefficients for a prolate spheroid: `k1` axial, `k2` transverse, `k'`
/// rotational (about a transverse axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LambFactors {
    pub k1: f64,
    pub k2: f64,
    pub k_prime: f64,
}

impl LambFactors {
    /// The factors for fineness ratio `a / b > 1` (length over diameter).
    ///
    /// With `e = sqrt(1 − b²/a²)`: `α0 = 2(1−e²)/e³ (½ ln((1+e)/(1−e)) − e)`,
    /// `β0 = 1/e² − (1−e²)/(2e³) ln((1+e)/(1−e))`, `k1 = α0/(2−α0)`, `k2 = β0/(2−β0)`,
    /// `k' = e⁴(β0−α0) / ((2−e²)[2e² − (2−e²)(β0−α0)])`.
    pub fn for_fineness(fineness: f64) -> LambFactors {
        let e2 = 1.0 - 1.0 / (fineness * fineness);
        let e = e2.sqrt();
        let ln = ((1.0 + e) / (1.0 - e)).ln();
        let alpha0 = 2.0 * (1.0 - e2) / (e2 * e) * (0.5 * ln - e);
        let beta0 = 1.0 / e2 - (1.0 - e2) / (2.0 * e2 * e) * ln;
        let d = beta0 - alpha0;
        LambFactors {
            k1: alpha0 / (2.0 - alpha0),
            k2: beta0 / (2.0 - beta0),
            k_prime: e2 * e2 * d / ((2.0 - e2) * (2.0 * e2 - (2.0 - e2) * d)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_values_from_the_notes() {
        for (f, k1, k2, kp) in [
            (3.0, 0.122, 0.804, 0.466),
            (4.0, 0.082, 0.860, 0.608),
            (5.0, 0.059, 0.894, 0.700),
        ] {
            let k = LambFactors::for_fineness(f);
            assert!((k.k1 - k1).abs() < 5e-4, "fineness {f}: k1 {}", k.k1);
            assert!((k.k2 - k2).abs() < 5e-4, "fineness {f}: k2 {}", k.k2);
            assert!(
                (k.k_prime - kp).abs() < 5e-4,
                "fineness {f}: k' {}",
                k.k_prime
            );
        }
    }

    #[test]
    fn slender_limit_tends_to_cylinder() {
        // A very slender spheroid: k1 → 0, k2 → 1.
        let k = LambFactors::for_fineness(100.0);
        assert!(k.k1 < 0.002 && k.k2 > 0.998);
    }
}
