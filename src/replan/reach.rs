//! PURE: can the plan a new destination produced fly the vehicle there from where it is?
//!
//! Judged by that plan itself, at the vehicle's state when the solve finished:
//! - **its value there**: the goal pays +1 and every failure (out of the area, an obstacle, a
//!   steep cell) −1 (spec "Rewards"), so `V ≤ 0` means the plan expects to fail before it
//!   arrives: the destination is refused and the plan flown so far kept;
//! - **its nominal path**: the decisions the plan would take, each moving to the predicted
//!   outcome `s'_e` of its chosen action (paper eqs. 15-19, the onboard rule) from the centre
//!   of the cell before, until the goal. A path that ends outside the area, in an obstacle,
//!   or whose headings reach an end cell of a heading axis that does not wrap (there a gust
//!   takes the vehicle outside the planned headings, and the flight holds) is accepted with
//!   a warning that says so, as is a vehicle whose state the plan does not cover.
//!
//! A vehicle whose state is unknown (no position yet) is not judged.

use crate::mdp::Problem;
use crate::pilot::decision::{decide, Measured, NoDecision, Outcome, Rule};

/// What the judgement found: `Err` refuses the destination; `Ok` carries the warnings.
pub type Judgement = Result<Vec<String>, String>;

/// The worker's check of a new destination's plan: [`judge`] from `at` with `rule`.
pub fn check(at: Option<StatePoint>, rule: Rule) -> super::worker::Check {
    Box::new(move |r| {
        let problem = r.policy.problem(&r.mission).map_err(|e| e.to_string())?;
        judge(&problem, &r.policy.values, at, rule)
    })
}

/// The vehicle's state as the judgement reads it: position (m), heading (°), yaw rate (°/s).
pub use super::StatePoint;

/// Judge the plan `values` of `problem` (the new destination's) from the vehicle's state
/// `at` (`None`: unknown, not judged) with the decision rule `rule`: its value at the
/// vehicle's first decision, then its nominal path from there.
pub fn judge(problem: &Problem, values: &[f64], at: Option<StatePoint>, rule: Rule) -> Judgement {
    let Some(s) = at else {
        return Ok(vec![]);
    };
    let here = measured_at(problem, [s.x, s.y, s.heading_deg, s.rate_deg_s]);
    let v = match first_value(problem, values, &here, rule) {
        Ok(v) => v,
        Err(judged) => return judged,
    };
    let (mut warnings, at_edge) = nominal_path(problem, values, here, rule, v);
    if at_edge {
        let g = &problem.grid;
        warnings.push(format!(
            "the new plan needs headings at the end of its range ({:.0}-{:.0} deg): a gust \
             there holds the flight",
            g.psi.lo, g.psi.hi
        ));
    }
    Ok(warnings)
}

/// What the decision reads at `[x, y, heading °, yaw rate °/s]`: the plan's own wind there.
fn measured_at(problem: &Problem, [x, y, psi_deg, r0_deg_s]: [f64; 4]) -> Measured {
    Measured {
        x,
        y,
        psi_deg,
        r0_deg_s,
        wind: problem.wind_at(x, y),
    }
}

/// The value of the cell the vehicle's first decision is made in, or the judgement already
/// reached there: in the goal (nothing to judge), no decision (a warning: its next decision
/// holds), or a value that is not positive (refused).
fn first_value(
    problem: &Problem,
    values: &[f64],
    here: &Measured,
    rule: Rule,
) -> Result<f64, Judgement> {
    let first = match decide(problem, values, here, rule) {
        Ok(d) => d,
        Err(NoDecision::InGoal) => return Err(Ok(vec![])),
        Err(e) => {
            return Err(Ok(vec![format!(
                "the new plan cannot decide from here ({e}): its next decision holds"
            )]))
        }
    };
    let v = values[problem.grid.index(first.cell)];
    if v <= 0.0 {
        return Err(Err(format!(
            "V {v:.3} at the vehicle: from here the plan ends out, on a hill or in an \
             obstacle before the goal"
        )));
    }
    Ok(v)
}

/// The nominal path from `here`: each decision moves to its chosen action's predicted
/// outcome, until the goal or the end the warning names (`v`: the value at the vehicle);
/// with whether it used a heading at the end of an axis that does not wrap.
fn nominal_path(
    problem: &Problem,
    values: &[f64],
    here: Measured,
    rule: Rule,
    v: f64,
) -> (Vec<String>, bool) {
    let g = &problem.grid;
    let psi_edges = (g.psi.span() - 360.0).abs() > 1e-9;
    let mut at_edge = false;
    let mut m = here;
    let mut seen = std::collections::HashSet::new();
    // Every step enters a new cell or ends: at most one step per state.
    for step in 1..=g.len() {
        let Ok(d) = decide(problem, values, &m, rule) else {
            break;
        };
        if !seen.insert(d.cell) {
            let w = format!(
                "the new plan's nominal path circles (cell {:?} again after {step} decisions)",
                d.cell
            );
            return (vec![w], at_edge);
        }
        at_edge |= psi_edges && (d.cell[2] == 0 || d.cell[2] + 1 == g.psi.n);
        let i = crate::mdp::displacement::ACTIONS
            .iter()
            .position(|a| *a == d.action)
            .expect("a decision chooses one of ACTIONS");
        let end = match d.predicted[i] {
            Outcome::Goal => break,
            Outcome::Out => "leaves the area or its headings",
            Outcome::Obstacle => "ends in an obstacle",
            Outcome::Cell(c) => {
                m = measured_at(problem, g.centre(c));
                continue;
            }
        };
        let w = format!("the new plan's nominal path {end} after {step} decisions (V {v:.2})");
        return (vec![w], at_edge);
    }
    (vec![], at_edge)
}
