//! Replanning in flight: a new destination and/or a new free-stream wind for the mission being
//! flown, solved into a new [`Policy`].
//!
//! - [`replan`] (PURE: plain data in, plain data out, no clock but the one it reports): the
//!   core. The daemon's mission upload and `MAV_CMD_DO_REPOSITION` call it with a
//!   destination; wind learning calls it with a free stream. Both go through one
//!   [`ReplanRequest`].
//! - [`validate_destination`] (PURE): the checks a destination must pass before any planning
//!   (inside the area, clear of every obstacle and of every obstacle cell of the plan).
//! - [`reach`] (PURE): whether a new destination's plan can fly the vehicle there from where
//!   it is (its value there, its nominal path), judged before the plan is kept.
//! - [`pending`] (PURE): the plan solved but not yet flown, and when it is switched in (a
//!   destination's at once, a wind replan's at the next decision).
//! - [`worker`]: the thread that runs [`replan`] off the control loop.
//!
//! The daemon's `daemon::replanning` only wires these to its links: the mission protocol and
//! `MAV_CMD_DO_REPOSITION` that ask, the acknowledgements and texts that answer, the policy
//! files it keeps.
//!
//! What is kept from the plan being flown: the grid, vehicle, rewards and terrain (the
//! mission's), the obstacle cells and the solver settings (the policy's), and, unless the
//! request names a new free stream, the policy's designated wind table as it is. A new free
//! stream is designated with the policy's own rule kind (`uniform`, `terrain` or `flow`), so a
//! learned wind changes the speed and direction, never the designation rule. A policy planned
//! on a given per-cell field (`field:FILE`, a CFD run: no rule recorded) keeps its field: the
//! field is the flow of the site for its own inflow, a free stream learned from the vehicle's
//! drift at one place cannot turn its directions, and scaling it by a speed ratio would claim
//! a linearity the lee's separation does not have. The replan then plans the same wind again.
//!
//! The new policy's mission digest is that of the mission *with the new destination*
//! ([`Replanned::mission`]): the policy file stays honest about what it was planned for, and
//! the daemon's resume record (`daemon::resume`) says which destination to put back.

pub mod pending;
pub mod reach;
pub mod worker;

use crate::link::telemetry::VehicleState;
use crate::mdp::model::Rebuilt;
use crate::mdp::solve::Termination;
use crate::mdp::{Model, Problem, ProblemError};
use crate::mission::Mission;
use crate::policy::Policy;
use crate::wind::{designate, WindRule};
use std::time::{Duration, Instant};

/// A free-stream wind: speed and the direction the air moves towards (degrees from north
/// towards east, as in [`WindRule`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeStream {
    pub speed: f64,
    pub towards_deg: f64,
}

/// A state to report the new value at: position (m), heading (°), yaw rate (°/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatePoint {
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
    pub rate_deg_s: f64,
}

impl StatePoint {
    /// The vehicle's state as the policy reads it (the heading in 0..360°, no yaw rate read
    /// as 0); `None` before its position and yaw are known.
    pub fn of(st: &VehicleState) -> Option<StatePoint> {
        let ([x, y, _], yaw) = (st.position_ned?, st.yaw_rad?);
        Some(StatePoint {
            x,
            y,
            heading_deg: yaw.to_degrees().rem_euclid(360.0),
            rate_deg_s: st.yaw_rate_rad_s.unwrap_or(0.0).to_degrees(),
        })
    }
}

/// What to change. Both fields `None` replans the same problem (the same policy again).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReplanRequest {
    /// A new destination `[x, y]` in the mission's local frame (m).
    pub destination: Option<[f64; 2]>,
    /// A new free-stream wind, designated with the plan's own rule kind.
    pub wind: Option<FreeStream>,
    /// Where to read the new policy's value (the vehicle's state), if anywhere.
    pub value_at: Option<StatePoint>,
}

/// A replan's result.
#[derive(Debug, Clone)]
pub struct Replanned {
    /// The mission with the new destination (the old one when the request kept it): what the
    /// new policy is flown over and what its digest is of.
    pub mission: Mission,
    pub policy: Policy,
    pub sweeps: u32,
    /// Wall time of the whole replan: tables, model, sweeps, policy assembly.
    pub elapsed: Duration,
    /// `V` at [`ReplanRequest::value_at`]; `None` when not asked or outside the grid.
    pub value_at: Option<f64>,
    /// Whether the model was made from the previous replan's ([`replan_reusing`]).
    pub rebuilt: Rebuilt,
}

/// Why a request was refused (each says why in words short enough for a `STATUSTEXT`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplanError {
    #[error("({x:.1}, {y:.1}) is outside the area")]
    Outside { x: f64, y: f64 },
    #[error("({x:.1}, {y:.1}) is in obstacle {index}")]
    InObstacle { x: f64, y: f64, index: usize },
    #[error("({x:.1}, {y:.1}) is in an obstacle cell")]
    InObstacleCell { x: f64, y: f64 },
    #[error("({x}, {y}) is not a finite point")]
    NotFinite { x: f64, y: f64 },
    #[error("wind {speed} m/s towards {towards_deg} deg is not a finite speed >= 0")]
    BadWind { speed: f64, towards_deg: f64 },
    #[error("no state can reach that goal")]
    Unreachable,
    #[error("replan did not converge in {sweeps} sweeps")]
    NotConverged { sweeps: u32 },
    #[error("replan: {0}")]
    Problem(#[from] ProblemError),
    #[error("replan: {0}")]
    Flow(#[from] crate::wind::FlowError),
    #[error("the policy does not fit the mission: {0}")]
    Fit(#[from] crate::policy::FitError),
    #[error("replan failed: {0}")]
    Failed(String),
    /// The new plan's own judgement of the destination ([`reach`]).
    #[error("{0}")]
    Judged(String),
}

/// PURE: whether `p` can be a destination of `policy` flown over `mission`: finite, inside the
/// area, outside every obstacle, and not in an x-y cell the policy treats as an obstacle
/// (absorbing: a goal there could never be reached).
pub fn validate_destination(
    mission: &Mission,
    policy: &Policy,
    p: [f64; 2],
) -> Result<(), ReplanError> {
    let [x, y] = p;
    if !(x.is_finite() && y.is_finite()) {
        return Err(ReplanError::NotFinite { x, y });
    }
    let g = &mission.grid;
    let (Some(ix), Some(iy)) = (g.x.index_of(x), g.y.index_of(y)) else {
        return Err(ReplanError::Outside { x, y });
    };
    if let Some(index) = mission.obstacles.iter().position(|o| o.contains(x, y)) {
        return Err(ReplanError::InObstacle { x, y, index });
    }
    if policy
        .blocked
        .get(g.xy_index(ix, iy))
        .copied()
        .unwrap_or(true)
    {
        return Err(ReplanError::InObstacleCell { x, y });
    }
    Ok(())
}

/// PURE: solve the mission being flown (`mission` with `current`, the policy flown now) again
/// with what `request` changes, from `V = 0`, with the policy's own solver settings.
///
/// The rayon pool the caller runs this on is the one the solver uses (the [`worker`] gives it
/// a pool of its own, so the control loop keeps its core). Refusals: the destination checks
/// of [`validate_destination`], a bad wind, a solve that does not converge, and a goal no
/// state can reach (every value `<= 0`: every route ends outside, in an obstacle or on a
/// steep cell first).
///
/// The signature is stable: wind learning ([`crate::wind::learning`]) builds on it.
pub fn replan(
    mission: &Mission,
    current: &Policy,
    request: &ReplanRequest,
) -> Result<Replanned, ReplanError> {
    replan_reusing(mission, current, request, &mut None)
}

/// [`replan`], making the model from `model` (the model of an earlier replan, if any) where
/// only the goal moved ([`Model::build_reusing`]: bitwise the model a fresh build makes, so
/// the same policy, in a fraction of the time), and leaving this replan's model there for the
/// next. The model build is most of a small grid's replan: on the paper grid the moves of a
/// few dozen of its 400 x-y cells change with the destination.
pub fn replan_reusing(
    mission: &Mission,
    current: &Policy,
    request: &ReplanRequest,
    model: &mut Option<Model>,
) -> Result<Replanned, ReplanError> {
    let t0 = Instant::now();
    let mut m = mission.clone();
    if let Some(d) = request.destination {
        validate_destination(mission, current, d)?;
        m.destination = d;
    }
    if let Some(f) = request.wind {
        if !(f.speed.is_finite() && f.speed >= 0.0 && f.towards_deg.is_finite()) {
            return Err(ReplanError::BadWind {
                speed: f.speed,
                towards_deg: f.towards_deg,
            });
        }
    }
    let ReplanWind {
        rule: wind_rule,
        cells: wind,
        vertical,
    } = replan_wind(&m, current, request.wind)?;
    let problem = Problem::new(
        m.grid,
        m.vehicle,
        m.rewards,
        &m.terrain,
        &wind,
        m.goal_cell(),
        &current.blocked,
    )?;
    let problem = if vertical.is_empty() {
        problem
    } else {
        problem.with_vertical_wind(&vertical)?
    };
    let settings = current.meta.solver;
    let (built, rebuilt) = match model.take() {
        Some(previous) => Model::build_reusing(&problem, &previous),
        None => (Model::build(&problem), Rebuilt::Fresh),
    };
    // The policy's own solver, its values' number type and sweep order included.
    let solution = crate::mdp::solve::solve(&built, settings);
    *model = Some(built);
    if solution.termination == Termination::MaxSweeps {
        return Err(ReplanError::NotConverged {
            sweeps: solution.sweeps,
        });
    }
    if !solution.values.iter().any(|&v| v > 0.0) {
        return Err(ReplanError::Unreachable);
    }
    let sweeps = solution.sweeps;
    let policy = Policy::new(
        &problem,
        m.canonical_digest(),
        wind_rule,
        settings,
        solution,
    );
    let value_at = request.value_at.and_then(|s| value_at(&policy, s));
    Ok(Replanned {
        mission: m,
        policy,
        sweeps,
        elapsed: t0.elapsed(),
        value_at,
        rebuilt,
    })
}

/// The wind a replan plans on: for a new destination alone, the wind the policy holds, its
/// vertical part included; for a learned free stream, both re-designated with the policy's
/// rule. A policy of a given field (no rule) keeps its field (module doc).
fn replan_wind(
    m: &Mission,
    current: &Policy,
    free_stream: Option<FreeStream>,
) -> Result<ReplanWind, ReplanError> {
    let (rule, cells, vertical) = match (free_stream, current.meta.wind_rule) {
        (Some(f), Some(rule)) => {
            let rule = with_free_stream(rule, f);
            let field = designate(&rule, &m.grid, &m.terrain, &m.flow_settings())?;
            let vertical = if matches!(rule, WindRule::Flow { .. }) {
                field.vertical().to_vec()
            } else {
                Vec::new()
            };
            (Some(rule), field.cells().to_vec(), vertical)
        }
        (None, _) | (Some(_), None) => (
            current.meta.wind_rule,
            current.wind.clone(),
            current.vertical.clone(),
        ),
    };
    Ok(ReplanWind {
        rule,
        cells,
        vertical,
    })
}

/// What [`replan_wind`] gives: the rule recorded in the new policy (none for a field), the
/// horizontal wind per x-y cell and the vertical one (empty when the wind has none).
struct ReplanWind {
    rule: Option<WindRule>,
    cells: Vec<[f64; 2]>,
    vertical: Vec<f64>,
}

/// `V` of the policy at a state; `None` outside the grid.
pub fn value_at(policy: &Policy, s: StatePoint) -> Option<f64> {
    policy
        .grid()
        .locate(s.x, s.y, s.heading_deg, s.rate_deg_s)
        .map(|c| policy.value(c))
}

/// `rule`'s kind with the free stream `f`.
pub fn with_free_stream(rule: WindRule, f: FreeStream) -> WindRule {
    rule.with_free_stream(f.speed, f.towards_deg)
}

#[cfg(test)]
mod tests;
