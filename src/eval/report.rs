//! What an evaluation flew: each case with its flight, and the run's figures.

use super::job::Flown;
use super::matrix::Case;
use std::path::PathBuf;

/// One flown case.
#[derive(Debug, Clone, PartialEq)]
pub struct FlownCase {
    pub case: Case,
    pub flown: Flown,
}

/// What an evaluation did.
#[derive(Debug, Clone)]
pub struct EvalReport {
    pub flights: Vec<FlownCase>,
    pub rows: Vec<crate::eval::table::Row>,
    /// Wall time of the flying (not the planning), s.
    pub fly_wall_s: f64,
    pub workers: usize,
    /// The files written, in the output directory.
    pub files: Vec<PathBuf>,
}

impl EvalReport {
    /// Simulated flights per minute of wall time.
    pub fn flights_per_minute(&self) -> f64 {
        self.flights.len() as f64 / self.fly_wall_s.max(1e-9) * 60.0
    }
}
