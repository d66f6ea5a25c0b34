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
use leeway::daemon::FlyConfig;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::pilot::phase::{HoldReason, Phase};
use leeway::terrain::HeightMap;
use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Instant;

/// Speed-up of these flights: the script is about ten minutes of vehicle time.
pub(crate) const SPEEDUP: f64 = 30.0;
/// Where the script starts: start I moved to the middle of the area, (0, 0).
pub(crate) const OFFSET: &str = "-95,-5";

/// The paper mission without its hills (its 0.03 slope and its wind stay), and a policy for
/// it, written once per test process. The script knows nothing of the terrain: over the
/// paper's hills its turns at 1.4 m/s over the ground ask a climb of a metre a second on hill
/// A's flank, and a first try there ended in the terrain guard's hold (1.9 m above the
/// ground, the guard doing its job); an operator flies it over open ground, and so does this.
pub(crate) fn flat_mission() -> &'static (PathBuf, PathBuf) {
    static P: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    P.get_or_init(|| {
        let text = std::fs::read_to_string(mission_path()).unwrap();
        let kept: Vec<&str> = text
            .split("\n\n")
            .filter(|block| !block.trim_start().starts_with("[[terrain.hills]]"))
            .collect();
        let dir = tempfile::tempdir().unwrap().keep();
        let mission = dir.join("paper-flat.toml");
        std::fs::write(&mission, kept.join("\n\n")).unwrap();
        let m = leeway::mission::load(&mission).unwrap();
        assert!(m.terrain.height(0.0, 0.0) < 5.0, "the hills are gone");
        let policy = dir.join("flat.policy");
        leeway::planning::plan_mission(
            &m,
            None,
            leeway::mdp::solve::SolverSettings::new(m.rewards.epsilon),
            &policy,
            leeway::planning::Progress::Log,
        )
        .unwrap();
        (mission, policy)
    })
}

/// The SITL on [`flat_mission`] from [`OFFSET`], and the daemon's config for it.
async fn flat_flight(fc: Option<std::net::SocketAddr>, extra: RawFlyConfig) -> (Sitl, FlyConfig) {
    let (mission, policy) = flat_mission();
    let sitl = start_sitl_on(mission, "I", SPEEDUP, &["--start-offset", OFFSET]).await;
    let raw = RawFlyConfig {
        mission: Some(mission.clone()),
        policy: Some(policy.clone()),
        ..extra
    };
    let config = fly_config(fc.unwrap_or(sitl.addr), raw);
    (sitl, config)
}

/// The ground station's `MAV_CMD_USER_1` to the daemon: fly the identification script.
fn identify_cmd() -> MavMessage {
    leeway::link::messages::command_long((1, 191), MavCmd::MAV_CMD_USER_1, [0.0; 7])
}

/// The horizontal positions the station heard from the vehicle from `from` on.
pub(crate) fn positions(gcs: &Gcs, from: usize) -> Vec<[f64; 2]> {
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
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("identify.tlog");
    let extra = RawFlyConfig {
        tlog: Some(tlog.clone()),
        // `--identify`: the start flies the script.
        identify: Some(true),
        ..Default::default()
    };
    let (sitl, config) = flat_flight(None, extra).await;
    let daemon = start_daemon(config).await;
    let mut gcs = Gcs::open_with_vehicle(daemon.gcs_addr).await;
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
    let found =
        leeway::cli::identify::identify(std::slice::from_ref(&tlog), &Default::default()).unwrap();
    eprintln!("{found}");
    let lag = found.yaw.as_ref().expect("the lag identified");
    assert!(
        lag.tau_s.value > 0.2 && lag.tau_s.value < 10.0,
        "{}",
        lag.tau_s
    );
    let held = found.held.as_ref().expect("the held rates identified");
    let (up, down) = (
        held.positive.as_ref().expect("a right turn held"),
        held.negative.as_ref().expect("a left turn held"),
    );
    assert!((up.held.value - 3.0).abs() < 0.3, "{found}");
    assert!((down.held.value + 3.0).abs() < 0.3, "{found}");
    if let Ok(keep) = std::env::var("LEEWAY_KEEP_IDENTIFY_TLOG") {
        std::fs::copy(&tlog, keep).unwrap();
    }
}

/// The SITL on [`flat_mission`] behind a [`Relay`], the daemon (with `extra`) and a station,
/// flying after the station's `cmd` (`id`): for the takeover tests. Returns when the
/// command was sent.
pub(crate) async fn flying_through_relay(
    extra: RawFlyConfig,
    cmd: &MavMessage,
    id: MavCmd,
) -> (Sitl, Relay, Daemon, Gcs, Instant) {
    let (mission, policy) = flat_mission();
    let sitl = start_sitl_on(mission, "I", SPEEDUP, &["--start-offset", OFFSET]).await;
    let relay = Relay::start(sitl.addr).await;
    let raw = RawFlyConfig {
        mission: Some(mission.clone()),
        policy: Some(policy.clone()),
        ..extra
    };
    let daemon = start_daemon(fly_config(relay.front, raw)).await;
    let mut gcs = Gcs::open_with_vehicle(daemon.gcs_addr).await;
    let t0 = Instant::now();
    assert!(command(&mut gcs, cmd, id).await);
    assert!(
        gcs.until_text(30.0, "flying").await,
        "{:?}",
        gcs.statustexts()
    );
    (sitl, relay, daemon, gcs, t0)
}

/// Listen until `secs` of the vehicle's time (its `LOCAL_POSITION_NED` clock) have passed,
/// at most 60 s of wall time.
pub(crate) async fn vehicle_seconds(gcs: &mut Gcs, secs: u32) {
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

/// `secs` of vehicle time into a scripted flight flown through the relay (setpoints sent, armed
/// once), then another station's sticks, the pilot's: the instant the daemon says it let go.
pub(crate) async fn pilot_takes_over_after(
    secs: u32,
    gcs: &mut Gcs,
    relay: &Relay,
    daemon: &Daemon,
    t0: Instant,
) -> Instant {
    vehicle_seconds(gcs, secs).await;
    assert!(relay.daemon_sent(t0, None, is_setpoint) > 0);
    assert_eq!(relay.daemon_sent(t0, None, is_arm), 1, "armed once");
    let from = gcs.seen.len();
    other_station_sticks(daemon.gcs_addr).await;
    daemon_says(gcs, from, "pilot override: RC override by 250/190", 5.0).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_takeover_mid_script_stops_it_and_a_resume_does_not_restart_it() {
    let (sitl, relay, daemon, mut gcs, t0) = flying_through_relay(
        RawFlyConfig::default(),
        &identify_cmd(),
        MavCmd::MAV_CMD_USER_1,
    )
    .await;
    // 60 s of vehicle time into the script (its yaw steps), then the pilot's sticks.
    let at = pilot_takes_over_after(60, &mut gcs, &relay, &daemon, t0).await;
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
