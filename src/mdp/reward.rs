//! Rewards (paper section III-E, eqs. 12-13, spec "Rewards").
//!
//! - Goal cell entered: `r_goal`; OUT: `r_out`; obstacle cell entered: `r_obstacle`.
//! - Hill climbing: for every in-grid, non-terminal successor `s'`, `r_steep` when
//!   `|θ(s') - θ(s)| > dθ_max(s)` (eq. 12), with `θ(s) = atan(∇Zg · (cos ψ, sin ψ))` at the
//!   cell centre and `dθ_max(s) = a_h T / g(s)` (eq. 13, the paper's small-angle form),
//!   `g(s) = v_x0 + f(s) · (cos ψ, sin ψ)`; no limit when `g(s) <= 0.05 m/s`.
//!
//! The mission's `steep_rule` picks the steepness test: these equations (`paper`, the
//! default), the climb check of [`super::climb_demand`] (`climb`), or either (`both`);
//! [`crate::mission::SteepRule::judge`] combines the verdicts.

/// Below this ground speed (m/s) the climb-angle change is not limited (spec, eq. 13).
pub const MIN_GROUND_SPEED: f64 = 0.05;

/// `θ(s) = atan(∇Zg · (cos ψ, sin ψ))`, radians: the climb angle along the heading (eq. 12).
pub fn climb_angle(gradient: [f64; 2], psi_deg: f64) -> f64 {
    let p = psi_deg.to_radians();
    (gradient[0] * p.cos() + gradient[1] * p.sin()).atan()
}

/// `g(s) = v_x0 + f · (cos ψ, sin ψ)`, m/s: the speed over ground along the heading.
pub fn ground_speed(v_x0: f64, wind: [f64; 2], psi_deg: f64) -> f64 {
    let p = psi_deg.to_radians();
    v_x0 + wind[0] * p.cos() + wind[1] * p.sin()
}

/// `dθ_max(s) = a_h T / g(s)`, radians (eq. 13), or `None` (no limit) when `g <= 0.05 m/s`.
pub fn max_climb_change(a_h: f64, period_s: f64, ground_speed: f64) -> Option<f64> {
    (ground_speed > MIN_GROUND_SPEED).then(|| a_h * period_s / ground_speed)
}

/// Whether a transition from climb angle `theta` to `theta_next` is steep (eq. 12 vs eq. 13).
pub fn is_steep(theta: f64, theta_next: f64, max_change: Option<f64>) -> bool {
    max_change.is_some_and(|m| (theta_next - theta).abs() > m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn climb_angle_along_and_across_a_slope() {
        // Slope 1 towards +x: climbing 45° heading north, 0° heading east, -45° south.
        assert!((climb_angle([1.0, 0.0], 0.0) - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!(climb_angle([1.0, 0.0], 90.0).abs() < 1e-12);
        assert!((climb_angle([1.0, 0.0], 180.0) + std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!((climb_angle([0.0, 0.03], 90.0) - 0.03_f64.atan()).abs() < 1e-15);
    }

    #[test]
    fn max_change_is_ah_t_over_ground_speed() {
        // Paper: a_h = 0.02, T = 20; heading 180° (south) against a wind of 0.4 m/s towards
        // +x (north): g = 1 - 0.4 = 0.6.
        let g = ground_speed(1.0, [0.4, 0.0], 180.0);
        assert!((g - 0.6).abs() < 1e-12);
        let m = max_climb_change(0.02, 20.0, g).unwrap();
        assert!((m - 0.4 / 0.6).abs() < 1e-12);
        assert_eq!(max_climb_change(0.02, 20.0, 0.05), None);
        assert_eq!(max_climb_change(0.02, 20.0, -0.3), None);
    }

    #[test]
    fn steep_only_beyond_the_limit_and_never_without_one() {
        assert!(is_steep(0.0, 0.5, Some(0.4)));
        assert!(is_steep(0.5, 0.0, Some(0.4)));
        assert!(!is_steep(0.0, 0.4, Some(0.4)));
        assert!(!is_steep(0.0, 1.5, None));
    }
}
