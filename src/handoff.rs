//! A bounded, lossy hand-off of bytes to a writer thread, so that code on the flight path
//! never waits on a file or a terminal: the `.tlog` ([`crate::link::TlogWriter`]) and the
//! daemon's log lines ([`LogWriter`]) go through one.
//!
//! [`Handoff::send`] queues the bytes and returns at once; a full queue (the sink slower than
//! the traffic, or stuck: a full disk, a pipe nobody reads) drops them and counts the drop
//! instead of blocking. The writer thread flushes the sink after each batch, and every
//! [`IDLE_FLUSH`] when there is nothing to write. It owns the
//! sink; [`Worker::finish`] ends it and hands
//! the sink back with the first write error, if any.

use std::io::{self, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

enum Msg {
    Bytes(Vec<u8>),
    /// Answer on this channel once everything sent before is written and flushed.
    Flush(SyncSender<()>),
}

/// Why [`Handoff::send`] did not queue the bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// The queue was full: the bytes are dropped (and counted).
    Full,
    /// The writer thread has stopped (a write failed): see [`Worker::finish`].
    Stopped,
}

/// The sending side (cheap to clone).
#[derive(Debug, Clone)]
pub struct Handoff {
    tx: SyncSender<Msg>,
    dropped: Arc<AtomicU64>,
}

/// The writer thread.
#[derive(Debug)]
pub struct Worker<W> {
    thread: JoinHandle<io::Result<W>>,
}

/// Start a writer thread named `name` that owns `sink`, with room for `capacity` pending
/// writes.
pub fn spawn<W: Write + Send + 'static>(
    sink: W,
    capacity: usize,
    name: &str,
) -> io::Result<(Handoff, Worker<W>)> {
    let (tx, rx) = mpsc::sync_channel(capacity);
    let thread = std::thread::Builder::new()
        .name(name.to_string())
        .spawn(move || write_all(sink, rx))?;
    let dropped = Arc::new(AtomicU64::new(0));
    Ok((Handoff { tx, dropped }, Worker { thread }))
}

/// After draining the queue the writer thread pauses this long, so that writes gather and
/// a sender almost never has to wake it (one wake-up per batch, not per frame: at 10× a
/// tlog gets ~800 frames/s, and waking per frame cost the daemon as much CPU as its own
/// control loop).
const BATCH_PAUSE: Duration = Duration::from_millis(10);

/// With nothing to write the thread still flushes the sink this often.
pub const IDLE_FLUSH: Duration = Duration::from_millis(250);

fn write_all<W: Write>(mut sink: W, rx: Receiver<Msg>) -> io::Result<W> {
    let handle = |msg: Msg, sink: &mut W| -> io::Result<()> {
        match msg {
            Msg::Bytes(b) => sink.write_all(&b),
            Msg::Flush(done) => {
                sink.flush()?;
                let _ = done.try_send(());
                Ok(())
            }
        }
    };
    loop {
        let first = match rx.recv_timeout(IDLE_FLUSH) {
            Ok(m) => m,
            // Nothing new: flush anyway, so a sink that syncs on a schedule (the tlog's
            // [`crate::link::tlog`] file) gets its last batch to the disk while all is quiet.
            Err(RecvTimeoutError::Timeout) => {
                sink.flush()?;
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => break,
        };
        handle(first, &mut sink)?;
        while let Ok(msg) = rx.try_recv() {
            handle(msg, &mut sink)?;
        }
        // Each batch reaches the sink's file before the pause: a process that dies keeps
        // everything but the batch being gathered (a tlog survives a crash).
        sink.flush()?;
        std::thread::sleep(BATCH_PAUSE);
    }
    sink.flush()?;
    Ok(sink)
}

impl Handoff {
    /// Queue `bytes` for the sink; never blocks.
    pub fn send(&self, bytes: Vec<u8>) -> Result<(), Refused> {
        match self.tx.try_send(Msg::Bytes(bytes)) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                Err(Refused::Full)
            }
            Err(TrySendError::Disconnected(_)) => Err(Refused::Stopped),
        }
    }

    /// Writes dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Wait (at most `timeout`, for shutdown paths only) until everything sent so far is
    /// written and flushed; false if that did not happen in time.
    pub fn flush(&self, timeout: Duration) -> bool {
        let (done_tx, done_rx) = mpsc::sync_channel(1);
        let deadline = std::time::Instant::now() + timeout;
        let mut msg = Msg::Flush(done_tx);
        // The queue may be full: retry until the deadline rather than block on it.
        loop {
            match self.tx.try_send(msg) {
                Ok(()) => break,
                Err(TrySendError::Full(m)) if std::time::Instant::now() < deadline => {
                    msg = m;
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(_) => return false,
            }
        }
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        done_rx.recv_timeout(left).is_ok()
    }
}

impl<W> Worker<W> {
    /// Close `handoff` (the last sender: clones keep the thread alive), wait for the thread
    /// to write what is queued, and return the sink, or the first write error.
    pub fn finish(self, handoff: Handoff) -> io::Result<W> {
        drop(handoff);
        self.thread
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the writer thread panicked")))
    }

    /// Whether the thread has stopped (only after a write error, while a sender lives).
    pub fn is_finished(&self) -> bool {
        self.thread.is_finished()
    }
}

/// A `tracing_subscriber` writer that hands each formatted event to a [`Handoff`]: logging
/// never blocks the caller, even when stderr is a pipe nobody reads.
#[derive(Debug, Clone)]
pub struct LogWriter(pub Handoff);

/// One event's bytes, handed off when the event is formatted (on drop).
pub struct LogLine {
    buf: Vec<u8>,
    to: Handoff,
}

impl Write for LogLine {
    fn write(&mut self, b: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Drop for LogLine {
    fn drop(&mut self) {
        if !self.buf.is_empty() {
            let _ = self.to.send(std::mem::take(&mut self.buf));
        }
    }
}

impl<'a> tracing_subscriber::fmt::MakeWriter<'a> for LogWriter {
    type Writer = LogLine;
    fn make_writer(&'a self) -> LogLine {
        LogLine {
            buf: Vec::new(),
            to: self.0.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// A sink whose every write first waits for a token from the test, and says when it is
    /// waiting: a stuck disk or an unread pipe, under the test's control.
    struct Gate {
        entered: SyncSender<()>,
        tokens: Receiver<()>,
        out: Arc<Mutex<Vec<u8>>>,
    }

    impl Write for Gate {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            let _ = self.entered.try_send(());
            self.tokens
                .recv_timeout(Duration::from_secs(30))
                .map_err(|_| io::Error::other("no token"))?;
            self.out.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    /// The gate, its "entered" signal, its token supply, and what it let through.
    type GateParts = (Gate, Receiver<()>, SyncSender<()>, Arc<Mutex<Vec<u8>>>);

    fn gate() -> GateParts {
        let (entered, entered_rx) = mpsc::sync_channel(100);
        let (tok_tx, tokens) = mpsc::sync_channel(100);
        let out = Arc::new(Mutex::new(Vec::new()));
        let g = Gate {
            entered,
            tokens,
            out: out.clone(),
        };
        (g, entered_rx, tok_tx, out)
    }

    /// Run `f` on a thread and wait (bounded) for it: a send that blocked would time out.
    fn returns_promptly(f: impl FnOnce() + Send + 'static) {
        let (done_tx, done_rx) = mpsc::channel();
        std::thread::spawn(move || {
            f();
            let _ = done_tx.send(());
        });
        assert!(
            done_rx.recv_timeout(Duration::from_secs(20)).is_ok(),
            "sending blocked on a stuck sink"
        );
    }

    #[test]
    fn a_stuck_sink_never_blocks_the_sender_and_drops_are_counted() {
        let (g, entered, tokens, out) = gate();
        let (h, worker) = spawn(g, 4, "test-writer").unwrap();
        h.send(b"a".to_vec()).unwrap();
        // The thread holds "a" inside the stuck write; 4 more fit in the queue.
        entered.recv_timeout(Duration::from_secs(20)).unwrap();
        let h2 = h.clone();
        returns_promptly(move || {
            let r: Vec<_> = (b'b'..=b'k').map(|c| h2.send(vec![c])).collect();
            assert_eq!(r.iter().filter(|x| x.is_ok()).count(), 4);
            assert!(r[4..].iter().all(|x| *x == Err(Refused::Full)));
        });
        assert_eq!(h.dropped(), 6);
        for _ in 0..5 {
            tokens.send(()).unwrap();
        }
        worker.finish(h).unwrap();
        assert_eq!(*out.lock().unwrap(), b"abcde");
    }

    #[test]
    fn a_failed_write_stops_the_thread_and_comes_back_from_finish() {
        #[derive(Debug)]
        struct Broken;
        impl Write for Broken {
            fn write(&mut self, _: &[u8]) -> io::Result<usize> {
                Err(io::Error::other("disk on fire"))
            }
            fn flush(&mut self) -> io::Result<()> {
                Ok(())
            }
        }
        let (h, worker) = spawn(Broken, 4, "test-writer").unwrap();
        let _ = h.send(b"x".to_vec());
        for _ in 0..2000 {
            if worker.is_finished() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(worker.is_finished());
        assert_eq!(h.send(b"y".to_vec()), Err(Refused::Stopped));
        let e = worker.finish(h).unwrap_err();
        assert!(e.to_string().contains("disk on fire"), "{e}");
    }

    #[test]
    fn tracing_into_a_stuck_terminal_returns_and_flush_gives_up_in_time() {
        use tracing_subscriber::fmt;
        let (g, entered, tokens, out) = gate();
        let (h, _worker) = spawn(g, 8, "test-log").unwrap();
        let subscriber = fmt()
            .with_writer(LogWriter(h.clone()))
            .with_ansi(false)
            .finish();
        let h2 = h.clone();
        returns_promptly(move || {
            tracing::subscriber::with_default(subscriber, || {
                for i in 0..200 {
                    tracing::info!(i, "decision");
                }
            });
            // The sink is stuck: flushing gives up after its timeout instead of hanging.
            assert!(!h2.flush(Duration::from_millis(50)));
        });
        entered.recv_timeout(Duration::from_secs(20)).unwrap();
        assert!(h.dropped() >= 200 - 1 - 8, "{}", h.dropped());
        // Released, the first event and those queued come out whole.
        for _ in 0..100 {
            tokens.send(()).unwrap();
        }
        assert!(h.flush(Duration::from_secs(20)));
        let text = String::from_utf8(out.lock().unwrap().clone()).unwrap();
        assert!(text.contains("decision i=0"), "{text}");
        assert!(text.lines().all(|l| l.contains("decision")), "{text}");
    }
}
