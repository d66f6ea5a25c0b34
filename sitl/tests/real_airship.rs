//! The bundled 6-DOF airship (not a test double) behind the real MAVLink vehicle, built from
//! the same arguments as the `leeway-sitl` binary, flown by a Rust client over UDP on
//! 127.0.0.1: it boots where the mission says, arms, follows a yaw-rate and height setpoint
//! with the lag of a real hull, and reports the wind it measures.

#[path = "support/client.rs"]
mod client;

use clap::Parser;
use client::{client, command_ack, gcs_heartbeat, wait_for};
use leeway::link::dialect::*;
use leeway::link::messages;
use leeway::link::setpoint::{self, BodySetpoint};
use leeway_sitl::cli::{serve, settings, simulator, SitlArgs};
use std::time::Duration;
use tokio::sync::oneshot;

const MISSION: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../mission/paper-hills.toml");

fn args(extra: &[&str]) -> SitlArgs {
    let mut a = vec![
        "leeway-sitl",
        "--mission",
        MISSION,
        "--start",
        "I",
        "--listen",
        "udpin:127.0.0.1:0",
    ];
    a.extend_from_slice(extra);
    SitlArgs::parse_from(a)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_6dof_airship_turns_holds_height_and_measures_the_wind() {
    let a = args(&["--wind", "uniform:0.4", "--speedup", "40"]);
    let plant = simulator(&a).unwrap();
    let (addr_tx, addr_rx) = oneshot::channel();
    let (stop_tx, stop_rx) = oneshot::channel::<()>();
    let task = tokio::spawn(serve(
        settings(&a).unwrap(),
        plant,
        move |addr| {
            let _ = addr_tx.send(addr);
        },
        async {
            let _ = stop_rx.await;
        },
    ));
    let server = tokio::time::timeout(Duration::from_secs(10), addr_rx)
        .await
        .unwrap()
        .unwrap();
    let gcs = client(server, 255).await;
    gcs.send_to(server, &gcs_heartbeat()).await.unwrap();

    // Boots at start I (95, 5), heading 180°, 5 m above the 5.85 m of ground there: 10.85 m
    // in the mission, which has a site, so the flight controller's local frame is about its
    // EKF origin at the anchor, on the ground there (z is down from that height).
    let origin_alt = {
        use leeway::terrain::HeightMap;
        let m = leeway::mission::load(std::path::Path::new(MISSION)).unwrap();
        m.terrain.height(0.0, 0.0)
    };
    let cruise = 10.85 - origin_alt;
    let pos = wait_for(&gcs, 2000, |m| match m {
        MavMessage::LOCAL_POSITION_NED(p) => Some(p.clone()),
        _ => None,
    })
    .await
    .expect("LOCAL_POSITION_NED");
    assert!(
        (pos.x - 95.0).abs() < 0.5 && (pos.y - 5.0).abs() < 0.5,
        "{pos:?}"
    );
    assert!((-pos.z as f64 - cruise).abs() < 0.3, "height {}", -pos.z);

    let ok = MavResult::MAV_RESULT_ACCEPTED;
    assert_eq!(
        command_ack(&gcs, server, messages::arm((1, 1), true)).await,
        ok
    );
    assert_eq!(
        command_ack(&gcs, server, messages::set_custom_mode((1, 1), 2)).await,
        ok
    );

    // Turn at 0.03 rad/s at 1 m/s airspeed, 5 m over the ground near the start (the
    // terrain rises 0.03 m per metre north; the hull stays within a few metres of x = 95).
    let sp = BodySetpoint {
        surge_mps: 1.0,
        yaw_rate_rad_s: 0.03,
        z_ned_m: -cruise,
    };
    let msg = MavMessage::SET_POSITION_TARGET_LOCAL_NED(setpoint::encode(&sp, 0, 1, 1));
    let (mut yawspeed, mut wind, mut z, mut t) = (Vec::new(), None, 0.0, 0.0);
    gcs.send_to(server, &msg).await.unwrap();
    // Three streams at 10 Hz: 90 s of simulation is about 2700 messages.
    for _ in 0..6000 {
        let m = wait_for(&gcs, 100, |m| match m {
            MavMessage::ATTITUDE(_)
            | MavMessage::WIND_COV(_)
            | MavMessage::LOCAL_POSITION_NED(_) => Some(m.clone()),
            _ => None,
        })
        .await
        .expect("telemetry");
        match m {
            MavMessage::ATTITUDE(a) => {
                t = a.time_boot_ms as f64 / 1000.0;
                yawspeed.push((t, a.yawspeed as f64));
                // A setpoint per attitude report: 10 Hz, as a companion streams them.
                gcs.send_to(server, &msg).await.unwrap();
            }
            MavMessage::WIND_COV(w) => wind = Some((w.wind_x, w.wind_y)),
            MavMessage::LOCAL_POSITION_NED(p) => z = p.z as f64,
            _ => {}
        }
        if t > 90.0 {
            break;
        }
    }
    stop_tx.send(()).unwrap();
    let summary = tokio::time::timeout(Duration::from_secs(10), task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    assert!(summary.sim_time_s > 90.0, "{summary:?}");

    // A real hull lags: early on the rate is still building; late it holds 0.03 rad/s.
    let t0 = yawspeed[0].0;
    let early: Vec<f64> = yawspeed
        .iter()
        .filter(|s| s.0 < t0 + 1.0)
        .map(|s| s.1)
        .collect();
    let late: Vec<f64> = yawspeed
        .iter()
        .filter(|s| s.0 > t0 + 60.0)
        .map(|s| s.1)
        .collect();
    assert!(
        !early.is_empty() && early.iter().all(|r| *r < 0.02),
        "{early:?}"
    );
    assert!(late.len() > 10);
    for r in &late {
        assert!((r - 0.03).abs() < 0.004, "late yaw rate {r} in {late:?}");
    }
    // The measured wind is the uniform 0.4 m/s towards north; the height holds within 1 m.
    let (wx, wy) = wind.expect("WIND_COV");
    assert!((wx - 0.4).abs() < 1e-3 && wy.abs() < 1e-3, "wind {wx} {wy}");
    assert!((-z - cruise).abs() < 1.5, "height {}", -z);
}
