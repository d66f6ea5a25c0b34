//! Dryden turbulence, low-altitude form (MIL-F-8785C / MIL-HDBK-1797, h < 1000 ft), from a
//! seed. Lengths and intensities (h in feet):
//! `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`, `σ_w = 0.1 W20`,
//! `σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4` (W20 the wind speed at 20 ft).
//! Note the coefficient 0.000823 and the exponent 1.2: public code that writes 0.00823 or an
//! exponent 0.2 in `L_u` is wrong (see the project's notes).
//!
//! Filters on unit white noise: `H_u = σ_u sqrt(2 L_u/(π V)) / (1 + (L_u/V) s)`,
//! `H_v, H_w = σ sqrt(L/(π V)) (1 + √3 (L/V) s) / (1 + (L/V) s)²`. The frozen-turbulence
//! assumption behind `V` is poor at a blimp's 1 m/s, so `V` is the airspeed clamped to at
//! least [`MIN_AIRSPEED`]: the gusts are then sampled along the path at no less than the time
//! scale of a 1 m/s flight through the eddies. Each filter is normalised so that its output
//! has exactly the variance σ² (the Dryden spectra's defining property).

use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// Lowest `V` in the filters, m/s.
pub const MIN_AIRSPEED: f64 = 1.0;
/// Lowest height used in the scales, m (L_w = h must not vanish near the ground).
pub const MIN_HEIGHT: f64 = 1.0;
const FT: f64 = 0.3048;

/// Scale lengths `(L_u = L_v, L_w)` in metres and intensities `(σ_u = σ_v, σ_w)` in m/s at
/// height `h_m` above ground for a wind `w20` m/s at 20 ft.
pub fn scales(h_m: f64, w20: f64) -> ((f64, f64), (f64, f64)) {
    let h = h_m.max(MIN_HEIGHT) / FT;
    let base = 0.177 + 0.000823 * h;
    let l_u = h / base.powf(1.2) * FT;
    let l_w = h * FT;
    let s_w = 0.1 * w20.abs();
    let s_u = s_w / base.powf(0.4);
    ((l_u, l_w), (s_u, s_w))
}

/// The turbulence generator's state.
#[derive(Debug, Clone)]
pub struct Dryden {
    rng: StdRng,
    /// First-order filter state of the along-wind gust (already in m/s).
    u: f64,
    /// Second-order filter states `[x, ẋ]` of the cross-wind and vertical gusts.
    v: [f64; 2],
    w: [f64; 2],
}

impl Dryden {
    pub fn new(seed: u64) -> Dryden {
        Dryden {
            rng: StdRng::seed_from_u64(seed),
            u: 0.0,
            v: [0.0; 2],
            w: [0.0; 2],
        }
    }

    fn noise(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// Advance by `dt` and return the gust `(along, cross, up)` in m/s, for airspeed
    /// `airspeed`, height above ground `h_m` and wind at 20 ft `w20`.
    pub fn step(&mut self, dt: f64, airspeed: f64, h_m: f64, w20: f64) -> [f64; 3] {
        let vel = airspeed.max(MIN_AIRSPEED);
        let ((l_u, l_w), (s_u, s_w)) = scales(h_m, w20);
        // Along-wind: exact discretisation of the first-order filter, stationary variance σ_u².
        let a = (-vel * dt / l_u).exp();
        let n = self.noise();
        self.u = a * self.u + s_u * (1.0 - a * a).sqrt() * n;
        let nv = self.noise();
        let nw = self.noise();
        let gv = second_order(&mut self.v, l_u / vel, s_u, dt, nv);
        let gw = second_order(&mut self.w, l_w / vel, s_w, dt, nw);
        [self.u, gv, gw]
    }
}

/// One step of `σ √τ (1 + √3 τ s) / (1 + τ s)²` driven by unit-intensity white noise (sample
/// `n / √dt`), whose stationary variance is σ² (∫|H|² dω / 2π = K²/τ). States `[x, ẋ]` of
/// `τ² ẍ + 2 τ ẋ + x = noise`, advanced with the exact-decay semi-implicit Euler step
/// (stable for any `dt`); output `K (x + √3 τ ẋ)`.
fn second_order(s: &mut [f64; 2], tau: f64, sigma: f64, dt: f64, n: f64) -> f64 {
    let forcing = n / dt.sqrt();
    // Semi-implicit: velocity first with the damping implicit, then position.
    let xdot = (s[1] + dt * (forcing - s[0]) / (tau * tau)) / (1.0 + 2.0 * dt / tau);
    s[1] = xdot;
    s[0] += dt * xdot;
    sigma * tau.sqrt() * (s[0] + 3f64.sqrt() * tau * s[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_match_the_notes_at_5_m() {
        let ((l_u, l_w), (s_u, s_w)) = scales(5.0, 0.4);
        assert!((l_u - 36.6).abs() < 0.2, "{l_u}");
        assert!((l_w - 5.0).abs() < 1e-12);
        assert!((s_w - 0.04).abs() < 1e-12);
        assert!((s_u / s_w - 1.94).abs() < 0.01, "{}", s_u / s_w);
    }

    #[test]
    fn gusts_have_the_dryden_variances_and_are_reproducible() {
        let dt = 0.05;
        let n = 400_000; // 20 000 s: several hundred L_u / V time scales
        let mut d = Dryden::new(7);
        let mut sum = [0.0; 3];
        let mut sq = [0.0; 3];
        for _ in 0..n {
            let g = d.step(dt, 1.0, 5.0, 0.4);
            for c in 0..3 {
                sum[c] += g[c];
                sq[c] += g[c] * g[c];
            }
        }
        let ((_, _), (s_u, s_w)) = scales(5.0, 0.4);
        let sd: Vec<f64> = (0..3)
            .map(|c| (sq[c] / n as f64 - (sum[c] / n as f64).powi(2)).sqrt())
            .collect();
        assert!((sd[0] / s_u - 1.0).abs() < 0.15, "σ_u {} vs {s_u}", sd[0]);
        assert!((sd[1] / s_u - 1.0).abs() < 0.15, "σ_v {} vs {s_u}", sd[1]);
        assert!((sd[2] / s_w - 1.0).abs() < 0.1, "σ_w {} vs {s_w}", sd[2]);
        // Same seed, same gusts; another seed, other gusts.
        let (mut a, mut b, mut c) = (Dryden::new(3), Dryden::new(3), Dryden::new(4));
        for _ in 0..100 {
            let (ga, gb, gc) = (
                a.step(dt, 1.0, 5.0, 0.4),
                b.step(dt, 1.0, 5.0, 0.4),
                c.step(dt, 1.0, 5.0, 0.4),
            );
            assert_eq!(ga, gb);
            assert_ne!(ga, gc);
        }
    }

    #[test]
    fn calm_air_has_no_turbulence() {
        let mut d = Dryden::new(1);
        for _ in 0..100 {
            assert_eq!(d.step(0.01, 0.0, 5.0, 0.0), [0.0, 0.0, 0.0]);
        }
    }
}
