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
}
