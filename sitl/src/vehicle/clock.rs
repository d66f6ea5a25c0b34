//! PURE: the simulation clock of real-time pacing (`speedup` × the wall clock), with a cap on
//! how far it may fall behind.
//!
//! A SITL that was not scheduled for a while (a loaded machine) is behind its wall-clock
//! target when it runs again. Catching up all at once would simulate that stretch in a burst,
//! faster than any companion can answer: at 10× a 100 ms stall became a 1 s jump of the
//! vehicle clock with the old setpoint held, telemetry of ten instants in one burst, and a
//! setpoint gap of 1 s on the vehicle clock (enough to trip the 1.5 s setpoint timeout).
//! So the clock catches up at most `max_lag_s` of simulation time; the rest is dropped:
//! the simulation runs slower than `speedup` for a moment instead of jumping, as
//! ArduPilot's SITL does when it cannot keep its speed-up. Every such slip is counted.

/// Wall time ↔ simulation time, in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealtimeClock {
    speedup: f64,
    max_lag_s: f64,
    /// Simulation time at wall time 0.
    sim0_s: f64,
    /// Wall time dropped by slips so far.
    held_wall_s: f64,
    /// Slips so far, and the simulation time they dropped.
    pub slips: u64,
    pub slipped_s: f64,
    /// The largest single slip, s of simulation time.
    pub max_slip_s: f64,
}

impl RealtimeClock {
    /// A clock at `sim0_s` at wall time 0, running `speedup` times faster than the wall
    /// clock and never more than `max_lag_s` behind the simulation.
    pub fn new(speedup: f64, max_lag_s: f64, sim0_s: f64) -> Self {
        RealtimeClock {
            speedup,
            max_lag_s,
            sim0_s,
            held_wall_s: 0.0,
            slips: 0,
            slipped_s: 0.0,
            max_slip_s: 0.0,
        }
    }

    /// The simulation time to step to at wall time `wall_s` (since the start) when the
    /// simulation stands at `sim_s`: `speedup` × the wall time, but at most `max_lag_s`
    /// beyond `sim_s`; a larger lag is dropped and counted as a slip.
    pub fn target(&mut self, wall_s: f64, sim_s: f64) -> f64 {
        let t = self.sim0_s + (wall_s - self.held_wall_s) * self.speedup;
        let excess = t - sim_s - self.max_lag_s;
        if excess <= 0.0 {
            return t;
        }
        self.held_wall_s += excess / self.speedup;
        self.slips += 1;
        self.slipped_s += excess;
        self.max_slip_s = self.max_slip_s.max(excess);
        sim_s + self.max_lag_s
    }

    /// The wall time (since the start) at which the simulation is due at `sim_s`.
    pub fn wall_at(&self, sim_s: f64) -> f64 {
        ((sim_s - self.sim0_s) / self.speedup + self.held_wall_s).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_time_it_is_speedup_times_the_wall_clock() {
        let mut c = RealtimeClock::new(10.0, 0.1, 5.0);
        assert!((c.target(1.0, 14.95) - 15.0).abs() < 1e-12);
        assert!((c.wall_at(15.0) - 1.0).abs() < 1e-12);
        assert_eq!(c.slips, 0);
    }

    #[test]
    fn a_stall_is_caught_up_only_to_the_cap_and_counted() {
        // At 10×, the simulation at 1.0 s is stalled until wall 0.2 s (target 2.0 s): it may
        // catch up to 1.1 s; the other 0.9 s are dropped, and the clock goes on from there.
        let mut c = RealtimeClock::new(10.0, 0.1, 0.0);
        let t = c.target(0.2, 1.0);
        assert!((t - 1.1).abs() < 1e-12, "{t}");
        assert_eq!(c.slips, 1);
        assert!((c.slipped_s - 0.9).abs() < 1e-12);
        assert!((c.max_slip_s - 0.9).abs() < 1e-12);
        // 10 ms of wall time later: 0.1 s more of simulation time, no new slip.
        let t = c.target(0.21, 1.1);
        assert!((t - 1.2).abs() < 1e-9, "{t}");
        assert_eq!(c.slips, 1);
        assert!((c.wall_at(1.2) - 0.21).abs() < 1e-9);
    }

    #[test]
    fn a_lag_within_the_cap_is_caught_up_in_full() {
        let mut c = RealtimeClock::new(50.0, 0.1, 0.0);
        let t = c.target(0.1, 4.92);
        assert!((t - 5.0).abs() < 1e-12);
        assert_eq!((c.slips, c.slipped_s), (0, 0.0));
    }
}
