//! PURE: which telemetry message is due when, in simulation time. Each streamed message has
//! an interval (or is off); `SET_MESSAGE_INTERVAL` changes it. Intervals apply to all peers
//! alike (like one ArduPilot serial port serving a broadcast link).

use std::collections::BTreeMap;

/// Message ids the vehicle can stream (and send once on `REQUEST_MESSAGE`).
pub mod ids {
    pub const HEARTBEAT: u32 = 0;
    pub const SYS_STATUS: u32 = 1;
    pub const SYSTEM_TIME: u32 = 2;
    pub const ATTITUDE: u32 = 30;
    pub const LOCAL_POSITION_NED: u32 = 32;
    pub const GLOBAL_POSITION_INT: u32 = 33;
    /// Sent on `REQUEST_MESSAGE` only (not streamed).
    pub const GPS_GLOBAL_ORIGIN: u32 = 49;
    /// Sent on `REQUEST_MESSAGE` only (not streamed).
    pub const HOME_POSITION: u32 = 242;
    pub const WIND: u32 = 168;
    pub const WIND_COV: u32 = 231;
    /// Sent by the `ardupilot-blimp` profile only.
    pub const RC_CHANNELS: u32 = 65;
    pub const ALL: [u32; 9] = [
        HEARTBEAT,
        SYS_STATUS,
        SYSTEM_TIME,
        ATTITUDE,
        LOCAL_POSITION_NED,
        GLOBAL_POSITION_INT,
        WIND,
        WIND_COV,
        RC_CHANNELS,
    ];
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Stream {
    default_interval_s: Option<f64>,
    interval_s: Option<f64>,
    next_due_s: f64,
}

/// The stream table.
#[derive(Debug, Clone, PartialEq)]
pub struct Streams {
    streams: BTreeMap<u32, Stream>,
}

impl Streams {
    /// Heartbeat at `heartbeat_hz`, every other streamed message at `telemetry_hz` (0 = off).
    pub fn new(heartbeat_hz: f64, telemetry_hz: f64) -> Self {
        let interval = |hz: f64| (hz > 0.0 && hz.is_finite()).then(|| 1.0 / hz);
        let streams = ids::ALL
            .iter()
            .map(|&id| {
                let i = if id == ids::HEARTBEAT {
                    interval(heartbeat_hz)
                } else {
                    interval(telemetry_hz)
                };
                (
                    id,
                    Stream {
                        default_interval_s: i,
                        interval_s: i,
                        next_due_s: 0.0,
                    },
                )
            })
            .collect();
        Streams { streams }
    }

    /// Whether `id` is a message this vehicle produces.
    pub fn knows(&self, id: u32) -> bool {
        self.streams.contains_key(&id)
    }

    /// `SET_MESSAGE_INTERVAL` semantics: `interval_us` −1 stops the stream, 0 restores the
    /// default, > 0 sets the interval. Returns false for a message we do not stream or a
    /// nonsensical interval (< −1).
    pub fn set_interval_us(&mut self, id: u32, interval_us: f64, now_s: f64) -> bool {
        let Some(s) = self.streams.get_mut(&id) else {
            return false;
        };
        let new = if interval_us == -1.0 {
            None
        } else if interval_us == 0.0 {
            s.default_interval_s
        } else if interval_us > 0.0 && interval_us.is_finite() {
            Some(interval_us * 1e-6)
        } else {
            return false;
        };
        s.interval_s = new;
        s.next_due_s = now_s;
        true
    }

    /// The current interval in µs as `MESSAGE_INTERVAL` reports it (−1 off, 0 unknown id).
    pub fn interval_us(&self, id: u32) -> i32 {
        match self.streams.get(&id) {
            None => 0,
            Some(Stream {
                interval_s: None, ..
            }) => -1,
            Some(Stream {
                interval_s: Some(i),
                ..
            }) => (i * 1e6).round().min(i32::MAX as f64) as i32,
        }
    }

    /// The ids due at `now_s`, in id order; each is then rescheduled one interval later (or
    /// to `now_s` plus one interval if it fell behind, so a stall never causes a burst).
    pub fn due(&mut self, now_s: f64) -> Vec<u32> {
        let mut out = Vec::new();
        for (&id, s) in self.streams.iter_mut() {
            let Some(interval) = s.interval_s else {
                continue;
            };
            // A microsecond of slack absorbs float error in accumulated step times.
            if now_s + 1e-6 >= s.next_due_s {
                out.push(id);
                s.next_due_s += interval;
                if s.next_due_s + 1e-6 <= now_s {
                    s.next_due_s = now_s + interval;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(streams: &mut Streams, id: u32, dt: f64, steps: usize) -> usize {
        (1..=steps)
            .filter(|k| streams.due(*k as f64 * dt).contains(&id))
            .count()
    }

    #[test]
    fn default_rates() {
        let mut s = Streams::new(1.0, 10.0);
        let mut hb = 0;
        let mut att = 0;
        for k in 0..1000 {
            let due = s.due(k as f64 * 0.01); // 10 s at 100 Hz steps
            hb += due.contains(&ids::HEARTBEAT) as usize;
            att += due.contains(&ids::ATTITUDE) as usize;
        }
        assert_eq!(hb, 10);
        assert_eq!(att, 100);
    }

    #[test]
    fn set_interval_changes_rate_and_can_stop_and_restore() {
        let mut s = Streams::new(1.0, 10.0);
        assert!(s.set_interval_us(ids::WIND, 500_000.0, 0.0));
        assert_eq!(s.interval_us(ids::WIND), 500_000);
        // Once at once, then at 0.5, 1.0, ..., 10.0.
        assert_eq!(count(&mut s, ids::WIND, 0.01, 1000), 21);
        assert!(s.set_interval_us(ids::WIND, -1.0, 10.0));
        assert_eq!(s.interval_us(ids::WIND), -1);
        assert!(s.due(20.0).iter().all(|&i| i != ids::WIND));
        assert!(s.set_interval_us(ids::WIND, 0.0, 20.0));
        assert_eq!(s.interval_us(ids::WIND), 100_000);
        assert!(!s.set_interval_us(9999, 1000.0, 0.0));
        assert!(!s.set_interval_us(ids::WIND, -5.0, 0.0));
        assert_eq!(s.interval_us(9999), 0);
    }

    #[test]
    fn a_stall_does_not_burst() {
        let mut s = Streams::new(1.0, 10.0);
        s.due(0.0);
        let d = s.due(100.0);
        assert!(d.contains(&ids::ATTITUDE));
        assert!(!s.due(100.01).contains(&ids::ATTITUDE));
    }
}
