//! Why `leeway eval` (and `leeway eval merge`) failed: bad input (a mission, start, truth
//! wind, option or shard directory that cannot be used; exit 2) or a failure at run time (a
//! worker, a flight, a file).

use super::fingerprint;
use super::pool::PoolError;
use super::shard::MergeError;
use super::shard_dir;
use std::path::PathBuf;

/// Why an evaluation failed. [`EvalError::is_input`] tells bad input (exit 2) from a runtime
/// failure.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error("mission {path}: {source}")]
    Mission {
        path: PathBuf,
        source: Box<crate::mission::MissionError>,
    },
    #[error("--starts: the mission has no start `{given}` (it has: {known})")]
    Start { given: String, known: String },
    #[error("--truth `{given}`: {why}")]
    Truth { given: String, why: String },
    #[error("--{name}: {why}")]
    Value { name: &'static str, why: String },
    #[error("planning {wind}: {source}")]
    Plan {
        wind: String,
        source: crate::planning::PlanError,
    },
    #[error(transparent)]
    Pool(#[from] PoolError),
    #[error("flight {id}: {message}")]
    Flight { id: String, message: String },
    #[error("{what} {path}: {source}")]
    Io {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    #[error(transparent)]
    Udp(#[from] crate::harness::HarnessError),
    #[error("cannot start the async runtime for the UDP flights: {0}")]
    Runtime(std::io::Error),
    #[error(transparent)]
    Merge(#[from] MergeError),
    #[error(transparent)]
    ShardDir(#[from] shard_dir::ShardDirError),
    #[error("{path}: {why}")]
    Shard { path: PathBuf, why: String },
}

impl From<fingerprint::Unreadable> for EvalError {
    fn from(u: fingerprint::Unreadable) -> EvalError {
        EvalError::Io {
            what: "fingerprinting",
            path: u.path,
            source: u.source,
        }
    }
}

impl EvalError {
    /// Bad input: a mission, start, wind, rule, truth or option that cannot be used.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            EvalError::Mission { .. }
                | EvalError::Start { .. }
                | EvalError::Truth { .. }
                | EvalError::Value { .. }
                | EvalError::Merge(_)
                | EvalError::ShardDir(shard_dir::ShardDirError::Bad { .. })
                | EvalError::Shard { .. }
        )
    }
}
