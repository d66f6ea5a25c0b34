//! What planning a mission will cost, checked before it starts: `leeway check` prints it,
//! `leeway plan` and the daemon's start refuse a mission over the budget.

use crate::mdp::SolverSettings;
use crate::mission::budget::{Budget, Plan};
use crate::mission::{Mission, MissionError};
use crate::wind::gridded::PlanningWind;
use crate::wind::WindRule;
use std::path::Path;

/// The resource budget of planning `m` (read from `path`) under `wind` with `settings`
/// ([`crate::mission::budget`]), or the refusal when it needs more than `max_memory` bytes
/// or more steps than a plan may take: `check` prints the one, `plan` runs only after it.
/// A field file costs the planner what a uniform wind does (a given per-cell wind: no rule's
/// samples or mesh).
pub fn budget(
    m: &Mission,
    path: &Path,
    wind: Option<&PlanningWind>,
    settings: &SolverSettings,
    max_memory: u64,
) -> Result<Budget, MissionError> {
    let per_cell = WindRule::Uniform {
        speed: 0.0,
        towards_deg: 0.0,
    };
    let rule = match wind.map(|w| w.rule()) {
        None => match m.planning_wind() {
            PlanningWind::Rule(_) => None,
            PlanningWind::Field(_) => Some(&per_cell),
        },
        Some(Some(rule)) => Some(rule),
        Some(None) => Some(&per_cell),
    };
    let b = Budget::of_mission(m, rule, settings);
    b.check(max_memory, Some(&Plan::of(m, rule, settings)))
        .map_err(|r| MissionError::Budget {
            path: path.to_path_buf(),
            refusal: Box::new(r),
        })?;
    Ok(b)
}
