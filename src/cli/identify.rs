//! `leeway identify LOG... [-o vehicle.toml]`: the planner's vehicle keys identified from
//! tlogs of the airship's own flights.
//!
//! Reads each tlog ([`crate::identify::from_tlog`]) and fits, from whichever segments excite
//! them, each with a 95 % interval and its residual:
//! - α: the slope of the yaw rate over the early part of large yaw-rate steps, where the
//!   flight controller's acceleration limit binds ([`crate::identify::rise`]: the linear ramp
//!   of the paper's eq. 6, not a lag's initial slope);
//! - the yaw rates held each way ([`crate::identify::held_levels`]) and the yaw-rate lag τ
//!   ([`crate::identify::fit_first_order`]);
//! - the surge through the air held and its lag: ground velocity minus the logged wind
//!   (`WIND_COV` or `WIND`), refused when the log gives no wind;
//! - the climb held at a climb step and the heave acceleration a_h of its ramp
//!   ([`crate::identify::climb`]).
//!
//! Each key the logs do not identify is reported with the reason and the manoeuvre that
//! would. With `-o`, the identified keys are written as a vehicle file
//! ([`crate::mission::vehicle_file`]) atomically. Logs identifying nothing are refused (exit
//! 2) naming what each key lacks. Logs are pooled: each is a run of its own (no equation
//! spans two logs).

use crate::fc::ardupilot::FcParams;
use crate::identify::climb::{climb_steps, held_climb, ClimbStep, CLIMB_MANOEUVRE};
use crate::identify::from_tlog::{read_series, ClimbSample, Series};
use crate::identify::rise::{pooled_slope, rises_of, SlopeFit};
use crate::identify::{
    fit_first_order, held_levels, resample, Estimate, FitError, HeldLevel, HeldLimits, LagFit,
    Sample,
};
use crate::mission::vehicle_file::{Interval, VehicleFile};
use std::fmt;
use std::path::{Path, PathBuf};

/// The largest tlog read: a day of telemetry at a few hundred frames a second.
pub const MAX_TLOG_BYTES: u64 = 4 << 30;
/// The clock the series are resampled on, seconds (ATTITUDE streams at 10 Hz or more).
pub const DT_S: f64 = 0.1;
/// A gap in the telemetry longer than this splits a series, seconds.
pub const MAX_GAP_S: f64 = 1.0;
/// The transient skipped before a held command's level is read, seconds (several time
/// constants of a companion-commanded yaw loop).
pub const SETTLE_S: f64 = 5.0;
/// How far a command may wander and still count as held, deg/s.
pub const HELD_TOLERANCE_DEG_S: f64 = 0.02;
/// How far a surge command may wander and still count as held, m/s.
pub const HELD_TOLERANCE_MPS: f64 = 0.005;
/// The smallest yaw-rate step that shows α, deg/s: smaller steps may never reach the
/// acceleration limit (a loop gain of 0.8 /s asks 1.3 deg/s² only beyond 1.6 deg/s of error).
pub const MIN_ALPHA_STEP_DEG_S: f64 = 2.0;
/// α is read from the steps at least this fraction of the largest one.
pub const ALPHA_STEP_FRACTION: f64 = 0.75;
/// A command jump at least this large starts a rise (deg/s; the planner's ramps move the
/// command by 0.005 deg/s a sample, far below it).
pub const MIN_JUMP_DEG_S: f64 = 0.5;

const YAW_MANOEUVRE: &str = "fly yaw-rate steps or doublets (`leeway fly --identify`, or a \
                             mission's turns)";
const ALPHA_MANOEUVRE: &str = "fly yaw-rate steps of 3 deg/s or more each way (doublets +3 / -3 \
                               deg/s), two or more";
const HOLD_MANOEUVRE: &str = "hold a yaw rate of each sign for 10 s or more";
const SWAY_MANOEUVRE: &str = "hold yaw rates of 1 deg/s or more each way for 10 s or more, \
                              three or more, with a flight controller that reports its wind \
                              estimate";
const SURGE_MANOEUVRE: &str = "fly surge steps (airspeed setpoints changed and held 20 s or \
                               more) with a flight controller that reports its wind estimate";

/// Why nothing was identified.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    #[error("{path}: {why}")]
    Log { path: PathBuf, why: String },
    #[error("the logs identify no vehicle key:\n{0}")]
    Nothing(String),
    #[error("writing {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl IdentifyError {
    /// Bad input (exit 2): everything but a failed write.
    pub fn is_input(&self) -> bool {
        !matches!(self, IdentifyError::Write { .. })
    }
}

/// What the logs identify: each key's fit or why the logs do not show it.
#[derive(Debug, Clone)]
pub struct Identified {
    pub logs: usize,
    pub samples: usize,
    pub surge_samples: usize,
    pub climb_samples: usize,
    /// The yaw-rate loop's lag, or why the logs do not show it (the held rates may still be
    /// read: a lag hidden by slow commands does not hide where the rate settles).
    pub yaw: Result<LagFit, FitError>,
    pub held: Result<HeldLimits, FitError>,
    pub alpha: Result<SlopeFit, FitError>,
    pub surge_lag: Result<LagFit, FitError>,
    /// The surge held at the command held longest.
    pub surge_held: Result<HeldLevel, FitError>,
    pub climb: Result<(Estimate, Vec<ClimbStep>), FitError>,
    pub a_h: Result<SlopeFit, FitError>,
    /// The sway per yaw rate in held turns.
    pub sway: Result<crate::identify::sway::SwayFit, FitError>,
    /// Whether the climb is through the air (a vertical wind was logged).
    pub vertical_wind_logged: bool,
}

/// Reads `logs` and fits every key they excite. `stated`: the flight controller's parameters
/// as the user gives them (`--fc-param`), for an `ardupilot-blimp` log whose `PARAM_VALUE`s
/// lack some the sticks' scaling needs (the log's own win).
pub fn identify(logs: &[PathBuf], stated: &FcParams) -> Result<Identified, IdentifyError> {
    let all = read_all(logs, stated)?;
    let yaw = fit_first_order("yaw rate", YAW_MANOEUVRE, &all.yaw, DT_S, MAX_GAP_S);
    let held = held_levels(
        "yaw rate",
        HOLD_MANOEUVRE,
        &all.yaw,
        DT_S,
        MAX_GAP_S,
        SETTLE_S,
        HELD_TOLERANCE_DEG_S,
    )
    .map(|levels| HeldLimits::of(&levels));
    let alpha = alpha_fit(&all.yaw);
    let (surge_lag, surge_held) = surge_fits(&all);
    let steps = if all.climb.is_empty() && !all.height_targets {
        Err(FitError::NotInLog {
            what: "climb",
            why: format!(
                "the ardupilot-blimp profile's throttle is a climb rate its height loop chose, \
                 not a height target, so its RC overrides show no climb step; {CLIMB_MANOEUVRE} \
                 (with the leeway profile's setpoints)"
            ),
        })
    } else {
        climb_steps(&all.climb)
    };
    let a_h = steps.as_ref().map_err(Clone::clone).and_then(|steps| {
        let rises: Vec<_> = steps.iter().map(|s| s.rise.clone()).collect();
        pooled_slope("heave acceleration", CLIMB_MANOEUVRE, &rises, 0.0, 1)
    });
    let climb = steps.map(|steps| (held_climb(&steps), steps));
    let sway = if all.wind_messages == 0 {
        Err(FitError::NoWind {
            what: "sway",
            manoeuvre: SWAY_MANOEUVRE,
        })
    } else {
        crate::identify::sway::sway_per_yaw_rate(
            SWAY_MANOEUVRE,
            &all.sway,
            &all.sway_rate,
            (DT_S, MAX_GAP_S, SETTLE_S, HELD_TOLERANCE_DEG_S),
        )
    };
    let out = Identified {
        logs: logs.len(),
        samples: all.yaw.len(),
        surge_samples: all.surge.len(),
        climb_samples: all.climb.len(),
        yaw,
        held,
        alpha,
        surge_lag,
        surge_held,
        climb,
        a_h,
        sway,
        vertical_wind_logged: all.vertical_wind_logged,
    };
    let file = out.vehicle_file();
    if file.identified.is_empty() {
        let reasons: Vec<String> = file
            .not_identified
            .iter()
            .map(|(k, why)| format!("  {k}: {why}"))
            .collect();
        return Err(IdentifyError::Nothing(reasons.join("\n")));
    }
    Ok(out)
}

/// The series of every log, one after the other: each log is a run of its own, shifted past
/// the previous one by more than a gap.
fn read_all(logs: &[PathBuf], stated: &FcParams) -> Result<Series, IdentifyError> {
    let mut all = Series {
        height_targets: true,
        ..Series::default()
    };
    for path in logs {
        let s = read_log(path, stated)?;
        // Each log is a run of its own: shift it past the previous one by more than a gap.
        let shift = all
            .yaw
            .last()
            .map(|l| l.t.max(all.climb.last().map_or(l.t, |c| c.t)))
            .zip(s.yaw.first().map(|f| f.t))
            .map_or(0.0, |(last, first)| last + 10.0 * MAX_GAP_S - first);
        let moved = |v: &[Sample]| -> Vec<Sample> {
            v.iter()
                .map(|x| Sample {
                    t: x.t + shift,
                    ..*x
                })
                .collect()
        };
        all.yaw.extend(moved(&s.yaw));
        all.surge.extend(moved(&s.surge));
        all.sway.extend(moved(&s.sway));
        all.sway_rate.extend(moved(&s.sway_rate));
        all.climb.extend(s.climb.iter().map(|c| ClimbSample {
            t: c.t + shift,
            ..*c
        }));
        all.wind_messages += s.wind_messages;
        all.vertical_wind_logged |= s.vertical_wind_logged;
        all.height_targets &= s.height_targets;
        all.overrides += s.overrides;
        all.surge_unscaled = all.surge_unscaled.or(s.surge_unscaled);
    }
    Ok(all)
}

/// The surge's lag and the surge held longest, or why the logs do not show them (no scaling
/// for the sticks' surge, or no wind logged to take it through the air).
fn surge_fits(all: &Series) -> (Result<LagFit, FitError>, Result<HeldLevel, FitError>) {
    if let Some(why) = &all.surge_unscaled {
        let unscaled = FitError::NotInLog {
            what: "surge",
            why: why.clone(),
        };
        (Err(unscaled.clone()), Err(unscaled))
    } else if all.wind_messages == 0 {
        let no_wind = FitError::NoWind {
            what: "surge",
            manoeuvre: SURGE_MANOEUVRE,
        };
        (Err(no_wind.clone()), Err(no_wind))
    } else {
        (
            fit_first_order("surge", SURGE_MANOEUVRE, &all.surge, DT_S, MAX_GAP_S),
            held_levels(
                "surge",
                SURGE_MANOEUVRE,
                &all.surge,
                DT_S,
                MAX_GAP_S,
                SETTLE_S,
                HELD_TOLERANCE_MPS,
            )
            .map(|levels| {
                *levels
                    .iter()
                    .max_by(|a, b| a.duration_s.total_cmp(&b.duration_s))
                    .expect("held_levels returns at least one level")
            }),
        )
    }
}

/// α from the yaw-rate steps at least [`ALPHA_STEP_FRACTION`] of the largest (and at least
/// [`MIN_ALPHA_STEP_DEG_S`]).
fn alpha_fit(yaw: &[Sample]) -> Result<SlopeFit, FitError> {
    let runs = resample("yaw acceleration", yaw, DT_S, MAX_GAP_S)?;
    let rises: Vec<_> = runs
        .iter()
        .flat_map(|(u, y)| rises_of(u, y, DT_S, MIN_JUMP_DEG_S, HELD_TOLERANCE_DEG_S))
        .collect();
    let largest = rises
        .iter()
        .map(|r| (r.to - r.from).abs())
        .fold(0.0, f64::max);
    let min_step = (ALPHA_STEP_FRACTION * largest).max(MIN_ALPHA_STEP_DEG_S);
    pooled_slope("yaw acceleration", ALPHA_MANOEUVRE, &rises, min_step, 2)
}

fn read_log(path: &Path, stated: &FcParams) -> Result<Series, IdentifyError> {
    let err = |why: String| IdentifyError::Log {
        path: path.to_path_buf(),
        why,
    };
    let bytes = crate::bounded_file::read(path, MAX_TLOG_BYTES).map_err(|e| err(e.to_string()))?;
    read_series(&bytes, stated).map_err(err)
}

/// `got` into the vehicle file: its value and interval under `key` when it is usable
/// ([`usable`]), else why not.
fn put(f: &mut VehicleFile, key: &str, got: Result<Interval, String>) {
    match got.and_then(|i| usable(key, i)) {
        Ok(i) => {
            let v = Some(i.value);
            match key {
                "alpha_deg_s2" => f.alpha_deg_s2 = v,
                "a_h" => f.a_h = v,
                "v_x0" => f.v_x0 = v,
                "climb_mps" => f.climb_mps = v,
                "rate_max_deg_s" => f.rate_max_deg_s = v,
                "rate_min_deg_s" => f.rate_min_deg_s = v,
                "yaw_lag_s" => f.yaw_lag_s = v,
                "sway_per_yaw_rate" => f.sway_per_yaw_rate = v,
                _ => f.surge_lag_s = v,
            }
            f.identified.insert(key.into(), i);
        }
        Err(why) => {
            f.not_identified.insert(key.into(), why);
        }
    }
}

fn interval(e: &Estimate, residual_rms: f64, from: String) -> Interval {
    let (lo, hi) = e.ci95();
    Interval {
        value: e.value,
        lo,
        hi,
        residual_rms,
        from,
    }
}

impl Identified {
    /// The sway gain's interval and where it came from, or why the logs do not show it.
    fn sway_interval(&self) -> Result<Interval, String> {
        self.sway.as_ref().map_err(|e| e.to_string()).map(|s| {
            let max = s.turns.iter().map(|t| t.0.abs()).fold(0.0, f64::max);
            interval(
                &s.gain,
                s.residual_rms,
                format!(
                    "sway through the air (ground velocity minus the logged wind) against the \
                     yaw rate held, through the origin, over {} held turns of up to {max:.2} \
                     deg/s (residual in m/s)",
                    s.turns.len()
                ),
            )
        })
    }

    /// The vehicle file of what was identified: each key's value and interval, or why not.
    pub fn vehicle_file(&self) -> VehicleFile {
        let mut f = VehicleFile::default();
        self.put_yaw_keys(&mut f);
        self.put_surge_and_climb_keys(&mut f);
        f
    }

    /// α, the held yaw rates and the yaw-rate lag.
    fn put_yaw_keys(&self, f: &mut VehicleFile) {
        put(
            f,
            "alpha_deg_s2",
            self.alpha.as_ref().map_err(|e| e.to_string()).map(|a| {
                interval(
                    &a.slope,
                    a.residual_rms,
                    format!(
                        "slope of the yaw rate over {:.0}-{:.0} % of the way to the command in \
                         {} yaw-rate steps of {:.2} deg/s or more (the acceleration limit)",
                        100.0 * crate::identify::rise::RISE_WINDOW.0,
                        100.0 * crate::identify::rise::RISE_WINDOW.1,
                        a.rises.len(),
                        a.rises.iter().map(|r| r.0).fold(f64::INFINITY, f64::min)
                    ),
                )
            }),
        );
        for (key, positive) in [("rate_max_deg_s", true), ("rate_min_deg_s", false)] {
            let got = match &self.held {
                Err(e) => Err(e.to_string()),
                Ok(limits) => {
                    let level = if positive {
                        limits.positive
                    } else {
                        limits.negative
                    };
                    level.map(|l| held_rate(&l, self.yaw_rms())).ok_or_else(|| {
                        format!(
                            "yaw rate: no {} rate held; {HOLD_MANOEUVRE}",
                            if positive { "positive" } else { "negative" }
                        )
                    })
                }
            };
            put(f, key, got);
        }
        put(
            f,
            "yaw_lag_s",
            self.yaw.as_ref().map_err(|e| e.to_string()).map(|y| {
                interval(
                    &y.tau_s,
                    y.one_step_rms,
                    format!(
                        "first-order yaw-rate response, refined IV over {} equations (residual \
                         in deg/s)",
                        y.equations
                    ),
                )
            }),
        );
    }

    /// The surge held, the surge's lag, the climb rate held and the heave acceleration.
    fn put_surge_and_climb_keys(&self, f: &mut VehicleFile) {
        put(
            f,
            "v_x0",
            self.surge_held
                .as_ref()
                .map_err(|e| e.to_string())
                .map(|l| {
                    interval(
                        &l.held,
                        l.held.se,
                        format!(
                        "surge through the air (ground velocity minus the logged wind) held at \
                         {:.3} m/s asked for {:.0} s",
                        l.command, l.duration_s
                    ),
                    )
                }),
        );
        put(f, "sway_per_yaw_rate", self.sway_interval());
        put(
            f,
            "surge_lag_s",
            self.surge_lag.as_ref().map_err(|e| e.to_string()).map(|s| {
                interval(
                    &s.tau_s,
                    s.one_step_rms,
                    format!(
                        "first-order surge response, refined IV over {} equations (residual in \
                         m/s)",
                        s.equations
                    ),
                )
            }),
        );
        put(
            f,
            "climb_mps",
            self.climb
                .as_ref()
                .map_err(|e| e.to_string())
                .map(|(c, steps)| {
                    interval(
                        c,
                        c.se,
                        format!(
                            "climb rate held {} at {} climb step(s), {:.0} s in all",
                            if self.vertical_wind_logged {
                                "through the air"
                            } else {
                                "over the ground (no vertical wind logged)"
                            },
                            steps.len(),
                            steps.iter().map(|s| s.held_s).sum::<f64>()
                        ),
                    )
                }),
        );
        put(
            f,
            "a_h",
            self.a_h.as_ref().map_err(|e| e.to_string()).map(|a| {
                interval(
                    &a.slope,
                    a.residual_rms,
                    format!(
                        "slope of the climb rate over {:.0}-{:.0} % of the way to the climb held \
                         in {} climb step(s)",
                        100.0 * crate::identify::rise::RISE_WINDOW.0,
                        100.0 * crate::identify::rise::RISE_WINDOW.1,
                        a.rises.len()
                    ),
                )
            }),
        );
    }

    fn yaw_rms(&self) -> f64 {
        self.yaw.as_ref().map_or(0.0, |y| y.one_step_rms)
    }
}

/// `i` if a vehicle file can hold it: a finite interval, and a value of the key's sign
/// (a vehicle asked to turn left that turned right holds no left rate).
fn usable(key: &str, i: Interval) -> Result<Interval, String> {
    if !(i.value.is_finite() && i.lo.is_finite() && i.hi.is_finite()) {
        return Err(format!(
            "{key}: the fit gave {} with a 95 % interval {} .. {}, not a number to plan with",
            i.value, i.lo, i.hi
        ));
    }
    if key == "sway_per_yaw_rate" {
        // Either sign: a hull may slide out of a turn or into it.
        let most = crate::mission::MAX_SWAY_PER_YAW_RATE;
        if i.value.abs() > most {
            return Err(format!(
                "{key}: the fit gave {:.4} ({}), more than the {most} m/s per deg/s a vehicle \
                 file may hold",
                i.value, i.from
            ));
        }
        return Ok(i);
    }
    let negative = key == "rate_min_deg_s";
    if (negative && i.value >= 0.0) || (!negative && i.value <= 0.0) {
        return Err(format!(
            "{key}: the fit gave {:.4} ({}), of the wrong sign for the key",
            i.value, i.from
        ));
    }
    Ok(i)
}

/// The widest interval, relative to the level, of a held rate that may stand for the command.
const MAX_HELD_RELATIVE_HALF_WIDTH: f64 = 0.02;

/// A held yaw rate as the vehicle file gives it: where the rate settled, or the command
/// itself when a narrow interval (within ±2 %) of where it settled covers it (the vehicle
/// holds what was asked; what more it could hold the log does not show).
fn held_rate(l: &HeldLevel, residual_rms: f64) -> Interval {
    let mut i = interval(
        &l.held,
        residual_rms,
        format!(
            "yaw rate held at {:.3} deg/s asked for {:.0} s",
            l.command, l.duration_s
        ),
    );
    if l.held.covers(l.command) && l.held.relative_half_width() <= MAX_HELD_RELATIVE_HALF_WIDTH {
        i.value = l.command;
        i.from.push_str(" (holds what was asked: the command)");
    }
    i
}

/// Writes `file` to `path` atomically, with a header naming the logs.
pub fn write(path: &Path, file: &VehicleFile, logs: &[PathBuf]) -> Result<(), IdentifyError> {
    let names: Vec<String> = logs.iter().map(|p| p.display().to_string()).collect();
    let header = format!(
        "A vehicle file written by `leeway identify` from {}.\nUse it with `leeway plan \
         --vehicle FILE` or a mission's `[vehicle] include = \"FILE\"`; see \
         docs/identification.md.",
        names.join(", ")
    );
    crate::atomic_file::write(path, file.to_toml(&header).as_bytes()).map_err(|source| {
        IdentifyError::Write {
            path: path.to_path_buf(),
            source,
        }
    })
}

impl fmt::Display for Identified {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "logs            {} ({} yaw-rate, {} surge, {} climb samples)",
            self.logs, self.samples, self.surge_samples, self.climb_samples
        )?;
        match &self.yaw {
            Ok(y) => {
                writeln!(f, "yaw-rate loop   first order, {} equations", y.equations)?;
                writeln!(f, "  time constant {} s", y.tau_s)?;
                writeln!(f, "  gain          {}", y.gain)?;
                writeln!(f, "  offset        {} deg/s", y.offset)?;
                writeln!(
                    f,
                    "  residuals     {:.4} deg/s one step, {:.4} deg/s free run",
                    y.one_step_rms, y.free_run_rms
                )?;
            }
            Err(e) => writeln!(f, "yaw-rate loop   not identified: {e}")?,
        }
        let held = self.held.as_ref().ok();
        for (name, level) in [
            ("held, +", held.and_then(|h| h.positive)),
            ("held, -", held.and_then(|h| h.negative)),
        ] {
            match level {
                Some(l) => writeln!(
                    f,
                    "{name}       {} deg/s (asked {:.3}, for {:.0} s)",
                    l.held, l.command, l.duration_s
                )?,
                None => writeln!(f, "{name}       not identified: {HOLD_MANOEUVRE}")?,
            }
        }
        let file = self.vehicle_file();
        writeln!(f, "vehicle keys")?;
        for (key, unit) in crate::mission::vehicle_file::KEYS {
            match file.identified.get(key) {
                Some(i) => writeln!(
                    f,
                    "  {key:<15} {:.4} {unit} (95 % {:.4} .. {:.4}, residual rms {:.4}): {}",
                    i.value, i.lo, i.hi, i.residual_rms, i.from
                )?,
                None => writeln!(
                    f,
                    "  {key:<15} not identified: {}",
                    file.not_identified.get(key).map_or("", String::as_str)
                )?,
            }
        }
        let missing: Vec<&str> = file.not_identified.keys().map(String::as_str).collect();
        if missing.is_empty() {
            write!(f, "not identified  (none)")
        } else {
            write!(f, "not identified  {}", missing.join(", "))
        }
    }
}
