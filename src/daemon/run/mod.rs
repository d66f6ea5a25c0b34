//! The daemon's tasks: the I/O around the pure [`Guidance`](crate::pilot::guidance::Guidance)
//! state machine, in the shape of mini-redis's server: a short [`run`] that wires the parts
//! and waits on them, the state in documented structs.
//!
//! - `receivers`: one task per link, the link's sole receiver (telemetry into a `watch`,
//!   ground-station requests and acks into bounded queues);
//! - `queues`: one sender task per link, fed through bounded queues: the control loop never
//!   waits on a socket, and a full queue drops (and counts) a message rather than stall;
//! - `control_loop` and `requests`: the [`ControlLoop`] reacting to new telemetry
//!   (decisions and setpoints on the vehicle's clock), to requests, to a finished replan, to
//!   a 1 Hz heartbeat tick and to a 10 Hz watchdog tick (the companion's monotonic clock, see
//!   [`watchdog`](super::watchdog));
//! - `texts`: what it says, pure.
//!
//! At start it reads the flight mark ([`flight_state`]) and tells systemd `READY=1`; the
//! 1 Hz tick sends the watchdog's keep-alive ([`super::sd_notify`]) and says, once, when the
//! tlog has stopped (a full disk: the flight goes on).

mod control_loop;
mod outcome;
mod queues;
mod receivers;
mod requests;
mod texts;

use super::config::FlyConfig;
use super::fc_params::{self, ProfileError};
use super::flight_state;
use super::learning::Learning;
use super::replanning::Replanning;
use super::sd_notify::Notifier;
use crate::link::dialect::*;
use crate::link::Link;
use crate::mission::Mission;
use crate::pilot::frames::Geodetic;
use crate::policy::Policy;
use control_loop::ControlLoop;
pub use outcome::{DaemonError, Summary};
pub use queues::Dropped;
use receivers::Counters;
use std::future::Future;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use texts::statustexts;

/// On the way out, how long the queued own messages (the shutdown hold among them) may take
/// to reach the wire.
const DRAIN: Duration = Duration::from_millis(500);

/// Fly `mission` with `policy` over the two links until `shutdown` resolves.
///
/// The decision problem uses the POLICY's designated wind and obstacle cells (it may have been
/// planned with a `--wind` override) and the mission's terrain.
pub async fn run(
    mission: &Mission,
    policy: &Policy,
    config: &FlyConfig,
    fc_link: Arc<Link>,
    gcs_link: Arc<Link>,
    shutdown: impl Future<Output = ()>,
) -> Result<Summary, DaemonError> {
    check_settings(mission, policy, config)?;
    let base = super::resume::base(&config.policy, mission, policy);
    let base_digest = base.mission_digest;
    let save = Some((config.policy.clone(), base));
    let plan =
        Replanning::new(mission.clone(), policy.clone(), save).map_err(DaemonError::Worker)?;
    let learning = Learning::new(mission, policy, true);
    let set_to = origin_to_set(mission, config)?;
    let held_off = last_flight_hold_off(config);
    let mut notifier = ready_notifier();
    tokio::pin!(shutdown);
    let prepare = prepare_profile(mission, policy, config, &fc_link, &gcs_link);
    let wire = while_alive(prepare, &mut notifier, &mut shutdown).await?;
    let counters = Counters {
        dropped: Arc::new(queues::Drops::default()),
        taken: Arc::new(AtomicU64::new(0)),
        superseded: Arc::new(AtomicU64::new(0)),
    };
    let to_fc = queues::spawn_sender(fc_link.clone(), counters.dropped.clone(), DRAIN);
    let to_gcs = queues::spawn_sender(gcs_link.clone(), counters.dropped.clone(), DRAIN);
    let mut inbox = receivers::spawn(
        fc_link.clone(),
        gcs_link.clone(),
        to_fc.clone(),
        to_gcs.clone(),
        config.system_id,
        config.gcs_allow.clone(),
        &counters,
    );
    let mut cl = ControlLoop::new(
        config,
        mission.site,
        plan,
        learning,
        wire,
        (to_fc, to_gcs),
        inbox.telemetry.clone(),
        counters.taken.clone(),
        set_to,
    );
    if let Some(why) = held_off {
        cl.hold_off(why);
    }
    // A plan resumed from a replan in flight has another mission digest than its base (the
    // mission file's): say so to every ground station, now and at each start.
    if base_digest != mission.canonical_digest() {
        let record = super::resume::record_path(&config.policy);
        cl.announce_resumed(texts::resumed_text(
            mission.destination,
            mission.site.as_ref(),
            &record,
        ));
    }
    let (result, stopping) = serve(&mut cl, &mut inbox, &mut notifier, &fc_link, shutdown).await;
    inbox.fc.abort();
    inbox.gcs.abort();
    if stopping {
        notifier.notify("STOPPING=1");
        cl.on_shutdown();
        cl.mark_stopped();
    }
    // Whatever we queued last (the hold, the final status) reaches the wire before we return.
    tokio::join!(cl.to_fc.drain(DRAIN), cl.to_gcs.drain(DRAIN));
    let mut summary = std::mem::take(&mut cl.summary);
    summary.phase = cl.guidance.phase();
    summary.dropped = counters.dropped.snapshot();
    summary.telemetry_superseded = counters.superseded.load(Ordering::Relaxed);
    summary.fc_stats = fc_link.stats();
    summary.gcs_stats = gcs_link.stats();
    result.map(|()| summary)
}

/// The checks of the settings against the mission and the plan, before anything is started
/// or sent: a policy of another mission, a cruise height the guard cannot keep, an
/// identification or calibration flight that does not fit the vehicle.
fn check_settings(
    mission: &Mission,
    policy: &Policy,
    config: &FlyConfig,
) -> Result<(), DaemonError> {
    // The plan flown (swapped whole by a replan in flight, see `replanning`); checked here.
    policy.problem(mission)?;
    config
        .settings
        .guard
        .check_cruise(mission.vehicle.cruise_agl)
        .map_err(DaemonError::Guard)?;
    if config.identify {
        config
            .identification
            .check(&mission.vehicle, &mission.grid.rate)
            .map_err(DaemonError::Identify)?;
    }
    if let Some(c) = &config.calibrate {
        c.check(&mission.vehicle, &mission.grid.rate)
            .map_err(DaemonError::Calibrate)?;
    }
    Ok(())
}

/// What the last daemon left: one that died engaged makes this one wait for a start.
fn last_flight_hold_off(config: &FlyConfig) -> Option<String> {
    config.state_file.as_deref().and_then(|p| {
        let found = flight_state::read(p);
        if let Err(e) = &found {
            tracing::error!("{e}");
        }
        flight_state::hold_off(&found)
    })
}

/// systemd: the links are open; the keep-alives go from here on (the profile's checks
/// read the FC's parameters and may wait for it as long as it takes to power up).
fn ready_notifier() -> Notifier {
    let mut notifier = Notifier::from_env();
    notifier.notify("READY=1");
    if notifier
        .watchdog_every
        .is_some_and(|d| d < Duration::from_secs(1))
    {
        tracing::warn!(
            "WatchdogSec is under 2 s: the keep-alive goes once a second, set WatchdogSec=10s"
        );
    }
    notifier
}

/// `prepare` (the profile's checks, however long the FC takes to answer), with systemd's
/// keep-alive going once a second meanwhile; a shutdown first stops the daemon before it
/// has commanded anything.
async fn while_alive<T, S: Future<Output = ()>>(
    prepare: impl Future<Output = Result<T, DaemonError>>,
    notifier: &mut Notifier,
    shutdown: &mut std::pin::Pin<&mut S>,
) -> Result<T, DaemonError> {
    tokio::pin!(prepare);
    let mut ping = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            w = &mut prepare => break w,
            _ = shutdown.as_mut() => return Err(DaemonError::Profile(ProfileError::Stopped)),
            _ = ping.tick() => notifier.alive(),
        }
    }
}

/// The control loop's life: it reacts to whatever comes first (shutdown, a link's end,
/// telemetry, a request, a finished replan, an event, the sticks, the 1 Hz heartbeat with
/// systemd's keep-alive, the 10 Hz watchdog) until the shutdown, a link failing or an error.
/// Returns how it ended and whether it was the shutdown.
async fn serve<S: Future<Output = ()>>(
    cl: &mut ControlLoop<'_>,
    inbox: &mut receivers::Inbox,
    notifier: &mut Notifier,
    fc_link: &Link,
    mut shutdown: std::pin::Pin<&mut S>,
) -> (Result<(), DaemonError>, bool) {
    let mut heartbeat = tokio::time::interval(Duration::from_secs(1));
    heartbeat.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut dog = tokio::time::interval(Duration::from_millis(100));
    dog.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut stopping = false;
    let mut tlog_said = false;
    let result = loop {
        tokio::select! {
            _ = &mut shutdown => {
                stopping = true;
                break Ok(());
            }
            r = &mut inbox.fc => break receiver_end(r, DaemonError::FcLink),
            r = &mut inbox.gcs => break receiver_end(r, DaemonError::GcsLink),
            changed = inbox.telemetry.changed() => {
                if changed.is_err() {
                    break Ok(());
                }
                let (t, at) = inbox.telemetry.borrow_and_update().clone();
                if let Err(e) = cl.on_telemetry(t, at) {
                    break Err(e);
                }
            }
            Some((from, req)) = inbox.requests.recv() => cl.on_request(from, req),
            done = cl.plan.finished() => cl.on_replan_done(done),
            Some(ev) = inbox.events.recv() => cl.on_event(ev),
            Some(rc) = inbox.sticks.recv() => cl.on_sticks(rc),
            _ = heartbeat.tick() => {
                notifier.alive();
                cl.on_heartbeat();
                if !tlog_said {
                    if let Some(why) = fc_link.tlog_failure() {
                        tlog_said = true;
                        cl.warn_all(&format!("leeway: tlog stopped, flying on: {why}"));
                    }
                }
            }
            _ = dog.tick() => cl.on_watchdog(),
        }
    };
    (result, stopping)
}

/// The profile first (ardupilot-blimp reads and checks the FC's parameters); a refusal names
/// the parameter, in the log and to the ground stations, and the daemon does not start.
async fn prepare_profile(
    mission: &Mission,
    policy: &Policy,
    config: &FlyConfig,
    fc_link: &Link,
    gcs_link: &Link,
) -> Result<crate::fc::Wire, DaemonError> {
    let hz = config.settings.setpoint_hz;
    let ff = config.wind_feed_forward.then(|| policy.wind());
    let (profile, id) = (config.fc_profile, config.system_id);
    match fc_params::prepare(profile, mission, hz, id, ff, fc_link).await {
        Ok(w) => Ok(w),
        Err(e) => {
            tracing::error!("{e}");
            let text = format!("leeway: {e}");
            for m in statustexts(MavSeverity::MAV_SEVERITY_CRITICAL, &text, 1) {
                gcs_link.broadcast(&m).await;
            }
            Err(DaemonError::Profile(e))
        }
    }
}

/// A receiver task ended: its link failed (or the task was cancelled, which is no error).
fn receiver_end(
    r: Result<Result<std::convert::Infallible, crate::link::LinkError>, tokio::task::JoinError>,
    what: fn(crate::link::LinkError) -> DaemonError,
) -> Result<(), DaemonError> {
    match r {
        Ok(Err(e)) => Err(what(e)),
        _ => Ok(()),
    }
}

/// The origin `set_origin` would give a GPS-less flight controller: the site's anchor at the
/// terrain's height there (the vehicle powered up on the ground at the anchor). None without
/// `set_origin` (or without a site, said in the log).
fn origin_to_set(mission: &Mission, config: &FlyConfig) -> Result<Option<Geodetic>, DaemonError> {
    use crate::terrain::HeightMap;
    match (config.set_origin, mission.site) {
        (false, _) => Ok(None),
        (true, None) => {
            tracing::warn!("set_origin ignored: the mission has no [site] to set it from");
            Ok(None)
        }
        (true, Some(s)) => {
            let alt_m = mission.terrain.height(0.0, 0.0);
            if !alt_m.is_finite() {
                return Err(DaemonError::Origin(format!(
                    "the terrain has no height at the site's anchor (x 0, y 0): {alt_m}"
                )));
            }
            Ok(Some(Geodetic {
                lat_deg: s.lat_deg,
                lon_deg: s.lon_deg,
                alt_m,
            }))
        }
    }
}
