//! A first-order response fitted from a log: `τ ẏ = K u − y + c`.
//!
//! Seen from outside, a flight controller's yaw-rate and airspeed loops settle on a command
//! like a first-order lag (the SITL's own loops do, and ArduPilot Blimp's PID loops do to a
//! good approximation over the planner's 20 s decisions). Sampled every `dt` with the command
//! interpolated linearly between samples, the lag is the linear recursion
//!
//! ```text
//! y[k+1] = a y[k] + b u[k] + c,     a = exp(−dt/τ),  K = b / (1 − a),  offset = c / (1 − a)
//! ```
//!
//! fitted over every gap-free run of the log (the runs are pooled; no equation spans a gap).
//! Ordinary least squares starts it; noise on the measured response (a gyro's, an airspeed
//! sensor's) would pull its pole towards a faster lag with a deceptively narrow interval, so
//! the estimate is refined by instrumental variables: the model's own noise-free response to
//! the logged command replaces the measured one as the instrument (the refined IV of system
//! identification), which that noise does not bias. The intervals are the IV covariance
//! `σ² (ZᵀX)⁻¹ ZᵀZ (XᵀZ)⁻¹`, carried to τ and K by first-order error propagation; a τ whose
//! interval is wider than [`MAX_TAU_RELATIVE_HALF_WIDTH`] is refused, not reported. The
//! free-run residual ([`LagFit::free_run_rms`]) shows a fit that does not reproduce the log.

use super::estimate::Estimate;
use super::series::{resample, FitError, Run, Sample};
use nalgebra::{Matrix3, Vector3};

/// The fewest equations a fit takes: below this the interval means little.
pub const MIN_EQUATIONS: usize = 30;
/// The widest 95 % interval of τ, relative to τ, that a fit reports: wider, the log does not
/// show the lag ([`FitError::LagNotVisible`]) and no confident number is given.
pub const MAX_TAU_RELATIVE_HALF_WIDTH: f64 = 0.5;

/// A fitted first-order response.
#[derive(Debug, Clone, PartialEq)]
pub struct LagFit {
    /// Steady-state gain K: the response a held command settles at, per unit of command.
    pub gain: Estimate,
    /// Time constant τ, seconds.
    pub tau_s: Estimate,
    /// The response a zero command settles at (a trim or sensor offset), response units.
    pub offset: Estimate,
    /// Root mean square of the one-step residuals, response units.
    pub one_step_rms: f64,
    /// Root mean square of the free-run residuals (the fitted model driven by the logged
    /// command from each run's first response): what a plan made with this model would miss.
    pub free_run_rms: f64,
    /// Equations fitted.
    pub equations: usize,
}

/// Fits `τ ẏ = K u − y + c` to `samples` resampled every `dt` seconds (runs split at gaps
/// longer than `max_gap_s`). `what` names the loop in every refusal; `manoeuvre` says what to
/// fly when the log does not excite it.
pub fn fit_first_order(
    what: &'static str,
    manoeuvre: &'static str,
    samples: &[Sample],
    dt: f64,
    max_gap_s: f64,
) -> Result<LagFit, FitError> {
    let runs = resample(what, samples, dt, max_gap_s)?;
    let (equations, spread) = excitation(what, manoeuvre, &runs)?;
    let no_excitation = FitError::NoExcitation {
        what,
        spread,
        manoeuvre,
    };
    let (theta, moments_used) = refined_iv(&runs).ok_or(no_excitation.clone())?;
    let (a, b, c) = (theta[0], theta[1], theta[2]);
    let ssr = residual_sum(&runs, a, b, c);
    let dof = (equations - 3) as f64;
    let (zx, zz) = moments_used;
    let zx_inv = zx.try_inverse().ok_or(no_excitation)?;
    let cov = zx_inv * zz * zx_inv.transpose() * (ssr / dof);
    let se_a = cov[(0, 0)].max(0.0).sqrt();
    // A pole at or past one within its noise is a response that follows the command too
    // closely for its lag to show; one clearly past it (or at or below zero) is no lag at all.
    let clearly = |margin: f64| margin > 3.0 * se_a;
    if clearly(a - 1.0) || clearly(-a) {
        return Err(FitError::NotSettling { what, pole: a });
    }
    // Within its noise of zero the lag is shorter than a sample; of one, longer than the log.
    let tau_s = match a {
        a if a <= 0.0 => Estimate {
            value: 0.0,
            se: f64::INFINITY,
        },
        a if a >= 1.0 => Estimate {
            value: f64::INFINITY,
            se: f64::INFINITY,
        },
        a => propagate(-dt / a.ln(), [dt / (a * a.ln().powi(2)), 0.0, 0.0], &cov),
    };
    // A NaN width (no interval at all) is refused too.
    if tau_s.relative_half_width().is_nan()
        || tau_s.relative_half_width() > MAX_TAU_RELATIVE_HALF_WIDTH
    {
        return Err(FitError::LagNotVisible {
            what,
            tau_s: tau_s.value,
            half_width_s: super::estimate::Z95 * tau_s.se,
            tracking_rms: tracking_rms(&runs),
            manoeuvre,
        });
    }
    Ok(LagFit {
        gain: propagate(
            b / (1.0 - a),
            [b / (1.0 - a).powi(2), 1.0 / (1.0 - a), 0.0],
            &cov,
        ),
        tau_s,
        offset: propagate(
            c / (1.0 - a),
            [c / (1.0 - a).powi(2), 0.0, 1.0 / (1.0 - a)],
            &cov,
        ),
        one_step_rms: (ssr / equations as f64).sqrt(),
        free_run_rms: free_run_rms(&runs, a, b, c),
        equations,
    })
}

/// The equations the runs give and the command's spread, or why they are too few or the
/// command too flat to show the response (below the responses' own scale).
fn excitation(
    what: &'static str,
    manoeuvre: &'static str,
    runs: &[Run],
) -> Result<(usize, f64), FitError> {
    let equations: usize = runs.iter().map(|(u, _)| u.len().saturating_sub(1)).sum();
    if equations < MIN_EQUATIONS {
        return Err(FitError::TooFewSamples {
            what,
            have: equations,
            need: MIN_EQUATIONS,
        });
    }
    let spread = command_spread(runs);
    let scale = runs
        .iter()
        .flat_map(|(u, y)| u.iter().chain(y))
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if spread <= 1e-6 * scale.max(1e-9) {
        return Err(FitError::NoExcitation {
            what,
            spread,
            manoeuvre,
        });
    }
    Ok((equations, spread))
}

/// The moments `(ZᵀX, ZᵀZ)` of a solve, which its covariance is made from.
type Moments = (Matrix3<f64>, Matrix3<f64>);

/// `(a, b, c)` by least squares, refined by instrumental variables, with the moments
/// `(ZᵀX, ZᵀZ)` of the last solve (for the covariance); `None` when least squares has no
/// solution (the command does not excite the response).
fn refined_iv(runs: &[Run]) -> Option<(Vector3<f64>, Moments)> {
    let (zx, zy, zz) = moments(runs, None);
    let mut theta = solve(&zx, &zy)?;
    let mut moments_used = (zx, zz);
    // Refined instruments: the noise-free response of the model so far stands in for the
    // measured one, which removes the pull of measurement noise towards a faster lag.
    for _ in 0..IV_ITERATIONS {
        if !(theta[0] > 0.0 && theta[0] < 1.0) {
            break;
        }
        let (zx, zy, zz) = moments(runs, Some(&theta));
        let Some(next) = solve(&zx, &zy) else { break };
        theta = next;
        moments_used = (zx, zz);
    }
    Some((theta, moments_used))
}

/// Root mean square of `u - y`: how closely the response follows the command.
fn tracking_rms(runs: &[Run]) -> f64 {
    let (sum, n) = runs
        .iter()
        .flat_map(|(u, y)| u.iter().zip(y))
        .fold((0.0, 0usize), |(s, n), (u, y)| (s + (u - y).powi(2), n + 1));
    (sum / n.max(1) as f64).sqrt()
}

fn command_spread(runs: &[Run]) -> f64 {
    let (lo, hi) = runs
        .iter()
        .flat_map(|(u, _)| u)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    hi - lo
}

/// Rounds of refined instruments after the least-squares start (the estimate settles in two
/// or three).
const IV_ITERATIONS: usize = 4;

/// `ZᵀX`, `Zᵀy` and `ZᵀZ` of the regression `y[k+1] ~ x = (y[k], u[k], 1)` with instruments
/// `z = x` (ordinary least squares) or, given a model `θ`, `z = (ŷ[k], u[k], 1)` with `ŷ` the
/// model's free-run response to the logged command from each run's first measurement.
fn moments(
    runs: &[Run],
    model: Option<&Vector3<f64>>,
) -> (Matrix3<f64>, Vector3<f64>, Matrix3<f64>) {
    let (mut zx, mut zy, mut zz) = (Matrix3::zeros(), Vector3::zeros(), Matrix3::zeros());
    for (u, y) in runs {
        let mut simulated = y.first().copied().unwrap_or(0.0);
        for k in 0..y.len().saturating_sub(1) {
            let x = Vector3::new(y[k], u[k], 1.0);
            let z = match model {
                Some(_) => Vector3::new(simulated, u[k], 1.0),
                None => x,
            };
            if let Some(m) = model {
                simulated = m[0] * simulated + m[1] * u[k] + m[2];
            }
            zx += z * x.transpose();
            zy += z * y[k + 1];
            zz += z * z.transpose();
        }
    }
    (zx, zy, zz)
}

fn solve(zx: &Matrix3<f64>, zy: &Vector3<f64>) -> Option<Vector3<f64>> {
    let theta = zx.try_inverse()? * zy;
    theta.iter().all(|v| v.is_finite()).then_some(theta)
}

fn residual_sum(runs: &[Run], a: f64, b: f64, c: f64) -> f64 {
    runs.iter()
        .flat_map(|(u, y)| (0..y.len().saturating_sub(1)).map(move |k| (u, y, k)))
        .map(|(u, y, k)| (y[k + 1] - (a * y[k] + b * u[k] + c)).powi(2))
        .sum()
}

fn free_run_rms(runs: &[Run], a: f64, b: f64, c: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (u, y) in runs {
        let Some(&y0) = y.first() else { continue };
        let mut model = y0;
        for k in 0..y.len().saturating_sub(1) {
            model = a * model + b * u[k] + c;
            sum += (y[k + 1] - model).powi(2);
            n += 1;
        }
    }
    (sum / n.max(1) as f64).sqrt()
}

/// A derived value and its standard error `sqrt(gᵀ Σ g)` from the gradient `g` of the value
/// with respect to `(a, b, c)`.
fn propagate(value: f64, gradient: [f64; 3], cov: &Matrix3<f64>) -> Estimate {
    let g = Vector3::from(gradient);
    Estimate {
        value,
        se: (g.transpose() * cov * g)[(0, 0)].max(0.0).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// A lag `τ ẏ = K u − y + c` integrated exactly between 0.1 s samples, driven by steps
    /// and doublets of `amplitude`, with `process` noise added to each step.
    fn logged(k: f64, tau: f64, c: f64, amplitude: f64, process: f64, seed: u64) -> Vec<Sample> {
        let mut rng = StdRng::seed_from_u64(seed);
        let (dt, mut y) = (0.1, c);
        let a = (-dt / tau).exp();
        (0..3000)
            .map(|i| {
                let t = i as f64 * dt;
                let u = match (i / 150) % 4 {
                    0 => 0.0,
                    1 => amplitude,
                    2 => -amplitude,
                    _ => 0.5 * amplitude,
                };
                let s = Sample {
                    t,
                    command: u,
                    response: y,
                };
                y = a * y + (1.0 - a) * (k * u + c) + process * rng.random_range(-1.0..1.0);
                s
            })
            .collect()
    }

    #[test]
    fn a_clean_lag_is_recovered_exactly() {
        let log = logged(0.9, 4.0, 0.05, 2.0, 0.0, 1);
        let fit = fit_first_order("yaw rate", "fly steps", &log, 0.1, 1.0).unwrap();
        assert!((fit.gain.value - 0.9).abs() < 1e-9, "{fit:?}");
        assert!((fit.tau_s.value - 4.0).abs() < 1e-9, "{fit:?}");
        assert!((fit.offset.value - 0.05).abs() < 1e-9, "{fit:?}");
        assert!(fit.free_run_rms < 1e-9);
    }

    #[test]
    fn the_interval_covers_the_truth_under_process_noise() {
        let mut covered = 0;
        for seed in 0..40 {
            let log = logged(0.8, 3.0, 0.0, 2.0, 0.02, seed);
            let fit = fit_first_order("yaw rate", "fly steps", &log, 0.1, 1.0).unwrap();
            assert!(fit.tau_s.relative_half_width() < 0.1, "{fit:?}");
            covered += usize::from(fit.tau_s.covers(3.0) && fit.gain.covers(0.8));
        }
        // Two 95 % intervals both covering: about 90 % of seeds; far fewer means the
        // intervals are too narrow.
        assert!(covered >= 32, "{covered} of 40 seeds covered");
    }

    #[test]
    fn a_log_that_never_steps_is_refused_with_what_to_fly() {
        let log = logged(0.8, 3.0, 0.0, 0.0, 0.0, 1);
        let e = fit_first_order("yaw rate", "fly yaw-rate steps", &log, 0.1, 1.0).unwrap_err();
        assert!(matches!(e, FitError::NoExcitation { .. }), "{e}");
        assert!(e.to_string().contains("fly yaw-rate steps"), "{e}");
    }

    #[test]
    fn too_short_a_log_is_refused() {
        let log = &logged(0.8, 3.0, 0.0, 1.0, 0.0, 1)[..10];
        let e = fit_first_order("surge", "fly", log, 0.1, 1.0).unwrap_err();
        assert!(
            e.to_string().contains("9 usable samples, at least 30"),
            "{e}"
        );
    }

    #[test]
    fn noise_on_the_measured_response_does_not_pull_the_lag_faster() {
        // A 1 s lag under steps, its response measured with white noise of 0.05: least
        // squares alone reads about 0.6 s here, with an interval that excludes the truth.
        let mut rng = StdRng::seed_from_u64(7);
        let (dt, tau, mut y): (f64, f64, f64) = (0.1, 1.0, 0.0);
        let a = (-dt / tau).exp();
        let log: Vec<Sample> = (0..3000)
            .map(|i| {
                let u = if (i / 50) % 2 == 0 { 1.0 } else { -1.0 };
                let s = Sample {
                    t: i as f64 * dt,
                    command: u,
                    response: y + 0.05 * rng.random_range(-1.0..1.0),
                };
                y = a * y + (1.0 - a) * u;
                s
            })
            .collect();
        let fit = fit_first_order("yaw rate", "fly", &log, dt, 1.0).unwrap();
        assert!(
            (fit.tau_s.value - tau).abs() < 3.0 * fit.tau_s.se + 0.02,
            "{:?}",
            fit.tau_s
        );
    }

    #[test]
    fn a_lag_too_slow_commands_cannot_show_is_refused_not_guessed() {
        // Commands ramping at the paper's 0.05 deg/s² through a 0.3 s lag, measured to 0.02
        // deg/s, in a log of 100 samples: the response follows within the noise.
        let mut rng = StdRng::seed_from_u64(7);
        let (dt, tau, mut y): (f64, f64, f64) = (0.1, 0.3, 0.0);
        let a = (-dt / tau).exp();
        let log: Vec<Sample> = (0..100)
            .map(|i| {
                let u = 0.05 * i as f64 * dt;
                let s = Sample {
                    t: i as f64 * dt,
                    command: u,
                    response: y + 0.02 * rng.random_range(-1.0..1.0),
                };
                y = a * y + (1.0 - a) * u;
                s
            })
            .collect();
        let e = fit_first_order("yaw rate", "fly yaw-rate steps", &log, dt, 1.0).unwrap_err();
        assert!(matches!(e, FitError::LagNotVisible { .. }), "{e}");
        assert!(e.to_string().contains("fly yaw-rate steps"), "{e}");
    }

    #[test]
    fn a_response_that_does_not_settle_is_refused() {
        // The response runs away from the command: a pole above one.
        let log: Vec<Sample> = (0..200)
            .map(|i| Sample {
                t: i as f64 * 0.1,
                command: if i % 50 < 25 { 1.0 } else { -1.0 },
                response: 1.05f64.powi(i),
            })
            .collect();
        let e = fit_first_order("yaw rate", "fly", &log, 0.1, 1.0).unwrap_err();
        assert!(matches!(e, FitError::NotSettling { .. }), "{e}");
    }
}
