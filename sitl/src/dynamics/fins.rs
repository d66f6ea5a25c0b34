//! PURE: the normal force of one plane of tail fins (the horizontal pair or the vertical pair)
//! in the local cross flow at the fins, with or without stall.
//!
//! The fins see the air-relative surge `u` and the local cross flow `v` (sway plus the turn's
//! `x_f r`, or heave minus `x_f q`), i.e. the speed `V = √(u² + v²)` at the angle of attack
//! `α = atan2(v, |u|)` ∈ [−90°, 90°]. The force normal to the fin plane is
//! `N = −½ ρ S V² C_N(α)` (opposing the cross flow).
//!
//! - **Attached flow** (the original vehicle, `fins.stall_deg = 90`): `C_N = C_Lα sin α cos α`,
//!   i.e. `N = −½ ρ S C_Lα |u| v` — linear lift at small α, which the linearised model of paper
//!   eqs. 4-5 and the controller's feed-forward also use. It grows to `C_Lα / 2` at 45° and
//!   vanishes in pure cross flow, where a real fin is a flat plate broadside to the air.
//! - **With stall** (`fins.stall_deg` below 90): past the stall angle `α₀` the flow separates and
//!   the fin becomes a flat plate, `C_N = C_N90 sin α` (Hoerner, Fluid-Dynamic Drag, ch. 3: the
//!   normal force of an inclined plate; `C_N90` ≈ 1.17 for a square plate broadside). The two
//!   are blended with the sigmoid of Beard & McLain (Small Unmanned Aircraft, 2012, eq. 4.10),
//!   `σ(α) = (1 + e^{−M(α−α₀)} + e^{M(α+α₀)}) / ((1 + e^{−M(α−α₀)})(1 + e^{M(α+α₀)}))`, which is
//!   ≈ 0 inside ±α₀ and ≈ 1 outside, with `M` = [`STALL_SHARPNESS_PER_RAD`].
//!
//! So stall costs the turn authority the linear fins overstate at 20-45° (a tight turn at low
//! airspeed, a gust across the tail) and adds the broadside force the linear fins miss when the
//! airship hangs in a cross wind (|u| → 0): the weathervane that turns a slow blimp downwind.

/// Transition rate of the stall blend, 1/rad: 50 (Beard & McLain's value) spreads the stall
/// over about ±3° around `α₀`.
pub const STALL_SHARPNESS_PER_RAD: f64 = 50.0;

/// One fin plane's coefficients, from the parameter file (`[fins]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinPlane {
    /// `½ ρ S C_Lα`, N·s²/m²: the attached-flow force is `−lift_k |u| v`.
    pub lift_k: f64,
    /// `½ ρ S C_N90`, N·s²/m²: the separated-flow force is `−plate_k V v`.
    pub plate_k: f64,
    /// The stall angle `α₀`, rad; `None`: attached flow at every angle (no stall).
    pub stall_rad: Option<f64>,
}

/// The fin plane's normal force, N (positive along the cross-flow axis), for air-relative
/// surge `u` and local cross flow `v`, m/s.
pub fn fin_normal_force(f: &FinPlane, u: f64, v: f64) -> f64 {
    let attached = -f.lift_k * u.abs() * v;
    let Some(a0) = f.stall_rad else {
        return attached;
    };
    let speed = u.hypot(v);
    if speed < 1e-9 {
        return 0.0;
    }
    let alpha = v.atan2(u.abs());
    let s = stall_blend(alpha, a0);
    (1.0 - s) * attached - s * f.plate_k * speed * v
}

/// Beard & McLain's blend `σ(α)`: 0 for attached flow (|α| well below `a0`), 1 for separated.
pub fn stall_blend(alpha: f64, a0: f64) -> f64 {
    let m = STALL_SHARPNESS_PER_RAD;
    let minus = (-m * (alpha - a0)).exp();
    let plus = (m * (alpha + a0)).exp();
    (1.0 + minus + plus) / ((1.0 + minus) * (1.0 + plus))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default vehicle's fin plane: ½ · 1.225 · 1.3 m² · 3.1 / rad, C_N90 = 1.17.
    fn plane(stall_deg: Option<f64>) -> FinPlane {
        let q = 0.5 * 1.225 * 1.3;
        FinPlane {
            lift_k: q * 3.1,
            plate_k: q * 1.17,
            stall_rad: stall_deg.map(f64::to_radians),
        }
    }

    #[test]
    fn without_stall_the_force_is_the_linear_one() {
        let f = plane(None);
        for (u, v) in [(1.0, 0.1), (-0.5, 0.3), (0.0, 1.0), (2.0, -1.5)] {
            let n = fin_normal_force(&f, u, v);
            assert_eq!(n, -f.lift_k * f64::abs(u) * v);
        }
    }

    #[test]
    fn below_the_stall_angle_the_fins_are_linear() {
        let f = plane(Some(25.0));
        let lin = plane(None);
        for deg in [1.0f64, 5.0, 10.0, 15.0, -15.0] {
            let (v, u) = deg.to_radians().sin_cos();
            let (a, b) = (fin_normal_force(&f, u, v), fin_normal_force(&lin, u, v));
            assert!((a - b).abs() <= 1e-3 * b.abs(), "{deg}°: {a} vs {b}");
        }
    }

    #[test]
    fn past_the_stall_angle_the_fin_is_a_flat_plate() {
        let f = plane(Some(25.0));
        let lin = plane(None);
        // At 40°: the plate's 1.17 sin 40° = 0.75 against the linear 3.1 sin 40° cos 40° = 1.53.
        let (v, u) = 40f64.to_radians().sin_cos();
        let n = fin_normal_force(&f, u, v);
        assert!((n + f.plate_k * v).abs() < 1e-3 * f.plate_k, "{n}");
        assert!(n.abs() < 0.55 * fin_normal_force(&lin, u, v).abs());
        // Broadside (no surge): the linear fins give nothing, the plate resists the cross flow.
        assert_eq!(fin_normal_force(&lin, 0.0, 0.8), 0.0);
        let broadside = fin_normal_force(&f, 0.0, 0.8);
        assert!((broadside + f.plate_k * 0.64).abs() < 1e-9, "{broadside}");
        assert!(fin_normal_force(&f, 0.0, -0.8) > 0.0);
        // Surging backwards is the same angle of attack as forwards.
        assert_eq!(fin_normal_force(&f, -u, v), n);
        assert_eq!(fin_normal_force(&f, 0.0, 0.0), 0.0);
    }

    #[test]
    fn the_blend_is_smooth_and_symmetric() {
        let a0 = 25f64.to_radians();
        let mut prev = stall_blend(0.0, a0);
        assert!(prev < 1e-9);
        for k in 1..=90 {
            let a = (k as f64).to_radians();
            let s = stall_blend(a, a0);
            assert!((0.0..=1.0).contains(&s), "{k}°: {s}");
            assert!(s >= prev - 1e-12, "monotone in |α|");
            assert!((s - stall_blend(-a, a0)).abs() < 1e-12);
            assert!((s - prev).abs() < 0.5, "no jump at {k}°");
            prev = s;
        }
        assert!(prev > 1.0 - 1e-9);
        assert!((stall_blend(a0, a0) - 0.5).abs() < 0.01);
    }
}
