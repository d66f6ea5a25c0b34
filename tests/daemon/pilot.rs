//! The pilot is always in charge: a disarm, a mode change (also during the telemetry-loss
//! failsafe), another station's RC override, a vehicle that refuses to arm or never answers.
//! Each ends the daemon's flight without a fight: no setpoints, no arm or mode command reach
//! the vehicle afterwards (checked at the relay), the vehicle's own heartbeats (read straight
//! from the SITL by the pilot's station) show the pilot's state for 60 s of vehicle time, and
//! a ground station's resume flies again, arming / guiding once. The routed-link mode change
//! with a pymavlink station is in `pymavlink.rs`.

use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::link::messages;
use leeway::pilot::guidance::ENGAGE_REQUESTS;
use leeway::pilot::phase::Phase;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Speed-up of these flights: modest, the machine is loaded.
const SPEEDUP: f64 = 20.0;
/// After the ground station hears the override, what the daemon had queued before it may
/// still be on its way to the relay for this long (wall); at 20x streaming would put 50
/// setpoints in each second after it.
const IN_FLIGHT: Duration = Duration::from_millis(250);

pub fn is_setpoint(m: &MavMessage) -> bool {
    matches!(
        m,
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(_)
            | MavMessage::SET_POSITION_TARGET_GLOBAL_INT(_)
    )
}

pub fn is_arm(m: &MavMessage) -> bool {
    matches!(m, MavMessage::COMMAND_LONG(c)
        if c.command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM && c.param1 == 1.0)
}

pub fn is_mode_command(m: &MavMessage) -> bool {
    matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE)
}

/// A station straight on the SITL: the safety pilot's own radio link.
pub async fn pilot_station(sitl: &Sitl) -> Gcs {
    Gcs::connect(&format!("udpout:{}", sitl.addr).parse().unwrap()).await
}

/// Whether `pred` held for a message `gcs` heard from its `seen[from..]` on, or else does
/// for one within `secs` (a wait for an ack may have read past it already).
pub async fn heard_since(
    gcs: &mut Gcs,
    from: usize,
    secs: f64,
    pred: impl Fn(&MavMessage) -> bool,
) -> bool {
    gcs.seen[from..].iter().any(|(_, m)| pred(m)) || gcs.until(secs, pred).await
}

/// Start from the ground station and wait until the daemon flies (armed, guided, deciding).
pub async fn start_and_fly(gcs: &mut Gcs) {
    let from = gcs.seen.len();
    assert!(command(gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    assert!(
        heard_since(gcs, from, 30.0, |m| is_text(m, "flying")).await,
        "{:?}",
        gcs.statustexts()
    );
    assert!(
        gcs.until(30.0, |m| matches!(m, MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().unwrap_or("").starts_with("lw_action")))
            .await
    );
}

/// Wait for the daemon's `STATUSTEXT` starting with `text` (heard from `gcs.seen[from..]` on);
/// check it is a WARNING from the daemon and that `lw_phase` says `code`. Returns when the
/// station had heard it.
pub async fn daemon_says(gcs: &mut Gcs, from: usize, text: &str, code: f32) -> Instant {
    let says = |m: &MavMessage| matches!(m, MavMessage::STATUSTEXT(s) if s.text.to_str().unwrap_or("").starts_with(text));
    let heard = heard_since(gcs, from, 30.0, says).await;
    let at = Instant::now();
    assert!(heard, "no {text:?}: {:?}", gcs.statustexts());
    let said = gcs.seen.iter().rev().find_map(|(h, m)| match m {
        MavMessage::STATUSTEXT(s) if s.text.to_str().unwrap_or("").starts_with(text) => {
            Some((h.component_id, s.severity))
        }
        _ => None,
    });
    assert_eq!(
        said,
        Some((191, MavSeverity::MAV_SEVERITY_WARNING)),
        "a WARNING from the daemon"
    );
    let phase = |m: &MavMessage| {
        matches!(m, MavMessage::NAMED_VALUE_FLOAT(n)
            if n.name.to_str().unwrap_or("").trim_end_matches('\0') == "lw_phase" && n.value == code)
    };
    assert!(
        heard_since(gcs, from, 10.0, phase).await,
        "lw_phase {code}: {:?}",
        gcs.named("lw_phase")
    );
    at
}

/// The vehicle's heartbeats (custom mode, armed) over `secs` of its own time (the clock of
/// its `LOCAL_POSITION_NED`), as `station` hears them; at most 120 s of wall time. A station
/// left unread for a while had its socket's buffer overflow: a jump in the vehicle's clock
/// starts the count again from the newest message.
pub async fn watch_vehicle(station: &mut Gcs, secs: f64) -> Vec<(u32, bool)> {
    let mut first: Option<f64> = None;
    let mut last = f64::NEG_INFINITY;
    let mut beats = Vec::new();
    let done = station
        .until(120.0, |m| match m {
            MavMessage::LOCAL_POSITION_NED(p) => {
                let t = f64::from(p.time_boot_ms) / 1000.0;
                if t - last > 2.0 {
                    first = Some(t);
                    beats.clear();
                }
                last = t;
                t - first.unwrap_or(t) >= secs
            }
            MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_AIRSHIP => {
                let armed = h
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                beats.push((h.custom_mode, armed));
                false
            }
            _ => false,
        })
        .await;
    assert!(done, "{secs} s of vehicle time not seen");
    // One heartbeat a second of vehicle time.
    assert!(
        beats.len() as f64 >= secs * 0.8,
        "{} heartbeats",
        beats.len()
    );
    beats
}

/// After a takeover heard at `at`: nothing of the daemon's reached for the vehicle.
pub fn nothing_commanded_since(relay: &Relay, at: Instant) {
    let since = at + IN_FLIGHT;
    assert_eq!(relay.daemon_sent(since, None, is_setpoint), 0, "setpoints");
    assert_eq!(relay.daemon_sent(since, None, is_arm), 0, "arm commands");
    assert_eq!(
        relay.daemon_sent(since, None, is_mode_command),
        0,
        "mode commands"
    );
}

/// Resume from the ground station and wait until the daemon flies again; returns when the
/// resume was sent.
pub async fn resume_and_fly(gcs: &mut Gcs) -> Instant {
    let at = Instant::now();
    let from = gcs.seen.len();
    assert!(command(gcs, &resume_cmd(), MavCmd::MAV_CMD_DO_PAUSE_CONTINUE).await);
    assert!(
        heard_since(gcs, from, 30.0, |m| is_text(m, "flying")).await,
        "not flying after the resume: {:?}",
        gcs.statustexts()
    );
    at
}

/// One flight of these tests: the SITL from `start` (with more `leeway-sitl` arguments),
/// the relay, the daemon (settings `cfg`), the operator's station on the daemon's ground link
/// and the safety pilot's straight on the SITL.
pub struct Flight {
    pub sitl: Sitl,
    pub relay: Relay,
    pub daemon: Daemon,
    pub gcs: Gcs,
    pub pilot: Gcs,
}

impl Flight {
    pub async fn new(start: &str, sitl_args: &[&str], cfg: RawFlyConfig) -> Flight {
        let sitl = start_sitl_with(start, SPEEDUP, sitl_args).await;
        let relay = Relay::start(sitl.addr).await;
        let daemon = start_daemon(fly_config(relay.front, cfg)).await;
        let mut gcs = Gcs::open(daemon.gcs_addr).await;
        let pilot = pilot_station(&sitl).await;
        assert!(
            gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
                .await
        );
        Flight {
            sitl,
            relay,
            daemon,
            gcs,
            pilot,
        }
    }

    /// Stop the daemon and the vehicle; the daemon must be flying (the last resume took).
    pub async fn end_flying(self) {
        let summary = self.daemon.stop().await;
        let _ = self.sitl.stop().await;
        assert_eq!(summary.phase, Phase::Flying, "{:?}", self.gcs.statustexts());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pilot_disarm_mid_flight_is_never_undone_and_resume_arms_once() {
    let mut f = Flight::new("I", &[], RawFlyConfig::default()).await;
    let t0 = Instant::now();
    start_and_fly(&mut f.gcs).await;
    assert_eq!(f.relay.daemon_sent(t0, None, is_arm), 1, "armed once");
    // The safety pilot disarms over their own link.
    let from = f.gcs.seen.len();
    let disarm = messages::arm((1, 1), false);
    assert!(command(&mut f.pilot, &disarm, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM).await);
    let at = daemon_says(&mut f.gcs, from, "pilot override: disarmed", 5.0).await;
    // 15 s, not 60: a disarmed airship of the SITL sinks onto the hills within a minute (the
    // 60 s watches are the mode changes', here and in `pymavlink.rs`).
    let beats = watch_vehicle(&mut f.pilot, 15.0).await;
    assert!(
        beats.iter().all(|&(_, armed)| !armed),
        "re-armed: {beats:?}"
    );
    nothing_commanded_since(&f.relay, at);
    // Resume: armed once more, flying.
    let resumed = resume_and_fly(&mut f.gcs).await;
    assert_eq!(f.relay.daemon_sent(resumed, None, is_arm), 1);
    assert!(f.relay.daemon_sent(resumed, None, is_setpoint) > 0);
    f.end_flying().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pilot_mode_change_in_failsafe_ends_the_flight_then_resume() {
    let cfg = RawFlyConfig {
        telemetry_timeout: Some(1.0),
        ..Default::default()
    };
    let mut f = Flight::new("II", &[], cfg).await;
    start_and_fly(&mut f.gcs).await;
    f.relay.cut.store(true, Ordering::Relaxed);
    let from = f.gcs.seen.len();
    assert!(
        f.gcs.until(10.0, |m| is_text(m, "failsafe")).await,
        "{:?}",
        f.gcs.statustexts()
    );
    // The pilot, on their own link, takes MANUAL while the companion hears nothing.
    let manual = messages::set_custom_mode((1, 1), 1);
    assert!(command(&mut f.pilot, &manual, MavCmd::MAV_CMD_DO_SET_MODE).await);
    f.relay.cut.store(false, Ordering::Relaxed);
    let at = daemon_says(&mut f.gcs, from, "pilot override: mode changed to 1", 5.0).await;
    let beats = watch_vehicle(&mut f.pilot, 60.0).await;
    assert!(
        beats.iter().all(|&(m, _)| m == 1),
        "mode taken back: {beats:?}"
    );
    nothing_commanded_since(&f.relay, at);
    let resumed = resume_and_fly(&mut f.gcs).await;
    assert_eq!(
        f.relay.daemon_sent(resumed, None, is_mode_command),
        1,
        "guided once"
    );
    assert_eq!(
        f.relay.daemon_sent(resumed, None, is_arm),
        0,
        "still armed: not asked"
    );
    f.end_flying().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_refused_arm_is_reported_with_the_vehicles_reason_and_not_retried() {
    // The first arm request fails its pre-arm check; the next one passes.
    let refuse = [
        "--refuse-arm",
        "PreArm: Compass not calibrated",
        "--refuse-arm-times",
        "1",
    ];
    let mut f = Flight::new("I", &refuse, RawFlyConfig::default()).await;
    let started = Instant::now();
    let from = f.gcs.seen.len();
    assert!(command(&mut f.gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    daemon_says(&mut f.gcs, from, "refused: vehicle denied arming", 6.0).await;
    let reason: String = f
        .gcs
        .statustexts()
        .into_iter()
        .find(|t| t.starts_with("arming refused"))
        .unwrap_or_default();
    assert_eq!(
        reason,
        "arming refused: FAILED (PreArm: Compass not calibrated)",
        "{:?}",
        f.gcs.statustexts()
    );
    // Far longer than the bounded requests would take: asked once, never flying.
    let beats = watch_vehicle(&mut f.pilot, 20.0).await;
    assert!(beats.iter().all(|&(_, armed)| !armed));
    assert_eq!(f.relay.daemon_sent(started, None, is_arm), 1);
    assert!(!f.gcs.seen[from..].iter().any(|(_, m)| is_text(m, "flying")));
    // The operator resumes: asked once again; the check passes now.
    let resumed = resume_and_fly(&mut f.gcs).await;
    assert_eq!(f.relay.daemon_sent(resumed, None, is_arm), 1);
    f.end_flying().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_vehicle_that_never_answers_is_asked_a_bounded_number_of_times() {
    let mut f = Flight::new("I", &[], RawFlyConfig::default()).await;
    // The daemon has the vehicle's EKF origin (the mission has a site; it is asked for with a
    // command, which the deaf relay would drop too) ...
    let origin = "leeway: EKF origin at";
    if !f.gcs.statustexts().iter().any(|t| t.contains(origin)) {
        assert!(
            f.gcs.until(20.0, |m| is_text(m, origin)).await,
            "{:?}",
            f.gcs.statustexts()
        );
    }
    // ... then its commands never reach the vehicle (the SITL streams by default, so its
    // stream requests are not missed).
    f.relay.deaf.store(true, Ordering::Relaxed);
    let started = Instant::now();
    let from = f.gcs.seen.len();
    assert!(command(&mut f.gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    let gave_up = format!("refused: not armed+guided after {ENGAGE_REQUESTS} tries");
    let at = daemon_says(&mut f.gcs, from, &gave_up, 6.0).await;
    let _ = watch_vehicle(&mut f.pilot, 30.0).await;
    let asked = ENGAGE_REQUESTS as usize;
    assert_eq!(f.relay.daemon_sent(started, None, is_arm), asked);
    assert_eq!(f.relay.daemon_sent(started, None, is_mode_command), asked);
    nothing_commanded_since(&f.relay, at);
    // Heard again: a resume engages and flies.
    f.relay.deaf.store(false, Ordering::Relaxed);
    resume_and_fly(&mut f.gcs).await;
    f.end_flying().await;
}

/// A second station (250/190) on the daemon's routed ground link puts its sticks in: one
/// `RC_CHANNELS_OVERRIDE` with channel 1 at 1600 µs for the vehicle.
pub async fn other_station_sticks(gcs_addr: std::net::SocketAddr) {
    let to: leeway::link::Address = format!("udpout:{gcs_addr}").parse().unwrap();
    let other = leeway::link::Link::open(&to, leeway::link::LinkConfig::new(250, 190))
        .await
        .unwrap();
    let sticks = MavMessage::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA {
        chan1_raw: 1600,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    other.broadcast(&sticks).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_stations_rc_override_is_a_takeover_and_reaches_the_vehicle() {
    let mut f = Flight::new("I", &[], RawFlyConfig::default()).await;
    let t0 = Instant::now();
    start_and_fly(&mut f.gcs).await;
    // A second station on the routed ground link puts its sticks in.
    let from = f.gcs.seen.len();
    other_station_sticks(f.daemon.gcs_addr).await;
    let by = "pilot override: RC override by 250/190";
    let at = daemon_says(&mut f.gcs, from, by, 5.0).await;
    let _ = watch_vehicle(&mut f.gcs, 20.0).await;
    nothing_commanded_since(&f.relay, at);
    // Forwarded to the flight controller, as every other station's message.
    let rc = |m: &MavMessage| matches!(m, MavMessage::RC_CHANNELS_OVERRIDE(_));
    assert_eq!(f.relay.passed_since(t0, rc), 1);
    resume_and_fly(&mut f.gcs).await;
    f.end_flying().await;
}
