//! The decision problem a flight of a policy decides on: the mission's grid, vehicle, rewards,
//! terrain and goal with the policy's designated wind (its vertical part included, when it
//! carries one) and obstacle cells (what it was planned with), checked to fit. The one builder for every flight: the daemon (`daemon::run`), the
//! eval worker (`leeway_sitl::batch`) and the tests that re-decide a flight's decisions.

use super::Policy;
use crate::mdp::problem::{Problem, ProblemError};
use crate::mission::Mission;

/// Why a policy cannot be flown over a mission.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{0}")]
    Problem(#[from] ProblemError),
    #[error("the policy has {found} values, the mission's grid {expected} states")]
    Values { found: usize, expected: usize },
}

impl Policy {
    /// The decision problem of flying this policy over `mission`.
    pub fn problem<'a>(&'a self, mission: &'a Mission) -> Result<Problem<'a>, FitError> {
        let problem = Problem::new(
            mission.grid,
            mission.vehicle,
            mission.rewards,
            &mission.terrain,
            &self.wind,
            mission.goal_cell(),
            &self.blocked,
        )?;
        let problem = if self.vertical.is_empty() {
            problem
        } else {
            problem.with_vertical_wind(&self.vertical)?
        };
        if self.values.len() != problem.grid.len() {
            return Err(FitError::Values {
                found: self.values.len(),
                expected: problem.grid.len(),
            });
        }
        Ok(problem)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mdp::solve::{Solution, SolverSettings, Termination};
    use crate::mdp::MissionTables;

    /// A policy "planned" for the paper mission with zero values (the builder only checks
    /// the shapes): its own designated wind and obstacle cells, `n` values.
    fn policy(m: &Mission, tables: &MissionTables, n: usize) -> Policy {
        let p = Problem::from_mission(m, tables).unwrap();
        let solution = Solution {
            values: vec![0.0; n],
            actions: vec![0; n],
            sweeps: 0,
            residual: 0.0,
            termination: Termination::Converged,
            sweep_time: std::time::Duration::ZERO,
        };
        Policy::new(
            &p,
            m.canonical_digest(),
            None,
            SolverSettings::new(1e-6),
            solution,
        )
    }

    #[test]
    fn the_problem_carries_the_policys_wind_and_obstacles_and_checks_the_values() {
        let m = crate::mission::load(std::path::Path::new("mission/paper-hills.toml")).unwrap();
        let mut tables = MissionTables::new(&m, Some(&"terrain:0.4".parse().unwrap())).unwrap();
        tables.blocked[7] = true;
        let n = m.grid.len();
        let pol = policy(&m, &tables, n);
        let p = pol.problem(&m).unwrap();
        assert_eq!(p.wind, &pol.wind[..]);
        assert_eq!(p.blocked_xy, &pol.blocked[..]);
        assert!(p.blocked_xy[7]);
        assert_eq!(p.goal_xy, m.goal_cell());
        assert_eq!(
            policy(&m, &tables, n - 1).problem(&m).err(),
            Some(FitError::Values {
                found: n - 1,
                expected: n
            })
        );
        let mut short = pol.clone();
        short.wind.pop();
        assert!(matches!(short.problem(&m), Err(FitError::Problem(_))));
    }

    /// A flow policy's file carries the vertical wind the plan's climb check read, so the
    /// flight's decisions (the daemon's, the eval's) judge the same sinking air.
    #[test]
    fn a_flow_policy_flies_with_the_vertical_wind_it_was_planned_with() {
        let m = crate::mission::load(std::path::Path::new("mission/paper-hills.toml")).unwrap();
        let tables = MissionTables::new(&m, Some(&"flow:0.4".parse().unwrap())).unwrap();
        let planned = Problem::from_mission(&m, &tables).unwrap();
        let pol = policy(&m, &tables, m.grid.len());
        let read = crate::policy::from_bytes(&pol.to_bytes(), None).unwrap();
        let flown = read.problem(&m).unwrap();
        let mut sinking = 0;
        for ix in 0..m.grid.x.n {
            for iy in 0..m.grid.y.n {
                let (x, y) = (m.grid.x.centre(ix), m.grid.y.centre(iy));
                let w = planned.vertical_wind_at(x, y);
                assert_eq!(flown.vertical_wind_at(x, y), w, "({ix}, {iy})");
                sinking += usize::from(w < 0.0);
            }
        }
        assert!(sinking > 20, "{sinking} sinking cells");
    }
}
