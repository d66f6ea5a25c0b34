//! PURE: the policy in memory: its metadata (grid, parameters, convergence, digest), the
//! designated wind per x-y cell, the obstacle mask, `V` and the actions; what the onboard pilot
//! reads. The bytes of its file are [`super::format`]'s; reading and writing it,
//! [`super::file`]'s.

use crate::grid::{Cell, Grid};
use crate::mdp::problem::wind_at;
use crate::mdp::solve::{Solution, SolverSettings};
use crate::mdp::Problem;
use crate::mission::{Rewards, Vehicle};
use crate::wind::WindRule;

/// The policy file format version this build writes ([`super::format`] documents each).
pub const VERSION: u32 = 4;

/// Everything in a policy file but the per-cell and per-state tables.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyMeta {
    /// The format version the policy was read in ([`VERSION`] for one made here; an
    /// older one was read with the defaults it was planned with, see [`format`]).
    pub format_version: u32,
    /// SHA-256 of the canonical mission the policy was planned for.
    pub mission_digest: [u8; 32],
    pub grid: Grid,
    pub vehicle: Vehicle,
    pub rewards: Rewards,
    /// The designation rule of the wind field; `None` when the field was given directly.
    pub wind_rule: Option<WindRule>,
    pub solver: SolverSettings,
    pub sweeps: u32,
    /// `max |ΔV|` of the last sweep.
    pub residual: f64,
    pub goal_xy: (usize, usize),
}

/// A solved policy: values and actions per state, and what the pilot needs to use them.
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    pub meta: PolicyMeta,
    /// Designated wind `[fx, fy]` per x-y cell (the pilot's `f_designated`).
    pub wind: Vec<[f64; 2]>,
    /// Its vertical part `w` (m/s, up) per x-y cell, same layout, as the plan's climb check
    /// read it; empty for a horizontal wind (the paper's rules, and every policy read from a
    /// file older than version 3).
    pub vertical: Vec<f64>,
    /// Obstacle x-y cells.
    pub blocked: Vec<bool>,
    /// `V(s)`, state-index order.
    pub values: Vec<f64>,
    /// Action -1, 0, +1, state-index order.
    pub actions: Vec<i8>,
}

impl Policy {
    /// Assemble a policy from a solved problem.
    pub fn new(
        problem: &Problem,
        mission_digest: [u8; 32],
        wind_rule: Option<WindRule>,
        solver: SolverSettings,
        solution: Solution,
    ) -> Self {
        Policy {
            meta: PolicyMeta {
                format_version: VERSION,
                mission_digest,
                grid: problem.grid,
                vehicle: problem.vehicle,
                rewards: problem.rewards,
                wind_rule,
                solver,
                sweeps: solution.sweeps,
                residual: solution.residual,
                goal_xy: problem.goal_xy,
            },
            wind: problem.wind.to_vec(),
            vertical: problem.vertical.map(<[f64]>::to_vec).unwrap_or_default(),
            blocked: problem.blocked_xy.to_vec(),
            values: solution.values,
            actions: solution.actions,
        }
    }

    pub fn grid(&self) -> &Grid {
        &self.meta.grid
    }

    /// The designated wind per x-y cell, layout `grid.xy_index(ix, iy)`.
    pub fn wind(&self) -> &[[f64; 2]] {
        &self.wind
    }

    /// The designated wind at a point (its cell's; outside the area, the nearest cell's).
    pub fn wind_at(&self, x: f64, y: f64) -> [f64; 2] {
        wind_at(&self.meta.grid, &self.wind, x, y)
    }

    /// Whether the policy was planned with a vertical wind it does not carry: a flow policy
    /// read from a version-2 file (see [`format`]), flown with `w = 0`.
    pub fn lost_its_vertical_wind(&self) -> bool {
        self.vertical.is_empty()
            && self.meta.format_version < 3
            && matches!(self.meta.wind_rule, Some(WindRule::Flow { .. }))
    }

    /// `V` of a state (0 for goal and obstacle states).
    pub fn value(&self, cell: Cell) -> f64 {
        self.values[self.meta.grid.index(cell)]
    }

    /// The planned action of a state (0 for goal and obstacle states).
    pub fn action(&self, cell: Cell) -> i8 {
        self.actions[self.meta.grid.index(cell)]
    }

    /// Whether an x-y cell is the goal.
    pub fn is_goal(&self, ix: usize, iy: usize) -> bool {
        (ix, iy) == self.meta.goal_xy
    }

    /// Whether an x-y cell is an obstacle.
    pub fn is_blocked(&self, ix: usize, iy: usize) -> bool {
        self.blocked[self.meta.grid.xy_index(ix, iy)]
    }
}

/// An action as people write it: `-1`, `0`, `+1`.
pub fn action_name(a: i8) -> &'static str {
    match a {
        -1 => "-1",
        0 => "0",
        1 => "+1",
        _ => "?",
    }
}

/// Lower-case hex of a digest.
pub fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}
