//! The glue from a validated [`Mission`] to the plain-data [`Problem`] the MDP plans.
//!
//! A `Problem` borrows its tables, so the owned ones (the designated wind per x-y cell and the
//! obstacle mask) live in [`MissionTables`], made once per planning wind.

use super::problem::{Problem, ProblemError};
use crate::mission::Mission;
use crate::wind::{FlowError, WindRule};

/// The per-x-y-cell tables of a mission under one planning wind.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionTables {
    /// The designation rule the wind was made with.
    pub wind_rule: WindRule,
    /// Designated wind `[fx, fy]` per x-y cell, layout `grid.xy_index(ix, iy)`.
    pub wind: Vec<[f64; 2]>,
    /// Its vertical part `w` (m/s, up) per x-y cell, same layout; empty for a horizontal
    /// wind (the paper's rules).
    pub vertical: Vec<f64>,
    /// Obstacle x-y cells, same layout.
    pub blocked: Vec<bool>,
}

impl MissionTables {
    /// The tables of `mission` with the planning wind `rule` (the mission's own when `None`).
    /// Only a `flow` rule can fail ([`FlowError`]).
    pub fn new(mission: &Mission, rule: Option<&WindRule>) -> Result<Self, FlowError> {
        let wind_rule = *rule.unwrap_or(&mission.wind);
        let field = mission.designated_wind(Some(&wind_rule))?;
        let vertical = if matches!(wind_rule, WindRule::Flow { .. }) {
            field.vertical().to_vec()
        } else {
            Vec::new()
        };
        Ok(MissionTables {
            wind_rule,
            wind: field.cells().to_vec(),
            vertical,
            blocked: mission.obstacle_cells(),
        })
    }
}

impl<'a> Problem<'a> {
    /// The planning problem of a mission with its tables.
    pub fn from_mission(
        mission: &'a Mission,
        tables: &'a MissionTables,
    ) -> Result<Self, ProblemError> {
        let p = Problem::new(
            mission.grid,
            mission.vehicle,
            mission.rewards,
            &mission.terrain,
            &tables.wind,
            mission.goal_cell(),
            &tables.blocked,
        )?;
        if tables.vertical.is_empty() {
            Ok(p)
        } else {
            p.with_vertical_wind(&tables.vertical)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn paper_mission_becomes_a_problem_with_its_calm_cells() {
        let m = crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
        let t = MissionTables::new(&m, None).unwrap();
        let p = Problem::from_mission(&m, &t).unwrap();
        assert_eq!(p.grid.len(), 56_000);
        assert_eq!(p.goal_xy, (0, 9));
        assert_eq!(t.wind.iter().filter(|f| **f == [0.0, 0.0]).count(), 88);
        let u = MissionTables::new(&m, Some(&"uniform:0.2".parse().unwrap())).unwrap();
        assert!(u
            .wind
            .iter()
            .all(|f| (f[0] - 0.2).abs() < 1e-12 && f[1].abs() < 1e-12));
    }

    /// The flow rule's sinking air reaches the climb check: the same actions ask more climb
    /// where the air sinks, never less.
    #[test]
    fn a_flow_wind_carries_its_vertical_part_into_the_climb_check() {
        use crate::mdp::climb_demand::demand;
        let m = crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
        let t = MissionTables::new(&m, Some(&"flow:0.4".parse().unwrap())).unwrap();
        assert_eq!(t.vertical.len(), 400);
        let with = Problem::from_mission(&m, &t).unwrap();
        let level = MissionTables {
            vertical: Vec::new(),
            ..t.clone()
        };
        let without = Problem::from_mission(&m, &level).unwrap();
        let (mut more, mut sinking) = (0, 0);
        for ix in 0..20 {
            for iy in 0..20 {
                let (x, y) = (m.grid.x.centre(ix), m.grid.y.centre(iy));
                if with.vertical_wind_at(x, y) < 0.0 {
                    sinking += 1;
                }
                let c = [ix, iy, 10, 3];
                let (a, b) = (demand(&with, c, 0), demand(&without, c, 0));
                assert!(a >= b - 1e-12, "({ix}, {iy}): {a} < {b}");
                if a > b + 1e-6 {
                    more += 1;
                }
            }
        }
        assert!(sinking > 20, "{sinking} sinking cells");
        assert!(more > 20, "{more} cells ask more climb");
        // The paper's rules stay horizontal.
        let u = MissionTables::new(&m, None).unwrap();
        assert!(u.vertical.is_empty());
        assert_eq!(
            Problem::from_mission(&m, &u)
                .unwrap()
                .vertical_wind_at(0.0, 0.0),
            0.0
        );
    }
}
