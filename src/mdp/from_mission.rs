//! The glue from a validated [`Mission`] to the plain-data [`Problem`] the MDP plans.
//!
//! A `Problem` borrows its tables, so the owned ones (the designated wind per x-y cell and the
//! obstacle mask) live in [`MissionTables`], made once per planning wind.

use super::problem::{Problem, ProblemError};
use crate::mission::Mission;
use crate::wind::WindRule;

/// The per-x-y-cell tables of a mission under one planning wind.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionTables {
    /// The designation rule the wind was made with.
    pub wind_rule: WindRule,
    /// Designated wind `[fx, fy]` per x-y cell, layout `grid.xy_index(ix, iy)`.
    pub wind: Vec<[f64; 2]>,
    /// Obstacle x-y cells, same layout.
    pub blocked: Vec<bool>,
}

impl MissionTables {
    /// The tables of `mission` with the planning wind `rule` (the mission's own when `None`).
    pub fn new(mission: &Mission, rule: Option<&WindRule>) -> Self {
        let wind_rule = *rule.unwrap_or(&mission.wind);
        MissionTables {
            wind_rule,
            wind: mission.designated_wind(Some(&wind_rule)).cells().to_vec(),
            blocked: mission.obstacle_cells(),
        }
    }
}

impl<'a> Problem<'a> {
    /// The planning problem of a mission with its tables.
    pub fn from_mission(
        mission: &'a Mission,
        tables: &'a MissionTables,
    ) -> Result<Self, ProblemError> {
        Problem::new(
            mission.grid,
            mission.vehicle,
            mission.rewards,
            &mission.terrain,
            &tables.wind,
            mission.goal_cell(),
            &tables.blocked,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn paper_mission_becomes_a_problem_with_its_calm_cells() {
        let m = crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
        let t = MissionTables::new(&m, None);
        let p = Problem::from_mission(&m, &t).unwrap();
        assert_eq!(p.grid.len(), 56_000);
        assert_eq!(p.goal_xy, (0, 9));
        assert_eq!(t.wind.iter().filter(|f| **f == [0.0, 0.0]).count(), 88);
        let u = MissionTables::new(&m, Some(&"uniform:0.2".parse().unwrap()));
        assert!(u
            .wind
            .iter()
            .all(|f| (f[0] - 0.2).abs() < 1e-12 && f[1].abs() < 1e-12));
    }
}
