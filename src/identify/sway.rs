//! The hull's sway in a turn: how fast it slides sideways through the air per deg/s of yaw
//! rate, `v = s r` (m/s to starboard, `r` positive turning right).
//!
//! The planner's eqs. 7-8 move the airship along its heading; a hull turning slides outwards
//! (on the bundled SITL 0.065 m/s per deg/s, which carries all of its 1.6 m per-decision
//! displacement error, results/identification/displacement.md). It is read from the held
//! turns of a log: each stretch where the yaw-rate command stays put gives the yaw rate
//! held and, over the same instants, the sway held ([`super::held`]); the gain is the
//! least-squares line through the origin over those pairs, its interval from the pairs'
//! scatter about it (Student's t: a log holds a handful of turns, not hundreds of samples).

use super::estimate::{Estimate, Z95};
use super::held::held_levels;
use super::series::{FitError, Sample};

/// The smallest held yaw rate that counts as a turn, deg/s (the planner's ramps start at 0;
/// below it the sway is the air data's noise rather than the turn's).
pub const MIN_TURN_DEG_S: f64 = 1.0;

/// Held turns needed in all (at least one each way, so a trim's sideways bias does not read
/// as a gain).
pub const MIN_TURNS: usize = 3;

/// The fitted gain and the pairs it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct SwayFit {
    /// m/s of sway to starboard per deg/s of yaw rate.
    pub gain: Estimate,
    /// (yaw rate held deg/s, sway held m/s) of every turn used.
    pub turns: Vec<(f64, f64)>,
    /// Root mean square of the pairs' sway about the line, m/s.
    pub residual_rms: f64,
}

/// The two-sided 95 % quantile of Student's t for `dof` degrees of freedom (1-30; beyond, the
/// value at 30, which is 4 % wider than the normal's).
fn t95(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    T[dof.clamp(1, 30) - 1]
}

/// The sway gain of a log: `sway` and `rate` are the yaw-rate command in force against the
/// air-relative sway and against the yaw rate, sampled at the same instants
/// ([`super::from_tlog::Series`]); held like the yaw rates are (`dt`, `max_gap_s`,
/// `settle_s`, `tolerance` as [`held_levels`]).
pub fn sway_per_yaw_rate(
    manoeuvre: &'static str,
    sway: &[Sample],
    rate: &[Sample],
    (dt, max_gap_s, settle_s, tolerance): (f64, f64, f64, f64),
) -> Result<SwayFit, FitError> {
    let what = "sway";
    let held = |s: &[Sample]| held_levels(what, manoeuvre, s, dt, max_gap_s, settle_s, tolerance);
    let (v, r) = (held(sway)?, held(rate)?);
    // Same instants, same commands: the same stretches, in order.
    let turns: Vec<(f64, f64)> = r
        .iter()
        .zip(&v)
        .map(|(r, v)| (r.held.value, v.held.value))
        .filter(|(r, _)| r.abs() >= MIN_TURN_DEG_S)
        .collect();
    let right = turns.iter().filter(|(r, _)| *r > 0.0).count();
    let left = turns.len() - right;
    if turns.len() < MIN_TURNS || right == 0 || left == 0 {
        return Err(FitError::TooFewTurns {
            what,
            have: turns.len(),
            right,
            left,
            need: MIN_TURNS,
            min_rate: MIN_TURN_DEG_S,
            manoeuvre,
        });
    }
    let rr: f64 = turns.iter().map(|(r, _)| r * r).sum();
    let gain = turns.iter().map(|(r, v)| r * v).sum::<f64>() / rr;
    let ss: f64 = turns.iter().map(|(r, v)| (v - gain * r).powi(2)).sum();
    let dof = turns.len() - 1;
    // The interval is `gain ± t95 · se`; an Estimate's is `± Z95 · se`, so its se is scaled.
    let se = (ss / dof as f64 / rr).sqrt() * t95(dof) / Z95;
    Ok(SwayFit {
        gain: Estimate { value: gain, se },
        residual_rms: (ss / turns.len() as f64).sqrt(),
        turns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A yaw loop of time constant 2 s commanded `commands` for 40 s each, sliding sideways
    /// at `gain` per deg/s through a first-order lag of 1 s, with uniform sway noise of
    /// ±0.01 m/s (a fixed pseudo-random sequence).
    fn turns(commands: &[f64], gain: f64) -> (Vec<Sample>, Vec<Sample>) {
        let (dt, mut r, mut v) = (0.1, 0.0, 0.0);
        let (mut sway, mut rate) = (Vec::new(), Vec::new());
        let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
        for i in 0..commands.len() * 400 {
            let u = commands[i / 400];
            r += dt / 2.0 * (u - r);
            v += dt * (gain * r - v);
            let t = i as f64 * dt;
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let noise = 0.01 * ((seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0);
            sway.push(Sample {
                t,
                command: u,
                response: v + noise,
            });
            rate.push(Sample {
                t,
                command: u,
                response: r,
            });
        }
        (sway, rate)
    }

    const HELD: (f64, f64, f64, f64) = (0.1, 1.0, 5.0, 0.02);

    #[test]
    fn the_gain_of_held_turns_each_way_is_read_with_an_interval_covering_it() {
        let (sway, rate) = turns(&[0.0, 3.0, 0.0, -3.0, 2.0, -2.0, 0.0], -0.065);
        let f = sway_per_yaw_rate("fly turns", &sway, &rate, HELD).unwrap();
        assert_eq!(f.turns.len(), 4);
        assert!((f.gain.value + 0.065).abs() < 1e-3, "{:?}", f.gain);
        assert!(f.gain.covers(-0.065), "{:?}", f.gain);
        assert!(
            f.gain.se > 0.0 && f.gain.relative_half_width() < 0.05,
            "{f:?}"
        );
    }

    #[test]
    fn turns_one_way_only_or_too_few_are_refused_naming_what_to_fly() {
        let (sway, rate) = turns(&[0.0, 3.0, 0.0, 2.0, 0.0, 1.5], -0.065);
        let e = sway_per_yaw_rate("fly turns each way", &sway, &rate, HELD).unwrap_err();
        let text = e.to_string();
        assert!(
            matches!(
                e,
                FitError::TooFewTurns {
                    right: 3,
                    left: 0,
                    ..
                }
            ) && text.contains("fly turns each way"),
            "{text}"
        );
        let (sway, rate) = turns(&[0.0, 3.0, -3.0], -0.065);
        let e = sway_per_yaw_rate("fly turns", &sway, &rate, HELD).unwrap_err();
        assert!(matches!(e, FitError::TooFewTurns { have: 2, .. }), "{e}");
        // Slow turns only (0.5 deg/s): no turn counts.
        let (sway, rate) = turns(&[0.5, -0.5, 0.5, -0.5], -0.065);
        let e = sway_per_yaw_rate("fly turns", &sway, &rate, HELD).unwrap_err();
        assert!(matches!(e, FitError::TooFewTurns { have: 0, .. }), "{e}");
    }
}
