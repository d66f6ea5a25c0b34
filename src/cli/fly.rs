//! `leeway fly`: the flags (every one also a key of the `--config` TOML file; flags win) and
//! the daemon's start-up: settings → mission and policy (digest checked) → links → run until
//! SIGINT/SIGTERM.

use crate::daemon::config::LogFormat;
use crate::daemon::{self, ConfigError, FlyConfig, FlyError, RawFlyConfig, Summary};
use crate::fc::FcProfile;
use crate::pilot::decision::Rule;
use crate::pilot::settings::RateSource;
use crate::wind::weight::AirDataUse;
use std::path::PathBuf;

// Its own shape (not `RawFlyConfig`'s) because flags are not keys: on/off flags are
// switches away from the default (`--no-arm`, `--no-terrain-guard`), `--config` names the file
// itself, and each field's doc comment is its `--help`; `raw()` makes them keys. (Not a doc
// comment: clap shows the struct's doc as the command's.)
/// The companion daemon: fly a mission's policy through a MAVLink flight controller.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FlyArgs {
    /// The mission file (TOML).
    #[arg(long)]
    pub mission: Option<PathBuf>,
    /// The policy planned for it (`leeway plan`); its mission digest must match.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Flight-controller link: udpout:HOST:PORT, udpin:HOST:PORT, tcpout:HOST:PORT, tcpin:HOST:PORT
    /// or serial:/dev/ttyAMA0:921600 (serial and TCP links are reopened with backoff if they drop).
    #[arg(long)]
    pub fc: Option<String>,
    /// Ground-station link, e.g. udpin:0.0.0.0:14551 or tcpin:0.0.0.0:5760 (any number of ground
    /// stations on either), or a radio on serial:PATH:BAUD.
    #[arg(long)]
    pub gcs: Option<String>,
    /// TOML file with any of these settings (unknown keys are errors).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Start as soon as telemetry arrives, without waiting for MAV_CMD_MISSION_START.
    #[arg(long)]
    pub autostart: bool,
    /// Do not arm the vehicle or switch it to guided on start (the pilot does that).
    #[arg(long)]
    pub no_arm: bool,
    /// Decision rule: paper (default) or expected.
    #[arg(long)]
    pub rule: Option<Rule>,
    /// Yaw-rate source of the decision: target (default) or measured.
    #[arg(long)]
    pub rate_source: Option<RateSource>,
    /// Setpoint rate, Hz of vehicle time (default 10).
    #[arg(long)]
    pub setpoint_hz: Option<f64>,
    /// Seconds without telemetry before the failsafe (default 2).
    #[arg(long)]
    pub telemetry_timeout: Option<f64>,
    /// File holding the ground-station link's MAVLink 2 signing key (64 hex digits).
    #[arg(long)]
    pub signing_key: Option<PathBuf>,
    /// Record a .tlog (there from the start, synced as it goes): the flight-controller link's
    /// MAVLink frames (both directions) and what the daemon sends the ground stations itself
    /// (decisions, texts, answers), so `leeway-gcs summary` tells the flight from it. A
    /// directory (or a path ending in /): a new numbered log per run, 00000001.tlog, …, the
    /// oldest deleted past tlog_keep_count / tlog_keep_bytes; a file: that file, or fly-1.tlog
    /// beside it if it exists (never overwritten).
    #[arg(long)]
    pub tlog: Option<PathBuf>,
    /// Fly with an unsigned ground link that reaches beyond this machine (without a signing
    /// key only a loopback ground link, 127.0.0.0/8 or ::1, is accepted).
    #[arg(long)]
    pub allow_unsigned_gcs: bool,
    /// The flight mark (default $STATE_DIRECTORY/flight.state under systemd): after a daemon
    /// that died while engaged, this one waits for a start command whatever --autostart says.
    #[arg(long)]
    pub state_file: Option<PathBuf>,
    /// Log format: human (default) or json.
    #[arg(long)]
    pub log_format: Option<LogFormat>,
    /// The vehicle's MAVLink system id (default 1).
    #[arg(long)]
    pub system_id: Option<u8>,
    /// Flight-controller profile: leeway (default: SET_POSITION_TARGET_LOCAL_NED, the bundled
    /// SITL) or ardupilot-blimp (RC overrides in VELOCITY mode; reads and checks the FC's
    /// parameters before it engages).
    #[arg(long)]
    pub fc_profile: Option<FcProfile>,
    /// ardupilot-blimp: command the surge alone (pitch = surge, roll 0) instead of the ground
    /// velocity the paper's airship would have in the decisions' wind (the default).
    #[arg(long)]
    pub no_wind_feed_forward: bool,
    /// Fly without the terrain look-ahead and clearance guard (the paper's pilot: the height
    /// target over the ground under the vehicle, no guard); config key `terrain_guard`.
    #[arg(long)]
    pub no_terrain_guard: bool,
    /// How the reported wind reaches the decisions: off (default, the paper's), calibrate
    /// (the in-flight air-data calibration's wind, the surge corrected by its bias) or weigh
    /// (calibrated, the difference to the plan's wind trusted only beyond its uncertainty);
    /// leeway profile only; config key `air_data`.
    #[arg(long)]
    pub air_data: Option<AirDataUse>,
    /// Every start (MAV_CMD_MISSION_START, --autostart) flies the identification script
    /// instead of the policy: yaw-rate steps and doublets, surge and climb steps inside a box
    /// round the start, ending in a hold that says "identification done"; record it with
    /// --tlog for `leeway identify`. Config key `identify`.
    #[arg(long)]
    pub identify: bool,
    /// A mission's start (not a resume) first flies the calibration manoeuvre: squares of
    /// reciprocal legs near the start until the air-data bias is known (1-σ below 0.07 m/s,
    /// at most 420 s), then back to the start and the mission's first decision; any pilot
    /// action ends it as it ends a mission. Needs --air-data calibrate or weigh. Config key
    /// `calibrate`.
    #[arg(long)]
    pub calibrate: bool,
}

impl FlyArgs {
    /// The flags as settings (unset flags are `None`).
    pub fn raw(&self) -> RawFlyConfig {
        RawFlyConfig {
            mission: self.mission.clone(),
            policy: self.policy.clone(),
            fc: self.fc.clone(),
            gcs: self.gcs.clone(),
            autostart: self.autostart.then_some(true),
            rule: self.rule,
            rate_source: self.rate_source,
            setpoint_hz: self.setpoint_hz,
            telemetry_timeout: self.telemetry_timeout,
            signing_key: self.signing_key.clone(),
            tlog: self.tlog.clone(),
            log_format: self.log_format,
            arm_and_guide: self.no_arm.then_some(false),
            system_id: self.system_id,
            hold_mode: None,
            guided_mode: None,
            gcs_allow: None,
            gcs_max_peers: None,
            gcs_peer_rate: None,
            lockstep_sim: None,
            fc_profile: self.fc_profile,
            set_origin: None,
            learn: None,
            frame_tolerance_m: None,
            wind_feed_forward: self.no_wind_feed_forward.then_some(false),
            terrain_guard: self.no_terrain_guard.then_some(false),
            // Config file only (deploy/leeway.toml, docs/terrain-safety.md).
            terrain_min_agl: None,
            terrain_hard_floor: None,
            climb_mps: None,
            terrain_lookahead_s: None,
            max_memory: None,
            allow_unsigned_gcs: self.allow_unsigned_gcs.then_some(true),
            state_file: self.state_file.clone(),
            tlog_keep_count: None,
            tlog_keep_bytes: None,
            air_data: self.air_data,
            identify: self.identify.then_some(true),
            // Config file only.
            identify_radius_m: None,
            identify_hold_s: None,
            identify_climb_m: None,
            calibrate: self.calibrate.then_some(true),
            // Config file only.
            calibrate_radius_m: None,
            calibrate_bias_sd_mps: None,
            calibrate_max_s: None,
        }
    }

    /// Flags over the config file, checked.
    pub fn config(&self) -> Result<FlyConfig, ConfigError> {
        let file = match &self.config {
            Some(p) => daemon::config::read_file(p)?,
            None => RawFlyConfig::default(),
        };
        let mut raw = self.raw().over(file);
        if raw.state_file.is_none() {
            raw.state_file = default_state_file(std::env::var("STATE_DIRECTORY").ok().as_deref());
        }
        FlyConfig::from_raw(raw)
    }
}

/// PURE: the flight mark's default place: `flight.state` in the first of systemd's
/// `$STATE_DIRECTORY` (colon-separated; the unit's `StateDirectory=`), none outside systemd.
pub fn default_state_file(state_directory: Option<&str>) -> Option<PathBuf> {
    let first = state_directory?.split(':').next()?;
    (!first.is_empty()).then(|| PathBuf::from(first).join("flight.state"))
}

/// Load, open, fly until `shutdown`.
pub async fn fly(
    config: &FlyConfig,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<Summary, FlyError> {
    let (mission, policy) = daemon::load(config)?;
    let (fc, gcs) = daemon::open_links(config).await?;
    // (A tcpout: or serial: ground link has no local address to show.)
    let local_gcs = gcs.local_addr().map(|a| a.to_string()).unwrap_or_default();
    tracing::info!(
        fc = %config.fc,
        gcs = %config.gcs,
        local_gcs = %local_gcs,
        rule = %config.settings.rule,
        rate_source = %config.settings.rate_source,
        "leeway fly: waiting for the flight controller"
    );
    let result = daemon::run(&mission, &policy, config, fc.clone(), gcs, shutdown).await;
    if let Err(e) = fc.finish_tlog() {
        tracing::warn!("{e}");
    }
    Ok(result?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flight_mark_defaults_to_systemds_first_state_directory() {
        assert_eq!(default_state_file(None), None);
        assert_eq!(default_state_file(Some("")), None);
        assert_eq!(
            default_state_file(Some("/var/lib/leeway")),
            Some(PathBuf::from("/var/lib/leeway/flight.state"))
        );
        assert_eq!(
            default_state_file(Some("/var/lib/leeway:/var/lib/other")),
            Some(PathBuf::from("/var/lib/leeway/flight.state"))
        );
    }
}
