//! The table of UDP peers a `udpin` endpoint answers: every address that sent a valid frame,
//! with when it was last heard. Pure (time is passed in), so expiry, the cap and the rate
//! limit are unit-tested.
//!
//! Bounded and fair ([`PeerLimits`]): at most `max_peers` peers (telemetry goes to each, so the
//! cap bounds the work per forwarded frame); when full, a newcomer is refused until a peer falls
//! silent past the expiry — a live peer (perhaps the one flying the vehicle) is never evicted
//! for a newcomer. Each peer's frames pass a token bucket (`rate` frames per second, bursts of
//! `burst`); frames over it are dropped (and counted by the link).
//!
//! Each peer keeps the MAVLink version of the last frame heard from it, so our own messages
//! go to a MAVLink 1 ground station in MAVLink 1 ([`super::shared::Versions`]).

use mavlink::MavlinkVersion;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// A peer and what we know of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peer {
    pub addr: SocketAddr,
    pub last_seen: Instant,
    /// MAVLink system id of the last frame from this peer.
    pub system_id: u8,
    /// MAVLink version of the last frame from this peer (2 until one is heard).
    pub version: MavlinkVersion,
    bucket: Bucket,
}

/// A token bucket in micro-frames (integers keep [`Peer`] `Eq`): `rate` frames per second on
/// average, bursts of `burst`. One per UDP peer here, one per `tcpin:` connection in
/// [`super::stream`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bucket {
    micro: u64,
    at: Instant,
}

impl Bucket {
    /// A full bucket at `now` (a newcomer may send a burst at once).
    pub fn full(burst: u32, now: Instant) -> Self {
        Bucket {
            micro: u64::from(burst) * MICRO,
            at: now,
        }
    }

    /// Of `frames` frames arriving at `now`, how many `rate` (frames/s, bursts of `burst`)
    /// lets through; the rest are to be dropped.
    pub fn admit(&mut self, rate: u32, burst: u32, frames: usize, now: Instant) -> usize {
        let dt = now.saturating_duration_since(self.at);
        self.at = self.at.max(now);
        let cap = u64::from(burst.max(1)) * MICRO;
        let earned = (dt.as_micros() as u64).saturating_mul(u64::from(rate));
        self.micro = self.micro.saturating_add(earned).min(cap);
        let n = (self.micro / MICRO).min(frames as u64);
        self.micro -= n * MICRO;
        n as usize
    }
}

/// What a table admits and how fast.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeerLimits {
    /// The most peers at once.
    pub max_peers: usize,
    /// Frames per second a peer may send, on average (`None`: no limit).
    pub rate: Option<u32>,
    /// Frames a peer may send at once after a quiet spell.
    pub burst: u32,
}

impl PeerLimits {
    /// No cap, no rate limit (what a vehicle's or a SITL's `udpin` uses).
    pub const UNLIMITED: PeerLimits = PeerLimits {
        max_peers: usize::MAX,
        rate: None,
        burst: 0,
    };
}

/// What [`PeerTable::touch`] did with a datagram's sender.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Touch {
    /// Known already (last seen updated).
    Known,
    /// Added; the peers that had to be expired to make room first.
    New(Vec<Peer>),
    /// The table is full of live peers: not added, its frames are to be dropped.
    Refused,
}

/// Peers keyed by address. A peer silent for longer than `expiry` is dropped.
#[derive(Debug, Clone)]
pub struct PeerTable {
    peers: BTreeMap<SocketAddr, Peer>,
    expiry: Duration,
    limits: PeerLimits,
}

const MICRO: u64 = 1_000_000;

impl PeerTable {
    /// A table without a cap or a rate limit.
    pub fn new(expiry: Duration) -> Self {
        Self::with_limits(expiry, PeerLimits::UNLIMITED)
    }

    pub fn with_limits(expiry: Duration, limits: PeerLimits) -> Self {
        PeerTable {
            peers: BTreeMap::new(),
            expiry,
            limits,
        }
    }

    /// Record a frame from `addr` at `now`: known, new (expiring silent peers to make room when
    /// full), or refused when every place is held by a live peer.
    pub fn touch(&mut self, addr: SocketAddr, system_id: u8, now: Instant) -> Touch {
        if let Some(p) = self.peers.get_mut(&addr) {
            p.last_seen = now;
            p.system_id = system_id;
            return Touch::Known;
        }
        let mut gone = Vec::new();
        if self.peers.len() >= self.limits.max_peers {
            gone = self.expire(now);
            if self.peers.len() >= self.limits.max_peers {
                return Touch::Refused;
            }
        }
        let bucket = Bucket::full(self.limits.burst, now);
        self.peers.insert(
            addr,
            Peer {
                addr,
                last_seen: now,
                system_id,
                version: MavlinkVersion::V2,
                bucket,
            },
        );
        Touch::New(gone)
    }

    /// Of `frames` frames just received from `addr` at `now`, how many its bucket lets through
    /// (all, without a rate limit or for an unknown peer).
    pub fn admit(&mut self, addr: SocketAddr, frames: usize, now: Instant) -> usize {
        let (Some(rate), Some(p)) = (self.limits.rate, self.peers.get_mut(&addr)) else {
            return frames;
        };
        p.bucket.admit(rate, self.limits.burst, frames, now)
    }

    /// The last frame from the known peer `addr` was of MAVLink `version`.
    pub fn heard(&mut self, addr: SocketAddr, version: MavlinkVersion) {
        if let Some(p) = self.peers.get_mut(&addr) {
            p.version = version;
        }
    }

    /// Drop peers not heard from within `expiry` of `now`; returns the dropped ones.
    pub fn expire(&mut self, now: Instant) -> Vec<Peer> {
        let expiry = self.expiry;
        let gone: Vec<Peer> = self
            .peers
            .values()
            .filter(|p| now.saturating_duration_since(p.last_seen) > expiry)
            .copied()
            .collect();
        for p in &gone {
            self.peers.remove(&p.addr);
        }
        gone
    }

    /// The live peers, in address order.
    pub fn peers(&self) -> Vec<Peer> {
        self.peers.values().copied().collect()
    }

    /// The live peers' addresses, in address order (at most `max_peers` of them).
    pub fn addrs(&self) -> Vec<SocketAddr> {
        self.peers.keys().copied().collect()
    }

    /// The live peers' addresses with the version each speaks, in address order.
    pub fn addrs_versions(&self) -> Vec<(SocketAddr, MavlinkVersion)> {
        self.peers.values().map(|p| (p.addr, p.version)).collect()
    }

    pub fn len(&self) -> usize {
        self.peers.len()
    }

    pub fn is_empty(&self) -> bool {
        self.peers.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(port: u16) -> SocketAddr {
        SocketAddr::new("127.0.0.1".parse().unwrap(), port)
    }

    #[test]
    fn a_peer_keeps_the_version_of_its_last_frame() {
        let t0 = Instant::now();
        let mut t = PeerTable::new(Duration::from_secs(5));
        t.touch(addr(1), 255, t0);
        t.touch(addr(2), 254, t0);
        assert_eq!(t.peers()[0].version, MavlinkVersion::V2);
        t.heard(addr(1), MavlinkVersion::V1);
        t.heard(addr(3), MavlinkVersion::V1); // not a peer: nothing
        assert_eq!(
            t.addrs_versions(),
            vec![(addr(1), MavlinkVersion::V1), (addr(2), MavlinkVersion::V2)]
        );
        t.heard(addr(1), MavlinkVersion::V2);
        assert_eq!(t.addrs_versions()[0].1, MavlinkVersion::V2);
    }

    #[test]
    fn touch_and_expire() {
        let t0 = Instant::now();
        let (a, b) = (addr(1000), addr(2000));
        let mut t = PeerTable::new(Duration::from_secs(5));
        assert_eq!(t.touch(a, 255, t0), Touch::New(vec![]));
        assert_eq!(t.touch(a, 255, t0), Touch::Known);
        assert_eq!(
            t.touch(b, 1, t0 + Duration::from_secs(3)),
            Touch::New(vec![])
        );
        assert_eq!(t.len(), 2);
        assert!(t.expire(t0 + Duration::from_secs(5)).is_empty());
        let gone = t.expire(t0 + Duration::from_secs(6));
        assert_eq!(gone.len(), 1);
        assert_eq!(gone[0].addr, a);
        assert_eq!(t.peers()[0].addr, b);
        t.touch(b, 1, t0 + Duration::from_secs(10));
        assert!(t.expire(t0 + Duration::from_secs(14)).is_empty());
    }

    #[test]
    fn a_full_table_refuses_newcomers_until_a_peer_falls_silent() {
        let t0 = Instant::now();
        let limits = PeerLimits {
            max_peers: 3,
            rate: None,
            burst: 0,
        };
        let mut t = PeerTable::with_limits(Duration::from_secs(5), limits);
        for p in 0..3 {
            assert_eq!(t.touch(addr(p), 255, t0), Touch::New(vec![]));
        }
        // Full of live peers: a flood of newcomers is refused, the table stays as it was.
        for p in 3..1000 {
            assert_eq!(
                t.touch(addr(p), 255, t0 + Duration::from_secs(1)),
                Touch::Refused
            );
        }
        assert_eq!(t.addrs(), vec![addr(0), addr(1), addr(2)]);
        // Peers 1 and 2 keep talking; peer 0 falls silent past the expiry and makes room.
        let t1 = t0 + Duration::from_secs(4);
        t.touch(addr(1), 255, t1);
        t.touch(addr(2), 255, t1);
        let t2 = t0 + Duration::from_secs(6);
        match t.touch(addr(7), 9, t2) {
            Touch::New(gone) => assert_eq!(
                gone.iter().map(|p| p.addr).collect::<Vec<_>>(),
                vec![addr(0)]
            ),
            other => panic!("{other:?}"),
        }
        assert_eq!(t.touch(addr(8), 9, t2), Touch::Refused);
        assert_eq!(t.len(), 3);
    }

    #[test]
    fn the_bucket_lets_through_the_burst_then_the_rate() {
        let t0 = Instant::now();
        let limits = PeerLimits {
            max_peers: 8,
            rate: Some(10),
            burst: 20,
        };
        let mut t = PeerTable::with_limits(Duration::from_secs(5), limits);
        let a = addr(1);
        t.touch(a, 255, t0);
        assert_eq!(t.admit(a, 15, t0), 15);
        assert_eq!(t.admit(a, 15, t0), 5);
        assert_eq!(t.admit(a, 1, t0), 0);
        // 10 frames/s: 0.5 s later, 5 more.
        let t1 = t0 + Duration::from_millis(500);
        assert_eq!(t.admit(a, 100, t1), 5);
        // A long quiet spell refills only up to the burst.
        let t2 = t1 + Duration::from_secs(60);
        assert_eq!(t.admit(a, 100, t2), 20);
        // A time going backwards (never with Instant, but) earns nothing.
        assert_eq!(t.admit(a, 1, t1), 0);
        // Unknown peers and tables without a rate are not limited.
        assert_eq!(t.admit(addr(2), 7, t2), 7);
        let mut free = PeerTable::new(Duration::from_secs(5));
        free.touch(a, 1, t0);
        assert_eq!(free.admit(a, 1000, t0), 1000);
    }
}
