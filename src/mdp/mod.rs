//! PURE: the Markov decision process of the paper, section III.
//!
//! Data flow: a [`Problem`] (plain data) → [`Model::build`] (per-(state, action) tables) →
//! [`solve::ValueIteration`] → [`solve::Solution`] (values, actions).
//! - [`displacement`]: the displacement of one action, paper eqs. 6-10.
//! - [`transition`]: per-axis overlap fractions, paper eq. 11.
//! - [`reward`]: goal, OUT, obstacle and steepness rewards, paper eqs. 12-13;
//!   [`climb_demand`]: the climb check, the other steepness test (`steep_rule`).
//! - [`model`]: the tables of the whole MDP, and the analysis of one (state, action);
//!   [`move_table`]: its moves and rewards, each distinct x-y cell's worth stored once.
//! - [`layout`]: the solver's padded value array; [`stencil`]: the ψ-ψ̇ mixing a sweep applies.
//! - [`solve`]: value iteration (the driver); [`backup`]: its kernel (a state's backup, the
//!   tie rule); [`settings`]: its settings and stop rule; [`gauss_seidel`]: its in-place
//!   scheme, [`sweep_order`] the order its sweeps visit the cells in; [`team`]: the threads
//!   that scheme runs on; [`values`]: the number type it stores values in.

pub mod backup;
pub mod climb_demand;
pub mod displacement;
pub mod from_mission;
pub mod gauss_seidel;
pub mod layout;
pub mod model;
pub mod move_table;
pub mod problem;
pub mod reward;
pub mod settings;
pub mod solve;
pub mod stencil;
pub mod sweep_order;
pub mod team;
pub mod transition;
pub mod values;

pub use displacement::{displacement, ACTIONS};
pub use from_mission::MissionTables;
pub use model::{Analysis, Model, Outcome, Tables};
pub use problem::{Problem, ProblemError};
pub use solve::{solve, Scheme, Solution, SolverSettings, Termination, ValueIteration};

#[cfg(test)]
mod tests;
