//! The control loop's state and its reactions: new telemetry (decisions and setpoints on the
//! vehicle's clock), a finished replan, an ack or a takeover, the 1 Hz heartbeat and the
//! 10 Hz watchdog (the companion's monotonic clock, see [`watchdog`]). Each reaction collects
//! the pure [`Guidance`]'s outputs and [`ControlLoop::emit`] turns them into MAVLink.
//!
//! Ground-station requests are in `requests.rs`. Nothing here waits: every message goes to a
//! bounded send queue ([`Sender`]).

use super::outcome::{DaemonError, Summary};
use super::queues::{Out, Sender};
use super::receivers::{Event, Latest, Telemetry};
use super::texts::{frame_change_text, next_text_id, statustexts, verdict_kind};
use crate::daemon::config::FlyConfig;
use crate::daemon::gcs;
use crate::daemon::learning::Learning;
use crate::daemon::origin::{self, FcGeo, OriginAsk};
use crate::daemon::params::Tunables;
use crate::daemon::replanning::{Replanning, Say};
use crate::daemon::watchdog::{self, Verdict};
use crate::fc::{Sent, Wire};
use crate::link::dialect::*;
use crate::link::messages;
use crate::link::telemetry::{RcChannels, VehicleState};
use crate::mission::site::Site;
use crate::pilot::frames::{FrameFault, FrameMap, Geodetic};
use crate::pilot::guidance::{Accepted, Command, Guidance, Modes, Output};
use crate::pilot::identification::IdentEnd;
use crate::pilot::phase::{HoldReason, Phase};
use crate::replan::worker::Done;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Setpoints whose latency and stamp [`Summary`] keeps (3.6 h at 10 Hz): a daemon that runs
/// for days neither grows without bound nor copies a huge vector in its control loop.
const RECORDED_SETPOINTS: usize = 1 << 17;
/// Decisions [`Summary`] keeps (30 days at one per 20 s): the soak's slow memory creep was
/// this list growing with every mission of a daemon that runs for weeks.
const RECORDED_DECISIONS: usize = 1 << 17;

/// The control loop: everything it decides with, and where its words go.
pub(super) struct ControlLoop<'a> {
    /// Modes, system id, the profile's streams, the frame tolerance.
    pub(super) config: &'a FlyConfig,
    /// The mission's anchor on the Earth; without one the FC's local frame is the mission's.
    site: Option<Site>,
    /// The plan flown, swapped whole by a replan in flight (and the mission protocol).
    pub(super) plan: Replanning,
    /// The wind learned in flight; it asks for replans with it.
    learning: Learning,
    /// How targets go out to this flight controller (the profile).
    wire: Wire,
    /// The pure flight logic.
    pub(super) guidance: Guidance,
    /// The parameters a ground station may read and set.
    pub(super) tun: Tunables,
    /// What the run reports when it ends.
    pub(super) summary: Summary,
    pub(super) to_fc: Sender,
    pub(super) to_gcs: Sender,
    /// The flight controller's latest state, to peek at (the inbox's copy marks what is new).
    latest: Latest,
    /// Positions taken up, for the receiver's count of superseded ones.
    taken: Arc<AtomicU64>,
    /// Asking for (and, GPS-less with `set_origin`, setting) the EKF origin.
    ask: OriginAsk,
    /// Whether [`origin::no_origin_hint`] was said (it is said once).
    no_origin_told: bool,
    /// The origin `set_origin` would give.
    set_to: Option<Geodetic>,
    /// The frame's verdict on the newest telemetry: nothing flies on an `Err`.
    pub(super) frame: Result<FrameMap, FrameFault>,
    /// The last frame that checked out: the vehicle's state in the mission's frame goes
    /// through it.
    map: FrameMap,
    /// The kind of verdict last said (said once per change of kind).
    frame_said: Option<u8>,
    /// Whether the flight controller's streams have been asked for.
    streams_requested: bool,
    /// The companion clock's zero (the watchdog's and the mission protocol's time).
    pub(super) epoch: Instant,
    /// The id of the last chunked `STATUSTEXT` (each long text's chunks share the next one).
    text_id: std::cell::Cell<u16>,
    /// What a restart that resumed a replanned destination says (again at each start).
    pub(super) resumed: Option<String>,
    /// Why this daemon waits for a start command whatever `autostart` says (the last one
    /// died engaged, [`crate::daemon::flight_state`]); cleared when it engages.
    held_off: Option<String>,
    /// Whether this daemon has engaged (and written the flight mark).
    engaged: bool,
    /// Heartbeats since the hold-off was last said.
    held_off_beats: u32,
}

/// While held off, the reason is said again every this many heartbeats (a ground station that
/// joins late hears it too).
const HOLD_OFF_REPEAT_BEATS: u32 = 10;

impl<'a> ControlLoop<'a> {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        config: &'a FlyConfig,
        site: Option<Site>,
        plan: Replanning,
        learning: Learning,
        wire: Wire,
        links: (Sender, Sender),
        latest: Latest,
        taken: Arc<AtomicU64>,
        set_to: Option<Geodetic>,
    ) -> Self {
        let guidance = Guidance::new(
            config.arm_and_guide,
            Modes {
                guided: config.guided_mode,
                hold: config.hold_mode,
            },
        );
        let mut guidance = guidance;
        guidance.identify = config.identification;
        guidance.calibrate = config.calibrate;
        let tun = config.tunables_at_start(crate::daemon::learning::plan_pin(
            plan.mission(),
            plan.policy(),
        ));
        let (to_fc, to_gcs) = links;
        let cl = ControlLoop {
            config,
            site,
            plan,
            learning,
            wire,
            guidance,
            tun,
            summary: Summary::default(),
            to_fc,
            to_gcs,
            latest,
            taken,
            ask: OriginAsk::new(set_to),
            no_origin_told: false,
            set_to,
            frame: FcGeo::default().verdict(site, config.frame_tolerance_m),
            map: FrameMap::Same,
            frame_said: None,
            streams_requested: false,
            epoch: Instant::now(),
            text_id: std::cell::Cell::new(0),
            resumed: None,
            held_off: None,
            engaged: false,
            held_off_beats: 0,
        };
        let start_text = origin::start_text(site.as_ref(), set_to.as_ref());
        tracing::info!("{start_text}");
        cl.status(MavSeverity::MAV_SEVERITY_INFO, &start_text);
        cl
    }

    /// A restart flies a replanned destination: say `text` now (log and ground stations) and
    /// at each start or resume command.
    pub(super) fn announce_resumed(&mut self, text: String) {
        tracing::info!("{text}");
        self.status(MavSeverity::MAV_SEVERITY_NOTICE, &text);
        self.resumed = Some(text);
    }

    /// Wait for a start command whatever `autostart` says, because of `why`: said now (log
    /// and ground stations) and every [`HOLD_OFF_REPEAT_BEATS`] s until it engages.
    pub(super) fn hold_off(&mut self, why: String) {
        tracing::warn!("{why}");
        self.warn_all(crate::daemon::flight_state::HOLD_OFF_TEXT);
        self.held_off = Some(why);
    }

    /// A warning to the log and every ground station.
    pub(super) fn warn_all(&self, text: &str) {
        tracing::warn!("{text}");
        self.status(MavSeverity::MAV_SEVERITY_WARNING, text);
    }

    /// The flight mark: engaged (on leaving idle, once). A mark that cannot be written is
    /// said and the flight goes on.
    fn mark_engaged(&mut self) {
        self.engaged = true;
        self.held_off = None;
        let Some(path) = &self.config.state_file else {
            return;
        };
        let mark = crate::daemon::flight_state::Mark::Engaged {
            pid: std::process::id(),
            since_unix_s: crate::link::tlog::now_epoch_us() / 1_000_000,
        };
        if let Err(e) = crate::daemon::flight_state::write(path, &mark) {
            self.warn_all(&format!("leeway: {e}"));
        }
    }

    /// A clean stop: the flight mark says stopped, if this daemon engaged (one that only
    /// waited leaves the mark it found, so the next one waits too).
    pub(super) fn mark_stopped(&mut self) {
        let (true, Some(path)) = (self.engaged, &self.config.state_file) else {
            return;
        };
        if let Err(e) =
            crate::daemon::flight_state::write(path, &crate::daemon::flight_state::Mark::Stopped)
        {
            tracing::warn!("{e}");
        }
    }

    /// The vehicle's state in the mission's frame (through the last frame that checked out),
    /// as the guidance and the replanning see it, and the flight controller's ids.
    pub(super) fn seen(&self) -> (VehicleState, Option<(u8, u8)>) {
        let b = self.latest.borrow();
        (self.map.state_to_mission(&b.0.state), b.0.fc)
    }

    /// Whether the mission has a site (the frame checks apply).
    pub(super) fn site_known(&self) -> bool {
        self.site.is_some()
    }

    /// The vehicle time (ms) a value is stamped with: its newest telemetry's.
    pub(super) fn stamp(st: &VehicleState) -> u32 {
        st.time_s.map_or(0, |t| (t * 1000.0).round() as u32)
    }

    /// `text` to the ground stations, in as many `STATUSTEXT`s as it takes.
    pub(super) fn status(&self, sev: MavSeverity, text: &str) {
        let id = next_text_id(self.text_id.get());
        self.text_id.set(id);
        for m in statustexts(sev, text, id) {
            self.to_gcs.own(m);
        }
    }

    /// What the replanning wants said: values to the ground stations, texts to both the log
    /// and the ground stations.
    pub(super) fn say(&self, says: Vec<Say>) {
        for s in says {
            match s {
                Say::Gcs(m) => self.to_gcs.own(m),
                Say::Info(t) => {
                    tracing::info!("{t}");
                    self.status(MavSeverity::MAV_SEVERITY_INFO, &t);
                }
                Say::Warn(t) => {
                    tracing::warn!("{t}");
                    self.status(MavSeverity::MAV_SEVERITY_WARNING, &t);
                }
            }
        }
    }

    /// New telemetry: check the frame, learn the wind, ask for streams once, start when told
    /// to start by itself, switch in a ready replan at a decision instant, and tick the
    /// guidance (decisions and setpoints).
    pub(super) fn on_telemetry(
        &mut self,
        mut t: Telemetry,
        at: Instant,
    ) -> Result<(), DaemonError> {
        let mut outs = Vec::new();
        self.frame = t.geo.verdict(self.site, self.config.frame_tolerance_m);
        self.plan.set_fc_frame(self.frame.as_ref().ok().copied());
        self.plan.set_rule(self.tun.settings.rule);
        let kind = verdict_kind(&self.frame);
        if self.frame_said != Some(kind) {
            self.frame_said = Some(kind);
            if let Some((sev, text)) = frame_change_text(&self.frame, self.site.is_some()) {
                tracing::info!(frame = ?self.frame, comparison = ?t.geo.comparison, "{text}");
                self.status(sev, &text);
            }
        }
        match &self.frame {
            Ok(m) => {
                self.map = *m;
                t.state = m.state_to_mission(&t.state);
            }
            Err(why) => {
                // Nothing is decided or streamed on a frame that does not check out.
                outs.extend(self.guidance.frame_fault(*why));
                t.state.position_ned = None;
            }
        }
        let flying = self.guidance.phase() == Phase::Flying;
        let source = self.wire.wind_source(&t.state);
        let says = self
            .learning
            .on_state(&mut self.plan, &self.tun, &t.state, source, flying);
        self.say(says);
        let plan = &self.plan;
        t.state = self
            .wire
            .state(&t.state, |x, y| plan.policy().wind_at(x, y));
        self.taken.store(t.positions, Ordering::Relaxed);
        if let (false, Some(fc)) = (self.streams_requested, t.fc) {
            self.request_streams(fc);
        }
        if self.config.autostart
            && self.held_off.is_none()
            && self.guidance.phase() == Phase::Idle
            && self.frame.is_ok()
        {
            let fresh = t.last_seen.is_some();
            outs.extend(self.guidance.watchdog(fresh));
            let (a, o) = self.guidance.command(self.start_command(), &t.state);
            if a == Accepted::Yes {
                outs.extend(o);
            }
        }
        // A replan ready is switched in just before a decision (at once when not flying).
        let period_s = self.plan.policy().meta.vehicle.period_s;
        let due = !self.guidance.streaming()
            || t.state
                .time_s
                .is_some_and(|now| self.guidance.decision_due(now, period_s));
        self.switch_plan(due, &t.state);
        let problem = self.plan.policy().problem(self.plan.mission())?;
        let guard = self.guidance.guard();
        outs.extend(self.guidance.tick(
            &problem,
            &self.plan.policy().values,
            &self.tun.settings,
            &t.state,
        ));
        self.emit(outs, Some(at));
        if self.guidance.guard() != guard {
            let ms = Self::stamp(&t.state);
            self.to_gcs.own(gcs::guard_value(ms, self.guidance.guard()));
        }
        Ok(())
    }

    /// What a start (`MAV_CMD_MISSION_START`, `--autostart`) flies: the identification
    /// script with `--identify`, else the policy.
    pub(super) fn start_command(&self) -> Command {
        if self.config.identify {
            Command::Identify
        } else {
            Command::Start
        }
    }

    /// Whether the identification script can be flown on this mission (its box against the
    /// rate axis and the vehicle), or why not.
    pub(super) fn identification_fits(&self) -> Result<(), String> {
        let p = self.plan.mission();
        self.config.identification.check(&p.vehicle, &p.grid.rate)
    }

    /// The flight controller is found: ask for its streams at the setpoint rate (and its
    /// global position, to check the frame, on a mission with a site).
    fn request_streams(&mut self, fc: (u8, u8)) {
        self.streams_requested = true;
        tracing::info!(system = fc.0, component = fc.1, "flight controller found");
        self.status(
            MavSeverity::MAV_SEVERITY_INFO,
            "leeway: flight controller found",
        );
        let us = (1e6 / self.tun.settings.setpoint_hz) as f32;
        for &id in self.config.fc_profile.streams() {
            self.to_fc.own(messages::set_message_interval(fc, id, us));
        }
        if self.site.is_some() {
            let id = origin::GLOBAL_POSITION_INT_ID;
            self.to_fc.own(messages::set_message_interval(fc, id, us));
        }
    }

    /// Switch in a replan that is ready (a destination's at once, a wind replan's when
    /// `due`), and report it. A new destination switched in while flying is decided with at
    /// the next telemetry, not at the end of the action flown.
    fn switch_plan(&mut self, due: bool, st: &VehicleState) {
        if let Some(sw) = self.plan.switch(due, st) {
            self.learning
                .replanned(self.plan.mission(), self.plan.policy());
            if sw.wind.is_none() {
                self.guidance.decide_now();
            }
            self.say(sw.report(Self::stamp(st)));
        }
    }

    /// The replan worker finished: report it, and switch a new destination in at once (a
    /// wind replan too when not streaming; else at the next decision instant, in
    /// [`Self::on_telemetry`]).
    pub(super) fn on_replan_done(&mut self, done: Done) {
        let says = self.plan.on_done(done);
        self.say(says);
        let (tel, _) = self.seen();
        self.switch_plan(!self.guidance.streaming(), &tel);
    }

    /// An answer from the flight controller, or someone else's hands on the vehicle (seen
    /// on the ground link).
    pub(super) fn on_event(&mut self, ev: Event) {
        let outs = match ev {
            Event::Ack(req, v) => {
                tracing::info!(?req, verdict = ?v, "flight controller answered");
                self.guidance.on_ack(req, v)
            }
            Event::Hands(t) => self.guidance.takeover(t),
        };
        self.emit(outs, None);
    }

    /// The flight controller's `RC_CHANNELS`: a takeover when the stick watch finds it
    /// flying sticks that are not ours.
    pub(super) fn on_sticks(&mut self, rc: RcChannels) {
        if let Some(t) = self.wire.on_rc_channels(&rc) {
            tracing::warn!(pulses = ?rc.pulses, "the flight controller flies sticks that are not ours: {t}");
            let outs = self.guidance.takeover(t);
            self.emit(outs, None);
        }
    }

    /// 1 Hz: our heartbeat to both links, the phase, the terrain guard's state, the
    /// learned wind, the air-data calibration and the destination that will be flown (`lw_goal_*`, so a station that
    /// joins late, or after a restart that resumed a replanned destination, knows it) to the
    /// ground stations, and the EKF origin asked for (or set) while it is unknown.
    pub(super) fn on_heartbeat(&mut self) {
        let (tel, fc) = self.seen();
        let hb = messages::companion_heartbeat_in(gcs::system_status(&self.guidance.phase()));
        self.to_fc.own(hb.clone());
        self.to_gcs.own(hb);
        let now_ms = Self::stamp(&tel);
        self.to_gcs
            .own(gcs::phase_value(now_ms, &self.guidance.phase()));
        self.to_gcs
            .own(gcs::guard_value(now_ms, self.guidance.guard()));
        for m in self.learning.values(now_ms) {
            self.to_gcs.own(m);
        }
        let calibration = crate::pilot::air_data::CalibrationSettings::default();
        for m in crate::daemon::air_data::values(self.guidance.air_data(), &calibration, now_ms) {
            self.to_gcs.own(m);
        }
        for m in gcs::goal_values(now_ms, self.plan.destination()) {
            self.to_gcs.own(m);
        }
        if self.held_off.is_some() {
            self.held_off_beats += 1;
            if self.held_off_beats >= HOLD_OFF_REPEAT_BEATS {
                self.held_off_beats = 0;
                self.status(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    crate::daemon::flight_state::HOLD_OFF_TEXT,
                );
            }
        }
        if let (Some(_), Some(fc)) = (self.site, fc) {
            let geo = self.latest.borrow().0.geo;
            let sets = self.ask.sets();
            let now_s = self.epoch.elapsed().as_secs_f64();
            for m in self.ask.due(now_s, fc, &geo, &self.frame) {
                self.to_fc.own(m);
            }
            if self.ask.sets() > sets {
                let text = "leeway: no EKF origin: set to the site's anchor";
                tracing::warn!(origin = ?self.set_to, "{text}");
                self.status(MavSeverity::MAV_SEVERITY_WARNING, text);
            }
            if !self.no_origin_told {
                if let Some(text) = origin::no_origin_hint(&self.ask, &geo) {
                    self.no_origin_told = true;
                    tracing::warn!("{text}");
                    self.status(MavSeverity::MAV_SEVERITY_WARNING, text);
                }
            }
        }
    }

    /// 10 Hz, on the companion's clock: the mission protocol's timeouts and the telemetry
    /// watchdog.
    pub(super) fn on_watchdog(&mut self) {
        let (tel, _) = self.seen();
        let now = self.epoch.elapsed().as_secs_f64();
        let last = self
            .latest
            .borrow()
            .0
            .last_seen
            .map(|t| (t - self.epoch).as_secs_f64());
        let timeout = watchdog::timeout_s(self.tun.telemetry_timeout_s, self.config.lockstep_sim);
        let says = self.plan.tick(now, &tel);
        self.say(says);
        let v = watchdog::check(now, last, timeout);
        if v != Verdict::NeverSeen {
            let outs = self.guidance.watchdog(v == Verdict::Fresh);
            self.emit(outs, None);
        }
    }

    /// The guidance's outputs as MAVLink: setpoints through the frame map and the profile,
    /// decisions and phases reported, mode and arming requests. `trigger`: when the
    /// telemetry that caused them arrived (the setpoint latency is measured from it).
    pub(super) fn emit(&mut self, outs: Vec<Output>, trigger: Option<Instant>) {
        let fc = self
            .latest
            .borrow()
            .0
            .fc
            .unwrap_or((self.config.system_id, 1));
        for o in outs {
            match o {
                Output::Setpoint(sp, ms) => {
                    let sp = self.map.setpoint_to_fc(&sp);
                    let st = self.latest.borrow().0.state;
                    let sent = self.wire.setpoint(&sp, ms, &st, fc);
                    self.dispatch(sent);
                    self.record_setpoint(ms, trigger);
                }
                Output::Decided(rec) => {
                    tracing::info!("decision {}", gcs::describe(&rec));
                    for m in gcs::decision_values(&rec) {
                        self.to_gcs.own(m);
                    }
                    if self.summary.decisions.len() < RECORDED_DECISIONS {
                        self.summary.decisions.push(rec);
                    }
                }
                Output::CommandHold => {
                    self.to_fc
                        .own(messages::set_custom_mode(fc, self.config.hold_mode));
                }
                Output::ArmAndGuide { arm, guide } => {
                    if arm {
                        self.to_fc.own(messages::arm(fc, true));
                    }
                    if guide {
                        self.to_fc
                            .own(messages::set_custom_mode(fc, self.config.guided_mode));
                    }
                }
                Output::PhaseChanged(p) => {
                    tracing::info!(phase = %p, "state change");
                    if p != Phase::Idle && !self.engaged {
                        self.mark_engaged();
                    }
                    self.status(phase_severity(&p), &p.to_string());
                    let st = self.latest.borrow().0.state;
                    let sent = self.wire.on_phase(&p, &st, fc);
                    self.dispatch(sent);
                    self.to_gcs.own(gcs::phase_value(Self::stamp(&st), &p));
                }
                Output::Warn(w) => {
                    tracing::warn!("{w}");
                    self.status(MavSeverity::MAV_SEVERITY_WARNING, &w);
                }
            }
        }
    }

    /// Count a setpoint sent and keep its stamp and latency (the first
    /// [`RECORDED_SETPOINTS`]).
    fn record_setpoint(&mut self, ms: u32, trigger: Option<Instant>) {
        let s = &mut self.summary;
        s.setpoints_sent += 1;
        if s.setpoint_stamps_ms.len() < RECORDED_SETPOINTS {
            s.setpoint_stamps_ms.push(ms);
            if let Some(at) = trigger {
                s.setpoint_latency_us.push(at.elapsed().as_secs_f64() * 1e6);
            }
        }
    }

    /// Queue what a profile wants sent: the flight controller's in our own queue (under the
    /// profile's header where it chose one), the ground stations' likewise.
    fn dispatch(&self, sent: Vec<Sent>) {
        for s in sent {
            match s {
                Sent::Fc(m) => self.to_fc.own(m),
                Sent::FcAs(h, m) => self.to_fc.send(Out::OwnAs(h, m)),
                Sent::Gcs(m) => self.to_gcs.own(m),
            }
        }
    }

    /// Stopped (SIGTERM/SIGINT): if streaming, leave the vehicle holding rather than in
    /// guided mode with nobody streaming. Never otherwise: before a start, after a pilot
    /// override or a refusal the mode is the pilot's (or the vehicle's own), and after our
    /// own hold (goal, abort, failsafe) it may be the pilot's by now.
    pub(super) fn on_shutdown(&mut self) {
        if !self.guidance.streaming() {
            return;
        }
        let fc = self
            .latest
            .borrow()
            .0
            .fc
            .unwrap_or((self.config.system_id, 1));
        tracing::info!("stopping: hold commanded");
        self.to_fc
            .own(messages::set_custom_mode(fc, self.config.hold_mode));
        let sent = self.wire.release(fc);
        self.dispatch(sent);
        self.status(
            MavSeverity::MAV_SEVERITY_WARNING,
            "leeway: stopping, hold commanded",
        );
    }
}

/// How loud a phase change is on the ground link.
fn phase_severity(p: &Phase) -> MavSeverity {
    match p {
        Phase::Failsafe => MavSeverity::MAV_SEVERITY_CRITICAL,
        Phase::Hold(HoldReason::GoalReached)
        | Phase::Hold(HoldReason::Identification(IdentEnd::Done { .. })) => {
            MavSeverity::MAV_SEVERITY_NOTICE
        }
        Phase::Hold(_) | Phase::PilotOverride(_) | Phase::Refused(_) => {
            MavSeverity::MAV_SEVERITY_WARNING
        }
        _ => MavSeverity::MAV_SEVERITY_INFO,
    }
}
