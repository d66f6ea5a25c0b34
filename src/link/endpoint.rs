//! [`Link`]: any of leeway's link kinds behind one type, what the daemon flies on. UDP
//! ([`UdpLink`]: multi-peer `udpin:`, fixed-peer `udpout:`), TCP and serial ([`StreamLink`]:
//! `tcpin:` with any number of clients, `tcpout:` and `serial:` reconnecting with backoff).
//! All share the frame parser, signing, [`LinkStats`] and `.tlog` recording; a received batch
//! is one datagram's or one read's accepted frames.

use super::address::Address;
use super::dialect::MavMessage;
use super::frame::{Frame, RawCommandAck};
use super::shared::{LinkConfig, LinkCore, LinkError, LinkStats};
use super::stream::StreamLink;
use super::tlog::TlogWriter;
use super::udp::UdpLink;
use mavlink::MavHeader;
use std::net::SocketAddr;
use std::time::Duration;

/// A MAVLink endpoint of any kind.
// Two or three of these live per process, each behind an `Arc`: boxing the larger variant
// would buy nothing.
#[allow(clippy::large_enum_variant)]
pub enum Link {
    Udp(UdpLink),
    Stream(StreamLink),
}

impl From<UdpLink> for Link {
    fn from(l: UdpLink) -> Self {
        Link::Udp(l)
    }
}

impl From<StreamLink> for Link {
    fn from(l: StreamLink) -> Self {
        Link::Stream(l)
    }
}

impl Link {
    /// The state every kind keeps the same way: ids, sequence, signing, counters, tlog.
    pub fn core(&self) -> &LinkCore {
        match self {
            Link::Udp(u) => u.core(),
            Link::Stream(s) => s.core(),
        }
    }

    /// Open any address form: `udpin:`, `udpout:`, `tcpin:`, `tcpout:`, `serial:PATH:BAUD`.
    pub async fn open(address: &Address, config: LinkConfig) -> Result<Self, LinkError> {
        match address {
            Address::UdpIn(_) | Address::UdpOut(_) => {
                Ok(Link::Udp(UdpLink::open(address, config).await?))
            }
            _ => Ok(Link::Stream(StreamLink::open(address, config).await?)),
        }
    }

    /// The UDP link inside, if it is one.
    pub fn as_udp(&self) -> Option<&UdpLink> {
        match self {
            Link::Udp(u) => Some(u),
            Link::Stream(_) => None,
        }
    }

    /// The stream link inside, if it is one.
    pub fn as_stream(&self) -> Option<&StreamLink> {
        match self {
            Link::Udp(_) => None,
            Link::Stream(s) => Some(s),
        }
    }

    /// The local address: the bound UDP socket, or a `tcpin:` listener. A `tcpout:` or serial
    /// link has none to offer (an `Unsupported` error).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        match self {
            Link::Udp(u) => u.local_addr(),
            Link::Stream(s) => s.local_addr().ok_or_else(|| {
                std::io::Error::new(
                    std::io::ErrorKind::Unsupported,
                    format!("{} has no local socket address", s.address()),
                )
            }),
        }
    }

    pub fn stats(&self) -> LinkStats {
        self.core().stats()
    }

    /// Record every accepted and every sent frame into `writer` from now on.
    pub fn set_tlog(&self, writer: TlogWriter) {
        self.core().set_tlog(writer);
    }

    /// Keep `health` as this link's log's (a log that could not even be started).
    pub fn set_tlog_health(&self, health: crate::link::TlogHealth) {
        self.core().set_tlog_health(health);
    }

    /// Why this link's tlog stopped recording, once it has.
    pub fn tlog_failure(&self) -> Option<String> {
        self.core().tlog_failure()
    }

    /// Record every frame this link encodes as its own into another link's tlog.
    pub fn set_tlog_tap(&self, tap: crate::link::TlogTap) {
        self.core().set_tlog_tap(tap);
    }

    /// Stop recording, write what is queued and sync the log.
    pub fn finish_tlog(&self) -> Result<Option<std::path::PathBuf>, LinkError> {
        self.core().finish_tlog()
    }

    /// The next batch of accepted frames (a datagram's, or a read's). Cancel-safe.
    pub async fn recv(&self) -> Result<Vec<Frame>, LinkError> {
        match self {
            Link::Udp(u) => Ok(u.recv().await?.frames),
            Link::Stream(s) => s.recv().await,
        }
    }

    /// [`Link::recv`] with the sender: the UDP peer's address (none on a stream link, whose
    /// reads are not told apart by client).
    pub async fn recv_from(&self) -> Result<(Option<SocketAddr>, Vec<Frame>), LinkError> {
        match self {
            Link::Udp(u) => {
                let d = u.recv().await?;
                Ok((Some(d.from), d.frames))
            }
            Link::Stream(s) => Ok((None, s.recv().await?)),
        }
    }

    pub fn encode(&self, msg: &MavMessage) -> Vec<u8> {
        self.core().encode(msg)
    }

    pub fn encode_as(&self, header: MavHeader, msg: &MavMessage) -> Vec<u8> {
        self.core().encode_as(header, msg)
    }

    pub fn encode_raw_ack(&self, ack: &RawCommandAck) -> Vec<u8> {
        self.core().encode_raw_ack(ack)
    }

    /// Send our `msg` to every peer / connection; returns how many it reached. A UDP peer
    /// that speaks MAVLink 1 gets it in MAVLink 1 where it fits ([`UdpLink::broadcast`]); a
    /// stream link's connections get MAVLink 2.
    pub async fn broadcast(&self, msg: &MavMessage) -> usize {
        match self {
            Link::Udp(u) => u.broadcast(msg).await,
            Link::Stream(s) => s.broadcast(msg).await,
        }
    }

    /// Our [`RawCommandAck`] to every peer / connection, each in its version as
    /// [`Link::broadcast`].
    pub async fn broadcast_raw_ack(&self, ack: &RawCommandAck) -> usize {
        match self {
            Link::Udp(u) => {
                let frames = self.core().encode_raw_ack_versions(ack, u.any_v1());
                u.broadcast_versions(&frames).await
            }
            Link::Stream(s) => s.broadcast_frame(&self.encode_raw_ack(ack)).await,
        }
    }

    /// [`Link::broadcast`] for an encoded frame.
    pub async fn broadcast_frame(&self, bytes: &[u8]) -> usize {
        match self {
            Link::Udp(u) => u.broadcast_frame(bytes).await,
            Link::Stream(s) => s.broadcast_frame(bytes).await,
        }
    }

    /// Wait (at most `limit`) until what was sent is on the wire. A UDP send is on the wire
    /// when it returns; a stream link's writers are drained and flushed.
    pub async fn flush(&self, limit: Duration) {
        if let Link::Stream(s) = self {
            s.flush(limit).await;
        }
    }
}
