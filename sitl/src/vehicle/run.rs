//! The vehicle's run loop: three tasks joined by channels, so simulation never waits on I/O.
//! - receive ([`Receiver`]): `UdpLink::recv` → inbound channel;
//! - simulate ([`run`]'s own task): a pacer ([`Realtime`] or [`Lockstep`]) drives the
//!   [`Vehicle`]: it drains inbound frames into the [`Autopilot`], steps the plant, and pushes
//!   [`Outgoing`] into a bounded channel with `try_send` (a full channel drops the message and
//!   counts it, it never blocks the simulation);
//! - send ([`send_loop`]): outbound channel → `UdpLink`, what is queued at once (a period's
//!   telemetry burst) packed into one datagram per peer ([`UdpLink::send_burst`]), so the
//!   companion wakes once for it, not once per message.
//!
//! # Pacing
//! - [`Pacing::Realtime`]: simulation time runs `speedup` times faster than the wall clock,
//!   catching up at most [`RunConfig::max_lag_s`] after a stall ([`super::realtime`]).
//! - [`Pacing::Lockstep`]: for deterministic tests: one period per answer from the companion,
//!   and while it streams setpoints, per setpoint ([`super::lockstep`]).

use super::autopilot::{Autopilot, AutopilotStats, Outgoing, Payload};
use super::lockstep::Lockstep;
use super::plant::Plant;
use super::realtime::Realtime;
use super::simulation::{Receiver, RunError, Vehicle};
use crate::log::CsvLog;
use leeway::link::{LinkStats, UdpLink};
use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// How simulation time relates to wall time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    Realtime { speedup: f64 },
    Lockstep { period_s: f64, timeout: Duration },
}

/// Settings of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    pub pacing: Pacing,
    /// Stop once simulation time reaches this (None: run until shutdown).
    pub max_sim_s: Option<f64>,
    /// Write the vehicle's state at the telemetry rate to this CSV file.
    pub csv_log: Option<PathBuf>,
    /// Rows per second of simulation time in the CSV log.
    pub csv_hz: f64,
    /// Real-time pacing catches up at most this much simulation time after a stall, s.
    pub max_lag_s: f64,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            pacing: Pacing::Realtime { speedup: 1.0 },
            max_sim_s: None,
            csv_log: None,
            csv_hz: 10.0,
            max_lag_s: DEFAULT_MAX_LAG_S,
        }
    }
}

/// Default [`RunConfig::max_lag_s`]: one telemetry period at the default 10 Hz.
pub const DEFAULT_MAX_LAG_S: f64 = 0.1;

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    pub sim_time_s: f64,
    /// Wall time the run took, s.
    pub wall_s: f64,
    /// Times real-time pacing dropped a lag beyond `max_lag_s`, and the simulation time
    /// dropped in all and at most at once, s (0 in lockstep).
    pub slips: u64,
    pub slipped_s: f64,
    pub max_slip_s: f64,
    pub autopilot: AutopilotStats,
    pub link: LinkStats,
    /// Outgoing messages dropped because the send queue was full.
    pub tx_dropped: u64,
}

const OUTBOUND_QUEUE: usize = 8192;
/// Most queued messages the send task packs into one burst.
const SEND_BURST: usize = 64;
/// How long a finished run lets the send task flush its queue, wall time.
const SEND_DRAIN: Duration = Duration::from_secs(2);

impl Pacing {
    /// Refuses a speed-up or period that is not a positive number.
    fn check(&self) -> Result<(), RunError> {
        match *self {
            Pacing::Realtime { speedup } if !(speedup > 0.0 && speedup.is_finite()) => Err(
                RunError::Pacing(format!("speed-up must be a positive number, got {speedup}")),
            ),
            Pacing::Lockstep { period_s, .. } if !(period_s > 0.0 && period_s.is_finite()) => {
                Err(RunError::Pacing(format!(
                    "lockstep period must be a positive number of seconds, got {period_s}"
                )))
            }
            _ => Ok(()),
        }
    }
}

/// Run `autopilot` on `link` until `shutdown` completes (or `max_sim_s`). Returns the summary
/// and the autopilot (with its plant) for inspection.
pub async fn run<P: Plant + 'static>(
    config: RunConfig,
    autopilot: Autopilot<P>,
    link: Arc<UdpLink>,
    shutdown: impl Future<Output = ()>,
) -> Result<(RunSummary, Autopilot<P>), RunError> {
    config.pacing.check()?;
    let csv = match &config.csv_log {
        Some(p) => Some(CsvLog::create_every(p, config.csv_hz)?),
        None => None,
    };
    let (receiver, inbound) = Receiver::spawn(link.clone());
    let (out_tx, out_rx) = mpsc::channel::<Outgoing>(OUTBOUND_QUEUE);
    let sender = tokio::spawn(send_loop(link.clone(), out_rx));
    let mut vehicle = Vehicle {
        dt: autopilot.plant().dt(),
        autopilot,
        out: Vec::new(),
        out_tx,
        dropped: 0,
        link: link.clone(),
        csv,
        max_sim_s: config.max_sim_s,
        inbound,
        receiver,
    };
    let shutdown = std::pin::pin!(shutdown);
    let wall0 = Instant::now();
    let mut realtime = None;
    let ran = match config.pacing {
        Pacing::Realtime { speedup } => {
            let sim0 = vehicle.time_s();
            let pacer = realtime.insert(Realtime::new(speedup, config.max_lag_s, sim0, wall0));
            pacer.run(&mut vehicle, shutdown).await
        }
        Pacing::Lockstep { period_s, timeout } => {
            let taken = vehicle.commands_taken();
            Lockstep::new(period_s, timeout, Instant::now(), taken)
                .run(&mut vehicle, shutdown)
                .await
        }
    };
    vehicle.receiver.stop();
    ran?;

    let Vehicle {
        autopilot,
        dropped: tx_dropped,
        csv,
        out_tx,
        ..
    } = vehicle;
    drop(out_tx);
    // Let the sender flush what is queued (bounded), then stop receiving.
    let _ = tokio::time::timeout(SEND_DRAIN, sender).await;
    if let Some(c) = csv {
        c.finish()?;
    }
    let clock = realtime.map(|r| r.clock);
    let summary = RunSummary {
        sim_time_s: autopilot.plant().time_s(),
        wall_s: wall0.elapsed().as_secs_f64(),
        slips: clock.map_or(0, |c| c.slips),
        slipped_s: clock.map_or(0.0, |c| c.slipped_s),
        max_slip_s: clock.map_or(0.0, |c| c.max_slip_s),
        autopilot: autopilot.stats(),
        link: link.stats(),
        tx_dropped,
    };
    Ok((summary, autopilot))
}

async fn send_loop(link: Arc<UdpLink>, mut rx: mpsc::Receiver<Outgoing>) {
    let mut queued = Vec::with_capacity(SEND_BURST);
    let mut burst = Vec::with_capacity(SEND_BURST);
    while rx.recv_many(&mut queued, SEND_BURST).await > 0 {
        burst.extend(queued.drain(..).map(|o| {
            let (to, payload): (Option<SocketAddr>, Payload) = match o {
                Outgoing::To(a, p) => (Some(a), p),
                Outgoing::All(p) => (None, p),
            };
            let bytes = match &payload {
                Payload::Msg(m) => link.encode(m),
                Payload::RawAck(a) => link.encode_raw_ack(a),
            };
            (to, bytes)
        }));
        // A failed send is counted in the link's stats; the loop goes on.
        link.send_burst(&burst).await;
        burst.clear();
    }
}
