//! The policy file: what `leeway plan` writes and the onboard pilot reads. A versioned,
//! checksummed binary ([`format`] documents the bytes) holding the mission digest, the grid,
//! the parameters, the solver's convergence, the designated wind per x-y cell, the obstacle
//! mask, `V` and the actions.
//!
//! Files are written atomically (a temporary file in the same directory, then a rename), so
//! a reader never sees half a policy.

pub mod error;
pub mod file;
pub mod format;
pub mod info;
pub mod problem;
pub mod table;

pub use error::PolicyError;
pub use file::{export_csv_file, from_bytes, load, load_within, write_atomic, write_bytes_atomic};
pub use info::{export_csv, info, Probe};
pub use problem::FitError;
pub use table::{action_name, hex, Policy, PolicyMeta, VERSION};

#[cfg(test)]
pub(crate) mod tests;
