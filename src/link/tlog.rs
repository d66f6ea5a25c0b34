//! `.tlog` telemetry logs, as QGroundControl, MAVProxy and pymavlink write them: each frame
//! preceded by an 8-byte big-endian count of microseconds since the Unix epoch. Each run gets
//! a new log that never overwrites another ([`super::tlog_files`]: numbered in a directory,
//! or the file named), written under its final name from the start, so a user finds it while
//! the daemon runs (and `leeway-gcs summary` reads it as it grows). Each batch of frames is
//! flushed to the file as it is written ([`crate::handoff`]), so a crash or a SIGKILL loses
//! at most the last batch (about 10 ms); the file is synced to the disk at least every
//! [`SYNC_EVERY`] (also when traffic stops), so a power cut loses at most about that much.
//! [`TlogWriter::finish`] writes what is queued and syncs it.
//!
//! The file is written by a thread of its own ([`crate::handoff`]): recording a frame from a
//! link's receive or send path only queues its bytes, so a slow or stuck disk can never hold
//! up telemetry or setpoints. If the disk falls [`QUEUE`] frames behind, frames are dropped
//! (counted, and reported when the log is finished) rather than waited for. A write that
//! fails (a full or failing disk), or a log that grows past its size budget, stops the log
//! for good and says why through [`TlogHealth`]; the flight goes on without it.
//!
//! A [`TlogTap`] records into the same file from another link: the daemon records the
//! flight-controller link in both directions and, through a tap on its ground link, what it
//! publishes itself (its decisions, texts and answers), so that its own tlog tells the whole
//! flight.

use super::tlog_files::{self, Keep};
use crate::handoff::{self, Handoff, Refused, Worker};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The longest a written frame waits for its sync to the disk (plus one
/// [`handoff::IDLE_FLUSH`] when traffic has stopped).
pub const SYNC_EVERY: Duration = Duration::from_millis(500);

/// Why the log stopped, once it has; shared by the writer thread and whoever reports it.
#[derive(Debug, Clone, Default)]
pub struct TlogHealth(Arc<Mutex<Option<String>>>);

impl TlogHealth {
    /// Why the log stopped recording (`None` while it records).
    pub fn failure(&self) -> Option<String> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// A log that stopped (or never started) because of `why`.
    pub fn failed(why: String) -> TlogHealth {
        let h = TlogHealth::default();
        h.fail(why);
        h
    }

    fn fail(&self, why: String) {
        let mut g = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if g.is_none() {
            *g = Some(why);
        }
    }
}

/// The log's file as the writer thread owns it: buffered, synced on [`SYNC_EVERY`], within a
/// size budget; each failure is told to the [`TlogHealth`].
struct DiskLog {
    out: BufWriter<File>,
    path: PathBuf,
    written: u64,
    limit: u64,
    unsynced_since: Option<Instant>,
    health: TlogHealth,
}

impl DiskLog {
    fn failed(&self, e: std::io::Error) -> std::io::Error {
        self.health
            .fail(format!("tlog {}: {e}", self.path.display()));
        e
    }
}

impl Write for DiskLog {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        if self.written + b.len() as u64 > self.limit {
            let e = std::io::Error::other(format!(
                "the log reached its budget of {} bytes (tlog_keep_bytes)",
                self.limit
            ));
            return Err(self.failed(e));
        }
        match self.out.write_all(b) {
            Ok(()) => {
                self.written += b.len() as u64;
                self.unsynced_since.get_or_insert_with(Instant::now);
                Ok(b.len())
            }
            Err(e) => Err(self.failed(e)),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if let Err(e) = self.out.flush() {
            return Err(self.failed(e));
        }
        if self
            .unsynced_since
            .is_some_and(|t| t.elapsed() >= SYNC_EVERY)
        {
            if let Err(e) = self.out.get_ref().sync_data() {
                return Err(self.failed(e));
            }
            self.unsynced_since = None;
        }
        Ok(())
    }
}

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
    worker: Worker<DiskLog>,
    frames: u64,
    health: TlogHealth,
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
    /// Start a log at `path`, or beside it if a file of that name exists (never overwritten),
    /// with the default budget ([`Keep::default`]).
    pub fn create(path: impl AsRef<Path>) -> Result<Self, TlogError> {
        Self::open(path.as_ref(), Keep::default())
    }

    /// Start a new log for the configured `tlog` ([`tlog_files`]: a directory of numbered
    /// logs rotated to fit `keep`, or a file path), at most `keep.bytes` long.
    pub fn open(configured: &Path, keep: Keep) -> Result<Self, TlogError> {
        let opened =
            tlog_files::open_new(configured, keep).map_err(|source| TlogError::Create {
                path: configured.to_path_buf(),
                source,
            })?;
        for p in &opened.pruned {
            tracing::info!("tlog rotation: deleted {}", p.display());
        }
        let path = opened.path;
        let health = TlogHealth::default();
        let sink = DiskLog {
            out: BufWriter::new(opened.file),
            path: path.clone(),
            written: 0,
            limit: keep.bytes,
            unsynced_since: None,
            health: health.clone(),
        };
        let (to_disk, worker) =
            handoff::spawn(sink, QUEUE, "tlog").map_err(|source| TlogError::Create {
                path: path.clone(),
                source,
            })?;
        Ok(TlogWriter {
            path,
            taps: Arc::new(Mutex::new(Some(to_disk.clone()))),
            to_disk,
            worker,
            frames: 0,
            health,
        })
    }

    /// The file this log writes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Why the log stopped, once it has (shared: keep it to ask later).
    pub fn health(&self) -> TlogHealth {
        self.health.clone()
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
        let file = out.out.into_inner().map_err(|e| TlogError::Write {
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
    fn a_log_past_its_budget_stops_says_why_and_keeps_whole_records() {
        let dir = tempfile::tempdir().unwrap();
        let keep = Keep {
            count: 10,
            bytes: 200,
        };
        let mut w = TlogWriter::open(dir.path(), keep).unwrap();
        assert_eq!(w.path(), dir.path().join("00000001.tlog"));
        let health = w.health();
        let frame = [0xFE, 0, 9, 1, 1, 0, 0xAA, 0xBB];
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        // 16 bytes a record: the 13th does not fit in 200.
        while health.failure().is_none() {
            assert!(
                std::time::Instant::now() < deadline,
                "the budget never stopped the log"
            );
            let _ = w.write_frame(1, &frame);
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let why = health.failure().unwrap();
        assert!(
            why.contains("tlog_keep_bytes") && why.contains("00000001.tlog"),
            "{why}"
        );
        // Whole records up to the budget reach the file (the writer's buffer is flushed when
        // its thread ends: finish waits for that).
        assert!(w.finish().is_err());
        let len = std::fs::metadata(dir.path().join("00000001.tlog"))
            .unwrap()
            .len();
        assert_eq!(len, 12 * 16);
    }

    #[test]
    fn an_unwritable_directory_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no-such-dir/");
        let e = TlogWriter::open(&missing, Keep::default()).err().unwrap();
        assert!(e.to_string().contains("no-such-dir"), "{e}");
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
