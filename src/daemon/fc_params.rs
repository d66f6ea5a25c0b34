//! The flight controller's parameters, read over the parameter protocol before a flight (the
//! I/O edge of the `ardupilot-blimp` profile; the checks are pure, in [`crate::fc::ardupilot`]),
//! and [`prepare`], which builds a profile's [`Wire`] for a run from them.
//!
//! ArduPilot answers a `PARAM_REQUEST_READ` for a name it does not know with nothing at all
//! (measured), so every name gets a bounded number of tries and an unanswered one is simply
//! absent from the result; the checks then refuse, naming it, or fall back.

use crate::fc::{ardupilot, demands, FcProfile, Overrides, Wire};
use crate::link::dialect::*;
use crate::link::messages::is_autopilot;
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
/// Why a profile cannot start.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("ardupilot-blimp profile refused: {0}")]
    Refused(#[from] ardupilot::Refusal),
    #[error("flight-controller link: {0}")]
    Link(#[from] crate::link::LinkError),
    #[error("stopped before the flight controller's parameters were read")]
    Stopped,
}

/// Build the profile's wire for this run. `ardupilot-blimp` first waits for the flight
/// controller's heartbeat and reads its parameters ([`autopilot`], [`params`]), then checks
/// them against the mission ([`ardupilot::check`]). `wind_ff`: the policy's designated wind per cell when the
/// profile feeds it forward onto the sticks (`wind_feed_forward`), else `None`.
pub async fn prepare(
    profile: FcProfile,
    mission: &crate::mission::Mission,
    setpoint_hz: f64,
    system_id: u8,
    wind_ff: Option<&[[f64; 2]]>,
    fc_link: &crate::link::Link,
) -> Result<Wire, ProfileError> {
    match profile {
        FcProfile::Leeway => Ok(Wire::Leeway(Default::default())),
        FcProfile::ArdupilotBlimp => {
            let fc = autopilot(fc_link).await?;
            tracing::info!(
                system = fc.0,
                component = fc.1,
                "flight controller found: reading its parameters"
            );
            let mut read = params(fc_link, fc, &ardupilot::NAMES).await?;
            if !read.contains_key("MAV_GCS_SYSID") {
                let old = [ardupilot::OLD_SYSID_NAME];
                read.extend(params(fc_link, fc, &old).await?);
            }
            // The calibrations of the channels the sticks are mapped to.
            if let Ok(chans) = ardupilot::channel_map(&read) {
                let names: Vec<String> = chans
                    .iter()
                    .flat_map(|&n| ardupilot::channel_names(n))
                    .collect();
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                read.extend(params(fc_link, fc, &names).await?);
            }
            let d = demands(mission, setpoint_hz, system_id, wind_ff.unwrap_or(&[]));
            let map = ardupilot::check(&read, &d)?;
            tracing::info!(params = ?read, "ardupilot-blimp: parameters read and checked");
            Ok(Wire::Ardupilot(Overrides::new(
                map,
                super::gcs::COMPONENT_ID,
                wind_ff.is_some(),
            )))
        }
    }
}
