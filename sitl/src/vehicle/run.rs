//! The vehicle's run loop: three tasks joined by channels, so simulation never waits on I/O.
//! - receive: `UdpLink::recv` → inbound channel;
//! - simulate (this function's own loop): drain inbound frames into the [`Autopilot`], step
//!   the plant paced by [`Pacing`], push [`Outgoing`] into a bounded channel with `try_send`
//!   (a full channel drops the message and counts it, it never blocks the simulation);
//! - send: outbound channel → `UdpLink`.
//!
//! # Pacing
//! - [`Pacing::Realtime`]: simulation time runs `speedup` times faster than the wall clock.
//!   It never skips steps. If the machine cannot keep up (or did not run the simulation for
//!   a while), it catches up at most [`RunConfig::max_lag_s`] of simulation time and drops
//!   the rest of the lag, counted in [`RunSummary`] ([`super::clock`] says why: catching up
//!   in full made the vehicle clock jump faster than any companion can answer).
//! - [`Pacing::Lockstep`]: for deterministic tests. The simulation does not start until the
//!   first frame arrives from any peer. Then it advances one `period_s` of simulation time
//!   (to the next multiple of `period_s`), and advances again only once at least one frame
//!   from any peer has arrived since the last advance, or after `timeout` of wall time without
//!   one. A companion that answers each telemetry burst therefore sees every period, however
//!   slowly it runs; with the default period equal to the telemetry interval, every advance
//!   produces one set of telemetry. While a companion streams setpoints (or RC overrides),
//!   the frame that advances is its next setpoint ([`lockstep_due`]): its heartbeats and
//!   requests come on its wall clock, and advancing on one of them flew a period on the old
//!   setpoint, so a loaded machine flew another track (`sitl/tests/eval.rs`).

use super::autopilot::{Autopilot, AutopilotStats, Outgoing, Payload};
use super::clock::RealtimeClock;
use super::plant::Plant;
use crate::log::CsvLog;
use leeway::link::{Datagram, LinkError, LinkStats, UdpLink};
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
/// Steps simulated before yielding to other tasks when running behind.
const MAX_BATCH: usize = 500;
/// Real-time pacing does not step while more messages than this (about three telemetry
/// instants) wait for the send task.
const MAX_UNSENT: usize = 24;

/// How often a run whose plant has stopped (crashed) looks at its link and shutdown, wall time.
const STOPPED_POLL: Duration = Duration::from_millis(100);

/// A companion that had a setpoint taken within this many lockstep periods is streaming.
const STREAMING_PERIODS: f64 = 1.5;
/// How long (wall) lockstep waits for a streaming companion's setpoint once another frame
/// of its has arrived: a companion that stopped streaming (a hold, the goal) costs this once.
const STREAM_GRACE: Duration = Duration::from_millis(250);

/// What a lockstep advance waits on.
#[derive(Debug, Clone, Copy)]
struct Lockstep {
    /// Wall time since the first frame after the last advance, if one has arrived.
    heard_since: Option<Duration>,
    /// A setpoint or RC override was taken since the last advance.
    new_command: bool,
    /// The companion is streaming them (one taken in the last [`STREAMING_PERIODS`]).
    streaming: bool,
    /// The wall timeout since the last advance has passed.
    timed_out: bool,
}

/// PURE: whether the lockstep simulation advances now: on the wall timeout; while the
/// companion streams, on its next setpoint (or once [`STREAM_GRACE`] has passed since another
/// frame, for a companion that just stopped); otherwise on any frame.
fn lockstep_due(l: Lockstep) -> bool {
    match l.heard_since {
        _ if l.timed_out || l.new_command => true,
        None => false,
        Some(_) if !l.streaming => true,
        Some(waited) => waited >= STREAM_GRACE,
    }
}

/// Setpoints and RC overrides the autopilot has taken.
fn commands_taken<P: Plant>(a: &Autopilot<P>) -> u64 {
    let s = a.stats();
    s.setpoints + s.overrides
}

/// Run `autopilot` on `link` until `shutdown` completes (or `max_sim_s`). Returns the summary
/// and the autopilot (with its plant) for inspection.
pub async fn run<P: Plant + 'static>(
    config: RunConfig,
    mut autopilot: Autopilot<P>,
    link: Arc<UdpLink>,
    shutdown: impl Future<Output = ()>,
) -> Result<(RunSummary, Autopilot<P>), RunError> {
    match config.pacing {
        Pacing::Realtime { speedup } if !(speedup > 0.0 && speedup.is_finite()) => {
            return Err(RunError::Pacing(format!(
                "speed-up must be a positive number, got {speedup}"
            )))
        }
        Pacing::Lockstep { period_s, .. } if !(period_s > 0.0 && period_s.is_finite()) => {
            return Err(RunError::Pacing(format!(
                "lockstep period must be a positive number of seconds, got {period_s}"
            )))
        }
        _ => {}
    }
    let mut csv = match &config.csv_log {
        Some(p) => Some(CsvLog::create_every(p, config.csv_hz)?),
        None => None,
    };

    let (in_tx, mut in_rx) = mpsc::channel::<Datagram>(INBOUND_QUEUE);
    let (out_tx, out_rx) = mpsc::channel::<Outgoing>(OUTBOUND_QUEUE);
    let rx_link = link.clone();
    let mut receiver = tokio::spawn(async move {
        loop {
            match rx_link.recv().await {
                Ok(d) => {
                    if in_tx.send(d).await.is_err() {
                        return Ok(());
                    }
                }
                Err(e) => return Err(e),
            }
        }
    });
    let sender = tokio::spawn(send_loop(link.clone(), out_rx));

    let mut sim = Sim {
        autopilot: &mut autopilot,
        out: Vec::new(),
        out_tx,
        dropped: 0,
        link: &link,
    };
    tokio::pin!(shutdown);
    let mut failure: Option<RunError> = None;
    let done = |a: &Autopilot<P>| config.max_sim_s.is_some_and(|m| a.plant().time_s() >= m);
    let wall0 = Instant::now();
    let mut clock: Option<RealtimeClock> = None;

    match config.pacing {
        Pacing::Realtime { speedup } => {
            let sim0 = sim.autopilot.plant().time_s();
            let dt = sim.autopilot.plant().dt();
            let clock = clock.insert(RealtimeClock::new(speedup, config.max_lag_s, sim0));
            'outer: loop {
                // The send task is behind (its thread not scheduled): simulating on would
                // run the vehicle ahead of what it has told anyone, and its telemetry would
                // go out later in a burst (a clock jump as the companion sees it). Wait for
                // it; the clock slips meanwhile.
                let unsent = sim.out_tx.max_capacity() - sim.out_tx.capacity();
                if unsent > MAX_UNSENT {
                    tokio::select! {
                        _ = &mut shutdown => break,
                        _ = tokio::time::sleep(Duration::from_millis(1)) => continue,
                    }
                }
                let target = clock.target(
                    wall0.elapsed().as_secs_f64(),
                    sim.autopilot.plant().time_s(),
                );
                let mut n = 0;
                let mut stopped = false;
                while sim.autopilot.plant().time_s() + dt <= target + 1e-9 && n < MAX_BATCH {
                    let before = sim.autopilot.plant().time_s();
                    sim.step(&mut csv)?;
                    n += 1;
                    if done(sim.autopilot) {
                        break 'outer;
                    }
                    if sim.autopilot.plant().time_s() <= before {
                        stopped = true;
                        break;
                    }
                }
                sim.flush();
                if stopped {
                    // The plant's clock has stopped (a crashed simulator does not step on):
                    // nothing left to simulate, but keep serving the link, without spinning.
                    tokio::select! {
                        _ = &mut shutdown => break,
                        d = in_rx.recv() => match d {
                            Some(d) => { sim.handle(d); sim.flush(); }
                            None => { failure = receiver_failure(&mut receiver).await; break; }
                        },
                        _ = tokio::time::sleep(STOPPED_POLL) => {}
                    }
                    continue;
                }
                if n == MAX_BATCH {
                    // Behind: let the I/O tasks run, then keep simulating.
                    while let Ok(d) = in_rx.try_recv() {
                        sim.handle(d);
                    }
                    tokio::task::yield_now().await;
                    continue;
                }
                let next_sim = sim.autopilot.plant().time_s() + dt;
                let wake = wall0 + Duration::from_secs_f64(clock.wall_at(next_sim));
                tokio::select! {
                    _ = &mut shutdown => break,
                    d = in_rx.recv() => match d {
                        Some(d) => { sim.handle(d); sim.flush(); }
                        None => { failure = receiver_failure(&mut receiver).await; break; }
                    },
                    _ = tokio::time::sleep_until(wake.into()) => {}
                }
            }
        }
        Pacing::Lockstep { period_s, timeout } => {
            let mut started = false;
            // The wall time of the first frame since the last advance.
            let mut heard: Option<Instant> = None;
            let mut deadline = Instant::now() + timeout;
            // Setpoints and overrides taken: at the last advance, and the sim time of the
            // newest (whether the companion is streaming them).
            let mut taken_at_advance = commands_taken(sim.autopilot);
            let mut last_command_s: Option<f64> = None;
            'outer: loop {
                let taken = commands_taken(sim.autopilot);
                let now_s = sim.autopilot.plant().time_s();
                let streaming =
                    last_command_s.is_some_and(|t| now_s - t <= STREAMING_PERIODS * period_s);
                let wall = Instant::now();
                let due = lockstep_due(Lockstep {
                    heard_since: heard.map(|h| wall.saturating_duration_since(h)),
                    new_command: taken > taken_at_advance,
                    streaming,
                    timed_out: wall >= deadline,
                });
                if started && due {
                    let t = sim.autopilot.plant().time_s();
                    let dt = sim.autopilot.plant().dt();
                    // The next multiple of the period strictly after t.
                    let boundary = ((t / period_s + 1e-9).floor() + 1.0) * period_s;
                    while sim.autopilot.plant().time_s() + dt <= boundary + 1e-9 {
                        let before = sim.autopilot.plant().time_s();
                        sim.step(&mut csv)?;
                        if done(sim.autopilot) {
                            break 'outer;
                        }
                        if sim.autopilot.plant().time_s() <= before {
                            // The plant's clock has stopped (a crashed simulator): this
                            // advance is over; the events it raised still go out below.
                            break;
                        }
                    }
                    sim.flush();
                    heard = None;
                    deadline = Instant::now() + timeout;
                    taken_at_advance = commands_taken(sim.autopilot);
                    continue;
                }
                // Wake for the wall timeout, or for the end of the grace a streaming
                // companion's setpoint has after another frame of its arrived.
                let wake = match (heard, streaming) {
                    (Some(h), true) => deadline.min(h + STREAM_GRACE),
                    _ => deadline,
                };
                tokio::select! {
                    _ = &mut shutdown => break,
                    d = in_rx.recv() => match d {
                        Some(d) => {
                            sim.handle(d);
                            while let Ok(d) = in_rx.try_recv() {
                                sim.handle(d);
                            }
                            sim.flush();
                            started = true;
                            heard.get_or_insert_with(Instant::now);
                            if commands_taken(sim.autopilot) > taken {
                                last_command_s = Some(sim.autopilot.plant().time_s());
                            }
                        }
                        None => { failure = receiver_failure(&mut receiver).await; break; }
                    },
                    _ = tokio::time::sleep_until(wake.into()), if started => {}
                }
            }
        }
    }
    receiver.abort();
    if let Some(f) = failure {
        return Err(f);
    }

    let tx_dropped = sim.dropped;
    drop(sim);
    // Let the sender flush what is queued (bounded), then stop receiving.
    let _ = tokio::time::timeout(Duration::from_secs(2), sender).await;
    if let Some(c) = csv {
        c.finish()?;
    }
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

async fn receiver_failure(
    receiver: &mut tokio::task::JoinHandle<Result<(), LinkError>>,
) -> Option<RunError> {
    match receiver.await {
        Ok(Err(e)) => Some(RunError::Link(e)),
        _ => None,
    }
}

struct Sim<'a, P: Plant> {
    autopilot: &'a mut Autopilot<P>,
    out: Vec<Outgoing>,
    out_tx: mpsc::Sender<Outgoing>,
    dropped: u64,
    link: &'a UdpLink,
}

impl<P: Plant> Sim<'_, P> {
    fn handle(&mut self, d: Datagram) {
        for f in &d.frames {
            self.autopilot.handle(d.from, f, &mut self.out);
        }
    }

    fn step(&mut self, csv: &mut Option<CsvLog>) -> Result<(), RunError> {
        let s = self.link.stats();
        self.autopilot
            .set_comm_errors(s.rx_bad + s.rx_unknown + s.rx_unsigned + s.rx_bad_signature);
        self.autopilot.step(&mut self.out);
        if let Some(c) = csv.as_mut() {
            c.maybe_write(&self.autopilot.plant().observe())?;
        }
        if self.out.len() > 256 {
            self.flush();
        }
        Ok(())
    }

    fn flush(&mut self) {
        for o in self.out.drain(..) {
            if self.out_tx.try_send(o).is_err() {
                self.dropped += 1;
            }
        }
    }
}

async fn send_loop(link: Arc<UdpLink>, mut rx: mpsc::Receiver<Outgoing>) {
    while let Some(o) = rx.recv().await {
        let (to, payload): (Option<SocketAddr>, Payload) = match o {
            Outgoing::To(a, p) => (Some(a), p),
            Outgoing::All(p) => (None, p),
        };
        let bytes = match &payload {
            Payload::Msg(m) => link.encode(m),
            Payload::RawAck(a) => link.encode_raw_ack(a),
        };
        match to {
            // A failed send is counted in the link's stats; the loop goes on.
            Some(a) => {
                let _ = link.send_frame_to(a, &bytes).await;
            }
            None => {
                link.broadcast_frame(&bytes).await;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn l(heard_ms: Option<u64>, new_command: bool, streaming: bool) -> Lockstep {
        Lockstep {
            heard_since: heard_ms.map(Duration::from_millis),
            new_command,
            streaming,
            timed_out: false,
        }
    }

    #[test]
    fn a_streaming_companion_advances_the_simulation_with_its_setpoints_only() {
        // Its heartbeat (or any other frame) does not advance: the setpoint is coming.
        assert!(!lockstep_due(l(Some(0), false, true)));
        assert!(!lockstep_due(l(Some(249), false, true)));
        // Its setpoint does, whatever else came with it.
        assert!(lockstep_due(l(Some(0), true, true)));
        assert!(lockstep_due(l(Some(100), true, true)));
        // A companion that stopped streaming costs one grace.
        assert!(lockstep_due(l(Some(250), false, true)));
    }

    #[test]
    fn otherwise_any_frame_or_the_timeout_advances_it() {
        assert!(lockstep_due(l(Some(0), false, false)));
        assert!(!lockstep_due(l(None, false, false)));
        assert!(!lockstep_due(l(None, false, true)));
        for streaming in [false, true] {
            let mut t = l(None, false, streaming);
            t.timed_out = true;
            assert!(lockstep_due(t));
        }
    }
}
