//! Why a policy file cannot be read or written: one variant per check of
//! [`super::load`].

use std::path::PathBuf;
use thiserror::Error;

/// Why a policy file cannot be read or written. Each check of [`super::load`] has its own variant.
#[derive(Debug, Error)]
pub enum PolicyError {
    #[error("cannot {action} policy file {path}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("not a leeway policy file (the first 8 bytes are not \"LEEWAYPL\")")]
    BadMagic,
    #[error(
        "policy format version {found} is not supported (this build reads versions {oldest} to \
         {newest})"
    )]
    UnsupportedVersion {
        found: u32,
        oldest: u32,
        newest: u32,
    },
    #[error("policy file is truncated: expected {expected} bytes, found {found}")]
    Truncated { expected: u64, found: u64 },
    #[error("policy file has trailing bytes: expected {expected} bytes, found {found}")]
    TrailingBytes { expected: u64, found: u64 },
    #[error("policy file is corrupt: stored checksum {stored:08x}, computed {computed:08x}")]
    ChecksumMismatch { stored: u32, computed: u32 },
    #[error("policy field {field} at byte {offset}: {reason}")]
    Malformed {
        field: &'static str,
        offset: usize,
        reason: String,
    },
    #[error(
        "policy was planned for another mission: mission digest {expected}, policy digest {found}"
    )]
    DigestMismatch { expected: String, found: String },
    #[error(
        "policy file is {bytes} bytes: loading it takes about twice that, more than the memory \
         budget of {max_memory} bytes (raise the budget, or plan a smaller grid)"
    )]
    TooLarge { bytes: u64, max_memory: u64 },
}
