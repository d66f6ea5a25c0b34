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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mdp::MissionTables;
    use crate::mission::Mission;
    use crate::pilot::decision::Rule;

    fn mission() -> Mission {
        crate::mission::load(std::path::Path::new("mission/paper-hills.toml")).unwrap()
    }

    fn tun() -> Tunables {
        Tunables {
            rule: Rule::Paper,
            rate_source: RateSource::Target,
            setpoint_hz: 10.0,
            telemetry_timeout_s: 2.0,
        }
    }

    fn state(t: f64, x: f64, y: f64) -> VehicleState {
        let mut s = VehicleState::default();
        s.time_s = Some(t);
        s.position_ned = Some([x, y, -20.0]);
        s.yaw_rad = Some(180f64.to_radians());
        s.yaw_rate_rad_s = Some(0.0);
        s.wind_ne = Some([0.4, 0.0]);
        s.armed = Some(true);
        s.custom_mode = Some(2);
        s.emergency = Some(false);
        s
    }

    fn started(g: &mut Guidance, st: &VehicleState) {
        assert!(g.watchdog(true).is_empty());
        let (a, out) = g.command(Command::Start, st);
        assert_eq!(a, Accepted::Yes);
        assert_eq!(out, vec![Output::PhaseChanged(Phase::Flying)]);
    }

    #[test]
    fn decides_every_period_and_streams_at_the_setpoint_rate() {
        let m = mission();
        let tables = MissionTables::new(&m, None);
        let p = Problem::from_mission(&m, &tables).unwrap();
        // Zero values: the choice is then R alone, but the cadence is what is tested here.
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, 2);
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

    #[test]
    fn goal_and_area_are_checked_on_every_message() {
        let m = mission();
        let tables = MissionTables::new(&m, None);
        let p = Problem::from_mission(&m, &tables).unwrap();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(false, 2);
        started(&mut g, &state(10.0, -80.0, -5.0));
        let out = g.tick(&p, &values, &tun(), &state(10.0, -80.0, -5.0));
        assert!(matches!(out[0], Output::Decided(_)));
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
        assert_eq!(
            g.command(Command::Start, &state(12.0, -92.0, -5.0)).0,
            Accepted::Denied
        );

        let mut g = Guidance::new(false, 2);
        started(&mut g, &state(10.0, 99.0, 5.0));
        let out = g.tick(&p, &values, &tun(), &state(10.0, 101.0, 5.0));
        assert_eq!(
            out.last(),
            Some(&Output::PhaseChanged(Phase::Hold(HoldReason::NoDecision(
                NoDecision::OutsideArea
            ))))
        );
    }

    #[test]
    fn failsafe_resumes_only_with_fresh_telemetry_and_a_resume() {
        let m = mission();
        let tables = MissionTables::new(&m, None);
        let p = Problem::from_mission(&m, &tables).unwrap();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, 2);
        let st = state(10.0, 50.0, 5.0);
        started(&mut g, &st);
        assert!(!g.tick(&p, &values, &tun(), &st).is_empty());
        let out = g.watchdog(false);
        assert_eq!(
            out,
            vec![Output::CommandHold, Output::PhaseChanged(Phase::Failsafe)]
        );
        // No motion setpoints while in failsafe.
        assert!(g
            .tick(&p, &values, &tun(), &state(10.5, 50.0, 5.0))
            .is_empty());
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
        let (a, _) = g.command(Command::Resume, &st);
        assert_eq!(a, Accepted::Yes);
        let out = g.tick(&p, &values, &tun(), &state(11.0, 50.0, 5.0));
        assert!(
            matches!(out[0], Output::Decided(r) if r.time_s == 11.0),
            "a resume decides afresh: {out:?}"
        );
        // Abort holds; a vehicle emergency holds.
        let (_, out) = g.command(Command::Hold, &st);
        assert_eq!(
            out.last(),
            Some(&Output::PhaseChanged(Phase::Hold(HoldReason::Abort)))
        );
        g.command(Command::Resume, &st);
        let mut crashed = state(12.0, 50.0, 5.0);
        crashed.emergency = Some(true);
        let out = g.tick(&p, &values, &tun(), &crashed);
        assert_eq!(
            out.last(),
            Some(&Output::PhaseChanged(Phase::Hold(
                HoldReason::VehicleEmergency
            )))
        );
    }

    #[test]
    fn asks_to_arm_and_guide_until_it_takes() {
        let m = mission();
        let tables = MissionTables::new(&m, None);
        let p = Problem::from_mission(&m, &tables).unwrap();
        let values = vec![0.0; p.grid.len()];
        let mut g = Guidance::new(true, 2);
        let mut st = state(10.0, 50.0, 5.0);
        st.armed = Some(false);
        st.custom_mode = Some(3);
        started(&mut g, &st);
        let out = g.tick(&p, &values, &tun(), &st);
        assert_eq!(
            out[0],
            Output::ArmAndGuide {
                arm: true,
                guide: true
            }
        );
        st.time_s = Some(10.5);
        st.armed = Some(true);
        let out = g.tick(&p, &values, &tun(), &st);
        assert!(
            !out.iter().any(|o| matches!(o, Output::ArmAndGuide { .. })),
            "retry after 1 s"
        );
        st.time_s = Some(11.0);
        let out = g.tick(&p, &values, &tun(), &st);
        assert!(out.contains(&Output::ArmAndGuide {
            arm: false,
            guide: true
        }));
    }
}
