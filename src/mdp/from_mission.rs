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
}
