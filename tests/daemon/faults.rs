//! Faults: the vehicle falls silent mid-flight (failsafe, then recovery on the ground
//! station's resume), garbage and truncated frames on both links, bad policies.

use crate::support::*;
use leeway::daemon::{RawFlyConfig, StartError};
use leeway::link::dialect::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A valid frame cut short, a bad checksum and plain junk.
fn garbage(link_frame: &[u8]) -> Vec<Vec<u8>> {
    let mut bad_crc = link_frame.to_vec();
    let n = bad_crc.len();
    bad_crc[n - 1] ^= 0xff;
    vec![
        link_frame[..link_frame.len() / 2].to_vec(),
        bad_crc,
        b"\xfd\xfd\xfe\x00 not mavlink at all \xff\xff".to_vec(),
        vec![0xfd],
    ]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silent_vehicle_failsafe_then_resume_and_garbage_on_both_links() {
    // 30x: the vehicle stays silent for a while of wall time, drifting in hold meanwhile,
    // and at 60x on a loaded machine that can take it out of the area.
    let sitl = start_sitl("II", 30.0).await;
    let relay = Relay::start(sitl.addr).await;
    let cfg = fly_config(
        relay.front,
        RawFlyConfig {
            telemetry_timeout: Some(1.0),
            ..Default::default()
        },
    );
    let daemon = start_daemon(cfg).await;
    let mut gcs = Gcs::open_with_vehicle(daemon.gcs_addr).await;
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    // Fly two decisions, then inject garbage on both links.
    let mut decisions = 0;
    assert!(
        gcs.until(30.0, |m| {
            if matches!(m, MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().unwrap_or("").starts_with("lw_action")) {
                decisions += 1;
            }
            decisions >= 2
        })
        .await
    );
    let frame = gcs.link.encode(&gcs_heartbeat());
    let junk = garbage(&frame);
    let raw = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
    for j in &junk {
        relay.inject(j).await;
        raw.send_to(j, daemon.gcs_addr).await.unwrap();
    }
    // The vehicle falls silent: failsafe.
    relay.cut.store(true, Ordering::Relaxed);
    assert!(
        gcs.until(10.0, |m| is_text(m, "failsafe")).await,
        "no failsafe: {:?}",
        gcs.statustexts()
    );
    // Resume is refused while telemetry is stale.
    gcs.send(&resume_cmd()).await;
    assert!(
        gcs.until(5.0, |m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_DO_PAUSE_CONTINUE && a.result == MavResult::MAV_RESULT_TEMPORARILY_REJECTED))
            .await
    );
    tokio::time::sleep(Duration::from_millis(500)).await;
    relay.cut.store(false, Ordering::Relaxed);
    let summary = resume_and_finish_at_goal(&mut gcs, daemon, sitl).await;
    // Garbage was counted on both links, never acted on.
    assert!(summary.fc_stats.rx_bad >= 3, "{:?}", summary.fc_stats);
    assert!(summary.gcs_stats.rx_bad >= 3, "{:?}", summary.gcs_stats);
}

fn config_with_policy(policy: &std::path::Path) -> leeway::daemon::FlyConfig {
    fly_config(
        "127.0.0.1:9".parse().unwrap(),
        RawFlyConfig {
            policy: Some(policy.to_path_buf()),
            ..Default::default()
        },
    )
}

#[test]
fn corrupt_or_foreign_policies_refuse_to_start() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(policy_path()).unwrap();
    let corrupt = dir.path().join("corrupt.policy");
    let n = bytes.len();
    bytes[n / 2] ^= 0x55;
    std::fs::write(&corrupt, &bytes).unwrap();
    let e = leeway::daemon::load(&config_with_policy(&corrupt)).unwrap_err();
    assert!(matches!(e, StartError::Policy { .. }), "{e}");
    assert!(e.to_string().contains("corrupt.policy"), "{e}");

    // A policy of another mission (the digest differs).
    let text = std::fs::read_to_string(mission_path())
        .unwrap()
        .replace("v_x0 = 1.0", "v_x0 = 1.2");
    let other_path = dir.path().join("other.toml");
    std::fs::write(&other_path, text).unwrap();
    assert_ne!(
        leeway::mission::load(&other_path)
            .unwrap()
            .canonical_digest(),
        mission().canonical_digest()
    );
    let mut cfg = config_with_policy(policy_path());
    cfg.mission = other_path.clone();
    let e = leeway::daemon::load(&cfg).unwrap_err().to_string();
    assert!(e.contains("another mission"), "{e}");

    // The binary refuses with a non-zero exit and the reason.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_leeway"))
        .args(["fly", "--mission"])
        .arg(mission_path())
        .arg("--policy")
        .arg(&corrupt)
        .args(["--fc", "udpout:127.0.0.1:9", "--gcs", "udpin:127.0.0.1:0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("refusing to fly") && err.contains("corrupt.policy"),
        "{err}"
    );

    // An invalid config file: exit 2, the unknown key named.
    let conf = dir.path().join("leeway.toml");
    std::fs::write(&conf, "setpoint_rate = 5\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_leeway"))
        .args(["fly", "--config"])
        .arg(&conf)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("setpoint_rate"), "{err}");
}

/// A `LOCAL_POSITION_NED` as the vehicle (system 1, component 1) would send it.
fn vehicle_position(time_boot_ms: u32, x: f32) -> Vec<u8> {
    let msg = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms,
        x,
        y: 5.0,
        z: -20.0,
        ..Default::default()
    });
    let header = leeway::link::MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    leeway::link::frame::encode(header, &msg, None)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_vehicle_that_restarts_or_loses_its_position_is_stood_down_and_told() {
    // At 5x, not 20x: on a loaded machine a 20x SITL answered the arming requests too late
    // for their three tries (2 s of vehicle time apart: 0.1 s of wall time) in CI-like runs.
    // The reports injected below are a fake FC's, in its local frame: the mission without
    // its site.
    let sitl = start_local_sitl("II", 5.0).await;
    let relay = Relay::start(sitl.addr).await;
    let daemon = start_daemon(local_fly_config(relay.front)).await;
    let mut gcs = Gcs::open_with_vehicle(daemon.gcs_addr).await;
    let is_decision = |m: &MavMessage| matches!(m, MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().unwrap_or("").starts_with("lw_action"));
    let is_setpoint = |m: &MavMessage| matches!(m, MavMessage::SET_POSITION_TARGET_LOCAL_NED(_));
    let is_command = |m: &MavMessage| matches!(m, MavMessage::COMMAND_LONG(_));
    // Each fault is a few reports in a row (200 ms) with the relay cut, as a real one is: a
    // restarted FC's clock stays new, a lost estimator keeps saying NaN. A single injected
    // report would be a coin toss under load, since the SITL's next genuine report (5 ms later
    // at 20x) replaces it in the daemon's latest-state `watch` before the control loop looks.
    for (round, (first_ms, x, text)) in [
        // The flight controller restarts: its clock starts again near zero.
        (Some(400), 95.0, "vehicle restarted"),
        // Its estimator loses the position: NaN, on the vehicle's own clock.
        (None, f32::NAN, "position unknown"),
    ]
    .into_iter()
    .enumerate()
    {
        let (go, id) = if round == 0 {
            (start_cmd(), MavCmd::MAV_CMD_MISSION_START)
        } else {
            (resume_cmd(), MavCmd::MAV_CMD_DO_PAUSE_CONTINUE)
        };
        assert!(
            command(&mut gcs, &go, id).await,
            "round {round}: not accepted"
        );
        assert!(
            gcs.until(30.0, is_decision).await,
            "round {round}: no decision: {:?}",
            gcs.statustexts()
        );
        // Stamp the NaN reports with the vehicle's own clock, so only the NaN is wrong.
        assert!(
            gcs.until(5.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
                .await
        );
        let now_ms = gcs
            .seen
            .iter()
            .rev()
            .find_map(|(_, m)| match m {
                MavMessage::LOCAL_POSITION_NED(p) => Some(p.time_boot_ms),
                _ => None,
            })
            .unwrap();
        let first_ms = first_ms.unwrap_or(now_ms + 50);
        let injected = std::time::Instant::now();
        // The fault lasts until the daemon has said so (as a restarted FC's new clock or a
        // lost estimator's NaN does), bounded at 10 s: a control loop starved for a few
        // hundred ms on a loaded machine still sees it, which a fixed burst did not (CI).
        let told_flag = AtomicBool::new(false);
        relay.cut.store(true, Ordering::Relaxed);
        let inject = async {
            for k in 0..250u32 {
                if told_flag.load(Ordering::Relaxed) {
                    break;
                }
                relay.inject(&vehicle_position(first_ms + 40 * k, x)).await;
                tokio::time::sleep(Duration::from_millis(40)).await;
            }
        };
        let listen = gcs.until(10.0, |m| {
            let hit = is_text(m, text);
            if hit {
                told_flag.store(true, Ordering::Relaxed);
            }
            hit
        });
        let ((), was_told) = tokio::join!(inject, listen);
        relay.cut.store(false, Ordering::Relaxed);
        assert!(
            was_told,
            "round {round}: no `{text}`: {:?}",
            gcs.statustexts()
        );
        let told = std::time::Instant::now();
        // Stood down: no mode command at all, and the setpoints stop (give the daemon a
        // moment of margin for any setpoint already queued when it was told).
        let quiet = told + Duration::from_millis(300);
        // Listen a while (bounded) for anything the daemon still sends the vehicle.
        gcs.until(1.5, |_| false).await;
        assert_eq!(
            relay.daemon_sent(injected, None, is_command),
            0,
            "round {round}: a command after standing down"
        );
        assert_eq!(
            relay.daemon_sent(quiet, None, is_setpoint),
            0,
            "round {round}: setpoints after standing down"
        );
    }
    daemon.stop().await;
    sitl.stop().await;
}
