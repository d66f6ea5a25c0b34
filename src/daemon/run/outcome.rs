//! What a run of the daemon ends with: the [`Summary`] of a finished flight or the
//! [`DaemonError`] that stopped it. Its own file so that the control loop, which fills the
//! summary and raises the errors, need not reach up into the module that spawns it.

use super::queues::Dropped;
use crate::daemon::fc_params::ProfileError;
use crate::link::LinkStats;
use crate::pilot::guidance::DecisionRecord;
use crate::pilot::phase::Phase;
use crate::policy::FitError;

/// Why the daemon stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    #[error("the policy does not fit the mission: {0}")]
    Problem(#[from] FitError),
    #[error("flight-controller link: {0}")]
    FcLink(crate::link::LinkError),
    #[error("ground-station link: {0}")]
    GcsLink(crate::link::LinkError),
    #[error(transparent)]
    Profile(#[from] ProfileError),
    #[error("cannot start the replan worker: {0}")]
    Worker(std::io::Error),
    #[error("set_origin: {0}")]
    Origin(String),
    #[error("terrain guard: {0}")]
    Guard(String),
    #[error("identification: {0}")]
    Identify(String),
    #[error("calibration manoeuvre: {0}")]
    Calibrate(String),
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct Summary {
    pub phase: Phase,
    /// The decisions, in order; the first 2¹⁷.
    pub decisions: Vec<DecisionRecord>,
    pub setpoints_sent: u64,
    /// Messages dropped because a queue was full, by kind.
    pub dropped: Dropped,
    pub fc_stats: LinkStats,
    pub gcs_stats: LinkStats,
    /// Wall time from the telemetry message that triggered each setpoint to its hand-off to
    /// the send queue, µs (telemetry in → setpoint out); the first 2¹⁷ setpoints.
    pub setpoint_latency_us: Vec<f64>,
    /// Vehicle-time stamps (`time_boot_ms`) of the setpoints sent, in order; the first 2¹⁷.
    pub setpoint_stamps_ms: Vec<u32>,
    /// `LOCAL_POSITION_NED`s superseded by the next one before the control loop took them
    /// up: it answers the newest state only, so each is a telemetry period without a fresh
    /// setpoint (the daemon's thread was not scheduled in time, see `examples/fly_measure.rs`).
    pub telemetry_superseded: u64,
}

impl Default for Summary {
    fn default() -> Self {
        Summary {
            phase: Phase::Idle,
            decisions: Vec::new(),
            setpoints_sent: 0,
            dropped: Dropped::default(),
            fc_stats: LinkStats::default(),
            gcs_stats: LinkStats::default(),
            setpoint_latency_us: Vec::new(),
            setpoint_stamps_ms: Vec::new(),
            telemetry_superseded: 0,
        }
    }
}
