//! The table of UDP peers a `udpin` endpoint answers: every address that sent a valid frame,
//! with when it was last heard. Pure (time is passed in), so expiry is unit-tested.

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
}

/// Peers keyed by address. A peer silent for longer than `expiry` is dropped.
#[derive(Debug, Clone)]
pub struct PeerTable {
    peers: BTreeMap<SocketAddr, Peer>,
    expiry: Duration,
}

impl PeerTable {
    pub fn new(expiry: Duration) -> Self {
        PeerTable {
            peers: BTreeMap::new(),
            expiry,
        }
    }

    /// Record a frame from `addr` at `now`. Returns true if the peer is new.
    pub fn touch(&mut self, addr: SocketAddr, system_id: u8, now: Instant) -> bool {
        let new = !self.peers.contains_key(&addr);
        self.peers.insert(
            addr,
            Peer {
                addr,
                last_seen: now,
                system_id,
            },
        );
        new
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

    #[test]
    fn touch_and_expire() {
        let t0 = Instant::now();
        let a: SocketAddr = "127.0.0.1:1000".parse().unwrap();
        let b: SocketAddr = "127.0.0.1:2000".parse().unwrap();
        let mut t = PeerTable::new(Duration::from_secs(5));
        assert!(t.touch(a, 255, t0));
        assert!(!t.touch(a, 255, t0));
        assert!(t.touch(b, 1, t0 + Duration::from_secs(3)));
        assert_eq!(t.len(), 2);
        assert!(t.expire(t0 + Duration::from_secs(5)).is_empty());
        let gone = t.expire(t0 + Duration::from_secs(6));
        assert_eq!(gone.len(), 1);
        assert_eq!(gone[0].addr, a);
        assert_eq!(t.peers()[0].addr, b);
        t.touch(b, 1, t0 + Duration::from_secs(10));
        assert!(t.expire(t0 + Duration::from_secs(14)).is_empty());
    }
}
