//! The `leeway-sitl` command line: arguments (clap), their conversion into the vehicle's
//! settings, and [`serve`], which runs a plant behind a UDP link until a shutdown signal.
//! Kept in the library so tests drive exactly what the binary runs.

use crate::vehicle::{
    run, ArmRefusal, Autopilot, AutopilotConfig, Home, Pacing, Plant, RunConfig, RunSummary,
};
use clap::Parser;
use leeway::fc::FcProfile;
use leeway::link::{parse_key_hex, Address, LinkConfig, Signing, TlogWriter, UdpLink};
use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// Software-in-the-loop blimp: a simulated airship and flight controller speaking MAVLink 2
/// over UDP (system 1, component 1, MAV_TYPE_AIRSHIP).
#[derive(Debug, Clone, Parser)]
#[command(name = "leeway-sitl", version)]
pub struct SitlArgs {
    /// Mission file (terrain, area, starts).
    #[arg(long)]
    pub mission: PathBuf,
    /// Start point: a start's name or its index in the mission (default: the first).
    #[arg(long)]
    pub start: Option<String>,
    /// Move the start point by NORTH,EAST metres (`leeway eval --jitter` in UDP mode).
    #[arg(long, value_parser = parse_offset, allow_hyphen_values = true)]
    pub start_offset: Option<[f64; 2]>,
    /// The simulated actual wind (see the simulator's documentation for the forms).
    #[arg(long)]
    pub wind: Option<String>,
    /// Where to serve MAVLink: udpin:HOST:PORT (any number of peers) or udpout:HOST:PORT.
    #[arg(long, default_value = "udpin:127.0.0.1:14550")]
    pub listen: Address,
    /// Run this many times faster than real time.
    #[arg(long, default_value_t = 1.0, conflicts_with = "lockstep")]
    pub speedup: f64,
    /// After a stall (a loaded machine), catch up at most this much simulation time, s; the
    /// rest of the lag is dropped and reported, so the vehicle clock never jumps ahead of
    /// what a companion can answer.
    #[arg(long, default_value_t = crate::vehicle::DEFAULT_MAX_LAG_S)]
    pub max_lag: f64,
    /// Advance one --lockstep-period of simulation time per message from the peers (or per
    /// --lockstep-timeout without one); nothing runs before the first message.
    #[arg(long)]
    pub lockstep: bool,
    /// Simulation seconds per lockstep advance.
    #[arg(long, default_value_t = 0.1)]
    pub lockstep_period: f64,
    /// Wall seconds after which lockstep advances without a message.
    #[arg(long, default_value_t = 1.0)]
    pub lockstep_timeout: f64,
    /// Seed of the simulator's random numbers (turbulence, sensor noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the vehicle state as CSV (at --telemetry-hz) to this file.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Record every MAVLink frame sent and received to this .tlog.
    #[arg(long)]
    pub tlog: Option<PathBuf>,
    /// Vehicle parameter file (airship and controller).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// The EKF origin (where the local frame's (0, 0, 0) is on the Earth) as LAT,LON,ALT_MSL
    /// in degrees and metres: LOCAL_POSITION_NED is relative to it, GLOBAL_POSITION_INT,
    /// GPS_GLOBAL_ORIGIN and HOME_POSITION agree with it. Default: the mission's site
    /// anchor at the terrain's height there; a mission without a site has its (0, 0, 0)
    /// at 35 N, 136 E, 85 m (`--home` is the old name).
    #[arg(long, alias = "home", value_parser = parse_home, allow_hyphen_values = true)]
    pub origin: Option<Home>,
    /// The vehicle has no GPS: it knows no EKF origin (and sends no GLOBAL_POSITION_INT,
    /// GPS_GLOBAL_ORIGIN or HOME_POSITION) until a SET_GPS_GLOBAL_ORIGIN sets one; its
    /// local frame stays where --origin puts it.
    #[arg(long)]
    pub no_gps: bool,
    /// Report GPS_GLOBAL_ORIGIN this many metres north of the true origin (a faulty flight
    /// controller, for tests: its global and local positions then disagree through it).
    #[arg(
        long,
        value_name = "METRES",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub origin_misreport: f64,
    /// HEARTBEAT rate, Hz.
    #[arg(long, default_value_t = 1.0)]
    pub heartbeat_hz: f64,
    /// Rate of every other streamed message, Hz (SET_MESSAGE_INTERVAL changes each).
    #[arg(long, default_value_t = 10.0)]
    pub telemetry_hz: f64,
    /// File holding the MAVLink 2 signing key as 64 hex digits; then only signed frames are
    /// accepted (a file, so the key shows in no process list).
    #[arg(long)]
    pub signing_key_file: Option<PathBuf>,
    /// Forget a peer silent for this many seconds.
    #[arg(long, default_value_t = 10.0)]
    pub peer_expiry: f64,
    /// Stop after this many seconds of simulation time.
    #[arg(long)]
    pub max_time: Option<f64>,
    /// Add Dryden turbulence (low-altitude form, seeded by --seed) to the mean wind.
    #[arg(long)]
    pub turbulence: bool,
    /// Standard deviation of the measured-wind noise per axis, m/s.
    #[arg(long, default_value_t = 0.0)]
    pub wind_noise: f64,
    /// Airship model: `nonlinear` (6-DOF) or `linear` (paper eqs. 4-5).
    #[arg(long, default_value = "nonlinear")]
    pub model: String,
    /// Refuse arming as a vehicle failing its pre-arm checks: each arm request is answered
    /// `COMMAND_ACK` FAILED after a `STATUSTEXT` with this text (e.g. "PreArm: Compass not
    /// calibrated").
    #[arg(long, value_name = "TEXT")]
    pub refuse_arm: Option<String>,
    /// With --refuse-arm: refuse only the first N arm requests, then arm (the check clears).
    #[arg(long, value_name = "N", requires = "refuse_arm")]
    pub refuse_arm_times: Option<u32>,
    /// Which flight controller to speak as: `leeway` (SET_POSITION_TARGET_LOCAL_NED, the
    /// default) or `ardupilot-blimp` (ArduPilot Blimp: RC_CHANNELS_OVERRIDE from
    /// MAV_GCS_SYSID in VELOCITY, a ground-velocity hold, no wind measurement, its
    /// parameters over the parameter protocol; `sitl/src/vehicle/blimp.rs`).
    #[arg(long, default_value = "leeway", value_parser = fc_profile_parser())]
    pub fc_profile: FcProfile,
    /// With --fc-profile ardupilot-blimp: set one of its parameters, NAME=VALUE (repeatable;
    /// e.g. MAV_GCS_SYSID=200, MAX_VEL_XY=0.2).
    #[arg(long, value_name = "NAME=VALUE", value_parser = parse_fc_param)]
    pub fc_param: Vec<(String, f32)>,
    /// Send no WIND and no WIND_COV (a flight controller without a wind estimate).
    #[arg(long)]
    pub no_wind_report: bool,
}

/// `--fc-profile`: one of the profiles' names (listed in `--help`), as a [`FcProfile`].
fn fc_profile_parser() -> impl clap::builder::TypedValueParser<Value = FcProfile> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(["leeway", "ardupilot-blimp"])
        .try_map(|s| s.parse::<FcProfile>())
}

/// Parse `NAME=VALUE` for --fc-param.
pub fn parse_fc_param(s: &str) -> Result<(String, f32), String> {
    let Some((k, v)) = s.split_once('=') else {
        return Err(format!("expected NAME=VALUE, got `{s}`"));
    };
    match v.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && !k.trim().is_empty() => Ok((k.trim().to_string(), v)),
        _ => Err(format!("expected NAME=VALUE with a number, got `{s}`")),
    }
}

/// The ardupilot-blimp profile's parameters from `--fc-profile` and `--fc-param` (none for
/// `leeway`); a name the profile does not serve is an error naming it.
fn blimp_params(
    args: &SitlArgs,
) -> Result<Option<std::collections::BTreeMap<String, f32>>, CliError> {
    if args.fc_profile != FcProfile::ArdupilotBlimp {
        if let Some((k, _)) = args.fc_param.first() {
            return Err(CliError::Value {
                name: "fc-param",
                why: format!("{k}: only --fc-profile ardupilot-blimp has parameters"),
            });
        }
        return Ok(None);
    }
    let mut p = crate::vehicle::blimp::default_params();
    for (k, v) in &args.fc_param {
        match p.get_mut(k) {
            Some(slot) => *slot = *v,
            None => {
                return Err(CliError::Value {
                    name: "fc-param",
                    why: format!(
                        "{k}: not a parameter of the ardupilot-blimp profile (it serves: {})",
                        p.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                })
            }
        }
    }
    Ok(Some(p))
}

/// Why the simulated airship could not be built from the arguments.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Mission(#[from] leeway::mission::MissionError),
    #[error("--start {given:?}: the mission has no such start (it has: {known})")]
    Start { given: String, known: String },
    #[error("--wind: {0}")]
    Wind(#[from] crate::wind::WindError),
    #[error("--params: {0}")]
    Params(#[from] crate::dynamics::ParamsError),
    #[error("--model {0:?}: expected `nonlinear` or `linear`")]
    Model(String),
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
}

/// Build the 6-DOF simulator of `args`: the mission (terrain, area, cruise height), the start
/// (`--start`, by name or index; the first by default), the actual wind, the parameters.
pub fn simulator(args: &SitlArgs) -> Result<crate::sim::Simulator, PlantError> {
    use crate::sim::{SimConfig, Simulator, StartPose};
    let mission = leeway::mission::load(&args.mission)?;
    let start = match &args.start {
        None => mission.starts.first(),
        Some(name) => mission.start(name).or_else(|| {
            name.parse::<usize>()
                .ok()
                .and_then(|i| mission.starts.get(i))
        }),
    };
    let Some(start) = start else {
        let known: Vec<&str> = mission.starts.iter().map(|s| s.name.as_str()).collect();
        return Err(PlantError::Start {
            given: args.start.clone().unwrap_or_default(),
            known: if known.is_empty() {
                "none".into()
            } else {
                known.join(", ")
            },
        });
    };
    let mut start = StartPose::from(start);
    if let Some([n, e]) = args.start_offset {
        start.x += n;
        start.y += e;
    }
    let mut cfg = SimConfig::new(mission, start);
    if let Some(w) = &args.wind {
        cfg.wind = w.parse().map_err(crate::wind::WindError::from)?;
    }
    if let Some(p) = &args.params {
        cfg.params = crate::dynamics::Params::load(p)?;
    }
    cfg.model = args
        .model
        .parse()
        .map_err(|_| PlantError::Model(args.model.clone()))?;
    cfg.turbulence = args.turbulence;
    cfg.wind_noise_mps = args.wind_noise;
    cfg.seed = args.seed;
    Ok(Simulator::new(cfg)?)
}

/// Parse `NORTH,EAST` metres.
pub fn parse_offset(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [n, e] = parts.as_slice() else {
        return Err(format!("expected NORTH,EAST in metres, got `{s}`"));
    };
    let num = |v: &str| v.parse::<f64>().ok().filter(|x| x.is_finite());
    match (num(n), num(e)) {
        (Some(n), Some(e)) => Ok([n, e]),
        _ => Err(format!("expected NORTH,EAST in metres, got `{s}`")),
    }
}

/// Parse `LAT,LON,ALT_MSL`.
pub fn parse_home(s: &str) -> Result<Home, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [lat, lon, alt] = parts.as_slice() else {
        return Err(format!("expected LAT,LON,ALT_MSL, got `{s}`"));
    };
    let num = |name: &str, v: &str| -> Result<f64, String> {
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("origin {name} `{v}` is not a number"))
    };
    let home = Home {
        lat_deg: num("latitude", lat)?,
        lon_deg: num("longitude", lon)?,
        alt_msl_m: num("altitude", alt)?,
    };
    if home.lat_deg.abs() >= 89.0 {
        return Err(format!(
            "origin latitude {} is too near a pole for the flat-earth conversion",
            home.lat_deg
        ));
    }
    if home.lon_deg.abs() > 180.0 {
        return Err(format!("origin longitude {} is outside ±180", home.lon_deg));
    }
    Ok(home)
}

/// A command-line value that is out of range.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("--{name}: {why}")]
    Value { name: &'static str, why: String },
    #[error("--signing-key-file {path}: {source}")]
    Key {
        path: PathBuf,
        source: leeway::link::KeyError,
    },
    #[error("--signing-key-file {path}: {source}")]
    KeyFile {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("--listen: {0} is not a UDP address (use udpin:HOST:PORT or udpout:HOST:PORT)")]
    NotUdp(Address),
}

/// Everything [`serve`] needs, checked.
#[derive(Debug)]
pub struct Settings {
    pub listen: Address,
    pub link: LinkConfig,
    pub autopilot: AutopilotConfig,
    pub run: RunConfig,
    pub tlog: Option<PathBuf>,
}

fn positive(name: &'static str, v: f64) -> Result<f64, CliError> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(CliError::Value {
            name,
            why: format!("expected a positive number, got {v}"),
        })
    }
}

fn finite(name: &'static str, v: f64) -> Result<f64, CliError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(CliError::Value {
            name,
            why: format!("expected a number, got {v}"),
        })
    }
}

/// Check the arguments and turn them into [`Settings`].
pub fn settings(args: &SitlArgs) -> Result<Settings, CliError> {
    if !matches!(args.listen, Address::UdpIn(_) | Address::UdpOut(_)) {
        return Err(CliError::NotUdp(args.listen.clone()));
    }
    let pacing = if args.lockstep {
        Pacing::Lockstep {
            period_s: positive("lockstep-period", args.lockstep_period)?,
            timeout: Duration::from_secs_f64(positive("lockstep-timeout", args.lockstep_timeout)?),
        }
    } else {
        Pacing::Realtime {
            speedup: positive("speedup", args.speedup)?,
        }
    };
    let telemetry_hz = positive("telemetry-hz", args.telemetry_hz)?;
    let mut link = LinkConfig::new(1, 1);
    link.peer_expiry = Duration::from_secs_f64(positive("peer-expiry", args.peer_expiry)?);
    if let Some(path) = &args.signing_key_file {
        let text = leeway::bounded_file::read_text(path, 4096).map_err(|e| CliError::KeyFile {
            path: path.clone(),
            source: e.into(),
        })?;
        let key = parse_key_hex(&text).map_err(|source| CliError::Key {
            path: path.clone(),
            source,
        })?;
        link.signing = Some(Signing::new(key, 0));
    }
    if let Some(m) = args.max_time {
        positive("max-time", m)?;
    }
    Ok(Settings {
        listen: args.listen.clone(),
        link,
        autopilot: AutopilotConfig {
            origin: args.origin,
            gps: !args.no_gps,
            origin_misreport_m: finite("origin-misreport", args.origin_misreport)?,
            heartbeat_hz: positive("heartbeat-hz", args.heartbeat_hz)?,
            telemetry_hz,
            boot_epoch_us: leeway::link::tlog::now_epoch_us(),
            refuse_arm: match &args.refuse_arm {
                Some(t) if t.trim().is_empty() => {
                    return Err(CliError::Value {
                        name: "refuse-arm",
                        why: "expected the refusal's text, got nothing".into(),
                    })
                }
                Some(t) => Some(ArmRefusal {
                    text: t.clone(),
                    times: args.refuse_arm_times,
                }),
                None => None,
            },
            blimp: blimp_params(args)?,
            no_wind_report: args.no_wind_report,
            ..AutopilotConfig::default()
        },
        run: RunConfig {
            pacing,
            max_sim_s: args.max_time,
            csv_log: args.log.clone(),
            csv_hz: telemetry_hz,
            max_lag_s: positive("max-lag", args.max_lag)?,
        },
        tlog: args.tlog.clone(),
    })
}

/// Why serving stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Link(#[from] leeway::link::LinkError),
    #[error(transparent)]
    Tlog(#[from] leeway::link::TlogError),
    #[error(transparent)]
    Run(#[from] crate::vehicle::RunError),
}

/// Open the link, run `plant` until `shutdown` (or `--max-time`), close the tlog.
/// `on_listening` is told the bound address (useful with port 0).
pub async fn serve<P: Plant + 'static>(
    settings: Settings,
    plant: P,
    on_listening: impl FnOnce(std::net::SocketAddr),
    shutdown: impl Future<Output = ()>,
) -> Result<RunSummary, ServeError> {
    let link = UdpLink::open(&settings.listen, settings.link).await?;
    if let Some(p) = &settings.tlog {
        link.set_tlog(TlogWriter::create(p)?);
    }
    on_listening(link.local_addr().map_err(leeway::link::LinkError::Recv)?);
    let link = Arc::new(link);
    let autopilot = Autopilot::new(plant, settings.autopilot);
    let result = run(settings.run, autopilot, link.clone(), shutdown).await;
    // Close the tlog even if the run failed.
    let tlog = link.finish_tlog();
    let (summary, _) = result?;
    tlog?;
    Ok(summary)
}

pub use leeway::signal::shutdown_signal;

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(extra: &[&str]) -> Result<SitlArgs, clap::Error> {
        let mut v = vec!["leeway-sitl", "--mission", "m.toml"];
        v.extend_from_slice(extra);
        SitlArgs::try_parse_from(v)
    }

    #[test]
    fn defaults_are_realtime_on_14550() {
        let a = parse(&[]).unwrap();
        let s = settings(&a).unwrap();
        assert_eq!(s.listen, "udpin:127.0.0.1:14550".parse().unwrap());
        assert_eq!(s.run.pacing, Pacing::Realtime { speedup: 1.0 });
        assert_eq!(s.autopilot.telemetry_hz, 10.0);
        assert!(s.link.signing.is_none());
    }

    #[test]
    fn lockstep_and_speedup_exclude_each_other() {
        assert!(parse(&["--lockstep", "--speedup", "5"]).is_err());
        let a = parse(&["--lockstep", "--lockstep-period", "0.2"]).unwrap();
        assert_eq!(
            settings(&a).unwrap().run.pacing,
            Pacing::Lockstep {
                period_s: 0.2,
                timeout: Duration::from_secs(1)
            }
        );
    }

    #[test]
    fn bad_values_are_named() {
        let e = settings(&parse(&["--speedup", "0"]).unwrap()).unwrap_err();
        assert!(e.to_string().starts_with("--speedup"), "{e}");
        let e = settings(&parse(&["--listen", "tcpin:127.0.0.1:5760"]).unwrap()).unwrap_err();
        assert!(e.to_string().contains("not a UDP address"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let key = dir.path().join("key");
        std::fs::write(&key, "abcd\n").unwrap();
        let k = key.to_str().unwrap();
        let e = settings(&parse(&["--signing-key-file", k]).unwrap()).unwrap_err();
        assert!(e.to_string().contains("64 hex digits"), "{e}");
        std::fs::write(&key, format!("{}\n", "ab".repeat(32))).unwrap();
        let s = settings(&parse(&["--signing-key-file", k]).unwrap()).unwrap();
        assert!(s.link.signing.is_some());
        let e = settings(&parse(&["--signing-key-file", "/nonexistent/key"]).unwrap());
        assert!(e.unwrap_err().to_string().contains("/nonexistent/key"));
        assert!(parse(&["--listen", "udp:1.2.3.4:5"]).is_err());
        assert!(parse(&["--home", "35,136"]).is_err());
        assert!(parse(&["--home", "95,136,0"]).is_err());
        assert!(parse(&["--start-offset", "1"]).is_err());
        assert!(parse(&["--start-offset", "1,north"]).is_err());
        let a = parse(&["--start-offset", "-1.5,2"]).unwrap();
        assert_eq!(a.start_offset, Some([-1.5, 2.0]));
        assert!(
            parse(&["--refuse-arm-times", "2"]).is_err(),
            "needs --refuse-arm"
        );
        let e = settings(&parse(&["--refuse-arm", " "]).unwrap()).unwrap_err();
        assert!(e.to_string().starts_with("--refuse-arm"), "{e}");
        let a = parse(&["--refuse-arm", "PreArm: GPS", "--refuse-arm-times", "2"]).unwrap();
        assert_eq!(
            settings(&a).unwrap().autopilot.refuse_arm,
            Some(ArmRefusal {
                text: "PreArm: GPS".into(),
                times: Some(2)
            })
        );
        let a = parse(&["--home", "35.5, 139.25, 12"]).unwrap();
        assert_eq!(a.origin.unwrap().lon_deg, 139.25);
        let a = parse(&["--origin", "-35.36,149.16,554", "--no-gps"]).unwrap();
        let s = settings(&a).unwrap();
        assert_eq!(s.autopilot.origin.unwrap().alt_msl_m, 554.0);
        assert!(!s.autopilot.gps);
        assert!(settings(&parse(&[]).unwrap()).unwrap().autopilot.gps);
    }

    #[test]
    fn the_ardupilot_blimp_profile_takes_its_parameters() {
        assert!(settings(&parse(&[]).unwrap())
            .unwrap()
            .autopilot
            .blimp
            .is_none());
        assert!(parse(&["--fc-profile", "px4"]).is_err());
        let a = parse(&[
            "--fc-profile",
            "ardupilot-blimp",
            "--fc-param",
            "MAV_GCS_SYSID=200",
            "--fc-param",
            "MAX_VEL_XY = 0.2",
        ])
        .unwrap();
        let p = settings(&a).unwrap().autopilot.blimp.unwrap();
        assert_eq!((p["MAV_GCS_SYSID"], p["MAX_VEL_XY"]), (200.0, 0.2));
        assert_eq!(p["RC_OVERRIDE_TIME"], 3.0);
        let a = parse(&["--fc-profile", "ardupilot-blimp", "--fc-param", "NOPE=1"]).unwrap();
        let e = settings(&a).unwrap_err().to_string();
        assert!(e.starts_with("--fc-param") && e.contains("NOPE"), "{e}");
        let e = settings(&parse(&["--fc-param", "MAX_VEL_XY=1"]).unwrap()).unwrap_err();
        assert!(
            e.to_string().contains("only --fc-profile ardupilot-blimp"),
            "{e}"
        );
        assert!(parse(&["--fc-param", "MAX_VEL_XY"]).is_err());
    }
}
