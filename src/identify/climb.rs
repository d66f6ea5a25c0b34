//! The climb the airship sustains and the heave acceleration it reaches it with, from climb
//! steps (a height target raised well above the vehicle).
//!
//! A climb step shows both: the climb rate first ramps at the heave-acceleration limit (the
//! paper's a_h; the SITL's `controller.heave_accel_max`), then holds where the thrust or the
//! controller's climb limit binds (the vehicle's climb capability, `climb_mps`), then brakes
//! as the target nears. The held climb is the plateau: the stretch around the fastest climb
//! where the smoothed rate stays within [`PLATEAU_FRACTION`] of it, its ends trimmed; a_h is
//! the slope of the ramp towards that plateau ([`super::rise`]).

use super::estimate::Estimate;
use super::from_tlog::ClimbSample;
use super::held::{batch_mean, BATCHES};
use super::rise::Rise;
use super::series::FitError;

/// A height target at least this far above the vehicle makes a climb step, metres: enough to
/// reach the climb limit before the braking curve (`sqrt(a_h e)`) takes over.
pub const MIN_CLIMB_STEP_M: f64 = 5.0;
/// A gap in the telemetry longer than this ends a climb step, seconds: shorter ones (a
/// radio's lost second, a tlog writer's dropped frames) leave the step whole, since the
/// plateau is read on the samples' own times.
pub const MAX_CLIMB_GAP_S: f64 = 5.0;
/// The smoothed climb rate within this fraction of its peak is the plateau.
pub const PLATEAU_FRACTION: f64 = 0.95;
/// The shortest plateau read as a held climb, seconds.
pub const MIN_PLATEAU_S: f64 = 10.0;
/// The smoothing window of the plateau search, seconds.
const SMOOTH_S: f64 = 2.0;

pub const CLIMB_MANOEUVRE: &str = "fly a climb step: raise the height target 20 m or more above \
                                   the vehicle at cruise airspeed and hold it until reached";

/// One climb step: its ramp (for a_h) and its plateau (the climb held).
#[derive(Debug, Clone, PartialEq)]
pub struct ClimbStep {
    /// The climb held, m/s.
    pub held: Estimate,
    /// How long it was held, seconds.
    pub held_s: f64,
    /// The climb rate from the step on, towards the held climb.
    pub rise: Rise,
}

/// Every climb step of `samples` (a height target raised by at least [`MIN_CLIMB_STEP_M`]
/// above the vehicle and then held), or why there is none.
pub fn climb_steps(samples: &[ClimbSample]) -> Result<Vec<ClimbStep>, FitError> {
    let mut steps = Vec::new();
    let mut start = 0;
    for i in 1..=samples.len() {
        let ends = i == samples.len()
            || (samples[i].target_m - samples[start].target_m).abs() > 0.01
            || samples[i].t - samples[i - 1].t > MAX_CLIMB_GAP_S;
        if ends {
            let seg = &samples[start..i];
            if seg
                .first()
                .is_some_and(|s| s.target_m - s.height_m >= MIN_CLIMB_STEP_M)
            {
                if let Some(step) = plateau(seg) {
                    steps.push(step);
                }
            }
            start = i;
        }
    }
    if steps.is_empty() {
        return Err(FitError::NothingHeld {
            what: "climb",
            settle_s: MIN_PLATEAU_S,
            manoeuvre: CLIMB_MANOEUVRE,
        });
    }
    Ok(steps)
}

fn plateau(seg: &[ClimbSample]) -> Option<ClimbStep> {
    let n = seg.len();
    let span = seg.last()?.t - seg.first()?.t;
    if n < 3 || span <= 0.0 {
        return None;
    }
    let per_s = (n - 1) as f64 / span;
    let half = ((SMOOTH_S * per_s / 2.0).round() as usize).max(1);
    let smooth: Vec<f64> = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(half), (k + half + 1).min(n));
            seg[a..b].iter().map(|s| s.climb_mps).sum::<f64>() / (b - a) as f64
        })
        .collect();
    let (peak_at, peak) = smooth
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if peak <= 0.0 {
        return None;
    }
    let inside = |k: usize| smooth[k] >= PLATEAU_FRACTION * peak;
    let lo = (0..=peak_at).rev().take_while(|&k| inside(k)).last()?;
    let hi = (peak_at..n).take_while(|&k| inside(k)).last()?;
    // Trim a tenth off each end: the last of the ramp and the first of the braking.
    let trim = (hi - lo) / 10;
    let (lo, hi) = (lo + trim, hi - trim);
    let held_s = seg[hi].t - seg[lo].t;
    if held_s < MIN_PLATEAU_S || hi + 1 - lo < 2 * BATCHES {
        return None;
    }
    let v: Vec<f64> = seg[lo..=hi].iter().map(|s| s.climb_mps).collect();
    let held = batch_mean(&v);
    let t0 = seg[0].t;
    Some(ClimbStep {
        held,
        held_s,
        rise: Rise {
            t: seg[..=hi].iter().map(|s| s.t - t0).collect(),
            y: seg[..=hi].iter().map(|s| s.climb_mps).collect(),
            from: seg[0].climb_mps,
            to: held.value,
        },
    })
}

/// The climb held over all steps: the mean of their plateaus (weighted by inverse variance,
/// floored so a noiseless plateau does not take all the weight).
pub fn held_climb(steps: &[ClimbStep]) -> Estimate {
    let floor = 1e-6;
    let (mut sw, mut swx) = (0.0, 0.0);
    for s in steps {
        let w = 1.0 / s.held.se.max(floor).powi(2);
        sw += w;
        swx += w * s.held.value;
    }
    let value = swx / sw;
    let spread = if steps.len() > 1 {
        let m = steps.len() as f64;
        (steps
            .iter()
            .map(|s| (s.held.value - value).powi(2))
            .sum::<f64>()
            / (m - 1.0)
            / m)
            .sqrt()
    } else {
        0.0
    };
    Estimate {
        value,
        se: (1.0 / sw).sqrt().max(spread),
    }
}

#[cfg(test)]
mod tests {
    use super::super::rise::pooled_slope;
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// A height loop with heave-acceleration limit `a_h`, a climb limit `climb`, a braking
    /// curve, climbing 40 m from 5 m, measured with noise.
    fn climb_log(a_h: f64, climb: f64, noise: f64, seed: u64) -> Vec<ClimbSample> {
        let mut rng = StdRng::seed_from_u64(seed);
        let (dt, mut h, mut w) = (0.1, 5.0f64, 0.0f64);
        (0..3000)
            .map(|k| {
                let target = if k < 100 { 5.0 } else { 45.0 };
                let e = target - h;
                let want = e.signum() * (0.2 * e.abs()).min(climb).min((a_h * e.abs()).sqrt());
                w += ((0.5 * (want - w)).clamp(-a_h, a_h)) * dt;
                h += w * dt;
                ClimbSample {
                    t: k as f64 * dt,
                    target_m: target,
                    height_m: h,
                    climb_mps: w + noise * rng.random_range(-1.0..1.0),
                }
            })
            .collect()
    }

    #[test]
    fn a_climb_step_gives_the_climb_held_and_the_heave_acceleration() {
        let mut covered = (0, 0);
        for seed in 0..20 {
            let steps = climb_steps(&climb_log(0.02, 0.3, 0.01, seed)).unwrap();
            assert_eq!(steps.len(), 1);
            let held = held_climb(&steps);
            assert!((held.value - 0.3).abs() < 0.01, "{held:?}");
            covered.0 += usize::from(held.covers(0.3));
            let rises: Vec<Rise> = steps.iter().map(|s| s.rise.clone()).collect();
            let a_h = pooled_slope("heave", "climb", &rises, 0.05, 1).unwrap();
            assert!((a_h.slope.value - 0.02).abs() < 0.002, "{a_h:?}");
            covered.1 += usize::from(a_h.slope.covers(0.02));
        }
        assert!(
            covered.0 >= 15 && covered.1 >= 15,
            "covered {covered:?} of 20"
        );
    }

    #[test]
    fn a_log_without_a_climb_step_is_refused_with_the_manoeuvre() {
        let level: Vec<ClimbSample> = (0..600)
            .map(|k| ClimbSample {
                t: k as f64 * 0.1,
                target_m: 5.0,
                height_m: 5.0,
                climb_mps: 0.0,
            })
            .collect();
        let e = climb_steps(&level).unwrap_err();
        assert!(e.to_string().contains("raise the height target"), "{e}");
    }
}
