//! PURE: the one flight logic, on the VEHICLE's clock: the `leeway fly` daemon runs it
//! against a MAVLink flight controller, and `leeway eval`'s in-process flight
//! (`leeway_sitl::inprocess`) against the simulator. Fed the folded telemetry
//! ([`VehicleState`]) after every message, ground-station commands, the flight controller's
//! answers to our requests ([`Guidance::on_ack`]), other hands seen on the ground link
//! ([`Guidance::takeover`]) and watchdog verdicts; answers with [`Output`]s for the I/O layer
//! to send. No sockets, no wall clock.
//!
//! Phases: `Idle` (waiting for a start) → `Engaging` (a start: arm and switch to guided ONCE,
//! with at most [`ENGAGE_REQUESTS`] requests, streaming meanwhile) → `Flying` (the vehicle was
//! seen armed and guided; a decision every T s of vehicle time, setpoints at `setpoint_hz`) →
//! `Hold(why)` (goal reached, outside the grid or the heading range, ground abort) or
//! `Failsafe` (telemetry lost). While flying, the clearance guard ([`super::terrain_guard`])
//! is judged at every tick: too low above the ground (now or along the look-ahead track) it
//! slows the vehicle and climbs at full authority, and below its hard floor the flight holds
//! (`Hold(Terrain)`) before contact. `Refused(why)`: the vehicle refused or ignored our arm / mode
//! requests; nothing more is asked. `PilotOverride(what)`: someone else changed the vehicle
//! (a mode we did not ask for, a disarm, an emergency, an RC override or another station's
//! setpoints): the daemon stops streaming at once and commands NOTHING (no hold: the pilot's
//! mode is the pilot's). From `Hold`, `Failsafe`, `Refused` and `PilotOverride` only a ground
//! station's start or resume flies again (with fresh telemetry), and that engages afresh.

use super::air_data::{AirDataCalibration, AirDataEstimate, BiasPrior, CalibrationSettings};
use super::calibration_manoeuvre::{CalStep, CalibrateSettings, Manoeuvre};
use super::decision::{decide, xy_cell, Decision, Measured, NoDecision};
use super::hold_watch::{HoldWatch, WatchLimits};
use super::identification::{self as ident, IdentifySettings, Script, ScriptSetpoint};
use super::phase::{AckVerdict, FcRequest, HoldReason, Phase, Refusal, Takeover};
use super::setpoint::{ActiveAction, Setpoints};
use super::settings::{RateSource, Settings};
use super::terrain_guard::{self, Clearance, GuardState};
use super::terrain_lookahead::{ground_under_hull, Ahead, Track};
use super::vehicle::{BodySetpoint, VehicleState};
use super::vehicle_checks::{TelemetryMonitor, Verdict, RESTART_CLOCK_BACK_S};
use crate::mdp::problem::Problem;
use crate::wind::weight::{weighed_wind, AirDataUse};
use std::ops::ControlFlow;

/// One decision with its inputs, as logged and published.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecisionRecord {
    /// Vehicle time of the decision, s.
    pub time_s: f64,
    pub measured: Measured,
    pub decision: Decision,
}

/// What the I/O layer must do.
// A decision is large but produced once per T seconds; boxing it buys nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// Stream this setpoint, stamped with vehicle time (ms).
    Setpoint(BodySetpoint, u32),
    /// Publish a decision.
    Decided(DecisionRecord),
    /// Command the vehicle's hold mode.
    CommandHold,
    /// Arm the vehicle and/or switch it to guided (each only if needed).
    ArmAndGuide { arm: bool, guide: bool },
    /// The phase changed: tell the ground station.
    PhaseChanged(Phase),
    /// A warning for the ground station that does not change the phase.
    Warn(String),
}

/// A command from the ground station.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    Start,
    Hold,
    Resume,
    /// Fly the identification script ([`super::identification`]) instead of the policy: a
    /// new flight, engaged as a start is.
    Identify,
}

/// What a flight flies: the policy's decisions, the identification script, or the
/// calibration manoeuvre before the mission's first decision (a script is `None` until its
/// first tick, which places the box round where the vehicle is then).
#[derive(Debug, Clone)]
enum Flown {
    Mission,
    Identification(Option<Box<Script>>),
    Calibration(Option<Box<Manoeuvre>>),
}

/// Whether a command was accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accepted {
    Yes,
    /// Not now (e.g. resume with stale telemetry, start before telemetry).
    Denied,
}

/// The vehicle's custom mode numbers the daemon asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Modes {
    /// The mode whose setpoints we stream (`guided_mode`).
    pub guided: u32,
    /// The mode we command to hold (`hold_mode`): expected after our own hold commands.
    pub hold: u32,
}

/// The state machine.
#[derive(Debug, Clone)]
pub struct Guidance {
    phase: Phase,
    active: Option<ActiveAction>,
    last_setpoint_s: Option<f64>,
    /// Arm / mode requests sent since this flight's start, and when the last went.
    requests: u32,
    last_request_s: Option<f64>,
    /// Whether the vehicle has been seen armed, and in the guided mode, since this flight's
    /// start: from then on losing either is someone else's doing.
    seen_armed: bool,
    seen_guided: bool,
    pub arm_and_guide: bool,
    pub modes: Modes,
    /// Whether the latest watchdog verdict was fresh.
    telemetry_fresh: bool,
    /// Our own hold command has gone out and the vehicle has not yet been seen in the hold
    /// mode. Until it has (or [`REQUEST_RETRY_S`] of engaging have passed), a guided
    /// heartbeat may predate that command: a resume right after a hold must not take it as
    /// "guided", or the hold landing a moment later would look like a pilot's mode change.
    own_hold_pending: bool,
    /// Vehicle time at which this engagement began waiting for that hold to show.
    hold_wait_since_s: Option<f64>,
    /// The checks on the vehicle's telemetry (restarts, unknown positions, stalled clocks,
    /// skew, stale wind), fresh at each start.
    monitor: TelemetryMonitor,
    /// Vehicle time at which the goal was reached: a start after it is a new flight only
    /// once the vehicle has restarted (its clock went back), i.e. a new power-up.
    goal_clock_s: Option<f64>,
    /// Whether the clearance guard has the vehicle (climbing) this flight.
    guard: GuardState,
    /// Whether the vehicle has been at the guard's `min_agl` or above this flight: from then
    /// on the hard floor holds (before, a launch from the ground is climbed out).
    floor_live: bool,
    /// The watch over the vehicle after our own hold, fresh at each hold.
    after_hold: HoldWatch,
    /// A new plan was switched in mid-action ([`Guidance::decide_now`]): the next tick
    /// decides with it.
    redecide: bool,
    /// The air-data calibration, fed every new wind report while it runs (kept over holds
    /// and resumes: the bias is the sensor's, per power-up; a restart's clock going back
    /// starts it afresh).
    calibration: AirDataCalibration,
    /// Vehicle time of the last wind report fed to it, s.
    calibration_fed_s: f64,
    /// What this flight flies.
    flown: Flown,
    /// The identification flight's settings (the daemon's `identify_*` keys).
    pub identify: IdentifySettings,
    /// A mission's start flies the calibration manoeuvre first ([`super::calibration_manoeuvre`],
    /// the daemon's `calibrate` keys); `None`: the mission's first decision at once.
    pub calibrate: Option<CalibrateSettings>,
}

/// Seconds of vehicle time between arm / mode requests while they have not taken: two
/// heartbeats at ArduPilot's and the SITL's 1 Hz, so a request is not repeated merely
/// because the heartbeat that shows it taking is still on its way.
pub const REQUEST_RETRY_S: f64 = 2.0;
/// Arm / mode requests per start; one retry interval after the last, the flight is refused.
pub const ENGAGE_REQUESTS: u32 = 3;

impl Guidance {
    pub fn new(arm_and_guide: bool, modes: Modes) -> Self {
        Guidance {
            phase: Phase::Idle,
            active: None,
            last_setpoint_s: None,
            requests: 0,
            last_request_s: None,
            seen_armed: false,
            seen_guided: false,
            arm_and_guide,
            modes,
            telemetry_fresh: false,
            own_hold_pending: false,
            hold_wait_since_s: None,
            monitor: TelemetryMonitor::default(),
            goal_clock_s: None,
            guard: GuardState::Clear,
            floor_live: false,
            after_hold: HoldWatch::default(),
            redecide: false,
            calibration: AirDataCalibration::new(CalibrationSettings::default()),
            calibration_fed_s: f64::NEG_INFINITY,
            flown: Flown::Mission,
            identify: IdentifySettings::default(),
            calibrate: None,
        }
    }

    /// Whether this flight flies the identification script.
    pub fn identifying(&self) -> bool {
        matches!(self.flown, Flown::Identification(_))
    }

    /// Whether this flight flies the calibration manoeuvre now (before its mission).
    pub fn calibrating(&self) -> bool {
        matches!(self.flown, Flown::Calibration(_))
    }

    /// The air-data calibration's estimate (none before it has taken a report, or while
    /// it does not run).
    pub fn air_data(&self) -> Option<AirDataEstimate> {
        self.calibration.estimate()
    }

    /// Start the air-data calibration from `prior` (a previous flight's estimate of this
    /// sensor, a study's oracle) instead of from no bias; before the flight's first report.
    pub fn set_air_data_prior(&mut self, prior: BiasPrior) -> Result<(), String> {
        let settings = *self.calibration.settings();
        self.calibration = AirDataCalibration::with_bias_prior(settings, prior)?;
        Ok(())
    }

    /// Feed a new wind report to the calibration (when it runs).
    fn feed_calibration(&mut self, tun: &Settings, st: &VehicleState) {
        if !(tun.air_data.calibrates() || self.calibrating()) {
            return;
        }
        if let (Some(t), Some(yaw), Some(w)) = (st.wind_time_s, st.yaw_rad, st.wind_ne) {
            if t != self.calibration_fed_s {
                self.calibration_fed_s = t;
                self.calibration.observe(t, yaw, w);
            }
        }
    }

    /// The wind the decisions and the guard fly on, from the reported `measured` and the
    /// plan's `designated` wind here ([`AirDataUse`]).
    fn flown_wind(&self, tun: &Settings, measured: [f64; 2], designated: [f64; 2]) -> [f64; 2] {
        match (tun.air_data, self.calibration.estimate()) {
            (AirDataUse::Off, _) | (_, None) => measured,
            (AirDataUse::Calibrate, Some(e)) => e.wind_ne,
            (AirDataUse::Weigh, Some(e)) => weighed_wind(e.wind_ne, designated, e.wind_sd_mps),
        }
    }

    /// What to add to the surge setpoint: the calibrated surge bias where the flight
    /// controller holds an airspeed ([`Settings::correct_surge`]), else nothing. From any
    /// estimate, identified or not: corrected only once identified, the realistic preset's
    /// expected rows lost 10-23 points (`results/sensitivity/air-data/identified-only`, flown
    /// before the SITL's yaw loop was fixed), the posterior mean
    /// being already shrunk toward no bias where the headings say little.
    fn surge_correction(&self, tun: &Settings) -> f64 {
        match self.calibration.estimate() {
            Some(e) if tun.air_data.calibrates() && tun.correct_surge => e.surge_correction_mps(),
            _ => 0.0,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase.clone()
    }

    /// Whether the daemon streams setpoints now (a flight is engaging or flying).
    pub fn streaming(&self) -> bool {
        matches!(self.phase, Phase::Engaging | Phase::Flying)
    }

    /// The action being flown.
    pub fn active(&self) -> Option<ActiveAction> {
        self.active
    }

    /// Whether the clearance guard has the vehicle (slowed down and climbing).
    pub fn guard(&self) -> GuardState {
        self.guard
    }

    fn enter(&mut self, phase: Phase, out: &mut Vec<Output>) {
        if self.phase != phase {
            if matches!(phase, Phase::Hold(_)) {
                self.after_hold = HoldWatch::default();
            }
            self.phase = phase.clone();
            out.push(Output::PhaseChanged(phase));
        }
    }

    fn stop_streaming(&mut self) {
        self.active = None;
        self.last_setpoint_s = None;
        self.redecide = false;
    }

    /// A new plan (an operator's new destination) was switched in while an action flies:
    /// decide with it at the next telemetry rather than at the end of the action, so the new
    /// destination is flown at once. That decision starts from the yaw rate the action's
    /// ramp has reached by then (its target, as at any decision). Nothing while no action
    /// flies (the first decision comes anyway).
    pub fn decide_now(&mut self) {
        self.redecide = self.active.is_some();
    }

    /// Stop on the vehicle's account: setpoints stop, no mode is commanded (a flight
    /// controller that restarted or lost its position is in no state to take one).
    fn stand_down(&mut self, why: HoldReason, out: &mut Vec<Output>) {
        self.stop_streaming();
        self.enter(Phase::Hold(why), out);
    }

    fn hold(&mut self, why: HoldReason, out: &mut Vec<Output>) {
        self.stop_streaming();
        self.command_hold(out);
        self.enter(Phase::Hold(why), out);
    }

    /// Command our hold mode, and remember that it is on its way.
    fn command_hold(&mut self, out: &mut Vec<Output>) {
        self.own_hold_pending = true;
        out.push(Output::CommandHold);
    }

    /// Someone else has the vehicle: stop at once, command nothing.
    fn overridden(&mut self, what: Takeover, out: &mut Vec<Output>) {
        self.stop_streaming();
        self.enter(Phase::PilotOverride(what), out);
    }

    /// A ground-station command (or `--autostart`, as [`Command::Start`]).
    pub fn command(&mut self, cmd: Command, st: &VehicleState) -> (Accepted, Vec<Output>) {
        let mut out = Vec::new();
        let ready = self.telemetry_fresh
            && st.position_ned.is_some()
            && !st.position_unknown
            && st.yaw_rad.is_some();
        let accepted = match cmd {
            Command::Hold => {
                match self.phase {
                    Phase::Idle => {}
                    // Not ours to hold: the pilot's (or the vehicle's own) mode stands.
                    Phase::PilotOverride(_) | Phase::Refused(_) => out.push(Output::Warn(
                        "not flying: no hold commanded, mode stands".to_string(),
                    )),
                    _ => self.hold(HoldReason::Abort, &mut out),
                }
                Accepted::Yes
            }
            Command::Start | Command::Resume | Command::Identify => {
                let identify = cmd == Command::Identify;
                if !ready {
                    Accepted::Denied
                } else if self.streaming()
                    && cmd != Command::Resume
                    && identify != self.identifying()
                {
                    // One flight at a time: hold the one flying before starting the other.
                    out.push(Output::Warn(
                        "flying: hold first, then start the other flight".to_string(),
                    ));
                    Accepted::Denied
                } else if self.streaming() {
                    Accepted::Yes
                } else if cmd == Command::Resume && self.identifying() {
                    // The script's box is round where it began: it starts afresh, or not.
                    out.push(Output::Warn(
                        "identification does not resume: identify again".to_string(),
                    ));
                    Accepted::Denied
                } else if !identify
                    && ((cmd == Command::Resume && self.phase == Phase::Idle)
                        || (self.phase == Phase::Hold(HoldReason::GoalReached)
                            && !self.restarted_since_goal(st)))
                {
                    // Resume needs a flight to resume; a reached goal is the end of that
                    // vehicle's flight (until it restarts: a new power-up is a new flight).
                    Accepted::Denied
                } else {
                    // A new flight: arm and guide once again, judge takeovers afresh.
                    self.stop_streaming();
                    // A resume flies the mission: the manoeuvre is before the first decision.
                    self.flown = if identify {
                        Flown::Identification(None)
                    } else if cmd == Command::Start && self.calibrate.is_some() {
                        Flown::Calibration(None)
                    } else {
                        Flown::Mission
                    };
                    self.requests = 0;
                    self.last_request_s = None;
                    self.seen_armed = false;
                    self.seen_guided = false;
                    self.hold_wait_since_s = None;
                    self.monitor = TelemetryMonitor::default();
                    self.guard = GuardState::Clear;
                    self.floor_live = false;
                    self.enter(Phase::Engaging, &mut out);
                    Accepted::Yes
                }
            }
        };
        (accepted, out)
    }

    /// Has the vehicle's clock gone back (a restart, [`RESTART_CLOCK_BACK_S`]) since the goal?
    fn restarted_since_goal(&self, st: &VehicleState) -> bool {
        matches!((self.goal_clock_s, st.time_s), (Some(g), Some(t)) if t < g - RESTART_CLOCK_BACK_S)
    }

    /// The watchdog's verdict (called a few times a second on the companion's clock).
    pub fn watchdog(&mut self, fresh: bool) -> Vec<Output> {
        let mut out = Vec::new();
        let was = self.telemetry_fresh;
        self.telemetry_fresh = fresh;
        if !fresh && self.streaming() {
            self.stop_streaming();
            self.command_hold(&mut out);
            self.enter(Phase::Failsafe, &mut out);
        } else if fresh && !was && self.phase == Phase::Failsafe {
            out.push(Output::Warn(
                "telemetry back: send resume to fly on".to_string(),
            ));
        }
        out
    }

    /// The flight controller's frame cannot be checked against the mission's (the I/O layer
    /// judges it, [`super::frames`]): a flight that streams holds, saying why; nothing else
    /// changes (a flight that is not streaming has nothing to stop, and a start is the I/O
    /// layer's to refuse).
    pub fn frame_fault(&mut self, why: super::frames::FrameFault) -> Vec<Output> {
        let mut out = Vec::new();
        if self.streaming() {
            self.hold(HoldReason::Frame(why), &mut out);
        }
        out
    }

    /// The flight controller answered one of our requests (`COMMAND_ACK` addressed to us).
    /// A refusal while engaging ends the flight (`Refused`): a vehicle that says no is not
    /// asked again until the operator starts anew. Elsewhere a refusal is reported.
    pub fn on_ack(&mut self, req: FcRequest, verdict: AckVerdict) -> Vec<Output> {
        let mut out = Vec::new();
        if let AckVerdict::Refused(reason) = verdict {
            if self.phase == Phase::Engaging {
                self.stop_streaming();
                out.push(Output::Warn(format!("{req} refused: {reason}")));
                self.enter(Phase::Refused(Refusal::Denied(req, reason)), &mut out);
            } else {
                out.push(Output::Warn(format!("vehicle refused {req}: {reason}")));
            }
        }
        out
    }

    /// Other hands seen on the ground link (another station's setpoints or RC override):
    /// while the daemon flies (or is in failsafe, waiting to), a person at the sticks wins.
    pub fn takeover(&mut self, what: Takeover) -> Vec<Output> {
        let mut out = Vec::new();
        if self.streaming() || self.phase == Phase::Failsafe {
            self.overridden(what, &mut out);
        }
        out
    }

    /// A change in the vehicle's arming, mode or status that the daemon did not ask for, in
    /// this flight (after [`Guidance::tick`] has noted what it has seen): losing armed once
    /// seen, leaving guided once seen (in failsafe our own hold mode is expected too), an
    /// emergency at any time.
    fn foreign_change(&self, st: &VehicleState) -> Option<Takeover> {
        if st.emergency == Some(true) {
            return Some(Takeover::VehicleEmergency);
        }
        if self.seen_armed && st.armed == Some(false) {
            return Some(Takeover::Disarmed);
        }
        let expected = |m: u32| {
            m == self.modes.guided || (self.phase == Phase::Failsafe && m == self.modes.hold)
        };
        match st.custom_mode {
            Some(m) if self.seen_guided && !expected(m) => Some(Takeover::ModeChanged(m)),
            _ => None,
        }
    }

    /// While engaging: note what has taken, ask (a bounded number of times) for what has
    /// not, give up when the requests are spent, and fly once armed and guided.
    fn engage(&mut self, now: f64, st: &VehicleState, out: &mut Vec<Output>) -> bool {
        if self.own_hold_pending {
            let since = *self.hold_wait_since_s.get_or_insert(now);
            if now - since >= REQUEST_RETRY_S || now < since {
                // The hold never showed (the vehicle switched back between heartbeats, or
                // ignored it): what the vehicle reports now is current.
                self.own_hold_pending = false;
            }
        }
        let armed = st.armed == Some(true);
        let guided = st.custom_mode == Some(self.modes.guided) && !self.own_hold_pending;
        self.seen_armed |= armed;
        self.seen_guided |= guided;
        if armed && guided {
            self.enter(Phase::Flying, out);
            return true;
        }
        if !self.arm_and_guide {
            // The pilot arms and selects guided; we stream and wait.
            return true;
        }
        let due = self
            .last_request_s
            .is_none_or(|t| now - t >= REQUEST_RETRY_S || now < t);
        if !due {
            return true;
        }
        if self.requests >= ENGAGE_REQUESTS {
            self.stop_streaming();
            self.enter(Phase::Refused(Refusal::NoResponse(self.requests)), out);
            return false;
        }
        self.requests += 1;
        self.last_request_s = Some(now);
        out.push(Output::ArmAndGuide {
            arm: !armed,
            guide: !guided,
        });
        true
    }

    /// Whether a tick at vehicle time `now_s` decides (when it gets that far): no action in
    /// hand, or its period `period_s` is over (or the clock went back). A new policy swapped
    /// in just before such a tick is used from that decision on (the replan switch).
    pub fn decision_due(&self, now_s: f64, period_s: f64) -> bool {
        self.active
            .is_none_or(|a| now_s - a.started_s >= period_s - 1e-6 || now_s < a.started_s)
    }

    /// The clearance guard's judgement of this tick (flying only): says when it takes over
    /// and when it hands back, and holds below the hard floor (then true: nothing more is
    /// done this tick).
    fn judge_clearance(
        &mut self,
        p: &Problem,
        tun: &Settings,
        track: &Track,
        ahead: Ahead,
        (yaw, wind): (f64, [f64; 2]),
        out: &mut Vec<Output>,
    ) -> bool {
        let climb = tun.guard.climb_mps(&p.vehicle);
        let [wind_n, wind_e] = wind;
        let v = p.vehicle.v_x0;
        let planned = Track {
            velocity_ned: [v * yaw.cos() + wind_n, v * yaw.sin() + wind_e, 0.0],
            ..*track
        };
        let c = Clearance {
            now_m: track.height_m - ground_under_hull(p.terrain, track.x, track.y),
            ahead_m: ahead.lowest_clearance_m,
            plan_ahead_m: planned.lowest_clearance(p.terrain, climb),
        };
        self.floor_live |= c.now_m >= tun.guard.min_agl_m;
        let (next, event) = terrain_guard::judge(
            self.guard,
            c,
            &tun.guard,
            p.vehicle.cruise_agl,
            self.floor_live,
        );
        self.guard = next;
        match event {
            terrain_guard::Event::None => false,
            terrain_guard::Event::Climb => {
                out.push(Output::Warn(terrain_guard::climb_text(c, &tun.guard)));
                false
            }
            terrain_guard::Event::Resume => {
                out.push(Output::Warn(terrain_guard::resume_text(c)));
                false
            }
            terrain_guard::Event::Hold { agl_m } => {
                self.guard = GuardState::Clear;
                let agl_cm = terrain_guard::centimetres(agl_m);
                self.hold(HoldReason::Terrain { agl_cm }, out);
                true
            }
        }
    }

    /// After our own hold: say (once each) when the held vehicle leaves the area or drifts
    /// low over the terrain ([`HoldWatch`]). Words only: the vehicle is the pilot's now.
    fn watch_held(
        &mut self,
        p: &Problem,
        tun: &Settings,
        st: &VehicleState,
        out: &mut Vec<Output>,
    ) {
        let Some([x, y, z]) = st.position_ned else {
            return;
        };
        let track = Track {
            x,
            y,
            height_m: -z,
            velocity_ned: st.velocity_ned.unwrap_or([0.0; 3]),
            horizon_s: 0.0,
        };
        let limits = WatchLimits {
            min_agl_m: tun.guard.min_agl_m,
            lookahead_s: tun.guard.lookahead_s(&p.vehicle),
        };
        for d in self.after_hold.watch(&p.grid, p.terrain, &track, &limits) {
            out.push(Output::Warn(d.text()));
        }
    }

    /// After each telemetry message: watch for takeovers, engage, decide when due, judge the
    /// clearance, stream setpoints when due; after our own hold, watch the held vehicle.
    ///
    /// The steps run in this order and each may end the tick: the pilot's takeovers first
    /// (the pilot always wins), then the vehicle's own checks, engaging, the absorbing cells
    /// and the ground guard (before any decision is made on a state that is already lost),
    /// then the flight's own step (a script's setpoint or the policy's decision), and last the
    /// setpoint stream.
    pub fn tick(
        &mut self,
        p: &Problem,
        values: &[f64],
        tun: &Settings,
        st: &VehicleState,
    ) -> Vec<Output> {
        let mut out = Vec::new();
        self.feed_calibration(tun, st);
        if st.custom_mode == Some(self.modes.hold) {
            self.own_hold_pending = false;
        }
        if matches!(self.phase, Phase::Hold(_)) {
            self.watch_held(p, tun, st, &mut out);
            return out;
        }
        if !(self.streaming() || self.phase == Phase::Failsafe) {
            return out;
        }
        if self.taken_over(st, &mut out) || self.phase == Phase::Failsafe {
            return out;
        }
        let Some(check) = self.vehicle_checked(p, st, &mut out) else {
            return out;
        };
        let (Some(now), Some([x, y, z]), Some(yaw), Some(measured_wind)) =
            (st.time_s, st.position_ned, st.yaw_rad, st.wind_ne)
        else {
            return out;
        };
        if self.phase == Phase::Engaging && !self.engage(now, st, &mut out) {
            return out;
        }
        if self.entered_an_absorbing_cell(p, now, [x, y], &mut out) {
            return out;
        }
        let wind = if check.wind_stale {
            p.wind_at(x, y)
        } else {
            self.flown_wind(tun, measured_wind, p.wind_at(x, y))
        };
        let track = Track {
            x,
            y,
            height_m: -z,
            velocity_ned: st.velocity_ned.unwrap_or([0.0; 3]),
            horizon_s: tun.guard.lookahead_s(&p.vehicle),
        };
        let r = Reading {
            now,
            x,
            y,
            z,
            yaw,
            wind,
            track,
        };
        // One walk along the track answers the guard now and the height target below.
        let ahead = (self.phase == Phase::Flying && tun.guard.enabled)
            .then(|| track.ahead(p.terrain, tun.guard.climb_mps(&p.vehicle)));
        if let Some(a) = ahead {
            if self.judge_clearance(p, tun, &track, a, (yaw, wind), &mut out) {
                return out;
            }
        }
        let ControlFlow::Continue(script) = self.script_step(p, &r, st, &mut out) else {
            return out;
        };
        // Position and attitude from different times are not one state: wait for a pair.
        if script.is_none()
            && (self.redecide || self.decision_due(now, p.vehicle.period_s))
            && !check.wait
            && !self.decided(p, values, tun, st, &r, &mut out)
        {
            return out;
        }
        self.stream_setpoint(p, tun, &r, ahead, script, &mut out);
        out
    }

    /// The tick's first word on a streaming flight: a mode, arm state or emergency that we
    /// did not ask for is the pilot's, and ends our part at once (nothing is commanded).
    /// It comes before every other check, so that no setpoint or decision follows a takeover.
    fn taken_over(&mut self, st: &VehicleState, out: &mut Vec<Output>) -> bool {
        if self.phase == Phase::Flying {
            // Seen armed and guided: both are the baseline from now on.
            self.seen_armed = true;
            self.seen_guided = true;
        }
        if let Some(what) = self.foreign_change(st) {
            self.overridden(what, out);
            return true;
        }
        false
    }

    /// The checks on the vehicle's telemetry (restarts, unknown positions, stalled clocks,
    /// skew, stale wind): warnings go out, a fault stands the flight down (`None`). After the
    /// takeover checks (the pilot's change is not a fault of ours) and before anything reads
    /// the state they judge.
    fn vehicle_checked(
        &mut self,
        p: &Problem,
        st: &VehicleState,
        out: &mut Vec<Output>,
    ) -> Option<Verdict> {
        let mut check = self.monitor.observe(st, p.vehicle.period_s);
        out.extend(check.warnings.drain(..).map(Output::Warn));
        if let Some(fault) = check.fault {
            self.stand_down(HoldReason::Vehicle(fault), out);
            return None;
        }
        Some(check)
    }

    /// Whether the vehicle is in a goal, OUT or obstacle cell, which ends the flight in a hold
    /// that names it. Checked at every message, before the guard and any decision: the cells
    /// are absorbing (spec "Rewards"), entering one ends the flight at once, not at the next
    /// decision instant.
    fn entered_an_absorbing_cell(
        &mut self,
        p: &Problem,
        now: f64,
        [x, y]: [f64; 2],
        out: &mut Vec<Output>,
    ) -> bool {
        // The heading range is only checked at decisions (the plan judges headings at the end
        // of a period). The scripts fly through the goal cell as through any other cell.
        let goal_flown = self.identifying() || self.calibrating();
        if let Err(e) = xy_cell(p, x, y).or_else(|e| match e {
            NoDecision::InGoal if goal_flown => Ok((0, 0)),
            e => Err(e),
        }) {
            self.hold(e.into(), out);
            if self.phase == Phase::Hold(HoldReason::GoalReached) {
                self.goal_clock_s = Some(now);
            }
            return true;
        }
        false
    }

    /// The flight's own step when it flies a script: the identification script's or the
    /// calibration manoeuvre's setpoint (`Continue(Some)`), the script's end as a hold
    /// (`Break`), or `Continue(None)` for the policy's decision. After the guard, which has
    /// the last word on the height over every flight, and before the decision, which the
    /// calibration's end hands over to within this tick.
    fn script_step(
        &mut self,
        p: &Problem,
        r: &Reading,
        st: &VehicleState,
        out: &mut Vec<Output>,
    ) -> ControlFlow<(), Option<ScriptSetpoint>> {
        let &Reading {
            now,
            x,
            y,
            yaw,
            wind,
            ..
        } = r;
        let seen = ident::Seen {
            time_s: now,
            x,
            y,
            yaw_rad: yaw,
            velocity_ne: st.velocity_ned.map_or([0.0; 2], |v| [v[0], v[1]]),
            wind_ne: wind,
        };
        let area = ident::Area {
            x: [p.grid.x.lo, p.grid.x.hi],
            y: [p.grid.y.lo, p.grid.y.hi],
        };
        let rate = &p.grid.rate;
        let script = match &mut self.flown {
            Flown::Mission => None,
            Flown::Identification(script) => {
                let settings = self.identify;
                let script = script.get_or_insert_with(|| {
                    Box::new(Script::new(rate, &p.vehicle, settings, area, &seen))
                });
                let (step, said) = script.step(&seen);
                out.extend(said.map(Output::Warn));
                match step {
                    ident::Step::Fly(sp) => Some(sp),
                    ident::Step::End(end) => {
                        self.hold(HoldReason::Identification(end), out);
                        return ControlFlow::Break(());
                    }
                }
            }
            Flown::Calibration(manoeuvre) => {
                let settings = self.calibrate.unwrap_or_default();
                let manoeuvre = manoeuvre.get_or_insert_with(|| {
                    Box::new(Manoeuvre::new(rate, &p.vehicle, settings, area, &seen))
                });
                let estimate = self.calibration.estimate();
                let (step, said) =
                    manoeuvre.step(&seen, estimate.as_ref(), self.calibration.settings());
                out.extend(said.map(Output::Warn));
                match step {
                    CalStep::Fly(sp) => Some(sp),
                    CalStep::Mission(end) => {
                        // The mission's first decision is this tick's.
                        out.push(Output::Warn(end.to_string()));
                        self.flown = Flown::Mission;
                        self.active = None;
                        None
                    }
                }
            }
        };
        ControlFlow::Continue(script)
    }

    /// The policy's decision (eqs. 15-19), due once a period or at once after a new plan:
    /// from the state measured now and the yaw rate the last action ramped to (or the one
    /// measured). `false` when there is none to make and the flight holds, naming why. After
    /// every check above, so that it decides only on a state that is still the plan's.
    fn decided(
        &mut self,
        p: &Problem,
        values: &[f64],
        tun: &Settings,
        st: &VehicleState,
        r: &Reading,
        out: &mut Vec<Output>,
    ) -> bool {
        let &Reading {
            now,
            x,
            y,
            yaw,
            wind,
            ..
        } = r;
        let r0 = match (tun.rate_source, self.active) {
            (RateSource::Target, Some(a)) if self.redecide => super::setpoint::yaw_rate_target(
                a.action,
                a.r0_deg_s,
                p.vehicle.alpha_deg_s2,
                (now - a.started_s).clamp(0.0, p.vehicle.period_s),
                &p.grid.rate,
            ),
            (RateSource::Target, Some(a)) => a.final_rate(&p.vehicle, &p.grid.rate),
            // The first decision (and the measured option) starts from what the vehicle
            // does.
            _ => st.yaw_rate_rad_s.unwrap_or(0.0).to_degrees(),
        };
        let m = Measured {
            x,
            y,
            psi_deg: yaw.to_degrees(),
            r0_deg_s: r0,
            wind,
        };
        match decide(p, values, &m, tun.rule) {
            Ok(d) => {
                self.redecide = false;
                self.active = Some(ActiveAction {
                    action: d.action,
                    r0_deg_s: r0,
                    started_s: now,
                });
                out.push(Output::Decided(DecisionRecord {
                    time_s: now,
                    measured: m,
                    decision: d,
                }));
                true
            }
            Err(e) => {
                self.hold(e.into(), out);
                false
            }
        }
    }

    /// The setpoint stream at `setpoint_hz`: the script's or the active action's yaw rate,
    /// surge and height above the highest ground ahead, overruled by the guard while it
    /// climbs. Last, so that it sends what every step above has settled.
    fn stream_setpoint(
        &mut self,
        p: &Problem,
        tun: &Settings,
        r: &Reading,
        ahead: Option<Ahead>,
        script: Option<ScriptSetpoint>,
        out: &mut Vec<Output>,
    ) {
        let &Reading {
            now,
            x,
            y,
            z,
            yaw,
            wind,
            track,
        } = r;
        let period = 1.0 / tun.setpoint_hz;
        let sp_due = self
            .last_setpoint_s
            .is_none_or(|t| now - t >= period - 1e-6 || now < t);
        if sp_due && (script.is_some() || self.active.is_some()) {
            self.last_setpoint_s = Some(now);
            let ground = if tun.guard.enabled {
                ahead.map_or_else(|| track.highest_ground(p.terrain), |a| a.highest_ground_m)
            } else {
                p.terrain.height(x, y)
            };
            let planned = script.map(|sp| Setpoints {
                yaw_rate_deg_s: sp.yaw_rate_deg_s,
                surge_mps: sp.surge_mps,
                height_m: ground + p.vehicle.cruise_agl + sp.above_cruise_m,
            });
            let Some(s) = planned.or_else(|| {
                self.active
                    .map(|a| a.setpoints(now, ground, &p.vehicle, &p.grid.rate))
            }) else {
                return;
            };
            let (surge_mps, height_m) = match self.guard {
                GuardState::Clear => (s.surge_mps, s.height_m),
                // Hold position along the track against the wind, and climb at the limit.
                GuardState::Climbing => (
                    terrain_guard::holding_surge(wind, yaw, p.vehicle.v_x0),
                    s.height_m.max(-z + terrain_guard::CLIMB_TARGET_ABOVE_M),
                ),
            };
            out.push(Output::Setpoint(
                BodySetpoint {
                    surge_mps: surge_mps + self.surge_correction(tun),
                    yaw_rate_rad_s: s.yaw_rate_deg_s.to_radians(),
                    z_ned_m: -height_m,
                },
                (now * 1000.0).round() as u32,
            ));
        }
    }
}

/// What one telemetry message reports of the vehicle once the checks have passed, with the
/// wind the flight flies on and the track the guard walks: read once by [`Guidance::tick`]
/// for the steps after it.
#[derive(Debug, Clone, Copy)]
struct Reading {
    /// Vehicle time, s.
    now: f64,
    x: f64,
    y: f64,
    /// Down, m (NED).
    z: f64,
    yaw: f64,
    /// Measured (weighed with the designated), or the designated when the measured is stale.
    wind: [f64; 2],
    track: Track,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mdp::MissionTables;
    use crate::mission::Mission;
    use crate::pilot::decision::NoDecision;
    use crate::pilot::decision::Rule;

    const MODES: Modes = Modes { guided: 2, hold: 3 };

    fn mission() -> Mission {
        crate::mission::load(std::path::Path::new("mission/paper-hills.toml")).unwrap()
    }

    /// The paper mission's problem, its mission and tables built once for all the tests.
    fn problem() -> Problem<'static> {
        static MT: std::sync::OnceLock<(Mission, MissionTables)> = std::sync::OnceLock::new();
        let (m, tables) = MT.get_or_init(|| {
            let m = mission();
            let tables = MissionTables::new(&m, None).unwrap();
            (m, tables)
        });
        Problem::from_mission(m, tables).unwrap()
    }

    fn tun() -> Settings {
        Settings {
            rule: Rule::Paper,
            rate_source: RateSource::Target,
            setpoint_hz: 10.0,
            guard: crate::pilot::settings::GuardSettings::default(),
            air_data: AirDataUse::Off,
            correct_surge: true,
        }
    }

    /// The vehicle's clock moves to `t`: position, attitude and wind all reported anew.
    fn set_time(s: &mut VehicleState, t: f64) {
        s.time_s = Some(t);
        s.position_time_s = s.time_s;
        s.attitude_time_s = s.time_s;
        s.wind_time_s = s.time_s;
    }

    /// Armed, guided, healthy, at (x, y).
    fn state(t: f64, x: f64, y: f64) -> VehicleState {
        let mut s = VehicleState::default();
        s.time_s = Some(t);
        s.position_ned = Some([x, y, -20.0]);
        s.yaw_rad = Some(180f64.to_radians());
        s.yaw_rate_rad_s = Some(0.0);
        s.wind_ne = Some([0.4, 0.0]);
        s.position_time_s = s.time_s;
        s.attitude_time_s = s.time_s;
        s.wind_time_s = s.time_s;
        s.armed = Some(true);
        s.custom_mode = Some(2);
        s.emergency = Some(false);
        s
    }

    fn started(g: &mut Guidance, st: &VehicleState) {
        assert!(g.watchdog(true).is_empty());
        let (a, out) = g.command(Command::Start, st);
        assert_eq!(a, Accepted::Yes);
        assert_eq!(out, vec![Output::PhaseChanged(Phase::Engaging)]);
    }

    /// Started on an armed, guided vehicle and flown one tick: flying.
    fn flying(g: &mut Guidance, p: &Problem, values: &[f64], st: &VehicleState) {
        started(g, st);
        let out = g.tick(p, values, &tun(), st);
        assert_eq!(out[0], Output::PhaseChanged(Phase::Flying), "{out:?}");
        assert!(!out.iter().any(|o| matches!(o, Output::ArmAndGuide { .. })));
    }

    fn requests(out: &[Output]) -> usize {
        out.iter()
            .filter(|o| matches!(o, Output::ArmAndGuide { .. }))
            .count()
    }

    fn commands_or_streams(out: &[Output]) -> bool {
        out.iter().any(|o| {
            matches!(
                o,
                Output::ArmAndGuide { .. } | Output::CommandHold | Output::Setpoint(..)
            )
        })
    }

    #[test]
    fn a_vehicle_that_restarts_or_loses_its_position_is_stood_down_without_a_command() {
        use crate::pilot::vehicle_checks::VehicleFault;
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        for fault in ["restart", "nan"] {
            let mut g = Guidance::new(true, MODES);
            let st = state(100.0, 95.0, 5.0);
            flying(&mut g, &p, &values, &st);
            let mut bad = state(100.1, 95.0, 5.0);
            let want = if fault == "restart" {
                set_time(&mut bad, 3.2);
                VehicleFault::Restarted {
                    from_ms: 100_000,
                    to_ms: 3_200,
                }
            } else {
                bad.position_unknown = true;
                VehicleFault::PositionUnknown
            };
            let out = g.tick(&p, &values, &tun(), &bad);
            let phase = Phase::Hold(HoldReason::Vehicle(want));
            assert_eq!(out, vec![Output::PhaseChanged(phase.clone())], "{fault}");
            assert!(phase.to_string().len() <= 50, "{phase}");
            // Nothing more goes out, and a start waits for a known position.
            assert!(g.tick(&p, &values, &tun(), &bad).is_empty());
            if fault == "nan" {
                assert_eq!(g.command(Command::Resume, &bad).0, Accepted::Denied);
            }
            let sane = state(104.0, 95.0, 5.0);
            assert_eq!(g.command(Command::Resume, &sane).0, Accepted::Yes);
        }
    }

    #[test]
    fn when_the_wind_stops_the_decisions_fly_on_the_designated_wind_and_say_so() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let st = state(100.0, 95.0, 5.0);
        flying(&mut g, &p, &values, &st);
        let (mut warned, mut winds) = (Vec::new(), Vec::new());
        let period = p.vehicle.period_s;
        for k in 1..=(30.0 * period) as usize {
            let t = 100.0 + 0.1 * k as f64;
            let mut s = state(t, 95.0, 5.0);
            s.wind_time_s = Some(100.0); // no wind since the start
            for o in g.tick(&p, &values, &tun(), &s) {
                match o {
                    Output::Warn(w) => warned.push((t, w)),
                    Output::Decided(r) => winds.push((t, r.measured.wind)),
                    Output::Setpoint(..) => {}
                    o => panic!("{o:?}"),
                }
            }
        }
        assert_eq!(warned.len(), 1, "{warned:?}");
        assert!((warned[0].0 - 105.1).abs() < 1e-6, "{warned:?}");
        assert_eq!(winds.len(), 3, "decisions at T, 2T, 3T: {winds:?}");
        for (_, w) in &winds {
            assert_eq!(
                *w,
                p.wind_at(95.0, 5.0),
                "the plan's wind, not the last measured"
            );
        }
        assert_ne!(
            p.wind_at(95.0, 5.0),
            [0.4, 0.0],
            "a test that can tell them apart"
        );
    }

    /// The first decision and setpoint of a flight started at (95, 5) with `tun`.
    fn first_decision(tun: &Settings) -> (Guidance, DecisionRecord, BodySetpoint) {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let st = state(100.0, 95.0, 5.0);
        started(&mut g, &st);
        let out = g.tick(&p, &values, tun, &st);
        let r = out.iter().find_map(|o| match o {
            Output::Decided(r) => Some(*r),
            _ => None,
        });
        let sp = out.iter().find_map(|o| match o {
            Output::Setpoint(sp, _) => Some(*sp),
            _ => None,
        });
        (g, r.unwrap(), sp.unwrap())
    }

    #[test]
    fn the_air_data_use_sets_the_wind_decided_on_and_the_surge_asked_for() {
        let p = problem();
        let reported = [0.4, 0.0];
        let designated = p.wind_at(95.0, 5.0);
        assert_ne!(designated, reported, "a test that can tell them apart");
        // Off: the paper's; nothing calibrated, nothing corrected.
        let (g, off, sp_off) = first_decision(&tun());
        assert_eq!(off.measured.wind, reported);
        assert!(g.air_data().is_none());
        // Calibrate: the calibration's wind, the surge corrected by its surge bias.
        let cal = Settings {
            air_data: AirDataUse::Calibrate,
            ..tun()
        };
        let (g, r, sp) = first_decision(&cal);
        let e = g.air_data().expect("one report taken");
        assert_eq!(r.measured.wind, e.wind_ne);
        assert_ne!(e.surge_correction_mps(), 0.0);
        assert_eq!(sp.surge_mps, sp_off.surge_mps + e.surge_correction_mps());
        // ... but not where the setpoint is not an airspeed.
        let (_, _, sp) = first_decision(&Settings {
            correct_surge: false,
            ..cal
        });
        assert_eq!(sp.surge_mps, sp_off.surge_mps);
        // Weigh: one report cannot tell the bias from the wind (σ 0.29 m/s): the difference
        // to the plan counts only by what exceeds that.
        let (g, r, _) = first_decision(&Settings {
            air_data: AirDataUse::Weigh,
            ..tun()
        });
        let e = g.air_data().unwrap();
        assert!(e.wind_sd_mps > 0.2, "{e:?}");
        let w = weighed_wind(e.wind_ne, designated, e.wind_sd_mps);
        assert_eq!(r.measured.wind, w);
        let len = |v: [f64; 2]| (v[0] - designated[0]).hypot(v[1] - designated[1]);
        assert!((len(w) - (len(e.wind_ne) - e.wind_sd_mps).max(0.0)).abs() < 1e-12);
        let norm = |v: [f64; 2]| v[0].hypot(v[1]);
        assert!(
            norm(r.decision.df) < norm(off.decision.df) - 0.2,
            "{:?}",
            r.decision.df
        );
    }

    #[test]
    fn a_frame_fault_holds_a_flight_and_nothing_else() {
        use crate::pilot::frames::FrameFault;
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let st = state(100.0, 95.0, 5.0);
        let mut idle = Guidance::new(true, MODES);
        assert!(idle.frame_fault(FrameFault::NoOrigin).is_empty());
        assert_eq!(idle.phase(), Phase::Idle);
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, &p, &values, &st);
        let why = FrameFault::Disagree { cm: 340 };
        let out = g.frame_fault(why);
        assert_eq!(
            out,
            vec![
                Output::CommandHold,
                Output::PhaseChanged(Phase::Hold(HoldReason::Frame(why)))
            ]
        );
        assert_eq!(g.phase().to_string(), "hold: GLOBAL/LOCAL differ 3.4 m");
        assert!(!g.streaming());
        assert!(g.frame_fault(why).is_empty(), "said once");
    }

    #[test]
    fn decides_every_period_and_streams_at_the_setpoint_rate() {
        let m = mission();
        let p = problem();
        // Zero values: the choice is then R alone, but the cadence is what is tested here.
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let st0 = state(100.0, 95.0, 5.0);
        assert!(
            g.tick(&p, &values, &tun(), &st0).is_empty(),
            "idle: nothing"
        );
        started(&mut g, &st0);
        let (mut decisions, mut setpoints) = (Vec::new(), Vec::new());
        // 45 s of telemetry at 20 Hz, vehicle time.
        for k in 0..900 {
            let t = 100.0 + k as f64 * 0.05;
            for o in g.tick(&p, &values, &tun(), &state(t, 95.0 - 0.01 * k as f64, 5.0)) {
                match o {
                    Output::Decided(r) => decisions.push(r),
                    Output::Setpoint(sp, ms) => setpoints.push((sp, ms)),
                    Output::PhaseChanged(Phase::Flying) if k == 0 => {}
                    other => panic!("unexpected {other:?}"),
                }
            }
        }
        let times: Vec<f64> = decisions.iter().map(|d| d.time_s).collect();
        assert_eq!(times.len(), 3);
        assert!((times[0] - 100.0).abs() < 1e-9);
        assert!((times[1] - 120.0).abs() < 1e-6 && (times[2] - 140.0).abs() < 1e-6);
        // 10 Hz of vehicle time from the first decision on: 450 setpoints in 45 s.
        assert_eq!(setpoints.len(), 450);
        assert!(setpoints.windows(2).all(|w| w[1].1 - w[0].1 == 100));
        // Surge is the mission's airspeed, height follows the terrain (z down).
        let (sp, _) = setpoints[0];
        assert_eq!(sp.surge_mps, 1.0);
        let h = crate::terrain::HeightMap::height(&m.terrain, 95.0, 5.0) + 5.0;
        assert!((sp.z_ned_m + h).abs() < 1e-9);
        // The second decision starts from the first action's final target rate (eq. 6).
        let a0 = decisions[0].decision.action;
        let expect_r0 = (f64::from(a0) * 0.05 * 20.0).clamp(-3.0, 3.0);
        assert!((decisions[1].measured.r0_deg_s - expect_r0).abs() < 1e-9);
    }

    /// A new plan switched in mid-action (an operator's destination) is decided with at the
    /// next telemetry, from the yaw rate the action's ramp has reached, and the period runs
    /// from that decision; without `decide_now` the next decision waits for the period.
    #[test]
    fn decide_now_decides_at_the_next_telemetry_from_the_ramps_rate() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(false, MODES);
        let st0 = state(100.0, 95.0, 5.0);
        started(&mut g, &st0);
        let mut decisions = Vec::new();
        for k in 0..400 {
            let t = 100.0 + k as f64 * 0.05;
            if k == 100 {
                g.decide_now();
            }
            for o in g.tick(&p, &values, &tun(), &state(t, 95.0 - 0.01 * k as f64, 5.0)) {
                if let Output::Decided(r) = o {
                    decisions.push(r);
                }
            }
        }
        let times: Vec<f64> = decisions.iter().map(|d| d.time_s).collect();
        // 100, then at the telemetry right after decide_now (5 s in): the period runs anew.
        assert_eq!(times.len(), 2, "{times:?}");
        assert!((times[1] - 105.0).abs() < 1e-6, "{times:?}");
        let a0 = decisions[0].decision.action;
        let at = (f64::from(a0) * 0.05 * 5.0).clamp(-3.0, 3.0);
        assert!((decisions[1].measured.r0_deg_s - at).abs() < 1e-9);
        // Nothing to redo before the first decision.
        let mut idle = Guidance::new(false, MODES);
        idle.decide_now();
        assert!(!idle.redecide);
    }

    #[test]
    fn goal_and_area_are_checked_on_every_message() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(false, MODES);
        started(&mut g, &state(10.0, -80.0, -5.0));
        let out = g.tick(&p, &values, &tun(), &state(10.0, -80.0, -5.0));
        assert!(matches!(out[1], Output::Decided(_)), "{out:?}");
        // Mid-action, the vehicle enters the goal cell: hold at once.
        let out = g.tick(&p, &values, &tun(), &state(11.0, -92.0, -5.0));
        assert_eq!(
            out,
            vec![
                Output::CommandHold,
                Output::PhaseChanged(Phase::Hold(HoldReason::GoalReached))
            ]
        );
        assert!(g
            .tick(&p, &values, &tun(), &state(12.0, -92.0, -5.0))
            .is_empty());
        // After our own hold, a pilot's mode is nothing the daemon judges or fights.
        let mut loiter = state(13.0, -92.0, -5.0);
        loiter.custom_mode = Some(1);
        assert!(g.tick(&p, &values, &tun(), &loiter).is_empty());
        assert_eq!(
            g.command(Command::Start, &state(12.0, -92.0, -5.0)).0,
            Accepted::Denied
        );
        // The vehicle restarted (its clock went back): a new power-up, a new flight.
        assert_eq!(
            g.command(Command::Start, &state(10.9, -92.0, -5.0)).0,
            Accepted::Denied
        );
        assert_eq!(
            g.command(Command::Start, &state(0.5, 10.0, -5.0)).0,
            Accepted::Yes
        );
        assert_eq!(g.phase(), Phase::Engaging);

        let mut g = Guidance::new(false, MODES);
        started(&mut g, &state(10.0, 99.0, 5.0));
        let out = g.tick(&p, &values, &tun(), &state(10.0, 101.0, 5.0));
        assert_eq!(
            out.last(),
            Some(&Output::PhaseChanged(Phase::Hold(HoldReason::NoDecision(
                NoDecision::OutsideArea
            ))))
        );
    }

    /// A resume right after a hold: the heartbeat that still shows guided predates our hold
    /// command, and the hold mode that shows a moment later is ours, not a pilot's (the
    /// race CI hit: `hold` then `resume` within one heartbeat ended in "pilot override").
    #[test]
    fn a_resume_right_after_a_hold_waits_for_our_hold_to_show() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, &p, &values, &state(10.0, 50.0, 5.0));
        let (_, out) = g.command(Command::Hold, &state(10.1, 50.0, 5.0));
        assert_eq!(out[0], Output::CommandHold);
        // Resumed before any heartbeat showed the hold: still guided on the wire.
        let (a, _) = g.command(Command::Resume, &state(10.2, 50.0, 5.0));
        assert_eq!(a, Accepted::Yes);
        let out = g.tick(&p, &values, &tun(), &state(10.3, 50.0, 5.0));
        assert_eq!(
            g.phase(),
            Phase::Engaging,
            "a stale guided is not taken: {out:?}"
        );
        assert_eq!(
            requests(&out),
            1,
            "guide asked for, after our hold: {out:?}"
        );
        // Our hold lands...
        let mut held = state(10.8, 50.0, 5.0);
        held.custom_mode = Some(MODES.hold);
        let out = g.tick(&p, &values, &tun(), &held);
        assert_eq!(g.phase(), Phase::Engaging, "{out:?}");
        // ...then our guide: flying, and no takeover anywhere.
        let out = g.tick(&p, &values, &tun(), &state(11.3, 50.0, 5.0));
        assert_eq!(out[0], Output::PhaseChanged(Phase::Flying), "{out:?}");
        assert_eq!(g.phase(), Phase::Flying);

        // A hold that never shows (the vehicle went straight back): after one retry
        // interval the guided heartbeat is taken as current.
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, &p, &values, &state(10.0, 50.0, 5.0));
        g.command(Command::Hold, &state(10.1, 50.0, 5.0));
        g.command(Command::Resume, &state(10.2, 50.0, 5.0));
        g.tick(&p, &values, &tun(), &state(10.3, 50.0, 5.0));
        assert_eq!(g.phase(), Phase::Engaging);
        let out = g.tick(
            &p,
            &values,
            &tun(),
            &state(10.3 + REQUEST_RETRY_S, 50.0, 5.0),
        );
        assert_eq!(out[0], Output::PhaseChanged(Phase::Flying), "{out:?}");

        // Once the hold has been seen, a later resume takes guided at once.
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, &p, &values, &state(10.0, 50.0, 5.0));
        g.command(Command::Hold, &state(10.1, 50.0, 5.0));
        assert!(g.tick(&p, &values, &tun(), &held).is_empty());
        g.command(Command::Resume, &state(12.0, 50.0, 5.0));
        let out = g.tick(&p, &values, &tun(), &state(12.1, 50.0, 5.0));
        assert_eq!(out[0], Output::PhaseChanged(Phase::Flying), "{out:?}");
    }

    #[test]
    fn failsafe_resumes_only_with_fresh_telemetry_and_a_resume() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let st = state(10.0, 50.0, 5.0);
        flying(&mut g, &p, &values, &st);
        let out = g.watchdog(false);
        assert_eq!(
            out,
            vec![Output::CommandHold, Output::PhaseChanged(Phase::Failsafe)]
        );
        // No motion setpoints while in failsafe; our own hold mode is expected.
        assert!(g
            .tick(&p, &values, &tun(), &state(10.5, 50.0, 5.0))
            .is_empty());
        let mut held = state(10.6, 50.0, 5.0);
        held.custom_mode = Some(3);
        assert!(g.tick(&p, &values, &tun(), &held).is_empty());
        assert_eq!(g.command(Command::Resume, &st).0, Accepted::Denied);
        let out = g.watchdog(true);
        assert!(matches!(&out[..], [Output::Warn(w)] if w.contains("telemetry back")));
        assert_eq!(
            g.phase(),
            Phase::Failsafe,
            "fresh telemetry alone does not resume"
        );
        assert!(g
            .tick(&p, &values, &tun(), &state(11.0, 50.0, 5.0))
            .is_empty());
        let (a, out) = g.command(Command::Resume, &held);
        assert_eq!(
            (a, out),
            (Accepted::Yes, vec![Output::PhaseChanged(Phase::Engaging)])
        );
        // The resume engages again: it asks to guide (once) from our hold mode...
        let mut held = state(11.0, 50.0, 5.0);
        held.custom_mode = Some(3);
        let out = g.tick(&p, &values, &tun(), &held);
        assert_eq!(
            out[0],
            Output::ArmAndGuide {
                arm: false,
                guide: true
            }
        );
        assert!(
            matches!(out[1], Output::Decided(r) if r.time_s == 11.0),
            "a resume decides afresh: {out:?}"
        );
        // ...and flies once guided.
        let out = g.tick(&p, &values, &tun(), &state(11.5, 50.0, 5.0));
        assert_eq!(out[0], Output::PhaseChanged(Phase::Flying));
        // Abort holds.
        let (_, out) = g.command(Command::Hold, &st);
        assert_eq!(
            out,
            vec![
                Output::CommandHold,
                Output::PhaseChanged(Phase::Hold(HoldReason::Abort))
            ]
        );
    }

    #[test]
    fn arms_and_guides_once_with_bounded_requests_then_refuses() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let mut st = state(10.0, 50.0, 5.0);
        st.armed = Some(false);
        st.custom_mode = Some(3);
        started(&mut g, &st);
        let mut sent = Vec::new();
        let mut refused_at = None;
        // 60 s of telemetry at 10 Hz from a vehicle that never arms.
        for k in 0..600 {
            set_time(&mut st, 10.0 + k as f64 * 0.1);
            let out = g.tick(&p, &values, &tun(), &st);
            for o in &out {
                match o {
                    Output::ArmAndGuide { arm, guide } => {
                        assert!(*arm && *guide);
                        sent.push(st.time_s.unwrap());
                    }
                    Output::PhaseChanged(Phase::Refused(r)) => {
                        assert_eq!(*r, Refusal::NoResponse(ENGAGE_REQUESTS));
                        refused_at = st.time_s;
                    }
                    _ => {}
                }
            }
            if refused_at.is_some() {
                assert!(!out.iter().any(|o| matches!(o, Output::Setpoint(..))));
            }
        }
        assert_eq!(sent.len(), ENGAGE_REQUESTS as usize, "{sent:?}");
        assert!(sent
            .windows(2)
            .all(|w| (w[1] - w[0] - REQUEST_RETRY_S).abs() < 1e-6));
        let refused_at = refused_at.expect("refused");
        assert!((refused_at - sent[sent.len() - 1] - REQUEST_RETRY_S).abs() < 1e-6);
        assert!(matches!(g.phase(), Phase::Refused(_)));
        // A start asks again, once per start.
        let (a, _) = g.command(Command::Start, &st);
        assert_eq!(a, Accepted::Yes);
        assert_eq!(requests(&g.tick(&p, &values, &tun(), &st)), 1);
        // Half-way: armed took, guided not yet: only the mode is asked for.
        st.armed = Some(true);
        let later = st.time_s.unwrap() + REQUEST_RETRY_S;
        set_time(&mut st, later);
        assert!(g
            .tick(&p, &values, &tun(), &st)
            .contains(&Output::ArmAndGuide {
                arm: false,
                guide: true
            }));
    }

    #[test]
    fn a_refused_request_ends_the_engagement_and_is_not_retried() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let mut st = state(10.0, 50.0, 5.0);
        st.armed = Some(false);
        started(&mut g, &st);
        assert_eq!(requests(&g.tick(&p, &values, &tun(), &st)), 1);
        assert!(g.on_ack(FcRequest::Mode, AckVerdict::Accepted).is_empty());
        assert!(g.on_ack(FcRequest::Arm, AckVerdict::Later).is_empty());
        let why = "FAILED (PreArm: compass not calibrated)".to_string();
        let out = g.on_ack(FcRequest::Arm, AckVerdict::Refused(why.clone()));
        assert_eq!(
            out,
            vec![
                Output::Warn(format!("arming refused: {why}")),
                Output::PhaseChanged(Phase::Refused(Refusal::Denied(FcRequest::Arm, why)))
            ]
        );
        for k in 1..300 {
            set_time(&mut st, 10.0 + k as f64 * 0.1);
            assert!(g.tick(&p, &values, &tun(), &st).is_empty());
        }
        // A hold from the ground commands nothing: the vehicle's mode stands.
        let (a, out) = g.command(Command::Hold, &st);
        assert_eq!(a, Accepted::Yes);
        assert!(!commands_or_streams(&out), "{out:?}");
        // Resume engages again, and a refusal outside engaging is only reported.
        assert_eq!(g.command(Command::Resume, &st).0, Accepted::Yes);
        st.armed = Some(true);
        assert_eq!(
            g.tick(&p, &values, &tun(), &st)[0],
            Output::PhaseChanged(Phase::Flying)
        );
        let out = g.on_ack(FcRequest::Mode, AckVerdict::Refused("DENIED".into()));
        assert_eq!(
            out,
            vec![Output::Warn("vehicle refused mode change: DENIED".into())]
        );
        assert_eq!(g.phase(), Phase::Flying);
    }

    /// Fly, then let the vehicle be changed by `change`: the daemon stops at once, commands
    /// nothing for 60 s of vehicle time, and a resume engages (arms / guides) once again.
    fn takeover_case(change: impl Fn(&mut VehicleState), what: Takeover) {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let st = state(10.0, 50.0, 5.0);
        flying(&mut g, &p, &values, &st);
        let mut changed = state(10.3, 50.0, 5.0);
        change(&mut changed);
        let out = g.tick(&p, &values, &tun(), &changed);
        assert_eq!(out, vec![Output::PhaseChanged(Phase::PilotOverride(what))]);
        assert!(!g.streaming());
        for k in 0..600 {
            set_time(&mut changed, 10.3 + k as f64 * 0.1);
            assert!(g.tick(&p, &values, &tun(), &changed).is_empty());
            assert!(g.watchdog(k % 50 != 7).is_empty());
        }
        let (a, out) = g.command(Command::Hold, &changed);
        assert_eq!(a, Accepted::Yes);
        assert!(!commands_or_streams(&out), "{out:?}");
        assert!(g.watchdog(true).is_empty());
        let (a, out) = g.command(Command::Resume, &changed);
        assert_eq!(
            (a, out),
            (Accepted::Yes, vec![Output::PhaseChanged(Phase::Engaging)])
        );
        if what == Takeover::VehicleEmergency {
            // Still in an emergency: straight back to override, nothing asked.
            let out = g.tick(&p, &values, &tun(), &changed);
            assert_eq!(out, vec![Output::PhaseChanged(Phase::PilotOverride(what))]);
            return;
        }
        let out = g.tick(&p, &values, &tun(), &changed);
        assert_eq!(requests(&out), 1, "{out:?}");
        assert_eq!(
            out[0],
            Output::ArmAndGuide {
                arm: changed.armed != Some(true),
                guide: changed.custom_mode != Some(2)
            }
        );
    }

    #[test]
    fn a_mode_change_is_a_pilot_override_never_fought() {
        takeover_case(|s| s.custom_mode = Some(3), Takeover::ModeChanged(3));
        takeover_case(|s| s.custom_mode = Some(1), Takeover::ModeChanged(1));
    }

    #[test]
    fn a_disarm_is_a_pilot_override_never_fought() {
        takeover_case(|s| s.armed = Some(false), Takeover::Disarmed);
    }

    #[test]
    fn a_vehicle_emergency_is_an_override_without_a_hold() {
        takeover_case(|s| s.emergency = Some(true), Takeover::VehicleEmergency);
    }

    #[test]
    fn a_change_while_engaging_undoes_nothing() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let mut st = state(10.0, 50.0, 5.0);
        st.custom_mode = Some(3);
        started(&mut g, &st);
        assert_eq!(requests(&g.tick(&p, &values, &tun(), &st)), 1);
        // Armed was seen; the pilot disarms before guided took: not asked again.
        st.armed = Some(false);
        set_time(&mut st, 10.5);
        assert_eq!(
            g.tick(&p, &values, &tun(), &st),
            vec![Output::PhaseChanged(Phase::PilotOverride(
                Takeover::Disarmed
            ))]
        );
    }

    #[test]
    fn a_mode_change_in_failsafe_is_the_pilots_our_hold_mode_is_not() {
        for (mode, armed, what) in [
            (1, true, Some(Takeover::ModeChanged(1))),
            (3, false, Some(Takeover::Disarmed)),
            (3, true, None),
            (2, true, None),
        ] {
            let p = problem();
            let values = vec![0.0; p.grid.len()];
            let mut g = Guidance::new(true, MODES);
            flying(&mut g, &p, &values, &state(10.0, 50.0, 5.0));
            g.watchdog(false);
            let mut st = state(14.0, 50.0, 5.0);
            st.custom_mode = Some(mode);
            st.armed = Some(armed);
            let out = g.tick(&p, &values, &tun(), &st);
            match what {
                Some(w) => {
                    assert_eq!(out, vec![Output::PhaseChanged(Phase::PilotOverride(w))]);
                    // Telemetry back: no "send resume" hint over a pilot, resume engages.
                    assert!(g.watchdog(true).is_empty());
                    assert_eq!(g.command(Command::Resume, &st).0, Accepted::Yes);
                    assert_eq!(g.phase(), Phase::Engaging);
                }
                None => {
                    assert!(out.is_empty(), "mode {mode}: {out:?}");
                    assert_eq!(g.phase(), Phase::Failsafe);
                }
            }
        }
    }

    #[test]
    fn other_hands_take_over_while_flying_only() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        let st = state(10.0, 50.0, 5.0);
        assert!(g.takeover(Takeover::RcOverride(250, 1)).is_empty());
        assert_eq!(g.phase(), Phase::Idle);
        flying(&mut g, &p, &values, &st);
        let what = Takeover::OtherSetpoints(250, 190);
        assert_eq!(
            g.takeover(what),
            vec![Output::PhaseChanged(Phase::PilotOverride(what))]
        );
        assert!(g.tick(&p, &values, &tun(), &st).is_empty());
        // In failsafe too; after our own hold, not.
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, &p, &values, &st);
        g.watchdog(false);
        assert_eq!(g.takeover(what).len(), 1);
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, &p, &values, &st);
        g.command(Command::Hold, &st);
        assert!(g.takeover(what).is_empty());
    }

    #[test]
    fn without_arm_and_guide_it_waits_for_the_pilot() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(false, MODES);
        let mut st = state(10.0, 50.0, 5.0);
        st.armed = Some(false);
        st.custom_mode = Some(3);
        started(&mut g, &st);
        for k in 0..300 {
            set_time(&mut st, 10.0 + k as f64 * 0.1);
            let out = g.tick(&p, &values, &tun(), &st);
            assert_eq!(requests(&out), 0);
        }
        assert_eq!(g.phase(), Phase::Engaging);
        st.armed = Some(true);
        st.custom_mode = Some(2);
        assert_eq!(
            g.tick(&p, &values, &tun(), &st)[0],
            Output::PhaseChanged(Phase::Flying)
        );
    }

    /// A toy airship for the guard's tests, on the paper's terrain along y = 0, heading south
    /// (180°) into the state's 0.4 m/s wind towards the north: its ground speed follows the
    /// commanded surge less the wind with a 3 s lag, its climb follows the height target
    /// (0.2 m/s per metre, the SITL's `height_kp`) up to `climb_max` m/s, less a sink of
    /// `sink` m/s (air moving down).
    struct Toy {
        x: f64,
        h: f64,
        vn: f64,
        vz_up: f64,
        climb_max: f64,
        sink: f64,
        surge: f64,
        target_h: f64,
    }

    impl Toy {
        fn new(p: &Problem, x: f64, climb_max: f64, sink: f64) -> Toy {
            let h = p.terrain.height(x, 0.0) + p.vehicle.cruise_agl;
            Toy {
                x,
                h,
                vn: -0.6,
                vz_up: 0.0,
                climb_max,
                sink,
                surge: 1.0,
                target_h: h,
            }
        }

        fn agl(&self, p: &Problem) -> f64 {
            self.h - ground_under_hull(p.terrain, self.x, 0.0)
        }

        fn state(&self, t: f64) -> VehicleState {
            let mut s = state(t, self.x, 0.0);
            s.position_ned = Some([self.x, 0.0, -self.h]);
            s.velocity_ned = Some([self.vn, 0.0, -self.vz_up]);
            s
        }

        fn step(&mut self, dt: f64) {
            let vn_target = -self.surge + 0.4;
            self.vn += (vn_target - self.vn) * dt / 3.0;
            self.vz_up =
                (0.2 * (self.target_h - self.h)).clamp(-self.climb_max, self.climb_max) - self.sink;
            self.x += self.vn * dt;
            self.h += self.vz_up * dt;
        }

        fn fly(&mut self, sp: &BodySetpoint) {
            self.surge = sp.surge_mps;
            self.target_h = -sp.z_ned_m;
        }
    }

    /// What a toy flight saw: every output with its time and the toy's height above ground.
    fn fly_toy(
        g: &mut Guidance,
        p: &Problem,
        toy: &mut Toy,
        t0: f64,
        secs: f64,
        until: impl Fn(&Toy) -> bool,
    ) -> Vec<(f64, f64, Output)> {
        let values = vec![0.0; p.grid.len()];
        let mut seen = Vec::new();
        for k in 0..(secs * 10.0) as usize {
            let t = t0 + 0.1 * k as f64;
            for o in g.tick(p, &values, &tun(), &toy.state(t)) {
                if let Output::Setpoint(sp, _) = &o {
                    toy.fly(sp);
                }
                seen.push((t, toy.agl(p), o));
            }
            if until(toy) {
                break;
            }
            toy.step(0.1);
        }
        seen
    }

    /// A toy started at `x` (climb `climb_max`, sink `sink`) and flown until `until` or
    /// `secs`: the guidance, the toy at the end and what was seen.
    fn toy_flight(
        p: &Problem,
        (x, climb_max, sink): (f64, f64, f64),
        secs: f64,
        until: impl Fn(&Toy) -> bool,
    ) -> (Guidance, Toy, Vec<(f64, f64, Output)>) {
        let values = vec![0.0; p.grid.len()];
        let mut toy = Toy::new(p, x, climb_max, sink);
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, p, &values, &toy.state(0.0));
        let seen = fly_toy(&mut g, p, &mut toy, 0.1, secs, until);
        (g, toy, seen)
    }

    fn first_setpoint(out: &[Output]) -> BodySetpoint {
        out.iter()
            .find_map(|o| match o {
                Output::Setpoint(sp, _) => Some(*sp),
                _ => None,
            })
            .expect("a setpoint")
    }

    fn warnings(seen: &[(f64, f64, Output)]) -> Vec<(f64, String)> {
        seen.iter()
            .filter_map(|(t, _, o)| match o {
                Output::Warn(w) => Some((*t, w.clone())),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn over_rising_ground_the_guard_warns_slows_climbs_and_resumes() {
        let p = problem();
        // Over hill A's north flank (slopes up to 0.94) at 0.6 m/s over the ground: the ground
        // asks up to 0.56 m/s of climb, the toy has 0.3.
        let (g, toy, seen) = toy_flight(&p, (70.0, 0.3, 0.0), 900.0, |t| t.x < -5.0);
        assert!(toy.x < -5.0, "over the top: {}", toy.x);
        assert_eq!(g.phase(), Phase::Flying);
        let warned = warnings(&seen);
        assert!(!warned.is_empty(), "the guard took over");
        // Said once per take-over and once per resume, alternately, and none over in a moment.
        for (k, (_, w)) in warned.iter().enumerate() {
            let want = if k % 2 == 0 { "climbing" } else { "resumed" };
            assert!(
                w.starts_with("terrain guard: ") && w.ends_with(want),
                "{warned:?}"
            );
            assert!(w.len() <= 50);
        }
        assert!(warned.len() >= 2, "it resumed: {warned:?}");
        assert!(
            warned.windows(2).all(|w| w[1].0 - w[0].0 >= 2.0),
            "no chatter: {warned:?}"
        );
        assert!(warned.len() <= 12, "{warned:?}");
        // While the guard has it: the surge that holds against the 0.4 m/s headwind, and a
        // height target far above.
        let (on, off) = (warned[0].0, warned[1].0);
        let climbing: Vec<&BodySetpoint> = seen
            .iter()
            .filter(|(t, _, _)| *t > on && *t < off)
            .filter_map(|(_, _, o)| match o {
                Output::Setpoint(sp, _) => Some(sp),
                _ => None,
            })
            .collect();
        assert!(!climbing.is_empty());
        for sp in &climbing {
            assert!((sp.surge_mps - 0.4).abs() < 1e-9, "{sp:?}");
        }
        // Clear of the ground all the way, never below the hard floor.
        let lowest = seen
            .iter()
            .map(|(_, agl, _)| *agl)
            .fold(f64::INFINITY, f64::min);
        assert!(lowest >= tun().guard.hard_floor_m, "lowest {lowest}");
    }

    #[test]
    fn the_guards_climb_asks_far_above_and_the_plan_looks_ahead() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, MODES);
        // Short of hill A, moving at 0.6 m/s: the target is the highest ground of the next
        // 20 s (12 m, on the hill's foot), not the ground under the vehicle.
        let toy = Toy::new(&p, 55.0, 0.3, 0.0);
        flying(&mut g, &p, &values, &toy.state(0.0));
        let out = g.tick(&p, &values, &tun(), &toy.state(0.1));
        let sp = first_setpoint(&out);
        assert_eq!(g.guard(), GuardState::Clear, "{out:?}");
        let under = p.terrain.height(55.0, 0.0) + 5.0;
        let ahead = p.terrain.height(43.0, 0.0) + 5.0;
        assert!(-sp.z_ned_m > under + 1.0, "{} vs {under}", -sp.z_ned_m);
        assert!(
            (-sp.z_ned_m - ahead).abs() < 1e-9,
            "{} vs {ahead}",
            -sp.z_ned_m
        );
        assert_eq!(sp.surge_mps, 1.0);
        // The paper's pilot (guard off) flies the ground under the vehicle.
        let mut paper = tun();
        paper.guard.enabled = false;
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, &p, &values, &toy.state(0.0));
        let out = g.tick(&p, &values, &paper, &toy.state(0.1));
        assert!(out
            .iter()
            .any(|o| matches!(o, Output::Setpoint(sp, _) if (-sp.z_ned_m - under).abs() < 1e-9)));
        // Low now: the guard takes over at once, asking 10 m above where the vehicle is.
        let mut low = toy.state(0.2);
        low.position_ned = Some([55.0, 0.0, -(ground_under_hull(p.terrain, 55.0, 0.0) + 2.5)]);
        let mut g = Guidance::new(true, MODES);
        flying(&mut g, &p, &values, &toy.state(0.0));
        let out = g.tick(&p, &values, &tun(), &low);
        assert_eq!(
            out[0],
            Output::Warn("terrain guard: 2.5 m above ground, climbing".into())
        );
        assert_eq!(g.guard(), GuardState::Climbing);
        let sp = first_setpoint(&out);
        let h = ground_under_hull(p.terrain, 55.0, 0.0) + 2.5;
        assert!((-sp.z_ned_m - (h + terrain_guard::CLIMB_TARGET_ABOVE_M)).abs() < 1e-9);
        assert!((sp.surge_mps - 0.4).abs() < 1e-9);
    }

    #[test]
    fn sinking_faster_than_it_climbs_ends_in_the_terrain_hold_before_contact() {
        let p = problem();
        // Air sinking at 0.4 m/s against a climb of 0.3: it loses height however it climbs.
        let (g, _, seen) = toy_flight(&p, (70.0, 0.3, 0.4), 300.0, |_| false);
        let held = seen
            .iter()
            .position(|(_, _, o)| matches!(o, Output::PhaseChanged(Phase::Hold(_))))
            .expect("held");
        let (t_hold, agl, phase) = &seen[held];
        let Output::PhaseChanged(Phase::Hold(HoldReason::Terrain { agl_cm })) = phase else {
            panic!("{phase:?}");
        };
        assert!(
            *agl > crate::pilot::settings::CONTACT_AGL_M,
            "before contact: {agl}"
        );
        assert!((f64::from(*agl_cm) / 100.0 - agl).abs() < 0.006);
        assert!(
            matches!(seen[held - 1].2, Output::CommandHold),
            "{:?}",
            seen[held - 1]
        );
        let text = g.phase().to_string();
        assert!(
            text.starts_with("hold: terrain ") && text.ends_with(" m above ground"),
            "{text}"
        );
        assert!(text.len() <= 50);
        // The guard had said it was climbing, once.
        let warned = warnings(&seen);
        assert_eq!(warned.len(), 1, "{warned:?}");
        assert!(warned[0].1.ends_with("climbing"));
        // Nothing after the hold: no setpoint, no command, for the rest of the 300 s.
        assert!(
            seen[held + 1..].is_empty(),
            "after {t_hold}: {:?}",
            &seen[held + 1..]
        );
    }

    #[test]
    fn a_flight_that_starts_low_climbs_out_and_only_then_has_a_hard_floor() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        // Engaged 1.2 m above the ground (a launch): below the hard floor, yet no hold.
        let mut toy = Toy::new(&p, 70.0, 0.3, 0.0);
        toy.h = ground_under_hull(p.terrain, 70.0, 0.0) + 1.2;
        let mut g = Guidance::new(true, MODES);
        started(&mut g, &toy.state(0.0));
        let seen = fly_toy(&mut g, &p, &mut toy, 0.0, 30.0, |_| false);
        assert_eq!(g.phase(), Phase::Flying, "{:?}", warnings(&seen));
        let warned = warnings(&seen);
        assert_eq!(warned[0].1, "terrain guard: 1.2 m above ground, climbing");
        assert!(warned[1].1.ends_with("resumed"), "{warned:?}");
        // Once up, the floor is live: put it at 1.9 m and it holds.
        let mut low = toy.state(40.0);
        low.position_ned = Some([
            toy.x,
            0.0,
            -(ground_under_hull(p.terrain, toy.x, 0.0) + 1.9),
        ]);
        let out = g.tick(&p, &values, &tun(), &low);
        assert!(
            out.contains(&Output::PhaseChanged(Phase::Hold(HoldReason::Terrain {
                agl_cm: 190
            }))),
            "{out:?}"
        );
    }

    #[test]
    fn a_takeover_while_the_guard_climbs_wins_at_once_and_commands_nothing() {
        let p = problem();
        let values = vec![0.0; p.grid.len()];
        for change in [
            (|s: &mut VehicleState| s.custom_mode = Some(1)) as fn(&mut VehicleState),
            |s: &mut VehicleState| s.armed = Some(false),
        ] {
            let toy = Toy::new(&p, 55.0, 0.3, 0.0);
            let mut g = Guidance::new(true, MODES);
            flying(&mut g, &p, &values, &toy.state(0.0));
            let mut low = toy.state(0.2);
            low.position_ned = Some([55.0, 0.0, -(ground_under_hull(p.terrain, 55.0, 0.0) + 2.2)]);
            assert_eq!(g.guard(), GuardState::Clear);
            g.tick(&p, &values, &tun(), &low);
            assert_eq!(g.guard(), GuardState::Climbing);
            // Lower still, below the hard floor, and the pilot has taken it: the pilot's.
            let mut taken = low;
            set_time(&mut taken, 0.3);
            taken.position_ned =
                Some([55.0, 0.0, -(ground_under_hull(p.terrain, 55.0, 0.0) + 1.8)]);
            change(&mut taken);
            let out = g.tick(&p, &values, &tun(), &taken);
            assert!(
                matches!(&out[..], [Output::PhaseChanged(Phase::PilotOverride(_))]),
                "{out:?}"
            );
            for k in 0..100 {
                set_time(&mut taken, 0.4 + 0.1 * k as f64);
                assert!(g.tick(&p, &values, &tun(), &taken).is_empty());
            }
        }
    }

    #[test]
    fn phase_codes_are_distinct_and_texts_fit_a_statustext() {
        let phases = [
            Phase::Idle,
            Phase::Engaging,
            Phase::Flying,
            Phase::Hold(HoldReason::NoDecision(NoDecision::HeadingOutside)),
            Phase::Hold(HoldReason::Terrain { agl_cm: i32::MIN }),
            Phase::Hold(HoldReason::Terrain { agl_cm: i32::MAX }),
            Phase::Failsafe,
            Phase::PilotOverride(Takeover::ModeChanged(u32::MAX)),
            Phase::PilotOverride(Takeover::OtherSetpoints(255, 255)),
            Phase::PilotOverride(Takeover::RcOverride(255, 255)),
            Phase::Refused(Refusal::NoResponse(ENGAGE_REQUESTS)),
            Phase::Refused(Refusal::Denied(FcRequest::Mode, "x".repeat(200))),
        ];
        for p in &phases {
            assert!(p.to_string().len() <= 50, "{p}");
        }
        let mut codes: Vec<u8> = phases.iter().map(Phase::code).collect();
        codes.dedup();
        assert_eq!(codes, vec![0, 1, 2, 3, 4, 5, 6]);
    }
}
