//! A logged command and the vehicle's response to it, checked and put on a uniform clock.
//!
//! Logs arrive at uneven rates (a setpoint stream at 10 Hz, ATTITUDE at whatever the flight
//! controller streams, gaps where a radio dropped frames); the fits want `y[k]`, `u[k]` on one
//! clock. [`resample`] interpolates both linearly onto steps of `dt` and refuses to bridge a
//! gap longer than `max_gap_s`, splitting the series there instead, so a lost second of
//! telemetry is not read as a smooth response.

/// One logged instant: the command in force and the response measured, on one clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Seconds, on any clock that only moves forward.
    pub t: f64,
    /// What was asked (a yaw rate, an airspeed, a climb rate).
    pub command: f64,
    /// What the vehicle did, in the command's units.
    pub response: f64,
}

/// Why a fit refuses: each names what the log lacks, never a confident number.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error(
        "{what}: sample {index} is not finite (t {t}, command {command}, response {response})"
    )]
    NotFinite {
        what: &'static str,
        index: usize,
        t: f64,
        command: f64,
        response: f64,
    },
    #[error("{what}: sample {index} goes back in time ({t} s after {previous} s)")]
    BackInTime {
        what: &'static str,
        index: usize,
        t: f64,
        previous: f64,
    },
    #[error(
        "{what}: {have} usable samples, at least {need} are needed \
         (fly a longer segment or log at a higher rate)"
    )]
    TooFewSamples {
        what: &'static str,
        have: usize,
        need: usize,
    },
    #[error("{what}: the command never changes (spread {spread:.3e}); {manoeuvre}")]
    NoExcitation {
        what: &'static str,
        spread: f64,
        manoeuvre: &'static str,
    },
    #[error(
        "{what}: the fitted response does not settle (pole {pole:.4}, needs 0 < pole < 1): \
         the log is not a stable first-order response"
    )]
    NotSettling { what: &'static str, pole: f64 },
    #[error(
        "{what}: the lag does not show (time constant {tau_s:.3} s ± {half_width_s:.3} s at \
         95 %; the response follows the command within {tracking_rms:.4} rms): the commands \
         change too slowly for it; {manoeuvre}"
    )]
    LagNotVisible {
        what: &'static str,
        tau_s: f64,
        half_width_s: f64,
        tracking_rms: f64,
        manoeuvre: &'static str,
    },
    #[error(
        "{what}: {have} steps of {min_step:.3} or more with a clean rise (largest {largest:.3}), \
         at least {need} are needed; {manoeuvre}"
    )]
    TooFewSteps {
        what: &'static str,
        have: usize,
        need: usize,
        min_step: f64,
        largest: f64,
        manoeuvre: &'static str,
    },
    #[error(
        "{what}: the log gives no wind (no WIND or WIND_COV): the air-relative surge is the \
         ground velocity minus the wind, and none is known; {manoeuvre}"
    )]
    NoWind {
        what: &'static str,
        manoeuvre: &'static str,
    },
    #[error("{what}: {why}")]
    NotInLog { what: &'static str, why: String },
    #[error("{what}: no command is held for {settle_s} s or more; {manoeuvre}")]
    NothingHeld {
        what: &'static str,
        settle_s: f64,
        manoeuvre: &'static str,
    },
    #[error(
        "{what}: {have} turns held at {min_rate} deg/s or more each way ({right} right, \
         {left} left), at least {need} in all and one each way are needed; {manoeuvre}"
    )]
    TooFewTurns {
        what: &'static str,
        have: usize,
        right: usize,
        left: usize,
        need: usize,
        min_rate: f64,
        manoeuvre: &'static str,
    },
}

/// One gap-free stretch on the uniform clock: the commands and the responses, equally long.
pub type Run = (Vec<f64>, Vec<f64>);

/// Checks `samples` (finite, time never going back) and interpolates them onto steps of `dt`,
/// split into runs wherever two samples are more than `max_gap_s` apart. Each run is a pair of
/// equally long vectors (commands, responses).
pub fn resample(
    what: &'static str,
    samples: &[Sample],
    dt: f64,
    max_gap_s: f64,
) -> Result<Vec<Run>, FitError> {
    check(what, samples)?;
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=samples.len() {
        let gap = i == samples.len() || samples[i].t - samples[i - 1].t > max_gap_s;
        if gap {
            if let Some(run) = resample_run(&samples[start..i], dt) {
                runs.push(run);
            }
            start = i;
        }
    }
    Ok(runs)
}

fn check(what: &'static str, samples: &[Sample]) -> Result<(), FitError> {
    for (index, s) in samples.iter().enumerate() {
        if !(s.t.is_finite() && s.command.is_finite() && s.response.is_finite()) {
            return Err(FitError::NotFinite {
                what,
                index,
                t: s.t,
                command: s.command,
                response: s.response,
            });
        }
        if index > 0 && s.t < samples[index - 1].t {
            return Err(FitError::BackInTime {
                what,
                index,
                t: s.t,
                previous: samples[index - 1].t,
            });
        }
    }
    Ok(())
}

/// One run without gaps, interpolated at `t0, t0 + dt, …` up to its last sample.
fn resample_run(run: &[Sample], dt: f64) -> Option<Run> {
    let (first, last) = (run.first()?, run.last()?);
    // A hair of slack so that a run of exactly `n dt` (in decimal seconds) keeps its last step.
    let steps = ((last.t - first.t) / dt + 1e-9).floor() as usize + 1;
    let (mut u, mut y) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    let mut j = 0;
    for k in 0..steps {
        let t = first.t + k as f64 * dt;
        while j + 1 < run.len() && run[j + 1].t < t {
            j += 1;
        }
        let (a, b) = (run[j], run[(j + 1).min(run.len() - 1)]);
        let f = if b.t > a.t {
            ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        u.push(a.command + f * (b.command - a.command));
        y.push(a.response + f * (b.response - a.response));
    }
    Some((u, y))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: f64, command: f64, response: f64) -> Sample {
        Sample {
            t,
            command,
            response,
        }
    }

    #[test]
    fn uneven_samples_are_interpolated_onto_the_clock() {
        let samples = [s(0.0, 0.0, 0.0), s(0.3, 3.0, 6.0), s(1.0, 3.0, 6.0)];
        let runs = resample("yaw rate", &samples, 0.1, 1.0).unwrap();
        assert_eq!(runs.len(), 1);
        let (u, y) = &runs[0];
        assert_eq!(u.len(), 11);
        assert!((u[1] - 1.0).abs() < 1e-12 && (y[2] - 4.0).abs() < 1e-12);
        assert!((u[10] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_gap_splits_the_series_instead_of_being_bridged() {
        let samples = [
            s(0.0, 0.0, 0.0),
            s(0.1, 0.0, 0.0),
            s(5.0, 1.0, 1.0),
            s(5.1, 1.0, 1.0),
        ];
        let runs = resample("yaw rate", &samples, 0.1, 1.0).unwrap();
        assert_eq!(runs.len(), 2);
        assert!(runs.iter().all(|(u, _)| u.len() == 2));
    }

    #[test]
    fn bad_samples_are_named() {
        let nan = [s(0.0, 0.0, 0.0), s(0.1, f64::NAN, 0.0)];
        let e = resample("yaw rate", &nan, 0.1, 1.0).unwrap_err();
        assert!(e.to_string().contains("sample 1 is not finite"), "{e}");
        let back = [s(1.0, 0.0, 0.0), s(0.5, 0.0, 0.0)];
        let e = resample("yaw rate", &back, 0.1, 1.0).unwrap_err();
        assert!(e.to_string().contains("goes back in time"), "{e}");
    }
}
