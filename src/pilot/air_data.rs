//! PURE: the in-flight air-data calibration: a joint estimate of the wind and of the air-data
//! bias from the wind the flight controller reports and the heading it flies, with its
//! uncertainty.
//!
//! # Why
//! The reported wind is the ground velocity minus the MEASURED air velocity. A pitot or an
//! estimator that reads the body-frame air velocity `a` as `a + b + n` (a per-flight bias `b` on
//! surge and sway and a correlated noise `n`) reports
//!
//! `w_m = w − R(ψ) (b + n)`,   `R(ψ)` = body (x forward, y right) to north-east,
//!
//! so the error turns with the heading while the wind does not. Over the headings a flight
//! actually flies, the two separate (the survey pilot's reciprocal legs, ArduPlane's
//! `ARSPD_AUTOCAL`); on one heading they cannot (any `b` is absorbed by the wind), and the
//! estimate says so ([`AirDataEstimate::identified`]). The same bias makes the flight controller
//! hold the wrong airspeed: it holds the measured surge, so the surge through the air is the
//! command minus `b_x` ([`AirDataEstimate::surge_correction_mps`]).
//!
//! # The filter
//! A six-state Kalman filter on the vehicle clock: `[w_n, w_e, b_x, b_y, n_x, n_y]`.
//! - the wind walks (a random walk of [`CalibrationSettings::wind_walk`]: gusts and the terrain's
//!   wind field under a moving vehicle);
//! - the bias is constant up to a slow walk ([`CalibrationSettings::bias_walk`]), from a prior of
//!   [`CalibrationSettings::bias_prior_sd_mps`];
//! - the noise is first-order Gauss-Markov (σ [`CalibrationSettings::noise_sd_mps`], time
//!   [`CalibrationSettings::noise_time_s`]), discretised exactly;
//! - each report is `z = w_m = H x + v`, `H = [I, −R(ψ), −R(ψ)]`, `v` white of
//!   [`CalibrationSettings::white_sd_mps`].
//!
//! Roll and pitch are taken as level (they turn the error out of the horizontal by their
//! cosine: a few degrees of attitude is well under a percent). Scale: at the single airspeed
//! the plan flies, a scale error `k u` on surge is a surge bias `k u` (indistinguishable without
//! flying other airspeeds), so this estimates their sum at the flown airspeed; no scale state.

use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

type M6 = SMatrix<f64, 6, 6>;
type V6 = SVector<f64, 6>;
type M26 = SMatrix<f64, 2, 6>;

/// What the filter assumes; the defaults are argued field by field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSettings {
    /// The prior on the wind per axis, m/s: 2 m/s, wider than any wind this airship flies in.
    pub wind_prior_sd_mps: f64,
    /// The wind's random walk, m/s per √s. 0.05: Dryden gusts of σ 0.2 m/s over a 36 s scale
    /// change the wind by √(2 σ² / T) ≈ 0.05 m/s per √s; the lee's edge under a 1 m/s vehicle is
    /// of the same order.
    pub wind_walk: f64,
    /// The prior on the bias per axis, m/s: 0.2, twice what a Sensirion-class pitot at 1 m/s
    /// gives after zeroing (`sitl/params/blimp-5m-realistic.toml`: σ 0.1).
    pub bias_prior_sd_mps: f64,
    /// The bias's slow walk, m/s per √s: 0.001 (0.03 m/s over a 15-minute flight: zero drift of
    /// a differential-pressure sensor as it warms).
    pub bias_walk: f64,
    /// The correlated noise on surge and sway, 1-σ per axis, m/s: 0.05 (the sensor's 0.05 Pa).
    pub noise_sd_mps: f64,
    /// Its correlation time, s: 2 (the flight controller's estimator's filtering).
    pub noise_time_s: f64,
    /// White noise of each report, m/s: 0.02 (the ground velocity's own noise, telemetry
    /// rounding).
    pub white_sd_mps: f64,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        CalibrationSettings {
            wind_prior_sd_mps: 2.0,
            wind_walk: 0.05,
            bias_prior_sd_mps: 0.2,
            bias_walk: 0.001,
            noise_sd_mps: 0.05,
            noise_time_s: 2.0,
            white_sd_mps: 0.02,
        }
    }
}

/// The bias counts as identified once its 1-σ per axis (the larger) is below this fraction of
/// its prior: the headings flown have told it from the wind.
pub const IDENTIFIED_FRACTION: f64 = 0.5;

/// The estimate now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirDataEstimate {
    /// The wind (towards), north and east, m/s: the reported wind with the bias and the
    /// correlated noise taken out.
    pub wind_ne: [f64; 2],
    /// 1-σ radius of the wind vector, m/s (√ of the trace of its covariance).
    pub wind_sd_mps: f64,
    /// The air-data bias on surge and sway, m/s (measured minus true).
    pub bias: [f64; 2],
    /// Its 1-σ per axis, m/s.
    pub bias_sd_mps: [f64; 2],
    /// Reports taken.
    pub samples: u32,
}

impl AirDataEstimate {
    /// Whether the headings flown separate the bias from the wind (module doc).
    pub fn identified(&self, s: &CalibrationSettings) -> bool {
        self.bias_sd_mps[0].max(self.bias_sd_mps[1]) < IDENTIFIED_FRACTION * s.bias_prior_sd_mps
    }

    /// What to add to a commanded airspeed surge so that the flight controller, holding the
    /// measured surge, holds the commanded one through the air: the surge bias.
    pub fn surge_correction_mps(&self) -> f64 {
        self.bias[0]
    }
}

/// What is known of the bias before the flight's first report: its mean and 1-σ per axis
/// (surge, sway), m/s. The filter's own prior is no bias at [`CalibrationSettings::bias_prior_sd_mps`];
/// a previous flight's final estimate of the same sensor, or a study's oracle (the SITL's drawn
/// bias at σ≈0), narrows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasPrior {
    pub bias: [f64; 2],
    pub sd_mps: [f64; 2],
}

impl BiasPrior {
    /// Why the prior cannot be used: a value not finite, or a 1-σ not positive.
    pub fn check(&self) -> Result<(), String> {
        if !self.bias.iter().all(|b| b.is_finite()) {
            return Err(format!("bias {:?}: expected finite m/s", self.bias));
        }
        if !self.sd_mps.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(format!(
                "bias 1-sigma {:?}: expected positive finite m/s",
                self.sd_mps
            ));
        }
        Ok(())
    }
}

/// Body (x forward, y right) to north-east at heading `yaw` (rad).
fn body_to_ne(yaw: f64) -> Matrix2<f64> {
    let (s, c) = yaw.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// The filter's state.
#[derive(Debug, Clone, PartialEq)]
pub struct AirDataCalibration {
    settings: CalibrationSettings,
    x: V6,
    p: M6,
    last_s: Option<f64>,
    samples: u32,
    /// The bias prior it started from (kept for a restart: the sensor is the same).
    prior: Option<BiasPrior>,
}

impl AirDataCalibration {
    pub fn new(settings: CalibrationSettings) -> Self {
        let s = settings;
        let p = M6::from_diagonal(&V6::from([
            s.wind_prior_sd_mps.powi(2),
            s.wind_prior_sd_mps.powi(2),
            s.bias_prior_sd_mps.powi(2),
            s.bias_prior_sd_mps.powi(2),
            s.noise_sd_mps.powi(2),
            s.noise_sd_mps.powi(2),
        ]));
        AirDataCalibration {
            settings,
            x: V6::zeros(),
            p,
            last_s: None,
            samples: 0,
            prior: None,
        }
    }

    /// As [`AirDataCalibration::new`], the bias starting from `prior` instead of none at the
    /// settings' prior (`Err`: [`BiasPrior::check`]). Reports taken are none: the estimate
    /// appears with the first.
    pub fn with_bias_prior(
        settings: CalibrationSettings,
        prior: BiasPrior,
    ) -> Result<Self, String> {
        prior.check()?;
        Ok(AirDataCalibration::primed(settings, Some(prior)))
    }

    /// A fresh filter from `prior` (checked by the caller) or none.
    fn primed(settings: CalibrationSettings, prior: Option<BiasPrior>) -> Self {
        let mut c = AirDataCalibration::new(settings);
        if let Some(prior) = prior {
            for i in 0..2 {
                c.x[2 + i] = prior.bias[i];
                c.p[(2 + i, 2 + i)] = prior.sd_mps[i].powi(2);
            }
            c.prior = Some(prior);
        }
        c
    }

    pub fn settings(&self) -> &CalibrationSettings {
        &self.settings
    }

    /// Advance the state by `dt` seconds.
    fn predict(&mut self, dt: f64) {
        let s = &self.settings;
        let a = (-dt / s.noise_time_s).exp();
        let mut f = M6::identity();
        f[(4, 4)] = a;
        f[(5, 5)] = a;
        let qw = s.wind_walk.powi(2) * dt;
        let qb = s.bias_walk.powi(2) * dt;
        let qn = s.noise_sd_mps.powi(2) * (1.0 - a * a);
        let q = M6::from_diagonal(&V6::from([qw, qw, qb, qb, qn, qn]));
        self.x = f * self.x;
        self.p = f * self.p * f.transpose() + q;
    }

    /// One reported wind `wind_ne` (towards, m/s) at vehicle time `t` (s) and heading `yaw`
    /// (rad). Returns whether it was taken: not when a value is not finite or the time is
    /// not newer than the last report's; a clock that went back (a restart) starts afresh.
    pub fn observe(&mut self, t: f64, yaw: f64, wind_ne: [f64; 2]) -> bool {
        if !(t.is_finite() && yaw.is_finite() && wind_ne.iter().all(|v| v.is_finite())) {
            return false;
        }
        match self.last_s {
            Some(t0) if t < t0 => *self = AirDataCalibration::primed(self.settings, self.prior),
            Some(t0) if t == t0 => return false,
            Some(t0) => self.predict(t - t0),
            None => {}
        }
        self.last_s = Some(t);
        let r = body_to_ne(yaw);
        let mut h = M26::zeros();
        h.fixed_view_mut::<2, 2>(0, 0)
            .copy_from(&Matrix2::identity());
        h.fixed_view_mut::<2, 2>(0, 2).copy_from(&(-r));
        h.fixed_view_mut::<2, 2>(0, 4).copy_from(&(-r));
        let z = Vector2::new(wind_ne[0], wind_ne[1]);
        let innovation = z - h * self.x;
        let s =
            h * self.p * h.transpose() + Matrix2::identity() * self.settings.white_sd_mps.powi(2);
        let Some(s_inv) = s.try_inverse() else {
            return false;
        };
        let k = self.p * h.transpose() * s_inv;
        self.x += k * innovation;
        // Joseph form: the covariance stays symmetric and positive over thousands of reports.
        let i_kh = M6::identity() - k * h;
        let white = Matrix2::identity() * self.settings.white_sd_mps.powi(2);
        self.p = i_kh * self.p * i_kh.transpose() + k * white * k.transpose();
        self.samples += 1;
        true
    }

    /// The estimate, once a report has been taken.
    pub fn estimate(&self) -> Option<AirDataEstimate> {
        (self.samples > 0).then(|| AirDataEstimate {
            wind_ne: [self.x[0], self.x[1]],
            wind_sd_mps: (self.p[(0, 0)] + self.p[(1, 1)]).max(0.0).sqrt(),
            bias: [self.x[2], self.x[3]],
            bias_sd_mps: [
                self.p[(2, 2)].max(0.0).sqrt(),
                self.p[(3, 3)].max(0.0).sqrt(),
            ],
            samples: self.samples,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A deterministic Gauss-Markov noise: exact first-order steps driven by a fixed
    /// pseudo-random sequence (an LCG's uniform, scaled to unit variance).
    struct Noise {
        state: u64,
        n: [f64; 2],
    }
    impl Noise {
        fn new(seed: u64) -> Noise {
            Noise {
                state: seed,
                n: [0.0; 2],
            }
        }
        fn unit(&mut self) -> f64 {
            self.state = self
                .state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (self.state >> 11) as f64 / (1u64 << 53) as f64;
            (u - 0.5) * 12f64.sqrt()
        }
        fn step(&mut self, dt: f64, sd: f64, tau: f64) -> [f64; 2] {
            let a = (-dt / tau).exp();
            let k = sd * (1.0 - a * a).sqrt();
            for i in 0..2 {
                let w = self.unit();
                self.n[i] = a * self.n[i] + k * w;
            }
            self.n
        }
    }

    /// Reports at 10 Hz for `secs` from `t0` with heading `yaw(t)`, wind `w`, bias `b` and the
    /// Gauss-Markov noise of `noise_sd`; returns the end time.
    #[allow(clippy::too_many_arguments)]
    fn fly(
        c: &mut AirDataCalibration,
        noise: &mut Noise,
        t0: f64,
        secs: f64,
        yaw: impl Fn(f64) -> f64,
        w: [f64; 2],
        b: [f64; 2],
        noise_sd: f64,
    ) -> f64 {
        let mut t = t0;
        while t < t0 + secs {
            let n = noise.step(0.1, noise_sd, 2.0);
            let e = body_to_ne(yaw(t)) * Vector2::new(b[0] + n[0], b[1] + n[1]);
            assert!(c.observe(t, yaw(t), [w[0] - e[0], w[1] - e[1]]));
            t += 0.1;
        }
        t
    }

    fn settle(yaw: impl Fn(f64) -> f64, secs: f64, noise_sd: f64) -> AirDataEstimate {
        let mut c = AirDataCalibration::new(CalibrationSettings::default());
        fly(
            &mut c,
            &mut Noise::new(7),
            0.0,
            secs,
            yaw,
            [0.4, -0.2],
            [0.1, -0.08],
            noise_sd,
        );
        c.estimate().unwrap()
    }

    #[test]
    fn reciprocal_legs_recover_the_bias_and_the_wind() {
        // 60 s legs north and south, then east and west.
        let legs = |t: f64| [0.0, PI, PI / 2.0, -PI / 2.0][((t / 60.0) as usize) % 4];
        let e = settle(legs, 480.0, 0.05);
        let s = CalibrationSettings::default();
        assert!(e.identified(&s), "{e:?}");
        assert!(
            (e.bias[0] - 0.1).abs() < 0.03 && (e.bias[1] + 0.08).abs() < 0.03,
            "{e:?}"
        );
        // The wind follows the correlated noise it cannot tell from a gust: within 2 σ.
        let werr = (e.wind_ne[0] - 0.4).hypot(e.wind_ne[1] + 0.2);
        assert!(werr < 2.0 * e.wind_sd_mps && e.wind_sd_mps < 0.1, "{e:?}");
        // The stated uncertainty covers the error (within 3 σ).
        assert!((e.bias[0] - 0.1).abs() < 3.0 * e.bias_sd_mps[0]);
        assert!((e.bias[1] + 0.08).abs() < 3.0 * e.bias_sd_mps[1]);
        assert!(e.surge_correction_mps() == e.bias[0]);
    }

    #[test]
    fn one_heading_cannot_tell_the_bias_from_the_wind_and_says_so() {
        let e = settle(|_| 0.7, 600.0, 0.05);
        let s = CalibrationSettings::default();
        assert!(!e.identified(&s), "{e:?}");
        // The bias stays at its prior, and the wind's uncertainty carries it.
        assert!(e.bias_sd_mps[0] > 0.19 && e.bias_sd_mps[1] > 0.19, "{e:?}");
        assert!(e.wind_sd_mps > 0.25, "{e:?}");
        // The measured wind (w − R b) is what the wind estimate then gives: nothing is
        // invented from the prior.
        let m = body_to_ne(0.7) * Vector2::new(0.1, -0.08);
        assert!((e.wind_ne[0] - (0.4 - m[0])).abs() < 0.06, "{e:?}");
    }

    #[test]
    fn the_uncertainty_shrinks_with_the_heading_spread() {
        // A slow weave of ±spread about north, 60 s a period: the wider, the better known.
        let sd = |spread_deg: f64| {
            let a = spread_deg.to_radians();
            let e = settle(move |t| a * (2.0 * PI * t / 60.0).sin(), 600.0, 0.05);
            e.bias_sd_mps[0].max(e.bias_sd_mps[1])
        };
        let (s10, s45, s90) = (sd(10.0), sd(45.0), sd(90.0));
        assert!(s10 > s45 && s45 > s90, "{s10} {s45} {s90}");
        assert!(s90 < 0.05, "{s90}");
    }

    #[test]
    fn without_noise_the_bias_is_found_exactly_and_bad_reports_are_refused() {
        let legs = |t: f64| [0.0, PI][((t / 30.0) as usize) % 2] + 0.3 * (t / 17.0).sin();
        let e = settle(legs, 300.0, 0.0);
        assert!(
            (e.bias[0] - 0.1).abs() < 0.01 && (e.bias[1] + 0.08).abs() < 0.01,
            "{e:?}"
        );
        let mut c = AirDataCalibration::new(CalibrationSettings::default());
        assert!(c.estimate().is_none());
        assert!(!c.observe(f64::NAN, 0.0, [0.0; 2]));
        assert!(!c.observe(0.0, 0.0, [f64::INFINITY, 0.0]));
        assert!(c.observe(1.0, 0.0, [0.1, 0.0]));
        assert!(!c.observe(1.0, 0.0, [0.1, 0.0]), "the same instant twice");
        // A clock that goes back (a restart) starts afresh.
        assert!(c.observe(0.5, 0.0, [0.1, 0.0]));
        assert_eq!(c.estimate().unwrap().samples, 1);
    }

    #[test]
    fn a_known_bias_prior_separates_the_wind_on_one_heading() {
        // The one heading that cannot identify the bias (above): with the bias known at
        // σ≈0 the wind comes out whole, and the bias stays where the prior put it.
        let known = BiasPrior {
            bias: [0.1, -0.08],
            sd_mps: [1e-4; 2],
        };
        let mut c =
            AirDataCalibration::with_bias_prior(CalibrationSettings::default(), known).unwrap();
        assert!(c.estimate().is_none(), "no report taken yet");
        fly(
            &mut c,
            &mut Noise::new(7),
            0.0,
            120.0,
            |_| 0.7,
            [0.4, -0.2],
            [0.1, -0.08],
            0.05,
        );
        let e = c.estimate().unwrap();
        let s = CalibrationSettings::default();
        assert!(e.identified(&s), "{e:?}");
        assert!((e.bias[0] - 0.1).abs() < 1e-3 && (e.bias[1] + 0.08).abs() < 1e-3);
        assert!((e.wind_ne[0] - 0.4).abs() < 0.1 && (e.wind_ne[1] + 0.2).abs() < 0.1);
        assert!(e.wind_sd_mps < 0.1, "{e:?}");
        // A restart (the clock going back) keeps the prior: the sensor is the same.
        assert!(c.observe(1.0, 0.7, [0.4, -0.2]));
        let r = c.estimate().unwrap();
        assert_eq!(r.samples, 1);
        assert!(r.identified(&s) && (r.bias[0] - 0.1).abs() < 1e-3, "{r:?}");
    }

    #[test]
    fn a_bias_prior_that_is_not_a_number_or_not_uncertain_is_refused() {
        let s = CalibrationSettings::default();
        let bad = |bias: [f64; 2], sd_mps: [f64; 2]| {
            AirDataCalibration::with_bias_prior(s, BiasPrior { bias, sd_mps }).unwrap_err()
        };
        assert!(bad([f64::NAN, 0.0], [0.1; 2]).contains("bias"));
        assert!(bad([0.0; 2], [0.0, 0.1]).contains("1-sigma"));
        assert!(bad([0.0; 2], [0.1, f64::INFINITY]).contains("1-sigma"));
    }
}
