//! The daemon's settings: a TOML file (`--config`) overlaid by command-line flags (flags win),
//! checked into one [`FlyConfig`]. Unknown keys in the file are errors naming the key.

use super::gcs::Grant;
use super::params::{self, SPECS};
pub use crate::fc::FcProfile;
use crate::link::{parse_key_hex, Address, KeyError};
use crate::pilot::calibration_manoeuvre::{self as cal, CalibrateSettings};
use crate::pilot::decision::Rule;
use crate::pilot::guidance::Modes;
use crate::pilot::identification::IdentifySettings;
/// The rate source is the pilot's setting; re-exported where the daemon's settings live.
pub use crate::pilot::settings::RateSource;
use crate::pilot::settings::{GuardSettings, Settings};
use crate::wind::weight::AirDataUse;

use serde::Deserialize;
use std::path::{Path, PathBuf};

/// How logs are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogFormat {
    #[default]
    Human,
    Json,
}

impl std::str::FromStr for LogFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "human" => Ok(LogFormat::Human),
            "json" => Ok(LogFormat::Json),
            _ => Err(format!(
                "unknown log format {s:?}: expected \"human\" or \"json\""
            )),
        }
    }
}

/// Every setting, each optional: the shape of both the TOML file and the flags. It is its
/// own shape (not [`FlyConfig`]) because every key may be missing from either, so the flags
/// can be laid over the file ([`RawFlyConfig::over`]) before the defaults and the checks of
/// [`FlyConfig::from_raw`], which need both.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFlyConfig {
    pub mission: Option<PathBuf>,
    pub policy: Option<PathBuf>,
    pub fc: Option<String>,
    pub gcs: Option<String>,
    pub autostart: Option<bool>,
    #[serde(default, deserialize_with = "named::rule")]
    pub rule: Option<Rule>,
    #[serde(default, deserialize_with = "named::rate_source")]
    pub rate_source: Option<RateSource>,
    pub setpoint_hz: Option<f64>,
    pub telemetry_timeout: Option<f64>,
    pub signing_key: Option<PathBuf>,
    pub tlog: Option<PathBuf>,
    #[serde(default, deserialize_with = "named::log_format")]
    pub log_format: Option<LogFormat>,
    /// Arm and switch to guided on start (off for autopilots where the pilot must do that).
    pub arm_and_guide: Option<bool>,
    /// The vehicle's MAVLink system id (the daemon is component 191 of it).
    pub system_id: Option<u8>,
    /// `custom_mode` of the vehicle's hold mode (ArduPilot Blimp LOITER = 3).
    pub hold_mode: Option<u32>,
    /// `custom_mode` of the vehicle's guided mode (ArduPilot Blimp VELOCITY = 2).
    pub guided_mode: Option<u32>,
    /// Ground peers that may command and set parameters ([`super::gcs::Grant`]: `"IP"`,
    /// `"IP:PORT"`, `"sysid:N"`); the others are read-only. Unset: every peer may.
    pub gcs_allow: Option<Vec<String>>,
    /// The most ground-station peers at once on a `udpin` ground link (default 8).
    pub gcs_max_peers: Option<usize>,
    /// Frames per second each ground peer may send (default 50, bursts of twice that).
    pub gcs_peer_rate: Option<u32>,
    /// The flight controller is a lockstep simulator (`leeway-sitl --lockstep`), whose clock
    /// advances only with the daemon's messages: the watchdog then allows
    /// [`super::watchdog::LOCKSTEP_TELEMETRY_TIMEOUT_S`] of wall time, whatever
    /// `telemetry_timeout` says. Config file only (no flag, no parameter); never for a vehicle.
    pub lockstep_sim: Option<bool>,
    /// The flight controller's profile ([`FcProfile`]): `"leeway"` (default) or
    /// `"ardupilot-blimp"`.
    #[serde(default, deserialize_with = "named::fc_profile")]
    pub fc_profile: Option<FcProfile>,
    /// On a mission with a `[site]`, send `SET_GPS_GLOBAL_ORIGIN` (the site's anchor at the
    /// terrain's height there) when the flight controller reports no EKF origin: for a
    /// vehicle without GPS, powered up on the ground at the anchor (`deploy/README.md`).
    /// Config file only; off by default (an origin the FC has is never overwritten).
    pub set_origin: Option<bool>,
    /// Whether the wind learned in flight may ask for a replan: the start value of the
    /// `LW_LEARN` parameter (default on). `leeway eval --via udp` turns it off, so its flights
    /// fly the fixed plan as the in-process eval's do.
    pub learn: Option<bool>,
    /// On a mission with a `[site]`: how far apart (m, horizontally or vertically)
    /// `GLOBAL_POSITION_INT` and `LOCAL_POSITION_NED` through the EKF origin may place the
    /// vehicle before the daemon refuses to fly ([`super::origin`]; default 2 m).
    pub frame_tolerance_m: Option<f64>,
    /// `ardupilot-blimp`: command the ground velocity the paper's airship would have in the
    /// wind the decisions fly on (surge along the heading plus that wind), so VELOCITY mode's
    /// ground-velocity hold moves the vehicle as the plan predicts (default on; off: the
    /// plain mapping, pitch = surge, roll 0). Needs `MAX_VEL_XY` for the surge plus the
    /// policy's strongest designated wind.
    pub wind_feed_forward: Option<bool>,
    /// The terrain look-ahead and clearance guard (`docs/terrain-safety.md`; default on). Off
    /// flies the paper's pilot: the height target over the ground under the vehicle, no guard.
    /// Config file only, as are the four keys below.
    pub terrain_guard: Option<bool>,
    /// Height of the hull's centre above the ground below which the guard slows down and
    /// climbs, m (default 3.0).
    pub terrain_min_agl: Option<f64>,
    /// Height above the ground below which the flight holds, m (default 2.0).
    pub terrain_hard_floor: Option<f64>,
    /// The climb the vehicle can hold over the ground, m/s (default 0.25): sets the look-ahead.
    pub climb_mps: Option<f64>,
    /// The look-ahead horizon, s (default: `cruise_agl / climb_mps`, 5 to 120 s).
    pub terrain_lookahead_s: Option<f64>,
    /// How the reported wind reaches the decisions (`docs/learning-the-wind.md`): `"off"`
    /// (default, the paper's: trusted whole), `"calibrate"` (the in-flight air-data
    /// calibration's wind, and the surge setpoints corrected by its surge bias) or `"weigh"`
    /// (calibrated, and the difference to the designated wind trusted only beyond its
    /// uncertainty). `leeway` profile only. Also `--air-data`.
    #[serde(default, deserialize_with = "named::air_data")]
    pub air_data: Option<AirDataUse>,
    /// The memory budget for the mission and policy loaded at start and for planning the
    /// mission (a replan in flight plans its grid): `"4G"`, `"512M"` or bytes (default 4G,
    /// [`crate::mission::budget`]). Config file only.
    pub max_memory: Option<String>,
    /// Fly with an unsigned ground link that is not on this machine (default false: without
    /// `signing_key` only a loopback ground link, 127.0.0.0/8 or ::1, is accepted).
    pub allow_unsigned_gcs: Option<bool>,
    /// The flight mark ([`super::flight_state`]): a file in the service's state directory
    /// (default `$STATE_DIRECTORY/flight.state` under systemd, none otherwise).
    pub state_file: Option<PathBuf>,
    /// With `tlog` a directory: the most flight logs kept in it (default 200). Config file only.
    pub tlog_keep_count: Option<usize>,
    /// With `tlog` a directory: the most bytes its flight logs may take together, `"4G"`,
    /// `"512M"` or bytes (default 4G, a quarter of a 16 GB card). Config file only.
    pub tlog_keep_bytes: Option<String>,
    /// Every start flies the identification script instead of the policy
    /// (`docs/pilot-authority.md`, the identification flight); also `--identify`. A ground
    /// station's `MAV_CMD_USER_1` flies it whatever this says.
    pub identify: Option<bool>,
    /// The identification flight's box: a circle this many metres round its start (default
    /// 100). Config file only, as are the two keys below.
    pub identify_radius_m: Option<f64>,
    /// How long each identification leg holds its setpoint, s (default: the mission's
    /// decision period).
    pub identify_hold_s: Option<f64>,
    /// The identification flight's climb step above the cruise height, m (default: the
    /// mission's cruise height).
    pub identify_climb_m: Option<f64>,
    /// A mission's start flies the calibration manoeuvre first (`docs/learning-the-wind.md`,
    /// the calibration manoeuvre): squares of reciprocal legs near the start until the
    /// air-data bias is known, then back to the start and the mission. Needs `air_data`
    /// `calibrate` or `weigh`. Also `--calibrate`.
    pub calibrate: Option<bool>,
    /// The manoeuvre's box: a circle this many metres round the start (default 60). Config
    /// file only, as are the two keys below.
    pub calibrate_radius_m: Option<f64>,
    /// The manoeuvre ends once the bias 1-σ is below this on both axes, m/s (default 0.07).
    pub calibrate_bias_sd_mps: Option<f64>,
    /// The longest the manoeuvre flies, s (default 420); then the mission, bias known or not.
    pub calibrate_max_s: Option<f64>,
}

impl RawFlyConfig {
    /// Only the four keys without a default (`mission`, `policy`, `fc`, `gcs`): once checked,
    /// every other setting is its default.
    pub fn with_required(mission: &Path, policy: &Path, fc: &str, gcs: &str) -> Self {
        RawFlyConfig {
            mission: Some(mission.to_path_buf()),
            policy: Some(policy.to_path_buf()),
            fc: Some(fc.to_string()),
            gcs: Some(gcs.to_string()),
            ..Default::default()
        }
    }

    /// `self` (the flags) where set, else `file`.
    pub fn over(self, file: RawFlyConfig) -> RawFlyConfig {
        RawFlyConfig {
            mission: self.mission.or(file.mission),
            policy: self.policy.or(file.policy),
            fc: self.fc.or(file.fc),
            gcs: self.gcs.or(file.gcs),
            autostart: self.autostart.or(file.autostart),
            rule: self.rule.or(file.rule),
            rate_source: self.rate_source.or(file.rate_source),
            setpoint_hz: self.setpoint_hz.or(file.setpoint_hz),
            telemetry_timeout: self.telemetry_timeout.or(file.telemetry_timeout),
            signing_key: self.signing_key.or(file.signing_key),
            tlog: self.tlog.or(file.tlog),
            log_format: self.log_format.or(file.log_format),
            arm_and_guide: self.arm_and_guide.or(file.arm_and_guide),
            system_id: self.system_id.or(file.system_id),
            hold_mode: self.hold_mode.or(file.hold_mode),
            guided_mode: self.guided_mode.or(file.guided_mode),
            gcs_allow: self.gcs_allow.or(file.gcs_allow),
            gcs_max_peers: self.gcs_max_peers.or(file.gcs_max_peers),
            gcs_peer_rate: self.gcs_peer_rate.or(file.gcs_peer_rate),
            lockstep_sim: self.lockstep_sim.or(file.lockstep_sim),
            fc_profile: self.fc_profile.or(file.fc_profile),
            set_origin: self.set_origin.or(file.set_origin),
            learn: self.learn.or(file.learn),
            frame_tolerance_m: self.frame_tolerance_m.or(file.frame_tolerance_m),
            wind_feed_forward: self.wind_feed_forward.or(file.wind_feed_forward),
            terrain_guard: self.terrain_guard.or(file.terrain_guard),
            terrain_min_agl: self.terrain_min_agl.or(file.terrain_min_agl),
            terrain_hard_floor: self.terrain_hard_floor.or(file.terrain_hard_floor),
            climb_mps: self.climb_mps.or(file.climb_mps),
            terrain_lookahead_s: self.terrain_lookahead_s.or(file.terrain_lookahead_s),
            air_data: self.air_data.or(file.air_data),
            max_memory: self.max_memory.or(file.max_memory),
            allow_unsigned_gcs: self.allow_unsigned_gcs.or(file.allow_unsigned_gcs),
            state_file: self.state_file.or(file.state_file),
            tlog_keep_count: self.tlog_keep_count.or(file.tlog_keep_count),
            tlog_keep_bytes: self.tlog_keep_bytes.or(file.tlog_keep_bytes),
            identify: self.identify.or(file.identify),
            identify_radius_m: self.identify_radius_m.or(file.identify_radius_m),
            identify_hold_s: self.identify_hold_s.or(file.identify_hold_s),
            identify_climb_m: self.identify_climb_m.or(file.identify_climb_m),
            calibrate: self.calibrate.or(file.calibrate),
            calibrate_radius_m: self.calibrate_radius_m.or(file.calibrate_radius_m),
            calibrate_bias_sd_mps: self.calibrate_bias_sd_mps.or(file.calibrate_bias_sd_mps),
            calibrate_max_s: self.calibrate_max_s.or(file.calibrate_max_s),
        }
    }
}

/// Why the settings cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("config {path}: {message}")]
    Toml { path: PathBuf, message: String },
    #[error("`{0}` is not set (give --{0} or `{1} = ...` in the config file)")]
    Missing(&'static str, &'static str),
    #[error("{field}: {why}")]
    Value { field: &'static str, why: String },
    #[error("signing_key {path}: {source}")]
    KeyFile {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("signing_key {path}: {source}")]
    Key { path: PathBuf, source: KeyError },
    #[error(
        "signing_key {path}: mode {mode:04o} lets others read or change the key: \
         `chmod 0600` it (or 0640 with group leeway, as deploy/install.sh makes it)"
    )]
    KeyMode { path: PathBuf, mode: u32 },
}

/// The checked settings of `leeway fly`: every key filled (its default where neither the
/// flags nor the file set it) and checked, which is what the daemon reads. The pilot's part is
/// one [`Settings`], copied whole into the parameters ([`FlyConfig::tunables_at_start`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FlyConfig {
    pub mission: PathBuf,
    pub policy: PathBuf,
    pub fc: Address,
    pub gcs: Address,
    pub autostart: bool,
    /// The pilot's settings as the daemon starts (the flags and keys `rule`, `rate_source`,
    /// `setpoint_hz`, the guard's, `air_data`); the parameters
    /// ([`super::params::Tunables`]) change a copy of them in flight.
    pub settings: Settings,
    /// Seconds of wall time without telemetry before the failsafe.
    pub telemetry_timeout_s: f64,
    /// The MAVLink 2 signing key of the ground-station link.
    pub signing_key: Option<[u8; 32]>,
    pub tlog: Option<PathBuf>,
    pub log_format: LogFormat,
    pub arm_and_guide: bool,
    pub system_id: u8,
    pub hold_mode: u32,
    pub guided_mode: u32,
    /// Who may command and set parameters (empty: every peer).
    pub gcs_allow: Vec<Grant>,
    /// The most ground-station peers at once (`udpin` ground link).
    pub gcs_max_peers: usize,
    /// Frames per second each ground peer may send.
    pub gcs_peer_rate: u32,
    /// The vehicle is a lockstep simulator ([`RawFlyConfig::lockstep_sim`]).
    pub lockstep_sim: bool,
    /// How setpoints reach the flight controller, and which modes are guided and hold.
    pub fc_profile: FcProfile,
    /// Set the EKF origin from the site when the FC has none ([`RawFlyConfig::set_origin`]).
    pub set_origin: bool,
    /// `LW_LEARN` at start ([`RawFlyConfig::learn`]).
    pub learn: bool,
    /// The global/local position tolerance, m ([`RawFlyConfig::frame_tolerance_m`]).
    pub frame_tolerance_m: f64,
    /// `ardupilot-blimp` feeds the decisions' wind forward onto the sticks
    /// ([`RawFlyConfig::wind_feed_forward`]); always false for `leeway`.
    pub wind_feed_forward: bool,
    /// The memory budget, bytes ([`RawFlyConfig::max_memory`]).
    pub max_memory: u64,
    /// An unsigned ground link off this machine was asked for explicitly.
    pub allow_unsigned_gcs: bool,
    /// The flight mark's file ([`RawFlyConfig::state_file`]).
    pub state_file: Option<PathBuf>,
    /// What a tlog directory keeps ([`RawFlyConfig::tlog_keep_count`], `tlog_keep_bytes`).
    pub tlog_keep: crate::link::tlog_files::Keep,
    /// Starts fly the identification script ([`RawFlyConfig::identify`]).
    pub identify: bool,
    /// The identification flight's box, hold and climb ([`RawFlyConfig::identify_radius_m`]
    /// and after); checked against the mission when a flight starts.
    pub identification: IdentifySettings,
    /// A mission's start flies the calibration manoeuvre first, with these settings
    /// ([`RawFlyConfig::calibrate`] and after); checked against the mission at start.
    pub calibrate: Option<CalibrateSettings>,
}

/// Ground peers at once by default: a few stations and a router or two.
pub const DEFAULT_GCS_MAX_PEERS: usize = 8;
/// The most ground peers a config may ask for: telemetry goes to each.
pub const MAX_GCS_PEERS: usize = 64;
/// Frames per second a ground peer may send by default (a station sends a heartbeat a second
/// and a burst of parameter or mission requests now and then).
pub const DEFAULT_GCS_PEER_RATE: u32 = 50;

/// Read a TOML config file (unknown keys are errors naming the key).
pub fn read_file(path: &Path) -> Result<RawFlyConfig, ConfigError> {
    let text =
        crate::bounded_file::read_text(path, crate::bounded_file::MAX_TEXT_BYTES).map_err(|e| {
            ConfigError::Read {
                path: path.to_path_buf(),
                source: e.into(),
            }
        })?;
    parse_toml(&text, path)
}

/// Parse config text; `path` only names it in errors.
pub fn parse_toml(text: &str, path: &Path) -> Result<RawFlyConfig, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Toml {
        path: path.to_path_buf(),
        message: e.message().to_string(),
    })
}

/// `v` if it lies in the range of parameter `index` of [`SPECS`] (one source of truth for the
/// config file, the flags and `PARAM_SET`).
fn in_range(field: &'static str, index: usize, v: f64) -> Result<f64, ConfigError> {
    let spec = &SPECS[index];
    spec.check(v).map_err(|why| ConfigError::Value {
        field,
        why: format!("{v} is outside the {} {why}", spec.name),
    })
}

fn within<T: PartialOrd + std::fmt::Display>(
    field: &'static str,
    v: T,
    lo: T,
    hi: T,
) -> Result<T, ConfigError> {
    if v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(ConfigError::Value {
            field,
            why: format!("{v} is outside {lo}..={hi}"),
        })
    }
}

/// `v` if it is a positive number.
fn positive(field: &'static str, v: f64) -> Result<f64, ConfigError> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(ConfigError::Value {
            field,
            why: format!("{v} must be a positive number"),
        })
    }
}

fn address(field: &'static str, s: &str) -> Result<Address, ConfigError> {
    s.parse()
        .map_err(|e: crate::link::AddressError| ConfigError::Value {
            field,
            why: e.to_string(),
        })
}

/// Read a signing key file: exactly 32 raw bytes (`head -c 32 /dev/urandom > key`), or 64 hex
/// digits with optional surrounding white space.
///
/// The file must not be readable or writable by others, nor writable by its group (the
/// deployed key is `0640 root:leeway`): a key anyone can read is no key, one anyone can write
/// lets them choose it.
pub fn read_key(path: &Path) -> Result<[u8; 32], ConfigError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let meta = std::fs::metadata(path).map_err(|source| ConfigError::KeyFile {
            path: path.to_path_buf(),
            source,
        })?;
        let mode = meta.permissions().mode() & 0o777;
        if mode & 0o027 != 0 {
            return Err(ConfigError::KeyMode {
                path: path.to_path_buf(),
                mode,
            });
        }
    }
    // 64 hex digits and white space: 4 KiB is more than any key file.
    let bytes = crate::bounded_file::read(path, 4096).map_err(|e| ConfigError::KeyFile {
        path: path.to_path_buf(),
        source: e.into(),
    })?;
    if let Ok(raw) = <[u8; 32]>::try_from(bytes.as_slice()) {
        // 32 bytes that are not all hex digits are a raw key (a 32-character hex text
        // would be half a key and is refused below as too short).
        if !raw.iter().all(u8::is_ascii_hexdigit) {
            return Ok(raw);
        }
    }
    parse_key_hex(&String::from_utf8_lossy(&bytes)).map_err(|source| ConfigError::Key {
        path: path.to_path_buf(),
        source,
    })
}

impl FlyConfig {
    /// The parameters as the daemon starts: these settings, and `pin` (off, at the plan's
    /// free stream: `daemon::learning::plan_pin`).
    pub fn tunables_at_start(&self, pin: params::WindPin) -> params::Tunables {
        params::Tunables {
            settings: self.settings,
            telemetry_timeout_s: self.telemetry_timeout_s,
            learn: self.learn,
            pin,
        }
    }

    /// Check merged settings and fill the defaults (rule `paper`, rate source `target`,
    /// 10 Hz setpoints, 2 s telemetry timeout, arm and guide on, system 1, modes 3/2, every
    /// ground peer may command, 8 ground peers of 50 frames/s). The setpoint rate and the
    /// telemetry timeout must lie in the ranges of their parameters ([`params::SPECS`]). Each
    /// key's own value was typed when it was read (the file's serde, the flags' clap); what is
    /// checked here is ranges and the rules that involve several keys.
    pub fn from_raw(raw: RawFlyConfig) -> Result<Self, ConfigError> {
        let value = |field: &'static str| move |why: String| ConfigError::Value { field, why };
        let setpoint_hz = in_range(
            "setpoint_hz",
            params::SETPOINT_HZ,
            raw.setpoint_hz.unwrap_or(10.0),
        )?;
        let fc = fc_interface(&raw)?;
        let guard = guard_settings(&raw)?;
        let (air_data, calibrate) = air_data_settings(&raw, fc.profile)?;
        let ground = ground_link(&raw)?;
        let tlog_keep = tlog_keep(&raw)?;
        let identification = identification(&raw)?;
        Ok(FlyConfig {
            mission: raw
                .mission
                .ok_or(ConfigError::Missing("mission", "mission"))?,
            policy: raw.policy.ok_or(ConfigError::Missing("policy", "policy"))?,
            fc: address("fc", &raw.fc.ok_or(ConfigError::Missing("fc", "fc"))?)?,
            gcs: ground.gcs,
            autostart: raw.autostart.unwrap_or(false),
            settings: Settings {
                rule: raw.rule.unwrap_or(Rule::Paper),
                rate_source: raw.rate_source.unwrap_or(RateSource::Target),
                setpoint_hz,
                guard,
                air_data,
                // Only the leeway profile's setpoints are an airspeed the flight controller holds.
                correct_surge: fc.profile == FcProfile::Leeway,
            },
            telemetry_timeout_s: in_range(
                "telemetry_timeout",
                params::TELEMETRY_TIMEOUT,
                raw.telemetry_timeout.unwrap_or(2.0),
            )?,
            signing_key: ground.signing_key,
            tlog: raw.tlog,
            log_format: raw.log_format.unwrap_or_default(),
            arm_and_guide: raw.arm_and_guide.unwrap_or(true),
            system_id: raw.system_id.unwrap_or(1),
            hold_mode: fc.modes.hold,
            guided_mode: fc.modes.guided,
            gcs_allow: ground.gcs_allow,
            gcs_max_peers: ground.max_peers,
            gcs_peer_rate: ground.peer_rate,
            lockstep_sim: raw.lockstep_sim.unwrap_or(false),
            fc_profile: fc.profile,
            set_origin: raw.set_origin.unwrap_or(false),
            learn: raw.learn.unwrap_or(true),
            frame_tolerance_m: within(
                "frame_tolerance_m",
                raw.frame_tolerance_m
                    .unwrap_or(super::origin::DEFAULT_TOLERANCE_M),
                super::origin::TOLERANCE_RANGE_M.0,
                super::origin::TOLERANCE_RANGE_M.1,
            )?,
            wind_feed_forward: fc.wind_feed_forward,
            max_memory: match raw.max_memory.as_deref() {
                Some(m) => crate::mission::budget::parse_bytes(m).map_err(value("max_memory"))?,
                None => crate::mission::budget::DEFAULT_MAX_MEMORY,
            },
            allow_unsigned_gcs: ground.allow_unsigned,
            state_file: raw.state_file,
            tlog_keep,
            identify: raw.identify.unwrap_or(false),
            identification,
            calibrate,
        })
    }
}

/// The flight controller's interface: its profile, the modes it flies, whether the wind is
/// fed forward onto its sticks.
struct FcInterface {
    profile: FcProfile,
    modes: Modes,
    wind_feed_forward: bool,
}

/// The profile's keys, checked together: a profile that fixes its modes refuses others, and
/// the wind is fed forward only where the setpoint is a ground velocity.
fn fc_interface(raw: &RawFlyConfig) -> Result<FcInterface, ConfigError> {
    let profile = raw.fc_profile.unwrap_or_default();
    let modes = profile.modes(Modes {
        guided: raw.guided_mode.unwrap_or(2),
        hold: raw.hold_mode.unwrap_or(3),
    });
    for (field, set, fixed) in [
        ("guided_mode", raw.guided_mode, modes.guided),
        ("hold_mode", raw.hold_mode, modes.hold),
    ] {
        if let Some(m) = set.filter(|&m| m != fixed) {
            return Err(ConfigError::Value {
                field,
                why: format!("{m}: the {profile} profile flies mode {fixed}"),
            });
        }
    }
    let wind_feed_forward = match (profile, raw.wind_feed_forward) {
        (FcProfile::ArdupilotBlimp, set) => set.unwrap_or(true),
        (FcProfile::Leeway, Some(true)) => {
            return Err(ConfigError::Value {
                field: "wind_feed_forward",
                why: "the leeway profile commands an airspeed: there is no ground velocity to feed the wind into (ardupilot-blimp only)".into(),
            })
        }
        (FcProfile::Leeway, _) => false,
    };
    Ok(FcInterface {
        profile,
        modes,
        wind_feed_forward,
    })
}

/// `air_data` and the calibration manoeuvre: the calibration needs a wind measured against
/// the air (the leeway profile), the manoeuvre needs the calibration.
fn air_data_settings(
    raw: &RawFlyConfig,
    profile: FcProfile,
) -> Result<(AirDataUse, Option<CalibrateSettings>), ConfigError> {
    let air_data = raw.air_data.unwrap_or_default();
    if air_data.calibrates() && profile != FcProfile::Leeway {
        return Err(ConfigError::Value {
            field: "air_data",
            why: format!("{air_data}: the {profile} profile reports no wind measured against the air (its VELOCITY mode holds a ground velocity): there is nothing to calibrate (leeway profile only)"),
        });
    }
    let calibrate = calibrate_settings(raw)?;
    if calibrate.is_some() && !air_data.calibrates() {
        return Err(ConfigError::Value {
            field: "calibrate",
            why: "the manoeuvre feeds the air-data calibration, which air_data = off does not use: set air_data to calibrate or weigh".into(),
        });
    }
    Ok((air_data, calibrate))
}

/// The ground link and who may use it.
struct GroundLink {
    gcs: Address,
    gcs_allow: Vec<Grant>,
    signing_key: Option<[u8; 32]>,
    allow_unsigned: bool,
    max_peers: usize,
    peer_rate: u32,
}

/// The ground link's keys, checked together: an unsigned link must stay on this machine
/// unless `allow_unsigned_gcs` says otherwise.
fn ground_link(raw: &RawFlyConfig) -> Result<GroundLink, ConfigError> {
    let gcs_allow = raw
        .gcs_allow
        .as_deref()
        .unwrap_or_default()
        .iter()
        .map(|g| g.parse())
        .collect::<Result<Vec<Grant>, String>>()
        .map_err(|why| ConfigError::Value {
            field: "gcs_allow",
            why,
        })?;
    let gcs = address(
        "gcs",
        raw.gcs
            .as_deref()
            .ok_or(ConfigError::Missing("gcs", "gcs"))?,
    )?;
    let signing_key = raw.signing_key.as_deref().map(read_key).transpose()?;
    let allow_unsigned = raw.allow_unsigned_gcs.unwrap_or(false);
    if signing_key.is_none() && !allow_unsigned && !on_this_machine(&gcs) {
        return Err(ConfigError::Value {
            field: "signing_key",
            why: unsigned_refusal(&gcs),
        });
    }
    Ok(GroundLink {
        gcs,
        gcs_allow,
        signing_key,
        allow_unsigned,
        max_peers: within(
            "gcs_max_peers",
            raw.gcs_max_peers.unwrap_or(DEFAULT_GCS_MAX_PEERS),
            1,
            MAX_GCS_PEERS,
        )?,
        peer_rate: within(
            "gcs_peer_rate",
            raw.gcs_peer_rate.unwrap_or(DEFAULT_GCS_PEER_RATE),
            1,
            10_000,
        )?,
    })
}

/// What a tlog directory keeps (`tlog_keep_count`, `tlog_keep_bytes`).
fn tlog_keep(raw: &RawFlyConfig) -> Result<crate::link::tlog_files::Keep, ConfigError> {
    let d = crate::link::tlog_files::Keep::default();
    Ok(crate::link::tlog_files::Keep {
        count: within(
            "tlog_keep_count",
            raw.tlog_keep_count.unwrap_or(d.count),
            1,
            1_000_000,
        )?,
        bytes: match raw.tlog_keep_bytes.as_deref() {
            Some(b) => {
                crate::mission::budget::parse_bytes(b).map_err(|why| ConfigError::Value {
                    field: "tlog_keep_bytes",
                    why,
                })?
            }
            None => d.bytes,
        },
    })
}

/// The identification flight's box, hold and climb (`identify_*`).
fn identification(raw: &RawFlyConfig) -> Result<IdentifySettings, ConfigError> {
    Ok(IdentifySettings {
        radius_m: positive(
            "identify_radius_m",
            raw.identify_radius_m
                .unwrap_or(crate::pilot::identification::DEFAULT_RADIUS_M),
        )?,
        hold_s: raw
            .identify_hold_s
            .map(|v| positive("identify_hold_s", v))
            .transpose()?,
        climb_m: raw
            .identify_climb_m
            .map(|v| within("identify_climb_m", v, 0.0, 1000.0))
            .transpose()?,
    })
}

/// The keys whose value is a word naming a setting ([`Rule`], [`RateSource`], [`LogFormat`],
/// [`FcProfile`], [`AirDataUse`]), read by the setting's own `FromStr`: a word it does not
/// know is an error naming the key (`rule: unknown decision rule "best": ...`).
mod named {
    use serde::{de::Error as _, Deserialize, Deserializer};
    use std::str::FromStr;

    fn by_name<'de, D, T>(d: D, key: &str) -> Result<Option<T>, D::Error>
    where
        D: Deserializer<'de>,
        T: FromStr<Err = String>,
    {
        Option::<String>::deserialize(d)?
            .map(|word| {
                word.parse()
                    .map_err(|why| D::Error::custom(format!("{key}: {why}")))
            })
            .transpose()
    }

    macro_rules! key {
        ($name:ident, $t:ty) => {
            pub fn $name<'de, D: Deserializer<'de>>(d: D) -> Result<Option<$t>, D::Error> {
                by_name(d, stringify!($name))
            }
        };
    }

    key!(rule, crate::pilot::decision::Rule);
    key!(rate_source, super::RateSource);
    key!(log_format, super::LogFormat);
    key!(fc_profile, super::FcProfile);
    key!(air_data, super::AirDataUse);
}

/// The calibration manoeuvre's settings from the `calibrate*` keys (`None`: off); a bad value
/// names its key.
fn calibrate_settings(raw: &RawFlyConfig) -> Result<Option<CalibrateSettings>, ConfigError> {
    if !raw.calibrate.unwrap_or(false) {
        return Ok(None);
    }
    let d = CalibrateSettings::default();
    Ok(Some(CalibrateSettings {
        radius_m: positive(
            "calibrate_radius_m",
            raw.calibrate_radius_m.unwrap_or(cal::DEFAULT_RADIUS_M),
        )?,
        bias_sd_mps: positive(
            "calibrate_bias_sd_mps",
            raw.calibrate_bias_sd_mps.unwrap_or(d.bias_sd_mps),
        )?,
        max_s: positive("calibrate_max_s", raw.calibrate_max_s.unwrap_or(d.max_s))?,
    }))
}

/// PURE: whether a ground link can only reach peers on this machine (loopback addresses): a
/// bench with a ground station or a SITL beside the daemon, where nobody else can send.
pub fn on_this_machine(gcs: &Address) -> bool {
    match gcs {
        Address::UdpIn(a) | Address::UdpOut(a) | Address::TcpIn(a) | Address::TcpOut(a) => {
            a.ip().is_loopback()
        }
        Address::Serial { .. } => false,
    }
}

/// What `leeway fly` says when it refuses an unsigned ground link off this machine.
fn unsigned_refusal(gcs: &Address) -> String {
    format!(
        "the ground link {gcs} is not signed and reaches beyond this machine: anyone on that \
         network could start, hold or replan the airship. Make a key (as root: \
         `head -c 32 /dev/urandom > /etc/leeway/signing.key; chgrp leeway /etc/leeway/signing.key; \
         chmod 0640 /etc/leeway/signing.key`, or deploy/install.sh does it), set \
         `signing_key = \"/etc/leeway/signing.key\"` and give the same key to the ground station \
         (deploy/README.md); or set `allow_unsigned_gcs = true` (or --allow-unsigned-gcs) to fly it open"
    )
}

/// The guard's keys, checked: floors of 0.1 to 50 m with the hard floor below `min_agl`, a
/// climb of 0.01 to 5 m/s, a horizon of 1 to 600 s.
fn guard_settings(raw: &RawFlyConfig) -> Result<GuardSettings, ConfigError> {
    let d = GuardSettings::default();
    let hard_floor_m = within(
        "terrain_hard_floor",
        raw.terrain_hard_floor.unwrap_or(d.hard_floor_m),
        0.1,
        50.0,
    )?;
    let min_agl_m = within(
        "terrain_min_agl",
        raw.terrain_min_agl.unwrap_or(d.min_agl_m),
        0.1,
        50.0,
    )?;
    if min_agl_m <= hard_floor_m {
        return Err(ConfigError::Value {
            field: "terrain_min_agl",
            why: format!(
                "{min_agl_m} must lie above terrain_hard_floor {hard_floor_m} (the guard climbs before the flight holds)"
            ),
        });
    }
    Ok(GuardSettings {
        enabled: raw.terrain_guard.unwrap_or(d.enabled),
        min_agl_m,
        hard_floor_m,
        climb_mps: raw
            .climb_mps
            .map(|c| within("climb_mps", c, 0.01, 5.0))
            .transpose()?,
        lookahead_s: raw
            .terrain_lookahead_s
            .map(|t| within("terrain_lookahead_s", t, 1.0, 600.0))
            .transpose()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> RawFlyConfig {
        RawFlyConfig::with_required(
            Path::new("m.toml"),
            Path::new("p.policy"),
            "udpout:127.0.0.1:14550",
            "udpin:127.0.0.1:14551",
        )
    }

    /// A key file of `text` with `mode`.
    fn key_file(dir: &Path, name: &str, text: &[u8], mode: u32) -> PathBuf {
        use std::os::unix::fs::PermissionsExt;
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
        p
    }

    #[test]
    fn air_data_is_off_unless_asked_and_only_for_the_leeway_profile() {
        let c = FlyConfig::from_raw(base()).unwrap();
        assert_eq!(c.settings.air_data, AirDataUse::Off);
        let weigh = RawFlyConfig {
            air_data: Some(AirDataUse::Weigh),
            ..base()
        };
        assert_eq!(
            FlyConfig::from_raw(weigh.clone())
                .unwrap()
                .settings
                .air_data,
            AirDataUse::Weigh
        );
        let bad = parse_toml("air_data = \"on\"\n", Path::new("f.toml")).unwrap_err();
        assert!(
            bad.to_string().starts_with("config f.toml: air_data: "),
            "{bad}"
        );
        let blimp = FlyConfig::from_raw(RawFlyConfig {
            fc_profile: Some(FcProfile::ArdupilotBlimp),
            ..weigh
        })
        .unwrap_err();
        assert!(
            blimp.to_string().contains("nothing to calibrate"),
            "{blimp}"
        );
    }

    #[test]
    fn the_calibration_manoeuvre_is_off_unless_asked_and_needs_the_calibration() {
        assert_eq!(FlyConfig::from_raw(base()).unwrap().calibrate, None);
        let on = RawFlyConfig {
            calibrate: Some(true),
            air_data: Some(AirDataUse::Weigh),
            ..base()
        };
        assert_eq!(
            FlyConfig::from_raw(on.clone()).unwrap().calibrate,
            Some(CalibrateSettings::default())
        );
        let off = FlyConfig::from_raw(RawFlyConfig {
            air_data: None,
            ..on.clone()
        })
        .unwrap_err();
        assert!(off.to_string().starts_with("calibrate: "), "{off}");
        let bad = FlyConfig::from_raw(RawFlyConfig {
            calibrate_max_s: Some(-5.0),
            ..on.clone()
        })
        .unwrap_err();
        assert!(bad.to_string().starts_with("calibrate_max_s: "), "{bad}");
        let set = FlyConfig::from_raw(RawFlyConfig {
            calibrate_radius_m: Some(80.0),
            calibrate_bias_sd_mps: Some(0.05),
            calibrate_max_s: Some(200.0),
            ..on
        })
        .unwrap();
        assert_eq!(
            set.calibrate,
            Some(CalibrateSettings {
                radius_m: 80.0,
                bias_sd_mps: 0.05,
                max_s: 200.0
            })
        );
    }

    /// The file's words are read into the types the flags hold (one shape for both), and a
    /// word the type does not know is an error naming its key and the words it knows.
    #[test]
    fn the_files_words_are_the_settings_types_and_bad_words_name_their_key() {
        for fc_profile in [FcProfile::Leeway, FcProfile::ArdupilotBlimp] {
            for rule in [Rule::Paper, Rule::Expected] {
                for rate_source in [RateSource::Target, RateSource::Measured] {
                    for air_data in [AirDataUse::Off, AirDataUse::Calibrate, AirDataUse::Weigh] {
                        let text = format!(
                            "rule = \"{rule}\"\nrate_source = \"{rate_source}\"\nfc_profile = \"{fc_profile}\"\nair_data = \"{air_data}\"\nlog_format = \"json\"\n"
                        );
                        let raw = parse_toml(&text, Path::new("f.toml")).unwrap();
                        assert_eq!(
                            raw,
                            RawFlyConfig {
                                rule: Some(rule),
                                rate_source: Some(rate_source),
                                fc_profile: Some(fc_profile),
                                air_data: Some(air_data),
                                log_format: Some(LogFormat::Json),
                                ..RawFlyConfig::default()
                            }
                        );
                    }
                }
            }
        }
        for (text, key, known) in [
            ("rule = \"best\"", "rule", "\"expected\""),
            ("rate_source = \"gyro\"", "rate_source", "\"measured\""),
            ("fc_profile = \"px4\"", "fc_profile", "ardupilot-blimp"),
            ("air_data = \"on\"", "air_data", "\"weigh\""),
            ("log_format = \"xml\"", "log_format", "\"json\""),
        ] {
            let e = parse_toml(text, Path::new("f.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&format!("config f.toml: {key}: ")), "{e}");
            assert!(e.contains(known), "{text}: {e}");
        }
    }

    #[test]
    fn defaults_follow_the_spec() {
        let c = FlyConfig::from_raw(base()).unwrap();
        assert_eq!(c.settings.rule, Rule::Paper);
        assert_eq!(c.settings.rate_source, RateSource::Target);
        assert_eq!((c.settings.setpoint_hz, c.telemetry_timeout_s), (10.0, 2.0));
        assert!(c.arm_and_guide && !c.autostart);
        assert_eq!((c.system_id, c.hold_mode, c.guided_mode), (1, 3, 2));
        assert!(c.gcs_allow.is_empty());
        assert_eq!((c.gcs_max_peers, c.gcs_peer_rate), (8, 50));
        assert!(!c.lockstep_sim);
        assert!(!c.set_origin, "the daemon never sets an origin unless told");
        assert_eq!(c.frame_tolerance_m, 2.0);
        assert_eq!(
            c.settings.guard,
            GuardSettings::default(),
            "the guard is on"
        );
        assert_eq!(c.max_memory, crate::mission::budget::DEFAULT_MAX_MEMORY);
    }

    #[test]
    fn the_memory_budget_is_read_with_its_unit_and_a_bad_one_names_the_key() {
        let raw = parse_toml("max_memory = \"512M\"\n", Path::new("c.toml")).unwrap();
        let c = FlyConfig::from_raw(base().over(raw)).unwrap();
        assert_eq!(c.max_memory, 512 << 20);
        let raw = parse_toml("max_memory = \"lots\"\n", Path::new("c.toml")).unwrap();
        let e = FlyConfig::from_raw(base().over(raw))
            .unwrap_err()
            .to_string();
        assert!(e.contains("max_memory"), "{e}");
    }

    #[test]
    fn the_guard_keys_come_from_the_file_and_name_themselves_when_wrong() {
        let file = parse_toml(
            "terrain_guard = false\nterrain_min_agl = 4.0\nterrain_hard_floor = 2.5\nclimb_mps = 0.4\nterrain_lookahead_s = 30.0\n",
            Path::new("leeway.toml"),
        )
        .unwrap();
        let g = FlyConfig::from_raw(base().over(file))
            .unwrap()
            .settings
            .guard;
        assert_eq!(
            g,
            GuardSettings {
                enabled: false,
                min_agl_m: 4.0,
                hard_floor_m: 2.5,
                climb_mps: Some(0.4),
                lookahead_s: Some(30.0),
            }
        );
        for (raw, field) in [
            (
                RawFlyConfig {
                    terrain_min_agl: Some(f64::NAN),
                    ..base()
                },
                "terrain_min_agl",
            ),
            (
                RawFlyConfig {
                    terrain_min_agl: Some(1.5),
                    ..base()
                },
                "terrain_min_agl",
            ),
            (
                RawFlyConfig {
                    terrain_hard_floor: Some(0.0),
                    ..base()
                },
                "terrain_hard_floor",
            ),
            (
                RawFlyConfig {
                    climb_mps: Some(0.0),
                    ..base()
                },
                "climb_mps",
            ),
            (
                RawFlyConfig {
                    terrain_lookahead_s: Some(1e9),
                    ..base()
                },
                "terrain_lookahead_s",
            ),
        ] {
            let e = FlyConfig::from_raw(raw).unwrap_err().to_string();
            assert!(e.starts_with(field), "{field}: {e}");
        }
    }

    #[test]
    fn the_origin_keys_come_from_the_file_and_are_checked() {
        let file = parse_toml(
            "set_origin = true\nframe_tolerance_m = 5.0\n",
            Path::new("leeway.toml"),
        )
        .unwrap();
        let c = FlyConfig::from_raw(base().over(file)).unwrap();
        assert!(c.set_origin);
        assert!(c.learn, "learning is on unless the file says otherwise");
        assert_eq!(c.frame_tolerance_m, 5.0);
        let off = parse_toml("learn = false\n", Path::new("leeway.toml")).unwrap();
        assert!(!FlyConfig::from_raw(base().over(off)).unwrap().learn);
        for bad in [0.0, 0.05, 25.0, f64::NAN] {
            let e = FlyConfig::from_raw(RawFlyConfig {
                frame_tolerance_m: Some(bad),
                ..base()
            })
            .unwrap_err();
            assert!(e.to_string().starts_with("frame_tolerance_m"), "{e}");
        }
    }

    #[test]
    fn a_lockstep_simulator_is_said_in_the_file_not_by_a_long_timeout() {
        let file = parse_toml(
            "lockstep_sim = true
",
            Path::new("leeway.toml"),
        )
        .unwrap();
        let c = FlyConfig::from_raw(base().over(file)).unwrap();
        assert!(c.lockstep_sim);
        assert_eq!(
            c.telemetry_timeout_s, 2.0,
            "the parameter keeps its own value"
        );
    }

    #[test]
    fn settings_take_the_ranges_of_their_parameters() {
        for (hz, ok) in [(2.0, true), (50.0, true), (1.99, false), (50.5, false)] {
            let r = FlyConfig::from_raw(RawFlyConfig {
                setpoint_hz: Some(hz),
                ..base()
            });
            assert_eq!(r.is_ok(), ok, "{hz}");
        }
        for (s, ok) in [
            (0.2, true),
            (5.0, true),
            (0.1, false),
            (5.5, false),
            (30.0, false),
        ] {
            let r = FlyConfig::from_raw(RawFlyConfig {
                telemetry_timeout: Some(s),
                ..base()
            });
            assert_eq!(r.is_ok(), ok, "{s}");
        }
        let file = parse_toml(
            "gcs_allow = [\"127.0.0.1:14560\", \"sysid:255\", \"10.0.0.2\"]\ngcs_max_peers = 3\ngcs_peer_rate = 20\n",
            Path::new("leeway.toml"),
        )
        .unwrap();
        let c = FlyConfig::from_raw(base().over(file)).unwrap();
        assert_eq!(
            c.gcs_allow,
            vec![
                Grant::Addr("127.0.0.1:14560".parse().unwrap()),
                Grant::System(255),
                Grant::Ip("10.0.0.2".parse().unwrap())
            ]
        );
        assert_eq!((c.gcs_max_peers, c.gcs_peer_rate), (3, 20));
    }

    #[test]
    fn flags_win_over_the_file_and_unknown_keys_are_named() {
        let file = parse_toml(
            "rule = \"expected\"\nsetpoint_hz = 5.0\nrate_source = \"measured\"\n",
            Path::new("leeway.toml"),
        )
        .unwrap();
        let flags = RawFlyConfig {
            setpoint_hz: Some(20.0),
            ..base()
        };
        let c = FlyConfig::from_raw(flags.over(file)).unwrap();
        assert_eq!(c.settings.rule, Rule::Expected);
        assert_eq!(c.settings.rate_source, RateSource::Measured);
        assert_eq!(c.settings.setpoint_hz, 20.0);
        let e = parse_toml("setpoint_rate = 5\n", Path::new("leeway.toml")).unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("setpoint_rate") && s.contains("leeway.toml"),
            "{s}"
        );
    }

    #[test]
    fn key_files_hold_32_raw_bytes_or_64_hex_digits() {
        let dir = tempfile::tempdir().unwrap();
        let raw: [u8; 32] = std::array::from_fn(|i| (i as u8).wrapping_mul(37) ^ 0x80);
        let p = key_file(dir.path(), "raw.key", &raw, 0o600);
        assert_eq!(read_key(&p).unwrap(), raw);
        let p = key_file(
            dir.path(),
            "hex.key",
            format!("{}\n", "5a".repeat(32)).as_bytes(),
            0o640,
        );
        assert_eq!(read_key(&p).unwrap(), [0x5a; 32]);
        for bad in [
            &b"too short"[..],
            &[0u8; 31][..],
            "5a".repeat(16).as_bytes(),
        ] {
            let p = key_file(dir.path(), "bad.key", bad, 0o600);
            assert!(
                matches!(read_key(&p), Err(ConfigError::Key { .. })),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn a_key_others_may_read_or_change_is_refused_naming_the_file_and_the_fix() {
        let dir = tempfile::tempdir().unwrap();
        let hex = format!("{}\n", "5a".repeat(32));
        for mode in [0o644, 0o604, 0o660, 0o602, 0o666] {
            let p = key_file(dir.path(), "open.key", hex.as_bytes(), mode);
            let e = read_key(&p).unwrap_err();
            assert!(matches!(e, ConfigError::KeyMode { .. }), "{mode:o}: {e}");
            let text = e.to_string();
            assert!(
                text.contains("open.key") && text.contains("chmod 0600"),
                "{text}"
            );
        }
        let missing = read_key(&dir.path().join("none.key")).unwrap_err();
        assert!(missing.to_string().contains("none.key"), "{missing}");
    }

    #[test]
    fn an_unsigned_ground_link_off_this_machine_needs_allow_unsigned_gcs() {
        // Loopback: the bench and the SITL, no key needed.
        for gcs in [
            "udpin:127.0.0.1:14551",
            "tcpin:127.0.0.1:5760",
            "udpout:127.0.0.7:14550",
            "udpin:[::1]:14551",
        ] {
            let c = FlyConfig::from_raw(RawFlyConfig {
                gcs: Some(gcs.into()),
                ..base()
            });
            assert!(c.is_ok(), "{gcs}: {c:?}");
        }
        // Anything else: refused, saying how to make a key and how to fly open.
        for gcs in [
            "udpin:0.0.0.0:14551",
            "tcpin:192.168.144.2:5760",
            "serial:/dev/ttyUSB0:57600",
        ] {
            let raw = RawFlyConfig {
                gcs: Some(gcs.into()),
                ..base()
            };
            let e = FlyConfig::from_raw(raw.clone()).unwrap_err().to_string();
            assert!(
                e.starts_with("signing_key:")
                    && e.contains("/dev/urandom")
                    && e.contains("allow_unsigned_gcs = true"),
                "{gcs}: {e}"
            );
            let open = FlyConfig::from_raw(RawFlyConfig {
                allow_unsigned_gcs: Some(true),
                ..raw.clone()
            })
            .unwrap();
            assert!(open.allow_unsigned_gcs && open.signing_key.is_none());
            let dir = tempfile::tempdir().unwrap();
            let key = key_file(dir.path(), "k", "5a".repeat(32).as_bytes(), 0o600);
            let signed = FlyConfig::from_raw(RawFlyConfig {
                signing_key: Some(key),
                ..raw
            })
            .unwrap();
            assert_eq!(signed.signing_key, Some([0x5a; 32]));
        }
    }

    #[test]
    fn the_tlog_budget_keys_have_defaults_for_a_16_gb_card_and_name_themselves() {
        let c = FlyConfig::from_raw(base()).unwrap();
        assert_eq!(
            c.tlog_keep,
            crate::link::tlog_files::Keep {
                count: 200,
                bytes: 4 << 30
            }
        );
        let c = FlyConfig::from_raw(RawFlyConfig {
            tlog_keep_count: Some(5),
            tlog_keep_bytes: Some("512M".into()),
            ..base()
        })
        .unwrap();
        assert_eq!((c.tlog_keep.count, c.tlog_keep.bytes), (5, 512 << 20));
        for (raw, field) in [
            (
                RawFlyConfig {
                    tlog_keep_count: Some(0),
                    ..base()
                },
                "tlog_keep_count",
            ),
            (
                RawFlyConfig {
                    tlog_keep_bytes: Some("lots".into()),
                    ..base()
                },
                "tlog_keep_bytes",
            ),
        ] {
            let e = FlyConfig::from_raw(raw).unwrap_err().to_string();
            assert!(e.starts_with(field), "{e}");
        }
    }

    #[test]
    fn the_profile_fixes_its_modes_and_unknown_profiles_are_named() {
        let c = FlyConfig::from_raw(RawFlyConfig {
            fc_profile: Some(FcProfile::ArdupilotBlimp),
            ..base()
        })
        .unwrap();
        assert_eq!(c.fc_profile, FcProfile::ArdupilotBlimp);
        assert_eq!((c.guided_mode, c.hold_mode), (2, 3));
        assert_eq!(
            c.settings.rate_source,
            RateSource::Target,
            "the spec's, as for leeway"
        );
        let file = parse_toml(
            "fc_profile = \"ardupilot-blimp\"\nguided_mode = 2\n",
            Path::new("f.toml"),
        )
        .unwrap();
        assert!(FlyConfig::from_raw(base().over(file)).is_ok());
        let e = FlyConfig::from_raw(RawFlyConfig {
            fc_profile: Some(FcProfile::ArdupilotBlimp),
            guided_mode: Some(4),
            ..base()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("guided_mode") && e.contains("mode 2"), "{e}");
        let c = FlyConfig::from_raw(RawFlyConfig {
            guided_mode: Some(4),
            ..base()
        })
        .unwrap();
        assert_eq!((c.fc_profile, c.guided_mode), (FcProfile::Leeway, 4));
        assert_eq!(c.settings.rate_source, RateSource::Target);
    }

    #[test]
    fn the_wind_is_fed_forward_on_the_blimp_unless_switched_off() {
        let blimp = |ff: Option<bool>| RawFlyConfig {
            fc_profile: Some(FcProfile::ArdupilotBlimp),
            wind_feed_forward: ff,
            ..base()
        };
        assert!(FlyConfig::from_raw(blimp(None)).unwrap().wind_feed_forward);
        assert!(
            !FlyConfig::from_raw(blimp(Some(false)))
                .unwrap()
                .wind_feed_forward
        );
        let file = parse_toml("wind_feed_forward = false\n", Path::new("f.toml")).unwrap();
        assert!(
            !FlyConfig::from_raw(blimp(None).over(file))
                .unwrap()
                .wind_feed_forward
        );
        // leeway's profile holds an airspeed: asking for it there is an error naming the key.
        assert!(!FlyConfig::from_raw(base()).unwrap().wind_feed_forward);
        let e = FlyConfig::from_raw(RawFlyConfig {
            wind_feed_forward: Some(true),
            ..base()
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("wind_feed_forward") && e.contains("ardupilot-blimp"),
            "{e}"
        );
    }

    #[test]
    fn the_bundled_example_config_is_valid() {
        let mut raw = read_file(Path::new("deploy/leeway.toml")).unwrap();
        // Signed by default: the key deploy/install.sh makes.
        assert_eq!(raw.signing_key, Some("/etc/leeway/signing.key".into()));
        assert_eq!(raw.state_file, Some("/var/lib/leeway/flight.state".into()));
        assert_eq!(raw.tlog, Some("/var/log/leeway/".into()));
        let dir = tempfile::tempdir().unwrap();
        raw.signing_key = Some(key_file(dir.path(), "signing.key", &[0xA7; 32], 0o640));
        let c = FlyConfig::from_raw(raw.clone()).unwrap();
        assert!(c.signing_key.is_some() && !c.allow_unsigned_gcs);
        // Without the key it would not fly.
        raw.signing_key = None;
        assert!(FlyConfig::from_raw(raw).is_err());
        assert_eq!(c.fc, "serial:/dev/ttyAMA0:921600".parse().unwrap());
        assert_eq!(c.gcs, "udpin:0.0.0.0:14551".parse().unwrap());
        assert_eq!(c.settings.setpoint_hz, 10.0);
        assert_eq!((c.hold_mode, c.guided_mode, c.system_id), (3, 2, 1));
    }

    #[test]
    fn bad_values_name_their_field() {
        for (raw, field) in [
            (
                RawFlyConfig {
                    setpoint_hz: Some(0.0),
                    ..base()
                },
                "setpoint_hz",
            ),
            (
                RawFlyConfig {
                    telemetry_timeout: Some(f64::NAN),
                    ..base()
                },
                "telemetry_timeout",
            ),
            (
                RawFlyConfig {
                    fc: Some("udp:1.2.3.4:5".into()),
                    ..base()
                },
                "fc",
            ),
            (
                RawFlyConfig {
                    setpoint_hz: Some(1e-45),
                    ..base()
                },
                "LW_SP_HZ range 2..50 Hz",
            ),
            (
                RawFlyConfig {
                    telemetry_timeout: Some(3.4e38),
                    ..base()
                },
                "LW_TLM_TMO range 0.2..5 s",
            ),
            (
                RawFlyConfig {
                    gcs_allow: Some(vec!["127.0.0.1:14560".into(), "sysid:300".into()]),
                    ..base()
                },
                "gcs_allow",
            ),
            (
                RawFlyConfig {
                    gcs_max_peers: Some(0),
                    ..base()
                },
                "gcs_max_peers",
            ),
            (
                RawFlyConfig {
                    gcs_peer_rate: Some(0),
                    ..base()
                },
                "gcs_peer_rate",
            ),
            (
                RawFlyConfig {
                    policy: None,
                    ..base()
                },
                "policy",
            ),
        ] {
            let e = FlyConfig::from_raw(raw).unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
        let dir = tempfile::tempdir().unwrap();
        let key = key_file(dir.path(), "key", b"12", 0o600);
        let e = FlyConfig::from_raw(RawFlyConfig {
            signing_key: Some(key.clone()),
            ..base()
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("64 hex digits") && e.contains("key"), "{e}");
    }
}
