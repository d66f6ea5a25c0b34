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
use crate::log::CsvLog;
use leeway::link::{Datagram, LinkError, LinkStats, UdpLink};
use std::future::Future;
use std::net::SocketAddr;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::pin::Pin;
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

/// Why a run stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("link failed: {0}")]
    Link(#[from] LinkError),
    #[error("csv log: {0}")]
    Csv(#[from] crate::log::LogError),
    #[error("invalid pacing: {0}")]
    Pacing(String),
}

const INBOUND_QUEUE: usize = 1024;
const OUTBOUND_QUEUE: usize = 8192;
/// The simulation flushes what it has produced once this much is waiting within one advance.
const FLUSH_AT: usize = 256;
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

/// The receive task: it forwards the link's datagrams into the inbound channel until the
/// link fails or the simulation stops listening.
struct Receiver {
    task: tokio::task::JoinHandle<Result<(), LinkError>>,
}

impl Receiver {
    /// Start receiving on `link`; returns the task and the channel it fills.
    fn spawn(link: Arc<UdpLink>) -> (Receiver, mpsc::Receiver<Datagram>) {
        let (tx, rx) = mpsc::channel::<Datagram>(INBOUND_QUEUE);
        let task = tokio::spawn(async move {
            loop {
                let d = link.recv().await?;
                if tx.send(d).await.is_err() {
                    return Ok(());
                }
            }
        });
        (Receiver { task }, rx)
    }

    /// Why the task ended (it closed the channel), once it has.
    async fn failure(&mut self) -> Option<RunError> {
        match (&mut self.task).await {
            Ok(Err(e)) => Some(RunError::Link(e)),
            _ => None,
        }
    }

    fn stop(&self) {
        self.task.abort();
    }
}

/// How [`Vehicle::step_until`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Stepped {
    /// The simulation reached the time asked for.
    Reached,
    /// It took the most steps allowed first (it is behind).
    Batch,
    /// The plant's clock stopped (a crashed simulator does not step on).
    Stopped,
    /// The run's `max_sim_s` was reached: the run is over (what is unsent stays so).
    Done,
}

/// The simulation side of a run, which the pacers drive: the autopilot with its plant, the
/// messages it produces and the channels to the I/O tasks.
pub(super) struct Vehicle<P: Plant> {
    autopilot: Autopilot<P>,
    /// The plant's fixed step, s.
    dt: f64,
    /// Messages produced since the last [`Vehicle::flush`].
    out: Vec<Outgoing>,
    /// To the send task; bounded, and never waited on.
    out_tx: mpsc::Sender<Outgoing>,
    /// Outgoing messages dropped because the send queue was full.
    dropped: u64,
    /// The link, for its error counts (the autopilot reports them).
    link: Arc<UdpLink>,
    /// The state log, written at its own rate as the plant steps.
    csv: Option<CsvLog>,
    /// The run ends once simulation time reaches this, s.
    max_sim_s: Option<f64>,
    /// From the receive task.
    inbound: mpsc::Receiver<Datagram>,
    receiver: Receiver,
}

impl<P: Plant> Vehicle<P> {
    pub(super) fn time_s(&self) -> f64 {
        self.autopilot.plant().time_s()
    }

    pub(super) fn dt(&self) -> f64 {
        self.dt
    }

    /// Setpoints and RC overrides the autopilot has taken.
    pub(super) fn commands_taken(&self) -> u64 {
        let s = self.autopilot.stats();
        s.setpoints + s.overrides
    }

    /// Messages waiting for the send task.
    pub(super) fn unsent(&self) -> usize {
        self.out_tx.max_capacity() - self.out_tx.capacity()
    }

    /// Hand the frames of `d` to the autopilot.
    pub(super) fn handle(&mut self, d: Datagram) {
        for f in &d.frames {
            self.autopilot.handle(d.from, f, &mut self.out);
        }
    }

    /// Handle every datagram already waiting, without waiting for more.
    pub(super) fn drain(&mut self) {
        while let Ok(d) = self.inbound.try_recv() {
            self.handle(d);
        }
    }

    /// Step the plant while a whole step fits before `until_s` (simulation time), at most
    /// `max_steps` times.
    pub(super) fn step_until(
        &mut self,
        until_s: f64,
        max_steps: usize,
    ) -> Result<Stepped, RunError> {
        let mut n = 0;
        while self.time_s() + self.dt <= until_s + 1e-9 && n < max_steps {
            let before = self.time_s();
            self.step()?;
            n += 1;
            if self.max_sim_s.is_some_and(|m| self.time_s() >= m) {
                return Ok(Stepped::Done);
            }
            if self.time_s() <= before {
                return Ok(Stepped::Stopped);
            }
        }
        Ok(if n == max_steps {
            Stepped::Batch
        } else {
            Stepped::Reached
        })
    }

    fn step(&mut self) -> Result<(), RunError> {
        let s = self.link.stats();
        // A frame of an unknown message id is a frame (kept, and ignored), not an error.
        self.autopilot
            .set_comm_errors(s.rx_bad + s.rx_unsigned + s.rx_bad_signature);
        self.autopilot.step(&mut self.out);
        if let Some(c) = self.csv.as_mut() {
            c.maybe_write(&self.autopilot.plant().observe())?;
        }
        if self.out.len() > FLUSH_AT {
            self.flush();
        }
        Ok(())
    }

    /// Queue what was produced for the send task; what does not fit is dropped and counted.
    pub(super) fn flush(&mut self) {
        for o in self.out.drain(..) {
            if self.out_tx.try_send(o).is_err() {
                self.dropped += 1;
            }
        }
    }

    /// Wait for `shutdown`, a datagram, or the wall time `until` (none: no timer). `Break`
    /// ends the run: on shutdown, or once the receive task has ended (with the link's error,
    /// if it failed); `Continue` carries the datagram, if one came before the time.
    pub(super) async fn wait<S: Future<Output = ()>>(
        &mut self,
        shutdown: &mut Pin<&mut S>,
        until: Option<Instant>,
    ) -> ControlFlow<Result<(), RunError>, Option<Datagram>> {
        let timer = async {
            match until {
                Some(t) => tokio::time::sleep_until(t.into()).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            _ = shutdown => ControlFlow::Break(Ok(())),
            d = self.inbound.recv() => match d {
                Some(d) => ControlFlow::Continue(Some(d)),
                None => ControlFlow::Break(self.link_down().await),
            },
            _ = timer => ControlFlow::Continue(None),
        }
    }

    /// The receive task has ended: the run ends, with its link error if it had one.
    async fn link_down(&mut self) -> Result<(), RunError> {
        match self.receiver.failure().await {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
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
