//! In-process flight: leeway's pilot flying the simulator directly, with no sockets. The
//! flight logic is the daemon's own [`Guidance`] state machine (decision cadence, the start
//! yaw rate, eq. 6 setpoints, the goal / area / obstacle checks on every observation), fed a
//! [`VehicleState`] built from the simulator's observation instead of one folded from MAVLink
//! telemetry, and its [`Output`]s applied to the simulator instead of sent. Joined to the same
//! plant the MAVLink vehicle serves: for tests and large Monte Carlo evaluations where UDP
//! would only add noise and time.

use crate::fc_interface::BlimpLink;
use crate::sim::{Mode, Observation, Simulator};
use crate::vehicle::telemetry::{custom_mode, custom_mode_of};
use leeway::fc::companion::Companion;
use leeway::link::telemetry::VehicleState;
use leeway::mdp::Problem;
use leeway::mission::Mission;
use leeway::pilot::air_data::{AirDataEstimate, BiasPrior};
use leeway::pilot::calibration_manoeuvre::CalibrateSettings;
use leeway::pilot::decision::Rule;
pub use leeway::pilot::ending::Ending;
use leeway::pilot::guidance::{Command, DecisionRecord, Guidance, Modes, Output};
use leeway::pilot::phase::Phase;
use leeway::pilot::settings::{GuardSettings, RateSource, Settings};
use leeway::policy::Policy;
use leeway::replan::ReplanError;
use leeway::wind::learning::{LearnSettings, Learned, WindEstimate, WindLearning};
use leeway::wind::weight::AirDataUse;
use leeway::wind::WindRule;

/// How the flight is flown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightConfig {
    pub rule: Rule,
    /// Seconds of simulation time between setpoints (the daemon's 10 Hz by default). The
    /// guidance is fed one observation per setpoint period.
    pub setpoint_period_s: f64,
    /// Give up after this much simulation time (of the mission's: the calibration
    /// manoeuvre's time is not counted).
    pub max_time_s: f64,
    /// Where each action's `r0` comes from (the daemon's `--rate-source`).
    pub rate_source: RateSource,
    /// Whether the flight controller reports the wind (the observation's, as `WIND_COV`).
    /// Without (`leeway eval --no-wind-report`, `leeway-sitl --no-wind-report`) the
    /// decisions fly what the daemon's `leeway` profile flies then: the companion's estimate
    /// from the ground velocity and the held surge, the designated wind until it is ready
    /// ([`leeway::fc::companion`]). The `ardupilot-blimp` interface flies the
    /// designated wind either way.
    pub wind_report: bool,
    /// The terrain look-ahead and clearance guard: the daemon's defaults
    /// ([`GuardSettings::default`]), so both fly the same pilot.
    pub guard: GuardSettings,
    /// How the measured wind reaches the decisions (the daemon's `air_data`); the surge
    /// setpoints are corrected by the calibrated bias only without an `ardupilot-blimp` link
    /// (whose setpoints become a ground velocity).
    pub air_data: AirDataUse,
    /// A start flies the calibration manoeuvre before the mission (the daemon's
    /// `calibrate`); `None`: the mission at once.
    pub calibrate: Option<CalibrateSettings>,
    /// STUDY ONLY (an oracle; `leeway eval --vary 'oracle.air_data_bias=known'`, never
    /// `leeway fly`): the calibration starts from the bias this simulator drew, known to
    /// [`ORACLE_BIAS_SD_MPS`]: what any calibration could win at best. The correlated noise
    /// is left. Needs `air_data` calibrate or weigh (the calibration is what is told).
    pub oracle_air_data_bias: bool,
}

/// The 1-σ the oracle states for the bias it hands over, m/s: known, up to a margin that keeps
/// the filter's covariance well conditioned.
pub const ORACLE_BIAS_SD_MPS: f64 = 1e-4;

impl Default for FlightConfig {
    fn default() -> Self {
        FlightConfig {
            rule: Rule::Paper,
            setpoint_period_s: 0.1,
            max_time_s: 1200.0,
            rate_source: RateSource::Target,
            wind_report: true,
            guard: GuardSettings::default(),
            air_data: AirDataUse::Off,
            calibrate: None,
            oracle_air_data_bias: false,
        }
    }
}

/// What a flight did.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// How it ended; `None`: the guidance stopped without an ending ([`Flight::phase`] says
    /// why: a measurement that is not finite, a refusal); a healthy simulator never gives one.
    pub ending: Option<Ending>,
    pub time_s: f64,
    /// The guidance's phase at the end.
    pub phase: Phase,
    /// Observations at every setpoint instant.
    pub track: Vec<Observation>,
    pub decisions: Vec<DecisionRecord>,
    /// The replans of a learning flight ([`fly_learning`]), in order; empty otherwise.
    pub replans: Vec<Replan>,
    /// A learning flight's last estimate of the free stream.
    pub learned: Option<WindEstimate>,
    /// The air-data calibration's estimate at the end (none when it did not run).
    pub air_data: Option<AirDataEstimate>,
    /// When the calibration manoeuvre ended and the mission began, s (none: not flown, or
    /// the flight ended during it).
    pub calibrated_s: Option<f64>,
}

impl Flight {
    /// Closest horizontal distance to `destination` along the track, and when.
    pub fn closest_approach(&self, destination: [f64; 2]) -> (f64, f64) {
        self.track
            .iter()
            .map(|o| {
                let d =
                    (o.position_ned[0] - destination[0]).hypot(o.position_ned[1] - destination[1]);
                (d, o.time_s)
            })
            .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a })
    }

    /// Lowest height above ground along the track.
    pub fn min_agl(&self) -> f64 {
        self.track
            .iter()
            .map(|o| o.height_agl)
            .fold(f64::INFINITY, f64::min)
    }

    /// Horizontal distance flown over ground.
    pub fn distance(&self) -> f64 {
        self.track
            .windows(2)
            .map(|w| {
                (w[1].position_ned[0] - w[0].position_ned[0])
                    .hypot(w[1].position_ned[1] - w[0].position_ned[1])
            })
            .sum()
    }
}

/// The custom modes the guidance expects: the simulator's, as its MAVLink vehicle reports them.
pub const MODES: Modes = Modes {
    guided: custom_mode::GUIDED_VELOCITY,
    hold: custom_mode::HOLD_LOITER,
};

/// What the daemon would have folded from the vehicle's telemetry at this observation, at full
/// precision: position, yaw and its rate, the measured wind, arming, mode and emergency.
pub fn vehicle_state(o: &Observation) -> VehicleState {
    let mut s = VehicleState::default();
    s.time_s = Some(o.time_s);
    s.position_ned = Some(o.position_ned);
    s.velocity_ned = Some(o.velocity_ned);
    s.yaw_rad = Some(o.attitude_rpy[2]);
    s.yaw_rate_rad_s = Some(o.body_rates[2]);
    s.wind_ne = Some([o.wind_ned[0], o.wind_ned[1]]);
    // One observation: position, attitude and wind all of this instant.
    s.position_time_s = s.time_s;
    s.attitude_time_s = s.time_s;
    s.wind_time_s = s.time_s;
    s.armed = Some(o.armed);
    s.custom_mode = Some(custom_mode_of(o.mode));
    s.emergency = Some(o.crashed);
    s
}

/// Arm, enter guided mode, start the guidance and fly `problem` with `values` until an ending.
pub fn fly(sim: &mut Simulator, problem: &Problem, values: &[f64], cfg: &FlightConfig) -> Flight {
    fly_plans(sim, cfg, &mut Fixed { problem, values }, None)
}

/// [`fly`] through ArduPilot Blimp's interface ([`crate::fc_interface`]): the setpoints go
/// out as the daemon's RC overrides into the SITL's `ardupilot-blimp` flight controller, which
/// holds them as a ground velocity; the decisions fly the designated wind.
pub fn fly_blimp(
    sim: &mut Simulator,
    problem: &Problem,
    values: &[f64],
    cfg: &FlightConfig,
    link: &mut BlimpLink,
) -> Flight {
    fly_plans(sim, cfg, &mut Fixed { problem, values }, Some(link))
}

/// What a learning flight needs besides the simulator: the mission, the policy it starts
/// with (planned with `plan_rule`), how to learn, and the planner.
pub struct Learning<'a> {
    pub mission: &'a Mission,
    pub policy: Policy,
    /// The designation rule `policy` was planned with.
    pub plan_rule: WindRule,
    pub settings: LearnSettings,
    /// Plans the mission with another wind rule (the replan core); an error ends learning's
    /// part in the flight (the current policy flies on) and is kept in [`Flight::replans`].
    pub replan: &'a mut dyn FnMut(&WindRule) -> Result<Policy, ReplanError>,
}

/// Fly as [`fly`], learning the wind ([`leeway::wind::learning`]): every observation
/// while flying is offered to the learner; when it asks for a replan, the mission is replanned
/// with the learned free stream AT ONCE, on simulation time (the planner takes about 13 ms of
/// wall time, the daemon's worker does the same off the control loop), and the new policy
/// flies from the next decision instant, as the daemon switches.
pub fn fly_learning(sim: &mut Simulator, cfg: &FlightConfig, learning: Learning) -> Flight {
    let learner = WindLearning::new(
        learning.settings,
        learning.plan_rule,
        &learning.mission.grid,
        &learning.mission.terrain,
    );
    let mut plans = Learner {
        mission: learning.mission,
        policy: learning.policy,
        pending: None,
        learner,
        replan: learning.replan,
        records: Vec::new(),
    };
    fly_plans(sim, cfg, &mut plans, None)
}

/// One replan of a learning flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Replan {
    /// Simulation time the learner asked for it, s.
    pub asked_s: f64,
    /// The decision instant from which the new policy flew, s (`None`: the flight ended
    /// first, or the replan failed).
    pub flown_from_s: Option<f64>,
    /// The estimate that asked for it.
    pub estimate: WindEstimate,
    /// The rule replanned with.
    pub rule: WindRule,
    /// Why the replan failed, if it did.
    pub error: Option<String>,
}

/// Where the flight's plan comes from, and what it learns on the way.
trait Plans {
    /// The problem and values to decide with now.
    fn current(&self) -> (Problem<'_>, &[f64]);
    /// An observation while flying; `decision_due` when the guidance decides at this one
    /// (a new policy may be switched in just before).
    fn observe(&mut self, o: &Observation, decision_due: bool);
    /// The replans and the last estimate, at the end.
    fn records(&self) -> (Vec<Replan>, Option<WindEstimate>);
}

struct Fixed<'a> {
    problem: &'a Problem<'a>,
    values: &'a [f64],
}

impl Plans for Fixed<'_> {
    fn current(&self) -> (Problem<'_>, &[f64]) {
        (*self.problem, self.values)
    }
    fn observe(&mut self, _: &Observation, _: bool) {}
    fn records(&self) -> (Vec<Replan>, Option<WindEstimate>) {
        (Vec::new(), None)
    }
}

struct Learner<'a> {
    mission: &'a Mission,
    policy: Policy,
    /// A new policy waiting for the next decision instant, and its record's index.
    pending: Option<(Policy, usize)>,
    learner: WindLearning,
    replan: &'a mut dyn FnMut(&WindRule) -> Result<Policy, ReplanError>,
    records: Vec<Replan>,
}

impl Plans for Learner<'_> {
    fn current(&self) -> (Problem<'_>, &[f64]) {
        let p = self
            .policy
            .problem(self.mission)
            .expect("checked when the policy was taken");
        (p, &self.policy.values)
    }

    fn observe(&mut self, o: &Observation, decision_due: bool) {
        if decision_due {
            if let Some((policy, i)) = self.pending.take() {
                self.policy = policy;
                self.records[i].flown_from_s = Some(o.time_s);
                self.learner
                    .replanned(self.records[i].rule, &self.mission.terrain);
            }
        }
        let wind = [o.wind_ned[0], o.wind_ned[1]];
        let [x, y, _] = o.position_ned;
        if let Learned::Replan(estimate, rule) = self.learner.observe(o.time_s, x, y, wind) {
            let result = (self.replan)(&rule)
                .map_err(|e| e.to_string())
                .and_then(|p| {
                    p.problem(self.mission)
                        .map(|_| ())
                        .map_err(|e| format!("the replanned policy does not fit: {e}"))?;
                    Ok(p)
                });
            self.records.push(Replan {
                asked_s: o.time_s,
                flown_from_s: None,
                estimate,
                rule,
                error: result.as_ref().err().cloned(),
            });
            if let Ok(p) = result {
                self.pending = Some((p, self.records.len() - 1));
            }
        }
    }

    fn records(&self) -> (Vec<Replan>, Option<WindEstimate>) {
        (self.records.clone(), self.learner.estimate())
    }
}

fn fly_plans(
    sim: &mut Simulator,
    cfg: &FlightConfig,
    plans: &mut dyn Plans,
    mut link: Option<&mut BlimpLink>,
) -> Flight {
    // The operator's part: armed and guided before the start, so the guidance flies from its
    // first observation (a crashed simulator cannot arm; the loop then ends on `crashed`).
    let _ = sim.set_armed(true);
    sim.set_mode(Mode::Guided);
    let steps_per_setpoint = (cfg.setpoint_period_s / sim.dt()).round().max(1.0) as u64;
    let settings = Settings {
        rule: cfg.rule,
        rate_source: cfg.rate_source,
        // The period the loop below really has, so every observation is a setpoint instant.
        setpoint_hz: 1.0 / (steps_per_setpoint as f64 * sim.dt()),
        guard: cfg.guard,
        air_data: cfg.air_data,
        correct_surge: link.is_none(),
    };
    let mut guidance = Guidance::new(true, MODES);
    guidance.calibrate = cfg.calibrate;
    if cfg.oracle_air_data_bias {
        let known = BiasPrior {
            bias: sim.air_data_bias(),
            sd_mps: [ORACLE_BIAS_SD_MPS; 2],
        };
        // Cannot be refused: the drawn bias is a normal draw times a checked σ, finite.
        let _ = guidance.set_air_data_prior(known);
    }
    guidance.watchdog(true);
    let mut calibrated_s = None;
    // No wind report: the daemon's estimate, fed exactly as the daemon feeds it.
    let mut companion = (!cfg.wind_report && link.is_none()).then(Companion::default);
    let mut track = Vec::new();
    let mut decisions = Vec::new();
    let ending = loop {
        let o = sim.observe();
        track.push(o);
        if o.crashed {
            break Some(Ending::Crash);
        }
        let now = o.time_s;
        // The mission's time starts when the manoeuvre ends (while it flies, at its limit).
        let manoeuvre_s = match (cfg.calibrate, calibrated_s) {
            (Some(_), Some(t)) => t,
            (Some(c), None) => c.max_s,
            (None, _) => 0.0,
        };
        if now >= cfg.max_time_s + manoeuvre_s {
            break Some(Ending::TimeLimit);
        }
        let mut st = vehicle_state(&o);
        if let Some(b) = link.as_deref_mut() {
            let (problem, _) = plans.current();
            st = b.state(&st, |x, y| problem.wind_at(x, y));
        }
        if let Some(c) = companion.as_mut() {
            (st.wind_ne, st.wind_time_s) = (None, None);
            let (problem, _) = plans.current();
            st = c.state(&st, |x, y| problem.wind_at(x, y));
        }
        if guidance.phase() == Phase::Idle {
            guidance.command(Command::Start, &st);
        }
        if guidance.phase() == Phase::Flying {
            let period = plans.current().0.vehicle.period_s;
            let due = guidance
                .active()
                .is_none_or(|a| now - a.started_s >= period - 1e-6 || now < a.started_s);
            plans.observe(&o, due);
        }
        let (problem, values) = plans.current();
        for out in guidance.tick(&problem, values, &settings, &st) {
            match out {
                Output::Setpoint(sp, _) => {
                    if let Some(c) = companion.as_mut() {
                        c.hold_surge(Some(sp.surge_mps));
                    }
                    match link.as_deref_mut() {
                        Some(b) => b.setpoint(&sp, &st, now),
                        None => sim.set_setpoint(sp, now),
                    }
                }
                Output::Decided(r) => decisions.push(r),
                Output::ArmAndGuide { arm, guide } => {
                    if arm {
                        let _ = sim.set_armed(true);
                    }
                    if guide {
                        sim.set_mode(Mode::Guided);
                    }
                }
                Output::CommandHold => match link.as_deref_mut() {
                    // LOITER: the ground-velocity hold at zero.
                    Some(b) => b.hold(),
                    None => sim.set_mode(Mode::Hold),
                },
                Output::PhaseChanged(_) | Output::Warn(_) => {}
            }
        }
        if cfg.calibrate.is_some()
            && calibrated_s.is_none()
            && guidance.phase() == Phase::Flying
            && !guidance.calibrating()
        {
            calibrated_s = Some(now);
        }
        match guidance.phase() {
            Phase::Idle | Phase::Engaging | Phase::Flying => {}
            p => break Ending::of_phase(&p),
        }
        for _ in 0..steps_per_setpoint {
            if let Some(b) = link.as_deref() {
                // The flight controller reads its sticks every loop.
                let t = sim.time_s();
                sim.set_velocity(b.command(t), t);
            }
            sim.step();
        }
    };
    let (replans, learned) = plans.records();
    Flight {
        ending,
        time_s: sim.time_s(),
        phase: guidance.phase(),
        track,
        decisions,
        replans,
        learned,
        air_data: guidance.air_data(),
        calibrated_s,
    }
}
