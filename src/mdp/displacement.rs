//! The displacement of one action (paper eqs. 6-10, as fixed by the spec "Displacement of one
//! action"; the paper's eqs. 9 and 10 have typos and are read as below).
//!
//! - eq. 6: `r(t) = clamp(r0 + a α t, r_lo, r_hi)` ([`yaw_rate_at`]),
//! - eq. 9: `ψ(t) = ψ0 + ∫0^t r`, exact (piecewise quadratic, [`yaw_change`]),
//! - eqs. 7-8: `N = ceil(T / 0.5 s)` sub-steps of `dt = T/N`; for each, the heading is taken at
//!   the sub-step midpoint and the wind at the position before the update ([`displacement`]),
//! - eq. 10: `D_ψ̇ = r(T) - r0`.
//!
//! Angles are in the mission's units (degrees, degrees per second) at the interface; the
//! trigonometry converts to radians inside. The planner's fast path ([`super::model`]) uses the
//! same primitives ([`Steps`]) in the same order, so it reproduces [`displacement`] bit for bit.

use crate::grid::Axis;
use crate::mission::Vehicle;

/// Longest sub-step of the position integration, seconds (spec: `N = ceil(T / 0.5 s)`).
pub const MAX_SUBSTEP_S: f64 = 0.5;

/// The three actions of the MDP, in the order the tie rule prefers them (0, then -1, then +1).
pub const ACTIONS: [i8; 3] = [0, -1, 1];

/// Number of sub-steps `N = ceil(T / 0.5)`, at least one.
pub fn substeps(period_s: f64) -> usize {
    ((period_s / MAX_SUBSTEP_S).ceil() as usize).max(1)
}

/// Target yaw rate during an action, paper eq. 6 with the spec's clamp:
/// `r(t) = clamp(r0 + a α t, lo, hi)` (all in degrees per second).
pub fn yaw_rate_at(r0: f64, a_alpha: f64, t: f64, lo: f64, hi: f64) -> f64 {
    (r0 + a_alpha * t).clamp(lo, hi)
}

/// `∫0^t r(τ) dτ` exactly, paper eq. 9 (degrees): `r` is linear between the instants where it
/// meets the clamp bounds and constant outside them, so the integral is the sum over those
/// pieces of (length × value at the piece's midpoint), which is exact for a linear piece.
pub fn yaw_change(r0: f64, a_alpha: f64, t: f64, lo: f64, hi: f64) -> f64 {
    if t <= 0.0 {
        return 0.0;
    }
    ramp_cuts(r0, a_alpha, t, lo, hi)
        .windows(2)
        .filter(|p| p[1] > p[0])
        .map(|p| (p[1] - p[0]) * yaw_rate_at(r0, a_alpha, 0.5 * (p[0] + p[1]), lo, hi))
        .sum()
}

/// The instants `0 ≤ c1 ≤ c2 ≤ t` where eq. 6's command `r0 + a α t` meets the clamp bounds:
/// between them it is linear, outside them constant.
fn ramp_cuts(r0: f64, a_alpha: f64, t: f64, lo: f64, hi: f64) -> [f64; 4] {
    let mut cuts = [0.0, t, t, t];
    if a_alpha != 0.0 {
        cuts[1] = ((lo - r0) / a_alpha).clamp(0.0, t);
        cuts[2] = ((hi - r0) / a_alpha).clamp(0.0, t);
        if cuts[1] > cuts[2] {
            cuts.swap(1, 2);
        }
    }
    cuts
}

/// The yaw rate and the heading change `(r(t), ∫0^t r)` of a vehicle whose yaw rate follows
/// eq. 6's command through a first-order lag of time constant `tau_s` (the identified
/// `yaw_lag_s`): `τ ṙ = r_c(t) − r`, `r(0) = r0`, `r_c(t) = clamp(r0 + a α t, lo, hi)`.
///
/// Why: a real yaw loop does not track the ramp at once; it runs `a α τ` behind it, so after
/// a turn starts the heading changes less than eq. 9 says, and after the command saturates
/// the rate closes on the bound only as `e^{−t/τ}`. Exact, piece by piece: on each piece of
/// the command (slope `s`, `a α` inside the bounds and 0 on them) the tracking error
/// `e = r_c − r` obeys `ė = s − e/τ`, so `e(u) = sτ + (e0 − sτ) e^{−u/τ}` and the integral of
/// `r = r_c − e` is closed-form. As `τ → 0` it is eqs. 6 and 9.
pub fn lagged_yaw(r0: f64, a_alpha: f64, t: f64, lo: f64, hi: f64, tau_s: f64) -> (f64, f64) {
    if t <= 0.0 {
        return (r0, 0.0);
    }
    let cuts = ramp_cuts(r0, a_alpha, t, lo, hi);
    let (mut r, mut turned) = (r0, 0.0);
    for p in cuts.windows(2).filter(|p| p[1] > p[0]) {
        let (t0, len) = (p[0], p[1] - p[0]);
        let c0 = yaw_rate_at(r0, a_alpha, t0, lo, hi);
        let mid = r0 + a_alpha * (t0 + 0.5 * len);
        let slope = if mid > lo && mid < hi { a_alpha } else { 0.0 };
        let e0 = c0 - r;
        let decay = (-len / tau_s).exp();
        let e1 = slope * tau_s + (e0 - slope * tau_s) * decay;
        let c1 = c0 + slope * len;
        turned += c0 * len + 0.5 * slope * len * len
            - (slope * tau_s * len + (e0 - slope * tau_s) * tau_s * (1.0 - decay));
        r = c1 - e1;
    }
    (r, turned)
}

/// The timing of one action: `N` sub-steps of `dt = T/N` and `a α`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steps {
    pub n: usize,
    pub dt: f64,
    /// `a α`, degrees per second squared.
    pub a_alpha: f64,
    /// Bounds of the ψ̇ axis, degrees per second.
    pub rate_lo: f64,
    pub rate_hi: f64,
    /// The yaw-rate lag of the displacement model, seconds ([`lagged_yaw`]); `None`: the
    /// paper's eqs. 6 and 9 (the rate is the command).
    pub yaw_lag_s: Option<f64>,
    /// The sway of the displacement model, m/s to starboard per deg/s of yaw rate
    /// ([`Steps::air_advance`]); `None`: the paper's eqs. 7-8 (no sway).
    pub sway_per_yaw_rate: Option<f64>,
}

impl Steps {
    /// The sub-steps of action `a` for a vehicle and a ψ̇ axis.
    pub fn new(vehicle: &Vehicle, rate_axis: &Axis, action: i8) -> Self {
        let n = substeps(vehicle.period_s);
        Steps {
            n,
            dt: vehicle.period_s / n as f64,
            a_alpha: f64::from(action) * vehicle.alpha_deg_s2,
            rate_lo: rate_axis.lo,
            rate_hi: rate_axis.hi,
            yaw_lag_s: vehicle.yaw_lag_s,
            sway_per_yaw_rate: vehicle.sway_per_yaw_rate,
        }
    }

    /// The yaw rate at `t` into the action, deg/s: eq. 6's command, or its lagged response.
    pub fn rate_at(&self, r0: f64, t: f64) -> f64 {
        match self.yaw_lag_s {
            None => yaw_rate_at(r0, self.a_alpha, t, self.rate_lo, self.rate_hi),
            Some(tau) => lagged_yaw(r0, self.a_alpha, t, self.rate_lo, self.rate_hi, tau).0,
        }
    }

    /// Heading change `ψ(t) - ψ0` at the midpoint of sub-step `k`, degrees.
    pub fn mid_heading_change(&self, r0: f64, k: usize) -> f64 {
        let t = (k as f64 + 0.5) * self.dt;
        match self.yaw_lag_s {
            None => yaw_change(r0, self.a_alpha, t, self.rate_lo, self.rate_hi),
            Some(tau) => lagged_yaw(r0, self.a_alpha, t, self.rate_lo, self.rate_hi, tau).1,
        }
    }

    /// The air-relative advance `(v cos ψ dt, v sin ψ dt)` of sub-step `k` (eqs. 7-8), at
    /// the sub-step's midpoint heading.
    ///
    /// With a sway gain `s` it adds the hull's crab: a sway `s r` (m/s to starboard, `r` the
    /// yaw rate at the midpoint) along `(−sin ψ, cos ψ)`. Why: an airship turning slides
    /// outwards (the bundled SITL: 0.065 m/s per deg/s, 1.6 m across a 20 s decision at
    /// 1-3 deg/s, which eqs. 7-8 leave out, results/identification/displacement.md).
    pub fn air_advance(&self, v_x0: f64, psi0_deg: f64, r0: f64, k: usize) -> [f64; 2] {
        let psi = (psi0_deg + self.mid_heading_change(r0, k)).to_radians();
        let along = [v_x0 * psi.cos() * self.dt, v_x0 * psi.sin() * self.dt];
        let Some(gain) = self.sway_per_yaw_rate else {
            return along;
        };
        let sway = gain * self.rate_at(r0, (k as f64 + 0.5) * self.dt) * self.dt;
        [along[0] - sway * psi.sin(), along[1] + sway * psi.cos()]
    }

    /// `(D_ψ, D_ψ̇)` of the whole action (eqs. 9-10), degrees and degrees per second.
    pub fn yaw_displacement(&self, r0: f64) -> [f64; 2] {
        let t = self.n as f64 * self.dt;
        if let Some(tau) = self.yaw_lag_s {
            let (r, turned) = lagged_yaw(r0, self.a_alpha, t, self.rate_lo, self.rate_hi, tau);
            return [turned, r - r0];
        }
        [
            yaw_change(r0, self.a_alpha, t, self.rate_lo, self.rate_hi),
            yaw_rate_at(r0, self.a_alpha, t, self.rate_lo, self.rate_hi) - r0,
        ]
    }
}

/// One position sub-step (eqs. 7-8): `d += air + f dt`, on the displacement `d` so far, with
/// the wind `f` looked up at the position before the update.
#[inline]
pub fn advance(d: &mut [f64; 2], air: [f64; 2], wind: [f64; 2], dt: f64) {
    d[0] += air[0] + wind[0] * dt;
    d[1] += air[1] + wind[1] * dt;
}

/// The displacement `D = (Δx, Δy, Δψ°, Δψ̇°/s)` of action `a ∈ {-1, 0, +1}` from an arbitrary
/// point `start = (x0, y0, ψ0°, r0°/s)` (a cell centre when planning, the measured point when
/// flying), with the planning wind `wind(x, y)` (paper eqs. 6-10).
pub fn displacement(
    vehicle: &Vehicle,
    rate_axis: &Axis,
    wind: &dyn Fn(f64, f64) -> [f64; 2],
    start: [f64; 4],
    action: i8,
) -> [f64; 4] {
    walk(vehicle, rate_axis, wind, start, action, |_| {})
}

/// [`displacement`], calling `visit` with the x-y displacement after each of the `N`
/// sub-steps (the last is `D`'s x and y): the path the action flies, for the climb check
/// ([`super::climb_demand`]). The same arithmetic, so the same `D` bit for bit.
pub fn walk(
    vehicle: &Vehicle,
    rate_axis: &Axis,
    wind: &dyn Fn(f64, f64) -> [f64; 2],
    start: [f64; 4],
    action: i8,
    mut visit: impl FnMut([f64; 2]),
) -> [f64; 4] {
    let steps = Steps::new(vehicle, rate_axis, action);
    let [x0, y0, psi0, r0] = start;
    // The sum runs on the displacement itself (the position is `start + d`): the same
    // integration, and in a constant wind it does not depend on the start point, so the
    // planner computes it once for every cell of that wind (bit for bit this result).
    let mut d = [0.0, 0.0];
    for k in 0..steps.n {
        let air = steps.air_advance(vehicle.v_x0, psi0, r0, k);
        let f = wind(x0 + d[0], y0 + d[1]);
        advance(&mut d, air, f, steps.dt);
        visit(d);
    }
    let [d_psi, d_rate] = steps.yaw_displacement(r0);
    [d[0], d[1], d_psi, d_rate]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vehicle() -> Vehicle {
        Vehicle::PAPER
    }
    fn rates() -> Axis {
        Axis::new(-3.0, 3.0, 7)
    }
    fn calm(_: f64, _: f64) -> [f64; 2] {
        [0.0, 0.0]
    }

    #[test]
    fn straight_in_calm_air_is_v_t_along_heading() {
        for psi in [0.0_f64, 37.0, 180.0, 251.5] {
            let d = displacement(&vehicle(), &rates(), &calm, [3.0, -4.0, psi, 0.0], 0);
            let r = psi.to_radians();
            assert!((d[0] - 20.0 * r.cos()).abs() < 1e-12, "{d:?}");
            assert!((d[1] - 20.0 * r.sin()).abs() < 1e-12, "{d:?}");
            assert_eq!(d[2], 0.0);
            assert_eq!(d[3], 0.0);
        }
    }

    #[test]
    fn substep_count_is_ceil_of_t_over_half_a_second() {
        assert_eq!(substeps(20.0), 40);
        assert_eq!(substeps(20.1), 41);
        assert_eq!(substeps(0.2), 1);
    }

    #[test]
    fn uniform_wind_adds_f_t() {
        let wind = |_: f64, _: f64| [0.4, -0.1];
        let d = displacement(&vehicle(), &rates(), &wind, [0.0, 0.0, 90.0, 0.0], 0);
        assert!((d[0] - 8.0).abs() < 1e-12, "{d:?}");
        assert!((d[1] - (20.0 - 2.0)).abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn wind_is_looked_up_before_each_update() {
        // Wind 1 m/s towards +x only where x < 0.25: from x = 0 heading +y in calm air the
        // first sub-step (dt = 0.5) sees the wind at x = 0 and moves to x = 0.5; then calm.
        let wind = |x: f64, _: f64| if x < 0.25 { [1.0, 0.0] } else { [0.0, 0.0] };
        let d = displacement(&vehicle(), &rates(), &wind, [0.0, 0.0, 90.0, 0.0], 0);
        assert!((d[0] - 0.5).abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn yaw_rate_ramp_without_saturation() {
        // a = +1, α = 0.05, T = 20: r goes 0 -> 1 °/s, ψ changes by α T²/2 = 10°.
        let d = displacement(&vehicle(), &rates(), &calm, [0.0, 0.0, 180.0, 0.0], 1);
        assert!((d[2] - 10.0).abs() < 1e-12);
        assert!((d[3] - 1.0).abs() < 1e-12);
        let d = displacement(&vehicle(), &rates(), &calm, [0.0, 0.0, 180.0, 0.0], -1);
        assert!((d[2] + 10.0).abs() < 1e-12);
        assert!((d[3] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn yaw_rate_saturates_at_the_axis_bound() {
        // r0 = 2.5, a = +1: reaches 3 at t = 10 s, then stays. ψ change = ∫0^10 (2.5 + 0.05 t)
        // dt + 3*10 = 25 + 2.5 + 30 = 57.5°; D_ψ̇ = 0.5.
        let d = displacement(&vehicle(), &rates(), &calm, [0.0, 0.0, 180.0, 2.5], 1);
        assert!((d[2] - 57.5).abs() < 1e-12, "{d:?}");
        assert!((d[3] - 0.5).abs() < 1e-12, "{d:?}");
        // And from below: r0 = -2.5, a = -1 mirrors it.
        let d = displacement(&vehicle(), &rates(), &calm, [0.0, 0.0, 180.0, -2.5], -1);
        assert!((d[2] + 57.5).abs() < 1e-12, "{d:?}");
        assert!((d[3] + 0.5).abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn yaw_change_with_rate_starting_outside_the_axis() {
        // r0 = 4 above hi = 3 with a = -1: clamped at 3 until t = 20 s; ∫0^10 = 30.
        assert!((yaw_change(4.0, -0.05, 10.0, -3.0, 3.0) - 30.0).abs() < 1e-12);
        // Until t = 20 the unclamped value reaches 3 exactly at t = 20: still 60.
        assert!((yaw_change(4.0, -0.05, 20.0, -3.0, 3.0) - 60.0).abs() < 1e-12);
        // Until t = 40: 60 + ∫20^40 (4 - 0.05 t) = 60 + (4*20 - 0.025*(1600-400)) = 110.
        assert!((yaw_change(4.0, -0.05, 40.0, -3.0, 3.0) - 110.0).abs() < 1e-12);
    }

    /// `τ ṙ = clamp(r0 + a α t) − r` integrated numerically (RK4 on (r, ψ), 1 ms steps).
    fn integrated(r0: f64, a_alpha: f64, t: f64, lo: f64, hi: f64, tau: f64) -> (f64, f64) {
        let n = (t / 1e-3).round() as usize;
        let h = t / n as f64;
        let f = |s: f64, r: f64| (yaw_rate_at(r0, a_alpha, s, lo, hi) - r) / tau;
        let (mut r, mut psi) = (r0, 0.0);
        for i in 0..n {
            let s = i as f64 * h;
            let k1 = f(s, r);
            let k2 = f(s + h / 2.0, r + h / 2.0 * k1);
            let k3 = f(s + h / 2.0, r + h / 2.0 * k2);
            let k4 = f(s + h, r + h * k3);
            let (r1, r2, r3, r4) = (r, r + h / 2.0 * k1, r + h / 2.0 * k2, r + h * k3);
            psi += h / 6.0 * (r1 + 2.0 * r2 + 2.0 * r3 + r4);
            r += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        (r, psi)
    }

    #[test]
    fn the_lagged_yaw_is_the_first_order_response_integrated() {
        // Ramps that stay inside the axis, that saturate, that start outside it, no ramp.
        for (r0, aa, lo, hi, tau) in [
            (0.0, 0.05, -3.0, 3.0, 2.0),
            (2.5, 0.05, -3.0, 3.0, 1.9),
            (-2.5, -1.3, -3.0, 3.0, 0.7),
            (4.0, -0.05, -3.0, 3.0, 3.0),
            (1.0, 0.0, -3.0, 3.0, 1.5),
        ] {
            for t in [0.25, 5.0, 20.0] {
                let (r, psi) = lagged_yaw(r0, aa, t, lo, hi, tau);
                let (ri, psii) = integrated(r0, aa, t, lo, hi, tau);
                // RK4's own error where the command's kink falls inside a step: ~1e-8.
                assert!((r - ri).abs() < 1e-7, "{r0} {aa} {tau} {t}: {r} vs {ri}");
                assert!(
                    (psi - psii).abs() < 1e-7,
                    "{r0} {aa} {tau} {t}: {psi} vs {psii}"
                );
            }
        }
    }

    #[test]
    fn the_lag_runs_a_alpha_tau_behind_the_ramp_and_vanishes_as_tau_goes_to_zero() {
        // Long after the start the rate trails the ramp by a α τ: 0.05 × 2 = 0.1 deg/s.
        let (r, _) = lagged_yaw(0.0, 0.05, 20.0, -3.0, 3.0, 2.0);
        assert!(
            (r - (1.0 - 0.1 * (1.0 - (-10.0f64).exp()))).abs() < 1e-12,
            "{r}"
        );
        let (r, psi) = lagged_yaw(2.5, 0.05, 20.0, -3.0, 3.0, 1e-6);
        assert!(
            (r - 3.0).abs() < 1e-9 && (psi - yaw_change(2.5, 0.05, 20.0, -3.0, 3.0)).abs() < 1e-5
        );
        // In the plan: the same action turns less with the lag.
        let lagged = Vehicle {
            yaw_lag_s: Some(2.0),
            ..vehicle()
        };
        let d = displacement(&lagged, &rates(), &calm, [0.0, 0.0, 180.0, 0.0], 1);
        let paper = displacement(&vehicle(), &rates(), &calm, [0.0, 0.0, 180.0, 0.0], 1);
        assert!(d[2] < paper[2] && d[3] < paper[3], "{d:?} vs {paper:?}");
        let (r, psi) = lagged_yaw(0.0, 0.05, 20.0, -3.0, 3.0, 2.0);
        assert_eq!([d[2], d[3]], [psi, r]);
    }

    #[test]
    fn the_sway_slides_the_hull_sideways_by_gain_times_rate_and_not_when_straight() {
        let swaying = Vehicle {
            sway_per_yaw_rate: Some(-0.065),
            ..vehicle()
        };
        // Straight: no rate, no sway, the same bits.
        let a = displacement(&swaying, &rates(), &calm, [0.0, 0.0, 37.0, 0.0], 0);
        let b = displacement(&vehicle(), &rates(), &calm, [0.0, 0.0, 37.0, 0.0], 0);
        assert_eq!(a, b);
        // A steady 2 deg/s turn right: each sub-step adds `g r dt` along (−sin ψ, cos ψ)
        // at its midpoint heading; the heading change is the paper's.
        let a = displacement(&swaying, &rates(), &calm, [0.0, 0.0, 0.0, 2.0], 0);
        let b = displacement(&vehicle(), &rates(), &calm, [0.0, 0.0, 0.0, 2.0], 0);
        let mut side = [0.0, 0.0];
        for k in 0..40 {
            let psi = ((k as f64 + 0.5) * 0.5 * 2.0_f64).to_radians();
            side[0] += -0.065 * 2.0 * 0.5 * -psi.sin();
            side[1] += -0.065 * 2.0 * 0.5 * psi.cos();
        }
        assert!(
            (a[0] - b[0] - side[0]).abs() < 1e-12,
            "{a:?} {b:?} {side:?}"
        );
        assert!(
            (a[1] - b[1] - side[1]).abs() < 1e-12,
            "{a:?} {b:?} {side:?}"
        );
        assert_eq!([a[2], a[3]], [b[2], b[3]]);
        // Outwards (to port, turning right) by about |g| r T = 2.6 m over 20 s.
        assert!((side[0].hypot(side[1]) - 2.6).abs() < 0.1, "{side:?}");
        // With a lag the sway follows the lagged rate: a turn starting from rest slides less.
        let lagged = Vehicle {
            yaw_lag_s: Some(4.0),
            ..swaying
        };
        let steps = Steps::new(&lagged, &rates(), 1);
        assert!(steps.rate_at(0.0, 10.0) < Steps::new(&swaying, &rates(), 1).rate_at(0.0, 10.0));
    }

    #[test]
    fn constant_turn_matches_the_chord_of_the_midpoint_rule() {
        // r0 = 1 °/s, a = 0: heading at sub-step midpoints ψ0 + (k + 0.5) * 0.5°.
        let d = displacement(&vehicle(), &rates(), &calm, [0.0, 0.0, 0.0, 1.0], 0);
        let (mut x, mut y) = (0.0, 0.0);
        for k in 0..40 {
            let p = ((k as f64 + 0.5) * 0.5_f64).to_radians();
            x += p.cos() * 0.5;
            y += p.sin() * 0.5;
        }
        assert!((d[0] - x).abs() < 1e-12 && (d[1] - y).abs() < 1e-12);
        assert!((d[2] - 20.0).abs() < 1e-12 && d[3] == 0.0);
    }
}
