//! Reading and writing policy files: atomically (a temporary file in the same directory, then
//! a rename), within a memory budget, checked for the mission they were planned for.

use super::error::PolicyError;
use super::format;
use super::info::export_csv;
use super::table::{hex, Policy};
use std::io::Write;
use std::path::Path;

impl Policy {
    /// The file bytes ([`format`]).
    pub fn to_bytes(&self) -> Vec<u8> {
        format::encode(self)
    }
}

/// Write bytes to `path` atomically: a temporary file in the same directory, flushed and
/// synced, then renamed over `path` (keeping the replaced file's permissions, else 0644).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), PolicyError> {
    let io = |action, source| PolicyError::Io {
        action,
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp =
        tempfile::NamedTempFile::new_in(dir).map_err(|e| io("create a temporary file for", e))?;
    tmp.write_all(bytes).map_err(|e| io("write", e))?;
    // A temporary file is private (0600); give the result the permissions a plain write
    // would: those of the file it replaces, else rw-r--r--.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path).map_or(0o644, |m| m.permissions().mode() & 0o7777);
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(mode))
            .map_err(|e| io("set permissions of", e))?;
    }
    tmp.as_file().sync_all().map_err(|e| io("sync", e))?;
    tmp.persist(path).map_err(|e| io("rename into", e.error))?;
    Ok(())
}

/// Write a policy file atomically.
pub fn write_atomic(path: &Path, policy: &Policy) -> Result<(), PolicyError> {
    write_bytes_atomic(path, &policy.to_bytes())
}

/// Read a policy file and check magic, version, length and checksum; with `mission_digest`
/// also check that it was planned for that mission.
pub fn load(path: &Path, mission_digest: Option<&[u8; 32]>) -> Result<Policy, PolicyError> {
    load_within(
        path,
        mission_digest,
        crate::mission::budget::DEFAULT_MAX_MEMORY,
    )
}

/// [`load`] within a memory budget of `max_memory` bytes: a loaded policy holds the file's
/// bytes and their decoding (about as large), so a file over half the budget is refused by
/// its size before it is read. The file must be a regular one ([`crate::bounded_file`]: a
/// FIFO or a device in its place is refused, not waited on or read without end), and at most
/// its length at opening plus one byte is read (a file that grows meanwhile fails the stated
/// length check).
pub fn load_within(
    path: &Path,
    mission_digest: Option<&[u8; 32]>,
    max_memory: u64,
) -> Result<Policy, PolicyError> {
    use crate::bounded_file::FileError;
    use std::io::Read;
    let io = |source: std::io::Error| PolicyError::Io {
        action: "read",
        path: path.to_path_buf(),
        source,
    };
    let max_file = max_memory / 2;
    let too_large = |bytes| PolicyError::TooLarge { bytes, max_memory };
    let (file, len) = crate::bounded_file::open(path, max_file).map_err(|e| match e {
        FileError::TooLarge { bytes, .. } => too_large(bytes),
        e => io(e.into()),
    })?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(len + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > max_file {
        return Err(too_large(bytes.len() as u64));
    }
    from_bytes(&bytes, mission_digest)
}

/// [`load`] from bytes in memory.
pub fn from_bytes(bytes: &[u8], mission_digest: Option<&[u8; 32]>) -> Result<Policy, PolicyError> {
    let p = format::decode(bytes)?;
    if let Some(d) = mission_digest {
        if *d != p.meta.mission_digest {
            return Err(PolicyError::DigestMismatch {
                expected: hex(d),
                found: hex(&p.meta.mission_digest),
            });
        }
    }
    Ok(p)
}

/// [`export_csv`] into a file, atomically.
pub fn export_csv_file(p: &Policy, path: &Path) -> Result<(), PolicyError> {
    let mut bytes = Vec::with_capacity(p.values.len() * 24);
    export_csv(p, &mut bytes).expect("writing to memory cannot fail");
    write_bytes_atomic(path, &bytes)
}
