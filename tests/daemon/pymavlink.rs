//! The pymavlink ground stations (`tests/gcs/*.py`, in the venv `tests/pyenv.sh` builds):
//! `gcs_daemon.py` on a signed ground link (both heartbeats, parameters, an unsigned command
//! refused, a signed MISSION_START, the decisions and "goal reached"); `gcs_pilot.py` taking
//! the vehicle over through the daemon (LOITER on the routed link: the daemon lets go for
//! good, and a resume flies again). Never skips: if the venv cannot be built, the test fails
//! and says why.

use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::pilot::phase::{HoldReason, Phase};
use std::time::{Duration, Instant};

fn run_gcs(args: Vec<String>) -> serde_json::Value {
    run_script("gcs_daemon.py", args)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymavlink_ground_station_on_a_signed_link() {
    let py = python();
    assert!(py.exists(), "{}", py.display());
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("key.hex");
    std::fs::write(&key, format!("{}\n", "5a".repeat(32))).unwrap();
    // A key others may read is refused: the owner's alone.
    std::fs::set_permissions(&key, std::os::unix::fs::PermissionsExt::from_mode(0o600)).unwrap();
    let sitl = start_sitl("I", 25.0).await;
    let cfg = fly_config(
        sitl.addr,
        RawFlyConfig {
            signing_key: Some(key.clone()),
            ..Default::default()
        },
    );
    let daemon = start_daemon(cfg).await;
    let port = daemon.gcs_addr.port();
    // A ground station with the WRONG key: its signed start is refused and counted.
    let mut wrong = leeway::link::LinkConfig::new(250, 190);
    wrong.signing = Some(leeway::link::Signing::new([0x33; 32], 0));
    let out: leeway::link::Address = format!("udpout:{}", daemon.gcs_addr).parse().unwrap();
    let rogue = leeway::link::UdpLink::open(&out, wrong).await.unwrap();
    rogue
        .send_to(
            daemon.gcs_addr,
            &leeway::link::messages::command_long(
                (1, 191),
                leeway::link::dialect::MavCmd::MAV_CMD_MISSION_START,
                [0.0; 7],
            ),
        )
        .await
        .unwrap();
    let v = tokio::task::spawn_blocking(move || {
        run_gcs(vec![
            "fly".into(),
            "--port".into(),
            port.to_string(),
            "--key-file".into(),
            key.to_str().unwrap().into(),
        ])
    })
    .await
    .unwrap();
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    assert_eq!(v["vehicle_component"], 1, "{v}");
    assert_eq!(v["params"]["LW_SP_HZ"], 10.0, "{v}");
    assert_eq!(summary.phase, Phase::Hold(HoldReason::GoalReached));
    assert_eq!(
        v["decisions"].as_u64().unwrap() as usize,
        summary.decisions.len(),
        "{v}"
    );
    assert!(
        summary.gcs_stats.rx_unsigned >= 2,
        "{:?}",
        summary.gcs_stats
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymavlink_pilot_takes_over_on_the_routed_link_and_the_daemon_lets_go() {
    use leeway::link::dialect::{MavCmd, MavMessage};
    let py = python();
    assert!(py.exists(), "{}", py.display());
    let sitl = start_sitl("I", 20.0).await;
    let relay = Relay::start(sitl.addr).await;
    let daemon = start_daemon(fly_config(relay.front, RawFlyConfig::default())).await;
    let port = daemon.gcs_addr.port();
    let t0 = Instant::now();
    let v = tokio::task::spawn_blocking(move || {
        run_script(
            "gcs_pilot.py",
            vec!["takeover".into(), "--port".into(), port.to_string()],
        )
    })
    .await
    .unwrap();
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    assert_eq!(summary.phase, Phase::Flying, "{v}");
    // At the relay: the station's LOITER went through the daemon to the vehicle...
    let mode = |n: f32| {
        move |m: &MavMessage| {
            matches!(m, MavMessage::COMMAND_LONG(c)
                if c.command == MavCmd::MAV_CMD_DO_SET_MODE && c.param2 == n)
        }
    };
    let loiter = relay
        .first_passed(t0, |h, m| h.system_id == 255 && mode(3.0)(m))
        .expect("the station's LOITER forwarded");
    // ...the daemon's next mode command is the resume's guided, 60 s of vehicle time later...
    let resumed = relay
        .first_passed(loiter, |h, m| h.component_id == 191 && mode(2.0)(m))
        .expect("guided again after the resume");
    assert!(
        resumed - loiter >= Duration::from_secs(2),
        "{:?}",
        resumed - loiter
    );
    // ...and between them (after 1 s of wall time, 20 s of vehicle time, for the daemon to
    // hear the mode) it sent the vehicle no setpoint and no command.
    let quiet = loiter + Duration::from_secs(1);
    let setpoints = relay.daemon_sent(quiet, Some(resumed), |m| {
        matches!(m, MavMessage::SET_POSITION_TARGET_LOCAL_NED(_))
    });
    let commands = relay.daemon_sent(loiter, Some(resumed), |m| {
        matches!(m, MavMessage::COMMAND_LONG(_))
    });
    assert_eq!((setpoints, commands), (0, 0), "{v}");
    assert_eq!(
        relay.daemon_sent(resumed, None, mode(2.0)),
        1,
        "guided once"
    );
    assert!(
        relay.daemon_sent(resumed, None, |m| matches!(
            m,
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(_)
        )) > 0
    );
}

/// Each operator's path to a new destination, byte for byte as the tool sends it to the
/// VEHICLE (`tests/gcs/gcs_goto.py`: MAVProxy's `wp load` to component 0, QGroundControl's
/// upload and "Go to location" to component 1), against `leeway fly` and the SITL mid-flight:
/// the daemon answers as the vehicle, the plan changes to the point (its resume record and
/// `lw_goal_*`), and the new plan decides at once, mid-action (before the 20 s decision
/// period of the action flown ends), not at the next decision instant.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn operators_destinations_addressed_to_the_vehicle_are_flown_at_once() {
    use crate::replan::{private_policy, with_policy, NEW_GOAL};
    let py = python();
    assert!(py.exists(), "{}", py.display());
    for tool in ["mavproxy-wp", "qgc-upload", "qgc-goto"] {
        let (_dir, policy) = private_policy();
        // The paper mission as shipped, on the Earth by its site: latitudes and longitudes
        // place points.
        let site = mission().site.expect("the paper mission has a site");
        let (lat, lon) = site.to_geodetic(NEW_GOAL);
        let sitl = start_sitl("I", 5.0).await;
        let daemon = start_daemon(fly_config(sitl.addr, with_policy(&policy))).await;
        let port = daemon.gcs_addr.port();
        let args: Vec<String> = [
            "--port".to_string(),
            port.to_string(),
            "--tool".into(),
            tool.into(),
            "--lat".into(),
            format!("{lat:.7}"),
            "--lon".into(),
            format!("{lon:.7}"),
        ]
        .into();
        let v = tokio::task::spawn_blocking(move || run_script("gcs_goto.py", args))
            .await
            .unwrap();
        let summary = daemon.stop().await;
        let _ = sitl.stop().await;
        eprintln!("{tool}: {v}");
        let goal = [
            v["goal"][0].as_f64().unwrap(),
            v["goal"][1].as_f64().unwrap(),
        ];
        assert!(
            (goal[0] - NEW_GOAL[0]).abs() < 0.05 && (goal[1] - NEW_GOAL[1]).abs() < 0.05,
            "{tool}: {v}"
        );
        let record = leeway::daemon::resume::record_path(&policy);
        let r = leeway::daemon::resume::decode(&std::fs::read_to_string(&record).unwrap()).unwrap();
        assert!(
            (r.destination[0] - NEW_GOAL[0]).abs() < 0.05,
            "{tool}: {r:?}"
        );
        // The new plan's first decision, and the one before it: less than a period apart.
        let at = v["t_first_decision_ms"].as_f64().unwrap() / 1000.0;
        let times: Vec<f64> = summary.decisions.iter().map(|d| d.time_s).collect();
        let i = times
            .iter()
            .position(|t| (t - at).abs() < 1e-3)
            .unwrap_or_else(|| panic!("{tool}: decision at {at} s not in {times:?}"));
        assert!(i > 0, "{tool}: {times:?}");
        let period = mission().vehicle.period_s;
        assert!(
            times[i] - times[i - 1] < period - 1.0,
            "{tool}: decided at the period, not at once: {times:?}"
        );
    }
}

/// While the daemon does not fly (no start: the pilot's vehicle, or the FC's own mission), a
/// mission upload and a reposition addressed to the vehicle go on to it unchanged, and the
/// daemon answers neither.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn destinations_to_the_vehicle_go_on_to_it_while_the_daemon_does_not_fly() {
    use leeway::link::dialect::*;
    let sitl = start_sitl("I", 20.0).await;
    let relay = Relay::start(sitl.addr).await;
    let daemon = start_daemon(fly_config(relay.front, RawFlyConfig::default())).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    let t0 = Instant::now();
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 2,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    let goto = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        param1: -1.0,
        param2: 1.0,
        param4: f32::NAN,
        x: 350_000_000,
        y: 1_360_000_000,
        z: 40.0,
        ..Default::default()
    });
    gcs.send(&count).await;
    gcs.send(&goto).await;
    for want in [&count, &goto] {
        let went = eventually_async(Duration::from_secs(10), Duration::from_millis(50), || {
            relay.first_passed(t0, |h, m| {
                h.system_id == 255 && format!("{m:?}") == format!("{want:?}")
            })
        })
        .await;
        assert!(went.is_some(), "went on to the vehicle unchanged: {want:?}");
    }
    let answered = gcs
        .until(2.0, |m| match m {
            MavMessage::MISSION_REQUEST_INT(_) => true,
            MavMessage::COMMAND_ACK(a) => a.command == MavCmd::MAV_CMD_DO_REPOSITION,
            _ => false,
        })
        .await;
    let ours = gcs
        .seen
        .iter()
        .any(|(h, m)| h.component_id == 191 && matches!(m, MavMessage::MISSION_REQUEST_INT(_)));
    assert!(
        !ours,
        "the daemon answered the FC's upload (answered at all: {answered})"
    );
    daemon.stop().await;
    let _ = sitl.stop().await;
}
