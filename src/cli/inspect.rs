//! `leeway mdp inspect MISSION --state ix,iy,ipsi,irate --action a`: the displacement `D`,
//! `θ(s)`, `dθ_max(s)`, the climb demand against `climb_mps`, and every successor (cell, GOAL,
//! OBSTACLE or OUT) with its probability and reward, computed exactly as the planner does.

use crate::grid::{Cell, Grid};
use crate::mdp::climb_demand::{demand, exceeds};
use crate::mdp::model::{CellKind, Outcome, Tables};
use crate::mdp::Problem;
use std::fmt::Write as _;
use thiserror::Error;

/// A bad `--state` or `--action`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InspectError {
    #[error(
        "bad state {text:?}: {reason} (expected ix,iy,ipsi,irate cell indices, e.g. 19,10,10,3)"
    )]
    State { text: String, reason: String },
    #[error("bad action {0:?}: expected -1, 0 or +1")]
    Action(String),
}

/// Parse `ix,iy,ipsi,irate` and check each index against the grid.
pub fn parse_state(text: &str, grid: &Grid) -> Result<Cell, InspectError> {
    let err = |reason: String| InspectError::State {
        text: text.to_string(),
        reason,
    };
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        return Err(err(format!("found {} numbers", parts.len())));
    }
    let names = ["ix", "iy", "ipsi", "irate"];
    let ns = [grid.x.n, grid.y.n, grid.psi.n, grid.rate.n];
    let mut c = [0usize; 4];
    for i in 0..4 {
        let v: usize = parts[i]
            .parse()
            .map_err(|_| err(format!("{} {:?} is not a cell index", names[i], parts[i])))?;
        if v >= ns[i] {
            return Err(err(format!("{} = {v} is outside 0..{}", names[i], ns[i])));
        }
        c[i] = v;
    }
    Ok(c)
}

/// Parse an action: `-1`, `0`, `1` or `+1`.
pub fn parse_action(text: &str) -> Result<i8, InspectError> {
    match text.trim() {
        "-1" => Ok(-1),
        "0" => Ok(0),
        "1" | "+1" => Ok(1),
        _ => Err(InspectError::Action(text.to_string())),
    }
}

/// The inspection text of one (state, action).
pub fn inspect(problem: &Problem, cell: Cell, action: i8) -> Result<String, InspectError> {
    let tables = Tables::new(problem);
    let g = &problem.grid;
    let mut s = String::new();
    let c = g.centre(cell);
    let _ = writeln!(
        s,
        "state {cell:?}: centre x {} m, y {} m, psi {} deg, rate {} deg/s; action {}",
        c[0],
        c[1],
        c[2],
        c[3],
        crate::policy::action_name(action)
    );
    match tables.kind[g.xy_index(cell[0], cell[1])] {
        CellKind::Goal => {
            let _ = writeln!(s, "absorbing: goal cell (value 0, action 0)");
            return Ok(s);
        }
        CellKind::Obstacle => {
            let _ = writeln!(s, "absorbing: obstacle cell (value 0, action 0)");
            return Ok(s);
        }
        CellKind::Free => {}
    }
    let an = tables
        .analyse(cell, action)
        .ok_or_else(|| InspectError::Action(action.to_string()))?;
    let d = an.d;
    let _ = writeln!(
        s,
        "D = ({:.6} m, {:.6} m, {:.6} deg, {:.6} deg/s)",
        d[0], d[1], d[2], d[3]
    );
    let limit = match an.max_change {
        Some(m) => format!("{m:.6} rad ({:.3} deg)", m.to_degrees()),
        None => "none (ground speed <= 0.05 m/s)".to_string(),
    };
    let _ = writeln!(
        s,
        "theta(s) = {:.6} rad ({:.3} deg), dtheta_max(s) = {limit}",
        an.theta,
        an.theta.to_degrees()
    );
    let climb = demand(problem, cell, action);
    let v = &problem.vehicle;
    let _ = writeln!(
        s,
        "climb demand = {climb:.6} m/s against climb_mps {} m/s: {} (steep rule {})",
        v.climb_mps,
        if exceeds(climb, v.climb_mps) {
            "more than the vehicle has"
        } else {
            "within it"
        },
        problem.rewards.steep_rule
    );
    let _ = writeln!(s, "successors ({}):", an.outcomes.len());
    let mut total = 0.0;
    let mut expected = 0.0;
    for (o, p, r) in &an.outcomes {
        total += p;
        expected += p * r;
        let what = match o {
            Outcome::Cell { cell, steep } => {
                let th = tables.theta[g.xy_index(cell[0], cell[1]) * g.psi.n + cell[2]];
                format!(
                    "cell {cell:?} theta {th:.6}{}",
                    if *steep { " STEEP" } else { "" }
                )
            }
            Outcome::Goal(cell) => format!("GOAL {cell:?}"),
            Outcome::Obstacle(cell) => format!("OBSTACLE {cell:?}"),
            Outcome::Out => "OUT".to_string(),
        };
        let _ = writeln!(s, "  {what:<44} P = {p:.6}  R = {r:+}");
    }
    let _ = writeln!(s, "total P = {total:.6}, expected R = {expected:+.6}");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::{Rewards, Vehicle};
    use crate::terrain::AnalyticTerrain;

    #[test]
    fn parses_states_and_actions_with_clear_errors() {
        let g = Grid::PAPER;
        assert_eq!(parse_state("19,10,10,3", &g), Ok([19, 10, 10, 3]));
        let e = parse_state("19,10,20,3", &g).unwrap_err();
        assert!(e.to_string().contains("ipsi = 20 is outside 0..20"), "{e}");
        let e = parse_state("19,10,x,3", &g).unwrap_err();
        assert!(
            e.to_string().contains("ipsi \"x\" is not a cell index"),
            "{e}"
        );
        assert!(parse_state("1,2,3", &g).is_err());
        assert_eq!(parse_action("+1"), Ok(1));
        assert_eq!(parse_action("-1"), Ok(-1));
        assert!(parse_action("2").is_err());
    }

    #[test]
    fn inspect_lists_d_theta_and_successors() {
        let g = Grid::PAPER;
        let vehicle = Vehicle::PAPER;
        let t = AnalyticTerrain {
            base: 0.0,
            slope_x: 0.03,
            slope_y: 0.0,
            x0: -100.0,
            y0: 0.0,
            hills: vec![],
        };
        let wind = vec![[0.4, 0.0]; 400];
        let mut blocked = vec![false; 400];
        blocked[g.xy_index(17, 10)] = true;
        let p = Problem::new(g, vehicle, Rewards::default(), &t, &wind, (0, 9), &blocked).unwrap();
        let text = inspect(&p, [19, 10, 10, 3], 0).unwrap();
        // Heading 184.5°, 1 m/s against 0.4 m/s towards +x: D_x = 20 cos(184.5°) + 8.
        let dx = 20.0 * 184.5_f64.to_radians().cos() + 8.0;
        assert!(text.contains(&format!("D = ({dx:.6} m,")), "{text}");
        assert!(text.contains("OBSTACLE [17, 10, 10, 3]"), "{text}");
        assert!(!text.contains("OUT"), "{text}");
        assert!(text.contains("total P = 1.000000"), "{text}");
        assert!(text.contains("theta(s) = "), "{text}");
        // Southwards down the 0.03 slope at 0.6 m/s over ground: the ground falls.
        assert!(
            text.contains("against climb_mps 0.25 m/s: within it (steep rule paper)"),
            "{text}"
        );
        // Heading 94.5° from x = 95: D_x = 20 cos(94.5°) + 8 ≈ 6.4 m, partly beyond x = 100.
        let text = inspect(&p, [19, 10, 0, 3], 0).unwrap();
        assert!(text.contains("OUT"), "{text}");
        let text = inspect(&p, [0, 9, 0, 0], 1).unwrap();
        assert!(text.contains("absorbing: goal cell"), "{text}");
    }
}
