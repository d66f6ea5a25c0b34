//! PURE, and this example's alone (so it lives beside it, not in the daemon): the daemon's
//! timing over a flight, read back from the `.tlog`s of the
//! flight-controller link as the daemon (`leeway fly --tlog`) and the vehicle
//! (`leeway-sitl --tlog`) recorded it: decision latency (telemetry in → setpoint out),
//! setpoint intervals on the vehicle clock (`time_boot_ms` stamps) and on the wall clock,
//! and for every late setpoint, what made it late.
//!
//! A setpoint carries the `time_boot_ms` of the telemetry it answers (see
//! `leeway::pilot::guidance`), so each one is matched to the FIRST telemetry frame of that instant:
//! - daemon latency: that frame's arrival in the daemon's log → the setpoint's send there;
//! - loop latency: that frame's send in the vehicle's log → the setpoint's arrival there
//!   (the kernel's socket queues included).
//!
//! A gap (two setpoints more than `gap_ms` apart on the vehicle clock) is blamed on:
//! - [`GapCause::VehicleClockJump`]: the vehicle sent the telemetry of the gap in a burst,
//!   in less than half the wall time its speed-up allows (a SITL catching up after it was
//!   descheduled): its clock jumped, and no companion could have answered in between;
//! - [`GapCause::DaemonBacklog`]: the vehicle sent the telemetry in between on time, but it
//!   reached the daemon late (the daemon's process was not running, the datagrams waited in
//!   the socket), and the daemon answered only the newest;
//! - [`GapCause::TelemetryLost`]: telemetry in between was sent and never received;
//! - [`GapCause::DaemonSkipped`]: telemetry came in on time and no setpoint answered it:
//!   the control loop did not run before the next instant arrived (it answers the newest
//!   state only; the daemon counts these as `telemetry_superseded`), or a daemon bug if that
//!   count is smaller.

use leeway::link::dialect::MavMessage;
use leeway::link::frame::parse_datagram;
use leeway::link::Content;
use std::collections::HashMap;

/// One timed message: wall clock (µs since the Unix epoch, the tlog's stamp) and vehicle
/// clock (`time_boot_ms`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamped {
    pub wall_us: u64,
    pub boot_ms: u32,
}

/// The timed traffic of one side of the flight-controller link.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinkLog {
    /// Every `LOCAL_POSITION_NED`, in log order: the vehicle's clock, one stream of it (the
    /// other timed streams may run at another phase).
    pub telemetry: Vec<Stamped>,
    /// The first `LOCAL_POSITION_NED` or `ATTITUDE` of each vehicle instant, in log order: a
    /// setpoint answers the newest of these, so latency is measured from it.
    pub timed: Vec<Stamped>,
    /// Every `SET_POSITION_TARGET_LOCAL_NED`, in log order.
    pub setpoints: Vec<Stamped>,
}

/// Sort a tlog's `(stamp, frame)` records into telemetry instants and setpoints.
pub fn link_log(records: &[(u64, Vec<u8>)]) -> LinkLog {
    let mut log = LinkLog::default();
    let mut seen = std::collections::HashSet::new();
    for (wall_us, raw) in records {
        for f in parse_datagram(raw, None).0 {
            let Content::Message(m) = f.content else {
                continue;
            };
            let wall_us = *wall_us;
            let timed = match m {
                MavMessage::LOCAL_POSITION_NED(p) => {
                    let s = Stamped {
                        wall_us,
                        boot_ms: p.time_boot_ms,
                    };
                    log.telemetry.push(s);
                    Some(s)
                }
                MavMessage::ATTITUDE(a) => Some(Stamped {
                    wall_us,
                    boot_ms: a.time_boot_ms,
                }),
                MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) => {
                    log.setpoints.push(Stamped {
                        wall_us,
                        boot_ms: s.time_boot_ms,
                    });
                    None
                }
                _ => None,
            };
            if let Some(t) = timed.filter(|t| seen.insert(t.boot_ms)) {
                log.timed.push(t);
            }
        }
    }
    log
}

/// Median, 99th percentile and maximum of a sample (nearest rank).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dist {
    pub n: usize,
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

impl Dist {
    pub fn of(values: &[f64]) -> Dist {
        let mut v = values.to_vec();
        v.sort_by(|a, b| a.total_cmp(b));
        let at = |q: f64| {
            if v.is_empty() {
                f64::NAN
            } else {
                v[((v.len() - 1) as f64 * q).round() as usize]
            }
        };
        Dist {
            n: v.len(),
            p50: at(0.5),
            p99: at(0.99),
            max: at(1.0),
        }
    }
}

/// What made a setpoint gap (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GapCause {
    VehicleClockJump,
    DaemonBacklog,
    TelemetryLost,
    DaemonSkipped,
}

/// One setpoint gap on the vehicle clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    pub from_ms: u32,
    pub to_ms: u32,
    pub cause: GapCause,
    /// Wall time over which the vehicle sent the telemetry of the gap (its first to its
    /// last instant), ms.
    pub burst_wall_ms: f64,
    /// Longest time a telemetry frame of the gap waited between the vehicle's send and the
    /// daemon's receive, ms.
    pub max_queue_ms: f64,
}

/// The flight's timing.
#[derive(Debug, Clone, PartialEq)]
pub struct Cadence {
    /// Telemetry arrival → setpoint send, in the daemon, µs.
    pub daemon_latency_us: Dist,
    /// Telemetry send → setpoint arrival, at the vehicle, µs.
    pub loop_latency_us: Dist,
    /// Setpoint intervals on the vehicle clock, ms.
    pub vehicle_interval_ms: Dist,
    /// Setpoint intervals on the daemon's wall clock times the speed-up, ms (vehicle-equivalent:
    /// 100 at 10 Hz whatever the speed-up).
    pub wall_interval_ms: Dist,
    /// Vehicle-clock gaps longer than the threshold, with their cause.
    pub gaps: Vec<Gap>,
    /// Wall-clock intervals (× speed-up) longer than the threshold.
    pub wall_gaps: usize,
    /// Telemetry intervals the vehicle simulated in under half their wall time (its clock
    /// running ahead of the speed-up).
    pub vehicle_fast_intervals: usize,
    /// Setpoints whose telemetry instant is not in the logs.
    pub unmatched: usize,
}

impl Cadence {
    /// How many gaps each cause made.
    pub fn count(&self, cause: GapCause) -> usize {
        self.gaps.iter().filter(|g| g.cause == cause).count()
    }
}

fn first_by_boot(s: &[Stamped]) -> HashMap<u32, u64> {
    let mut m = HashMap::new();
    for x in s {
        m.entry(x.boot_ms).or_insert(x.wall_us);
    }
    m
}

fn ms_between(a_us: u64, b_us: u64) -> f64 {
    (b_us as f64 - a_us as f64) / 1000.0
}

/// The gap between setpoints `a` and `b` (`span` ms apart on the vehicle clock) with its
/// cause, from the vehicle's telemetry inside it and when the daemon received each of those
/// (`pos_in`, wall µs by `time_boot_ms`).
fn gap(
    a: Stamped,
    b: Stamped,
    span: f64,
    vehicle: &LinkLog,
    pos_in: &HashMap<u32, u64>,
    speedup: f64,
) -> Gap {
    let inside: Vec<&Stamped> = vehicle
        .telemetry
        .iter()
        .filter(|t| t.boot_ms > a.boot_ms && t.boot_ms <= b.boot_ms)
        .collect();
    // How fast the vehicle's clock ran over the gap's telemetry.
    let (burst_wall_ms, burst_vehicle_ms) = match (inside.first(), inside.last()) {
        (Some(x), Some(y)) if inside.len() >= 2 => (
            ms_between(x.wall_us, y.wall_us),
            f64::from(y.boot_ms.wrapping_sub(x.boot_ms)),
        ),
        _ => (f64::NAN, 0.0),
    };
    let mut lost = false;
    let mut max_queue_ms: f64 = 0.0;
    for t in &inside {
        match pos_in.get(&t.boot_ms) {
            Some(&r) => max_queue_ms = max_queue_ms.max(ms_between(t.wall_us, r)),
            None => lost = true,
        }
    }
    let allowed_ms = span / speedup;
    let cause = if burst_wall_ms * speedup < burst_vehicle_ms / 2.0 {
        GapCause::VehicleClockJump
    } else if max_queue_ms > allowed_ms / 2.0 {
        GapCause::DaemonBacklog
    } else if lost {
        GapCause::TelemetryLost
    } else {
        GapCause::DaemonSkipped
    };
    Gap {
        from_ms: a.boot_ms,
        to_ms: b.boot_ms,
        cause,
        burst_wall_ms,
        max_queue_ms,
    }
}

/// Analyse one flight: `vehicle` is the vehicle's log, `daemon` the daemon's, `speedup` the
/// vehicle's speed-up over the wall clock, `gap_ms` the gap threshold on the vehicle clock.
pub fn analyse(vehicle: &LinkLog, daemon: &LinkLog, speedup: f64, gap_ms: f64) -> Cadence {
    let tel_in = first_by_boot(&daemon.timed);
    let tel_out = first_by_boot(&vehicle.timed);
    let sp_in = first_by_boot(&vehicle.setpoints);
    let pos_in = first_by_boot(&daemon.telemetry);
    let mut daemon_lat = Vec::new();
    let mut loop_lat = Vec::new();
    let mut unmatched = 0;
    for sp in &daemon.setpoints {
        match tel_in.get(&sp.boot_ms) {
            Some(&t) => daemon_lat.push(sp.wall_us as f64 - t as f64),
            None => unmatched += 1,
        }
    }
    for (ms, &t_sp) in &sp_in {
        if let Some(&t) = tel_out.get(ms) {
            loop_lat.push(t_sp as f64 - t as f64);
        }
    }
    let sps = &daemon.setpoints;
    let vehicle_iv: Vec<f64> = sps
        .windows(2)
        .map(|w| f64::from(w[1].boot_ms.wrapping_sub(w[0].boot_ms)))
        .collect();
    let wall_iv: Vec<f64> = sps
        .windows(2)
        .map(|w| ms_between(w[0].wall_us, w[1].wall_us) * speedup)
        .collect();
    let mut gaps = Vec::new();
    for w in sps.windows(2) {
        let (a, b) = (w[0], w[1]);
        let span = f64::from(b.boot_ms.wrapping_sub(a.boot_ms));
        if span <= gap_ms {
            continue;
        }
        gaps.push(gap(a, b, span, vehicle, &pos_in, speedup));
    }
    let vehicle_fast_intervals = vehicle
        .telemetry
        .windows(2)
        .filter(|w| {
            let dv = f64::from(w[1].boot_ms.wrapping_sub(w[0].boot_ms));
            dv > 0.0 && ms_between(w[0].wall_us, w[1].wall_us) * speedup < dv / 2.0
        })
        .count();
    Cadence {
        daemon_latency_us: Dist::of(&daemon_lat),
        loop_latency_us: Dist::of(&loop_lat),
        vehicle_interval_ms: Dist::of(&vehicle_iv),
        wall_gaps: wall_iv.iter().filter(|&&v| v > gap_ms).count(),
        wall_interval_ms: Dist::of(&wall_iv),
        gaps,
        vehicle_fast_intervals,
        unmatched,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use leeway::link::dialect::*;
    use leeway::link::{frame, MavHeader};

    /// 10× speed-up: 100 ms of vehicle time is 10 ms (10 000 µs) of wall time.
    const SPEEDUP: f64 = 10.0;
    const T0: u64 = 1_700_000_000_000_000;

    fn st(wall_us: u64, boot_ms: u32) -> Stamped {
        Stamped { wall_us, boot_ms }
    }

    /// A steady flight of `n` periods: the vehicle sends telemetry at k·10 ms, the daemon
    /// gets it 0.1 ms later and sends the setpoint 0.05 ms after that, which arrives 0.1 ms
    /// later again.
    fn steady(n: u32) -> (LinkLog, LinkLog) {
        let mut v = LinkLog::default();
        let mut d = LinkLog::default();
        for k in 0..n {
            let t = T0 + u64::from(k) * 10_000;
            let ms = 1000 + 100 * k;
            v.telemetry.push(st(t, ms));
            d.telemetry.push(st(t + 100, ms));
            v.timed.push(st(t, ms));
            d.timed.push(st(t + 100, ms));
            d.setpoints.push(st(t + 150, ms));
            v.setpoints.push(st(t + 250, ms));
        }
        (v, d)
    }

    #[test]
    fn a_steady_flight_has_no_gaps_and_its_latencies() {
        let (v, d) = steady(50);
        let c = analyse(&v, &d, SPEEDUP, 150.0);
        assert_eq!(c.vehicle_interval_ms.p50, 100.0);
        assert_eq!(c.vehicle_interval_ms.max, 100.0);
        assert!((c.wall_interval_ms.max - 100.0).abs() < 1e-9);
        assert!((c.daemon_latency_us.p99 - 50.0).abs() < 1e-9);
        assert!((c.loop_latency_us.max - 250.0).abs() < 1e-9);
        assert!(c.gaps.is_empty());
        assert_eq!(
            (c.wall_gaps, c.vehicle_fast_intervals, c.unmatched),
            (0, 0, 0)
        );
    }

    /// Remove the setpoints of instants `skip` from both logs.
    fn drop_setpoints(v: &mut LinkLog, d: &mut LinkLog, skip: std::ops::Range<u32>) {
        let keep = |s: &Stamped| !skip.contains(&s.boot_ms);
        v.setpoints.retain(keep);
        d.setpoints.retain(keep);
    }

    #[test]
    fn a_vehicle_clock_jump_is_blamed_on_the_vehicle() {
        // The vehicle stalls 90 ms of wall time after instant 2000, then simulates
        // 2100..=2900 in a burst 1 µs per ms apart; the daemon answers only the last of it.
        let (mut v, mut d) = steady(40);
        let stall = 90_000;
        let (vt, dt) = (&mut v, &mut d);
        for (log, delay) in [
            (&mut vt.telemetry, 0),
            (&mut dt.telemetry, 100),
            (&mut vt.timed, 0),
            (&mut dt.timed, 100),
        ] {
            for t in log.iter_mut() {
                if (2100..=2900).contains(&t.boot_ms) {
                    t.wall_us = T0 + 10 * 10_000 + stall + u64::from(t.boot_ms - 2100) + delay;
                }
            }
        }
        drop_setpoints(&mut v, &mut d, 2100..2900);
        let c = analyse(&v, &d, SPEEDUP, 150.0);
        assert_eq!(c.gaps.len(), 1, "{:?}", c.gaps);
        let g = c.gaps[0];
        assert_eq!(
            (g.from_ms, g.to_ms, g.cause),
            (2000, 2900, GapCause::VehicleClockJump)
        );
        assert!(c.vehicle_fast_intervals >= 8);
    }

    #[test]
    fn late_delivery_to_the_daemon_is_a_backlog() {
        // The vehicle sends on time; instants 2100..=2500 reach the daemon only 60 ms later,
        // together, and it answers the newest.
        let (mut v, mut d) = steady(40);
        for t in d.telemetry.iter_mut().chain(d.timed.iter_mut()) {
            if (2100..=2500).contains(&t.boot_ms) {
                t.wall_us = T0 + 15 * 10_000 + 60_000 + u64::from(t.boot_ms);
            }
        }
        drop_setpoints(&mut v, &mut d, 2100..2500);
        let c = analyse(&v, &d, SPEEDUP, 150.0);
        assert_eq!(c.gaps.len(), 1);
        assert_eq!(c.gaps[0].cause, GapCause::DaemonBacklog);
        assert_eq!(c.count(GapCause::DaemonBacklog), 1);
        assert_eq!(c.vehicle_fast_intervals, 0);
    }

    #[test]
    fn missing_telemetry_is_lost_and_ignored_telemetry_is_the_daemons_fault() {
        let (mut v, mut d) = steady(40);
        d.telemetry.retain(|t| !(2100..2300).contains(&t.boot_ms));
        d.timed.retain(|t| !(2100..2300).contains(&t.boot_ms));
        drop_setpoints(&mut v, &mut d, 2100..2300);
        let c = analyse(&v, &d, SPEEDUP, 150.0);
        assert_eq!(
            c.gaps.iter().map(|g| g.cause).collect::<Vec<_>>(),
            [GapCause::TelemetryLost]
        );

        let (mut v, mut d) = steady(40);
        drop_setpoints(&mut v, &mut d, 3000..3500);
        let c = analyse(&v, &d, SPEEDUP, 150.0);
        assert_eq!(
            c.gaps.iter().map(|g| g.cause).collect::<Vec<_>>(),
            [GapCause::DaemonSkipped]
        );
        assert_eq!(c.wall_gaps, 1);
        assert_eq!(c.vehicle_interval_ms.max, 600.0);
    }

    #[test]
    fn tlog_records_sort_into_telemetry_instants_and_setpoints() {
        let h = |comp| MavHeader {
            system_id: 1,
            component_id: comp,
            sequence: 0,
        };
        let pos = |ms| {
            MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: ms,
                ..Default::default()
            })
        };
        let att = |ms| {
            MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: ms,
                ..Default::default()
            })
        };
        let sp = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms: 1500,
            ..Default::default()
        });
        // Attitude runs 10 ms behind position here (streams at another phase).
        let recs = vec![
            (10, frame::encode(h(1), &pos(1500), None)),
            (11, frame::encode(h(1), &att(1500), None)),
            (12, frame::encode(h(191), &sp, None)),
            (13, frame::encode(h(191), &messages_heartbeat(), None)),
            (20, frame::encode(h(1), &pos(1600), None)),
            (21, frame::encode(h(1), &att(1610), None)),
        ];
        let log = link_log(&recs);
        assert_eq!(log.telemetry, [st(10, 1500), st(20, 1600)]);
        assert_eq!(log.timed, [st(10, 1500), st(20, 1600), st(21, 1610)]);
        assert_eq!(log.setpoints, [st(12, 1500)]);
    }

    fn messages_heartbeat() -> MavMessage {
        leeway::link::messages::companion_heartbeat()
    }
}
