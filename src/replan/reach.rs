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

/// The vehicle's state as the judgement reads it: position (m), heading (°), yaw rate (°/s).
pub use super::StatePoint;

/// Judge the plan `values` of `problem` (the new destination's) from the vehicle's state
/// `at` (`None`: unknown, not judged) with the decision rule `rule`.
pub fn judge(problem: &Problem, values: &[f64], at: Option<StatePoint>, rule: Rule) -> Judgement {
    let Some(s) = at else {
        return Ok(vec![]);
    };
    let g = &problem.grid;
    let here = Measured {
        x: s.x,
        y: s.y,
        psi_deg: s.heading_deg,
        r0_deg_s: s.rate_deg_s,
        wind: problem.wind_at(s.x, s.y),
    };
    let first = match decide(problem, values, &here, rule) {
        Ok(d) => d,
        Err(NoDecision::InGoal) => return Ok(vec![]),
        Err(e) => {
            return Ok(vec![format!(
                "the new plan cannot decide from here ({e}): its next decision holds"
            )])
        }
    };
    let v = values[g.index(first.cell)];
    if v <= 0.0 {
        return Err(format!(
            "V {v:.3} at the vehicle: from here the plan ends out, on a hill or in an \
             obstacle before the goal"
        ));
    }
    let mut warnings = Vec::new();
    let psi_edges = (g.psi.span() - 360.0).abs() > 1e-9;
    let mut at_edge = false;
    let mut m = here;
    let mut seen = std::collections::HashSet::new();
    // Every step enters a new cell or ends: at most one step per state.
    for step in 1..=g.len() {
        let d = match decide(problem, values, &m, rule) {
            Ok(d) => d,
            Err(_) => break,
        };
        if !seen.insert(d.cell) {
            warnings.push(format!(
                "the new plan's nominal path circles (cell {:?} again after {step} decisions)",
                d.cell
            ));
            break;
        }
        at_edge |= psi_edges && (d.cell[2] == 0 || d.cell[2] + 1 == g.psi.n);
        let i = crate::mdp::displacement::ACTIONS
            .iter()
            .position(|a| *a == d.action)
            .expect("a decision chooses one of ACTIONS");
        match d.predicted[i] {
            Outcome::Goal => break,
            Outcome::Out => {
                warnings.push(format!(
                    "the new plan's nominal path leaves the area or its headings after {step} \
                     decisions (V {v:.2})"
                ));
                break;
            }
            Outcome::Obstacle => {
                warnings.push(format!(
                    "the new plan's nominal path ends in an obstacle after {step} decisions \
                     (V {v:.2})"
                ));
                break;
            }
            Outcome::Cell(c) => {
                let [x, y, psi_deg, r0_deg_s] = g.centre(c);
                m = Measured {
                    x,
                    y,
                    psi_deg,
                    r0_deg_s,
                    wind: problem.wind_at(x, y),
                };
            }
        }
    }
    if at_edge {
        warnings.push(format!(
            "the new plan needs headings at the end of its range ({:.0}-{:.0} deg): a gust \
             there holds the flight",
            g.psi.lo, g.psi.hi
        ));
    }
    Ok(warnings)
}
