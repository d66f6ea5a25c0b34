//! A Rust ground peer for the SITL tests, built on `leeway::link`: open a `udpout` link to the
//! vehicle, wait (bounded in frames and wall time) for a message, send a command and read its
//! acknowledgement.

#![allow(dead_code)]

use leeway::link::dialect::*;
use leeway::link::{Address, Content, Frame, LinkConfig, UdpLink};
use std::collections::{HashMap, VecDeque};
use std::net::SocketAddr;
use std::sync::Mutex;
use std::time::{Duration, Instant};

pub async fn client(server: SocketAddr, sys: u8) -> UdpLink {
    let out: Address = format!("udpout:{server}").parse().unwrap();
    UdpLink::open(&out, LinkConfig::new(sys, 190))
        .await
        .unwrap()
}

pub use leeway::link::messages::gcs_heartbeat;

/// Receive until `pred` accepts a message, at most `max` frames and 10 s of wall time. A
/// datagram may hold several frames (the SITL packs each burst into one): those after the
/// accepted one are kept, per link, for the next call.
pub async fn wait_for<T>(
    link: &UdpLink,
    max: usize,
    mut pred: impl FnMut(&MavMessage) -> Option<T>,
) -> Option<T> {
    let key = link.local_addr().expect("a bound link");
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut seen = 0;
    while seen < max {
        let mut frames = leftovers().remove(&key).unwrap_or_default();
        if frames.is_empty() {
            let left = deadline.saturating_duration_since(Instant::now());
            let Ok(Ok(d)) = tokio::time::timeout(left, link.recv()).await else {
                return None;
            };
            frames = d.frames.into();
        }
        while let Some(f) = frames.pop_front() {
            seen += 1;
            if let Content::Message(m) = &f.content {
                if let Some(t) = pred(m) {
                    if !frames.is_empty() {
                        leftovers().insert(key, frames);
                    }
                    return Some(t);
                }
            }
            if seen >= max {
                if !frames.is_empty() {
                    leftovers().insert(key, frames);
                }
                return None;
            }
        }
    }
    None
}

/// The frames of a datagram that [`wait_for`] has not yet looked at, by the local address of
/// the link they came in on.
fn leftovers() -> std::sync::MutexGuard<'static, HashMap<SocketAddr, VecDeque<Frame>>> {
    static LEFT: std::sync::OnceLock<Mutex<HashMap<SocketAddr, VecDeque<Frame>>>> =
        std::sync::OnceLock::new();
    LEFT.get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

pub fn command(command: MavCmd, p1: f32, p2: f32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p1,
        param2: p2,
        command,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

pub async fn command_ack(link: &UdpLink, server: SocketAddr, msg: MavMessage) -> MavResult {
    let MavMessage::COMMAND_LONG(c) = &msg else {
        panic!("not a command")
    };
    let cmd = c.command;
    link.send_to(server, &msg).await.unwrap();
    wait_for(link, 2000, |m| match m {
        MavMessage::COMMAND_ACK(a) if a.command == cmd => Some(a.result),
        _ => None,
    })
    .await
    .expect("a COMMAND_ACK")
}
