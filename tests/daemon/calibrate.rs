//! The calibration manoeuvre (`leeway fly --calibrate`) against the bundled SITL: a start
//! flies reciprocal legs inside its box until the air-data bias is known, comes back to the
//! start and only then takes the mission's first decision; a pilot's takeover mid-manoeuvre
//! stops it as it stops a mission (no setpoint, no command after it).

use crate::identify::{
    flat_mission, flying_through_relay, pilot_takes_over_after, positions, vehicle_seconds, OFFSET,
    SPEEDUP,
};
use crate::pilot::{is_mode_command, nothing_commanded_since};
use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::pilot::calibration_manoeuvre::DEFAULT_RADIUS_M;
use leeway::pilot::phase::Phase;

/// The daemon's settings for the manoeuvre: the calibration weighs the wind, starts calibrate.
fn calibrating(mission: &std::path::Path, policy: &std::path::Path) -> RawFlyConfig {
    RawFlyConfig {
        mission: Some(mission.to_path_buf()),
        policy: Some(policy.to_path_buf()),
        air_data: Some(leeway::wind::weight::AirDataUse::Weigh),
        calibrate: Some(true),
        ..Default::default()
    }
}

/// The vehicle's clock (`time_boot_ms` of its last `LOCAL_POSITION_NED`) the station heard.
fn vehicle_ms(gcs: &Gcs) -> u32 {
    gcs.seen
        .iter()
        .rev()
        .find_map(|(_, m)| match m {
            MavMessage::LOCAL_POSITION_NED(p) => Some(p.time_boot_ms),
            _ => None,
        })
        .expect("a position heard")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_start_calibrates_in_its_box_then_decides_from_the_start() {
    let (mission, policy) = flat_mission();
    let sitl = start_sitl_on(mission, "I", SPEEDUP, &["--start-offset", OFFSET]).await;
    let daemon = start_daemon(fly_config(sitl.addr, calibrating(mission, policy))).await;
    let mut gcs = Gcs::open_with_vehicle(daemon.gcs_addr).await;
    let from = gcs.seen.len();
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    let ended = gcs
        .until(60.0, |m| {
            is_text(m, "calibrated:") || is_text(m, "calibration ") || is_text(m, "hold:")
        })
        .await;
    let texts = gcs.statustexts();
    assert!(ended, "{texts:?}");
    assert!(
        texts.iter().any(|t| t.starts_with("calibrated: bias")),
        "the bias known: {texts:?}"
    );
    let handed_over_ms = vehicle_ms(&gcs);
    let track = positions(&gcs, from);
    // A few decision periods of the mission.
    vehicle_seconds(&mut gcs, 45).await;
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    let start = track[0];
    let far = track
        .iter()
        .map(|p| (p[0] - start[0]).hypot(p[1] - start[1]))
        .fold(0.0, f64::max);
    eprintln!(
        "calibration: {} positions, farthest {far:.1} m from the start; {texts:?}",
        track.len()
    );
    assert!(far <= DEFAULT_RADIUS_M, "{far:.1} m from the start");
    assert!(far > 10.0, "the legs flew: {far:.1} m");
    // The mission's first decision after the manoeuvre, near the start (within a turn radius,
    // 19 m at 1 m/s and 3 deg/s, and a second of flight).
    let first = summary.decisions.first().expect("the mission decided");
    assert!(
        first.time_s * 1000.0 >= f64::from(handed_over_ms) - 1500.0,
        "decided at {} s, before the manoeuvre ended ({handed_over_ms} ms)",
        first.time_s
    );
    let d = (first.measured.x - start[0]).hypot(first.measured.y - start[1]);
    assert!(d <= 21.0, "first decision {d:.1} m from the start");
    assert!(
        matches!(summary.phase, Phase::Flying),
        "{:?}",
        summary.phase
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_takeover_mid_manoeuvre_stops_it_and_nothing_is_commanded_after() {
    let (mission, policy) = flat_mission();
    let (sitl, relay, daemon, mut gcs, t0) = flying_through_relay(
        calibrating(mission, policy),
        &start_cmd(),
        MavCmd::MAV_CMD_MISSION_START,
    )
    .await;
    // 30 s of vehicle time into the manoeuvre (its first leg and turn), then the pilot's sticks.
    let at = pilot_takes_over_after(30, &mut gcs, &relay, &daemon, t0).await;
    vehicle_seconds(&mut gcs, 20).await;
    nothing_commanded_since(&relay, at);
    assert_eq!(relay.daemon_sent(at, None, is_mode_command), 0);
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    let texts = gcs.statustexts();
    assert!(
        matches!(summary.phase, Phase::PilotOverride(_)),
        "{:?}: {texts:?}",
        summary.phase
    );
    assert!(
        summary.decisions.is_empty(),
        "no mission decision after the takeover"
    );
    // Nothing of the manoeuvre after the override: no leg, no ending, no mission.
    let over = texts
        .iter()
        .position(|t| t.starts_with("pilot override"))
        .expect("the override said");
    assert!(
        !texts[over..].iter().any(|t| t.starts_with("calibrat")),
        "the manoeuvre went on: {texts:?}"
    );
}
