//! The slope of a response rising towards a new command: the acceleration a step shows.
//!
//! The planner's α (paper eq. 6, `r(t) = r0 + a α t`) is a yaw rate that changes *linearly*:
//! a constant yaw acceleration, not a lag. A flight controller asked for a large step in yaw
//! rate gives exactly that while its acceleration limit binds (the SITL's
//! `controller.yaw_accel_max`; ArduPilot's `ATC_ACCEL_Y_MAX`): the rate ramps at the limit
//! until the error is small enough for the loop's gain to take over. So α is read as the
//! slope of the response over the early part of large steps ([`RISE_WINDOW`] of the way to
//! the command), where the limit binds, not as a lag's initial slope `K Δu / τ` (which grows
//! with the step and is no property of the vehicle). The heave acceleration a_h is read the
//! same way from the climb rate's rise at the start of a climb step.

use super::estimate::Estimate;
use super::series::FitError;

/// The part of a rise the slope is fitted over, as fractions of the way from where the
/// response was to where it is going: past the actuator's own lag at the start, before the
/// loop's gain takes over from the acceleration limit near the end.
pub const RISE_WINDOW: (f64, f64) = (0.1, 0.4);

/// The fewest samples a rise's window must hold for its slope to count.
pub const MIN_RISE_SAMPLES: usize = 5;

/// One step's response: from the instant of the step, the times and the responses, heading
/// from `from` (the response at the step) towards `to`.
#[derive(Debug, Clone, PartialEq)]
pub struct Rise {
    pub t: Vec<f64>,
    pub y: Vec<f64>,
    pub from: f64,
    pub to: f64,
}

/// A slope pooled over several rises.
#[derive(Debug, Clone, PartialEq)]
pub struct SlopeFit {
    /// The slope, response units per second, always positive (towards the command).
    pub slope: Estimate,
    /// The rises it pools, and each one's step size and slope.
    pub rises: Vec<(f64, f64)>,
    /// Root mean square of the residuals about each rise's line, response units.
    pub residual_rms: f64,
}

/// One rise's line over its window: slope, its standard error, samples, residual sum.
fn rise_line(r: &Rise) -> Option<(f64, f64, usize, f64)> {
    let d = r.to - r.from;
    if d == 0.0 || r.t.len() != r.y.len() {
        return None;
    }
    let progress = |y: f64| (y - r.from) / d;
    let start = r.y.iter().position(|&y| progress(y) >= RISE_WINDOW.0)?;
    let len = r.y[start..]
        .iter()
        .position(|&y| progress(y) > RISE_WINDOW.1)
        .unwrap_or(r.y.len() - start);
    let (t, y) = (&r.t[start..start + len], &r.y[start..start + len]);
    let n = t.len();
    if n < MIN_RISE_SAMPLES {
        return None;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (tm, ym) = (mean(t), mean(y));
    let sxx: f64 = t.iter().map(|t| (t - tm).powi(2)).sum();
    let sxy: f64 = t.iter().zip(y).map(|(t, y)| (t - tm) * (y - ym)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let ssr: f64 = t
        .iter()
        .zip(y)
        .map(|(t, y)| (y - ym - slope * (t - tm)).powi(2))
        .sum();
    let se = (ssr / (n - 2) as f64 / sxx).sqrt();
    Some((slope * d.signum(), se, n, ssr))
}

/// The slope of the rises whose step is at least `min_step` (smaller steps may not reach the
/// limit), pooled: their mean, with the larger of the spread between rises and the rises'
/// own regression errors as its standard error. Refused (naming `manoeuvre`) with fewer than
/// `min_rises` such rises, or a slope that does not head towards the command.
pub fn pooled_slope(
    what: &'static str,
    manoeuvre: &'static str,
    rises: &[Rise],
    min_step: f64,
    min_rises: usize,
) -> Result<SlopeFit, FitError> {
    let largest = rises
        .iter()
        .map(|r| (r.to - r.from).abs())
        .fold(0.0, f64::max);
    let lines: Vec<(f64, (f64, f64, usize, f64))> = rises
        .iter()
        .filter(|r| (r.to - r.from).abs() >= min_step)
        .filter_map(|r| rise_line(r).map(|l| ((r.to - r.from).abs(), l)))
        .collect();
    if lines.len() < min_rises {
        return Err(FitError::TooFewSteps {
            what,
            have: lines.len(),
            need: min_rises,
            min_step,
            largest,
            manoeuvre,
        });
    }
    let m = lines.len() as f64;
    let slopes: Vec<f64> = lines.iter().map(|(_, l)| l.0).collect();
    let mean = slopes.iter().sum::<f64>() / m;
    if mean.is_nan() || mean <= 0.0 {
        return Err(FitError::NotSettling { what, pole: mean });
    }
    let between = if lines.len() > 1 {
        (slopes.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (m - 1.0) / m).sqrt()
    } else {
        0.0
    };
    let within = lines.iter().map(|(_, l)| l.1 * l.1).sum::<f64>().sqrt() / m;
    let (ssr, n) = lines
        .iter()
        .fold((0.0, 0usize), |(s, n), (_, l)| (s + l.3, n + l.2));
    Ok(SlopeFit {
        slope: Estimate {
            value: mean,
            se: between.max(within),
        },
        rises: lines.iter().map(|(d, l)| (*d, l.0)).collect(),
        residual_rms: (ssr / n as f64).sqrt(),
    })
}

/// The rises of a command/response series on a uniform clock: every jump of the command by at
/// least `min_jump` starts one, which runs until the command next moves by more than
/// `tolerance` or the series ends.
pub fn rises_of(u: &[f64], y: &[f64], dt: f64, min_jump: f64, tolerance: f64) -> Vec<Rise> {
    let mut rises = Vec::new();
    for k in 1..u.len().min(y.len()) {
        if (u[k] - u[k - 1]).abs() < min_jump {
            continue;
        }
        let end = (k..u.len())
            .find(|&j| (u[j] - u[k]).abs() > tolerance)
            .unwrap_or(u.len());
        rises.push(Rise {
            t: (k..end).map(|j| (j - k) as f64 * dt).collect(),
            y: y[k..end].to_vec(),
            from: y[k - 1],
            to: u[k],
        });
    }
    rises
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// A rate loop with an acceleration limit `accel` and gain `kp` behind a 0.3 s actuator
    /// lag, stepped between ±3 and 0, measured with noise `noise`.
    fn limited(accel: f64, kp: f64, noise: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = StdRng::seed_from_u64(seed);
        let (dt, mut r, mut a) = (0.1, 0.0f64, 0.0f64);
        let plan = [3.0, -3.0, 0.0, 3.0, -3.0, 3.0, 0.0, -3.0];
        let (mut u, mut y) = (Vec::new(), Vec::new());
        for k in 0..plan.len() * 200 {
            let c: f64 = plan[k / 200];
            u.push(c);
            y.push(r + noise * rng.random_range(-1.0..1.0));
            let demand = (kp * (c - r)).clamp(-accel, accel);
            a += dt / 0.3 * (demand - a);
            r += a * dt;
        }
        (u, y)
    }

    #[test]
    fn the_acceleration_limit_is_read_from_large_steps_and_its_interval_covers_it() {
        let mut covered = 0;
        for seed in 0..20 {
            let (u, y) = limited(1.3, 0.8, 0.05, seed);
            let rises = rises_of(&u, &y, 0.1, 0.5, 0.01);
            assert_eq!(rises.len(), 7);
            // The 6 deg/s reversals: the 3 deg/s steps leave the limit before 40 % of the
            // way (the gain asks less than the limit below 1.6 deg/s of error).
            let fit = pooled_slope("yaw rate", "fly", &rises, 4.5, 2).unwrap();
            assert_eq!(fit.rises.len(), 3);
            assert!((fit.slope.value - 1.3).abs() < 0.05 * 1.3, "{fit:?}");
            covered += usize::from(fit.slope.covers(1.3));
        }
        assert!(covered >= 16, "covered {covered} of 20");
    }

    #[test]
    fn steps_too_small_to_reach_the_limit_are_refused_naming_the_manoeuvre() {
        let u: Vec<f64> = (0..400).map(|k| if k < 200 { 0.0 } else { 1.0 }).collect();
        let y: Vec<f64> = (0..400)
            .map(|k| {
                if k < 200 {
                    0.0
                } else {
                    1.0 - (-(k as f64 - 200.0) * 0.05).exp()
                }
            })
            .collect();
        let rises = rises_of(&u, &y, 0.1, 0.5, 0.01);
        let e = pooled_slope("yaw rate", "fly 3 deg/s steps", &rises, 2.5, 2).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("fly 3 deg/s steps") && text.contains("largest 1.000"),
            "{text}"
        );
    }
}
