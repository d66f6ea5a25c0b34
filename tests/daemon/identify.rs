//! The identification flight (`leeway fly --identify`, a ground station's `MAV_CMD_USER_1`)
//! against the bundled SITL: it runs to "identification done" inside its box, `leeway
//! identify` on its tlog reads the yaw-rate lag and the rates held each way, and a pilot's
//! takeover mid-script stops it as it stops a mission (no setpoint, no command after it; a
//! resume does not restart the script).

use crate::pilot::{
    daemon_says, is_arm, is_mode_command, is_setpoint, nothing_commanded_since,
    other_station_sticks,
};
use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::pilot::phase::{HoldReason, Phase};
use std::time::Instant;

/// Speed-up of these flights: the script is about ten minutes of vehicle time.
const SPEEDUP: f64 = 30.0;
/// Where the script starts: start I moved to (-30, -30), upwind of the middle of the
/// paper's area (its 0.4 m/s wind blows north), away from the edges the box is cut by.
const OFFSET: &str = "-125,-35";

/// The ground station's `MAV_CMD_USER_1` to the daemon: fly the identification script.
fn identify_cmd() -> MavMessage {
    leeway::link::messages::command_long((1, 191), MavCmd::MAV_CMD_USER_1, [0.0; 7])
}

/// The horizontal positions the station heard from the vehicle from `from` on.
fn positions(gcs: &Gcs, from: usize) -> Vec<[f64; 2]> {
    gcs.seen[from..]
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::LOCAL_POSITION_NED(p) => Some([f64::from(p.x), f64::from(p.y)]),
            _ => None,
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_identification_flight_runs_to_done_in_its_box_and_identify_reads_the_lag() {
    let sitl = start_sitl_with("I", SPEEDUP, &["--start-offset", OFFSET]).await;
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("identify.tlog");
    let daemon = start_daemon(fly_config(
        sitl.addr,
        RawFlyConfig {
            tlog: Some(tlog.clone()),
            // `--identify`: the start flies the script.
            identify: Some(true),
            ..Default::default()
        },
    ))
    .await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    assert!(
        gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
            .await
    );
    let from = gcs.seen.len();
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    let done = gcs
        .until(300.0, |m| {
            is_text(m, "identification done") || is_text(m, "hold:") || is_text(m, "pilot")
        })
        .await;
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    let texts = gcs.statustexts();
    assert!(done, "{texts:?}");
    assert!(
        matches!(
            summary.phase,
            Phase::Hold(HoldReason::Identification(
                leeway::pilot::identification::IdentEnd::Done { .. }
            ))
        ),
        "{:?}: {texts:?}",
        summary.phase
    );
    assert!(summary.decisions.is_empty(), "the script, not the policy");
    // The box: 100 m round where the script began.
    let track = positions(&gcs, from);
    let start = track[0];
    let far = track
        .iter()
        .map(|p| (p[0] - start[0]).hypot(p[1] - start[1]))
        .fold(0.0, f64::max);
    let radius = leeway::pilot::identification::DEFAULT_RADIUS_M;
    assert!(far <= radius, "{far:.1} m from the start");
    eprintln!(
        "identification flight: {} positions, farthest {far:.1} m from the start",
        track.len()
    );
    for t in texts.iter().filter(|t| t.contains("identification")) {
        eprintln!("  {t}");
    }
    // `leeway identify` on its tlog: the lag (which a mission's slow ramps do not show) and
    // the top rate held each way (the SITL's PI rate loop holds what it is asked).
    let found = leeway::cli::identify::identify(std::slice::from_ref(&tlog)).unwrap();
    eprintln!("{found}");
    let lag = found.yaw.as_ref().expect("the lag identified");
    assert!(
        lag.tau_s.value > 0.2 && lag.tau_s.value < 10.0,
        "{}",
        lag.tau_s
    );
    let (up, down) = (found.held.positive.unwrap(), found.held.negative.unwrap());
    assert!((up.held.value - 3.0).abs() < 0.3, "{found}");
    assert!((down.held.value + 3.0).abs() < 0.3, "{found}");
    if let Ok(keep) = std::env::var("LEEWAY_KEEP_IDENTIFY_TLOG") {
        std::fs::copy(&tlog, keep).unwrap();
    }
}

/// Listen until `secs` of the vehicle's time (its `LOCAL_POSITION_NED` clock) have passed,
/// at most 60 s of wall time.
async fn vehicle_seconds(gcs: &mut Gcs, secs: u32) {
    let mut first: Option<u32> = None;
    let passed = gcs
        .until(60.0, |m| match m {
            MavMessage::LOCAL_POSITION_NED(p) => {
                let t0 = *first.get_or_insert(p.time_boot_ms);
                p.time_boot_ms.saturating_sub(t0) >= secs * 1000
            }
            _ => false,
        })
        .await;
    assert!(passed, "{secs} s of vehicle time not seen");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_takeover_mid_script_stops_it_and_a_resume_does_not_restart_it() {
    let sitl = start_sitl_with("I", SPEEDUP, &["--start-offset", OFFSET]).await;
    let relay = Relay::start(sitl.addr).await;
    let daemon = start_daemon(fly_config(relay.front, RawFlyConfig::default())).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    assert!(
        gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
            .await
    );
    let t0 = Instant::now();
    assert!(command(&mut gcs, &identify_cmd(), MavCmd::MAV_CMD_USER_1).await);
    assert!(
        gcs.until_text(30.0, "flying").await,
        "{:?}",
        gcs.statustexts()
    );
    // 60 s of vehicle time into the script (its yaw steps).
    vehicle_seconds(&mut gcs, 60).await;
    assert!(relay.daemon_sent(t0, None, is_setpoint) > 0);
    assert_eq!(relay.daemon_sent(t0, None, is_arm), 1, "armed once");
    // Another station's sticks: the pilot's.
    let from = gcs.seen.len();
    other_station_sticks(daemon.gcs_addr).await;
    let at = daemon_says(
        &mut gcs,
        from,
        "pilot override: RC override by 250/190",
        5.0,
    )
    .await;
    // A resume does not restart the script: refused, saying why.
    gcs.send(&resume_cmd()).await;
    let rejected = |m: &MavMessage| {
        matches!(m, MavMessage::COMMAND_ACK(a)
            if a.command == MavCmd::MAV_CMD_DO_PAUSE_CONTINUE
                && a.result == MavResult::MAV_RESULT_TEMPORARILY_REJECTED)
    };
    assert!(gcs.until(10.0, rejected).await);
    assert!(
        gcs.until_text(5.0, "identification does not resume").await,
        "{:?}",
        gcs.statustexts()
    );
    // Some vehicle time passes: nothing of ours reaches the vehicle.
    vehicle_seconds(&mut gcs, 20).await;
    nothing_commanded_since(&relay, at);
    assert_eq!(relay.daemon_sent(at, None, is_mode_command), 0);
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    assert!(
        matches!(summary.phase, Phase::PilotOverride(_)),
        "{:?}",
        summary.phase
    );
}
