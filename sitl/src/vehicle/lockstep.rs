//! Lockstep pacing, for deterministic flights: the simulation advances one period at a time,
//! when a frame from a peer says the companion has answered the last one.
//!
//! The simulation does not start until the first frame arrives from any peer. Then it advances
//! one `period_s` of simulation time (to the next multiple of `period_s`), and advances again
//! only once at least one frame from any peer has arrived since the last advance, or after
//! `timeout` of wall time without one. A companion that answers each telemetry burst therefore
//! sees every period, however slowly it runs; with the default period equal to the telemetry
//! interval, every advance produces one set of telemetry.
//!
//! While a companion streams setpoints (or RC overrides), the frame that advances is its next
//! setpoint ([`Lockstep::due`]): its heartbeats and requests come on its wall clock, and
//! advancing on one of them flew a period on the old setpoint, so a loaded machine flew another
//! track (`sitl/tests/eval.rs`).

use super::plant::Plant;
use super::simulation::{RunError, Stepped, Vehicle};
use std::future::Future;
use std::ops::ControlFlow;
use std::pin::Pin;
use std::time::{Duration, Instant};

/// A companion that had a setpoint taken within this many lockstep periods is streaming.
const STREAMING_PERIODS: f64 = 1.5;
/// How long (wall) lockstep waits for a streaming companion's setpoint once another frame
/// of its has arrived: a companion that stopped streaming (a hold, the goal) costs this once.
const STREAM_GRACE: Duration = Duration::from_millis(250);

/// The lockstep pacer: what the next advance waits on.
#[derive(Debug, Clone, Copy)]
pub(super) struct Lockstep {
    /// Simulation time of one advance, s.
    period_s: f64,
    /// Wall time after the last advance at which it advances without a frame.
    timeout: Duration,
    /// A frame has arrived from some peer: the simulation runs.
    started: bool,
    /// The wall time of the first frame since the last advance, if one has arrived.
    heard: Option<Instant>,
    /// The wall time at which the next advance is due without a frame (the last advance's
    /// time plus `timeout`).
    deadline: Instant,
    /// Setpoints and RC overrides the autopilot had taken at the last advance.
    taken_at_advance: u64,
    /// The simulation time at which the newest of them was taken, s (whether the companion
    /// is streaming them).
    last_command_s: Option<f64>,
}

impl Lockstep {
    /// A pacer that has heard nothing yet, at wall time `now`, with `taken` commands taken.
    pub(super) fn new(period_s: f64, timeout: Duration, now: Instant, taken: u64) -> Self {
        Lockstep {
            period_s,
            timeout,
            started: false,
            heard: None,
            deadline: now + timeout,
            taken_at_advance: taken,
            last_command_s: None,
        }
    }

    /// PURE: whether the companion is streaming commands at simulation time `now_s` (one was
    /// taken within [`STREAMING_PERIODS`] periods).
    fn streaming(&self, now_s: f64) -> bool {
        self.last_command_s
            .is_some_and(|t| now_s - t <= STREAMING_PERIODS * self.period_s)
    }

    /// PURE: whether the simulation advances now (wall time `wall`, simulation time `now_s`,
    /// `taken` commands taken so far): never before the first frame; then on the wall
    /// timeout; while the companion streams, on its next setpoint (or once [`STREAM_GRACE`]
    /// has passed since another frame, for a companion that just stopped); otherwise on any
    /// frame.
    fn due(&self, wall: Instant, now_s: f64, taken: u64) -> bool {
        if !self.started {
            return false;
        }
        match self.heard.map(|h| wall.saturating_duration_since(h)) {
            _ if wall >= self.deadline || taken > self.taken_at_advance => true,
            None => false,
            Some(_) if !self.streaming(now_s) => true,
            Some(waited) => waited >= STREAM_GRACE,
        }
    }

    /// PURE: the wall time to wake at without a frame: the timeout, or the end of the grace a
    /// streaming companion's setpoint has after another frame of its arrived.
    fn wake(&self, now_s: f64) -> Instant {
        match self.heard {
            Some(h) if self.streaming(now_s) => self.deadline.min(h + STREAM_GRACE),
            _ => self.deadline,
        }
    }

    /// PURE: the next multiple of the period strictly after `t`, s.
    fn boundary(&self, t: f64) -> f64 {
        ((t / self.period_s + 1e-9).floor() + 1.0) * self.period_s
    }

    /// An advance ended at wall time `now` with `taken` commands taken: wait for a new frame.
    fn advanced(&mut self, now: Instant, taken: u64) {
        self.heard = None;
        self.deadline = now + self.timeout;
        self.taken_at_advance = taken;
    }

    /// Frames arrived at wall time `now` (simulation time `now_s`); the autopilot had taken
    /// `before` commands before them and `after` after.
    fn heard(&mut self, now: Instant, now_s: f64, before: u64, after: u64) {
        self.started = true;
        self.heard.get_or_insert(now);
        if after > before {
            self.last_command_s = Some(now_s);
        }
    }

    /// Run `vehicle` in lockstep until `shutdown` completes, the run is done, or the link
    /// fails.
    pub(super) async fn run<P: Plant, S: Future<Output = ()>>(
        mut self,
        vehicle: &mut Vehicle<P>,
        mut shutdown: Pin<&mut S>,
    ) -> Result<(), RunError> {
        loop {
            let taken = vehicle.commands_taken();
            let now_s = vehicle.time_s();
            if self.due(Instant::now(), now_s, taken) {
                match vehicle.step_until(self.boundary(now_s), usize::MAX)? {
                    Stepped::Done => return Ok(()),
                    // A stopped plant clock (a crashed simulator) ends this advance; the
                    // events it raised still go out.
                    Stepped::Reached | Stepped::Stopped | Stepped::Batch => {}
                }
                vehicle.flush();
                self.advanced(Instant::now(), vehicle.commands_taken());
                continue;
            }
            let wake = self.started.then(|| self.wake(now_s));
            let d = match vehicle.wait(&mut shutdown, wake).await {
                ControlFlow::Break(end) => return end,
                ControlFlow::Continue(d) => d,
            };
            if let Some(d) = d {
                vehicle.handle(d);
                vehicle.drain();
                vehicle.flush();
                let after = vehicle.commands_taken();
                self.heard(Instant::now(), vehicle.time_s(), taken, after);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: f64 = 0.1;
    const TIMEOUT: Duration = Duration::from_secs(2);

    /// A started pacer at simulation time 10 s: heard `heard_ms` ago (if at all), streaming
    /// (a setpoint taken 0.1 s ago) or not, with a new command since the last advance or not.
    /// Returns it and the wall time "now".
    fn pacer(heard_ms: Option<u64>, new_command: bool, streaming: bool) -> (Lockstep, Instant) {
        let t0 = Instant::now();
        let now = t0 + Duration::from_secs(1);
        let mut l = Lockstep::new(PERIOD, TIMEOUT, t0, 5);
        l.started = true;
        l.heard = heard_ms.map(|ms| now - Duration::from_millis(ms));
        l.last_command_s = streaming.then_some(10.0 - PERIOD);
        if new_command {
            l.taken_at_advance = 4;
        }
        (l, now)
    }

    fn due(heard_ms: Option<u64>, new_command: bool, streaming: bool) -> bool {
        let (l, now) = pacer(heard_ms, new_command, streaming);
        l.due(now, 10.0, 5)
    }

    #[test]
    fn a_streaming_companion_advances_the_simulation_with_its_setpoints_only() {
        // Its heartbeat (or any other frame) does not advance: the setpoint is coming.
        assert!(!due(Some(0), false, true));
        assert!(!due(Some(249), false, true));
        // Its setpoint does, whatever else came with it.
        assert!(due(Some(0), true, true));
        assert!(due(Some(100), true, true));
        // A companion that stopped streaming costs one grace.
        assert!(due(Some(250), false, true));
    }

    #[test]
    fn otherwise_any_frame_or_the_timeout_advances_it() {
        assert!(due(Some(0), false, false));
        assert!(!due(None, false, false));
        assert!(!due(None, false, true));
        for streaming in [false, true] {
            let (l, now) = pacer(None, false, streaming);
            assert!(l.due(now + TIMEOUT, 10.0, 5));
        }
    }

    #[test]
    fn nothing_advances_before_the_first_frame_not_even_the_timeout() {
        let l = Lockstep::new(PERIOD, TIMEOUT, Instant::now(), 0);
        assert!(!l.due(Instant::now() + 10 * TIMEOUT, 0.0, 1));
    }

    #[test]
    fn streaming_lasts_one_and_a_half_periods_after_the_last_setpoint() {
        let (l, _) = pacer(None, false, true);
        // The setpoint was taken at 9.9 s.
        assert!(l.streaming(9.9 + 1.5 * PERIOD - 1e-9));
        assert!(!l.streaming(9.9 + 1.5 * PERIOD + 1e-6));
        let (quiet, _) = pacer(None, false, false);
        assert!(!quiet.streaming(9.9));
    }

    #[test]
    fn it_wakes_for_the_grace_only_while_streaming() {
        let (l, now) = pacer(Some(0), false, true);
        assert_eq!(l.wake(10.0), now + STREAM_GRACE);
        let (quiet, _) = pacer(Some(0), false, false);
        assert_eq!(quiet.wake(10.0), quiet.deadline);
        // A grace that would end after the timeout waits for the timeout.
        let (mut late, now) = pacer(Some(0), false, true);
        late.deadline = now + Duration::from_millis(10);
        assert_eq!(late.wake(10.0), late.deadline);
    }

    #[test]
    fn a_frame_starts_it_and_a_taken_setpoint_marks_the_companion_streaming() {
        let t0 = Instant::now();
        let mut l = Lockstep::new(PERIOD, TIMEOUT, t0, 0);
        l.heard(t0, 3.0, 0, 0);
        assert!(l.started && l.heard == Some(t0) && l.last_command_s.is_none());
        // The first frame's time is kept until the next advance.
        l.heard(t0 + TIMEOUT, 3.0, 0, 1);
        assert_eq!(l.heard, Some(t0));
        assert_eq!(l.last_command_s, Some(3.0));
        l.advanced(t0 + TIMEOUT, 1);
        assert!(l.heard.is_none() && l.taken_at_advance == 1);
        assert_eq!(l.deadline, t0 + 2 * TIMEOUT);
    }

    #[test]
    fn an_advance_ends_on_the_next_multiple_of_the_period() {
        let (l, _) = pacer(None, false, false);
        assert!((l.boundary(0.0) - 0.1).abs() < 1e-12);
        assert!((l.boundary(0.1) - 0.2).abs() < 1e-12);
        // Just short of a multiple (float steps) counts as on it.
        assert!((l.boundary(0.3 - 1e-12) - 0.4).abs() < 1e-12);
        assert!((l.boundary(0.25) - 0.3).abs() < 1e-12);
    }
}
