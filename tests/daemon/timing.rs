//! The daemon's own timing counter, against a fake flight controller on 127.0.0.1: a
//! position superseded by the next before the control loop took it up is counted
//! (`Summary::telemetry_superseded`), so a setpoint gap can be told from a daemon bug.

use crate::support::*;
use leeway::link::dialect::*;
use leeway::link::{frame, LinkConfig, MavHeader, UdpLink};
use std::time::Duration;

fn position(ms: u32) -> Vec<u8> {
    let h = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    let m = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: ms,
        x: 90.0,
        y: 5.0,
        z: -10.0,
        ..Default::default()
    });
    frame::encode(h, &m, None)
}

// One thread: the daemon's receiver folds a whole datagram before its control loop can run.
#[tokio::test(flavor = "current_thread")]
async fn positions_superseded_before_the_control_loop_runs_are_counted() {
    let fc = UdpLink::open(&"udpin:127.0.0.1:0".parse().unwrap(), LinkConfig::new(1, 1))
        .await
        .unwrap();
    // A fake FC with no EKF origin: the paper mission in its local frame (no site).
    let daemon = start_daemon(local_fly_config(fc.local_addr().unwrap())).await;
    // The daemon's first heartbeat tells us where it is.
    let peer = tokio::time::timeout(Duration::from_secs(20), fc.recv())
        .await
        .expect("the daemon's heartbeat")
        .unwrap()
        .from;
    // Three instants in one datagram: the first two are superseded.
    let burst: Vec<u8> = [1000, 1100, 1200]
        .iter()
        .flat_map(|&t| position(t))
        .collect();
    fc.send_frame_to(peer, &burst).await.unwrap();
    received(&daemon, 3).await;
    // Then one instant per datagram, each sent once the daemon has read the one before: on
    // one thread its control loop, woken by that read, runs before the next read. None
    // superseded.
    for (t, n) in [(1300, 4), (1400, 5), (1500, 6)] {
        fc.send_frame_to(peer, &position(t)).await.unwrap();
        received(&daemon, n).await;
    }
    let s = daemon.stop().await;
    assert_eq!(s.fc_stats.rx_frames, 6, "{:?}", s.fc_stats);
    assert_eq!(s.telemetry_superseded, 2);
}

/// Wait until the daemon has read `n` frames from the flight controller.
async fn received(daemon: &Daemon, n: u64) {
    let got = eventually_async(Duration::from_secs(20), Duration::from_millis(1), || {
        (daemon.fc_stats().rx_frames >= n).then_some(())
    })
    .await;
    assert!(got.is_some(), "{:?}", daemon.fc_stats());
}
