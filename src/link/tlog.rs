//! `.tlog` telemetry logs, as QGroundControl, MAVProxy and pymavlink write them: each frame
//! preceded by an 8-byte big-endian count of microseconds since the Unix epoch. The log is
//! written to a temporary file beside the target and renamed into place by [`TlogWriter::finish`],
//! so a reader never sees a half-written file under the final name.
//!
//! The file is written by a thread of its own ([`crate::handoff`]): recording a frame from a
//! link's receive or send path only queues its bytes, so a slow or stuck disk can never hold
//! up telemetry or setpoints. If the disk falls [`QUEUE`] frames behind, frames are dropped
//! (counted, and reported when the log is finished) rather than waited for.

use crate::handoff::{self, Handoff, Refused, Worker};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};
use tempfile::NamedTempFile;

/// Why a tlog could not be written.
#[derive(Debug, thiserror::Error)]
pub enum TlogError {
    #[error("tlog {path}: cannot create a temporary file beside it: {source}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("tlog {path}: write failed: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("tlog {path}: cannot move the finished log into place: {source}")]
    Persist {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Frames that may wait for the disk before new ones are dropped.
pub const QUEUE: usize = 8192;

/// Appends frames to a `.tlog`.
pub struct TlogWriter {
    path: PathBuf,
    to_disk: Handoff,
    worker: Worker<BufWriter<NamedTempFile>>,
    frames: u64,
}

/// Microseconds since the Unix epoch now (0 if the clock is before 1970).
pub fn now_epoch_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

impl TlogWriter {
    /// Start a log that will appear at `path` when finished.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, TlogError> {
        let path = path.as_ref().to_path_buf();
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".tlog-")
            .suffix(".partial")
            .tempfile_in(&dir)
            .map_err(|source| TlogError::Create {
                path: path.clone(),
                source,
            })?;
        let (to_disk, worker) =
            handoff::spawn(BufWriter::new(tmp), QUEUE, "tlog").map_err(|source| {
                TlogError::Create {
                    path: path.clone(),
                    source,
                }
            })?;
        Ok(TlogWriter {
            path,
            to_disk,
            worker,
            frames: 0,
        })
    }

    /// Append one raw frame stamped `epoch_us`. Never waits on the disk: the frame is queued
    /// (or dropped and counted if the disk is [`QUEUE`] frames behind). An error means an
    /// earlier write failed; the log is then dead.
    pub fn write_frame(&mut self, epoch_us: u64, frame: &[u8]) -> Result<(), TlogError> {
        let mut rec = Vec::with_capacity(8 + frame.len());
        rec.extend_from_slice(&epoch_us.to_be_bytes());
        rec.extend_from_slice(frame);
        match self.to_disk.send(rec) {
            Ok(()) => {
                self.frames += 1;
                Ok(())
            }
            Err(Refused::Full) => Ok(()),
            Err(Refused::Stopped) => Err(TlogError::Write {
                path: self.path.clone(),
                source: std::io::Error::other(
                    "the writer stopped after a failed write (finish says why)",
                ),
            }),
        }
    }

    /// Frames recorded so far (queued for the disk or written).
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Frames dropped because the disk was too far behind.
    pub fn dropped(&self) -> u64 {
        self.to_disk.dropped()
    }

    /// Write what is queued, flush, sync and rename the log to its final path.
    pub fn finish(self) -> Result<PathBuf, TlogError> {
        let path = self.path;
        let dropped = self.to_disk.dropped();
        if dropped > 0 {
            tracing::warn!(
                "tlog {}: {dropped} frames dropped (the disk fell behind)",
                path.display()
            );
        }
        let out = self
            .worker
            .finish(self.to_disk)
            .map_err(|source| TlogError::Write {
                path: path.clone(),
                source,
            })?;
        let tmp = out.into_inner().map_err(|e| TlogError::Write {
            path: path.clone(),
            source: e.into_error(),
        })?;
        tmp.as_file()
            .sync_all()
            .map_err(|source| TlogError::Write {
                path: path.clone(),
                source,
            })?;
        let file: File = tmp.persist(&path).map_err(|e| TlogError::Persist {
            path: path.clone(),
            source: e.error,
        })?;
        drop(file);
        Ok(path)
    }
}

/// Read a `.tlog` back into (timestamp, frame) pairs, splitting frames by their own length
/// fields. Used by tests and by tools that replay a log.
pub fn read_tlog(bytes: &[u8]) -> Result<Vec<(u64, Vec<u8>)>, String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes.len() - i < 8 + 2 {
            return Err(format!("truncated record at byte {i}"));
        }
        let ts = u64::from_be_bytes(bytes[i..i + 8].try_into().expect("8 bytes"));
        let f = &bytes[i + 8..];
        let len = match f[0] {
            0xFD => {
                if f.len() < 3 {
                    return Err(format!("truncated frame at byte {}", i + 8));
                }
                10 + f[1] as usize + 2 + if f[2] & 1 != 0 { 13 } else { 0 }
            }
            0xFE => 6 + f[1] as usize + 2,
            b => return Err(format!("byte {}: 0x{b:02x} is not a frame start", i + 8)),
        };
        if f.len() < len {
            return Err(format!("truncated frame at byte {}", i + 8));
        }
        out.push((ts, f[..len].to_vec()));
        i += 8 + len;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_atomically_and_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.tlog");
        let mut w = TlogWriter::create(&path).unwrap();
        let frame_a = [0xFD, 1, 0, 0, 5, 1, 1, 0, 0, 0, 42, 0x12, 0x34];
        let frame_b = [0xFE, 0, 9, 1, 1, 0, 0xAA, 0xBB];
        w.write_frame(1_700_000_000_000_000, &frame_a).unwrap();
        w.write_frame(1_700_000_000_000_100, &frame_b).unwrap();
        assert!(!path.exists(), "the log must not appear before finish");
        assert_eq!(w.frames(), 2);
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let back = read_tlog(&bytes).unwrap();
        assert_eq!(back[0], (1_700_000_000_000_000, frame_a.to_vec()));
        assert_eq!(back[1], (1_700_000_000_000_100, frame_b.to_vec()));
        assert!(read_tlog(&bytes[..bytes.len() - 1]).is_err());
        // No temporary file left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
