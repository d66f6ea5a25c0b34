//! The flight controller's frame on a mission with a `[site]`: the paper mission anchored at
//! ArduPilot's SITL home (Canberra), its terrain on a 400 m plateau (AMSL). The SITL's EKF
//! origin sits at the anchor (on the ground there) or 300 m north, 200 m east and 30 m
//! lower; either way the daemon flies the same flight to the goal. Without an origin, or
//! with global and local positions that disagree, it does not fly at all, and says why. A
//! ground station's `MAV_FRAME_LOCAL_NED` destination is in the FC's frame (about its
//! origin), and is refused while that frame is unknown.

use crate::support::*;
use leeway::daemon::{FlyConfig, RawFlyConfig, Summary};
use leeway::link::dialect::*;
use leeway::mdp::solve::SolverSettings;
use leeway::mission::Site;
use leeway::pilot::phase::Phase;
use leeway::terrain::HeightMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const SITE: Site = Site {
    lat_deg: -35.363261,
    lon_deg: 149.165230,
};

/// The site mission and its terrain policy, written once per test process.
fn site_files() -> &'static (PathBuf, PathBuf) {
    static F: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let text = mission_text_without_site();
        let text = text.replace(
            "kind = \"analytic\"\n",
            "kind = \"analytic\"\nbase = 400.0\n",
        );
        let text = format!(
            "{text}\n[site]\nlat_deg = {}\nlon_deg = {}\ndatum = \"amsl\"\n",
            SITE.lat_deg, SITE.lon_deg
        );
        let mission = dir.join("paper-hills-site.toml");
        std::fs::write(&mission, text).unwrap();
        let m = leeway::mission::load(&mission).unwrap();
        assert_eq!(m.site, Some(SITE));
        let policy = dir.join("site.policy");
        leeway::planning::plan_mission(
            &m,
            Some(&"terrain:0.4".parse().unwrap()),
            SolverSettings::new(m.rewards.epsilon),
            &policy,
            leeway::planning::Progress::Log,
        )
        .unwrap();
        (mission, policy)
    })
}

fn site_mission() -> &'static Path {
    &site_files().0
}

/// The ground's height AMSL at the anchor (plateau + slope + hill A's top).
fn anchor_ground() -> f64 {
    let m = leeway::mission::load(site_mission()).unwrap();
    m.terrain.height(0.0, 0.0)
}

/// `--origin` 300 m north, 200 m east of the anchor and 30 m below its ground.
fn offset_origin() -> String {
    let (lat, lon) = SITE.to_geodetic([300.0, 200.0]);
    format!("{lat:.9},{lon:.9},{:.3}", anchor_ground() - 30.0)
}

fn site_config(fc: std::net::SocketAddr, extra: RawFlyConfig) -> FlyConfig {
    let (mission, policy) = site_files();
    fly_config(
        fc,
        RawFlyConfig {
            mission: Some(mission.clone()),
            policy: Some(policy.clone()),
            ..extra
        },
    )
}

struct Flown {
    summary: Summary,
    texts: Vec<String>,
    /// The z of every setpoint the daemon sent the vehicle (its local frame).
    setpoint_z: Vec<f32>,
}

/// Fly start I of the site mission to the goal, the SITL started with `sitl_args`.
async fn fly_site(sitl_args: &[&str], extra: RawFlyConfig) -> Flown {
    let sitl = start_sitl_on(site_mission(), "I", 30.0, sitl_args).await;
    let relay = Relay::start(sitl.addr).await;
    let daemon = start_daemon(site_config(relay.front, extra)).await;
    let mut gcs = Gcs::open_with_vehicle(daemon.gcs_addr).await;
    // Retried until accepted: until the origin is known and checked, a start is refused.
    assert!(
        command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await,
        "{:?}",
        gcs.statustexts()
    );
    let (summary, texts) = finish_at_goal(&mut gcs, daemon, sitl).await;
    let setpoint_z = relay
        .passed
        .lock()
        .unwrap()
        .iter()
        .filter_map(|(_, h, m)| match m {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) if h.component_id == 191 => Some(s.z),
            _ => None,
        })
        .collect();
    Flown {
        summary,
        texts,
        setpoint_z,
    }
}

/// Each decision's measured cell (x, y, heading, yaw rate) and action.
fn cells(s: &Summary) -> Vec<([usize; 4], i8)> {
    s.decisions
        .iter()
        .map(|d| (d.decision.cell, d.decision.action))
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_origin_away_from_the_anchor_flies_the_same_flight() {
    let at_anchor = fly_site(&[], RawFlyConfig::default()).await;
    let origin = offset_origin();
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("away.tlog");
    let away = fly_site(
        &["--origin", &origin],
        RawFlyConfig {
            tlog: Some(tlog.clone()),
            ..RawFlyConfig::default()
        },
    )
    .await;
    for f in [&at_anchor, &away] {
        assert!(
            f.texts
                .iter()
                .any(|t| t.starts_with("leeway: EKF origin at")),
            "{:?}",
            f.texts
        );
    }
    assert!(
        away.texts
            .iter()
            .any(|t| t == "leeway: EKF origin at x 300 y 200 m, 403.0 m AMSL"),
        "{:?}",
        away.texts
    );
    // The same decisions in the same cells: the vehicle was where the daemon thought, in
    // the mission's frame, both times.
    let (a, b) = (cells(&at_anchor.summary), cells(&away.summary));
    eprintln!("at the anchor: {a:?}\naway: {b:?}");
    // Two real-time flights over UDP part at the first near-tie between two actions (run
    // to run, whatever the origin); until then they are the same decisions in the same cells.
    const SAME: usize = 5;
    assert!(a.len() >= 10 && b.len() >= 10, "{a:?} {b:?}");
    assert_eq!(a[..SAME], b[..SAME], "decisions and cells differ");
    for (p, q) in at_anchor
        .summary
        .decisions
        .iter()
        .zip(&away.summary.decisions)
        .take(SAME)
    {
        let d = (p.measured.x - q.measured.x).hypot(p.measured.y - q.measured.y);
        assert!(d < 2.0, "decision points {d:.2} m apart: {p:?} {q:?}");
    }
    // Height targets out, in the FC's frame: the same terrain-following height, 30 m further
    // below the lower origin (the anchor's origin is on the ground: its z targets are the
    // height above it).
    let mean = |z: &[f32]| z.iter().map(|&v| v as f64).sum::<f64>() / z.len() as f64;
    let shift = mean(&away.setpoint_z) - mean(&at_anchor.setpoint_z);
    assert!(
        (shift + 30.0).abs() < 1.0,
        "z targets moved by {shift:.2} m"
    );
    // `leeway export`'s track from the daemon's tlog of the flight away (LOCAL_POSITION_NED
    // about the FC's origin, placed through the tlog's GPS_GLOBAL_ORIGIN) passes through the
    // daemon's decision points, in the mission's frame; the FC's raw local numbers do not.
    let track = leeway::cli::export::read_track(&tlog, Some(&SITE)).unwrap();
    assert!(track.frame.contains("GPS_GLOBAL_ORIGIN"), "{}", track.frame);
    let raw = leeway::cli::export::read_track(&tlog, None).unwrap().points;
    let nearest = |pts: &[[f64; 2]], x: f64, y: f64| {
        pts.iter()
            .map(|p| (p[0] - x).hypot(p[1] - y))
            .fold(f64::INFINITY, f64::min)
    };
    for d in &away.summary.decisions {
        let (x, y) = (d.measured.x, d.measured.y);
        let near = nearest(&track.points, x, y);
        assert!(
            near < 1.0,
            "decision at ({x:.1}, {y:.1}): track {near:.2} m away"
        );
        assert!(
            nearest(&raw, x, y) > 100.0,
            "the raw local frame is not offset"
        );
    }
}

/// A start refused for the frame: TEMPORARILY_REJECTED, the reason in a STATUSTEXT, no arm
/// or mode request to the vehicle, the daemon still waiting. Returns the texts.
async fn refused(sitl_args: &[&str], reason: &str) -> Vec<String> {
    let sitl = start_sitl_on(site_mission(), "I", 30.0, sitl_args).await;
    let relay = Relay::start(sitl.addr).await;
    let daemon = start_daemon(site_config(relay.front, RawFlyConfig::default())).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    assert!(
        gcs.until(
            20.0,
            |m| matches!(m, MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_AIRSHIP)
        )
        .await,
        "no vehicle heartbeat through the daemon: {:?}",
        gcs.statustexts()
    );
    // Until the reason shows (the origin is asked for every 2 s): at most 10 starts, 1-3 s
    // apart.
    let want = format!("no flight: {reason}");
    let mut rejected = 0;
    for _ in 0..10 {
        gcs.send(&start_cmd()).await;
        if gcs
            .until(2.0, |m| {
                matches!(m, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_MISSION_START
                    && a.result == MavResult::MAV_RESULT_TEMPORARILY_REJECTED)
            })
            .await
        {
            rejected += 1;
        }
        assert!(
            !gcs.seen
                .iter()
                .any(|(_, m)| matches!(m, MavMessage::COMMAND_ACK(a)
                if a.command == MavCmd::MAV_CMD_MISSION_START
                    && a.result == MavResult::MAV_RESULT_ACCEPTED)),
            "a start was accepted: {:?}",
            gcs.statustexts()
        );
        // Paced: the origin is asked for every 2 s; this receives (and watches) meanwhile.
        if gcs.until(1.0, |m| is_text(m, &want)).await {
            break;
        }
    }
    let texts = gcs.statustexts();
    assert!(rejected >= 1 && texts.contains(&want), "{want}: {texts:?}");
    // The pilot's vehicle was asked for nothing: still disarmed, in its boot mode (hold).
    let last_hb = gcs
        .seen
        .iter()
        .rev()
        .find_map(|(h, m)| match m {
            MavMessage::HEARTBEAT(hb) if h.component_id == 1 => Some(hb.clone()),
            _ => None,
        })
        .expect("the vehicle's heartbeat");
    assert!(
        !last_hb
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        "armed: {last_hb:?}"
    );
    assert_eq!(last_hb.custom_mode, 3, "{last_hb:?}");
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    assert_eq!(summary.phase, Phase::Idle);
    assert!(summary.decisions.is_empty() && summary.setpoints_sent == 0);
    texts
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_origin_no_flight() {
    // A vehicle without GPS and a daemon not told to set the origin.
    refused(&["--no-gps"], "EKF origin unknown").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn global_and_local_positions_that_disagree_refuse_the_flight() {
    // The vehicle reports its origin 25 m north of the true one.
    refused(&["--origin-misreport", "25"], "GLOBAL/LOCAL differ 25.0 m").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_gps_less_vehicle_flies_on_the_origin_the_daemon_sets() {
    let f = fly_site(
        &["--no-gps"],
        RawFlyConfig {
            set_origin: Some(true),
            ..Default::default()
        },
    )
    .await;
    for want in [
        "leeway: no EKF origin: set to the site's anchor",
        "EKF origin set",
    ] {
        assert!(f.texts.iter().any(|t| t == want), "{want}: {:?}", f.texts);
    }
    assert!(
        f.texts
            .iter()
            .any(|t| t.starts_with("leeway: EKF origin at x") && t.ends_with("433.0 m AMSL")),
        "{:?}",
        f.texts
    );
    assert!(f.summary.decisions.len() >= 10);
}

/// The SITL of the site mission (`sitl_args`) and a daemon flying a copy of its policy in a
/// directory of its own (a replan writes its policy and resume record beside it, which the
/// other flights must not resume), with a station on its ground link.
async fn private_site_daemon(sitl_args: &[&str]) -> (tempfile::TempDir, Sitl, Daemon, Gcs) {
    let dir = tempfile::tempdir().unwrap();
    let policy = dir.path().join("site.policy");
    std::fs::copy(&site_files().1, &policy).unwrap();
    let sitl = start_sitl_on(site_mission(), "I", 30.0, sitl_args).await;
    let config = site_config(
        sitl.addr,
        RawFlyConfig {
            policy: Some(policy),
            ..Default::default()
        },
    );
    let daemon = start_daemon(config).await;
    let gcs = Gcs::open(daemon.gcs_addr).await;
    (dir, sitl, daemon, gcs)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_local_destination_is_taken_in_the_flight_controllers_frame() {
    use crate::replan::{download_item, upload};
    use leeway::pilot::frames::{FrameMap, Geodetic};
    let origin = offset_origin();
    let o: Vec<f64> = origin.split(',').map(|v| v.parse().unwrap()).collect();
    let map = FrameMap::Site {
        site: SITE,
        origin: Geodetic {
            lat_deg: o[0],
            lon_deg: o[1],
            alt_m: o[2],
        },
    };
    let (_dir, sitl, daemon, mut gcs) = private_site_daemon(&["--origin", &origin]).await;
    assert!(
        gcs.until(30.0, |m| matches!(m, MavMessage::STATUSTEXT(t)
            if t.text.to_str().unwrap_or("").starts_with("leeway: EKF origin at")))
            .await,
        "the frame never checked out: {:?}",
        gcs.statustexts()
    );
    // The mission's (-95, 45) as a ground station drawing the vehicle's LOCAL_POSITION_NED
    // sends it: about (-395, -155) about the FC's origin, far outside the mission's area.
    let goal = [-95.0, 45.0];
    let fc = map.to_fc([goal[0], goal[1], 0.0]);
    assert!(fc[0] < -390.0 && fc[1] < -150.0, "{fc:?}");
    assert_eq!(
        upload(&mut gcs, [fc[0], fc[1]]).await,
        Some(MavMissionResult::MAV_MISSION_ACCEPTED),
        "{:?}",
        gcs.statustexts()
    );
    for want in ["replanning to (-95, 45)", "replanned: (-95, 45) "] {
        assert!(
            gcs.until(120.0, |m| matches!(m, MavMessage::STATUSTEXT(t)
                if t.text.to_str().unwrap_or("").starts_with(want)))
                .await,
            "{want}: {:?}",
            gcs.statustexts()
        );
    }
    // The download names it globally, above the terrain: the same point, whatever the origin.
    let item = download_item(&mut gcs).await;
    assert_eq!(item.frame, MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT);
    let back = SITE.to_local(f64::from(item.x) * 1e-7, f64::from(item.y) * 1e-7);
    assert!(
        (back[0] - goal[0]).abs() < 0.05 && (back[1] - goal[1]).abs() < 0.05,
        "{back:?}"
    );
    assert_eq!(item.z, 5.0, "the cruise height above the terrain");
    daemon.stop().await;
    sitl.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_local_destination_is_refused_while_the_origin_is_unknown() {
    use crate::replan::upload;
    let (_dir, sitl, daemon, mut gcs) = private_site_daemon(&["--no-gps"]).await;
    assert!(
        gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
            .await
    );
    assert_eq!(
        upload(&mut gcs, [-95.0, 45.0]).await,
        Some(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
    );
    let want = format!(
        "mission item 0: {}",
        leeway::daemon::mission_protocol::LOCAL_UNCHECKED
    );
    assert!(
        gcs.until(5.0, |m| is_text(m, &want)).await || gcs.statustexts().contains(&want),
        "{want}: {:?}",
        gcs.statustexts()
    );
    assert!(!gcs
        .statustexts()
        .iter()
        .any(|t| t.starts_with("replanning")));
    daemon.stop().await;
    sitl.stop().await;
}
