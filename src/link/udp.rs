//! A UDP MAVLink endpoint that serves several peers at once (the crate's `udpin:` answers only
//! the last sender). It owns a tokio `UdpSocket`, splits datagrams into frames with
//! [`super::frame`], remembers every peer that sent a valid frame, and sends to one peer or to
//! all. In `udpout` mode the one peer is fixed. All methods take `&self`, so one task can
//! receive while others send through an `Arc<UdpLink>`.

use super::address::Address;
use super::burst;
use super::dialect::MavMessage;
use super::frame::{self, Frame, RawCommandAck};
use super::peers::{Peer, PeerTable, Touch};
use super::shared::{lock, LinkCore, Versions};
pub use super::shared::{LinkConfig, LinkError, LinkStats};
use super::tlog::TlogWriter;
use mavlink::{MavHeader, MavlinkVersion};
use std::net::SocketAddr;
use std::sync::Mutex;
use std::time::Instant;
use tokio::net::UdpSocket;

/// Room for the largest UDP payload (65 507 bytes over IPv4, 65 527 over IPv6).
const MAX_DATAGRAM: usize = 65_536;

/// One datagram's worth of accepted frames.
#[derive(Debug, Clone)]
pub struct Datagram {
    pub from: SocketAddr,
    pub frames: Vec<Frame>,
}

/// The endpoint.
pub struct UdpLink {
    socket: UdpSocket,
    /// `udpout`: the one peer; `udpin`: none (the peer table answers).
    fixed_peer: Option<SocketAddr>,
    peers: Mutex<PeerTable>,
    /// Ids, sequence, signing, counters, tlog.
    core: LinkCore,
}

impl UdpLink {
    /// Open `udpin:HOST:PORT` (bind there, answer all peers) or `udpout:HOST:PORT` (bind an
    /// ephemeral port, talk to that one peer).
    pub async fn open(address: &Address, config: LinkConfig) -> Result<Self, LinkError> {
        let (bind, fixed_peer) = match address {
            Address::UdpIn(a) => (*a, None),
            Address::UdpOut(peer) => {
                // A loopback peer is answered from loopback only (nothing else can reach the
                // port); any other peer from all interfaces of its address family.
                let ip: std::net::IpAddr = if peer.ip().is_loopback() {
                    peer.ip()
                } else if peer.is_ipv4() {
                    std::net::Ipv4Addr::UNSPECIFIED.into()
                } else {
                    std::net::Ipv6Addr::UNSPECIFIED.into()
                };
                (SocketAddr::new(ip, 0), Some(*peer))
            }
            other => return Err(LinkError::NotUdp(other.clone())),
        };
        let socket = UdpSocket::bind(bind)
            .await
            .map_err(|source| LinkError::Bind { addr: bind, source })?;
        Ok(Self::from_socket(socket, fixed_peer, config))
    }

    /// Wrap an already bound socket (tests bind port 0 and read the port back).
    pub fn from_socket(
        socket: UdpSocket,
        fixed_peer: Option<SocketAddr>,
        config: LinkConfig,
    ) -> Self {
        let table = PeerTable::with_limits(config.peer_expiry, config.peer_limits);
        UdpLink {
            socket,
            fixed_peer,
            peers: Mutex::new(table),
            core: LinkCore::new(config),
        }
    }

    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Ids, sequence, signing, counters, tlog.
    pub fn core(&self) -> &LinkCore {
        &self.core
    }

    pub fn stats(&self) -> LinkStats {
        self.core.stats()
    }

    /// Peers currently answered (the fixed peer in `udpout` mode).
    pub fn peers(&self) -> Vec<SocketAddr> {
        match self.fixed_peer {
            Some(p) => vec![p],
            None => lock(&self.peers).peers().iter().map(|p| p.addr).collect(),
        }
    }

    /// The peer table with last-seen times (empty in `udpout` mode).
    pub fn peer_table(&self) -> Vec<Peer> {
        lock(&self.peers).peers()
    }

    /// Record every accepted and every sent frame into `writer` from now on.
    pub fn set_tlog(&self, writer: TlogWriter) {
        self.core.set_tlog(writer);
    }

    /// Stop recording and move the log into place.
    pub fn finish_tlog(&self) -> Result<Option<std::path::PathBuf>, LinkError> {
        self.core.finish_tlog()
    }

    /// Wait for the next datagram holding at least one accepted frame. Junk, bad frames and
    /// refused frames are counted in [`LinkStats`] and skipped; transient socket errors are
    /// counted and survived. In `udpin` mode, a newcomer's datagram is dropped while the peer
    /// table is full, and a peer's frames over its rate limit are dropped (both counted).
    /// Cancel-safe up to the one-off hello to a new peer (a datagram is either returned or not
    /// taken).
    pub async fn recv(&self) -> Result<Datagram, LinkError> {
        // Read into spare capacity, not a zeroed buffer: a lockstep flight receives a few
        // datagrams every simulated period, and zeroing 64 KiB each time was measurable.
        let mut buf: Vec<u8> = Vec::with_capacity(MAX_DATAGRAM);
        loop {
            buf.clear();
            let (n, from) = match self.socket.recv_buf_from(&mut buf).await {
                Ok(x) => x,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::ConnectionRefused
                            | std::io::ErrorKind::ConnectionReset
                            | std::io::ErrorKind::Interrupted
                    ) =>
                {
                    self.core.count(|s| s.rx_errors += 1);
                    continue;
                }
                Err(e) => return Err(LinkError::Recv(e)),
            };
            let signing = self.core.config().signing.as_ref();
            let (frames, counts) = frame::parse_datagram(&buf[..n], signing);
            self.core.count_rx(&counts, 1);
            if frames.is_empty() {
                continue;
            }
            let mut frames = frames;
            if self.fixed_peer.is_none() && !self.admit(from, &mut frames).await {
                continue;
            }
            for f in &frames {
                self.core.record(&f.raw);
            }
            return Ok(Datagram { from, frames });
        }
    }

    /// Put the sender of `frames` in the peer table and keep the frames its rate allows;
    /// false when nothing is left (refused or over its rate).
    async fn admit(&self, from: SocketAddr, frames: &mut Vec<Frame>) -> bool {
        let now = Instant::now();
        let sys = frames[0].header.system_id as u8;
        // The version it speaks is its last frame's (pymavlink starts in MAVLink 1 and may
        // switch to 2 on the first MAVLink 2 frame it hears).
        let version = frames[frames.len() - 1].version;
        let (touch, kept) = {
            let mut t = lock(&self.peers);
            let touch = t.touch(from, sys, now);
            t.heard(from, version);
            let kept = t.admit(from, frames.len(), now);
            (touch, kept)
        };
        self.core.count(|s| {
            // A refused peer is not in the table, so its bucket kept everything.
            s.rx_rate_limited += (frames.len() - kept) as u64;
            match &touch {
                Touch::Refused => s.peers_refused += 1,
                Touch::New(gone) => s.peers_expired += gone.len() as u64,
                Touch::Known => {}
            }
        });
        match touch {
            Touch::Refused => {
                tracing::debug!(peer = %from, "peer table full: datagram refused");
                return false;
            }
            Touch::New(gone) => {
                for p in gone {
                    tracing::info!(peer = %p.addr, "peer expired");
                }
                tracing::info!(peer = %from, system = sys, "new peer");
                if let Some(hello) = &self.core.config().hello {
                    let v1 = version == MavlinkVersion::V1;
                    let frames = self.core.encode_versions(hello, v1);
                    let _ = self.send_frame_to(from, frames.for_peer(version)).await;
                }
            }
            Touch::Known => {}
        }
        frames.truncate(kept);
        !frames.is_empty()
    }

    /// Encode `msg` as a MAVLink 2 frame with our ids and the next sequence number.
    pub fn encode(&self, msg: &MavMessage) -> Vec<u8> {
        self.core.encode(msg)
    }

    /// Encode `msg` under another sender's `header` (a router's forward), signed with our key.
    pub fn encode_as(&self, header: MavHeader, msg: &MavMessage) -> Vec<u8> {
        self.core.encode_as(header, msg)
    }

    /// Encode a [`RawCommandAck`] (for command ids the dialect does not list).
    pub fn encode_raw_ack(&self, ack: &RawCommandAck) -> Vec<u8> {
        self.core.encode_raw_ack(ack)
    }

    /// Send one already encoded frame to `peer`.
    pub async fn send_frame_to(&self, peer: SocketAddr, bytes: &[u8]) -> Result<(), LinkError> {
        match self.socket.send_to(bytes, peer).await {
            Ok(_) => {
                self.core.sent(bytes);
                Ok(())
            }
            Err(source) => {
                self.core.count(|s| s.tx_errors += 1);
                Err(LinkError::Send { peer, source })
            }
        }
    }

    /// Send a burst of already encoded frames, each to one peer (`Some`) or to every live
    /// peer (`None`, as [`UdpLink::broadcast_frame`]), packed: each peer's frames, in their
    /// order, in as few datagrams of at most [`burst::BURST_DATAGRAM_BYTES`] as hold them
    /// ([`burst::pack`]). Every frame is counted and logged as sent on its own, as one sent
    /// alone is; a failed datagram counts one `tx_errors` and the rest go on. Returns the
    /// datagrams sent.
    pub async fn send_burst(&self, frames: &[(Option<SocketAddr>, Vec<u8>)]) -> usize {
        let everyone: Vec<SocketAddr> = if frames.iter().any(|(to, _)| to.is_none()) {
            self.targets().into_iter().map(|(peer, _)| peer).collect()
        } else {
            Vec::new()
        };
        // Each destination's frames, in order of first appearance.
        let mut by_peer: Vec<(SocketAddr, Vec<&[u8]>)> = Vec::new();
        for (to, f) in frames {
            let peers = match to {
                Some(peer) => std::slice::from_ref(peer),
                None => &everyone[..],
            };
            for &peer in peers {
                match by_peer.iter_mut().find(|(p, _)| *p == peer) {
                    Some((_, list)) => list.push(f),
                    None => by_peer.push((peer, vec![f])),
                }
            }
        }
        let mut sent = 0;
        let mut datagram = Vec::with_capacity(burst::BURST_DATAGRAM_BYTES);
        for (peer, list) in &by_peer {
            let lengths: Vec<usize> = list.iter().map(|f| f.len()).collect();
            for group in burst::pack(&lengths, burst::BURST_DATAGRAM_BYTES) {
                datagram.clear();
                list[group.clone()]
                    .iter()
                    .for_each(|f| datagram.extend_from_slice(f));
                match self.socket.send_to(&datagram, *peer).await {
                    Ok(_) => {
                        sent += 1;
                        list[group].iter().for_each(|f| self.core.sent(f));
                    }
                    Err(_) => self.core.count(|s| s.tx_errors += 1),
                }
            }
        }
        sent
    }

    /// Send `msg` to one peer.
    pub async fn send_to(&self, peer: SocketAddr, msg: &MavMessage) -> Result<(), LinkError> {
        let bytes = self.encode(msg);
        self.send_frame_to(peer, &bytes).await
    }

    /// Send our `msg` to every live peer (first forgetting those silent past the expiry), each
    /// in the MAVLink version it speaks ([`Versions`]); returns how many it reached. A failing
    /// peer is counted in `tx_errors` and does not stop the rest.
    pub async fn broadcast(&self, msg: &MavMessage) -> usize {
        let v1 = self.any_v1();
        let frames = self.core.encode_versions(msg, v1);
        self.broadcast_versions(&frames).await
    }

    /// Whether a live peer speaks MAVLink 1 (so our messages need a MAVLink 1 frame too).
    pub fn any_v1(&self) -> bool {
        self.fixed_peer.is_none()
            && lock(&self.peers)
                .addrs_versions()
                .iter()
                .any(|(_, v)| *v == MavlinkVersion::V1)
    }

    /// Send our own frames ([`Versions`]) to every live peer, each in its version.
    pub async fn broadcast_versions(&self, frames: &Versions) -> usize {
        let mut sent = 0;
        for (peer, version) in self.targets() {
            if self
                .send_frame_to(peer, frames.for_peer(version))
                .await
                .is_ok()
            {
                sent += 1;
            }
        }
        sent
    }

    /// [`UdpLink::broadcast`] for an already encoded frame, to every peer as it is (what a
    /// router forwards).
    pub async fn broadcast_frame(&self, bytes: &[u8]) -> usize {
        let mut sent = 0;
        for (peer, _) in self.targets() {
            if self.send_frame_to(peer, bytes).await.is_ok() {
                sent += 1;
            }
        }
        sent
    }

    /// The live peers and their versions, first forgetting those silent past the expiry (the
    /// fixed peer of `udpout`: MAVLink 2).
    fn targets(&self) -> Vec<(SocketAddr, MavlinkVersion)> {
        match self.fixed_peer {
            Some(p) => vec![(p, MavlinkVersion::V2)],
            None => {
                let mut table = lock(&self.peers);
                let gone = table.expire(Instant::now());
                if !gone.is_empty() {
                    self.core.count(|s| s.peers_expired += gone.len() as u64);
                    for p in gone {
                        tracing::info!(peer = %p.addr, "peer expired");
                    }
                }
                table.addrs_versions()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::signing::Signing;
    use super::*;
    use std::time::Duration;

    fn hb() -> MavMessage {
        super::super::messages::gcs_heartbeat()
    }

    async fn link_on_port0(sys: u8, signing: Option<Signing>) -> UdpLink {
        let mut cfg = LinkConfig::new(sys, 1);
        cfg.signing = signing;
        UdpLink::open(&"udpin:127.0.0.1:0".parse().unwrap(), cfg)
            .await
            .unwrap()
    }

    async fn recv(link: &UdpLink) -> Datagram {
        tokio::time::timeout(Duration::from_secs(5), link.recv())
            .await
            .expect("datagram within 5 s")
            .unwrap()
    }

    #[tokio::test]
    async fn serves_several_peers_and_survives_garbage() {
        let server = link_on_port0(1, None).await;
        let addr = server.local_addr().unwrap();
        let out: Address = format!("udpout:{addr}").parse().unwrap();
        let a = UdpLink::open(&out, LinkConfig::new(255, 190))
            .await
            .unwrap();
        let b = UdpLink::open(&out, LinkConfig::new(254, 190))
            .await
            .unwrap();

        // Garbage first: counted, no frame, server keeps going.
        a.send_frame_to(addr, b"\xfd\x09garbage").await.unwrap();
        a.send_frame_to(addr, b"not mavlink at all").await.unwrap();
        // Two frames in one datagram from a, one from b.
        let mut two = a.encode(&hb());
        two.extend(a.encode(&hb()));
        a.send_frame_to(addr, &two).await.unwrap();
        b.send_to(addr, &hb()).await.unwrap();

        let d1 = recv(&server).await;
        let d2 = recv(&server).await;
        let mut got = [d1, d2];
        got.sort_by_key(|d| d.frames.len());
        assert_eq!(got[0].frames.len(), 1);
        assert_eq!(got[1].frames.len(), 2);
        assert_eq!(got[1].frames[0].header.system_id, 255);
        let s = server.stats();
        assert_eq!(s.rx_frames, 3);
        assert!(s.rx_bad >= 2, "{s:?}");
        assert_eq!(server.peers().len(), 2);

        // A broadcast reaches both.
        assert_eq!(server.broadcast(&hb()).await, 2);
        for l in [&a, &b] {
            let d = recv(l).await;
            assert_eq!(d.frames[0].header.system_id, 1);
        }
        assert_eq!(server.stats().tx_frames, 2);
    }

    /// Each peer is answered in the version of its last frame: our heartbeat reaches a
    /// MAVLink 1 peer as MAVLink 1 (the same sequence number as the MAVLink 2 peer's), and the
    /// peer that switches to MAVLink 2 gets MAVLink 2 from then on. A forwarded frame goes to
    /// both as it is.
    #[tokio::test]
    async fn each_peer_is_answered_in_its_own_version() {
        let server = link_on_port0(1, None).await;
        let addr = server.local_addr().unwrap();
        let out: Address = format!("udpout:{addr}").parse().unwrap();
        let old = UdpLink::open(&out, LinkConfig::new(255, 190))
            .await
            .unwrap();
        let new = UdpLink::open(&out, LinkConfig::new(254, 190))
            .await
            .unwrap();
        let mut v1 = Vec::new();
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        mavlink::write_v1_msg(&mut v1, header, &hb()).unwrap();
        old.send_frame_to(addr, &v1).await.unwrap();
        recv(&server).await;
        new.send_to(addr, &hb()).await.unwrap();
        recv(&server).await;
        assert!(server.any_v1());
        assert_eq!(server.broadcast(&hb()).await, 2);
        let (a, b) = (recv(&old).await, recv(&new).await);
        assert_eq!(a.frames[0].version, MavlinkVersion::V1);
        assert_eq!(b.frames[0].version, MavlinkVersion::V2);
        assert_eq!(a.frames[0].header, b.frames[0].header);
        assert_eq!(a.frames[0].content, b.frames[0].content);
        let forwarded = new.encode(&hb());
        server.broadcast_frame(&forwarded).await;
        assert_eq!(recv(&old).await.frames[0].raw, forwarded);
        recv(&new).await;
        // The old station speaks MAVLink 2 now.
        old.send_to(addr, &hb()).await.unwrap();
        recv(&server).await;
        assert!(!server.any_v1());
        server.broadcast(&hb()).await;
        assert_eq!(recv(&old).await.frames[0].version, MavlinkVersion::V2);
    }

    #[tokio::test]
    async fn peers_expire() {
        let mut cfg = LinkConfig::new(1, 1);
        cfg.peer_expiry = Duration::from_millis(1);
        let server = UdpLink::open(&"udpin:127.0.0.1:0".parse().unwrap(), cfg)
            .await
            .unwrap();
        let addr = server.local_addr().unwrap();
        let a = UdpLink::open(
            &format!("udpout:{addr}").parse().unwrap(),
            LinkConfig::new(9, 9),
        )
        .await
        .unwrap();
        a.send_to(addr, &hb()).await.unwrap();
        recv(&server).await;
        tokio::time::sleep(Duration::from_millis(20)).await;
        assert_eq!(server.broadcast(&hb()).await, 0);
        assert_eq!(server.stats().peers_expired, 1);
    }

    #[tokio::test]
    async fn signed_link_rejects_unsigned_and_foreign_keys() {
        let key = [3u8; 32];
        let server = link_on_port0(1, Some(Signing::new(key, 0))).await;
        let addr = server.local_addr().unwrap();
        let out: Address = format!("udpout:{addr}").parse().unwrap();
        let plain = UdpLink::open(&out, LinkConfig::new(255, 1)).await.unwrap();
        let mut wrong_cfg = LinkConfig::new(254, 1);
        wrong_cfg.signing = Some(Signing::new([4u8; 32], 0));
        let wrong = UdpLink::open(&out, wrong_cfg).await.unwrap();
        let mut good_cfg = LinkConfig::new(253, 1);
        good_cfg.signing = Some(Signing::new(key, 0));
        let good = UdpLink::open(&out, good_cfg).await.unwrap();

        plain.send_to(addr, &hb()).await.unwrap();
        wrong.send_to(addr, &hb()).await.unwrap();
        good.send_to(addr, &hb()).await.unwrap();
        let d = recv(&server).await;
        assert_eq!(d.frames[0].header.system_id, 253);
        assert!(d.frames[0].signed);
        // Datagrams on one loopback socket arrive in order: the first two were refused.
        let s = server.stats();
        assert_eq!(s.rx_unsigned, 1, "{s:?}");
        assert_eq!(s.rx_bad_signature, 1, "{s:?}");
        let good_port = good.local_addr().unwrap().port();
        assert_eq!(
            server.peers(),
            vec![SocketAddr::new("127.0.0.1".parse().unwrap(), good_port)]
        );
    }

    #[tokio::test]
    async fn tlog_records_both_directions() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("link.tlog");
        let server = link_on_port0(1, None).await;
        server.set_tlog(TlogWriter::create(&path).unwrap());
        let addr = server.local_addr().unwrap();
        let a = UdpLink::open(
            &format!("udpout:{addr}").parse().unwrap(),
            LinkConfig::new(255, 0),
        )
        .await
        .unwrap();
        a.send_to(addr, &hb()).await.unwrap();
        recv(&server).await;
        server.broadcast(&hb()).await;
        server.finish_tlog().unwrap();
        let recs = super::super::tlog::read_tlog(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(recs.len(), 2);
        let (frames, _) = frame::parse_datagram(&recs[1].1, None);
        assert_eq!(frames[0].header.system_id, 1);
    }
}
