//! The simulation side of a vehicle's run, which the pacers (`realtime`, `lockstep`) drive
//! and [`run`](super::run) sets up and takes apart: the [`Vehicle`] (the autopilot with its
//! plant and the channels to the I/O tasks), the receive task feeding it, and why a run
//! fails. Its own file so that the pacers and the run loop both stand on it, not on each other.

use super::autopilot::{Autopilot, Outgoing};
use super::plant::Plant;
use crate::log::CsvLog;
use leeway::link::{Datagram, LinkError, UdpLink};
use std::future::Future;
use std::ops::ControlFlow;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::mpsc;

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
/// The simulation flushes what it has produced once this much is waiting within one advance.
const FLUSH_AT: usize = 256;

/// The receive task: it forwards the link's datagrams into the inbound channel until the
/// link fails or the simulation stops listening.
pub(super) struct Receiver {
    task: tokio::task::JoinHandle<Result<(), LinkError>>,
}

impl Receiver {
    /// Start receiving on `link`; returns the task and the channel it fills.
    pub(super) fn spawn(link: Arc<UdpLink>) -> (Receiver, mpsc::Receiver<Datagram>) {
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

    pub(super) fn stop(&self) {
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
    pub(super) autopilot: Autopilot<P>,
    /// The plant's fixed step, s.
    pub(super) dt: f64,
    /// Messages produced since the last [`Vehicle::flush`].
    pub(super) out: Vec<Outgoing>,
    /// To the send task; bounded, and never waited on.
    pub(super) out_tx: mpsc::Sender<Outgoing>,
    /// Outgoing messages dropped because the send queue was full.
    pub(super) dropped: u64,
    /// The link, for its error counts (the autopilot reports them).
    pub(super) link: Arc<UdpLink>,
    /// The state log, written at its own rate as the plant steps.
    pub(super) csv: Option<CsvLog>,
    /// The run ends once simulation time reaches this, s.
    pub(super) max_sim_s: Option<f64>,
    /// From the receive task.
    pub(super) inbound: mpsc::Receiver<Datagram>,
    pub(super) receiver: Receiver,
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
