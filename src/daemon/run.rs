//! The daemon's tasks: the I/O around the pure [`Guidance`] state machine.
//!
//! - one receiver task per link (the link's sole receiver): the flight controller's folds
//!   telemetry into a `watch` (latest state wins), passes its answers to our arm / mode
//!   requests on as events ([`acks::verdict`]) and forwards every message to the ground
//!   stations; the ground stations' routes each message ([`gcs::route`]) to us (an `mpsc`) or
//!   on to the flight controller, and reports other hands on the vehicle ([`gcs::takeover`]);
//! - one sender task per link, fed through a bounded `mpsc`: the control loop never waits on a
//!   socket, and a full queue drops (and counts) a message rather than stall;
//! - the control loop (this future): reacts to new telemetry (decisions and setpoints on the
//!   vehicle's clock), to commands, to a 1 Hz heartbeat tick and to a 10 Hz watchdog tick
//!   (the companion's monotonic clock, see [`watchdog`]).

use super::acks;
use super::config::FlyConfig;
use super::gcs::{self, Request, Route};
use super::learning::Learning;
use super::origin::{self, FcGeo, OriginAsk};
use super::params::{Tunables, NAMES};
use super::profile;
use super::replanning::{Replanning, Say};
use super::watchdog::{self, Verdict};
use crate::link::dialect::*;
use crate::link::telemetry::VehicleState;
use crate::link::{messages, Content, Link, LinkStats, MavHeader};
use crate::mission::Mission;
use crate::pilot::frames::{FrameFault, FrameMap, Geodetic};
use crate::pilot::guidance::{Accepted, Command, DecisionRecord, Guidance, Modes, Output};
use crate::pilot::phase::{AckVerdict, FcRequest, HoldReason, Phase, Takeover};
use crate::policy::{FitError, Policy};
use std::future::Future;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::{mpsc, watch};

/// Depth of each link's send queue.
const SEND_QUEUE: usize = 1024;
/// Depth of the ground-station request queue.
const REQUEST_QUEUE: usize = 64;
/// On the way out, how long the queued own messages (the shutdown hold among them) may take
/// to reach the wire.
const DRAIN: Duration = Duration::from_millis(500);
/// How recent (companion clock) the vehicle's warning text must be to explain its refusal of
/// our request: ArduPilot and the SITL send it just before the `COMMAND_ACK`.
const REFUSAL_TEXT_AGE: Duration = Duration::from_secs(2);
/// Setpoints whose latency and stamp [`Summary`] keeps (3.6 h at 10 Hz): a daemon that runs
/// for days neither grows without bound nor copies a huge vector in its control loop.
const RECORDED_SETPOINTS: usize = 1 << 17;

/// Why the daemon stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    #[error("the policy does not fit the mission: {0}")]
    Problem(#[from] FitError),
    #[error("flight-controller link: {0}")]
    FcLink(crate::link::LinkError),
    #[error("ground-station link: {0}")]
    GcsLink(crate::link::LinkError),
    #[error(transparent)]
    Profile(#[from] profile::ProfileError),
    #[error("cannot start the replan worker: {0}")]
    Worker(std::io::Error),
    #[error("set_origin: {0}")]
    Origin(String),
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct Summary {
    pub phase: Phase,
    pub decisions: Vec<DecisionRecord>,
    pub setpoints_sent: u64,
    /// Messages dropped because a send queue was full.
    pub dropped: u64,
    pub fc_stats: LinkStats,
    pub gcs_stats: LinkStats,
    /// Wall time from the telemetry message that triggered each setpoint to its hand-off to
    /// the send queue, µs (telemetry in → setpoint out); the first 2¹⁷ setpoints.
    pub setpoint_latency_us: Vec<f64>,
    /// Vehicle-time stamps (`time_boot_ms`) of the setpoints sent, in order; the first 2¹⁷.
    pub setpoint_stamps_ms: Vec<u32>,
    /// `LOCAL_POSITION_NED`s superseded by the next one before the control loop took them
    /// up: it answers the newest state only, so each is a telemetry period without a fresh
    /// setpoint (the daemon's thread was not scheduled in time, see `examples/fly_measure.rs`).
    pub telemetry_superseded: u64,
}

/// The latest word from the flight controller.
#[derive(Debug, Clone, Default)]
struct Telemetry {
    state: VehicleState,
    /// When the last state-changing message arrived (companion clock).
    last_seen: Option<Instant>,
    /// `(system, component)` of the flight controller, from its heartbeat.
    fc: Option<(u8, u8)>,
    /// `LOCAL_POSITION_NED`s that changed the state so far.
    positions: u64,
    /// What the flight controller said about its EKF origin and global position.
    geo: FcGeo,
}

enum Out {
    /// Our own message (our header).
    Own(MavMessage),
    /// Someone else's, forwarded under their header.
    Forward(MavHeader, MavMessage),
    /// Our own, under the header a profile chose (the RC-override system id).
    OwnAs(MavHeader, MavMessage),
    /// Bytes forwarded as they came.
    Raw(Vec<u8>),
    /// A marker in the own queue: answered once every own message queued before it is on
    /// the wire (the link flushed).
    Flush(tokio::sync::oneshot::Sender<()>),
}

/// A link's send queues: our own messages (setpoints, commands, replies) in a queue of their
/// own that the sender always serves first, so a flood of forwarded traffic can neither
/// delay nor crowd out the setpoints.
#[derive(Clone)]
struct Sender {
    own: mpsc::Sender<Out>,
    forwarded: mpsc::Sender<Out>,
    dropped: Arc<AtomicU64>,
}

impl Sender {
    fn send(&self, out: Out) {
        let q = match out {
            Out::Own(_) | Out::OwnAs(..) | Out::Flush(_) => &self.own,
            _ => &self.forwarded,
        };
        if q.try_send(out).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Wait (at most `limit`) until the own messages queued so far are on the wire.
    async fn drain(&self, limit: Duration) {
        let (ack, done) = tokio::sync::oneshot::channel();
        if self.own.try_send(Out::Flush(ack)).is_ok() {
            let _ = tokio::time::timeout(limit, done).await;
        }
    }
}

fn spawn_sender(link: Arc<Link>, dropped: Arc<AtomicU64>) -> Sender {
    let (own, mut own_rx) = mpsc::channel::<Out>(SEND_QUEUE);
    let (forwarded, mut fwd_rx) = mpsc::channel::<Out>(SEND_QUEUE);
    tokio::spawn(async move {
        loop {
            let out = tokio::select! {
                biased;
                Some(o) = own_rx.recv() => o,
                Some(o) = fwd_rx.recv() => o,
                else => break,
            };
            let bytes = match out {
                Out::Own(m) => link.encode(&m),
                Out::Forward(h, m) | Out::OwnAs(h, m) => link.encode_as(h, &m),
                Out::Raw(b) => b,
                Out::Flush(ack) => {
                    link.flush(DRAIN).await;
                    let _ = ack.send(());
                    continue;
                }
            };
            link.broadcast_frame(&bytes).await;
        }
    });
    Sender {
        own,
        forwarded,
        dropped,
    }
}

/// What the link receivers tell the control loop besides telemetry and requests.
enum Event {
    /// The flight controller answered one of our requests.
    Ack(FcRequest, AckVerdict),
    /// Someone else put their hands on the vehicle through the ground link.
    Hands(Takeover),
}

/// Is this heartbeat from a flight controller (not a ground station or another companion)?
pub(crate) fn is_autopilot(h: &HEARTBEAT_DATA) -> bool {
    !matches!(
        h.mavtype,
        MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER
    ) && h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
}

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
    // The plan flown (swapped whole by a replan in flight, see `replanning`); checked here.
    policy.problem(mission)?;
    let base = super::resume::base(&config.policy, mission, policy);
    let mut plan = Replanning::new(
        mission.clone(),
        policy.clone(),
        Some((config.policy.clone(), base)),
    )
    .map_err(DaemonError::Worker)?;
    // The wind learned in flight asks for replans with it (`learning`).
    let mut learning = Learning::new(mission, policy, true);
    let site = mission.site;
    let set_to = origin_to_set(mission, config)?;
    tokio::pin!(shutdown);
    // The profile first (ardupilot-blimp reads and checks the FC's parameters); a refusal
    // names the parameter, here and to the ground stations, and the daemon does not start.
    let mut wire = tokio::select! {
        w = profile::prepare(config.fc_profile, mission, config.setpoint_hz, config.system_id, &fc_link) => match w {
            Ok(w) => w,
            Err(e) => {
                tracing::error!("{e}");
                let text = format!("leeway: {e}");
                for line in statustext_lines(&text) {
                    let m = messages::statustext(MavSeverity::MAV_SEVERITY_CRITICAL, line);
                    gcs_link.broadcast_frame(&gcs_link.encode(&m)).await;
                }
                return Err(DaemonError::Profile(e));
            }
        },
        _ = &mut shutdown => return Err(DaemonError::Profile(profile::ProfileError::Stopped)),
    };
    let dropped = Arc::new(AtomicU64::new(0));
    let to_fc = spawn_sender(fc_link.clone(), dropped.clone());
    let to_gcs = spawn_sender(gcs_link.clone(), dropped.clone());
    let (telem_tx, mut telem_rx) = watch::channel((Telemetry::default(), Instant::now()));
    let (req_tx, mut req_rx) = mpsc::channel::<(MavHeader, Request)>(REQUEST_QUEUE);
    let (event_tx, mut event_rx) = mpsc::channel::<Event>(REQUEST_QUEUE);
    let system_id = config.system_id;
    // How many positions the control loop has taken up, and how many it missed.
    let taken = Arc::new(AtomicU64::new(0));
    let superseded = Arc::new(AtomicU64::new(0));

    // The flight controller's receiver.
    let fc_rx = {
        let link = fc_link.clone();
        let fwd = to_gcs.clone();
        let (taken, superseded) = (taken.clone(), superseded.clone());
        let (events, dropped) = (event_tx.clone(), dropped.clone());
        tokio::spawn(async move {
            // The vehicle's latest warning text: the reason of a refusal that follows it.
            let mut warning: Option<(String, Instant)> = None;
            loop {
                let frames = link.recv().await?;
                let arrived = Instant::now();
                for f in frames {
                    match &f.content {
                        Content::Message(m) => {
                            // Forward first: whatever the control loop publishes about this
                            // state then reaches the ground stations after the message itself.
                            fwd.send(Out::Forward(f.header, m.clone()));
                            match m {
                                MavMessage::STATUSTEXT(s) if acks::is_warning(s.severity) => {
                                    let text = s.text.to_str().unwrap_or("");
                                    warning = Some((text.trim_end_matches('\0').into(), arrived));
                                }
                                MavMessage::COMMAND_ACK(a) => {
                                    let recent = warning
                                        .as_ref()
                                        .filter(|(_, at)| arrived - *at <= REFUSAL_TEXT_AGE)
                                        .map(|(w, _)| w.as_str());
                                    let us = (system_id, gcs::COMPONENT_ID);
                                    if let Some((req, v)) = acks::verdict(a, us, recent) {
                                        warning = None;
                                        if events.try_send(Event::Ack(req, v)).is_err() {
                                            dropped.fetch_add(1, Ordering::Relaxed);
                                        }
                                    }
                                }
                                _ => {}
                            }
                            // Only the flight controller's heartbeat says armed and mode: a
                            // ground station's or a companion's on this link says nothing.
                            if matches!(m, MavMessage::HEARTBEAT(h) if !is_autopilot(h)) {
                                continue;
                            }
                            telem_tx.send_if_modified(|(t, at)| {
                                if let MavMessage::HEARTBEAT(_) = m {
                                    t.fc = Some((f.header.system_id as u8, f.header.component_id));
                                }
                                let changed = t.state.apply(m) | t.geo.apply(m);
                                if changed {
                                    t.last_seen = Some(arrived);
                                    *at = arrived;
                                    if let MavMessage::LOCAL_POSITION_NED(_) = m {
                                        if taken.load(Ordering::Relaxed) < t.positions {
                                            superseded.fetch_add(1, Ordering::Relaxed);
                                        }
                                        t.positions += 1;
                                    }
                                }
                                changed
                            });
                        }
                        Content::Undecodable { .. } => fwd.send(Out::Raw(f.raw.clone())),
                    }
                }
            }
            #[allow(unreachable_code)]
            Ok::<(), crate::link::LinkError>(())
        })
    };
    // The ground stations' receiver.
    let gcs_rx = {
        let link = gcs_link.clone();
        let fwd = to_fc.clone();
        let dropped = dropped.clone();
        let events = event_tx;
        let allow = config.gcs_allow.clone();
        tokio::spawn(async move {
            loop {
                let (from, frames) = link.recv_from().await?;
                for f in frames {
                    if let Content::Message(m) = &f.content {
                        if let Some(t) = gcs::takeover(m, &f.header, system_id) {
                            if events.try_send(Event::Hands(t)).is_err() {
                                dropped.fetch_add(1, Ordering::Relaxed);
                            }
                        }
                    }
                    let writer = gcs::may_change(&allow, from, f.header.system_id as u8);
                    match &f.content {
                        Content::Message(m) => match gcs::route_from(m, system_id, writer) {
                            Route::Ours(r) => {
                                if req_tx.try_send((f.header, r)).is_err() {
                                    dropped.fetch_add(1, Ordering::Relaxed);
                                }
                            }
                            Route::Both(r) => {
                                if req_tx.try_send((f.header, r)).is_err() {
                                    dropped.fetch_add(1, Ordering::Relaxed);
                                }
                                fwd.send(Out::Forward(f.header, m.clone()));
                            }
                            Route::Forward => fwd.send(Out::Forward(f.header, m.clone())),
                            Route::Dropped => {}
                        },
                        Content::Undecodable { .. } if writer => fwd.send(Out::Raw(f.raw.clone())),
                        Content::Undecodable { .. } => {}
                    }
                }
            }
            #[allow(unreachable_code)]
            Ok::<(), crate::link::LinkError>(())
        })
    };

    let mut guidance = Guidance::new(
        config.arm_and_guide,
        Modes {
            guided: config.guided_mode,
            hold: config.hold_mode,
        },
    );
    let mut tun = Tunables {
        rule: config.rule,
        rate_source: config.rate_source,
        setpoint_hz: config.setpoint_hz,
        telemetry_timeout_s: config.telemetry_timeout_s,
        learn: config.learn,
        pin: super::learning::plan_pin(mission, policy),
    };
    let mut summary = Summary {
        phase: Phase::Idle,
        decisions: Vec::new(),
        setpoints_sent: 0,
        dropped: 0,
        fc_stats: LinkStats::default(),
        gcs_stats: LinkStats::default(),
        setpoint_latency_us: Vec::new(),
        setpoint_stamps_ms: Vec::new(),
        telemetry_superseded: 0,
    };
    let epoch = Instant::now();
    let mut streams_requested = false;
    let mut heartbeat = tokio::time::interval(Duration::from_secs(1));
    let mut dog = tokio::time::interval(Duration::from_millis(100));
    dog.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    heartbeat.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let status = |sev: MavSeverity, text: &str| {
        for line in statustext_lines(text) {
            to_gcs.send(Out::Own(messages::statustext(sev, line)));
        }
    };
    let say = |says: Vec<Say>| {
        for s in says {
            match s {
                Say::Gcs(m) => to_gcs.send(Out::Own(m)),
                Say::Info(t) => {
                    tracing::info!("{t}");
                    status(MavSeverity::MAV_SEVERITY_INFO, &t);
                }
                Say::Warn(t) => {
                    tracing::warn!("{t}");
                    status(MavSeverity::MAV_SEVERITY_WARNING, &t);
                }
            }
        }
    };
    // The vehicle time (ms) the phase value is stamped with: its newest telemetry's.
    let stamp = |st: &VehicleState| st.time_s.map_or(0, |t| (t * 1000.0).round() as u32);
    // The flight controller's frame against the mission's (a mission without a site: the
    // FC's local frame is the mission's, as it always was).
    let mut ask = OriginAsk::new(set_to);
    let mut frame: Result<FrameMap, FrameFault> =
        FcGeo::default().verdict(site, config.frame_tolerance_m);
    let mut map = FrameMap::Same;
    let mut frame_said: Option<u8> = None;
    let start_text = origin::start_text(site.as_ref(), set_to.as_ref());
    tracing::info!("{start_text}");
    status(MavSeverity::MAV_SEVERITY_INFO, &start_text);
    let mut fc_rx = fc_rx;
    let mut gcs_rx = gcs_rx;
    let mut stopping = false;
    let result = loop {
        let mut outs: Vec<Output> = Vec::new();
        let mut trigger: Option<Instant> = None;
        // The vehicle's state in the mission's frame (the last frame that checked out), as
        // the guidance and the replanning see it.
        let (tel, fc) = {
            let b = telem_rx.borrow();
            (map.state_to_mission(&b.0.state), b.0.fc)
        };
        tokio::select! {
            _ = &mut shutdown => {
                stopping = true;
                break Ok(());
            }
            r = &mut fc_rx => break match r {
                Ok(Err(e)) => Err(DaemonError::FcLink(e)),
                _ => Ok(()),
            },
            r = &mut gcs_rx => break match r {
                Ok(Err(e)) => Err(DaemonError::GcsLink(e)),
                _ => Ok(()),
            },
            changed = telem_rx.changed() => {
                if changed.is_err() {
                    break Ok(());
                }
                let (mut t, at) = telem_rx.borrow_and_update().clone();
                frame = t.geo.verdict(site, config.frame_tolerance_m);
                plan.set_fc_frame(frame.as_ref().ok().copied());
                if frame_said != Some(verdict_kind(&frame)) {
                    frame_said = Some(verdict_kind(&frame));
                    if let Some((sev, text)) = frame_change_text(&frame, site.is_some()) {
                        tracing::info!(?frame, comparison = ?t.geo.comparison, "{text}");
                        status(sev, &text);
                    }
                }
                match &frame {
                    Ok(m) => {
                        map = *m;
                        t.state = m.state_to_mission(&t.state);
                    }
                    Err(why) => {
                        // Nothing is decided or streamed on a frame that does not check out.
                        outs.extend(guidance.frame_fault(*why));
                        t.state.position_ned = None;
                    }
                }
                let flying = guidance.phase() == Phase::Flying;
                let source = wire.wind_source(&t.state);
                say(learning.on_state(&mut plan, &tun, &t.state, source, flying));
                t.state = wire.state(&t.state, |x, y| plan.policy().wind_at(x, y));
                taken.store(t.positions, Ordering::Relaxed);
                trigger = Some(at);
                if let (false, Some(fc)) = (streams_requested, t.fc) {
                    streams_requested = true;
                    tracing::info!(system = fc.0, component = fc.1, "flight controller found");
                    status(MavSeverity::MAV_SEVERITY_INFO, "leeway: flight controller found");
                    let us = (1e6 / tun.setpoint_hz) as f32;
                    for &id in config.fc_profile.streams() {
                        to_fc.send(Out::Own(messages::set_message_interval(fc, id, us)));
                    }
                    if site.is_some() {
                        let id = origin::GLOBAL_POSITION_INT_ID;
                        to_fc.send(Out::Own(messages::set_message_interval(fc, id, us)));
                    }
                }
                if config.autostart && guidance.phase() == Phase::Idle && frame.is_ok() {
                    let fresh = t.last_seen.is_some();
                    outs.extend(guidance.watchdog(fresh));
                    let (a, o) = guidance.command(Command::Start, &t.state);
                    if a == Accepted::Yes {
                        outs.extend(o);
                    }
                }
                // A replan ready is switched in just before a decision (at once when not flying).
                let due = !guidance.streaming()
                    || t.state.time_s.is_some_and(|now| {
                        guidance.decision_due(now, plan.policy().meta.vehicle.period_s)
                    });
                if let Some(sw) = plan.switch(due, &t.state) {
                    learning.replanned(plan.mission(), plan.policy());
                    say(sw.report(stamp(&t.state)));
                }
                let problem = match plan.policy().problem(plan.mission()) {
                    Ok(p) => p,
                    Err(e) => break Err(e.into()),
                };
                outs.extend(guidance.tick(&problem, &plan.policy().values, &(&tun).into(), &t.state));
            }
            Some((from, req)) = req_rx.recv() => match (&req, &frame) {
                (Request::Mission(m), _) => {
                    say(plan.on_mission(epoch.elapsed().as_secs_f64(), &from, m, &tel));
                }
                (Request::MissionDenied, _) => say(Replanning::denied(&from)),
                (Request::Reposition(m), _) => say(plan.on_reposition(&from, m, &tel)),
                // A start on a frame that does not check out: refused, saying why; the
                // pilot's vehicle is not asked for anything.
                (Request::Command(Command::Start | Command::Resume, id), Err(why)) => {
                    tracing::warn!(%why, "start refused: the flight controller's frame");
                    outs.push(Output::Warn(format!("no flight: {why}")));
                    let r = MavResult::MAV_RESULT_TEMPORARILY_REJECTED;
                    to_gcs.send(Out::Own(gcs::ack(*id, r, &from)));
                }
                (Request::Command(Command::Start | Command::Resume, _), Ok(m)) => {
                    if let Some(text) = frame_in_use_text(m, site.is_some()) {
                        status(MavSeverity::MAV_SEVERITY_INFO, &text);
                    }
                    handle_request(&mut guidance, &mut tun, &tel, &from, req, &to_gcs, &mut outs);
                }
                _ => handle_request(&mut guidance, &mut tun, &tel, &from, req, &to_gcs, &mut outs),
            },
            done = plan.finished() => {
                say(plan.on_done(done));
                if let Some(sw) = plan.switch(!guidance.streaming(), &tel) {
                    learning.replanned(plan.mission(), plan.policy());
                    say(sw.report(stamp(&tel)));
                }
            }
            Some(ev) = event_rx.recv() => match ev {
                Event::Ack(req, v) => {
                    tracing::info!(?req, verdict = ?v, "flight controller answered");
                    outs.extend(guidance.on_ack(req, v));
                }
                Event::Hands(t) => outs.extend(guidance.takeover(t)),
            },
            _ = heartbeat.tick() => {
                let hb = messages::companion_heartbeat();
                to_fc.send(Out::Own(hb.clone()));
                to_gcs.send(Out::Own(hb));
                to_gcs.send(Out::Own(gcs::phase_value(stamp(&tel), &guidance.phase())));
                for m in learning.values(stamp(&tel)) {
                    to_gcs.send(Out::Own(m));
                }
                if let (Some(_), Some(fc)) = (site, fc) {
                    let geo = telem_rx.borrow().0.geo;
                    let sets = ask.sets();
                    for m in ask.due(epoch.elapsed().as_secs_f64(), fc, &geo, &frame) {
                        to_fc.send(Out::Own(m));
                    }
                    if ask.sets() > sets {
                        let text = "leeway: no EKF origin: set to the site's anchor";
                        tracing::warn!(origin = ?set_to, "{text}");
                        status(MavSeverity::MAV_SEVERITY_WARNING, text);
                    }
                }
            }
            _ = dog.tick() => {
                let now = epoch.elapsed().as_secs_f64();
                let last = telem_rx.borrow().0.last_seen.map(|t| (t - epoch).as_secs_f64());
                let timeout = watchdog::timeout_s(tun.telemetry_timeout_s, config.lockstep_sim);
                say(plan.tick(now, &tel));
                let v = watchdog::check(now, last, timeout);
                if v != Verdict::NeverSeen {
                    outs.extend(guidance.watchdog(v == Verdict::Fresh));
                }
            }
        }
        let fc = telem_rx.borrow().0.fc.or(fc).unwrap_or((system_id, 1));
        for o in outs {
            match o {
                Output::Setpoint(sp, ms) => {
                    let sp = map.setpoint_to_fc(&sp);
                    let st = telem_rx.borrow().0.state;
                    dispatch(&to_fc, &to_gcs, wire.setpoint(&sp, ms, &st, fc));
                    summary.setpoints_sent += 1;
                    if summary.setpoint_stamps_ms.len() < RECORDED_SETPOINTS {
                        summary.setpoint_stamps_ms.push(ms);
                        if let Some(at) = trigger {
                            summary
                                .setpoint_latency_us
                                .push(at.elapsed().as_secs_f64() * 1e6);
                        }
                    }
                }
                Output::Decided(rec) => {
                    tracing::info!("decision {}", gcs::describe(&rec));
                    for m in gcs::decision_values(&rec) {
                        to_gcs.send(Out::Own(m));
                    }
                    summary.decisions.push(rec);
                }
                Output::CommandHold => {
                    to_fc.send(Out::Own(messages::set_custom_mode(fc, config.hold_mode)));
                }
                Output::ArmAndGuide { arm, guide } => {
                    if arm {
                        to_fc.send(Out::Own(messages::arm(fc, true)));
                    }
                    if guide {
                        to_fc.send(Out::Own(messages::set_custom_mode(fc, config.guided_mode)));
                    }
                }
                Output::PhaseChanged(p) => {
                    let sev = match p {
                        Phase::Failsafe => MavSeverity::MAV_SEVERITY_CRITICAL,
                        Phase::Hold(HoldReason::GoalReached) => MavSeverity::MAV_SEVERITY_NOTICE,
                        Phase::Hold(_) | Phase::PilotOverride(_) | Phase::Refused(_) => {
                            MavSeverity::MAV_SEVERITY_WARNING
                        }
                        _ => MavSeverity::MAV_SEVERITY_INFO,
                    };
                    tracing::info!(phase = %p, "state change");
                    status(sev, &p.to_string());
                    let st = telem_rx.borrow().0.state;
                    dispatch(&to_fc, &to_gcs, wire.on_phase(&p, &st, fc));
                    let now = stamp(&telem_rx.borrow().0.state);
                    to_gcs.send(Out::Own(gcs::phase_value(now, &p)));
                }
                Output::Warn(w) => {
                    tracing::warn!("{w}");
                    status(MavSeverity::MAV_SEVERITY_WARNING, &w);
                }
            }
        }
    };
    fc_rx.abort();
    gcs_rx.abort();
    if stopping && guidance.streaming() {
        // Stopped (SIGTERM/SIGINT) while streaming: leave the vehicle holding rather than in
        // guided mode with nobody streaming. Never otherwise: before a start, after a pilot
        // override or a refusal the mode is the pilot's (or the vehicle's own), and after our
        // own hold (goal, abort, failsafe) it may be the pilot's by now.
        let fc = telem_rx.borrow().0.fc.unwrap_or((system_id, 1));
        tracing::info!("stopping: hold commanded");
        to_fc.send(Out::Own(messages::set_custom_mode(fc, config.hold_mode)));
        dispatch(&to_fc, &to_gcs, wire.release(fc));
        status(
            MavSeverity::MAV_SEVERITY_WARNING,
            "leeway: stopping, hold commanded",
        );
    }
    // Whatever we queued last (the hold, the final status) reaches the wire before we return.
    tokio::join!(to_fc.drain(DRAIN), to_gcs.drain(DRAIN));
    summary.phase = guidance.phase();
    summary.dropped = dropped.load(Ordering::Relaxed);
    summary.telemetry_superseded = superseded.load(Ordering::Relaxed);
    summary.fc_stats = fc_link.stats();
    summary.gcs_stats = gcs_link.stats();
    result.map(|()| summary)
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

/// Which kind of verdict (said once per change of kind, not per centimetre).
fn verdict_kind(v: &Result<FrameMap, FrameFault>) -> u8 {
    match v {
        Ok(_) => 0,
        Err(FrameFault::NoOrigin) => 1,
        Err(FrameFault::NoGlobal) => 2,
        Err(FrameFault::Disagree { .. }) => 3,
    }
}

/// What to say when the frame's verdict changes kind (a mission without a site: nothing).
fn frame_change_text(
    v: &Result<FrameMap, FrameFault>,
    site: bool,
) -> Option<(MavSeverity, String)> {
    match v {
        _ if !site => None,
        Ok(m) => origin::origin_text(m).map(|t| (MavSeverity::MAV_SEVERITY_INFO, t)),
        Err(why) => Some((
            MavSeverity::MAV_SEVERITY_WARNING,
            format!("leeway: frame: {why}"),
        )),
    }
}

/// What a start says about the frame it flies on.
fn frame_in_use_text(m: &FrameMap, site: bool) -> Option<String> {
    if site {
        origin::origin_text(m)
    } else {
        Some(origin::start_text(None, None))
    }
}

/// Queue what a profile wants sent: the flight controller's in our own queue (under the
/// profile's header where it chose one), the ground stations' likewise.
fn dispatch(to_fc: &Sender, to_gcs: &Sender, sent: Vec<profile::Sent>) {
    for s in sent {
        match s {
            profile::Sent::Fc(m) => to_fc.send(Out::Own(m)),
            profile::Sent::FcAs(h, m) => to_fc.send(Out::OwnAs(h, m)),
            profile::Sent::Gcs(m) => to_gcs.send(Out::Own(m)),
        }
    }
}

/// `text` in pieces of at most 50 bytes (a `STATUSTEXT`'s field), cut at spaces where it can
/// be, so a long reason (the vehicle's own words) reaches the ground station whole.
fn statustext_lines(text: &str) -> Vec<&str> {
    const MAX: usize = 50;
    let mut lines = Vec::new();
    let mut rest = text.trim();
    while rest.len() > MAX {
        let mut end = MAX;
        while !rest.is_char_boundary(end) {
            end -= 1;
        }
        let cut = rest[..end].rfind(' ').filter(|&i| i > 0).unwrap_or(end);
        lines.push(rest[..cut].trim_end());
        rest = rest[cut..].trim_start();
    }
    lines.push(rest);
    lines
}

/// Whether a flight is under way (the parameters that must not change in flight are refused).
fn in_flight(phase: Phase) -> bool {
    matches!(phase, Phase::Engaging | Phase::Flying | Phase::Failsafe)
}

fn handle_request(
    guidance: &mut Guidance,
    tun: &mut Tunables,
    tel: &VehicleState,
    from: &MavHeader,
    req: Request,
    to_gcs: &Sender,
    outs: &mut Vec<Output>,
) {
    let flying = in_flight(guidance.phase());
    match req {
        Request::Command(cmd, id) => {
            let (a, o) = guidance.command(cmd, tel);
            outs.extend(o);
            let result = match a {
                Accepted::Yes => MavResult::MAV_RESULT_ACCEPTED,
                Accepted::Denied => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            };
            tracing::info!(?cmd, ?result, "ground-station command");
            to_gcs.send(Out::Own(gcs::ack(id, result, from)));
        }
        // The replanning's, handled in the loop.
        Request::Mission(_) | Request::MissionDenied | Request::Reposition(_) => {}
        Request::Unsupported(id) => {
            to_gcs.send(Out::Own(gcs::ack(
                id,
                MavResult::MAV_RESULT_UNSUPPORTED,
                from,
            )));
        }
        Request::Denied(id) => {
            tracing::warn!(
                ?id,
                system = from.system_id,
                "command from a read-only peer denied"
            );
            to_gcs.send(Out::Own(gcs::ack(id, MavResult::MAV_RESULT_DENIED, from)));
        }
        Request::ParamSetDenied(name) => {
            let e = super::params::ParamError::ReadOnly { name: name.clone() };
            outs.push(Output::Warn(e.to_string()));
            if let Some(m) = Tunables::index(&name).and_then(|i| gcs::param_value(tun, i)) {
                to_gcs.send(Out::Own(m));
            }
        }
        Request::ParamList => {
            for i in 0..NAMES.len() {
                if let Some(m) = gcs::param_value(tun, i) {
                    to_gcs.send(Out::Own(m));
                }
            }
        }
        Request::ParamRead(which) => {
            let i = match which {
                Ok(i) => Some(i),
                Err(name) => Tunables::index(&name),
            };
            if let Some(m) = i.and_then(|i| gcs::param_value(tun, i)) {
                to_gcs.send(Out::Own(m));
            }
        }
        Request::ParamSet(name, value) => match tun.set(&name, value, flying) {
            Ok(i) => {
                tracing::info!(param = %name, value, "parameter set");
                if let Some(m) = gcs::param_value(tun, i) {
                    to_gcs.send(Out::Own(m));
                }
            }
            Err(e) => {
                // Refused: the current value is echoed (as ArduPilot does) and the reason
                // goes out as a STATUSTEXT (Output::Warn logs it too).
                outs.push(Output::Warn(e.to_string()));
                if let Some(m) = Tunables::index(&name).and_then(|i| gcs::param_value(tun, i)) {
                    to_gcs.send(Out::Own(m));
                }
            }
        },
    }
}

#[cfg(test)]
mod tests {
    use super::statustext_lines;

    #[test]
    fn long_texts_are_cut_at_spaces_into_statustexts() {
        let t = "arming refused: FAILED (PreArm: Compass not calibrated)";
        let lines = statustext_lines(t);
        assert_eq!(
            lines,
            vec!["arming refused: FAILED (PreArm: Compass not", "calibrated)"]
        );
        assert_eq!(statustext_lines("flying"), vec!["flying"]);
        let solid = "é".repeat(40);
        let lines = statustext_lines(&solid);
        assert!(lines.iter().all(|l| l.len() <= 50));
        assert_eq!(lines.concat(), solid);
    }
}
