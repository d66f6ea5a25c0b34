//! The daemon + SITL flight harness: one flight of the real stack on one machine. The bundled
//! `leeway-sitl` runs as a child process ([`child`]), the `leeway fly` daemon runs in this
//! process against it over UDP on 127.0.0.1, and a ground station watches ([`watch`]) until
//! the flight ends. `leeway demo` flies it faster than real time; `leeway eval --via udp`
//! flies each of its flights through it in lockstep.
//!
//! The SITL is a separate binary (`leeway-sitl`, built beside `leeway`): the leeway crate does
//! not link the simulator, the way a real companion computer does not contain its airship.

pub mod child;
pub mod watch;

pub use child::{default_sitl, spawn_sitl};
pub use watch::Report;

use crate::daemon::{self, FlyConfig, RawFlyConfig};
use crate::link::{LinkConfig, UdpLink};
use crate::mission::Mission;
use std::path::PathBuf;
use std::time::Duration;
use thiserror::Error;

/// One harness flight.
#[derive(Debug, Clone)]
pub struct Flight {
    pub mission_path: PathBuf,
    pub policy_path: PathBuf,
    /// The start point's name.
    pub start: String,
    /// The SITL's actual wind (`uniform:…`, `analytic:…`, `field:PATH`).
    pub truth: crate::wind::truth::TruthWind,
    /// SITL speed-up over real time.
    pub speedup: f64,
    /// Give up after this much vehicle time, s.
    pub max_time_s: f64,
    /// The `leeway-sitl` binary.
    pub sitl: PathBuf,
}

/// Why a harness flight could not be flown.
#[derive(Debug, Error)]
pub enum HarnessError {
    #[error("cannot start the SITL {path}: {source} (build it with `cargo build --release -p leeway-sitl`, or pass --sitl PATH)")]
    Spawn {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the SITL did not say where it listens: {0}")]
    SitlAddress(String),
    #[error(transparent)]
    Config(#[from] daemon::ConfigError),
    #[error(transparent)]
    Fly(#[from] daemon::FlyError),
    #[error(transparent)]
    Link(#[from] crate::link::LinkError),
    #[error(transparent)]
    Address(#[from] crate::link::AddressError),
}

/// How long the daemon may take to stop once the watch has ended, wall time.
const DAEMON_STOP: Duration = Duration::from_secs(10);
/// The SITL child runs this much vehicle time past the flight's limit, s, so that it never
/// stops before the watch does.
const SITL_SPARE_S: f64 = 60.0;

/// Fly `d`: the SITL child, the daemon in this process, and a ground station watching.
pub async fn fly(d: &Flight, mission: &Mission) -> Result<Report, HarnessError> {
    let args: Vec<String> = vec![
        "--mission".into(),
        d.mission_path.display().to_string(),
        "--start".into(),
        d.start.clone(),
        "--wind".into(),
        d.truth.to_string(),
        "--listen".into(),
        "udpin:127.0.0.1:0".into(),
        "--speedup".into(),
        d.speedup.to_string(),
        "--max-time".into(),
        (d.max_time_s + SITL_SPARE_S).to_string(),
    ];
    let (mut child, sitl_addr) = spawn_sitl(&d.sitl, &args).await?;
    let report = fly_against(d, mission, &sitl_addr).await;
    let _ = child.start_kill();
    let _ = child.wait().await;
    report
}

/// Fly `d` against a vehicle already listening at `sitl_addr` (`HOST:PORT`): the daemon in
/// this process, and a ground station watching.
pub async fn fly_against(
    d: &Flight,
    mission: &Mission,
    sitl_addr: &str,
) -> Result<Report, HarnessError> {
    fly_against_with(d, mission, sitl_addr, RawFlyConfig::default()).await
}

/// [`fly_against`] with daemon settings of the caller's (`rule`, `rate_source`, ..., as a
/// config file would give them) over the harness's (mission, policy, links, autostart).
pub async fn fly_against_with(
    d: &Flight,
    mission: &Mission,
    sitl_addr: &str,
    extra: RawFlyConfig,
) -> Result<Report, HarnessError> {
    let raw = extra.over(RawFlyConfig {
        mission: Some(d.mission_path.clone()),
        policy: Some(d.policy_path.clone()),
        fc: Some(format!("udpout:{sitl_addr}")),
        gcs: Some("udpin:127.0.0.1:0".into()),
        autostart: Some(true),
        ..RawFlyConfig::default()
    });
    let config = FlyConfig::from_raw(raw)?;
    let (policy_mission, policy) = daemon::load(&config).map_err(daemon::FlyError::from)?;
    let (fc_link, gcs_link) = daemon::open_links(&config)
        .await
        .map_err(daemon::FlyError::from)?;
    let gcs_addr = gcs_link
        .local_addr()
        .map_err(crate::link::LinkError::Recv)?;
    let watcher = UdpLink::open(
        &format!("udpout:{gcs_addr}").parse()?,
        LinkConfig::new(255, 190),
    )
    .await?;
    // Introduce the ground station before the daemon runs, so that it hears the first
    // decision too (the daemon routes only to ground stations it has heard from).
    let _ = watcher
        .broadcast(&crate::link::messages::gcs_heartbeat())
        .await;
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let daemon_task = {
        let cfg = config.clone();
        tokio::spawn(async move {
            daemon::run(&policy_mission, &policy, &cfg, fc_link, gcs_link, async {
                let _ = stop_rx.await;
            })
            .await
        })
    };
    let report = watch::watch(&watcher, mission, d.max_time_s).await;
    let _ = stop_tx.send(());
    let summary = tokio::time::timeout(DAEMON_STOP, daemon_task).await;
    match summary {
        Ok(Ok(Err(e))) => Err(daemon::FlyError::from(e).into()),
        _ => Ok(report),
    }
}
