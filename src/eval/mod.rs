//! The pure parts of `leeway eval` (the paper's experiment): the job/reply contract
//! with the flight workers ([`job`]), the scenario matrix and its seeds ([`matrix`]), the
//! aggregation of flights into the Markdown and CSV table ([`table`]), the split of the matrix
//! into shards and the checks that merge them ([`shard`]), and the truth wind's
//! spec that the evaluation checks and the SITL flies in ([`truth_wind`]). The command itself
//! (planning, worker processes, files, plots) is [`crate::cli::eval`].

pub mod job;
pub mod matrix;
pub mod shard;
pub mod table;
pub mod truth_wind;
