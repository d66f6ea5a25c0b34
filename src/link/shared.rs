//! What every transport shares (after rust-mavlink's `connection_shared.rs`): how a link
//! presents itself ([`LinkConfig`]), its counters ([`LinkStats`]), why it fails
//! ([`LinkError`]), and [`LinkCore`], the state behind those: our ids and the outgoing
//! sequence, the signing key, the counters and the `.tlog` recorder. [`super::UdpLink`] and
//! [`super::StreamLink`] each hold one core and add only what differs: sockets, peers,
//! connections.

use super::address::Address;
use super::dialect::MavMessage;
use super::frame::{self, ParseCounts, RawCommandAck};
use super::peers::PeerLimits;
use super::signing::Signing;
use super::tlog::{now_epoch_us, TlogError, TlogHealth, TlogTap, TlogWriter};
use mavlink::{MavHeader, MavlinkVersion};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Mutex;
use std::time::Duration;

/// How a link presents itself and whom it trusts.
#[derive(Debug)]
pub struct LinkConfig {
    /// Our MAVLink system id (in every frame we send).
    pub system_id: u8,
    /// Our MAVLink component id.
    pub component_id: u8,
    /// A `udpin` peer silent this long is forgotten (no more telemetry to it).
    pub peer_expiry: Duration,
    /// Sign what we send and accept only signed frames.
    pub signing: Option<Signing>,
    /// `udpin`: how many peers at once, and how fast each may send ([`PeerLimits`]).
    pub peer_limits: PeerLimits,
    /// `udpin`: sent to each new peer once, when it is added to the table (the daemon's
    /// "ground link is open" warning).
    pub hello: Option<MavMessage>,
}

impl LinkConfig {
    /// A link for `system_id`/`component_id`, peers kept 10 s, no cap on them, no signing.
    pub fn new(system_id: u8, component_id: u8) -> Self {
        LinkConfig {
            system_id,
            component_id,
            peer_expiry: Duration::from_secs(10),
            signing: None,
            peer_limits: PeerLimits::UNLIMITED,
            hello: None,
        }
    }
}

/// Counters of a link's traffic since it was opened.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Datagrams received (reads, on a stream link).
    pub rx_datagrams: u64,
    /// Frames accepted.
    pub rx_frames: u64,
    /// Junk byte runs, bad checksums and truncated frames.
    pub rx_bad: u64,
    /// Of `rx_frames`, those of a message id the dialect does not know (framed by their
    /// length, forwarded as they came; [`super::frame::Content::Unknown`]).
    pub rx_unknown: u64,
    /// Unsigned frames refused because signing is on.
    pub rx_unsigned: u64,
    /// Signed frames that failed verification.
    pub rx_bad_signature: u64,
    /// Socket receive errors survived (e.g. ICMP port unreachable reported as a refusal).
    pub rx_errors: u64,
    pub tx_frames: u64,
    pub tx_errors: u64,
    /// Peers dropped after `peer_expiry` of silence.
    pub peers_expired: u64,
    /// Datagrams from newcomers refused because the peer table was full of live peers.
    pub peers_refused: u64,
    /// Frames dropped because their peer sent over its rate limit.
    pub rx_rate_limited: u64,
    /// Stream links: connections established (accepted clients for `tcpin:`).
    pub connects: u64,
    /// Stream links: connections lost (peer closed, read or write error).
    pub drops: u64,
    /// `tcpout:` / `serial:`: connections re-established after a drop.
    pub reconnects: u64,
}

/// Why a link could not be opened or used.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("cannot bind UDP socket {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        source: std::io::Error,
    },
    #[error("`{0}` is not a UDP address (expected udpin: or udpout:)")]
    NotUdp(Address),
    #[error("`{0}` is not a stream address (expected tcpin:, tcpout: or serial:)")]
    NotStream(Address),
    #[error("cannot listen on TCP {addr}: {source}")]
    Listen {
        addr: SocketAddr,
        source: std::io::Error,
    },
    #[error("cannot open serial device {path} at {baud} baud: {reason}")]
    Serial {
        path: String,
        baud: u32,
        reason: String,
    },
    #[error("the link's tasks have stopped")]
    Closed,
    #[error("UDP receive failed: {0}")]
    Recv(std::io::Error),
    #[error("UDP send to {peer} failed: {source}")]
    Send {
        peer: SocketAddr,
        source: std::io::Error,
    },
    #[error(transparent)]
    Tlog(#[from] TlogError),
}

/// One of our own messages encoded for peers of either MAVLink version: MAVLink 2, and, when
/// asked for, MAVLink 1 where the message fits it (an id below 256, the link unsigned). Both
/// carry the same sequence number: each peer gets one of them, so its sequence has no gaps.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Versions {
    pub v2: Vec<u8>,
    pub v1: Option<Vec<u8>>,
}

impl Versions {
    /// The frame for a peer that speaks `version`: its own where there is one, else MAVLink 2
    /// (a message MAVLink 1 cannot carry).
    pub fn for_peer(&self, version: MavlinkVersion) -> &[u8] {
        match (version, &self.v1) {
            (MavlinkVersion::V1, Some(v1)) => v1,
            _ => &self.v2,
        }
    }
}

/// Lock one of the links' small locks. A panic elsewhere while holding one leaves plain data
/// behind: keep serving rather than propagate the poison.
pub(super) fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The state every transport keeps the same way. All methods take `&self`: one task receives
/// while others send.
pub struct LinkCore {
    config: LinkConfig,
    stats: Mutex<LinkStats>,
    /// The sequence number of our next frame.
    seq: AtomicU8,
    /// Where accepted and sent frames are recorded, while recording.
    tlog: Mutex<Option<TlogWriter>>,
    /// Why the tlog stopped, kept after the writer is dropped.
    tlog_health: Mutex<Option<TlogHealth>>,
    /// Where the frames this link encodes as its own (our ids: not a router's forwards) are
    /// recorded into another link's tlog, once each however many peers they go to.
    tap: Mutex<Option<TlogTap>>,
}

impl LinkCore {
    pub fn new(config: LinkConfig) -> Self {
        LinkCore {
            config,
            stats: Mutex::new(LinkStats::default()),
            seq: AtomicU8::new(0),
            tlog: Mutex::new(None),
            tlog_health: Mutex::new(None),
            tap: Mutex::new(None),
        }
    }

    pub fn config(&self) -> &LinkConfig {
        &self.config
    }

    /// The counters so far.
    pub fn stats(&self) -> LinkStats {
        *lock(&self.stats)
    }

    /// Change the counters (one short lock).
    pub fn count(&self, f: impl FnOnce(&mut LinkStats)) {
        f(&mut lock(&self.stats));
    }

    /// Count one parse of `reads` datagrams or reads.
    pub fn count_rx(&self, c: &ParseCounts, reads: u64) {
        self.count(|s| {
            s.rx_datagrams += reads;
            s.rx_frames += c.frames;
            s.rx_bad += c.bad;
            s.rx_unknown += c.unknown;
            s.rx_unsigned += c.unsigned;
            s.rx_bad_signature += c.bad_signature;
        });
    }

    /// Count a frame put on the wire, and record it.
    pub fn sent(&self, frame: &[u8]) {
        self.count(|s| s.tx_frames += 1);
        self.record(frame);
    }

    /// Record every accepted and every sent frame into `writer` from now on.
    pub fn set_tlog(&self, writer: TlogWriter) {
        *lock(&self.tlog_health) = Some(writer.health());
        *lock(&self.tlog) = Some(writer);
    }

    /// Keep `health` as this link's log's (a log that could not even be started).
    pub fn set_tlog_health(&self, health: TlogHealth) {
        *lock(&self.tlog_health) = Some(health);
    }

    /// Why this link's tlog stopped recording, once it has.
    pub fn tlog_failure(&self) -> Option<String> {
        lock(&self.tlog_health).as_ref().and_then(|h| h.failure())
    }

    /// Record every frame this link encodes as its own into `tap` (another link's tlog).
    pub fn set_tlog_tap(&self, tap: TlogTap) {
        *lock(&self.tap) = Some(tap);
    }

    fn tapped(&self, frame: Vec<u8>) -> Vec<u8> {
        if let Some(t) = lock(&self.tap).as_ref() {
            t.record(&frame);
        }
        frame
    }

    /// Stop recording, write what is queued and sync the log.
    pub fn finish_tlog(&self) -> Result<Option<std::path::PathBuf>, LinkError> {
        match lock(&self.tlog).take() {
            Some(w) => Ok(Some(w.finish()?)),
            None => Ok(None),
        }
    }

    /// Record one frame (accepted or sent) while recording; a failing recorder is stopped,
    /// said once, and the link goes on.
    pub fn record(&self, frame: &[u8]) {
        let mut t = lock(&self.tlog);
        if let Some(w) = t.as_mut() {
            if let Err(e) = w.write_frame(now_epoch_us(), frame) {
                tracing::warn!("{e}; tlog recording stopped");
                *t = None;
            }
        }
    }

    fn next_header(&self) -> MavHeader {
        MavHeader {
            system_id: self.config.system_id as u32,
            component_id: self.config.component_id,
            sequence: self.seq.fetch_add(1, Ordering::Relaxed),
        }
    }

    /// Encode `msg` as a MAVLink 2 frame with our ids and the next sequence number.
    pub fn encode(&self, msg: &MavMessage) -> Vec<u8> {
        self.tapped(frame::encode(
            self.next_header(),
            msg,
            self.config.signing.as_ref(),
        ))
    }

    /// [`LinkCore::encode`] for peers of either version ([`Versions`]; the MAVLink 1 frame
    /// only when `v1` is asked for and the link is unsigned). The tap records the MAVLink 2
    /// frame, once.
    pub fn encode_versions(&self, msg: &MavMessage, v1: bool) -> Versions {
        let header = self.next_header();
        let v1 = if v1 && self.config.signing.is_none() {
            frame::encode_v1(header, msg)
        } else {
            None
        };
        Versions {
            v2: self.tapped(frame::encode(header, msg, self.config.signing.as_ref())),
            v1,
        }
    }

    /// [`LinkCore::encode_raw_ack`] for peers of either version (as
    /// [`LinkCore::encode_versions`]).
    pub fn encode_raw_ack_versions(&self, ack: &RawCommandAck, v1: bool) -> Versions {
        let header = self.next_header();
        let v1 =
            (v1 && self.config.signing.is_none()).then(|| frame::encode_raw_ack_v1(header, ack));
        Versions {
            v2: self.tapped(frame::encode_raw_ack(
                header,
                ack,
                self.config.signing.as_ref(),
            )),
            v1,
        }
    }

    /// Encode `msg` under another sender's `header` (keeping its ids and sequence), signed
    /// with this link's key if it has one: what a router does when it forwards a message.
    pub fn encode_as(&self, header: MavHeader, msg: &MavMessage) -> Vec<u8> {
        frame::encode(header, msg, self.config.signing.as_ref())
    }

    /// Encode a [`RawCommandAck`] (for command ids the dialect does not list).
    pub fn encode_raw_ack(&self, ack: &RawCommandAck) -> Vec<u8> {
        self.tapped(frame::encode_raw_ack(
            self.next_header(),
            ack,
            self.config.signing.as_ref(),
        ))
    }
}
