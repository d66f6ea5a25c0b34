//! PURE: is the vehicle's telemetry fresh? Measured on the companion's own monotonic clock
//! (seconds), not the vehicle's: when the flight controller falls silent its clock stops too,
//! so only our clock can tell that time has passed.

/// What the watchdog concludes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Nothing has arrived yet.
    NeverSeen,
    /// The last telemetry is at most `timeout` old.
    Fresh,
    /// The last telemetry is older than `timeout`: failsafe.
    Stale,
}

/// The watchdog's wall-clock allowance against a lockstep simulator, s. Its clock stops
/// whenever the daemon is slow (it advances 0.1 s per message from the daemon), so stale
/// telemetry on our clock means a busy machine, not a lost vehicle; 30 s is longer than a
/// loaded 2-core machine stalls a flight, and a dead simulator is still caught.
pub const LOCKSTEP_TELEMETRY_TIMEOUT_S: f64 = 30.0;

/// The timeout the watchdog applies: the telemetry timeout (`LW_TLM_TMO`), or the lockstep
/// allowance when the vehicle is a lockstep simulator (a configuration fact the ground link
/// cannot change).
pub fn timeout_s(telemetry_timeout_s: f64, lockstep_sim: bool) -> f64 {
    if lockstep_sim {
        LOCKSTEP_TELEMETRY_TIMEOUT_S
    } else {
        telemetry_timeout_s
    }
}

/// `now_s` and `last_seen_s` on the same monotonic clock.
pub fn check(now_s: f64, last_seen_s: Option<f64>, timeout_s: f64) -> Verdict {
    match last_seen_s {
        None => Verdict::NeverSeen,
        Some(t) if now_s - t > timeout_s => Verdict::Stale,
        Some(_) => Verdict::Fresh,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_only_strictly_past_the_timeout() {
        assert_eq!(check(10.0, None, 2.0), Verdict::NeverSeen);
        assert_eq!(check(10.0, Some(8.0), 2.0), Verdict::Fresh);
        assert_eq!(check(10.0, Some(7.9), 2.0), Verdict::Stale);
        // A clock that reads "before" the last message (it cannot, but) is fresh, not stale.
        assert_eq!(check(5.0, Some(8.0), 2.0), Verdict::Fresh);
    }

    #[test]
    fn only_a_lockstep_simulator_gets_the_long_allowance() {
        assert_eq!(timeout_s(2.0, false), 2.0);
        assert_eq!(timeout_s(2.0, true), LOCKSTEP_TELEMETRY_TIMEOUT_S);
        assert_eq!(
            check(40.0, Some(20.0), timeout_s(5.0, false)),
            Verdict::Stale
        );
        assert_eq!(
            check(40.0, Some(20.0), timeout_s(5.0, true)),
            Verdict::Fresh
        );
    }
}
