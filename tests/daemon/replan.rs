//! Replanning in flight over real sockets on 127.0.0.1: the mission upload handshake, a
//! destination refused with its reason (outside, in an obstacle, from a read-only peer),
//! `MAV_CMD_DO_REPOSITION`, the download of the current destination, a replan mid-flight
//! that then reaches the new goal in the SITL, and a restart that resumes the replanned
//! policy and flies it to the same goal.

use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::pilot::phase::{HoldReason, Phase};
use std::path::{Path, PathBuf};

/// The new destination of these tests: on the west edge like the mission's (-95, -5), 50 m
/// further east.
pub(crate) const NEW_GOAL: [f64; 2] = [-95.0, 45.0];

/// A copy of the shared terrain policy in a directory of its own: a replan writes its
/// policy and resume record beside it, which no other test may see.
pub(crate) fn private_policy() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("terrain.policy");
    std::fs::copy(policy_path(), &p).unwrap();
    (dir, p)
}

pub(crate) fn with_policy(p: &Path) -> RawFlyConfig {
    RawFlyConfig {
        policy: Some(p.to_path_buf()),
        ..Default::default()
    }
}

fn count(n: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 191,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    })
}

fn waypoint(seq: u16, p: [f64; 2]) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: (p[0] * 1e4).round() as i32,
        y: (p[1] * 1e4).round() as i32,
        z: 5.0,
        target_system: 1,
        target_component: 191,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    })
}

fn is_request(m: &MavMessage, seq: u16) -> bool {
    matches!(m, MavMessage::MISSION_REQUEST_INT(r) if r.seq == seq && r.target_system == 255)
}

fn mission_ack(m: &MavMessage) -> Option<MavMissionResult> {
    match m {
        MavMessage::MISSION_ACK(a) if a.target_system == 255 => Some(a.mavtype),
        _ => None,
    }
}

/// Upload a one-item mission to `p` (`MAV_FRAME_LOCAL_NED`); returns the daemon's
/// `MISSION_ACK` result. The count is sent again (as a ground station retries) until the
/// daemon asks for the item: at most 5 tries of 2 s.
pub(crate) async fn upload(gcs: &mut Gcs, p: [f64; 2]) -> Option<MavMissionResult> {
    upload_item(gcs, waypoint(0, p)).await
}

/// Upload the one-item mission `item`; returns the daemon's `MISSION_ACK` result.
async fn upload_item(gcs: &mut Gcs, item: MavMessage) -> Option<MavMissionResult> {
    let mut asked = false;
    for _ in 0..5 {
        gcs.send(&count(1)).await;
        if gcs.until(2.0, |m| is_request(m, 0)).await {
            asked = true;
            break;
        }
    }
    assert!(asked, "no MISSION_REQUEST_INT: {:?}", gcs.statustexts());
    gcs.send(&item).await;
    let mut result = None;
    gcs.until(10.0, |m| {
        result = mission_ack(m);
        result.is_some()
    })
    .await;
    result
}

/// Upload a one-item mission to the paper mission's local `p` as a latitude and longitude
/// (`MAV_FRAME_GLOBAL_RELATIVE_ALT`, through its site), as QGroundControl would.
async fn upload_global(gcs: &mut Gcs, p: [f64; 2]) -> Option<MavMissionResult> {
    let (lat, lon) = mission().site.expect("a site").to_geodetic(p);
    let mut item = waypoint(0, p);
    if let MavMessage::MISSION_ITEM_INT(i) = &mut item {
        i.frame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT;
        i.x = (lat * 1e7).round() as i32;
        i.y = (lon * 1e7).round() as i32;
    }
    upload_item(gcs, item).await
}

/// The destination a download gives (`MISSION_REQUEST_LIST`, then item 0), local m to 0.1 m
/// (a site's latitude and longitude, 1e-7 degrees, are a centimetre).
async fn download(gcs: &mut Gcs) -> [f64; 2] {
    let i = download_item(gcs).await;
    let p = match i.frame {
        MavFrame::MAV_FRAME_LOCAL_NED => [f64::from(i.x) * 1e-4, f64::from(i.y) * 1e-4],
        MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT => mission()
            .site
            .expect("a global item on a mission with a site")
            .to_local(f64::from(i.x) * 1e-7, f64::from(i.y) * 1e-7),
        f => panic!("downloaded frame {f:?}"),
    };
    p.map(|v| (v * 10.0).round() / 10.0 + 0.0)
}

/// The item a download gives (`MISSION_REQUEST_LIST`, then item 0), a waypoint.
pub(crate) async fn download_item(gcs: &mut Gcs) -> MISSION_ITEM_INT_DATA {
    let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 191,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    });
    gcs.send(&list).await;
    assert!(
        gcs.until(
            5.0,
            |m| matches!(m, MavMessage::MISSION_COUNT(c) if c.count == 1 && c.target_system == 255)
        )
        .await
    );
    gcs.send(&leeway::daemon::mission_protocol::request((1, 191), 0))
        .await;
    let mut item = None;
    gcs.until(5.0, |m| match m {
        MavMessage::MISSION_ITEM_INT(i) if i.target_system == 255 => {
            item = Some(i.clone());
            true
        }
        _ => false,
    })
    .await;
    let i = item.expect("the downloaded item");
    assert_eq!(i.command, MavCmd::MAV_CMD_NAV_WAYPOINT);
    i
}

/// A daemon flying a private copy of the terrain policy against the SITL from start I
/// (`sitl_args` added), 20x, and a station that has seen the vehicle's position.
struct Rig {
    _dir: tempfile::TempDir,
    sitl: Sitl,
    config: leeway::daemon::FlyConfig,
    daemon: Daemon,
    gcs: Gcs,
}

async fn rig(sitl_args: &[&str]) -> Rig {
    let (dir, policy) = private_policy();
    let sitl = start_sitl_with("I", 20.0, sitl_args).await;
    let config = fly_config(sitl.addr, with_policy(&policy));
    let daemon = start_daemon(config.clone()).await;
    let gcs = Gcs::open_with_vehicle(daemon.gcs_addr).await;
    Rig {
        _dir: dir,
        sitl,
        config,
        daemon,
        gcs,
    }
}

/// A daemon whose flight controller never answers: its ground link alone.
async fn ground_only(extra: RawFlyConfig) -> Daemon {
    start_daemon(fly_config("127.0.0.1:9".parse().unwrap(), extra)).await
}

#[tokio::test]
async fn an_upload_is_requested_acked_replanned_reported_saved_and_downloaded() {
    let (dir, policy) = private_policy();
    // In the FC's local frame (no site): no flight controller answers this daemon.
    let config = fly_config(
        "127.0.0.1:9".parse().unwrap(),
        RawFlyConfig {
            mission: Some(siteless_mission(dir.path())),
            ..with_policy(&policy)
        },
    );
    let daemon = start_daemon(config.clone()).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    assert_eq!(download(&mut gcs).await, [-95.0, -5.0]);
    assert_eq!(
        upload(&mut gcs, NEW_GOAL).await,
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    assert!(
        gcs.until(60.0, |m| is_text(m, "replanned: (-95, 45)"))
            .await,
        "{:?}",
        gcs.statustexts()
    );
    // Its values come with the text (a single datagram may be late: wait for them).
    gcs.until(5.0, |m| {
        matches!(m, MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().unwrap_or("").starts_with("lw_goal_y"))
    })
    .await;
    let ms = gcs.named("lw_rp_ms");
    let sweeps = gcs.named("lw_rp_swp");
    assert!(ms.len() == 1 && ms[0].1 > 0.0, "{ms:?}");
    assert!(sweeps.len() == 1 && sweeps[0].1 >= 1.0, "{sweeps:?}");
    // The newest: the destination is also published every second, the old one before.
    assert_eq!(gcs.named("lw_goal_x").last().unwrap().1, -95.0);
    assert_eq!(gcs.named("lw_goal_y").last().unwrap().1, 45.0);
    // No vehicle state yet: the value at it is NaN.
    assert!(gcs.named("lw_rp_val")[0].1.is_nan());
    assert_eq!(download(&mut gcs).await, NEW_GOAL);
    daemon.stop().await;
    // The record and the policy are on disk; a restart loads the replanned plan.
    let record = leeway::daemon::resume::record_path(&policy);
    let text = std::fs::read_to_string(&record).unwrap();
    assert!(text.contains("destination = [-95.0, 45.0]"), "{text}");
    let (m, p) = leeway::daemon::load(&config).unwrap();
    assert_eq!(m.destination, NEW_GOAL);
    assert_eq!(p.meta.goal_xy, m.goal_cell());
    assert_eq!(p.meta.mission_digest, m.canonical_digest());
    // The operator's policy file is untouched.
    assert_eq!(
        std::fs::read(&policy).unwrap(),
        std::fs::read(policy_path()).unwrap()
    );
}

#[tokio::test]
async fn destinations_outside_in_an_obstacle_or_from_a_read_only_peer_are_refused() {
    // The paper mission with an obstacle, planned into a directory of its own.
    let dir = tempfile::tempdir().unwrap();
    let text = mission_text_without_site()
        + "\n[[obstacles]]\nkind = \"circle\"\nx = 0.0\ny = -60.0\nradius = 8.0\n";
    let mission_file = dir.path().join("obstacle.toml");
    std::fs::write(&mission_file, text).unwrap();
    let m = leeway::mission::load(&mission_file).unwrap();
    assert_eq!(m.obstacles.len(), 1);
    let policy = dir.path().join("obstacle.policy");
    leeway::planning::plan_mission(
        &m,
        None,
        leeway::mdp::SolverSettings::new(m.rewards.epsilon),
        &policy,
        leeway::planning::Progress::Log,
    )
    .unwrap();
    let daemon = ground_only(RawFlyConfig {
        mission: Some(mission_file),
        policy: Some(policy.clone()),
        ..Default::default()
    })
    .await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    assert_eq!(
        upload(&mut gcs, [150.0, 0.0]).await,
        Some(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
    );
    assert!(
        gcs.until_text(5.0, "outside the area").await,
        "{:?}",
        gcs.statustexts()
    );
    assert_eq!(
        upload(&mut gcs, [0.0, -60.0]).await,
        Some(MavMissionResult::MAV_MISSION_DENIED)
    );
    assert!(
        gcs.until_text(5.0, "in obstacle 0").await,
        "{:?}",
        gcs.statustexts()
    );
    // DO_REPOSITION (COMMAND_INT, local) into the obstacle, and COMMAND_LONG (global) on a
    // mission without a site: denied with the reason.
    let reposition = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: 0,
        y: -600_000,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    gcs.send(&reposition).await;
    let denied = |m: &MavMessage| {
        matches!(m, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_DO_REPOSITION
            && a.result == MavResult::MAV_RESULT_DENIED)
    };
    assert!(gcs.until(5.0, denied).await, "{:?}", gcs.statustexts());
    let long = leeway::link::messages::command_long(
        (1, 191),
        MavCmd::MAV_CMD_DO_REPOSITION,
        [-1.0, 0.0, 0.0, 0.0, 47.0, 8.0, 10.0],
    );
    gcs.send(&long).await;
    assert!(gcs.until(5.0, denied).await);
    assert!(gcs.until(5.0, |m| is_text(m, "no [site]")).await);
    // Nothing was replanned: no record beside the policy.
    assert!(!leeway::daemon::resume::record_path(&policy).exists());
    daemon.stop().await;

    // A read-only peer's upload is denied at the count.
    let (_d2, policy) = private_policy();
    let daemon = ground_only(RawFlyConfig {
        policy: Some(policy),
        gcs_allow: Some(vec!["sysid:200".into()]),
        ..Default::default()
    })
    .await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    gcs.send(&count(1)).await;
    let mut result = None;
    gcs.until(5.0, |m| {
        result = mission_ack(m);
        result.is_some()
    })
    .await;
    assert_eq!(result, Some(MavMissionResult::MAV_MISSION_DENIED));
    daemon.stop().await;
}

/// Start the flight from I, wait for `decisions` decisions, upload [`NEW_GOAL`]: the daemon
/// replans, switches at a decision and flies to the new goal.
#[tokio::test]
async fn a_replan_mid_flight_reaches_the_new_goal_and_a_restart_flies_it_again() {
    let Rig {
        _dir,
        sitl,
        config,
        daemon,
        mut gcs,
    } = rig(&[]).await;
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    let mut decisions = 0;
    assert!(
        gcs.until(60.0, |m| {
            decisions += usize::from(matches!(m, MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().unwrap_or("").starts_with("lw_action")));
            decisions >= 2
        })
        .await,
        "{:?}",
        gcs.statustexts()
    );
    assert_eq!(
        upload_global(&mut gcs, NEW_GOAL).await,
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    assert!(
        gcs.until(60.0, |m| is_text(m, "replanned: (")).await,
        "{:?}",
        gcs.statustexts()
    );
    let (summary, texts) = finish_at_goal(&mut gcs, daemon, sitl).await;
    // Setpoints all along, the replan included: no decision period without one (the e2e
    // bound; the cadence itself is measured by `fly_measure --replan-every`).
    let stamps = &summary.setpoint_stamps_ms;
    let worst = stamps.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    let period_ms = (mission().vehicle.period_s * 1000.0) as u32;
    eprintln!(
        "replanned flight: {} setpoints, worst interval {worst} ms (vehicle clock)",
        stamps.len()
    );
    assert!(worst < period_ms, "a {worst} ms gap between setpoints");
    // Flown under both plans: decisions before and after the switch, and the value at the
    // vehicle's state reported with it.
    assert!(summary.decisions.len() > 3, "{texts:?}");
    let v = gcs.named("lw_rp_val");
    assert!(v.len() == 1 && v[0].1.is_finite(), "{v:?}");
    // The goal reached is the new one: the last position is in its cell.
    let last = last_position(&gcs);
    let m = mission();
    let cell = |p: [f64; 2]| (m.grid.x.clamped_index(p[0]), m.grid.y.clamped_index(p[1]));
    assert_eq!(cell(last), cell(NEW_GOAL), "ended at {last:?}: {texts:?}");

    // Restart with the same mission file and policy path: the replanned plan is flown.
    let sitl = start_sitl("I", 20.0).await;
    let config = leeway::daemon::FlyConfig {
        fc: format!("udpout:{}", sitl.addr).parse().unwrap(),
        ..config
    };
    let daemon = start_daemon(config).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    assert_eq!(download(&mut gcs).await, NEW_GOAL);
    assert!(
        gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
            .await
    );
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    // The restart says which destination it flies, to the station that starts it, and
    // publishes it every second.
    // (It goes out with the start's answer: it may be in already.)
    let said = |g: &Gcs| {
        g.statustexts()
            .iter()
            .any(|t| t.contains("restart flies the replanned goal"))
    };
    assert!(
        said(&gcs)
            || gcs
                .until(5.0, |m| is_text(m, "restart flies the replanned goal"))
                .await,
        "{:?}",
        gcs.statustexts()
    );
    assert!(
        gcs.until(5.0, |m| matches!(m, MavMessage::NAMED_VALUE_FLOAT(n)
            if n.name.to_str().unwrap_or("") == "lw_goal_y"))
            .await
    );
    assert!((gcs.named("lw_goal_y").last().unwrap().1 - 45.0).abs() < 0.05);
    let (summary, texts) = finish_at_goal(&mut gcs, daemon, sitl).await;
    assert_eq!(summary.phase, Phase::Hold(HoldReason::GoalReached));
    assert!(
        !texts.iter().any(|t| t.starts_with("replanned")),
        "{texts:?}"
    );
    let last = last_position(&gcs);
    assert_eq!(cell(last), cell(NEW_GOAL), "ended at {last:?}: {texts:?}");
}

/// The newest position the SITL reported, in the mission's frame (through its EKF origin).
fn last_position(gcs: &Gcs) -> [f64; 2] {
    let frame = sitl_frame(&mission());
    gcs.seen
        .iter()
        .rev()
        .find_map(|(_, m)| match m {
            MavMessage::LOCAL_POSITION_NED(p) => {
                let [x, y, _] = frame.to_mission([p.x, p.y, p.z].map(f64::from));
                Some([x, y])
            }
            _ => None,
        })
        .expect("a position")
}

/// A pymavlink ground station (`tests/gcs/gcs_mission.py`) uploads the new destination on
/// the signed link (an unsigned upload gets no answer) and downloads it back.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymavlink_uploads_a_destination_on_the_signed_link() {
    let (dir, policy) = private_policy();
    let key = dir.path().join("key.hex");
    std::fs::write(&key, format!("{}\n", "5a".repeat(32))).unwrap();
    // A key others may read is refused: the owner's alone.
    std::fs::set_permissions(&key, std::os::unix::fs::PermissionsExt::from_mode(0o600)).unwrap();
    // In the FC's local frame (no site): no flight controller answers this daemon.
    let daemon = ground_only(RawFlyConfig {
        mission: Some(siteless_mission(dir.path())),
        policy: Some(policy.clone()),
        signing_key: Some(key.clone()),
        ..Default::default()
    })
    .await;
    let port = daemon.gcs_addr.port();
    let v = tokio::task::spawn_blocking(move || {
        run_script(
            "gcs_mission.py",
            vec![
                "--port".into(),
                port.to_string(),
                "--key-file".into(),
                key.to_str().unwrap().into(),
                "--x".into(),
                NEW_GOAL[0].to_string(),
                "--y".into(),
                NEW_GOAL[1].to_string(),
            ],
        )
    })
    .await
    .unwrap();
    let summary = daemon.stop().await;
    assert_eq!(v["downloaded"][0], -95.0, "{v}");
    assert_eq!(v["downloaded"][1], 45.0, "{v}");
    assert!(
        summary.gcs_stats.rx_unsigned >= 1,
        "{:?}",
        summary.gcs_stats
    );
    assert!(leeway::daemon::resume::record_path(&policy).exists());
}

/// The learned free stream at the end of a learning flight, and the status texts.
struct Learned {
    speed: f32,
    towards_deg: f32,
    se: f32,
    texts: Vec<String>,
}

/// Fly the terrain:0.4 policy (towards 0) from start I in the SITL run with `sitl_args` (its
/// wind), 20x; expect a wind replan asked within 120 s and switched within 60 s more, then
/// one more second of learned values.
async fn fly_learning(sitl_args: &[&str]) -> Learned {
    let Rig {
        _dir,
        sitl,
        daemon,
        mut gcs,
        ..
    } = rig(sitl_args).await;
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    let wind_text = |m: &MavMessage, prefix: &str| matches!(m, MavMessage::STATUSTEXT(t) if t.text.to_str().unwrap_or("").starts_with(prefix));
    assert!(
        gcs.until(120.0, |m| wind_text(m, "replanning: wind "))
            .await,
        "{:?}",
        gcs.statustexts()
    );
    assert!(
        gcs.until(60.0, |m| wind_text(m, "replanned: wind ")).await,
        "{:?}",
        gcs.statustexts()
    );
    // One more second of values after the switch.
    let mut seen = 0;
    gcs.until(10.0, |m| {
        seen += usize::from(matches!(m, MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().unwrap_or("").starts_with("lw_lw_se")));
        seen >= 2
    })
    .await;
    let last = |name: &str| {
        gcs.named(name)
            .last()
            .unwrap_or_else(|| panic!("no {name}"))
            .1
    };
    let learned = Learned {
        speed: last("lw_lw_spd"),
        towards_deg: last("lw_lw_dir"),
        se: last("lw_lw_se"),
        texts: gcs.statustexts(),
    };
    eprintln!(
        "learned {:.3} m/s towards {:.1} deg ± {:.3}; {:?}",
        learned.speed,
        learned.towards_deg,
        learned.se,
        learned
            .texts
            .iter()
            .filter(|t| t.contains("wind"))
            .collect::<Vec<_>>()
    );
    daemon.stop().await;
    sitl.stop().await;
    learned
}

/// Degrees from `want` to `got`, in (-180, 180].
fn turn_deg(got: f32, want: f64) -> f64 {
    (f64::from(got) - want + 180.0).rem_euclid(360.0) - 180.0
}

/// The SITL's air stronger than the plan's (the hills' analytic 0.7 m/s against the terrain
/// policy's 0.4, both towards 0; start I stays in the lee, so the vehicle waits in calm air):
/// the daemon learns it from the SITL's wind measurements (`lw_lw_*` near the truth at cruise
/// height, 0.8-0.85 of the 10-m nominal speed in the in-process eval) and replans with it,
/// announcing and switching a wind replan.
#[tokio::test]
async fn the_daemon_learns_a_stronger_wind_and_replans_with_it() {
    let l = fly_learning(&["--wind", "analytic:0.7"]).await;
    let (spd, dir, se) = (l.speed, l.towards_deg, l.se);
    assert!((0.45..0.8).contains(&spd), "learned speed {spd} ± {se}");
    assert!(turn_deg(dir, 0.0).abs() < 10.0, "learned direction {dir}");
    assert!(se > 0.0 && se < 0.2, "learned σ {se}");
}

/// The SITL's air turned 30° from the plan's (analytic 0.4 m/s towards 30 against the terrain
/// policy's 0.4 towards 0: a 0.2 m/s vector difference at cruise height, twice the margin).
/// The turned wind moves hill A's lee off start I, so the vehicle drifts north-east from the
/// moment the SITL starts: from start I itself (5 m from the north edge) it leaves the area
/// before the daemon engages, and from 30 m further south the policy (expecting calm there)
/// flies it into hill A (in-process too: `leeway eval`, this truth, start (65, 5): crash at
/// 39 s). The flight starts at (60, -60) instead (`--start-offset -35,-65`), in air the plan
/// calls exposed west of hill A, 40 m from the north edge; in-process the fixed plan reaches
/// the goal from there in 235 s along y = -55..-10. The daemon learns the turned direction
/// and replans with it.
#[tokio::test]
async fn the_daemon_learns_a_turned_wind_and_replans_with_it() {
    let l = fly_learning(&["--wind", "analytic:0.4:30", "--start-offset", "-35,-65"]).await;
    let (spd, dir, se) = (l.speed, l.towards_deg, l.se);
    assert!(
        turn_deg(dir, 30.0).abs() < 10.0,
        "learned direction {dir} (the SITL's 30)"
    );
    assert!((0.25..0.5).contains(&spd), "learned speed {spd} ± {se}");
    assert!(se > 0.0 && se < 0.2, "learned σ {se}");
    // The replan asked for the turned wind (the text names its direction).
    let asked = l
        .texts
        .iter()
        .find(|t| t.starts_with("replanning: wind "))
        .expect("a wind replan asked");
    let towards: f32 = asked
        .split("towards ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|d| d.parse().ok())
        .unwrap_or_else(|| panic!("no direction in {asked:?}"));
    assert!(turn_deg(towards, 30.0).abs() < 10.0, "{asked}");
}

/// `PARAM_SET name = v`; the value the daemon echoes (the one in force).
async fn set_param(gcs: &mut Gcs, name: &str, v: f32) -> f32 {
    gcs.send(&crate::ground_link::param_set(name, v)).await;
    let mut echo = None;
    gcs.until(5.0, |m| {
        if let MavMessage::PARAM_VALUE(p) = m {
            if p.param_id.to_str().unwrap_or("") == name {
                echo = Some(p.param_value);
            }
        }
        echo.is_some()
    })
    .await;
    echo.unwrap_or_else(|| panic!("no PARAM_VALUE {name}: {:?}", gcs.statustexts()))
}

/// The operator pins the wind by parameter on an idle daemon over loopback UDP: the pin's
/// start values are the plan's own free stream; `LW_WPIN 1` replans once with the pinned
/// speed and direction (switched at once: not flying), the pin's wind is refused while
/// pinned, and `LW_WPIN 0` resumes learning, each said to the ground station; a restart
/// resumes the pinned (wind-replanned) policy.
#[tokio::test]
async fn the_operator_pins_the_wind_by_parameter_and_unpins_it() {
    let Rig {
        _dir,
        sitl,
        config,
        daemon,
        mut gcs,
    } = rig(&[]).await;
    let text = |m: &MavMessage, prefix: &str| matches!(m, MavMessage::STATUSTEXT(t) if t.text.to_str().unwrap_or("").starts_with(prefix));
    // Each set is echoed with the value now in force; the plan's own wind to start with.
    assert_eq!(set_param(&mut gcs, "LW_WPIN_SPD", 0.6).await, 0.6);
    assert_eq!(set_param(&mut gcs, "LW_WPIN_DIR", 30.0).await, 30.0);
    assert_eq!(set_param(&mut gcs, "LW_WPIN", 1.0).await, 1.0);
    for want in [
        "replanning: pinned wind 0.60 m/s towards 30 deg",
        "replanned: wind 0.60 m/s towards 30 deg",
    ] {
        assert!(
            gcs.until(120.0, |m| text(m, want)).await,
            "{want}: {:?}",
            gcs.statustexts()
        );
    }
    // While pinned, its wind is refused (the value in force echoed, the reason said).
    assert_eq!(set_param(&mut gcs, "LW_WPIN_DIR", 90.0).await, 30.0);
    assert!(
        gcs.until(5.0, |m| text(m, "LW_WPIN_DIR refused: set LW_WPIN 0 first"))
            .await
            || gcs
                .statustexts()
                .contains(&"LW_WPIN_DIR refused: set LW_WPIN 0 first".to_string()),
        "{:?}",
        gcs.statustexts()
    );
    assert_eq!(set_param(&mut gcs, "LW_WPIN", 0.0).await, 0.0);
    assert!(
        gcs.until(10.0, |m| text(m, "wind pin off: learning resumes"))
            .await,
        "{:?}",
        gcs.statustexts()
    );
    let pinned_replans = gcs
        .statustexts()
        .iter()
        .filter(|t| t.starts_with("replanning: pinned wind"))
        .count();
    assert_eq!(pinned_replans, 1, "one replan per pin");
    daemon.stop().await;
    sitl.stop().await;
    // A restart flies the pinned plan: the wind replan was saved beside the policy like a
    // destination one, and its record resumes it.
    let (m, p) = leeway::daemon::load(&config).unwrap();
    assert_eq!(m.destination, mission().destination);
    assert!(
        matches!(p.meta.wind_rule, Some(leeway::wind::WindRule::Terrain { speed, towards_deg })
            if (speed - 0.6).abs() < 1e-6 && (towards_deg - 30.0).abs() < 1e-6),
        "{:?}",
        p.meta.wind_rule
    );
}
