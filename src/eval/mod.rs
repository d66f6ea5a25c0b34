//! The pure parts of `leeway eval` (the paper's experiment): the job/reply contract
//! with the flight workers ([`job`]), the scenario matrix and its seeds ([`matrix`]), and the
//! aggregation of flights into the Markdown and CSV table ([`table`]). The command itself
//! (planning, worker processes, files, plots) is [`crate::cli::eval`].

pub mod job;
pub mod matrix;
pub mod table;
