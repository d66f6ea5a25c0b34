//! In-process flight: leeway's pure pilot (the onboard decision and the eq. 6 setpoint
//! profile) flying the simulator directly, with no sockets. The same decision and setpoint
//! code the daemon runs, joined to the same plant the MAVLink vehicle serves: for tests and
//! large Monte Carlo evaluations where UDP would only add noise and time.

use crate::sim::{Mode, Observation, Setpoint, Simulator};
use leeway::mdp::Problem;
use leeway::pilot::decision::{decide, Decision, Measured, NoDecision, Rule};
use leeway::pilot::setpoint::ActiveAction;

/// How the flight is flown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightConfig {
    pub rule: Rule,
    /// Seconds of simulation time between setpoints (the daemon's 10 Hz by default).
    pub setpoint_period_s: f64,
    /// Give up after this much simulation time.
    pub max_time_s: f64,
    /// Start each action from the measured yaw rate instead of the previous target.
    pub measured_rate: bool,
}

impl Default for FlightConfig {
    fn default() -> Self {
        FlightConfig {
            rule: Rule::Paper,
            setpoint_period_s: 0.1,
            max_time_s: 1200.0,
            measured_rate: false,
        }
    }
}

/// Why a flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// Entered the goal cell.
    Goal,
    Crashed,
    /// Left the grid area (or a non-wrapping heading range).
    LeftArea,
    HeadingOutside,
    TimeLimit,
}

/// One decision as flown: when, where and what.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlownDecision {
    pub time_s: f64,
    pub measured: Measured,
    pub decision: Decision,
}

/// What a flight did.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    pub ending: Ending,
    pub time_s: f64,
    /// Observations at every setpoint instant.
    pub track: Vec<Observation>,
    pub decisions: Vec<FlownDecision>,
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

/// The measurement the pilot decides on: position, heading (degrees), `r0`, measured wind.
pub fn measure(o: &Observation, r0_deg_s: f64) -> Measured {
    Measured {
        x: o.position_ned[0],
        y: o.position_ned[1],
        psi_deg: o.attitude_rpy[2].to_degrees(),
        r0_deg_s,
        wind: [o.wind_ned[0], o.wind_ned[1]],
    }
}

/// Arm, enter guided mode, and fly `problem` with `values` until an ending.
pub fn fly(sim: &mut Simulator, problem: &Problem, values: &[f64], cfg: &FlightConfig) -> Flight {
    let v = problem.vehicle;
    let rate_axis = problem.grid.rate;
    // A crashed simulator cannot arm; the loop below then ends at once on `crashed`.
    let _ = sim.set_armed(true);
    sim.set_mode(Mode::Guided);
    let steps_per_setpoint = (cfg.setpoint_period_s / sim.dt()).round().max(1.0) as u64;
    let mut track = Vec::new();
    let mut decisions = Vec::new();
    let mut active: Option<ActiveAction> = None;
    let mut r0 = 0.0;
    let ending = loop {
        let o = sim.observe();
        track.push(o);
        if o.crashed {
            break Ending::Crashed;
        }
        let now = o.time_s;
        if now >= cfg.max_time_s {
            break Ending::TimeLimit;
        }
        let due = active.is_none_or(|a| now - a.started_s >= v.period_s - 1e-9);
        if due {
            if let Some(a) = active {
                r0 = a.final_rate(&v, &rate_axis);
            }
            let start_rate = if cfg.measured_rate {
                o.body_rates[2].to_degrees()
            } else {
                r0
            };
            let m = measure(&o, start_rate);
            match decide(problem, values, &m, cfg.rule) {
                Ok(d) => {
                    decisions.push(FlownDecision {
                        time_s: now,
                        measured: m,
                        decision: d,
                    });
                    active = Some(ActiveAction {
                        action: d.action,
                        r0_deg_s: start_rate,
                        started_s: now,
                    });
                }
                Err(NoDecision::InGoal) => break Ending::Goal,
                Err(NoDecision::HeadingOutside) => break Ending::HeadingOutside,
                Err(_) => break Ending::LeftArea,
            }
        } else {
            // Between decisions, entering the goal cell or leaving the area ends the flight.
            let g = &problem.grid;
            match (
                g.x.index_of(o.position_ned[0]),
                g.y.index_of(o.position_ned[1]),
            ) {
                (Some(ix), Some(iy)) if (ix, iy) == problem.goal_xy => break Ending::Goal,
                (Some(_), Some(_)) => {}
                _ => break Ending::LeftArea,
            }
        }
        let a = active.expect("an action is active after a decision");
        let sp = a.setpoints(
            now,
            o.position_ned[0],
            o.position_ned[1],
            &v,
            &rate_axis,
            problem.terrain,
        );
        sim.set_setpoint(
            Setpoint {
                surge_mps: sp.surge_mps,
                yaw_rate_rad_s: sp.yaw_rate_deg_s.to_radians(),
                z_ned_m: -sp.height_m,
            },
            now,
        );
        for _ in 0..steps_per_setpoint {
            sim.step();
        }
    };
    Flight {
        ending,
        time_s: sim.time_s(),
        track,
        decisions,
    }
}
