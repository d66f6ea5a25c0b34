//! The `ardupilot-blimp` profile end to end on loopback, against a fake ArduPilot Blimp (a
//! real UDP socket on 127.0.0.1 that answers the parameter protocol, arming and mode
//! changes as the real firmware was measured to, `results/ardupilot-blimp/firmware-probe.md`):
//! the parameters are read before engaging and an unusable one refuses the start naming it;
//! the setpoints arrive as RC_CHANNELS_OVERRIDE from system 255 (MAV_GCS_SYSID) with the
//! FC's own stick scaling; a pilot's mode switch ends the flight with exactly one release
//! frame, a pilot's override with none. (The real firmware: `tests/interop_ardupilot.rs`.)

use crate::support::*;
use leeway::daemon::{self, RawFlyConfig};
use leeway::fc::ardupilot;
use leeway::link::dialect::*;
use leeway::link::{LinkConfig, MavHeader, UdpLink};
use leeway::pilot::phase::{Phase, Takeover};
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// The fake's parameters: ArduPilot's Blimp SITL's, with full scales large enough for the
/// paper mission (surge 1 m/s plus the 0.4 m/s designated wind fed forward, hill B's flank).
fn params() -> BTreeMap<String, f32> {
    let mut p = ardupilot::blimp_sitl_params();
    p.insert("MAX_VEL_XY".into(), 1.6);
    p.insert("MAX_VEL_Z".into(), 8.0);
    p
}

/// A fake ArduPilot Blimp: a heartbeat and telemetry every step (100 ms of its clock), the
/// parameter protocol (no reply for an unknown name, as the firmware), arm and DO_SET_MODE
/// acknowledged and applied; every RC_CHANNELS_OVERRIDE recorded.
struct FakeBlimp {
    link: UdpLink,
    peer: Option<SocketAddr>,
    params: BTreeMap<String, f32>,
    mode: u32,
    armed: bool,
    t_ms: u32,
    /// (header, channels 1-4, fake time ms)
    overrides: Vec<(MavHeader, [u16; 4], u32)>,
}

impl FakeBlimp {
    async fn open(params: BTreeMap<String, f32>) -> FakeBlimp {
        let link = UdpLink::open(&"udpin:127.0.0.1:0".parse().unwrap(), LinkConfig::new(1, 1))
            .await
            .unwrap();
        FakeBlimp {
            link,
            peer: None,
            params,
            mode: 3, // LOITER: where the real one is 2 s after boot (its receiver's switch)
            armed: false,
            t_ms: 40_000,
            overrides: Vec::new(),
        }
    }

    async fn send(&self, m: MavMessage) {
        if let Some(p) = self.peer {
            let _ = self.link.send_to(p, &m).await;
        }
    }

    /// One step: take in what arrives within 20 ms of wall time, then 100 ms of vehicle time
    /// pass and the heartbeat, the position (at `z`) and the attitude go out.
    async fn step(&mut self, z: f32) {
        let until = tokio::time::Instant::now() + Duration::from_millis(20);
        while let Ok(Ok(d)) = tokio::time::timeout_at(until, self.link.recv()).await {
            self.peer = Some(d.from);
            for f in d.frames {
                if let leeway::link::Content::Message(m) = f.content {
                    self.take(f.header, m).await;
                }
            }
        }
        self.t_ms += 100;
        let base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | if self.armed {
                MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            } else {
                MavModeFlag::empty()
            };
        self.send(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.mode,
            mavtype: MavType::MAV_TYPE_AIRSHIP,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: base,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }))
        .await;
        self.send(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: self.t_ms,
            x: 95.0,
            y: 5.0,
            z,
            ..Default::default()
        }))
        .await;
        self.send(MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: self.t_ms,
            yaw: std::f32::consts::PI,
            ..Default::default()
        }))
        .await;
    }

    async fn take(&mut self, h: MavHeader, m: MavMessage) {
        match m {
            MavMessage::PARAM_REQUEST_READ(p) => {
                let name = p
                    .param_id
                    .to_str()
                    .unwrap_or("")
                    .trim_end_matches('\0')
                    .to_string();
                if let Some(&v) = self.params.get(&name) {
                    self.send(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                        param_value: v,
                        param_count: self.params.len() as u16,
                        param_index: 0,
                        param_id: name.as_str().into(),
                        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
                    }))
                    .await;
                }
            }
            MavMessage::COMMAND_LONG(c) => {
                match c.command {
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => self.armed = c.param1 == 1.0,
                    MavCmd::MAV_CMD_DO_SET_MODE => self.mode = c.param2 as u32,
                    _ => {}
                }
                self.send(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result: MavResult::MAV_RESULT_ACCEPTED,
                    progress: 0,
                    result_param2: 0,
                    target_system: h.system_id as u8,
                    target_component: h.component_id,
                }))
                .await;
            }
            MavMessage::RC_CHANNELS_OVERRIDE(r) => self.overrides.push((
                h,
                [r.chan1_raw, r.chan2_raw, r.chan3_raw, r.chan4_raw],
                self.t_ms,
            )),
            _ => {}
        }
    }
}

/// Start I of the paper mission lies 5.85 m above the datum; the cruise is 5 m above that.
const CRUISE_Z: f32 = -10.85;

fn blimp_config(fc: SocketAddr) -> leeway::daemon::FlyConfig {
    fly_config(
        fc,
        RawFlyConfig {
            fc_profile: Some(leeway::fc::FcProfile::ArdupilotBlimp),
            autostart: Some(true),
            ..Default::default()
        },
    )
}

/// [`blimp_config`] for the fake Blimp: it sends no EKF origin, so it flies the paper mission
/// without its site (in the FC's local frame), as these tests of the profile's overrides do.
fn fake_blimp_config(fc: SocketAddr) -> leeway::daemon::FlyConfig {
    let mut c = blimp_config(fc);
    c.mission = local_mission_path().to_path_buf();
    c
}

type Task = tokio::task::JoinHandle<Result<daemon::Summary, daemon::DaemonError>>;

/// The daemon, its stop and its ground link's address.
async fn spawn(
    config: leeway::daemon::FlyConfig,
) -> (tokio::sync::oneshot::Sender<()>, Task, SocketAddr) {
    let (stop, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let (mission, policy) = daemon::load(&config).unwrap();
    let (fc, gcs) = daemon::open_links(&config).await.unwrap();
    let gcs_addr = gcs.local_addr().unwrap();
    let task = tokio::spawn(async move {
        daemon::run(&mission, &policy, &config, fc, gcs, async {
            let _ = stop_rx.await;
        })
        .await
    });
    (stop, task, gcs_addr)
}

/// Step the fake until `done` (at most `steps` steps and 60 s of wall time).
async fn step_until(
    fc: &mut FakeBlimp,
    z: f32,
    steps: usize,
    done: impl Fn(&FakeBlimp) -> bool,
) -> bool {
    let wall = Instant::now();
    for _ in 0..steps {
        if done(fc) {
            return true;
        }
        if wall.elapsed() > Duration::from_secs(60) {
            break;
        }
        fc.step(z).await;
    }
    done(fc)
}

/// Stop the daemon (bounded) and return its summary.
async fn stop_daemon(stop: tokio::sync::oneshot::Sender<()>, task: Task) -> daemon::Summary {
    let _ = stop.send(());
    let r = tokio::time::timeout(Duration::from_secs(20), task).await;
    r.expect("the daemon stops")
        .unwrap()
        .expect("it ran without error")
}

/// Step the fake until the daemon has armed it, switched it to VELOCITY and sent `n`
/// overrides (bounded); a daemon that stopped instead fails the test with its error.
async fn until_flying(fc: &mut FakeBlimp, z: f32, n: usize, task: &Task) {
    let flying = step_until(fc, z, 1500, |f| {
        f.armed && f.mode == 2 && f.overrides.len() >= n || task.is_finished()
    })
    .await;
    assert!(!task.is_finished(), "the daemon stopped before flying");
    assert!(
        flying,
        "not armed in VELOCITY with overrides: armed {} mode {} overrides {}",
        fc.armed,
        fc.mode,
        fc.overrides.len()
    );
}

/// A pilot's `RC_CHANNELS_OVERRIDE` to the vehicle (1/1): `pitch` on channel 2, `yaw` on
/// channel 4 (`UINT16_MAX`: left as it is), every other channel left as it is.
fn station_override(pitch: u16, yaw: u16) -> MavMessage {
    MavMessage::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA {
        chan1_raw: u16::MAX,
        chan2_raw: pitch,
        chan3_raw: u16::MAX,
        chan4_raw: yaw,
        chan5_raw: u16::MAX,
        chan6_raw: u16::MAX,
        chan7_raw: u16::MAX,
        chan8_raw: u16::MAX,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

#[tokio::test]
async fn blimp_unusable_parameters_refuse_the_start_naming_them() {
    for (name, value) in [
        ("SIMPLE_MODE", 1.0),
        ("MAX_VEL_XY", 0.2),
        // The surge fits 0.9 × 1.2, the surge plus the wind fed forward (1.4 m/s) does not.
        ("MAX_VEL_XY", 1.2),
        ("RC_OPTIONS", 2.0),
    ] {
        let mut p = params();
        p.insert(name.into(), value);
        let mut fc = FakeBlimp::open(p).await;
        let (_stop, task, _) = spawn(fake_blimp_config(fc.link.local_addr().unwrap())).await;
        step_until(&mut fc, CRUISE_Z, 500, |_| task.is_finished()).await;
        assert!(task.is_finished(), "{name}: the daemon did not refuse");
        let e = task.await.unwrap().unwrap_err().to_string();
        assert!(e.contains(name) && e.contains("refused"), "{name}: {e}");
        assert!(
            fc.overrides.is_empty() && !fc.armed,
            "{name}: nothing may be commanded"
        );
    }
}

#[tokio::test]
async fn blimp_flies_on_overrides_from_the_gcs_sysid_and_a_mode_switch_releases_once() {
    let mut fc = FakeBlimp::open(params()).await;
    let (stop, task, _) = spawn(fake_blimp_config(fc.link.local_addr().unwrap())).await;
    // One metre below the cruise height: the height loop climbs.
    let z = CRUISE_Z + 1.0;
    until_flying(&mut fc, z, 30, &task).await;
    let armed_at = fc.t_ms;
    for (h, ch, _) in &fc.overrides {
        assert_eq!(
            (h.system_id, h.component_id),
            (255, 191),
            "override from {h:?}"
        );
        assert_eq!(ch[0], 1500, "roll is neutral");
        assert!(ch[3] >= 1000 && ch[3] <= 2000);
    }
    // Start I is calm in the designated wind (hill A is upwind), so nothing is fed forward:
    // surge 1.0 of MAX_VEL_XY 1.6 through RC2 (DZ 20): 1520 + 0.625 × 480 = 1820 µs; the
    // climb 0.3 m/s (k 0.3 × 1 m) of MAX_VEL_Z 8 through RC3 (DZ 30): 1530 + 0.0375 × 470 ≈ 1548.
    let (_, last, _) = *fc.overrides.last().unwrap();
    assert_eq!(last[1], 1820);
    assert_eq!(last[2], 1548);
    // Overrides at the setpoint rate (10 Hz of vehicle time): about one per 100 ms step.
    let span = fc.overrides.last().unwrap().2 - fc.overrides[0].2;
    let rate = (fc.overrides.len() - 1) as f64 / (span as f64 / 1000.0);
    assert!((7.0..=13.0).contains(&rate), "overrides at {rate} Hz");
    // The pilot's radio switches to MANUAL.
    fc.mode = 1;
    let before = fc.overrides.len();
    step_until(&mut fc, z, 40, |_| false).await;
    let after: Vec<[u16; 4]> = fc.overrides[before..].iter().map(|o| o.1).collect();
    let releases = after.iter().filter(|c| **c == [0, 0, 0, 0]).count();
    assert_eq!(
        releases, 1,
        "exactly one release frame after the mode switch: {after:?}"
    );
    assert_eq!(
        after.last(),
        Some(&[0, 0, 0, 0]),
        "nothing after the release: {after:?}"
    );
    assert!(after.len() <= 3, "the daemon stopped at once: {after:?}");
    assert!(fc.t_ms > armed_at);
    let s = stop_daemon(stop, task).await;
    assert_eq!(s.phase, Phase::PilotOverride(Takeover::ModeChanged(1)));
    assert_eq!(
        fc.mode, 1,
        "the daemon never switches the pilot's mode back"
    );
}

#[tokio::test]
async fn blimp_pilot_override_from_a_station_ends_the_flight_without_a_release() {
    let mut fc = FakeBlimp::open(params()).await;
    let (stop, task, gcs_addr) = spawn(fake_blimp_config(fc.link.local_addr().unwrap())).await;
    let gcs = Gcs::open(gcs_addr).await;
    until_flying(&mut fc, CRUISE_Z, 10, &task).await;
    // The pilot's station (system 255, component 190) overrides the pitch through the daemon.
    let pilot = station_override(1000, u16::MAX);
    gcs.send(&pilot).await;
    let before = fc.overrides.len();
    let pilots = |f: &FakeBlimp| {
        f.overrides[before..]
            .iter()
            .any(|o| o.0.component_id == 190)
    };
    assert!(
        step_until(&mut fc, CRUISE_Z, 200, pilots).await,
        "the pilot's override reached the FC"
    );
    step_until(&mut fc, CRUISE_Z, 30, |_| false).await;
    let ours: Vec<[u16; 4]> = fc.overrides[before..]
        .iter()
        .filter(|o| o.0.component_id == 191)
        .map(|o| o.1)
        .collect();
    assert!(
        !ours.contains(&[0, 0, 0, 0]),
        "no release after a pilot's override: {ours:?}"
    );
    assert!(ours.len() <= 3, "the daemon stopped at once: {ours:?}");
    let s = stop_daemon(stop, task).await;
    assert_eq!(
        s.phase,
        Phase::PilotOverride(Takeover::RcOverride(255, 190))
    );
}

/// Our SITL in its `ardupilot-blimp` profile (`leeway-sitl --fc-profile ardupilot-blimp`): the
/// daemon reads its parameters, arms it, switches it to VELOCITY and flies the paper mission
/// from start I to the goal on RC overrides alone (the SITL drops position targets, as the
/// firmware does), in the SITL's analytic wind, which the profile does not measure: the
/// decisions fly the designated wind and say so, and feed it forward onto the sticks. The
/// `expected` rule: from start I in this wind the `paper` rule passes beside the goal cell
/// and leaves the area, fed forward or not (`leeway eval --seeds 0 --truth analytic:0.4
/// --fc-profile ardupilot-blimp`: 11 of the 12 nominal rows reach the goal fed forward, 4 of
/// 12 plain).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn blimp_profile_of_our_sitl_is_flown_to_the_goal_on_overrides() {
    let sitl = start_sitl_with(
        "I",
        15.0,
        &[
            "--fc-profile",
            "ardupilot-blimp",
            "--fc-param",
            "MAV_GCS_SYSID=200",
        ],
    )
    .await;
    let mut config = blimp_config(sitl.addr);
    config.settings.rule = leeway::pilot::decision::Rule::Expected;
    let daemon = start_daemon(config).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    // Each RC_CHANNELS report with the sticks the daemon should have sent at the newest
    // position and heading before it: the designated wind there fed forward.
    let mut rc: Vec<([u16; 4], [u16; 2])> = Vec::new();
    let mut at: Option<([f64; 2], f64)> = None;
    let mut min_agl = f64::INFINITY;
    let terrain = mission().terrain;
    let frame = sitl_frame(&mission());
    let policy = policy();
    let sticks = ardupilot::check(
        &leeway_sitl::vehicle::blimp::default_params(),
        &leeway::fc::demands(&mission(), 10.0, 1, policy.wind()),
    )
    .unwrap();
    let ended = gcs
        .until(150.0, |m| {
            if let (MavMessage::RC_CHANNELS(c), Some((p, yaw))) = (m, at) {
                let g = ardupilot::ground_velocity(1.0, Some(policy.wind_at(p[0], p[1])), yaw);
                let f = sticks.frame(&Default::default(), sticks.limit(g).0, None, 0.0);
                rc.push((
                    [c.chan1_raw, c.chan2_raw, c.chan3_raw, c.chan4_raw],
                    [f[0], f[1]],
                ));
            }
            if let MavMessage::ATTITUDE(a) = m {
                at = at.map(|(p, _)| (p, a.yaw as f64));
            }
            if let MavMessage::LOCAL_POSITION_NED(l) = m {
                // The SITL's local frame, placed in the mission's by its EKF origin.
                let [x, y, z] = frame.to_mission([l.x as f64, l.y as f64, l.z as f64]);
                let ground = leeway::terrain::HeightMap::height(&terrain, x, y);
                min_agl = min_agl.min(-z - ground);
                at = Some(([x, y], at.map_or(f64::NAN, |(_, y)| y)));
            }
            is_text(m, "goal reached")
                || is_text(m, "hold:")
                || is_text(m, "CRASH")
                || is_text(m, "refused")
        })
        .await;
    let summary = daemon.stop().await;
    let sim = sitl.stop().await;
    let texts = gcs.statustexts();
    assert!(ended, "{texts:?}");
    assert_eq!(
        summary.phase,
        Phase::Hold(leeway::pilot::phase::HoldReason::GoalReached),
        "{texts:?}"
    );
    // (The wind-source STATUSTEXT goes out at engaging, before this station is necessarily
    // a peer of the daemon's ground link: `profile::tests` checks it.)
    // Everything went as overrides from MAV_GCS_SYSID (200 here, read from the SITL):
    // nothing was dropped, no position target was sent.
    let a = sim.autopilot;
    assert!(a.overrides > 100, "{a:?}");
    assert_eq!(
        (a.overrides_dropped, a.setpoints_dropped, a.setpoints),
        (0, 0, 0),
        "{a:?}"
    );
    // The FC flew our sticks, the designated wind fed forward: roll and pitch within a few µs
    // of the ground velocity the paper's airship would have there (a report can straddle a
    // cell boundary or a turn, so most, not all). Through the calm cells the pitch is the
    // surge alone (1820 µs) and roll neutral; through the windy ones they are not.
    let close = |c: &([u16; 4], [u16; 2])| {
        (c.0[0] as i32 - c.1[0] as i32).abs() <= 3 && (c.0[1] as i32 - c.1[1] as i32).abs() <= 3
    };
    let agree = rc.iter().filter(|c| close(c)).count();
    assert!(
        agree * 10 > rc.len() * 9,
        "{agree} of {} reports fly the fed-forward sticks: {:?}",
        rc.len(),
        &rc[rc.len().saturating_sub(5)..]
    );
    let fed = rc
        .iter()
        .filter(|c| close(c) && c.1 != [1500, 1820])
        .count();
    let plain = rc.iter().filter(|c| c.0[..2] == [1500, 1820]).count();
    assert!(
        fed > 20 && plain > 20,
        "fed forward {fed}, plain {plain} of {}",
        rc.len()
    );
    // The companion's height loop on the throttle holds the cruise height (5 m) above the
    // terrain: never below 4 m.
    assert!(min_agl > 4.0, "lowest {min_agl:.2} m above the terrain");
    eprintln!(
        "blimp profile: {} decisions, lowest {min_agl:.2} m AGL, sim {:.0} s, {} overrides",
        summary.decisions.len(),
        sim.sim_time_s,
        a.overrides
    );
}

/// Our SITL's parameters decide: with SIMPLE_MODE 1 the daemon refuses before commanding
/// anything, naming the parameter it read from the SITL.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn blimp_profile_of_our_sitl_refuses_simple_mode() {
    let sitl = start_sitl_with(
        "I",
        15.0,
        &[
            "--fc-profile",
            "ardupilot-blimp",
            "--fc-param",
            "SIMPLE_MODE=1",
        ],
    )
    .await;
    let (_stop, task, _) = spawn(blimp_config(sitl.addr)).await;
    let r = tokio::time::timeout(Duration::from_secs(30), task)
        .await
        .expect("the daemon stops by itself")
        .unwrap();
    let sim = sitl.stop().await;
    let e = r.unwrap_err().to_string();
    assert!(e.contains("SIMPLE_MODE") && e.contains("refused"), "{e}");
    assert_eq!(
        (sim.autopilot.overrides, sim.autopilot.commands),
        (0, 0),
        "{:?}",
        sim.autopilot
    );
}

/// The `leeway` profile against our SITL with `--no-wind-report` (a flight controller that
/// sends neither WIND nor WIND_COV): the daemon flies the designated wind until its own
/// estimate from the ground velocity and the held surge is ready, says so, and reaches the
/// goal in the SITL's analytic wind.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn leeway_profile_without_a_wind_report_flies_on_the_companion_estimate() {
    let sitl = start_sitl_with("I", 15.0, &["--no-wind-report"]).await;
    let daemon = start_daemon(fly_config(
        sitl.addr,
        RawFlyConfig {
            autostart: Some(true),
            ..Default::default()
        },
    ))
    .await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    let ended = gcs
        .until(150.0, |m| {
            is_text(m, "goal reached") || is_text(m, "hold:") || is_text(m, "CRASH")
        })
        .await;
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    let texts = gcs.statustexts();
    assert!(ended, "{texts:?}");
    assert_eq!(
        summary.phase,
        Phase::Hold(leeway::pilot::phase::HoldReason::GoalReached),
        "{texts:?}"
    );
    // Within the grace time at engaging the FC's wind is not yet decided (no source said);
    // an engaging after it (the mission has a site: the start waits for the EKF origin, which
    // at 15x can take longer than the grace's 2 s of vehicle time) first says the designated
    // wind alone is flown. Once it is ready the estimate is announced, once.
    let src: Vec<&String> = texts.iter().filter(|t| t.contains("wind source")).collect();
    let estimate = "leeway: wind source: estimate";
    assert!(
        src == [estimate] || src == ["leeway: wind source: designated only", estimate],
        "{texts:?}"
    );
    let values: Vec<f32> = gcs.named("lw_wsrc").iter().map(|v| v.1).collect();
    assert_eq!(
        values.iter().filter(|v| **v == 2.0).count(),
        1,
        "{values:?}"
    );
    assert_eq!(values.last(), Some(&2.0), "{values:?}");
    // Every decision had a finite wind to decide with (designated first, then estimated).
    let winds: Vec<[f64; 2]> = summary.decisions.iter().map(|d| d.measured.wind).collect();
    assert!(winds.iter().flatten().all(|w| w.is_finite()), "{winds:?}");
    eprintln!("companion: decisions' winds {winds:?}");
}

/// A pilot's station on its OWN link to the flight controller (system 255 like the daemon's
/// overrides, talking to our SITL directly: the daemon never hears it) overrides the pitch
/// and yaw sticks. ArduPilot's last writer wins, so the FC's `RC_CHANNELS` shows the
/// station's pulses; the daemon's stick watch ends the flight as a pilot override naming the
/// channel, sends no release (it would cancel the pilot's override) and no more overrides.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn blimp_sticks_overridden_on_a_link_the_daemon_does_not_hear_end_the_flight() {
    // 5x: the station's frames (every 10 ms of wall time, 20 Hz of vehicle time) come
    // faster than the daemon's (10 Hz of vehicle time), as a pilot's joystick would.
    let sitl = start_sitl_with("I", 5.0, &["--fc-profile", "ardupilot-blimp"]).await;
    let relay = Relay::start(sitl.addr).await;
    let t0 = Instant::now();
    let daemon = start_daemon(blimp_config(relay.front)).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    // Flying on our sticks: the FC reports our cruise pitch (1820 µs, the start's calm cells)
    // a few times.
    let mut cruising = 0;
    let flying = gcs
        .until(90.0, |m| {
            if matches!(m, MavMessage::RC_CHANNELS(c) if (1800..=1840).contains(&c.chan2_raw)) {
                cruising += 1;
            }
            cruising >= 5
        })
        .await;
    assert!(flying, "never flew our sticks: {:?}", gcs.statustexts());
    // The pilot's station: straight to the SITL, system 255 component 190.
    let station = Gcs::connect(&format!("udpout:{}", sitl.addr).parse().unwrap()).await;
    let pilot = station_override(1700, 1400);
    let wall = Instant::now();
    let mut sent = 0;
    let mut ended_at = None;
    while sent < 3000 && wall.elapsed() < Duration::from_secs(30) {
        station.send(&pilot).await;
        sent += 1;
        if sent % 50 == 0 {
            gcs.send(&gcs_heartbeat()).await;
        }
        if gcs.until(0.01, |m| is_text(m, "not ours")).await {
            ended_at = Some(Instant::now());
            break;
        }
    }
    let texts = gcs.statustexts();
    let ended_at = ended_at.unwrap_or_else(|| panic!("no takeover after {sent} frames: {texts:?}"));
    // The pilot flies on; the daemon stays out of it.
    for _ in 0..100 {
        station.send(&pilot).await;
        gcs.until(0.02, |_| false).await;
    }
    let is_override = |m: &MavMessage| matches!(m, MavMessage::RC_CHANNELS_OVERRIDE(_));
    let after = relay.daemon_sent(ended_at, None, is_override);
    let late = relay.daemon_sent(ended_at + Duration::from_secs(1), None, is_override);
    let releases = relay.daemon_sent(t0, None, |m| {
        matches!(m, MavMessage::RC_CHANNELS_OVERRIDE(r)
            if [r.chan1_raw, r.chan2_raw, r.chan3_raw, r.chan4_raw] == [0; 4])
    });
    let summary = daemon.stop().await;
    let sim = sitl.stop().await;
    let texts = gcs.statustexts();
    assert_eq!(
        summary.phase,
        Phase::PilotOverride(Takeover::Sticks {
            channel: 2,
            pulse_us: 1700
        }),
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("pilot override: channel 2 flies 1700 us, not ours")),
        "{texts:?}"
    );
    assert!(gcs.named("lw_phase").iter().any(|v| v.1 == 5.0));
    assert!(after <= 3, "{after} overrides after the takeover");
    assert_eq!(late, 0, "overrides a second after the takeover");
    assert_eq!(releases, 0, "no release frame");
    assert_eq!(sim.autopilot.overrides_dropped, 0, "{:?}", sim.autopilot);
    eprintln!(
        "stick watch: takeover after {sent} station frames, {:.0} ms of wall time",
        (ended_at - wall).as_secs_f64() * 1000.0
    );
}
