//! The solver's settings (scheme, ε, sweep limit, the number type of the values and the
//! order of a Gauss-Seidel sweep) and its stop rule: value iteration stops once a sweep's
//! residual `max |ΔV|` is below ε, or gives up at the sweep limit.

use super::values::Values;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use std::time::Duration;

/// The update scheme of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scheme {
    Jacobi,
    /// Separable, red-black block Gauss-Seidel with at most `blocks` blocks of x rows (fewer
    /// when the moves are long: a block is at least [`Model::reach_rows`] tall).
    GaussSeidel {
        blocks: u32,
    },
}

impl Default for Scheme {
    /// Gauss-Seidel in up to 4 blocks: two per phase keep two cores busy; more blocks mean
    /// more sweeps (values cross one block boundary per phase).
    fn default() -> Self {
        Scheme::GaussSeidel { blocks: 4 }
    }
}

/// The order in which a Gauss-Seidel sweep visits the x-y cells of a block (and the colour
/// it starts with). Every order converges to the same fixed point (within the stop rule's
/// `ε γ / (1 - γ)`); they differ in how far new values travel in one sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SweepOrder {
    /// Rows and cells in index order, then in reverse order on the next sweep (the default,
    /// and the order of every plan made before the choice existed).
    #[default]
    Alternating,
    /// Outward from the goal's cell on both axes, every sweep, the goal's block's colour
    /// first: a state's successors on the way to the goal are mostly nearer the goal, so
    /// they are backed up before it in the same sweep, in all four quadrants at once.
    FromGoal,
}

impl fmt::Display for SweepOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SweepOrder::Alternating => "alternating",
            SweepOrder::FromGoal => "from-goal",
        })
    }
}

/// A sweep order that is neither `alternating` nor `from-goal`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("sweep: expected \"alternating\" or \"from-goal\", got {0:?}")]
pub struct SweepOrderError(pub String);

impl FromStr for SweepOrder {
    type Err = SweepOrderError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "alternating" => Ok(SweepOrder::Alternating),
            "from-goal" => Ok(SweepOrder::FromGoal),
            other => Err(SweepOrderError(other.to_string())),
        }
    }
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    /// Stop when `max |ΔV| < epsilon` over a sweep.
    pub epsilon: f64,
    /// Give up after this many sweeps.
    pub max_sweeps: u32,
    pub scheme: Scheme,
    /// The number type the values are stored in ([`super::values`]).
    #[serde(default)]
    pub values: Values,
    /// The order of a Gauss-Seidel sweep (Jacobi sweeps have none: every state reads the
    /// previous sweep's values).
    #[serde(default)]
    pub order: SweepOrder,
}

/// The sweep limit unless one is given (`leeway plan --max-sweeps`): generous, a paper-sized
/// grid converges in tens of sweeps.
pub const DEFAULT_MAX_SWEEPS: u32 = 100_000;

impl SolverSettings {
    /// The default scheme, `f64` values and the alternating order, with the mission's ε
    /// and [`DEFAULT_MAX_SWEEPS`].
    pub fn new(epsilon: f64) -> Self {
        SolverSettings {
            epsilon,
            max_sweeps: DEFAULT_MAX_SWEEPS,
            scheme: Scheme::default(),
            values: Values::default(),
            order: SweepOrder::default(),
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    Converged,
    MaxSweeps,
}

/// Where a solve stands after a sweep.
#[derive(Debug, Clone, Copy)]
pub(super) struct Progress {
    pub sweeps: u32,
    pub residual: f64,
    pub sweep_time: Duration,
}

/// `Some` once `residual` is below ε or `sweeps` reaches the limit.
pub(super) fn terminate(
    settings: &SolverSettings,
    sweeps: u32,
    residual: f64,
) -> Option<Termination> {
    if residual < settings.epsilon {
        Some(Termination::Converged)
    } else if sweeps >= settings.max_sweeps {
        Some(Termination::MaxSweeps)
    } else {
        None
    }
}
