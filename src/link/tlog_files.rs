//! Where each flight's `.tlog` goes. The configured `tlog` is either
//!
//! - a **directory** (it exists as one, or the path ends in `/`): one log per daemon run,
//!   numbered as ArduPilot numbers its dataflash logs on the SD card — `00000001.tlog`,
//!   `00000002.tlog`, … , the next number one above the highest there, so the newest flight is
//!   the highest number and a companion computer without a real-time clock (a Raspberry Pi)
//!   can never give two flights the same name. Before a new log is opened the oldest numbered
//!   logs are deleted until at most [`Keep::count`] − 1 remain and they take at most
//!   [`Keep::bytes`] together; the new log itself stops recording (said to the ground stations)
//!   if it alone grows past [`Keep::bytes`]. Nothing but `NNNNNNNN.tlog` files is ever deleted.
//! - a **file** path: exactly that file, as `--tlog fly.tlog` on a bench; if it exists already
//!   the log goes to the first free `fly-1.tlog`, `fly-2.tlog`, … beside it instead (said in
//!   the log): a log is never overwritten.
//!
//! Naming and pruning are pure ([`next_number`], [`to_prune`], [`sibling`]); [`open_new`]
//! does the I/O.

use std::fs::{File, OpenOptions};
use std::io;
use std::path::{Path, PathBuf};

/// What a log directory keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Keep {
    /// The most numbered logs, the new one included.
    pub count: usize,
    /// The most bytes they may take together.
    pub bytes: u64,
}

impl Default for Keep {
    /// For a 16 GB card shared with the OS: a quarter of it (4 GiB; a flight logs about
    /// 15 MB an hour at the SITL's rates) and 200 flights.
    fn default() -> Self {
        Keep {
            count: 200,
            bytes: 4 << 30,
        }
    }
}

/// PURE: the log number of a file name `NNNNNNNN.tlog` (eight digits).
pub fn number_of(name: &str) -> Option<u32> {
    let digits = name.strip_suffix(".tlog")?;
    if digits.len() == 8 && digits.bytes().all(|b| b.is_ascii_digit()) {
        digits.parse().ok()
    } else {
        None
    }
}

/// PURE: the file name of log `n`.
pub fn name_of(n: u32) -> String {
    format!("{n:08}.tlog")
}

/// PURE: the number the next log gets: one above the highest of `numbers` (1 for none).
pub fn next_number(numbers: impl IntoIterator<Item = u32>) -> u32 {
    numbers.into_iter().max().map_or(1, |m| m.saturating_add(1))
}

/// PURE: which of the logs `(number, bytes)` to delete, oldest (lowest number) first, so that
/// a new log fits `keep`: at most `keep.count - 1` left, at most `keep.bytes` together.
pub fn to_prune(logs: &[(u32, u64)], keep: Keep) -> Vec<u32> {
    let mut sorted = logs.to_vec();
    sorted.sort_unstable();
    let mut total: u64 = sorted.iter().map(|l| l.1).sum();
    let mut left = sorted.len();
    let mut out = Vec::new();
    for (n, bytes) in sorted {
        if left < keep.count && total <= keep.bytes {
            break;
        }
        out.push(n);
        left -= 1;
        total -= bytes;
    }
    out
}

/// PURE: the `k`-th sibling of a file path: `fly.tlog` → `fly-k.tlog`.
pub fn sibling(path: &Path, k: u32) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(ext) => format!("{stem}-{k}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{k}"),
    };
    path.with_file_name(name)
}

/// Whether the configured path names a directory of logs.
pub fn is_directory(configured: &Path) -> bool {
    configured.is_dir() || configured.as_os_str().to_string_lossy().ends_with('/')
}

/// A log opened: where, and what was deleted to make room.
#[derive(Debug)]
pub struct Opened {
    pub path: PathBuf,
    pub file: File,
    pub pruned: Vec<PathBuf>,
}

/// Open a new log for the configured `tlog` (see the module doc), never overwriting one.
pub fn open_new(configured: &Path, keep: Keep) -> io::Result<Opened> {
    if is_directory(configured) {
        open_in_dir(configured, keep)
    } else {
        for k in 0..10_000u32 {
            let path = if k == 0 {
                configured.to_path_buf()
            } else {
                sibling(configured, k)
            };
            match create_new(&path) {
                Ok(file) => {
                    return Ok(Opened {
                        path,
                        file,
                        pruned: Vec::new(),
                    })
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
        Err(io::Error::other(
            "10000 logs of that name exist beside it already",
        ))
    }
}

fn create_new(path: &Path) -> io::Result<File> {
    OpenOptions::new().write(true).create_new(true).open(path)
}

fn open_in_dir(dir: &Path, keep: Keep) -> io::Result<Opened> {
    let logs = numbered_logs(dir)?;
    let mut pruned = Vec::new();
    for n in to_prune(&logs, keep) {
        let p = dir.join(name_of(n));
        match std::fs::remove_file(&p) {
            Ok(()) => pruned.push(p),
            Err(e) => tracing::warn!("tlog rotation: cannot delete {}: {e}", p.display()),
        }
    }
    let mut n = next_number(logs.iter().map(|l| l.0));
    // Another process may take a number between the listing and the create: take the next.
    for _ in 0..1000 {
        let path = dir.join(name_of(n));
        match create_new(&path) {
            Ok(file) => {
                crate::atomic_file::sync_dir(dir);
                return Ok(Opened { path, file, pruned });
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => n = n.saturating_add(1),
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::other("no free log number"))
}

/// The numbered logs in `dir` and their sizes.
fn numbered_logs(dir: &Path) -> io::Result<Vec<(u32, u64)>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let Some(n) = entry.file_name().to_str().and_then(number_of) else {
            continue;
        };
        if let Ok(meta) = entry.metadata() {
            if meta.is_file() {
                out.push((n, meta.len()));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_follow_the_highest_and_only_our_names_count() {
        assert_eq!(number_of("00000042.tlog"), Some(42));
        assert_eq!(number_of("42.tlog"), None);
        assert_eq!(number_of("0000004x.tlog"), None);
        assert_eq!(number_of("00000042.bin"), None);
        assert_eq!(name_of(7), "00000007.tlog");
        assert_eq!(next_number([]), 1);
        assert_eq!(next_number([3, 9, 4]), 10);
    }

    #[test]
    fn pruning_deletes_the_oldest_until_count_and_size_fit() {
        let keep = Keep {
            count: 3,
            bytes: 100,
        };
        // Room already: nothing goes.
        assert!(to_prune(&[(1, 10), (2, 10)], keep).is_empty());
        // Three logs: the new one would be the fourth.
        assert_eq!(to_prune(&[(3, 10), (1, 10), (2, 10)], keep), vec![1]);
        // Too large together: the oldest go until the rest fit.
        assert_eq!(to_prune(&[(1, 60), (2, 30), (5, 30)], keep), vec![1]);
        assert_eq!(to_prune(&[(1, 60), (2, 30), (5, 80)], keep), vec![1, 2]);
        // One log larger than the whole budget goes too.
        assert_eq!(to_prune(&[(8, 500)], keep), vec![8]);
    }

    #[test]
    fn a_directory_gets_numbered_logs_and_rotates() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
        let keep = Keep {
            count: 2,
            bytes: 1 << 20,
        };
        let a = open_new(dir.path(), keep).unwrap();
        assert_eq!(a.path, dir.path().join("00000001.tlog"));
        let b = open_new(dir.path(), keep).unwrap();
        assert_eq!(b.path, dir.path().join("00000002.tlog"));
        assert!(b.pruned.is_empty());
        let c = open_new(dir.path(), keep).unwrap();
        assert_eq!(c.path, dir.path().join("00000003.tlog"));
        assert_eq!(c.pruned, vec![dir.path().join("00000001.tlog")]);
        // The other file is never touched.
        assert!(dir.path().join("notes.txt").exists());
        // A trailing slash names a directory that does not exist yet: an error, not a file.
        let missing = format!("{}/none/", dir.path().display());
        assert!(is_directory(Path::new(&missing)));
        assert!(open_new(Path::new(&missing), keep).is_err());
    }

    #[test]
    fn a_file_path_is_never_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("fly.tlog");
        let keep = Keep::default();
        assert_eq!(open_new(&p, keep).unwrap().path, p);
        std::fs::write(&p, "an old flight").unwrap();
        assert_eq!(
            open_new(&p, keep).unwrap().path,
            dir.path().join("fly-1.tlog")
        );
        assert_eq!(
            open_new(&p, keep).unwrap().path,
            dir.path().join("fly-2.tlog")
        );
        assert_eq!(std::fs::read(&p).unwrap(), b"an old flight");
        assert_eq!(sibling(Path::new("/x/log"), 3), PathBuf::from("/x/log-3"));
    }
}
