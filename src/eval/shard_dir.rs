//! A shard directory: what `leeway eval --shard K/N -o DIR` writes and `leeway eval merge`
//! reads. It holds
//! - `shard.json`: the [`Manifest`] (the command, the shard, the fingerprint, the flight ids);
//! - `flights.jsonl`: each flight's reply line exactly as the `leeway-sitl batch` worker wrote
//!   it, in flight order (the merge parses the same bytes the one-machine run parses);
//! - `truth.json`: the worker's sample of the truth wind (for the merged figures);
//! - `policies/`: the planned policies; `command.txt`: the shard's own command line.
//!
//! The directory is made under a temporary name beside DIR ([`stage`]) and renamed to DIR
//! only when every file is written and synced ([`finish`]): a shard killed halfway leaves a
//! `.DIR.partial-*` directory that no merge reads, never a DIR that looks complete.

use super::shard::Manifest;
use std::path::{Path, PathBuf};

pub const MANIFEST: &str = "shard.json";
pub const FLIGHTS: &str = "flights.jsonl";
pub const TRUTH: &str = "truth.json";

/// Why a shard directory cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum ShardDirError {
    #[error("{what} {path}: {source}")]
    Io {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {why}")]
    Bad { path: PathBuf, why: String },
}

fn io(what: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> ShardDirError {
    let path = path.to_path_buf();
    move |source| ShardDirError::Io { what, path, source }
}

/// The staging directory of a shard to be written at `dest`.
pub struct Staging {
    dir: tempfile::TempDir,
    dest: PathBuf,
}

impl Staging {
    /// Where the shard's files (and its `policies/`) go until [`finish`].
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

/// Make the staging directory beside `dest`, refusing a `dest` that exists.
pub fn stage(dest: &Path) -> Result<Staging, ShardDirError> {
    if dest.exists() {
        return Err(ShardDirError::Bad {
            path: dest.to_path_buf(),
            why: "already exists: a shard directory is written whole, under a new name".into(),
        });
    }
    let parent = parent_of(dest);
    std::fs::create_dir_all(&parent).map_err(io("creating", &parent))?;
    let name = dest
        .file_name()
        .map_or_else(|| "shard".into(), |n| n.to_string_lossy().into_owned());
    let dir = tempfile::Builder::new()
        .prefix(&format!(".{name}.partial-"))
        .tempdir_in(&parent)
        .map_err(io("creating", &parent))?;
    Ok(Staging {
        dir,
        dest: dest.to_path_buf(),
    })
}

fn parent_of(dest: &Path) -> PathBuf {
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Write the shard's files into the staging directory, the manifest last, and rename it to
/// its destination.
pub fn finish(
    staging: Staging,
    manifest: &Manifest,
    reply_lines: &[String],
    truth_line: &str,
    command_line: &str,
) -> Result<PathBuf, ShardDirError> {
    let json = serde_json::to_string_pretty(manifest).map_err(|e| ShardDirError::Bad {
        path: staging.dest.clone(),
        why: format!("cannot encode the manifest: {e}"),
    })?;
    let mut lines = String::new();
    for l in reply_lines {
        lines.push_str(l);
        lines.push('\n');
    }
    for (file, text) in [
        (FLIGHTS, lines),
        (TRUTH, format!("{truth_line}\n")),
        ("command.txt", format!("{command_line}\n")),
        (MANIFEST, format!("{json}\n")),
    ] {
        let path = staging.path().join(file);
        crate::atomic_file::write(&path, text.as_bytes()).map_err(io("writing", &path))?;
    }
    let Staging { dir, dest } = staging;
    let staged = dir.keep();
    std::fs::rename(&staged, &dest).map_err(|source| {
        let _ = std::fs::remove_dir_all(&staged);
        ShardDirError::Io {
            what: "renaming the finished shard to",
            path: dest.clone(),
            source,
        }
    })?;
    crate::atomic_file::sync_dir(&parent_of(&dest));
    Ok(dest)
}

/// A shard directory as read back: its manifest and the lines of its files.
pub struct ShardDir {
    pub dir: PathBuf,
    pub manifest: Manifest,
    /// `flights.jsonl`'s lines.
    pub flights: Vec<String>,
    /// `truth.json`'s line.
    pub truth: String,
}

/// Read a shard directory, refusing one that is not (or not yet) a whole shard.
pub fn read(dir: &Path) -> Result<ShardDir, ShardDirError> {
    let bad = |why: String| ShardDirError::Bad {
        path: dir.to_path_buf(),
        why,
    };
    let text = |file: &str| {
        std::fs::read_to_string(dir.join(file)).map_err(|e| {
            bad(if e.kind() == std::io::ErrorKind::NotFound {
                format!("no {file}: not a shard directory, or a shard not finished (a shard is renamed into place only when complete)")
            } else {
                format!("cannot read {file}: {e}")
            })
        })
    };
    let manifest: Manifest =
        serde_json::from_str(&text(MANIFEST)?).map_err(|e| bad(format!("{MANIFEST}: {e}")))?;
    let flights: Vec<String> = text(FLIGHTS)?.lines().map(String::from).collect();
    if flights.len() != manifest.flights.len() {
        return Err(bad(format!(
            "{FLIGHTS} has {} lines, {MANIFEST} field `flights` lists {}",
            flights.len(),
            manifest.flights.len()
        )));
    }
    let truth = text(TRUTH)?.trim_end().to_string();
    Ok(ShardDir {
        dir: dir.to_path_buf(),
        manifest,
        flights,
        truth,
    })
}
