//! PURE: the flight state machine of the daemon, on the VEHICLE's clock. Fed the folded
//! telemetry ([`VehicleState`]) after every message, ground-station commands and watchdog
//! verdicts; answers with [`Output`]s for the I/O layer to send. No sockets, no wall clock.
//!
//! Phases: `Idle` (waiting for a start) → `Flying` (a decision every T s of vehicle time,
//! setpoints at `setpoint_hz`) → `Hold(why)` (goal reached, outside the grid or the heading
//! range, ground abort) or `Failsafe` (telemetry lost). From `Failsafe` the daemon resumes
//! only when telemetry is fresh again AND the ground station sends start or resume; a resume
//! starts with a fresh decision.

use super::config::RateSource;
use super::params::Tunables;
use crate::link::setpoint::BodySetpoint;
use crate::link::telemetry::VehicleState;
use crate::mdp::problem::Problem;
use crate::pilot::decision::{decide, Decision, Measured, NoDecision};
use crate::pilot::setpoint::ActiveAction;

/// Why the daemon holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoldReason {
    /// The measured point is in the goal cell.
    GoalReached,
    /// No decision is possible from the measurement (outside the area or heading range, …).
    NoDecision(NoDecision),
    /// The ground station asked.
    Abort,
    /// The vehicle reports an emergency (e.g. a crash).
    VehicleEmergency,
}

impl std::fmt::Display for HoldReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HoldReason::GoalReached => f.write_str("goal reached"),
            HoldReason::NoDecision(n) => write!(f, "hold: {n}"),
            HoldReason::Abort => f.write_str("hold: ground station abort"),
            HoldReason::VehicleEmergency => f.write_str("hold: vehicle emergency"),
        }
    }
}

/// Where the daemon is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Idle,
    Flying,
    Hold(HoldReason),
    Failsafe,
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Idle => f.write_str("waiting for start"),
            Phase::Flying => f.write_str("flying"),
            Phase::Hold(r) => write!(f, "{r}"),
            Phase::Failsafe => f.write_str("failsafe: telemetry lost, holding"),
        }
    }
}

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
}

/// Whether a command was accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accepted {
    Yes,
    /// Not now (e.g. resume with stale telemetry, start before telemetry).
    Denied,
}

/// The state machine.
#[derive(Debug, Clone)]
pub struct Guidance {
    phase: Phase,
    active: Option<ActiveAction>,
    last_setpoint_s: Option<f64>,
    last_arm_request_s: Option<f64>,
    pub arm_and_guide: bool,
    pub guided_mode: u32,
    /// Whether the latest watchdog verdict was fresh.
    telemetry_fresh: bool,
}

/// Why the x-y position alone ends the flight: outside the area, in the goal or an obstacle.
pub fn xy_terminal(p: &Problem, x: f64, y: f64) -> Option<HoldReason> {
    let (Some(ix), Some(iy)) = (p.grid.x.index_of(x), p.grid.y.index_of(y)) else {
        return Some(HoldReason::NoDecision(NoDecision::OutsideArea));
    };
    if (ix, iy) == p.goal_xy {
        Some(HoldReason::GoalReached)
    } else if p.blocked_xy[p.grid.xy_index(ix, iy)] {
        Some(HoldReason::NoDecision(NoDecision::InObstacle))
    } else {
        None
    }
}

/// Seconds of vehicle time between repeated arm / mode requests while they have not taken.
const REQUEST_RETRY_S: f64 = 1.0;

impl Guidance {
    pub fn new(arm_and_guide: bool, guided_mode: u32) -> Self {
        Guidance {
            phase: Phase::Idle,
            active: None,
            last_setpoint_s: None,
            last_arm_request_s: None,
            arm_and_guide,
            guided_mode,
            telemetry_fresh: false,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The action being flown.
    pub fn active(&self) -> Option<ActiveAction> {
        self.active
    }

    fn enter(&mut self, phase: Phase, out: &mut Vec<Output>) {
        if self.phase != phase {
            self.phase = phase;
            out.push(Output::PhaseChanged(phase));
        }
    }

    fn hold(&mut self, why: HoldReason, out: &mut Vec<Output>) {
        self.active = None;
        self.last_setpoint_s = None;
        out.push(Output::CommandHold);
        self.enter(Phase::Hold(why), out);
    }

    /// A ground-station command (or `--autostart`, as [`Command::Start`]).
    pub fn command(&mut self, cmd: Command, st: &VehicleState) -> (Accepted, Vec<Output>) {
        let mut out = Vec::new();
        let ready = self.telemetry_fresh && st.position_ned.is_some() && st.yaw_rad.is_some();
        let accepted = match cmd {
            Command::Hold => {
                if self.phase != Phase::Idle {
                    self.hold(HoldReason::Abort, &mut out);
                }
                Accepted::Yes
            }
            Command::Start | Command::Resume => {
                if !ready {
                    Accepted::Denied
                } else if self.phase == Phase::Flying {
                    Accepted::Yes
                } else if (cmd == Command::Resume && self.phase == Phase::Idle)
                    || self.phase == Phase::Hold(HoldReason::GoalReached)
                {
                    // Resume needs a flight to resume; a reached goal is the end.
                    Accepted::Denied
                } else {
                    self.active = None;
                    self.last_setpoint_s = None;
                    self.last_arm_request_s = None;
                    self.enter(Phase::Flying, &mut out);
                    Accepted::Yes
                }
            }
        };
        (accepted, out)
    }

    /// The watchdog's verdict (called a few times a second on the companion's clock).
    pub fn watchdog(&mut self, fresh: bool) -> Vec<Output> {
        let mut out = Vec::new();
        let was = self.telemetry_fresh;
        self.telemetry_fresh = fresh;
        if !fresh && self.phase == Phase::Flying {
            self.active = None;
            self.last_setpoint_s = None;
            out.push(Output::CommandHold);
            self.enter(Phase::Failsafe, &mut out);
        } else if fresh && !was && self.phase == Phase::Failsafe {
            out.push(Output::Warn(
                "telemetry back: send resume to fly on".to_string(),
            ));
        }
        out
    }

    /// After each telemetry message: decide when due, stream setpoints when due.
    pub fn tick(
        &mut self,
        p: &Problem,
        values: &[f64],
        tun: &Tunables,
        st: &VehicleState,
    ) -> Vec<Output> {
        let mut out = Vec::new();
        if self.phase != Phase::Flying {
            return out;
        }
        let (Some(now), Some([x, y, _]), Some(yaw), Some(wind)) =
            (st.time_s, st.position_ned, st.yaw_rad, st.wind_ne)
        else {
            return out;
        };
        if st.emergency == Some(true) {
            self.hold(HoldReason::VehicleEmergency, &mut out);
            return out;
        }
        if self.arm_and_guide {
            let arm = st.armed != Some(true);
            let guide = st.custom_mode != Some(self.guided_mode);
            let due = self
                .last_arm_request_s
                .is_none_or(|t| now - t >= REQUEST_RETRY_S || now < t);
            if (arm || guide) && due {
                self.last_arm_request_s = Some(now);
                out.push(Output::ArmAndGuide { arm, guide });
            }
        }
        // The goal, OUT and obstacle cells are absorbing (spec "Rewards"): entering one ends
        // the flight at once, not at the next decision instant. The heading range is only
        // checked at decisions (the plan judges headings at the end of a period).
        if let Some(why) = xy_terminal(p, x, y) {
            self.hold(why, &mut out);
            return out;
        }
        let t = p.vehicle.period_s;
        let due = self
            .active
            .is_none_or(|a| now - a.started_s >= t - 1e-6 || now < a.started_s);
        if due {
            let r0 = match (tun.rate_source, self.active) {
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
                }
                Err(NoDecision::InGoal) => {
                    self.hold(HoldReason::GoalReached, &mut out);
                    return out;
                }
                Err(e) => {
                    self.hold(HoldReason::NoDecision(e), &mut out);
                    return out;
                }
            }
        }
        let period = 1.0 / tun.setpoint_hz;
        let sp_due = self
            .last_setpoint_s
            .is_none_or(|t| now - t >= period - 1e-6 || now < t);
        if let (true, Some(a)) = (sp_due, self.active) {
            self.last_setpoint_s = Some(now);
            let s = a.setpoints(now, x, y, &p.vehicle, &p.grid.rate, p.terrain);
            out.push(Output::Setpoint(
                BodySetpoint {
                    surge_mps: s.surge_mps,
                    yaw_rate_rad_s: s.yaw_rate_deg_s.to_radians(),
                    z_ned_m: -s.height_m,
                },
                (now * 1000.0).round() as u32,
            ));
        }
        out
    }
}
