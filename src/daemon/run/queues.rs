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

/// What full queues dropped, by kind (shared by every queue of both links), since which
/// kind tells whether a drop matters: our own messages and the inbound ones (the vehicle's
/// acks and stick reports, the stations' requests) must never go; forwarded traffic is
/// shed when a peer cannot keep up, by design (ours is served first).
#[derive(Debug, Default)]
pub(super) struct Drops {
    pub own: AtomicU64,
    pub forwarded: AtomicU64,
    pub inbound: AtomicU64,
}

impl Drops {
    /// One more `kind` dropped.
    pub fn count(kind: &AtomicU64) {
        kind.fetch_add(1, Ordering::Relaxed);
    }

    /// The counts so far.
    pub fn snapshot(&self) -> Dropped {
        Dropped {
            own: self.own.load(Ordering::Relaxed),
            forwarded: self.forwarded.load(Ordering::Relaxed),
            inbound: self.inbound.load(Ordering::Relaxed),
        }
    }
}

/// Messages dropped on a full queue, by kind (see [`Drops`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Dropped {
    /// Ours (setpoints, commands, replies, texts) to either link.
    pub own: u64,
    /// Forwarded from one link to the other.
    pub forwarded: u64,
    /// Received and not taken up: acks, stick reports, takeovers, requests.
    pub inbound: u64,
}

impl Dropped {
    pub fn total(&self) -> u64 {
        self.own + self.forwarded + self.inbound
    }
}

impl std::fmt::Display for Dropped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} messages dropped (own {}, forwarded {}, inbound {})",
            self.total(),
            self.own,
            self.forwarded,
            self.inbound
        )
    }
}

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
    /// Our own `COMMAND_ACK` for a command id the dialect does not list.
    OwnRawAck(crate::link::RawCommandAck),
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
    dropped: Arc<Drops>,
}

impl Sender {
    /// Queue `out` without waiting; a full queue drops it and counts the drop.
    pub(super) fn send(&self, out: Out) {
        let (q, kind) = match out {
            Out::Own(_) | Out::OwnAs(..) | Out::OwnRawAck(_) | Out::Flush(_) => {
                (&self.own, &self.dropped.own)
            }
            _ => (&self.forwarded, &self.dropped.forwarded),
        };
        if q.try_send(out).is_err() {
            Drops::count(kind);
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
pub(super) fn spawn_sender(link: Arc<Link>, dropped: Arc<Drops>, drain: Duration) -> Sender {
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
            // Our own messages go to each peer in the MAVLink version it speaks; forwarded
            // ones as they are.
            let bytes = match out {
                Out::Own(m) => {
                    link.broadcast(&m).await;
                    continue;
                }
                Out::OwnRawAck(a) => {
                    link.broadcast_raw_ack(&a).await;
                    continue;
                }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A full queue drops and counts by kind: own messages apart from forwarded ones.
    #[test]
    fn a_full_queue_counts_its_drops_by_kind() {
        let (own, _own_rx) = mpsc::channel::<Out>(1);
        let (forwarded, _fwd_rx) = mpsc::channel::<Out>(2);
        let drops = Arc::new(Drops::default());
        let s = Sender {
            own,
            forwarded,
            dropped: drops.clone(),
        };
        for _ in 0..3 {
            s.own(MavMessage::HEARTBEAT(Default::default()));
        }
        for _ in 0..5 {
            s.send(Out::Raw(vec![0xfd]));
        }
        Drops::count(&drops.inbound);
        let d = drops.snapshot();
        assert_eq!((d.own, d.forwarded, d.inbound), (2, 3, 1));
        assert_eq!(d.total(), 6);
        assert_eq!(
            d.to_string(),
            "6 messages dropped (own 2, forwarded 3, inbound 1)"
        );
    }
}
