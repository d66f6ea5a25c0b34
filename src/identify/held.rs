//! The levels the vehicle settles at while a command is held.
//!
//! The planner's rate axis (±3 deg/s in the paper) assumes the vehicle holds every rate on it;
//! a real airship's yaw authority may hold less, and differently each way (a propeller's
//! torque, a rudder trim). What it holds is read from the log directly: every stretch where
//! the command stays put for at least `settle_s` is one [`HeldLevel`], its response averaged
//! after the first `settle_s` (the transient), its standard error from batch means (the
//! response's samples are correlated, so `σ/√n` would be too narrow).

use super::estimate::Estimate;
use super::series::{resample, FitError, Sample};

/// Batches of a held stretch for its standard error.
pub const BATCHES: usize = 5;

/// One stretch of a held command and where the response settled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldLevel {
    /// The command held.
    pub command: f64,
    /// The response's mean after the transient.
    pub held: Estimate,
    /// How long the command was held, seconds.
    pub duration_s: f64,
}

/// The levels held at the edge of what was asked each way: where the largest command of each
/// sign settled, on its longest hold (`None` where no command of that sign was held).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldLimits {
    pub positive: Option<HeldLevel>,
    pub negative: Option<HeldLevel>,
}

/// Every stretch of `samples` (resampled every `dt`, split at gaps over `max_gap_s`) where the
/// command stays within `tolerance` of where the stretch began for at least `2 settle_s`,
/// settled over its part after `settle_s` or its second half, whichever is shorter.
pub fn held_levels(
    what: &'static str,
    manoeuvre: &'static str,
    samples: &[Sample],
    dt: f64,
    max_gap_s: f64,
    settle_s: f64,
    tolerance: f64,
) -> Result<Vec<HeldLevel>, FitError> {
    let runs = resample(what, samples, dt, max_gap_s)?;
    let settle = (settle_s / dt).ceil() as usize;
    let mut levels = Vec::new();
    for (u, y) in &runs {
        let mut start = 0;
        for i in 1..=u.len() {
            if i == u.len() || (u[i] - u[start]).abs() > tolerance {
                if i - start >= 2 * settle.max(BATCHES) {
                    // The transient is skipped for `settle_s` or half the stretch, whichever
                    // is longer: a slow loop overshoots or creeps for longer than a fast one.
                    let skip = settle.max((i - start) / 2);
                    levels.push(level(&u[start..i], &y[start + skip..i], dt));
                }
                start = i;
            }
        }
    }
    if levels.is_empty() {
        return Err(FitError::NothingHeld {
            what,
            settle_s,
            manoeuvre,
        });
    }
    Ok(levels)
}

fn level(u: &[f64], settled: &[f64], dt: f64) -> HeldLevel {
    HeldLevel {
        command: u.iter().sum::<f64>() / u.len() as f64,
        held: batch_mean(settled),
        duration_s: u.len() as f64 * dt,
    }
}

/// The mean of a settled stretch (at least [`BATCHES`] values) and its standard error from
/// [`BATCHES`] batch means: its samples are correlated, so `σ/√n` would be too narrow.
pub fn batch_mean(settled: &[f64]) -> Estimate {
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let batch = settled.len() / BATCHES;
    let means: Vec<f64> = (0..BATCHES)
        .map(|b| mean(&settled[b * batch..(b + 1) * batch]))
        .collect();
    let m = mean(&means);
    let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (BATCHES - 1) as f64;
    Estimate {
        value: mean(settled),
        se: (var / BATCHES as f64).sqrt(),
    }
}

impl HeldLimits {
    /// For each sign, the level of the largest command of that sign, held longest among
    /// stretches of that command: the steady rate at the edge of what was asked (a short
    /// stretch right after a reversal still overshoots, so the longest hold stands for it).
    pub fn of(levels: &[HeldLevel]) -> HeldLimits {
        let pick = |positive: bool| {
            let of_sign = || {
                levels.iter().filter(move |l| {
                    if positive {
                        l.command > 0.0
                    } else {
                        l.command < 0.0
                    }
                })
            };
            let extreme = of_sign().map(|l| l.command.abs()).fold(0.0, f64::max);
            of_sign()
                .filter(|l| l.command.abs() >= extreme - 1e-9 * extreme.max(1.0))
                .copied()
                .max_by(|a, b| a.duration_s.total_cmp(&b.duration_s))
        };
        HeldLimits {
            positive: pick(true),
            negative: pick(false),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A yaw loop of time constant 2 s whose rate saturates at +2.5 and −1.5 deg/s, commanded
    /// 1, 2, 3 deg/s each way for 30 s each.
    fn saturating_log() -> Vec<Sample> {
        let (dt, tau, mut y) = (0.1, 2.0, 0.0);
        let commands = [1.0, 2.0, 3.0, -1.0, -2.0, -3.0];
        (0..commands.len() * 300)
            .map(|i| {
                let u: f64 = commands[i / 300];
                let s = Sample {
                    t: i as f64 * dt,
                    command: u,
                    response: y,
                };
                y += dt / tau * (u.clamp(-1.5, 2.5) - y);
                s
            })
            .collect()
    }

    #[test]
    fn the_rates_held_each_way_are_read_with_their_saturation() {
        let levels =
            held_levels("yaw rate", "fly", &saturating_log(), 0.1, 1.0, 10.0, 0.01).unwrap();
        assert_eq!(levels.len(), 6);
        let held: Vec<f64> = levels.iter().map(|l| l.held.value).collect();
        for (h, want) in held.iter().zip([1.0, 2.0, 2.5, -1.0, -1.5, -1.5]) {
            assert!((h - want).abs() < 0.01, "{held:?}");
        }
        let limits = HeldLimits::of(&levels);
        assert!((limits.positive.unwrap().held.value - 2.5).abs() < 0.01);
        assert!((limits.negative.unwrap().held.value + 1.5).abs() < 0.01);
        assert_eq!(limits.positive.unwrap().command, 3.0);
    }

    #[test]
    fn a_command_never_held_long_enough_is_refused_with_what_to_fly() {
        let log: Vec<Sample> = (0..600)
            .map(|i| Sample {
                t: i as f64 * 0.1,
                command: (i / 20) as f64,
                response: 0.0,
            })
            .collect();
        let e = held_levels(
            "yaw rate",
            "hold each rate for 20 s",
            &log,
            0.1,
            1.0,
            10.0,
            0.01,
        )
        .unwrap_err();
        assert!(e.to_string().contains("hold each rate for 20 s"), "{e}");
    }

    #[test]
    fn the_edge_held_is_the_longest_hold_of_the_largest_command_not_an_overshoot() {
        // +3 held 60 s (settles at 3), then a 12 s doublet leg at +3 read mid-overshoot at 3.3,
        // and +2 held.
        let mut log = Vec::new();
        let mut t = 0.0;
        for (command, response, secs) in [
            (3.0, 3.0, 60.0),
            (-3.0, -3.0, 30.0),
            (3.0, 3.3, 12.0),
            (2.0, 2.0, 30.0),
        ] {
            for _ in 0..(secs * 10.0) as usize {
                log.push(Sample {
                    t,
                    command,
                    response,
                });
                t += 0.1;
            }
        }
        let levels = held_levels("yaw rate", "fly", &log, 0.1, 1.0, 5.0, 0.01).unwrap();
        assert_eq!(levels.len(), 4);
        let limits = HeldLimits::of(&levels);
        let positive = limits.positive.unwrap();
        assert!((positive.held.value - 3.0).abs() < 1e-9 && positive.duration_s > 50.0);
        assert!((limits.negative.unwrap().held.value + 3.0).abs() < 1e-9);
    }
}
