//! `.tlog` telemetry logs, as QGroundControl, MAVProxy and pymavlink write them: each frame
//! preceded by an 8-byte big-endian count of microseconds since the Unix epoch. The log is
//! written under its final name from the start, so a user finds it where they asked for it
//! while the daemon runs (and `leeway-gcs summary` reads it as it grows); each batch of frames
//! is flushed to the file as it is written ([`crate::handoff`]), so a crash or a SIGKILL
//! loses at most the last batch (about 10 ms), never the log. [`TlogWriter::finish`] writes
//! what is queued and syncs it to the disk.
//!
//! The file is written by a thread of its own ([`crate::handoff`]): recording a frame from a
//! link's receive or send path only queues its bytes, so a slow or stuck disk can never hold
//! up telemetry or setpoints. If the disk falls [`QUEUE`] frames behind, frames are dropped
//! (counted, and reported when the log is finished) rather than waited for.
//!
//! A [`TlogTap`] records into the same file from another link: the daemon records the
//! flight-controller link in both directions and, through a tap on its ground link, what it
//! publishes itself (its decisions, texts and answers), so that its own tlog tells the whole
//! flight.

use crate::handoff::{self, Handoff, Refused, Worker};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{SystemTime, UNIX_EPOCH};

/// Why a tlog could not be written.
#[derive(Debug, thiserror::Error)]
pub enum TlogError {
    #[error("tlog {path}: cannot create it: {source}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("tlog {path}: write failed: {source}")]
    Write {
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
    worker: Worker<BufWriter<File>>,
    frames: u64,
    /// The hand-off the taps record through; emptied by [`TlogWriter::finish`], so a tap
    /// still held elsewhere cannot keep the writer thread alive.
    taps: Arc<Mutex<Option<Handoff>>>,
}

/// Records frames into a [`TlogWriter`]'s file from elsewhere (another link). Cheap to
/// clone; after the writer is finished it records nothing.
#[derive(Debug, Clone)]
pub struct TlogTap {
    to_disk: Arc<Mutex<Option<Handoff>>>,
}

impl TlogTap {
    /// Append one frame stamped now. Never waits on the disk; a full queue drops it (counted
    /// with the writer's drops), a finished writer ignores it.
    pub fn record(&self, frame: &[u8]) {
        let guard = self.to_disk.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(h) = guard.as_ref() {
            let _ = h.send(stamped(now_epoch_us(), frame));
        }
    }
}

/// One tlog record: the stamp, then the frame.
fn stamped(epoch_us: u64, frame: &[u8]) -> Vec<u8> {
    let mut rec = Vec::with_capacity(8 + frame.len());
    rec.extend_from_slice(&epoch_us.to_be_bytes());
    rec.extend_from_slice(frame);
    rec
}

/// Microseconds since the Unix epoch now (0 if the clock is before 1970).
pub fn now_epoch_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

impl TlogWriter {
    /// Start a log at `path` (created, or emptied if it exists).
    pub fn create(path: impl AsRef<Path>) -> Result<Self, TlogError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| TlogError::Create {
            path: path.clone(),
            source,
        })?;
        let (to_disk, worker) =
            handoff::spawn(BufWriter::new(file), QUEUE, "tlog").map_err(|source| {
                TlogError::Create {
                    path: path.clone(),
                    source,
                }
            })?;
        Ok(TlogWriter {
            path,
            taps: Arc::new(Mutex::new(Some(to_disk.clone()))),
            to_disk,
            worker,
            frames: 0,
        })
    }

    /// A tap recording into this log from elsewhere, until the log is finished.
    pub fn tap(&self) -> TlogTap {
        TlogTap {
            to_disk: self.taps.clone(),
        }
    }

    /// Append one raw frame stamped `epoch_us`. Never waits on the disk: the frame is queued
    /// (or dropped and counted if the disk is [`QUEUE`] frames behind). An error means an
    /// earlier write failed; the log is then dead.
    pub fn write_frame(&mut self, epoch_us: u64, frame: &[u8]) -> Result<(), TlogError> {
        match self.to_disk.send(stamped(epoch_us, frame)) {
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

    /// Write what is queued, flush and sync the log; the taps record nothing more.
    pub fn finish(self) -> Result<PathBuf, TlogError> {
        drop(self.taps.lock().unwrap_or_else(|e| e.into_inner()).take());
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
        let file = out.into_inner().map_err(|e| TlogError::Write {
            path: path.clone(),
            source: e.into_error(),
        })?;
        file.sync_all().map_err(|source| TlogError::Write {
            path: path.clone(),
            source,
        })?;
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
    fn writes_under_its_name_flushes_each_batch_and_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.tlog");
        let mut w = TlogWriter::create(&path).unwrap();
        let frame_a = [0xFD, 1, 0, 0, 5, 1, 1, 0, 0, 0, 42, 0x12, 0x34];
        let frame_b = [0xFE, 0, 9, 1, 1, 0, 0xAA, 0xBB];
        w.write_frame(1_700_000_000_000_000, &frame_a).unwrap();
        w.write_frame(1_700_000_000_000_100, &frame_b).unwrap();
        assert_eq!(w.frames(), 2);
        // Under its own name, and in the file before finish (what a crash leaves): the
        // writer flushes each batch.
        let want = 2 * 8 + frame_a.len() + frame_b.len();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
        while std::fs::metadata(&path).map_or(0, |m| m.len()) < want as u64 {
            assert!(
                std::time::Instant::now() < deadline,
                "the frames never reached the file before finish"
            );
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let early = read_tlog(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(early.len(), 2);
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let back = read_tlog(&bytes).unwrap();
        assert_eq!(back[0], (1_700_000_000_000_000, frame_a.to_vec()));
        assert_eq!(back[1], (1_700_000_000_000_100, frame_b.to_vec()));
        assert!(read_tlog(&bytes[..bytes.len() - 1]).is_err());
        // No other file beside it.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_tap_records_into_the_same_log_until_it_is_finished() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.tlog");
        let mut w = TlogWriter::create(&path).unwrap();
        let tap = w.tap();
        let own = [0xFE, 0, 1, 1, 191, 0, 0xAA, 0xBB];
        w.write_frame(1, &[0xFE, 0, 0, 1, 1, 0, 0xAA, 0xBB])
            .unwrap();
        tap.record(&own);
        // A tap held past the end neither records nor keeps the writer thread alive.
        let kept = tap.clone();
        w.finish().unwrap();
        kept.record(&own);
        let back = read_tlog(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1].1, own.to_vec());
    }
}
