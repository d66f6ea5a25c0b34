//! A Rust ground peer for the SITL tests, built on `leeway::link`: open a `udpout` link to the
//! vehicle, wait (bounded in frames and wall time) for a message, send a command and read its
//! acknowledgement.

#![allow(dead_code)]

use leeway::link::dialect::*;
use leeway::link::{Address, Content, LinkConfig, UdpLink};
use std::net::SocketAddr;
use std::time::{Duration, Instant};

pub async fn client(server: SocketAddr, sys: u8) -> UdpLink {
    let out: Address = format!("udpout:{server}").parse().unwrap();
    UdpLink::open(&out, LinkConfig::new(sys, 190))
        .await
        .unwrap()
}

pub use leeway::link::messages::gcs_heartbeat;

/// Receive until `pred` accepts a message, at most `max` frames and 10 s of wall time.
pub async fn wait_for<T>(
    link: &UdpLink,
    max: usize,
    mut pred: impl FnMut(&MavMessage) -> Option<T>,
) -> Option<T> {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut seen = 0;
    while seen < max {
        let left = deadline.saturating_duration_since(Instant::now());
        let Ok(Ok(d)) = tokio::time::timeout(left, link.recv()).await else {
            return None;
        };
        for f in d.frames {
            seen += 1;
            if let Content::Message(m) = &f.content {
                if let Some(t) = pred(m) {
                    return Some(t);
                }
            }
        }
    }
    None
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
