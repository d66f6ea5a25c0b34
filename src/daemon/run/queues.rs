//! The send side of each link: a sender task fed through bounded queues, so the control loop
//! never waits on a socket and a full queue drops (and counts) a message rather than stall.

use crate::link::dialect::MavMessage;
use crate::link::{Link, MavHeader};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;

/// Depth of each link's send queue.
const SEND_QUEUE: usize = 1024;

/// What a sender task puts on its link.
pub(super) enum Out {
    /// Our own message (our header).
    Own(MavMessage),
    /// Someone else's, forwarded under their header.
    Forward(MavHeader, MavMessage),
    /// Our own, under the header a profile chose (the RC-override system id).
    OwnAs(MavHeader, MavMessage),
    /// Bytes forwarded as they came.
    Raw(Vec<u8>),
    /// A marker in the own queue: answered once every own message queued before it is on
    /// the wire (the link flushed).
    Flush(tokio::sync::oneshot::Sender<()>),
}

/// A link's send queues: our own messages (setpoints, commands, replies) in a queue of their
/// own that the sender always serves first, so a flood of forwarded traffic can neither
/// delay nor crowd out the setpoints.
#[derive(Clone)]
pub(super) struct Sender {
    own: mpsc::Sender<Out>,
    forwarded: mpsc::Sender<Out>,
    /// Shared by every queue of both links: what the summary reports as dropped.
    dropped: Arc<AtomicU64>,
}

impl Sender {
    /// Queue `out` without waiting; a full queue drops it and counts the drop.
    pub(super) fn send(&self, out: Out) {
        let q = match out {
            Out::Own(_) | Out::OwnAs(..) | Out::Flush(_) => &self.own,
            _ => &self.forwarded,
        };
        if q.try_send(out).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Queue one of our own messages.
    pub(super) fn own(&self, m: MavMessage) {
        self.send(Out::Own(m));
    }

    /// Wait (at most `limit`) until the own messages queued so far are on the wire.
    pub(super) async fn drain(&self, limit: Duration) {
        let (ack, done) = tokio::sync::oneshot::channel();
        if self.own.try_send(Out::Flush(ack)).is_ok() {
            let _ = tokio::time::timeout(limit, done).await;
        }
    }
}

/// Start `link`'s sender task; drops are counted in `dropped`.
pub(super) fn spawn_sender(link: Arc<Link>, dropped: Arc<AtomicU64>, drain: Duration) -> Sender {
    let (own, mut own_rx) = mpsc::channel::<Out>(SEND_QUEUE);
    let (forwarded, mut fwd_rx) = mpsc::channel::<Out>(SEND_QUEUE);
    tokio::spawn(async move {
        loop {
            let out = tokio::select! {
                biased;
                Some(o) = own_rx.recv() => o,
                Some(o) = fwd_rx.recv() => o,
                else => break,
            };
            let bytes = match out {
                Out::Own(m) => link.encode(&m),
                Out::Forward(h, m) | Out::OwnAs(h, m) => link.encode_as(h, &m),
                Out::Raw(b) => b,
                Out::Flush(ack) => {
                    link.flush(drain).await;
                    let _ = ack.send(());
                    continue;
                }
            };
            link.broadcast_frame(&bytes).await;
        }
    });
    Sender {
        own,
        forwarded,
        dropped,
    }
}
