//! The daemon as a MAVLink citizen against the SITL, driven by the tools themselves:
//! `tests/gcs/gcs_citizen.py` (each request as pymavlink sends it as QGroundControl or
//! MAVProxy would: the parameter push, the MAVFTP NAK, unknown and out-of-range commands, the
//! mission edges, ping and timesync, COMMAND_INT start and the vehicle's acks kept off the
//! ground link) and `tests/gcs/gcs_mavproxy.py` (MAVProxy 1.8.75 typed at: `param fetch`,
//! `param set`, `wp clear`, `long 31337`); the daemon as a router between the ground link and
//! the flight controller: `tests/gcs/gcs_routing.py` (unknown message ids both ways, a MAVLink 1
//! station, addressees never seen). Each exchange is bounded (seconds); never skips.

use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::link::MavHeader;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymavlink_and_mavproxy_get_every_request_answered() {
    let sitl = start_sitl("I", 5.0).await;
    let daemon = start_daemon(fly_config(sitl.addr, RawFlyConfig::default())).await;
    let port = daemon.gcs_addr.port().to_string();
    // MAVProxy first: its second run loads 191's parameters from an idle daemon.
    let p = port.clone();
    let mp = tokio::task::spawn_blocking(move || {
        run_script("gcs_mavproxy.py", vec!["--port".into(), p])
    })
    .await
    .unwrap();
    eprintln!("gcs_mavproxy.py: {mp}");
    let v = tokio::task::spawn_blocking(move || {
        run_script("gcs_citizen.py", vec!["--port".into(), port])
    })
    .await
    .unwrap();
    eprintln!("gcs_citizen.py: {v}");
    let summary = daemon.stop().await;
    assert_eq!(summary.dropped.own, 0, "{}", summary.dropped);
    let _ = sitl.stop().await;
}

/// The daemon as a router (`tests/gcs/gcs_routing.py`), with a relay between it and the SITL
/// that records what reaches the vehicle and speaks as the vehicle: frames of a message id no
/// dialect lists go through both ways byte for byte; a MAVLink 1 station (pymavlink's v1.0
/// codec) is answered in MAVLink 1 while a MAVLink 2 one still gets MAVLink 2; what is
/// addressed to a component or a system never seen is not passed on, either way, while what
/// is addressed to a known one is.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_ids_v1_stations_and_unseen_targets_are_routed_by_the_rules() {
    let sitl = start_sitl("I", 5.0).await;
    let relay = std::sync::Arc::new(Relay::start(sitl.addr).await);
    let daemon = start_daemon(fly_config(relay.front, RawFlyConfig::default())).await;
    let port = daemon.gcs_addr.port().to_string();
    let vehicle = |seq| MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    };
    // A frame of id 703710 as a newer flight controller would send it (its checksum is
    // nobody's to check), and the vehicle's acks to the station and to system 42.
    let mut unknown = vec![
        0xFD, 5, 0, 0, 77, 1, 1, 0xDE, 0xBC, 0x0A, 1, 2, 3, 4, 5, 0xEF, 0xBE,
    ];
    let ack = |to: (u8, u8), seq| {
        let m = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_DO_SET_SERVO,
            result: MavResult::MAV_RESULT_FAILED,
            target_system: to.0,
            target_component: to.1,
            ..Default::default()
        });
        leeway::link::frame::encode(vehicle(seq), &m, None)
    };
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let injector = {
        let (relay, stop, frame) = (relay.clone(), stop.clone(), unknown.clone());
        let (to_station, to_42) = (ack((255, 190), 78), ack((42, 1), 79));
        tokio::spawn(async move {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                for f in [&frame, &to_station, &to_42] {
                    relay.inject(f).await;
                }
                tokio::time::sleep(std::time::Duration::from_millis(300)).await;
            }
        })
    };
    let hex: String = unknown.iter().map(|b| format!("{b:02x}")).collect();
    let since = std::time::Instant::now();
    let v = tokio::task::spawn_blocking(move || {
        run_script(
            "gcs_routing.py",
            vec!["--port".into(), port, "--from-vehicle".into(), hex],
        )
    })
    .await
    .unwrap();
    eprintln!("gcs_routing.py: {v}");
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    injector.await.unwrap();
    // The station's frame of the unknown id reached the vehicle as it was sent.
    let sent = v["sent"].as_str().expect("the frame the station sent");
    unknown = (0..sent.len() / 2)
        .map(|i| u8::from_str_radix(&sent[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    let reached = relay.unknown.lock().unwrap().clone();
    assert!(
        reached.contains(&unknown),
        "{sent} not among {reached:02x?}"
    );
    // Addressed to the unseen: nothing; to the seen vehicle: passed.
    let to = |m: &MavMessage, want: (u8, u8)| match m {
        MavMessage::COMMAND_LONG(c) => (c.target_system, c.target_component) == want,
        MavMessage::PARAM_REQUEST_LIST(p) => p.target_system == want.0,
        _ => false,
    };
    assert_eq!(relay.passed_since(since, |m| to(m, (1, 77))), 0);
    assert_eq!(relay.passed_since(since, |m| to(m, (42, 1))), 0);
    let read = |m: &MavMessage| matches!(m, MavMessage::PARAM_REQUEST_READ(p) if (p.target_system, p.target_component) == (1, 1));
    assert!(
        relay.passed_since(since, read) >= 1,
        "PARAM_REQUEST_READ to 1/1 not passed"
    );
    let summary = daemon.stop().await;
    assert_eq!(summary.dropped.own, 0, "{}", summary.dropped);
    let _ = sitl.stop().await;
}
