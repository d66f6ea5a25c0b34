//! The flight controller's parameters, read over the parameter protocol before a flight (the
//! I/O edge of the `ardupilot-blimp` profile; the checks are pure, in [`super::ardupilot`]).
//!
//! ArduPilot answers a `PARAM_REQUEST_READ` for a name it does not know with nothing at all
//! (measured), so every name gets a bounded number of tries and an unanswered one is simply
//! absent from the result; the checks then refuse, naming it, or fall back.

use super::super::run::is_autopilot;
use crate::link::dialect::*;
use crate::link::{Content, Link, LinkError};
use std::collections::BTreeMap;
use std::time::Duration;

/// Rounds of requests for the names still unanswered.
pub const TRIES: u32 = 3;
/// How long one round waits for its answers (wall time).
pub const ROUND: Duration = Duration::from_secs(1);

/// Wait for the first heartbeat of an autopilot on `link`: its `(system, component)`.
/// Meanwhile our own heartbeat goes out at 1 Hz (a flight controller behind `udpout:` hears
/// of us only so). Unbounded (the daemon may start before the vehicle); the caller bounds it
/// by its shutdown.
pub async fn autopilot(link: &Link) -> Result<(u8, u8), LinkError> {
    let mut beat = tokio::time::interval(Duration::from_secs(1));
    let hb = link.encode(&crate::link::messages::companion_heartbeat());
    loop {
        tokio::select! {
            frames = link.recv() => {
                for f in frames? {
                    if let Content::Message(MavMessage::HEARTBEAT(h)) = &f.content {
                        if is_autopilot(h) {
                            return Ok((f.header.system_id as u8, f.header.component_id));
                        }
                    }
                }
            }
            _ = beat.tick() => {
                link.broadcast_frame(&hb).await;
            }
        }
    }
}

/// Read `names` from `fc`: [`TRIES`] rounds of requests for the names still missing, each
/// waiting at most [`ROUND`]. Names never answered are absent.
pub async fn params(
    link: &Link,
    fc: (u8, u8),
    names: &[&str],
) -> Result<BTreeMap<String, f32>, LinkError> {
    let mut got = BTreeMap::new();
    for _ in 0..TRIES {
        let missing: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| !got.contains_key(*n))
            .collect();
        if missing.is_empty() {
            break;
        }
        for n in &missing {
            let req = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: fc.0,
                target_component: fc.1,
                param_id: (*n).into(),
            });
            link.broadcast_frame(&link.encode(&req)).await;
        }
        let deadline = tokio::time::Instant::now() + ROUND;
        while missing.iter().any(|n| !got.contains_key(*n)) {
            let Ok(frames) = tokio::time::timeout_at(deadline, link.recv()).await else {
                break;
            };
            for f in frames? {
                if let Content::Message(MavMessage::PARAM_VALUE(p)) = &f.content {
                    let id = p.param_id.to_str().unwrap_or("").trim_end_matches('\0');
                    if names.contains(&id) {
                        got.insert(id.to_string(), p.param_value);
                    }
                }
            }
        }
    }
    Ok(got)
}
