//! PURE: the companion's own wind estimate, for a flight controller that sends no wind.
//!
//! The airship's ground velocity is its air velocity plus the wind. The flight controller
//! reports the ground velocity (`LOCAL_POSITION_NED` vx, vy); under leeway's contract it holds
//! the commanded AIRSPEED surge `s` along its heading ψ, sideslip small outside turns. So each
//! report gives a sample `w = v_ground − s·(cos ψ, sin ψ)`, and a first-order low-pass on the
//! vehicle clock ([`Settings::tau_s`]) averages the gusts and the sensor noise out.
//!
//! Samples are taken only where that model holds: not turning faster than
//! [`Settings::max_yaw_rate_rad_s`] (a turn sideslips), and not accelerating along the
//! ground faster than [`Settings::max_accel_mps2`] (the surge loop has not yet reached the
//! commanded surge, e.g. just after the start). Its uncertainty is the exponentially weighted
//! spread of the samples around the estimate (the same time constant) combined with the
//! velocity sensor's noise: a conservative 1-σ for the filtered value, which averages
//! correlated errors less than the spread suggests only for gusts shorter than `tau_s`.
//!
//! Where it does NOT work: a flight controller that holds GROUND velocity (ArduPilot
//! Blimp's VELOCITY) makes `v_ground` the command itself whatever the wind, so the sample is
//! the command minus the command: no information (`results/ardupilot-blimp/firmware-probe.md`
//! section 4). It serves the `leeway` profile without a wind report.

/// How the estimator filters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Low-pass time constant, s of vehicle time (half the paper's decision period).
    pub tau_s: f64,
    /// Samples only while turning slower than this, rad/s.
    pub max_yaw_rate_rad_s: f64,
    /// Samples only while the ground velocity changes slower than this, m/s².
    pub max_accel_mps2: f64,
    /// The ground-velocity sensor's noise, 1-σ per axis, m/s.
    pub sensor_sd_mps: f64,
    /// An estimate is given after this much vehicle time of samples, s.
    pub min_span_s: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tau_s: 10.0,
            max_yaw_rate_rad_s: 5f64.to_radians(),
            max_accel_mps2: 0.02,
            sensor_sd_mps: 0.05,
            min_span_s: 5.0,
        }
    }
}

/// The estimate: the wind (towards) north and east and its 1-σ per axis, m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub wind_ne: [f64; 2],
    pub sd_mps: f64,
    /// Samples taken so far.
    pub samples: u32,
}

/// The estimator's state.
#[derive(Debug, Clone, PartialEq)]
pub struct CompanionWind {
    settings: Settings,
    mean: Option<[f64; 2]>,
    /// Exponentially weighted mean square of the samples' distance from the estimate.
    spread: f64,
    /// The previous report (vehicle time, ground velocity), for the acceleration gate.
    last: Option<(f64, [f64; 2])>,
    first_sample_s: Option<f64>,
    last_sample_s: f64,
    samples: u32,
}

impl CompanionWind {
    pub fn new(settings: Settings) -> CompanionWind {
        CompanionWind {
            settings,
            mean: None,
            spread: 0.0,
            last: None,
            first_sample_s: None,
            last_sample_s: f64::NEG_INFINITY,
            samples: 0,
        }
    }

    /// One report at vehicle time `t`: ground velocity north/east, heading `yaw`, yaw rate,
    /// and the airspeed surge being held. Returns whether it was taken as a sample.
    pub fn observe(
        &mut self,
        t: f64,
        ground_ne: [f64; 2],
        yaw: f64,
        yaw_rate: f64,
        surge_mps: f64,
    ) -> bool {
        let finite = t.is_finite()
            && ground_ne.iter().all(|v| v.is_finite())
            && yaw.is_finite()
            && yaw_rate.is_finite()
            && surge_mps.is_finite();
        if !finite {
            return false;
        }
        let steady = match self.last {
            Some((t0, g0)) if t > t0 => {
                let a = (ground_ne[0] - g0[0]).hypot(ground_ne[1] - g0[1]) / (t - t0);
                a <= self.settings.max_accel_mps2
            }
            _ => false,
        };
        let newer = self.last.is_none_or(|(t0, _)| t > t0);
        if newer {
            self.last = Some((t, ground_ne));
        }
        if !(steady && yaw_rate.abs() <= self.settings.max_yaw_rate_rad_s) {
            return false;
        }
        let sample = [
            ground_ne[0] - surge_mps * yaw.cos(),
            ground_ne[1] - surge_mps * yaw.sin(),
        ];
        match self.mean {
            None => {
                self.mean = Some(sample);
                self.first_sample_s = Some(t);
            }
            Some(m) => {
                let a = ((t - self.last_sample_s) / self.settings.tau_s).clamp(0.0, 1.0);
                let d2 = ((sample[0] - m[0]).powi(2) + (sample[1] - m[1]).powi(2)) / 2.0;
                self.spread += (d2 - self.spread) * a;
                self.mean = Some([m[0] + (sample[0] - m[0]) * a, m[1] + (sample[1] - m[1]) * a]);
            }
        }
        self.last_sample_s = t;
        self.samples += 1;
        true
    }

    /// The estimate, once samples span [`Settings::min_span_s`].
    pub fn estimate(&self) -> Option<Estimate> {
        let m = self.mean?;
        let span = self.last_sample_s - self.first_sample_s?;
        (span >= self.settings.min_span_s).then(|| Estimate {
            wind_ne: m,
            sd_mps: (self.spread + self.settings.sensor_sd_mps.powi(2)).sqrt(),
            samples: self.samples,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steady flight at surge 1 m/s heading `yaw` in wind `w`, reports at 10 Hz with a
    /// deterministic ±`noise` on the ground velocity.
    fn fly(e: &mut CompanionWind, t0: f64, secs: f64, yaw: f64, w: [f64; 2], noise: f64) -> f64 {
        let mut t = t0;
        let mut k = 0u32;
        while t < t0 + secs {
            let n = if k.is_multiple_of(2) { noise } else { -noise };
            let g = [yaw.cos() + w[0] + n, yaw.sin() + w[1] - n];
            e.observe(t, g, yaw, 0.0, 1.0);
            t += 0.1;
            k += 1;
        }
        t
    }

    #[test]
    fn it_finds_a_steady_wind_whatever_the_heading() {
        for yaw in [0.0, 1.0, std::f64::consts::PI, -2.0] {
            let mut e = CompanionWind::new(Settings::default());
            fly(&mut e, 0.0, 60.0, yaw, [0.4, -0.1], 0.0);
            let est = e.estimate().unwrap();
            assert!((est.wind_ne[0] - 0.4).abs() < 1e-9 && (est.wind_ne[1] + 0.1).abs() < 1e-9);
            assert!(
                (est.sd_mps - 0.05).abs() < 1e-9,
                "no spread: the sensor's noise"
            );
        }
    }

    #[test]
    fn noise_shows_in_the_uncertainty_and_averages_out_of_the_mean() {
        let mut e = CompanionWind::new(Settings {
            max_accel_mps2: 10.0,
            ..Settings::default()
        });
        fly(&mut e, 0.0, 100.0, 0.5, [0.2, 0.3], 0.1);
        let est = e.estimate().unwrap();
        assert!((est.wind_ne[0] - 0.2).abs() < 0.01 && (est.wind_ne[1] - 0.3).abs() < 0.01);
        assert!(est.sd_mps > 0.1 && est.sd_mps < 0.13, "{}", est.sd_mps);
    }

    #[test]
    fn turns_and_accelerations_are_not_sampled_and_a_change_is_followed() {
        let mut e = CompanionWind::new(Settings::default());
        assert!(
            !e.observe(0.0, [0.0, 0.0], 0.0, 0.0, 1.0),
            "no previous report"
        );
        // Accelerating: 0.05 m/s² along the heading.
        assert!(!e.observe(1.0, [0.05, 0.0], 0.0, 0.0, 1.0));
        // Turning at 10 deg/s.
        assert!(!e.observe(1.1, [0.05, 0.0], 0.0, 10f64.to_radians(), 1.0));
        assert!(e.estimate().is_none());
        let t = fly(&mut e, 2.0, 30.0, 0.0, [0.0, 0.0], 0.0);
        assert!(e.estimate().unwrap().wind_ne[0].abs() < 1e-9);
        // The wind steps to 0.4 m/s east (ground velocity steps too: one sample refused by
        // the acceleration gate, then steady): after 4 time constants within 2 %.
        fly(&mut e, t, 40.0, 0.0, [0.0, 0.4], 0.0);
        let w = e.estimate().unwrap().wind_ne;
        assert!((w[1] - 0.4).abs() < 0.01, "{w:?}");
        assert!(!e.observe(f64::NAN, [0.0, 0.0], 0.0, 0.0, 1.0));
    }
}
