//! `leeway eval` (the paper's experiment) below its command line. The pure parts: the
//! job/reply contract with the flight workers ([`job`]), the scenario matrix and its seeds
//! ([`matrix`]), the aggregation of flights into the Markdown and CSV table ([`table`]), the
//! split of the matrix into shards and the checks that merge them ([`shard`]), the checked
//! settings ([`settings`]) and what was flown ([`report`]). The process work: the run from
//! settings to files ([`run`]), the worker processes ([`pool`], [`inprocess`]), the flights
//! over UDP ([`udp`]), the files ([`output`]), the shard directories ([`shard_dir`],
//! [`fingerprint`]) and their merge ([`merge`]). The command's arguments are
//! [`crate::cli::eval`]'s.

pub mod error;
pub mod fingerprint;
pub mod inprocess;
pub mod job;
pub mod matrix;
pub mod merge;
pub mod output;
pub mod pool;
pub mod report;
pub mod run;
pub mod settings;
pub mod shard;
pub mod shard_dir;
pub mod table;
pub mod udp;
