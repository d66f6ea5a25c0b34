//! `leeway fly`: the companion daemon.
//!
//! ```text
//! leeway fly --mission M --policy P --fc udpout:127.0.0.1:14550 --gcs udpin:0.0.0.0:14551 \
//!            --signing-key FILE [--config deploy/leeway.toml] [--autostart] [--no-arm] \
//!            [--rule paper|expected] [--rate-source target|measured] [--setpoint-hz 10] \
//!            [--telemetry-timeout 2] [--allow-unsigned-gcs] [--tlog DIR/|PATH] \
//!            [--state-file F] [--log-format human|json] [--system-id 1]
//! ```
//! It refuses to start (non-zero exit, the reason printed) on a corrupt policy, a policy of
//! another mission (digest) or invalid settings (exit 2), among them an unsigned ground link
//! that is not on loopback without `allow_unsigned_gcs`, and a key file others may read. It sends heartbeats, waits for the
//! flight controller's, asks for `LOCAL_POSITION_NED`, `ATTITUDE`, `WIND_COV` and `WIND` at
//! the setpoint rate, and waits for `MAV_CMD_MISSION_START` (or `--autostart`). Then, on
//! the vehicle's clock, it decides every T s and streams setpoints; it holds (and says why
//! in a `STATUSTEXT`) on the goal cell, outside the grid, outside a non-wrapping heading
//! range, on an obstacle cell, on a vehicle emergency, or on `MAV_CMD_DO_PAUSE_CONTINUE`
//! param1 = 0; param1 = 1 resumes. Telemetry older than `telemetry_timeout` (companion
//! clock) → failsafe: hold commanded, no motion setpoints; it resumes only when telemetry
//! is fresh again and a ground station sends resume (or start).
//!
//! Ground stations see the vehicle's telemetry (forwarded), the daemon's heartbeat, a
//! `STATUSTEXT` per state change, per decision the `NAMED_VALUE_FLOAT`s `lw_action`,
//! `lw_value`, `lw_df_x`, `lw_df_y`, `lw_ix`, `lw_iy`, `lw_ipsi`, `lw_irate`, and the
//! parameters of [`params`]. pymavlink: `MAVLINK20=1`, then e.g.
//! `conn.mav.command_long_send(1, 191, mavlink.MAV_CMD_MISSION_START, 0, 0,0,0,0,0,0,0)`;
//! with a signing key, `conn.setup_signing(key, sign_outgoing=True)`. The flight logic (phases,
//! decisions every T s of vehicle time, setpoints, failsafe, takeovers) is the pilot's
//! [`crate::pilot::guidance::Guidance`], the same one the in-process evaluation flight runs;
//! the daemon keeps MAVLink, parameters and config. Its pure parts (parameters, routing,
//! watchdog, settings) are plain functions on plain data; [`run`] is the I/O around them.
//! - [`config`]: TOML + flags → [`FlyConfig`].
//! - [`gcs`]: PURE: routing of ground-station messages, other hands (takeovers), decision and
//!   phase `NAMED_VALUE_FLOAT`s, acks.
//! - [`origin`]: PURE: the flight controller's EKF origin (asked for, or set when configured)
//!   and the check of its frame against the mission's site before anything flies on it.
//! - [`acks`]: PURE: the flight controller's answers to our arm / mode requests.
//! - [`ftp`]: PURE: the MAVFTP NAKs of a companion with no files, so a ground station falls
//!   back to the parameter protocol at once.
//! - [`param_push`]: PURE: which ground stations get the daemon's parameters pushed, once.
//! - [`routing`]: PURE: MAVLink's routing rule, what goes on from one link to the other.
//! - [`interface`]: the component's MAVLink interface (message, direction, answer), the table
//!   the docs are checked against.
//! - [`params`]: PURE: the settings as MAVLink parameters.
//! - [`watchdog`]: PURE: telemetry freshness.
//! - [`flight_state`]: the flight mark in the state directory: a daemon started after one
//!   that died engaged waits for a start command whatever `autostart` says.
//! - [`sd_notify`]: systemd's `READY=1` and watchdog keep-alives.
//! - [`fc_params`]: the flight controller's parameters read over the link before a flight, and
//!   the profile's wire built from them (the profiles themselves, pure, are [`crate::fc`]:
//!   `fc_profile` `leeway` or `ardupilot-blimp`, their modes and checks).
//! - [`run`]: the tasks (receivers, senders, control loop).
//!
//! MAVLink identity: component 191 (`MAV_COMP_ID_ONBOARD_COMPUTER`) of the vehicle's system
//! (`system_id`, default 1), `MAV_TYPE_ONBOARD_CONTROLLER`, heartbeat at 1 Hz on both links.
//! With a signing key the ground-station link signs everything it sends (forwarded telemetry
//! too) and refuses unsigned or badly signed frames (counted in its [`LinkStats`]); the
//! flight-controller link is not signed. pymavlink ground stations need `MAVLINK20=1`.
//! With `tlog`, the flight-controller link's frames in both directions are recorded, and
//! every frame the daemon itself sends on its ground link (decisions, texts, answers; not
//! the telemetry it forwards), in one new log per run (a numbered file in a `tlog`
//! directory, rotated; or the file named, never overwritten: [`crate::link::tlog_files`])
//! under its final name from the start, flushed per batch and synced at least twice a
//! second ([`crate::link::tlog`]). A log that cannot be written stops (said to every ground
//! station); the flight goes on.
//!
//! Links: either side takes any address form of [`crate::link::Address`] (UDP, TCP client or
//! server, serial), flown through [`crate::link::Link`]; a TCP or serial link that drops is
//! reopened with backoff while the watchdog drives the failsafe as for a silent UDP vehicle.
//! On SIGTERM/SIGINT (the `shutdown` future of [`run`]) after a start, the daemon commands
//! hold, waits at most 0.5 s for its queued messages to reach the wire, and returns; the
//! caller then closes the tlog.

pub mod acks;
pub mod air_data;
pub mod config;
pub mod fc_params;
pub mod flight_state;
pub mod ftp;
pub mod gcs;
pub mod interface;
pub mod learning;
pub mod mission_protocol;
pub mod origin;
pub mod param_push;
pub mod params;
pub mod replanning;
pub mod resume;
pub mod routing;
pub mod run;
pub mod sd_notify;
pub mod watchdog;

pub use config::{ConfigError, FlyConfig, RateSource, RawFlyConfig};
pub use run::{run, DaemonError, Dropped, Summary};

use crate::link::peers::PeerLimits;
use crate::link::{Link, LinkConfig, LinkError, LinkStats, Signing, TlogWriter};
use crate::mission::{Mission, MissionError};
use crate::policy::{Policy, PolicyError};
use std::sync::Arc;

/// Why `leeway fly` stopped: its configuration, its start or the flight (`leeway fly` and
/// the SITL harness both report it).
#[derive(Debug, thiserror::Error)]
pub enum FlyError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("refusing to fly: {0}")]
    Start(#[from] StartError),
    #[error(transparent)]
    Daemon(#[from] DaemonError),
}

/// Why the daemon refuses to start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("mission {path}: {source}")]
    Mission {
        path: std::path::PathBuf,
        source: Box<MissionError>,
    },
    #[error("policy {path}: {source}")]
    Policy {
        path: std::path::PathBuf,
        source: PolicyError,
    },
    #[error("flight-controller link {address}: {source}")]
    FcLink {
        address: crate::link::Address,
        source: LinkError,
    },
    #[error("ground-station link {address}: {source}")]
    GcsLink {
        address: crate::link::Address,
        source: LinkError,
    },
    #[error(transparent)]
    Resume(#[from] resume::ResumeError),
}

/// Load the mission and the policy, checking the policy against the mission's digest; then,
/// when a replan in flight left a resume record beside the policy ([`resume`]), the mission
/// with the replanned destination and the replanned policy instead.
pub fn load(config: &FlyConfig) -> Result<(Mission, Policy), StartError> {
    let (mission, policy) = load_files(config)?;
    match resume::load(&config.policy, &mission, &policy)? {
        resume::Resumed::None => Ok((mission, policy)),
        resume::Resumed::Stale { record } => {
            tracing::warn!(
                record = %record.display(),
                "a resume record of another mission or policy file: flying the policy as given"
            );
            Ok((mission, policy))
        }
        resume::Resumed::Plan {
            mission,
            policy,
            record,
        } => {
            tracing::info!(
                record = %record.display(),
                x = mission.destination[0],
                y = mission.destination[1],
                "resuming the plan replanned in flight"
            );
            Ok((*mission, *policy))
        }
    }
}

/// The mission (within the memory budget, its plan too: a replan in flight plans the same
/// grid, [`crate::mission::budget`]) and the policy (at most half the budget on disk).
fn load_files(config: &FlyConfig) -> Result<(Mission, Policy), StartError> {
    let mission_err = |source| StartError::Mission {
        path: config.mission.clone(),
        source: Box::new(source),
    };
    let mission =
        crate::mission::load_within(&config.mission, config.max_memory).map_err(mission_err)?;
    let settings = crate::mdp::SolverSettings::new(mission.rewards.epsilon);
    crate::planning::budget(
        &mission,
        &config.mission,
        None,
        &settings,
        config.max_memory,
    )
    .map_err(mission_err)?;
    let policy = crate::policy::load_within(
        &config.policy,
        Some(&mission.canonical_digest()),
        config.max_memory,
    )
    .map_err(|source| StartError::Policy {
        path: config.policy.clone(),
        source,
    })?;
    Ok((mission, policy))
}

/// Open the flight-controller and ground-station links of `config` (and the tlog). Any
/// address form works on either side (`udpin:`, `udpout:`, `tcpin:`, `tcpout:`,
/// `serial:PATH:BAUD`); a serial device that cannot be opened, or a TCP/UDP address that
/// cannot be bound, is an error naming it.
pub async fn open_links(config: &FlyConfig) -> Result<(Arc<Link>, Arc<Link>), StartError> {
    let fc = Link::open(
        &config.fc,
        LinkConfig::new(config.system_id, gcs::COMPONENT_ID),
    )
    .await
    .map_err(|source| StartError::FcLink {
        address: config.fc.clone(),
        source,
    })?;
    let mut g = LinkConfig::new(config.system_id, gcs::COMPONENT_ID);
    g.signing = config.signing_key.map(|k| Signing::new(k, 0));
    g.peer_limits = PeerLimits {
        max_peers: config.gcs_max_peers,
        rate: Some(config.gcs_peer_rate),
        burst: config.gcs_peer_rate.saturating_mul(2),
    };
    if let Some(warning) = open_link_warning(config) {
        tracing::warn!(gcs = %config.gcs, "{warning}");
        g.hello = Some(crate::link::messages::statustext(
            crate::link::dialect::MavSeverity::MAV_SEVERITY_WARNING,
            &warning,
        ));
    }
    let gcs_link = Link::open(&config.gcs, g)
        .await
        .map_err(|source| StartError::GcsLink {
            address: config.gcs.clone(),
            source,
        })?;
    if let Some(p) = &config.tlog {
        // The flight-controller link both ways, and what the daemon itself publishes to the
        // ground (decisions, texts, answers; not the telemetry it forwards): one log that
        // tells the whole flight. A log that cannot be started (a full disk, a directory
        // that is not there or not ours) is said and the daemon flies without it: losing
        // the log must never cost the flight (the run says it to every ground station).
        match TlogWriter::open(p, config.tlog_keep) {
            Ok(writer) => {
                tracing::info!(tlog = %writer.path().display(), "recording the flight");
                gcs_link.set_tlog_tap(writer.tap());
                fc.set_tlog(writer);
            }
            Err(e) => {
                tracing::error!("{e}; flying without a tlog");
                fc.set_tlog_health(crate::link::TlogHealth::failed(e.to_string()));
            }
        }
    }
    Ok((Arc::new(fc), Arc::new(gcs_link)))
}

/// What the daemon says at start-up and to each new ground peer when its ground link is
/// unsigned (none when signed): who can change things. At most 50 characters (a `STATUSTEXT`).
pub fn open_link_warning(config: &FlyConfig) -> Option<String> {
    if config.signing_key.is_some() {
        return None;
    }
    Some(
        if config.gcs_allow.is_empty() {
            "leeway: ground link unsigned: anyone may command"
        } else {
            "leeway: ground link unsigned: allow-list only"
        }
        .to_string(),
    )
}

/// One line of link counters for the log (stream links add their connection counters).
pub fn stats_line(name: &str, s: &LinkStats) -> String {
    let mut line = format!(
        "{name}: rx {} frames ({} bad, {} unknown, {} unsigned, {} bad signature), tx {} frames ({} errors)",
        s.rx_frames, s.rx_bad, s.rx_unknown, s.rx_unsigned, s.rx_bad_signature, s.tx_frames, s.tx_errors
    );
    if s.peers_expired + s.peers_refused + s.rx_rate_limited > 0 {
        line.push_str(&format!(
            ", peers {} expired, {} refused (table full), {} frames over their rate",
            s.peers_expired, s.peers_refused, s.rx_rate_limited
        ));
    }
    if s.connects > 0 {
        line.push_str(&format!(
            ", {} connections, {} drops, {} reconnects",
            s.connects, s.drops, s.reconnects
        ));
    }
    line
}

pub use crate::signal::shutdown_signal;
