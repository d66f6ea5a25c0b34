//! `leeway identify LOG...`: the vehicle's yaw-rate loop identified from its own flights.
//!
//! Reads each tlog ([`crate::identify::from_tlog`]), fits the first-order response of the
//! yaw rate to the companion's yaw-rate setpoints ([`crate::identify::fit_first_order`]) and
//! the rates it settles at while one is held, each sign ([`crate::identify::held_levels`]),
//! and prints them with their 95 % intervals and residuals. Logs are pooled: each is a run of
//! its own (no equation spans two logs).
//!
//! What this version does not identify yet, and says so: the surge response, the climb it
//! sustains and the heave acceleration (their series are not read), and α itself (the ramp the
//! planner commands is the mission's; what the log shows is how the vehicle follows it).

use crate::identify::{
    fit_first_order, from_tlog::yaw_rate_samples, held_levels, HeldLimits, LagFit, Sample,
};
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

const YAW_MANOEUVRE: &str = "fly yaw-rate steps or doublets (a mission's turns, or `leeway fly` \
                             with decisions that change the yaw rate)";
const HOLD_MANOEUVRE: &str = "hold a yaw rate of each sign for 10 s or more";

/// Why nothing was identified.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    #[error("{path}: {why}")]
    Log { path: PathBuf, why: String },
    #[error("yaw-rate loop: {0}")]
    Fit(#[from] crate::identify::FitError),
}

/// What the logs identify.
#[derive(Debug, Clone)]
pub struct Identified {
    pub logs: usize,
    pub samples: usize,
    /// The yaw-rate loop's lag, or why the logs do not show it (the held rates may still be
    /// read: a lag hidden by slow commands does not hide where the rate settles).
    pub yaw: Result<LagFit, crate::identify::FitError>,
    pub held: HeldLimits,
}

/// Reads `logs` and fits the yaw-rate loop.
pub fn identify(logs: &[PathBuf]) -> Result<Identified, IdentifyError> {
    let mut samples: Vec<Sample> = Vec::new();
    for path in logs {
        let mut more = read_log(path)?;
        // Each log is a run of its own: shift it past the previous one by more than a gap.
        if let (Some(last), Some(first)) = (samples.last(), more.first()) {
            let shift = last.t + 10.0 * MAX_GAP_S - first.t;
            more.iter_mut().for_each(|s| s.t += shift);
        }
        samples.extend(more);
    }
    let yaw = fit_first_order("yaw rate", YAW_MANOEUVRE, &samples, DT_S, MAX_GAP_S);
    let levels = held_levels(
        "yaw rate",
        HOLD_MANOEUVRE,
        &samples,
        DT_S,
        MAX_GAP_S,
        SETTLE_S,
        HELD_TOLERANCE_DEG_S,
    )?;
    Ok(Identified {
        logs: logs.len(),
        samples: samples.len(),
        yaw,
        held: HeldLimits::of(&levels),
    })
}

fn read_log(path: &Path) -> Result<Vec<Sample>, IdentifyError> {
    let err = |why: String| IdentifyError::Log {
        path: path.to_path_buf(),
        why,
    };
    let bytes = crate::bounded_file::read(path, MAX_TLOG_BYTES).map_err(|e| err(e.to_string()))?;
    yaw_rate_samples(&bytes).map_err(err)
}

impl fmt::Display for Identified {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "logs            {} ({} yaw-rate samples)",
            self.logs, self.samples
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
        for (name, level) in [
            ("held, +", self.held.positive),
            ("held, -", self.held.negative),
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
        write!(
            f,
            "not identified  surge response, climb_mps, a_h, alpha_deg_s2 (this version reads \
             the yaw-rate loop only)"
        )
    }
}
