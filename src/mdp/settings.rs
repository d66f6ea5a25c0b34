//! The solver's settings (scheme, ε, sweep limit) and its stop rule: value iteration stops
//! once a sweep's residual `max |ΔV|` is below ε, or gives up at the sweep limit.

use serde::{Deserialize, Serialize};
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

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    /// Stop when `max |ΔV| < epsilon` over a sweep.
    pub epsilon: f64,
    /// Give up after this many sweeps.
    pub max_sweeps: u32,
    pub scheme: Scheme,
}

/// The sweep limit unless one is given (`leeway plan --max-sweeps`): generous, a paper-sized
/// grid converges in tens of sweeps.
pub const DEFAULT_MAX_SWEEPS: u32 = 100_000;

impl SolverSettings {
    /// The default scheme with the mission's ε and [`DEFAULT_MAX_SWEEPS`].
    pub fn new(epsilon: f64) -> Self {
        SolverSettings {
            epsilon,
            max_sweeps: DEFAULT_MAX_SWEEPS,
            scheme: Scheme::default(),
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
