//! A bad radio, since a real link loses, delays and mangles frames: the paper mission flown from
//! start II through a [`FaultProxy`] between the daemon and the SITL and another between the daemon
//! and the ground station, both over real UDP on loopback. Every flight must end in a state the
//! operator reads off the ground link (`lw_phase` = hold): the goal, the goal after a telemetry
//! failsafe and a resume, or a hold that says why; each setting states which.
//!
//! Times in a [`Setting`] are vehicle seconds. The SITL runs at [`speedup`]× real time (15, or
//! `FAULT_MATRIX_SPEEDUP`), so the proxies scale them by 1/[`speedup`], and the daemon's
//! telemetry timeout is [`TMO_VEHICLE_S`] of vehicle time, i.e. 1/[`speedup`] of that in wall
//! time (the daemon's watchdog runs on the companion's clock). The ground station acts as an operator would: it repeats a
//! start or resume until the daemon takes it (acks can be lost), resumes after a failsafe
//! once the daemon takes the resume (it refuses while telemetry is stale), and starts again
//! after a refused arm (its commands to the vehicle can be lost too).
//!
//! `cargo test --test daemon bad_radio_` runs three representative settings (one with the
//! vehicle link over TCP); the whole matrix (every setting over UDP, the vehicle link's again
//! over TCP) is `scripts/fault-matrix.sh` (an ignored test that prints the table of
//! `docs/reliability.md`).

use crate::fault_proxy::{FaultCounts, FaultProxy, Faults};
use crate::support::*;
use leeway::daemon::{RawFlyConfig, Summary};
use leeway::link::dialect::*;
use leeway::pilot::phase::{HoldReason, Phase};
use std::time::{Duration, Instant};

/// The SITL's speed-up in these flights unless `FAULT_MATRIX_SPEEDUP` says otherwise.
pub const SPEEDUP: f64 = 15.0;
/// The daemon's telemetry timeout, vehicle seconds: at 15× that is 0.4 s of wall time, long
/// enough that a loaded machine's stall does not pass for a lost link.
pub const TMO_VEHICLE_S: f64 = 6.0;
/// An outage starts this long (vehicle time) after the start was taken: mid-flight.
const OUTAGE_AFTER_S: f64 = 40.0;
/// Give a flight this much vehicle time (a clean one takes about 300 s).
const FLIGHT_VEHICLE_S: f64 = 2250.0;

/// The speed-up: `FAULT_MATRIX_SPEEDUP` (1-15; lower is closer to a real radio, on which the
/// daemon's 10 Hz of setpoints are 10 Hz of vehicle time, not 0.67 Hz as at 15×), else
/// [`SPEEDUP`].
pub fn speedup() -> f64 {
    let Ok(v) = std::env::var("FAULT_MATRIX_SPEEDUP") else {
        return SPEEDUP;
    };
    match v.parse::<f64>() {
        Ok(k) if (1.0..=SPEEDUP).contains(&k) => k,
        _ => panic!("FAULT_MATRIX_SPEEDUP={v:?}: expected a number from 1 to {SPEEDUP}"),
    }
}

/// How a flight ended, as the operator reads it.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    Goal,
    /// The goal, after this many telemetry failsafes each resumed.
    GoalAfterFailsafe,
    /// A hold, with the daemon's reason.
    Hold(String),
    /// Not an ending the operator can read (the test fails on it).
    Unreadable(String),
}

impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ending::Goal => f.write_str("goal"),
            Ending::GoalAfterFailsafe => f.write_str("failsafe, resume, goal"),
            // The reason reads "hold: …" already.
            Ending::Hold(r) => f.write_str(r),
            Ending::Unreadable(r) => write!(f, "UNREADABLE: {r}"),
        }
    }
}

/// One radio.
#[derive(Debug, Clone)]
pub struct Setting {
    pub name: String,
    /// Both directions of the flight-controller link (vehicle seconds).
    pub fc: Faults,
    /// Both directions of the ground link.
    pub gcs: Faults,
    /// Outages (vehicle seconds, both directions, [`OUTAGE_AFTER_S`] into the flight).
    pub fc_outage_s: f64,
    pub gcs_outage_s: f64,
    /// The vehicle link over TCP ([`FaultProxy::start_tcp`]: the faults act on chunks of the
    /// stream, an outage closes the connection) instead of UDP.
    pub fc_tcp: bool,
    pub expect: Ending,
}

/// What a flight did.
pub struct Flown {
    pub ending: Ending,
    pub failsafes: usize,
    /// Starts sent again after a refused arm.
    pub restarts: usize,
    pub wall_s: f64,
    pub summary: Option<Summary>,
    pub fc_counts: (FaultCounts, FaultCounts),
    pub gcs_counts: (FaultCounts, FaultCounts),
    pub texts: Vec<String>,
}

fn lw_phase(m: &MavMessage) -> Option<u8> {
    match m {
        MavMessage::NAMED_VALUE_FLOAT(n)
            if n.name.to_str().unwrap_or("").trim_end_matches('\0') == "lw_phase" =>
        {
            Some(n.value as u8)
        }
        _ => None,
    }
}

fn secs(vehicle_s: f64) -> Duration {
    Duration::from_secs_f64(vehicle_s / speedup())
}

/// Fly `s` once with the proxies seeded from `seed`.
pub async fn fly(s: &Setting, seed: u64) -> Flown {
    let k = 1.0 / speedup();
    let t0 = Instant::now();
    let sitl = start_sitl("II", speedup()).await;
    let (fc, seed_fc) = (s.fc.scaled(k), seed);
    let fcp = if s.fc_tcp {
        FaultProxy::start_tcp(sitl.addr, fc, fc, seed_fc).await
    } else {
        FaultProxy::start(sitl.addr, fc, fc, seed_fc).await
    };
    let cfg = fly_config(
        fcp.front,
        RawFlyConfig {
            fc: s.fc_tcp.then(|| format!("tcpout:{}", fcp.front)),
            telemetry_timeout: Some(TMO_VEHICLE_S * k),
            ..Default::default()
        },
    );
    let daemon = start_daemon(cfg).await;
    let gp = FaultProxy::start(
        daemon.gcs_addr,
        s.gcs.scaled(k),
        s.gcs.scaled(k),
        seed + 100,
    )
    .await;
    let mut gcs = Gcs::open(gp.front).await;
    let deadline = t0 + secs(FLIGHT_VEHICLE_S);
    let mut phase: Option<u8> = None;
    let (mut failsafes, mut restarts) = (0usize, 0usize);
    let mut next_ask = Instant::now();
    let mut next_hb = Instant::now();
    let mut outages_set = false;
    let mut saw_telemetry = false;
    // The operator's loop: one pass per received batch or per 200 ms of quiet.
    while Instant::now() < deadline {
        let mut got: Vec<u8> = Vec::new();
        let mut pos = false;
        gcs.until(0.2, |m| {
            if let Some(p) = lw_phase(m) {
                got.push(p);
            }
            pos |= matches!(m, MavMessage::LOCAL_POSITION_NED(_));
            false
        })
        .await;
        saw_telemetry |= pos;
        for p in got {
            if p == 4 && phase != Some(4) {
                failsafes += 1;
            }
            if p == 6 && phase != Some(6) {
                restarts += 1;
            }
            phase = Some(p);
        }
        if phase == Some(3) {
            break;
        }
        if !outages_set && matches!(phase, Some(1) | Some(2)) {
            outages_set = true;
            if s.fc_outage_s > 0.0 {
                fcp.outage(secs(OUTAGE_AFTER_S), secs(s.fc_outage_s));
            }
            if s.gcs_outage_s > 0.0 {
                gp.outage(secs(OUTAGE_AFTER_S), secs(s.gcs_outage_s));
            }
        }
        if Instant::now() >= next_hb {
            // `until` sends its heartbeats only in calls longer than a second.
            gcs.send(&gcs_heartbeat()).await;
            next_hb = Instant::now() + Duration::from_secs(1);
        }
        if !saw_telemetry || Instant::now() < next_ask {
            continue;
        }
        // Idle (or nothing heard yet) and refused: start; failsafe: resume. Repeated each
        // second of wall time until the phase moves on (the ack itself may be lost).
        let ask = match phase {
            None | Some(0) | Some(6) => Some(start_cmd()),
            Some(4) => Some(resume_cmd()),
            _ => None,
        };
        if let Some(cmd) = ask {
            gcs.send(&cmd).await;
            next_ask = Instant::now() + Duration::from_secs(1);
        }
    }
    let summary = tokio::time::timeout(Duration::from_secs(30), daemon.stop())
        .await
        .ok();
    let _ = sitl.stop().await;
    let ending = match (&summary, phase) {
        (None, _) => Ending::Unreadable("the daemon did not stop".into()),
        (Some(_), p) if p != Some(3) => {
            Ending::Unreadable(format!("the ground station last heard lw_phase {p:?}"))
        }
        (Some(s), _) => match &s.phase {
            Phase::Hold(HoldReason::GoalReached) if failsafes == 0 => Ending::Goal,
            Phase::Hold(HoldReason::GoalReached) => Ending::GoalAfterFailsafe,
            Phase::Hold(r) => Ending::Hold(r.to_string()),
            p => Ending::Unreadable(format!("daemon phase {p}")),
        },
    };
    Flown {
        ending,
        failsafes,
        restarts,
        wall_s: t0.elapsed().as_secs_f64(),
        summary,
        fc_counts: fcp.counts(),
        gcs_counts: gp.counts(),
        texts: gcs.statustexts(),
    }
}

/// A markdown table row of a flight (the reliability table of `docs/reliability.md`).
pub fn row(s: &Setting, f: &Flown) -> String {
    let (up, down) = f.fc_counts;
    let lost = up.dropped + up.cut + down.dropped + down.cut;
    let seen = up.seen + down.seen;
    let (gu, gd) = f.gcs_counts;
    let g_lost = gu.dropped + gu.cut + gd.dropped + gd.cut;
    let g_seen = gu.seen + gd.seen;
    let (bad_fc, bad_gcs, decisions, reconnects) = f.summary.as_ref().map_or((0, 0, 0, 0), |s| {
        (
            s.fc_stats.rx_bad,
            s.gcs_stats.rx_bad,
            s.decisions.len(),
            s.fc_stats.reconnects,
        )
    });
    format!(
        "| {} | {} | {} | {} | {} | {}/{} | {}/{} | {} | {} / {} | {} | {:.0} |",
        if s.fc_tcp { "TCP" } else { "UDP" },
        s.name,
        f.ending,
        f.failsafes,
        f.restarts,
        lost,
        seen,
        g_lost,
        g_seen,
        decisions,
        bad_fc,
        bad_gcs,
        reconnects,
        f.wall_s
    )
}

/// FC link "TCP": the vehicle's stream through [`FaultProxy::start_tcp`], whose faults act on
/// chunks of 1-64 bytes, so its "datagrams" are those chunks; "FC reconnects" are the daemon's
/// own, after a cut closed its connection (always 0 over UDP, which has none).
pub const TABLE_HEAD: &str = "| FC link | radio (vehicle seconds) | ending | failsafes | starts again | FC datagrams (TCP: chunks) lost | GCS datagrams lost | decisions | bad frames FC / GCS | FC reconnects | wall s | expected? |\n|---|---|---|---|---|---|---|---|---|---|---|---|";

/// Loss, duplicates, jitter and corruption on the vehicle link.
pub fn lossy(drop: f64, duplicate: f64, jitter_s: f64, corrupt: f64) -> Faults {
    Faults {
        drop,
        duplicate,
        jitter_s,
        truncate: corrupt,
        bit_flip: corrupt,
        ..Faults::default()
    }
}

fn check(s: &Setting, f: &Flown) {
    assert_eq!(
        f.ending,
        s.expect,
        "{}: {} (texts {:?})",
        s.name,
        row(s, f),
        f.texts
    );
}

/// The two settings the README's test command flies: a vehicle link with loss, duplicates,
/// jitter and corruption under a ground link far worse, cut mid-flight (the flight goes on:
/// the daemon flies without its ground stations); and the vehicle link cut for longer than
/// the telemetry timeout (failsafe, then resume once it is back, then the goal).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_radio_loss_jitter_corruption_and_an_outage_end_where_the_operator_expects() {
    let settings = [
        Setting {
            name: "FC 10 % loss, 5 % dup, 200 ms jitter, 1 % corrupt; GCS 30 % loss, 10 s cut"
                .into(),
            fc: lossy(0.10, 0.05, 0.2, 0.01),
            gcs: lossy(0.30, 0.05, 0.5, 0.01),
            fc_outage_s: 0.0,
            gcs_outage_s: 10.0,
            fc_tcp: false,
            expect: Ending::Goal,
        },
        Setting {
            name: format!("FC cut 20 s (timeout {:.0} s)", TMO_VEHICLE_S),
            fc: Faults::default(),
            gcs: Faults::default(),
            fc_outage_s: 20.0,
            gcs_outage_s: 0.0,
            fc_tcp: false,
            expect: Ending::GoalAfterFailsafe,
        },
    ];
    for (i, s) in settings.iter().enumerate() {
        let f = fly(s, 17 + i as u64).await;
        eprintln!("{}", row(s, &f));
        check(s, &f);
        // The corrupted datagrams were seen, counted and dropped, never acted on.
        if s.fc.bit_flip > 0.0 {
            let bad = f.summary.as_ref().unwrap().fc_stats.rx_bad;
            assert!(bad > 0, "{}", row(s, &f));
        }
    }
}

/// The vehicle link over TCP through the bad radio: bytes lost, cut short and bit-flipped
/// inside frames (chunks of 1-64 bytes of the stream), from which the daemon's reassembler
/// must resync without acting on a broken frame; then the connection cut for longer than the
/// telemetry timeout (each new connection closed at once meanwhile): the failsafe, the daemon
/// reconnecting on its own with backoff, the operator's resume, the goal.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_radio_tcp_stream_loss_corruption_and_a_cut_connection_end_in_resume_and_goal() {
    let s = Setting {
        name: format!(
            "FC over TCP: 2 % of chunks lost, 1 % cut short, 1 % bit-flipped, 200 ms jitter; \
             cut 10 s (timeout {:.0} s)",
            TMO_VEHICLE_S
        ),
        fc: Faults {
            drop: 0.02,
            truncate: 0.01,
            bit_flip: 0.01,
            jitter_s: 0.2,
            ..Faults::default()
        },
        gcs: Faults::default(),
        fc_outage_s: 10.0,
        gcs_outage_s: 0.0,
        fc_tcp: true,
        expect: Ending::GoalAfterFailsafe,
    };
    let f = fly(&s, 29).await;
    eprintln!("{}", row(&s, &f));
    check(&s, &f);
    let st = f.summary.as_ref().unwrap().fc_stats;
    // Broken frames were counted and skipped; the cut connection was made again, by the daemon.
    assert!(st.rx_bad > 0, "{st:?}");
    assert!(st.drops >= 1 && st.reconnects >= 1, "{st:?}");
    assert_eq!(st.connects, st.reconnects + 1, "{st:?}");
}

/// The settings of the matrix on one vehicle link. Over TCP the same radios, but no
/// reordering (a stream is written in order: a late chunk only delays the rest, which the
/// jitter rows already do) and no ground-link cuts (the ground link is UDP in both halves).
fn matrix(tcp: bool) -> Vec<Setting> {
    let mut settings = Vec::new();
    for drop in [0.0, 0.1, 0.3] {
        for dup in [0.0, 0.05] {
            for jitter in [0.0, 0.2, 0.5] {
                settings.push(Setting {
                    name: format!(
                        "FC+GCS {:.0} % loss, {:.0} % dup, {:.0} ms jitter",
                        drop * 100.0,
                        dup * 100.0,
                        jitter * 1000.0
                    ),
                    fc: lossy(drop, dup, jitter, 0.0),
                    gcs: lossy(drop, dup, jitter, 0.0),
                    fc_outage_s: 0.0,
                    gcs_outage_s: 0.0,
                    fc_tcp: tcp,
                    expect: Ending::Goal,
                });
            }
        }
    }
    for corrupt in [0.01, 0.05, 0.2] {
        settings.push(Setting {
            name: format!(
                "FC+GCS {:.0} % truncated, {:.0} % bit-flipped",
                corrupt * 100.0,
                corrupt * 100.0
            ),
            fc: lossy(0.0, 0.0, 0.0, corrupt),
            gcs: lossy(0.0, 0.0, 0.0, corrupt),
            fc_outage_s: 0.0,
            gcs_outage_s: 0.0,
            fc_tcp: tcp,
            expect: Ending::Goal,
        });
    }
    if !tcp {
        for reorder in [0.1, 0.3] {
            settings.push(Setting {
                name: format!("FC {:.0} % reordered by 300 ms", reorder * 100.0),
                fc: Faults {
                    reorder,
                    reorder_s: 0.3,
                    ..Faults::default()
                },
                gcs: Faults::default(),
                fc_outage_s: 0.0,
                gcs_outage_s: 0.0,
                fc_tcp: false,
                expect: Ending::Goal,
            });
        }
    }
    // Over TCP a cut closes the connection (and every new one while it lasts); the daemon
    // reconnects after 100 ms of wall time, doubling (1.5 s, 4.5 s, ... of vehicle time at
    // 15x), so a cut shorter than the timeout is back before it, as over UDP.
    for cut in [1.0, 2.0, 10.0, 20.0] {
        settings.push(Setting {
            name: format!("FC cut {cut:.0} s (timeout {:.0} s)", TMO_VEHICLE_S),
            fc: Faults::default(),
            gcs: Faults::default(),
            fc_outage_s: cut,
            gcs_outage_s: 0.0,
            fc_tcp: tcp,
            expect: if cut > TMO_VEHICLE_S {
                Ending::GoalAfterFailsafe
            } else {
                Ending::Goal
            },
        });
    }
    if !tcp {
        for cut in [10.0, 60.0] {
            settings.push(Setting {
                name: format!("GCS cut {cut:.0} s"),
                fc: Faults::default(),
                gcs: Faults::default(),
                fc_outage_s: 0.0,
                gcs_outage_s: cut,
                fc_tcp: false,
                expect: Ending::Goal,
            });
        }
    }
    settings
}

/// The whole matrix: `scripts/fault-matrix.sh` (prints the table with whether each ending was
/// the one expected; fails on an ending the operator cannot read). Every setting over UDP,
/// then those of the vehicle link again over TCP. `FAULT_MATRIX_ONLY` picks the rows whose
/// link and name (`"TCP FC cut"`, say) contain it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "the full fault matrix, about 20 minutes: scripts/fault-matrix.sh"]
async fn bad_radio_matrix() {
    let settings: Vec<(u64, Setting)> = (matrix(false).into_iter().enumerate())
        .map(|(i, s)| (1000 + i as u64, s))
        .chain(
            matrix(true)
                .into_iter()
                .enumerate()
                .map(|(i, s)| (2000 + i as u64, s)),
        )
        .collect();
    let only = std::env::var("FAULT_MATRIX_ONLY").ok();
    println!("{TABLE_HEAD}");
    let (mut unreadable, mut unexpected) = (Vec::new(), Vec::new());
    for (seed, s) in &settings {
        let link = if s.fc_tcp { "TCP" } else { "UDP" };
        if only
            .as_deref()
            .is_some_and(|o| !format!("{link} {}", s.name).contains(o))
        {
            continue;
        }
        let f = fly(s, *seed).await;
        if std::env::var_os("FAULT_MATRIX_TRACE").is_some() {
            for d in f.summary.iter().flat_map(|s| &s.decisions) {
                eprintln!("TRACE {d:?}");
            }
            for t in &f.texts {
                eprintln!("TEXT {t}");
            }
        }
        let said = if f.ending == s.expect {
            "yes".to_string()
        } else {
            unexpected.push(format!(
                "{link} {}: expected {}, got {}",
                s.name, s.expect, f.ending
            ));
            format!("no ({})", s.expect)
        };
        println!("{} {said} |", row(s, &f));
        if matches!(f.ending, Ending::Unreadable(_)) {
            unreadable.push(format!(
                "{link} {}: {} (texts {:?})",
                s.name, f.ending, f.texts
            ));
        }
    }
    println!(
        "{} ended otherwise than expected: {unexpected:#?}",
        unexpected.len()
    );
    // A flight at 30 % loss may end elsewhere than the goal (which datagrams are lost depends
    // on timing); every flight must still end in a state the operator reads.
    assert!(unreadable.is_empty(), "{unreadable:#?}");
}
