//! The onboard decision (paper eqs. 15-19; spec "Onboard decision"), every T seconds.
//!
//! Inputs: the measured position and heading, `r0` (the target yaw rate at the end of the
//! previous action, or the measured yaw rate as an option), and the measured wind `f_m`.
//! - `df = f_m - f_designated(x, y)`                                   (eqs. 15-16's `df`)
//! - for each action `a`: `D_c` = displacement from the measured point with the designated wind;
//!   `D_a = D_c + df T` on x and y                                     (eqs. 15-16)
//! - `s'_e` = the cell holding `(x, y, ψ, r0) + D_a`, or OUT / goal / obstacle (eqs. 17-19)
//! - [`Rule::Paper`]: maximise `R(s, a, s'_e) + γ V(s'_e)`; [`Rule::Expected`] (beyond the
//!   paper): a one-cell box centred on the measured point, moved by `D_a`, scored `Σ P [R + γ V]`.
//!
//! The steepness penalty uses the cell holding the measured point as `s`, with the mission's
//! steep rule (eqs. 12-13, the climb check of `mdp::climb_demand`, or both) exactly as value
//! iteration applies it. Ties as in value iteration (within 1e-12 prefer 0, then -1, then +1).

use crate::grid::{Axis, Cell};
use crate::mdp::climb_demand::is_climb_steep;
use crate::mdp::displacement::{displacement, ACTIONS};
use crate::mdp::problem::Problem;
use crate::mdp::reward::{climb_angle, ground_speed, is_steep, max_climb_change};
use crate::mdp::transition::{axis_rules, axis_targets, split};
use crate::terrain::gradient;
use std::fmt;

/// Which scoring rule picks the action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Rule {
    /// The paper's: the value of the single predicted cell `s'_e`.
    #[default]
    Paper,
    /// Beyond the paper: the expectation over a one-cell box moved by `D_a`.
    Expected,
}

impl fmt::Display for Rule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Rule::Paper => "paper",
            Rule::Expected => "expected",
        })
    }
}

impl std::str::FromStr for Rule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(Rule::Paper),
            "expected" => Ok(Rule::Expected),
            _ => Err(format!(
                "unknown decision rule {s:?}: expected \"paper\" or \"expected\""
            )),
        }
    }
}

serde_by_name!(Rule);

/// What the vehicle measured at the decision instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Position, local frame (x north, y east), metres.
    pub x: f64,
    pub y: f64,
    /// Heading, degrees (any representation; it is normalised onto the ψ axis).
    pub psi_deg: f64,
    /// `r0`: the yaw rate the action starts from, deg/s.
    pub r0_deg_s: f64,
    /// Measured wind `f_m` (towards), m/s.
    pub wind: [f64; 2],
}

/// Where a predicted point or a piece of a moved box lands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Cell(Cell),
    Goal,
    Out,
    Obstacle,
}

/// Why no decision can be made from a measurement (the daemon holds and says so).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoDecision {
    /// x or y outside the grid area.
    OutsideArea,
    /// Heading outside a ψ axis that does not wrap.
    HeadingOutside,
    /// The measured point is in the goal cell: the mission is done.
    InGoal,
    /// The measured point is in an obstacle cell.
    InObstacle,
    /// A measured value is NaN or infinite.
    NotFinite,
}

impl fmt::Display for NoDecision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NoDecision::OutsideArea => "position outside the grid area",
            NoDecision::HeadingOutside => "heading outside the planned heading range",
            NoDecision::InGoal => "goal reached",
            NoDecision::InObstacle => "inside an obstacle cell",
            NoDecision::NotFinite => "measurement is not finite",
        })
    }
}

/// One decision, with everything a ground station or a log wants to see.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The chosen action `a ∈ {-1, 0, +1}`.
    pub action: i8,
    /// Its score (`R + γ V` of the predicted outcome, or the expectation).
    pub score: f64,
    /// Scores of the actions in [`ACTIONS`] order (0, -1, +1).
    pub scores: [f64; 3],
    /// Predicted outcomes `s'_e` of the actions in [`ACTIONS`] order.
    pub predicted: [Outcome; 3],
    /// `df = f_m - f_designated(x, y)`.
    pub df: [f64; 2],
    /// The cell holding the measured point (the `s` of the steepness penalty).
    pub cell: Cell,
}

/// Normalise a heading onto the ψ axis: its representation in `[lo, lo + 360)`, `None` when
/// that is outside a non-wrapping axis.
pub fn heading_on_axis(psi: &Axis, psi_deg: f64) -> Option<f64> {
    let v = psi.lo + (psi_deg - psi.lo).rem_euclid(360.0);
    let wraps = (psi.span() - 360.0).abs() < 1e-9;
    (wraps || psi.index_of(v).is_some()).then_some(v)
}

/// The terminal class of an in-area x-y cell, if it is terminal.
fn terminal(p: &Problem, ix: usize, iy: usize) -> Option<Outcome> {
    if (ix, iy) == p.goal_xy {
        Some(Outcome::Goal)
    } else if p.blocked_xy[p.grid.xy_index(ix, iy)] {
        Some(Outcome::Obstacle)
    } else {
        None
    }
}

/// The x-y cell of a position, or why the position alone ends a flight: outside the area, in
/// the goal cell, in an obstacle cell (the absorbing cells of spec "Rewards", by [`terminal`],
/// the same test the predicted cells get). The flight logic applies it to every measurement,
/// so entering one ends a flight at once, not at the next decision.
pub fn xy_cell(p: &Problem, x: f64, y: f64) -> Result<(usize, usize), NoDecision> {
    let (Some(ix), Some(iy)) = (p.grid.x.index_of(x), p.grid.y.index_of(y)) else {
        return Err(NoDecision::OutsideArea);
    };
    match terminal(p, ix, iy) {
        Some(Outcome::Goal) => Err(NoDecision::InGoal),
        Some(_) => Err(NoDecision::InObstacle),
        None => Ok((ix, iy)),
    }
}

/// Where the point `(x, y, ψ, r)` lands: OUT outside the area or a non-wrapping ψ range, else
/// the goal or an obstacle by its x-y cell, else its cell (ψ̇ saturating).
pub fn classify(p: &Problem, x: f64, y: f64, psi_deg: f64, rate: f64) -> Outcome {
    let g = &p.grid;
    // As in the planner's transitions: mass outside x, y or a non-wrapping ψ range is OUT
    // before the goal and obstacle cells are looked at.
    let (Some(ix), Some(iy), Some(v)) = (
        g.x.index_of(x),
        g.y.index_of(y),
        heading_on_axis(&g.psi, psi_deg),
    ) else {
        return Outcome::Out;
    };
    terminal(p, ix, iy).unwrap_or(Outcome::Cell([
        ix,
        iy,
        g.psi.clamped_index(v),
        g.rate.clamped_index(rate),
    ]))
}

/// The steepness test of the source cell `s` and one action, as value iteration makes it: its
/// climb angle θ(s) and limit (eqs. 12-13), and whether the action from `s` fails the climb
/// check, combined by the mission's steep rule.
struct Steepness {
    theta: f64,
    max_change: Option<f64>,
    climb: bool,
}

fn climb_angle_at(p: &Problem, c: Cell) -> f64 {
    let [x, y, psi, _] = p.grid.centre(c);
    climb_angle(gradient(p.terrain, x, y), psi)
}

impl Steepness {
    fn of(p: &Problem, s: Cell, action: i8) -> Self {
        let [_, _, psi, _] = p.grid.centre(s);
        let f = p.wind[p.grid.xy_index(s[0], s[1])];
        Steepness {
            theta: climb_angle_at(p, s),
            max_change: max_climb_change(
                p.vehicle.a_h,
                p.vehicle.period_s,
                ground_speed(p.vehicle.v_x0, f, psi),
            ),
            climb: p.rewards.steep_rule.uses_climb() && is_climb_steep(p, s, action),
        }
    }

    /// Whether landing in the free cell `c` is steep.
    fn lands_steep(&self, p: &Problem, c: Cell) -> bool {
        let paper = is_steep(self.theta, climb_angle_at(p, c), self.max_change);
        p.rewards.steep_rule.judge(paper, self.climb)
    }
}

/// `R + γ V` of one outcome.
fn outcome_score(p: &Problem, values: &[f64], steep: &Steepness, o: Outcome) -> f64 {
    let r = &p.rewards;
    match o {
        Outcome::Goal => r.goal,
        Outcome::Out => r.out,
        Outcome::Obstacle => r.obstacle,
        Outcome::Cell(c) => {
            let penalty = if steep.lands_steep(p, c) {
                r.steep
            } else {
                0.0
            };
            penalty + r.gamma * values[p.grid.index(c)]
        }
    }
}

/// The expected rule's score: a one-cell box centred on `q` (the measured point, ψ normalised)
/// moved by `d`, scored `Σ P [R + γ V]` with the per-axis overlap fractions of eq. 11.
fn expected_score(p: &Problem, values: &[f64], steep: &Steepness, q: [f64; 4], d: [f64; 4]) -> f64 {
    let g = &p.grid;
    let axes = [g.x, g.y, g.psi, g.rate];
    let rules = axis_rules(g);
    // The box's lower edge, in cells from the axis origin: its landing cells are offsets k and
    // k + 1 of cell 0, with fractions 1 - f and f.
    let t: [[(Option<usize>, f64); 2]; 4] = std::array::from_fn(|i| {
        let a = axes[i];
        let lower = q[i] + d[i] - 0.5 * a.width() - a.lo;
        axis_targets(0, a.n, split(lower, a.width()), rules[i])
    });
    let mut total = 0.0;
    for &(x, px) in &t[0] {
        for &(y, py) in &t[1] {
            for &(psi, pp) in &t[2] {
                for &(r, pr) in &t[3] {
                    let w = px * py * pp * pr;
                    if w <= 0.0 {
                        continue;
                    }
                    let o = match (x, y, psi, r) {
                        (Some(ix), Some(iy), Some(ip), Some(ir)) => {
                            terminal(p, ix, iy).unwrap_or(Outcome::Cell([ix, iy, ip, ir]))
                        }
                        _ => Outcome::Out,
                    };
                    total += w * outcome_score(p, values, steep, o);
                }
            }
        }
    }
    total
}

/// Pick the best of three scores in [`ACTIONS`] order with the planner's tie rule
/// ([`crate::mdp::backup::best`]): the first within `TIE_TOLERANCE` of the maximum, in the
/// order 0, -1, +1. The scores are finite ([`decide`] checks its inputs, the policy loader
/// the values).
pub fn best_action(scores: [f64; 3]) -> usize {
    crate::mdp::backup::best(scores).1
}

/// The onboard decision (paper eqs. 15-19) for a measurement, with the plan's values `V`.
pub fn decide(
    p: &Problem,
    values: &[f64],
    m: &Measured,
    rule: Rule,
) -> Result<Decision, NoDecision> {
    let finite = [m.x, m.y, m.psi_deg, m.r0_deg_s, m.wind[0], m.wind[1]];
    if finite.iter().any(|v| !v.is_finite()) {
        return Err(NoDecision::NotFinite);
    }
    let g = &p.grid;
    let (ix, iy) = xy_cell(p, m.x, m.y)?;
    let psi = heading_on_axis(&g.psi, m.psi_deg).ok_or(NoDecision::HeadingOutside)?;
    let cell = [
        ix,
        iy,
        g.psi.clamped_index(psi),
        g.rate.clamped_index(m.r0_deg_s),
    ];

    let f_d = p.wind_at(m.x, m.y);
    let df = [m.wind[0] - f_d[0], m.wind[1] - f_d[1]];
    let t = p.vehicle.period_s;
    let wind = |x: f64, y: f64| p.wind_at(x, y);
    let q = [m.x, m.y, psi, m.r0_deg_s];

    let mut scores = [0.0; 3];
    let mut predicted = [Outcome::Out; 3];
    for (i, &a) in ACTIONS.iter().enumerate() {
        let steep = Steepness::of(p, cell, a);
        let mut d = displacement(&p.vehicle, &g.rate, &wind, q, a);
        d[0] += df[0] * t; // eq. 15
        d[1] += df[1] * t; // eq. 16
                           // eqs. 17-19: the predicted point and its cell s'_e.
        predicted[i] = classify(p, q[0] + d[0], q[1] + d[1], q[2] + d[2], q[3] + d[3]);
        scores[i] = match rule {
            Rule::Paper => outcome_score(p, values, &steep, predicted[i]),
            Rule::Expected => expected_score(p, values, &steep, q, d),
        };
    }
    let i = best_action(scores);
    Ok(Decision {
        action: ACTIONS[i],
        score: scores[i],
        scores,
        predicted,
        df,
        cell,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::mission::{Rewards, SteepRule, Vehicle};
    use crate::terrain::HeightMap;

    struct Flat;
    impl HeightMap for Flat {
        fn height(&self, _: f64, _: f64) -> f64 {
            0.0
        }
    }

    /// Two x cells ([-100, 0) is the goal, [0, 100) free), one y cell, four 90° heading cells
    /// centred on 0, 90, 180, 270 (wrapping), one wide yaw-rate cell. With α = 1.8 °/s² and
    /// T = 10 s an action turns by exactly ±90°: one whole ψ cell.
    fn grid() -> Grid {
        Grid {
            x: Axis::new(-100.0, 100.0, 2),
            y: Axis::new(-100.0, 100.0, 1),
            psi: Axis::new(-45.0, 315.0, 4),
            rate: Axis::new(-20.0, 20.0, 1),
        }
    }
    const VEHICLE: Vehicle = Vehicle {
        alpha_deg_s2: 1.8,
        period_s: 10.0,
        ..Vehicle::PAPER
    };
    const REWARDS: Rewards = Rewards {
        goal: 1.0,
        out: -1.0,
        obstacle: -1.0,
        steep: -1.0,
        gamma: 0.9,
        epsilon: 1e-6,
        steep_rule: SteepRule::Paper,
    };
    const CALM: [[f64; 2]; 2] = [[0.0, 0.0]; 2];
    const FREE: [bool; 2] = [false; 2];

    fn problem() -> Problem<'static> {
        Problem::new(grid(), VEHICLE, REWARDS, &Flat, &CALM, (0, 0), &FREE).unwrap()
    }

    /// V over the free x cell by ψ cell (the goal cell's states are 0).
    fn values(by_psi: [f64; 4]) -> Vec<f64> {
        let g = grid();
        (0..g.len())
            .map(|s| {
                let c = g.cell(s);
                if c[0] == 1 {
                    by_psi[c[2]]
                } else {
                    0.0
                }
            })
            .collect()
    }

    fn at(x: f64, psi_deg: f64, wind: [f64; 2]) -> Measured {
        Measured {
            x,
            y: 0.0,
            psi_deg,
            r0_deg_s: 0.0,
            wind,
        }
    }

    #[test]
    fn paper_rule_picks_the_best_predicted_cell() {
        let p = problem();
        // a = 0 keeps ψ cell 0, a = -1 turns to 270° (cell 3), a = +1 to 90° (cell 1).
        let v = values([0.2, 0.5, 0.0, 0.7]);
        let d = decide(&p, &v, &at(50.0, 0.0, [0.0, 0.0]), Rule::Paper).unwrap();
        assert_eq!(d.action, -1);
        assert_eq!(d.predicted[1], Outcome::Cell([1, 0, 3, 0]));
        assert_eq!(d.predicted[2], Outcome::Cell([1, 0, 1, 0]));
        let expect = [0.9 * 0.2, 0.9 * 0.7, 0.9 * 0.5];
        for (s, e) in d.scores.iter().zip(expect) {
            assert!((s - e).abs() < 1e-12, "{:?}", d.scores);
        }
        assert_eq!(d.cell, [1, 0, 0, 0]);
    }

    #[test]
    fn ties_prefer_zero_then_minus_then_plus() {
        let p = problem();
        let d = decide(
            &p,
            &values([0.5, 0.5, 0.0, 0.5]),
            &at(50.0, 0.0, [0.0; 2]),
            Rule::Paper,
        );
        assert_eq!(d.unwrap().action, 0);
        let d = decide(
            &p,
            &values([0.1, 0.5, 0.0, 0.5]),
            &at(50.0, 0.0, [0.0; 2]),
            Rule::Paper,
        );
        assert_eq!(d.unwrap().action, -1);
        let d = decide(
            &p,
            &values([0.1, 0.5 + 1e-13, 0.0, 0.5]),
            &at(50.0, 0.0, [0.0; 2]),
            Rule::Paper,
        );
        assert_eq!(d.unwrap().action, -1, "within 1e-12 is a tie");
        assert_eq!(best_action([0.0, 0.1, 0.2]), 2);
    }

    #[test]
    fn measured_wind_moves_the_prediction_into_the_goal() {
        // Heading south (180°) from x = 5: 10 m of air-relative travel lands at x = -5, the
        // goal. A measured head wind of 1 m/s towards north (+x) over calm designated air adds
        // df T = +10 m (eqs. 15-16): the straight action then ends at x = 15, not the goal.
        let p = problem();
        let v = values([0.0, 0.0, 0.3, 0.0]);
        let d = decide(&p, &v, &at(5.0, 180.0, [0.0; 2]), Rule::Paper).unwrap();
        assert_eq!(d.predicted[0], Outcome::Goal);
        assert_eq!((d.action, d.score), (0, 1.0));
        let d = decide(&p, &v, &at(5.0, 180.0, [1.0, 0.0]), Rule::Paper).unwrap();
        assert_eq!(d.df, [1.0, 0.0]);
        assert_eq!(d.predicted[0], Outcome::Cell([1, 0, 2, 0]));
        assert!((d.scores[0] - 0.9 * 0.3).abs() < 1e-12);
    }

    #[test]
    fn leaving_the_area_scores_r_out() {
        // Heading north from x = 95: every action ends beyond x = 100.
        let p = problem();
        let d = decide(&p, &values([0.5; 4]), &at(95.0, 0.0, [0.0; 2]), Rule::Paper).unwrap();
        assert_eq!(d.predicted, [Outcome::Out; 3]);
        assert_eq!(d.scores, [-1.0; 3]);
        assert_eq!(d.action, 0);
    }

    #[test]
    fn expected_rule_is_the_overlap_weighted_score() {
        // From x = 50, heading 0, a = 0 moves the one-cell box [0, 100) x [-100, 100) by
        // exactly 10 m in x: [10, 110) puts 0.9 in the free cell (γ V) and 0.1 OUT (-1).
        let p = problem();
        let v = values([0.2, 0.5, 0.0, 0.7]);
        let d = decide(&p, &v, &at(50.0, 0.0, [0.0; 2]), Rule::Expected).unwrap();
        assert!(
            (d.scores[0] - (0.9 * 0.9 * 0.2 - 0.1)).abs() < 1e-12,
            "{:?}",
            d.scores
        );
        // a = ±1 turns by exactly one ψ cell; the x-y move (dx, dy) comes from the
        // displacement: inside fractions 1 - dx/100 in x and 1 - |dy|/200 in y, the rest OUT.
        for (i, a, psi_cell) in [(1, -1i8, 3), (2, 1, 1)] {
            let wind = |_: f64, _: f64| [0.0, 0.0];
            let dd = displacement(&VEHICLE, &grid().rate, &wind, [50.0, 0.0, 0.0, 0.0], a);
            assert!((dd[2].abs() - 90.0).abs() < 1e-9);
            assert!(
                dd[0] > 0.0 && dd[0] < 100.0 && dd[1].abs() < 200.0,
                "{dd:?}"
            );
            let inside = (1.0 - dd[0] / 100.0) * (1.0 - dd[1].abs() / 200.0);
            let e = inside * 0.9 * v[grid().index([1, 0, psi_cell, 0])] - (1.0 - inside);
            assert!(
                (d.scores[i] - e).abs() < 1e-12,
                "a={a}: {} vs {e}",
                d.scores[i]
            );
        }
        assert_eq!(d.action, -1);
    }

    #[test]
    fn steep_predicted_cell_is_penalised_from_the_measured_cell() {
        // A 45° ramp rising towards +y: θ differs between the source cell and a predicted
        // cell only through the heading (θ = atan(∇Zg · heading)).
        struct RampY;
        impl HeightMap for RampY {
            fn height(&self, _x: f64, y: f64) -> f64 {
                y
            }
        }
        let p = Problem::new(grid(), VEHICLE, REWARDS, &RampY, &CALM, (0, 0), &FREE).unwrap();
        // Heading 0: θ(s) = 0. Turning to 90° climbs at 45°: |Δθ| = π/4 > a_h T / g = 0.2.
        // Turning to 270° descends at 45°: also steep. Straight on: not steep.
        let d = decide(&p, &values([0.5; 4]), &at(50.0, 0.0, [0.0; 2]), Rule::Paper).unwrap();
        assert!((d.scores[0] - 0.45).abs() < 1e-12);
        assert!((d.scores[1] - (0.45 - 1.0)).abs() < 1e-12);
        assert!((d.scores[2] - (0.45 - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn the_climb_rule_penalises_the_climb_not_the_descent_as_value_iteration_does() {
        // The 45° ramp rising towards +y again. Straight on (north) keeps level; turning to
        // 90° climbs it at up to 1 m/s, far above climb_mps = 0.25; turning to 270° descends.
        struct RampY;
        impl HeightMap for RampY {
            fn height(&self, _x: f64, y: f64) -> f64 {
                y
            }
        }
        for (rule, expect) in [
            (SteepRule::Paper, [0.45, 0.45 - 1.0, 0.45 - 1.0]),
            (SteepRule::Climb, [0.45, 0.45, 0.45 - 1.0]),
            (SteepRule::Both, [0.45, 0.45 - 1.0, 0.45 - 1.0]),
        ] {
            let rewards = Rewards {
                steep_rule: rule,
                ..REWARDS
            };
            let p = Problem::new(grid(), VEHICLE, rewards, &RampY, &CALM, (0, 0), &FREE).unwrap();
            let d = decide(&p, &values([0.5; 4]), &at(50.0, 0.0, [0.0; 2]), Rule::Paper).unwrap();
            for (s, e) in d.scores.iter().zip(expect) {
                assert!((s - e).abs() < 1e-12, "{rule}: {:?}", d.scores);
            }
            // The planner's verdict of the same (cell, action), from the same function.
            let tables = crate::mdp::Tables::new(&p);
            for (ai, &a) in ACTIONS.iter().enumerate() {
                let planned = tables.analyse(d.cell, a).unwrap();
                let steep = planned
                    .outcomes
                    .iter()
                    .any(|(o, _, _)| matches!(o, crate::mdp::Outcome::Cell { steep: true, .. }));
                assert_eq!(steep, expect[ai] < 0.0, "{rule} a = {a}");
            }
        }
    }

    #[test]
    fn no_decision_outside_in_goal_or_for_nan() {
        let p = problem();
        let v = values([0.0; 4]);
        let m = |x: f64| at(x, 0.0, [0.0; 2]);
        assert_eq!(
            decide(&p, &v, &m(100.0), Rule::Paper),
            Err(NoDecision::OutsideArea)
        );
        assert_eq!(
            decide(&p, &v, &m(-50.0), Rule::Paper),
            Err(NoDecision::InGoal)
        );
        assert_eq!(
            decide(&p, &v, &m(f64::NAN), Rule::Paper),
            Err(NoDecision::NotFinite)
        );
    }

    #[test]
    fn headings_are_normalised_onto_the_axis() {
        let psi = Axis::new(90.0, 270.0, 20);
        assert_eq!(heading_on_axis(&psi, -170.0), Some(190.0));
        assert_eq!(heading_on_axis(&psi, 180.0), Some(180.0));
        assert_eq!(heading_on_axis(&psi, 0.0), None);
        assert_eq!(heading_on_axis(&psi, 270.0), None);
        let full = Axis::new(-45.0, 315.0, 4);
        assert_eq!(heading_on_axis(&full, 350.0), Some(-10.0));
    }
}
