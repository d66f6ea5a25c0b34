//! Real-time pacing: simulation time runs `speedup` times faster than the wall clock.
//!
//! It never skips steps. If the machine cannot keep up (or did not run the simulation for a
//! while), it catches up at most [`super::RunConfig::max_lag_s`] of simulation time and drops
//! the rest of the lag, counted in [`super::RunSummary`] ([`super::clock`] says why: catching
//! up in full made the vehicle clock jump faster than any companion can answer).

use super::clock::RealtimeClock;
use super::plant::Plant;
use super::simulation::{RunError, Stepped, Vehicle};
use std::future::Future;
use std::ops::ControlFlow;
use std::pin::Pin;
use std::time::{Duration, Instant};

/// Steps simulated before yielding to other tasks when running behind.
const MAX_BATCH: usize = 500;
/// Real-time pacing does not step while more messages than this (about three telemetry
/// instants) wait for the send task.
const MAX_UNSENT: usize = 24;
/// How often a run whose plant has stopped (crashed) looks at its link and shutdown, wall time.
const STOPPED_POLL: Duration = Duration::from_millis(100);
/// How long a run whose send task is behind waits before looking again, wall time.
const UNSENT_POLL: Duration = Duration::from_millis(1);

/// The real-time pacer.
pub(super) struct Realtime {
    /// Wall time ↔ simulation time, with its record of slips.
    pub(super) clock: RealtimeClock,
    /// The wall time the run started, the clock's zero.
    wall0: Instant,
}

impl Realtime {
    /// A pacer whose clock stands at `sim0_s` at wall time `wall0`.
    pub(super) fn new(speedup: f64, max_lag_s: f64, sim0_s: f64, wall0: Instant) -> Self {
        Realtime {
            clock: RealtimeClock::new(speedup, max_lag_s, sim0_s),
            wall0,
        }
    }

    /// Run `vehicle` in real time until `shutdown` completes, the run is done, or the link
    /// fails.
    pub(super) async fn run<P: Plant, S: Future<Output = ()>>(
        &mut self,
        vehicle: &mut Vehicle<P>,
        mut shutdown: Pin<&mut S>,
    ) -> Result<(), RunError> {
        loop {
            // The send task is behind (its thread not scheduled): simulating on would run the
            // vehicle ahead of what it has told anyone, and its telemetry would go out later
            // in a burst (a clock jump as the companion sees it). Wait for it; the clock slips
            // meanwhile.
            if vehicle.unsent() > MAX_UNSENT {
                tokio::select! {
                    _ = &mut shutdown => return Ok(()),
                    _ = tokio::time::sleep(UNSENT_POLL) => continue,
                }
            }
            let target = self
                .clock
                .target(self.wall0.elapsed().as_secs_f64(), vehicle.time_s());
            let wake = match vehicle.step_until(target, MAX_BATCH)? {
                Stepped::Done => return Ok(()),
                Stepped::Stopped => {
                    // The plant's clock has stopped (a crashed simulator does not step on):
                    // nothing left to simulate, but keep serving the link, without spinning.
                    vehicle.flush();
                    Instant::now() + STOPPED_POLL
                }
                Stepped::Batch => {
                    // Behind: let the I/O tasks run, then keep simulating.
                    vehicle.flush();
                    vehicle.drain();
                    tokio::task::yield_now().await;
                    continue;
                }
                Stepped::Reached => {
                    vehicle.flush();
                    let next_sim = vehicle.time_s() + vehicle.dt();
                    self.wall0 + Duration::from_secs_f64(self.clock.wall_at(next_sim))
                }
            };
            match vehicle.wait(&mut shutdown, Some(wake)).await {
                ControlFlow::Break(end) => return end,
                ControlFlow::Continue(Some(d)) => {
                    vehicle.handle(d);
                    vehicle.flush();
                }
                ControlFlow::Continue(None) => {}
            }
        }
    }
}
