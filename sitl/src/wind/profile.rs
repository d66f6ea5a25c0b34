//! Pure formulas of the analytic wind: the log-law boundary layer and the low-hill speed-up.

/// Von Kármán's constant.
pub const KARMAN: f64 = 0.41;

/// Log law `U(z) = (u*/κ) ln((z + z0)/z0)` scaled so that `U(z_ref) = u_ref`, constant above
/// `z_ref` (the free stream), zero at and below the ground. `z` is height above ground.
pub fn log_law(z: f64, z0: f64, z_ref: f64, u_ref: f64) -> f64 {
    if z <= 0.0 {
        return 0.0;
    }
    if z >= z_ref {
        return u_ref;
    }
    u_ref * ((z + z0) / z0).ln() / ((z_ref + z0) / z0).ln()
}

/// Friction velocity `u* = κ U(z_ref) / ln((z_ref + z0)/z0)`.
pub fn friction_velocity(z0: f64, z_ref: f64, u_ref: f64) -> f64 {
    KARMAN * u_ref / ((z_ref + z0) / z0).ln()
}

/// Fractional speed-up over a low hill (Jackson-Hunt / the low-hill guidelines):
/// `ΔS = B (h/L) exp(−A z/L)`, capped to `[floor, cap]` because steep hills are beyond linear
/// theory. `relief` is the height of the point above the terrain averaged along the wind (a
/// hill height `h`, negative in valleys), `l` the half-length at half height.
pub fn speed_up(relief: f64, l: f64, z: f64, b: f64, a: f64, floor: f64, cap: f64) -> f64 {
    (b * relief / l * (-a * z.max(0.0) / l).exp()).clamp(floor, cap)
}

/// `3t² − 2t³` on `[0, 1]`, clamped outside: the smooth blend used everywhere.
pub fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_law_check_values() {
        // Notes: 0.4 m/s at 10 m with z0 = 0.05 m gives u* ≈ 0.031 m/s.
        assert!((friction_velocity(0.05, 10.0, 0.4) - 0.031).abs() < 0.0005);
        assert!((log_law(10.0, 0.05, 10.0, 0.4) - 0.4).abs() < 1e-12);
        // At 5 m: ln(101)/ln(201) of 0.4 ≈ 0.348 (CFD: 0.33 upstream).
        assert!((log_law(5.0, 0.05, 10.0, 0.4) - 0.4 * 101f64.ln() / 201f64.ln()).abs() < 1e-12);
        assert_eq!(log_law(30.0, 0.05, 10.0, 0.4), 0.4);
        assert_eq!(log_law(-1.0, 0.05, 10.0, 0.4), 0.0);
    }

    #[test]
    fn speed_up_is_capped_and_decays() {
        // A low hill: h/L = 0.2 at the surface gives B h/L = 0.32.
        assert!((speed_up(5.0, 25.0, 0.0, 1.6, 4.0, -0.5, 0.6) - 0.32).abs() < 1e-12);
        assert!(speed_up(5.0, 25.0, 10.0, 1.6, 4.0, -0.5, 0.6) < 0.32 * 0.21);
        assert_eq!(speed_up(30.0, 25.0, 0.0, 1.6, 4.0, -0.5, 0.6), 0.6);
        assert_eq!(speed_up(-30.0, 25.0, 0.0, 1.6, 4.0, -0.5, 0.6), -0.5);
        assert_eq!(smoothstep(-1.0), 0.0);
        assert_eq!(smoothstep(0.5), 0.5);
        assert_eq!(smoothstep(2.0), 1.0);
    }
}
