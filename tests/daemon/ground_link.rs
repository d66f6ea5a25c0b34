//! The ground link under careless or hostile peers, on real sockets on 127.0.0.1: parameter
//! sets out of range (refused, the value echoed, the reason in a `STATUSTEXT`), read-only
//! peers (`gcs_allow`), the peer cap, the per-peer rate limit, and a flood of worst-case
//! datagrams on the ground port during a flight (the setpoint cadence holds).

use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::link::hostile::worst_cases;
use leeway::link::{Link, LinkConfig, UdpLink};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;

pub(crate) fn param_set(name: &str, value: f32) -> MavMessage {
    MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: 1,
        target_component: 191,
        param_id: name.into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}

fn param_read(name: &str) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 191,
        param_id: name.into(),
    })
}

/// The value of a `PARAM_VALUE` of `name`.
fn param_of(m: &MavMessage, name: &str) -> Option<f32> {
    match m {
        MavMessage::PARAM_VALUE(p) if p.param_id.to_str().unwrap_or("") == name => {
            Some(p.param_value)
        }
        _ => None,
    }
}

/// Every value of `name` the station heard, in order.
fn values_of(gcs: &Gcs, name: &str) -> Vec<f32> {
    gcs.seen
        .iter()
        .filter_map(|(_, m)| param_of(m, name))
        .collect()
}

fn is_ack(m: &MavMessage, cmd: MavCmd, result: MavResult, to_system: u8) -> bool {
    matches!(m, MavMessage::COMMAND_ACK(a)
        if a.command == cmd && a.result == result && a.target_system == to_system)
}

fn is_daemon_heartbeat(m: &MavMessage) -> bool {
    matches!(m, MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_ONBOARD_CONTROLLER)
}

/// A daemon whose flight controller never answers (the discard port): its ground link alone.
async fn ground_only(extra: RawFlyConfig) -> Daemon {
    start_daemon(fly_config("127.0.0.1:9".parse().unwrap(), extra)).await
}

/// A ground station of system `sys` on an already bound socket (so its address can be put in
/// the allow-list before it speaks).
async fn station_on(sock: UdpSocket, daemon: SocketAddr, sys: u8) -> Gcs {
    let link = Link::Udp(UdpLink::from_socket(
        sock,
        Some(daemon),
        LinkConfig::new(sys, 190),
    ));
    link.broadcast(&gcs_heartbeat()).await;
    Gcs {
        link,
        seen: Vec::new(),
        logged: Vec::new(),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn out_of_range_parameter_sets_are_refused_with_the_echo_and_the_reason() {
    let daemon = ground_only(RawFlyConfig::default()).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    // A new peer of an unsigned link is told the link is open.
    assert!(
        gcs.until(20.0, |m| is_text(
            m,
            "ground link unsigned: anyone may command"
        ))
        .await,
        "{:?}",
        gcs.statustexts()
    );
    for (name, value, text, current) in [
        (
            "LW_TLM_TMO",
            3.4e38,
            "LW_TLM_TMO 3.4e38 refused: range 0.2..5 s",
            2.0,
        ),
        (
            "LW_SP_HZ",
            1e-45,
            "LW_SP_HZ 1e-45 refused: range 2..50 Hz",
            10.0,
        ),
        (
            "LW_SP_HZ",
            51.0,
            "LW_SP_HZ 51 refused: range 2..50 Hz",
            10.0,
        ),
        (
            "LW_RULE",
            0.5,
            "LW_RULE 0.5 refused: range 0..1 integer",
            0.0,
        ),
    ] {
        let before = values_of(&gcs, name).len();
        gcs.send(&param_set(name, value)).await;
        // The echo goes out before the reason.
        assert!(
            gcs.until(10.0, |m| is_text(m, text)).await,
            "{name}: {:?}",
            gcs.statustexts()
        );
        assert_eq!(values_of(&gcs, name)[before..], [current], "{name}");
    }
    // A value in range is taken, and read back.
    gcs.send(&param_set("LW_TLM_TMO", 3.0)).await;
    assert!(
        gcs.until(10.0, |m| param_of(m, "LW_TLM_TMO") == Some(3.0))
            .await
    );
    gcs.send(&param_read("LW_TLM_TMO")).await;
    let n = values_of(&gcs, "LW_TLM_TMO").len();
    assert!(
        gcs.until(10.0, |m| param_of(m, "LW_TLM_TMO").is_some())
            .await
    );
    assert_eq!(values_of(&gcs, "LW_TLM_TMO")[n..], [3.0]);
    daemon.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn peers_outside_the_allow_list_are_read_only() {
    // The allowed station's socket is bound first, so its address can go in the config.
    let allowed_sock = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let allowed_addr = allowed_sock.local_addr().unwrap();
    let daemon = ground_only(RawFlyConfig {
        gcs_allow: Some(vec![allowed_addr.to_string()]),
        ..Default::default()
    })
    .await;
    let mut reader = Gcs::open(daemon.gcs_addr).await; // system 255, not allowed
    let mut writer = station_on(allowed_sock, daemon.gcs_addr, 254).await;
    assert!(
        reader
            .until(20.0, |m| is_text(
                m,
                "ground link unsigned: allow-list only"
            ))
            .await
    );
    // The read-only peer's MISSION_START, and its ARM to the flight controller: denied.
    for (cmd, id) in [
        (start_cmd(), MavCmd::MAV_CMD_MISSION_START),
        (
            leeway::link::messages::arm((1, 1), true),
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        ),
    ] {
        reader.send(&cmd).await;
        assert!(
            reader
                .until(10.0, |m| is_ack(m, id, MavResult::MAV_RESULT_DENIED, 255))
                .await,
            "{id:?}"
        );
    }
    // Its PARAM_SET: refused, the current value echoed, the reason said.
    reader.send(&param_set("LW_SP_HZ", 5.0)).await;
    assert!(
        reader
            .until(10.0, |m| is_text(m, "LW_SP_HZ refused: peer is read-only"))
            .await,
        "{:?}",
        reader.statustexts()
    );
    assert_eq!(values_of(&reader, "LW_SP_HZ"), [10.0]);
    // It may still read.
    reader.send(&param_read("LW_RULE")).await;
    assert!(
        reader
            .until(10.0, |m| param_of(m, "LW_RULE") == Some(0.0))
            .await
    );
    // The allowed station sets and commands (no flight controller: start is not possible now,
    // but it is not denied).
    writer.send(&param_set("LW_SP_HZ", 5.0)).await;
    assert!(
        writer
            .until(10.0, |m| param_of(m, "LW_SP_HZ") == Some(5.0))
            .await
    );
    writer.send(&start_cmd()).await;
    assert!(
        writer
            .until(10.0, |m| matches!(m, MavMessage::COMMAND_ACK(a)
                if a.command == MavCmd::MAV_CMD_MISSION_START && a.target_system == 254))
            .await
    );
    let ack = writer.seen.iter().rev().find_map(|(_, m)| match m {
        MavMessage::COMMAND_ACK(a) if a.target_system == 254 => Some(a.result),
        _ => None,
    });
    assert_ne!(ack, Some(MavResult::MAV_RESULT_DENIED));
    daemon.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_peer_table_refuses_newcomers_and_keeps_its_peers() {
    let daemon = ground_only(RawFlyConfig {
        gcs_max_peers: Some(4),
        ..Default::default()
    })
    .await;
    let mut stations = Vec::new();
    for _ in 0..4 {
        let mut g = Gcs::open(daemon.gcs_addr).await;
        assert!(g.until(20.0, |m| is_text(m, "ground link unsigned")).await);
        stations.push(g);
    }
    // 30 newcomers, one heartbeat each.
    let encoder = UdpLink::from_socket(
        UdpSocket::bind("127.0.0.1:0").await.unwrap(),
        None,
        LinkConfig::new(200, 190),
    );
    let hb = encoder.encode(&gcs_heartbeat());
    let mut newcomers = Vec::new();
    for _ in 0..30 {
        let s = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        s.send_to(&hb, daemon.gcs_addr).await.unwrap();
        newcomers.push(s);
    }
    // One socket's datagrams are taken in order: once a station's request sent after the
    // newcomers is answered, and a daemon heartbeat has gone out after that, every newcomer was
    // refused and left out of a broadcast.
    stations[0].send(&param_read("LW_RULE")).await;
    assert!(
        stations[0]
            .until(10.0, |m| param_of(m, "LW_RULE").is_some())
            .await
    );
    assert!(stations[0].until(10.0, is_daemon_heartbeat).await);
    let mut buf = [0u8; 2048];
    for s in &newcomers {
        let r = s.try_recv_from(&mut buf);
        assert!(
            matches!(&r, Err(e) if e.kind() == std::io::ErrorKind::WouldBlock),
            "a refused newcomer heard {r:?}"
        );
    }
    // The peers kept their places.
    for g in stations.iter_mut() {
        g.send(&param_read("LW_TLM_TMO")).await;
        assert!(g.until(10.0, |m| param_of(m, "LW_TLM_TMO").is_some()).await);
    }
    let s = daemon.stop().await;
    assert_eq!(s.gcs_stats.peers_refused, 30, "{:?}", s.gcs_stats);
    let line = leeway::daemon::stats_line("gcs", &s.gcs_stats);
    assert!(line.contains("30 refused"), "{line}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_over_a_peers_rate_are_dropped_and_counted() {
    let daemon = ground_only(RawFlyConfig {
        gcs_peer_rate: Some(5),
        ..Default::default()
    })
    .await;
    let mut flooder = Gcs::open(daemon.gcs_addr).await;
    assert!(
        flooder
            .until(20.0, |m| is_text(m, "ground link unsigned"))
            .await
    );
    let admitted = Instant::now();
    // 200 requests at once: the bucket holds 10 (twice the rate) and earns 5 a second.
    for _ in 0..200 {
        flooder.send(&param_read("LW_RULE")).await;
    }
    let mut other = Gcs::open(daemon.gcs_addr).await;
    other.send(&param_read("LW_TLM_TMO")).await;
    assert!(
        other
            .until(10.0, |m| param_of(m, "LW_TLM_TMO").is_some())
            .await
    );
    let elapsed = admitted.elapsed().as_secs_f64();
    let s = daemon.stop().await;
    let allowed = 10.0 + 5.0 * elapsed.ceil() + 1.0;
    let limited = s.gcs_stats.rx_rate_limited as f64;
    assert!(
        limited >= 201.0 - allowed && limited <= 200.0,
        "{limited} frames over the rate in {elapsed:.2} s: {:?}",
        s.gcs_stats
    );
    // The other station was not limited by the flooder's excess: its one request was answered.
    let answers = values_of(&other, "LW_RULE").len();
    assert!(answers as f64 <= allowed, "{answers} answers to the flood");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_flood_of_worst_case_datagrams_does_not_break_the_setpoint_cadence() {
    // 5x: a telemetry period (100 ms of vehicle time) is 20 ms of wall time, so a setpoint
    // interval over 150 ms says the daemon's receive path stalled, not that a loaded machine
    // was slow to schedule it (the crowded 15x flight leaves it under 7 ms). A flight of
    // about 400 s of vehicle time takes 80 s.
    let sitl = start_sitl("I", 5.0).await;
    let daemon = start_daemon(fly_config(sitl.addr, RawFlyConfig::default())).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    assert!(
        gcs.until(30.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
            .await
    );
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    let stop = Arc::new(AtomicBool::new(false));
    let flood = {
        let (to, stop) = (daemon.gcs_addr, stop.clone());
        tokio::spawn(async move {
            let sock = UdpSocket::bind("127.0.0.1:0").await.unwrap();
            // The largest datagram of each of the parser's worst cases (the 0xFE one took
            // 43 ms before the scan was bounded).
            let data: Vec<Vec<u8>> = worst_cases(65_507).into_iter().map(|(_, d)| d).collect();
            let started = Instant::now();
            let mut tick = tokio::time::interval(Duration::from_millis(10));
            let mut sent = 0u64;
            // 100 datagrams (6.5 MB) a second, at most 20 000 of them and 200 s.
            while sent < 20_000
                && started.elapsed() < Duration::from_secs(200)
                && !stop.load(Ordering::Relaxed)
            {
                tick.tick().await;
                if sock
                    .send_to(&data[sent as usize % data.len()], to)
                    .await
                    .is_ok()
                {
                    sent += 1;
                }
            }
            sent
        })
    };
    // In flight, the rule cannot change.
    gcs.send(&param_set("LW_RULE", 1.0)).await;
    assert!(
        gcs.until(10.0, |m| is_text(m, "LW_RULE refused: not while flying"))
            .await,
        "{:?}",
        gcs.statustexts()
    );
    assert_eq!(values_of(&gcs, "LW_RULE"), [0.0]);
    let ended = gcs
        .until(200.0, |m| {
            is_text(m, "goal reached") || is_text(m, "hold:") || is_text(m, "CRASH")
        })
        .await;
    stop.store(true, Ordering::Relaxed);
    let sent = tokio::time::timeout(Duration::from_secs(10), flood)
        .await
        .expect("flood stops")
        .unwrap();
    let summary = daemon.stop().await;
    let sitl_summary = sitl.stop().await;
    let texts = gcs.statustexts();
    assert!(ended, "{texts:?}");
    assert_eq!(
        summary.phase,
        leeway::pilot::phase::Phase::Hold(leeway::pilot::phase::HoldReason::GoalReached),
        "{texts:?}"
    );
    let stamps = &summary.setpoint_stamps_ms;
    let worst = stamps.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    eprintln!(
        "flood: {sent} datagrams ({:.0} MB) over {:.0} s of flight; {} setpoints, worst interval {worst} ms; {} telemetry superseded; gcs {:?}",
        sent as f64 * 65_507.0 / 1e6,
        sitl_summary.sim_time_s,
        stamps.len(),
        summary.telemetry_superseded,
        summary.gcs_stats
    );
    assert!(sent >= 1000, "only {sent} datagrams sent");
    // The kernel drops what the socket buffer (a few such datagrams) cannot hold meanwhile.
    assert!(
        summary.gcs_stats.rx_bad >= sent / 4,
        "{:?}",
        summary.gcs_stats
    );
    assert!(stamps.len() > 1000, "{}", stamps.len());
    // No interval over 150 ms that the daemon caused. A late interval is the daemon's when the
    // vehicle's telemetry stamped a setpoint period (100 ms at the default 10 Hz) or more
    // after its start, and before its end, reached the ground station (so the daemon had it,
    // and forwarded it, with a setpoint due, yet set no point). Telemetry stamped less than a
    // period after the last setpoint is no occasion for one (at the flight's start the
    // vehicle's streams may still run at their slower defaults: a position at 20 ms, an
    // attitude at 110 ms, a position at 210 ms). Those are excused only where the daemon's own counter
    // says its control loop was not scheduled before the next telemetry came (one missed
    // period, 200 ms). An interval with no telemetry inside is the vehicle's clock jumping (the
    // in-process SITL shares this 2-core machine with the flood). In all, at most 1 % late.
    let vehicle_stamps: Vec<u32> = gcs
        .seen
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::LOCAL_POSITION_NED(p) => Some(p.time_boot_ms),
            MavMessage::ATTITUDE(a) => Some(a.time_boot_ms),
            _ => None,
        })
        .collect();
    let late: Vec<(u32, u32)> = stamps
        .windows(2)
        .filter(|w| w[1] - w[0] > 150)
        .map(|w| (w[0], w[1]))
        .collect();
    let daemons: Vec<u32> = late
        .iter()
        .filter(|(a, b)| vehicle_stamps.iter().any(|&t| t >= a + 100 && t < *b))
        .map(|(a, b)| b - a)
        .collect();
    assert!(
        daemons.len() as u64 <= summary.telemetry_superseded
            && daemons.iter().all(|&d| d <= 200)
            && late.len() * 100 <= stamps.len(),
        "intervals over 150 ms: {late:?}, of them with telemetry inside: {daemons:?}; {} telemetry superseded",
        summary.telemetry_superseded
    );
}
