//! Reading an input file whose name is operator input (a mission, its raster, a policy, the
//! daemon's config, the SITL's parameter files and wind fields) with its size bounded: a name
//! that resolves to `/dev/zero`, a FIFO, a directory or a file bigger than any such input would
//! otherwise block, or be read until memory runs out.
//!
//! The file is opened once, without blocking (`O_NONBLOCK`: opening a FIFO with no writer
//! would otherwise wait for one; on a regular file the flag changes nothing), its metadata is
//! read from the opened handle (no window for the name to be swapped between the check and
//! the read), anything but a regular file is refused, and at most `max + 1` bytes are read, so
//! a file that grows while it is read, or a `/proc` file that reports no size, stops at the
//! limit too.

use std::fs::File;
use std::io::Read;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

/// Why a bounded read refused a file (the caller names the file).
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// Not a regular file: `kind` says what it is.
    #[error("is {kind}, expected a regular file")]
    NotAFile { kind: &'static str },
    /// Bigger than the limit, by its metadata or by what was read.
    #[error("is {bytes} bytes, expected at most {max} bytes")]
    TooLarge { bytes: u64, max: u64 },
    /// Not UTF-8 where text was expected.
    #[error("is not UTF-8 text (byte {at})")]
    NotText { at: usize },
}

impl From<FileError> for std::io::Error {
    /// For callers whose errors hold an `io::Error`: the message says what the file is.
    fn from(e: FileError) -> Self {
        match e {
            FileError::Io(e) => e,
            FileError::NotText { .. } => {
                std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string())
            }
            other => std::io::Error::new(std::io::ErrorKind::InvalidInput, other.to_string()),
        }
    }
}

/// What a file that is not a regular one is, for messages.
fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Open `path` for reading if it is a regular file (symlinks followed) of at most `max`
/// bytes; the file and its length.
pub fn open(path: &Path, max: u64) -> Result<(File, u64), FileError> {
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(FileError::NotAFile {
            kind: kind_of(&meta),
        });
    }
    if meta.len() > max {
        return Err(FileError::TooLarge {
            bytes: meta.len(),
            max,
        });
    }
    Ok((file, meta.len()))
}

/// Read all of `path` (a regular file of at most `max` bytes) as bytes.
pub fn read(path: &Path, max: u64) -> Result<Vec<u8>, FileError> {
    let (file, len) = open(path, max)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(FileError::TooLarge {
            bytes: bytes.len() as u64,
            max,
        });
    }
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_text(path: &Path, max: u64) -> Result<String, FileError> {
    String::from_utf8(read(path, max)?).map_err(|e| FileError::NotText {
        at: e.utf8_error().valid_up_to(),
    })
}

/// The largest small text input (a mission, the daemon's config, a SITL parameter file, a
/// key file, a resume record): 4 MiB, far more than any such file by hand or by tool.
pub const MAX_TEXT_BYTES: u64 = 4 << 20;

/// Test helpers: a FIFO with no writer, and a read run on a thread with a deadline (so a
/// regression that blocks fails the test instead of hanging it).
#[doc(hidden)]
pub mod testing {
    use std::path::{Path, PathBuf};
    use std::time::Duration;

    /// How long a refused read may take before the test calls it a hang: generous for a
    /// loaded machine, the refusal itself takes microseconds.
    pub const DEADLINE: Duration = Duration::from_secs(20);

    /// A FIFO named `name` in `dir`, with no writer.
    pub fn fifo(dir: &Path, name: &str) -> PathBuf {
        let p = dir.join(name);
        let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).expect("no NUL");
        // SAFETY: a NUL-terminated path and a mode; mkfifo touches nothing else.
        let rc = unsafe { libc::mkfifo(c.as_ptr(), 0o600) };
        assert_eq!(rc, 0, "mkfifo {}", p.display());
        p
    }

    /// `f()` on its own thread; its result, or `None` when it has not returned within
    /// [`DEADLINE`] (the thread is left blocked: the test fails and the process ends).
    pub fn within_deadline<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> Option<T> {
        within(DEADLINE, f)
    }

    /// [`within_deadline`] with another deadline. A panic in `f` is `f`'s panic, not a hang.
    pub fn within<T: Send + 'static>(
        deadline: Duration,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Option<T> {
        let (tx, rx) = std::sync::mpsc::channel();
        let worker = std::thread::spawn(move || {
            let _ = tx.send(f());
        });
        match rx.recv_timeout(deadline) {
            Ok(v) => Some(v),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                // The sender is gone without a value: `f` panicked; report its panic.
                match worker.join() {
                    Err(panic) => std::panic::resume_unwind(panic),
                    Ok(()) => None,
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testing::{fifo, within_deadline};
    use super::*;

    #[test]
    fn a_fifo_a_device_and_a_directory_are_refused_by_name_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let f = fifo(dir.path(), "terrain.asc");
        let e = within_deadline(move || read(&f, 1 << 20).unwrap_err().to_string())
            .expect("reading a FIFO blocked");
        assert_eq!(e, "is a FIFO, expected a regular file");
        let e = within_deadline(|| read(Path::new("/dev/zero"), 1 << 20).unwrap_err())
            .expect("reading /dev/zero did not stop");
        assert_eq!(e.to_string(), "is a device, expected a regular file");
        let d = dir.path().to_path_buf();
        let e = read_text(&d, 1 << 20).unwrap_err();
        assert_eq!(e.to_string(), "is a directory, expected a regular file");
        // The message survives the conversion callers with an `io::Error` use.
        let io: std::io::Error = e.into();
        assert_eq!(io.to_string(), "is a directory, expected a regular file");
    }

    #[test]
    fn a_file_over_the_limit_is_refused_and_one_at_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f");
        std::fs::write(&p, vec![b'1'; 100]).unwrap();
        assert_eq!(read(&p, 100).unwrap().len(), 100);
        let e = read_text(&p, 99).unwrap_err().to_string();
        assert_eq!(e, "is 100 bytes, expected at most 99 bytes");
        std::fs::write(&p, [0xff, b'a']).unwrap();
        assert_eq!(
            read_text(&p, 99).unwrap_err().to_string(),
            "is not UTF-8 text (byte 0)"
        );
    }

    #[test]
    fn a_file_that_grows_while_read_stops_at_the_limit() {
        // /proc/self/status reports length 0 and has a few hundred bytes: read by its content.
        let e = read(Path::new("/proc/self/status"), 16).unwrap_err();
        assert!(
            matches!(e, FileError::TooLarge { bytes: 17, max: 16 }),
            "{e}"
        );
    }
}
