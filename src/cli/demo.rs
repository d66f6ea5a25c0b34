//! `leeway demo`: the README's main job. Plan the bundled paper mission (or reuse a cached
//! policy whose digest and wind match), start the bundled SITL as a child process faster than
//! real time, fly start I through the real daemon over UDP on 127.0.0.1, watch it as a ground
//! station would, then print a summary and draw the track.
//!
//! The SITL is a separate binary (`leeway-sitl`, built beside `leeway`): the leeway crate does
//! not link the simulator, the way a real companion computer does not contain its airship.

use crate::daemon::{self, FlyConfig, RawFlyConfig};
use crate::link::dialect::*;
use crate::link::{Content, LinkConfig, UdpLink};
use crate::mission::Mission;
use crate::terrain::HeightMap;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;
use thiserror::Error;
use tokio::io::{AsyncBufReadExt, BufReader};

/// The first line `leeway-sitl` prints on stdout, followed by the address it listens on: the
/// contract between the SITL binary and the demo that starts it.
pub const SITL_LISTENING: &str = "leeway-sitl listening on ";

/// How the demo flies.
#[derive(Debug, Clone)]
pub struct DemoFlight {
    pub mission_path: PathBuf,
    pub policy_path: PathBuf,
    /// The start point's name.
    pub start: String,
    /// The SITL's actual wind (`uniform:…`, `analytic:…`, `field:PATH`).
    pub truth: String,
    /// SITL speed-up over real time.
    pub speedup: f64,
    /// Give up after this much vehicle time, s.
    pub max_time_s: f64,
    /// The `leeway-sitl` binary.
    pub sitl: PathBuf,
}

/// What the ground station saw.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoReport {
    /// How the flight ended, in the daemon's or the vehicle's words.
    pub ending: String,
    pub reached: bool,
    pub crashed: bool,
    /// Vehicle time from the start of the flight to its end, s.
    pub flight_time_s: f64,
    /// Closest horizontal distance to the destination, m.
    pub closest_m: f64,
    /// Lowest height above the ground (centre of buoyancy), m.
    pub min_agl_m: f64,
    /// Horizontal distance flown over ground, m.
    pub distance_m: f64,
    /// Decisions published (`NAMED_VALUE_FLOAT` `lw_action`).
    pub decisions: usize,
    /// The track `(x, y)` from `LOCAL_POSITION_NED`.
    pub track: Vec<[f64; 2]>,
    /// Vehicle time (`time_boot_ms`, s) and height above ground (m) of each track point.
    pub track_time_s: Vec<f64>,
    pub track_agl_m: Vec<f64>,
}

impl std::fmt::Display for DemoReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "result       {}",
            if self.reached {
                "REACHED the destination"
            } else {
                "did NOT reach the destination"
            }
        )?;
        writeln!(f, "ending       {}", self.ending)?;
        writeln!(f, "flight time  {:.0} s (vehicle time)", self.flight_time_s)?;
        writeln!(
            f,
            "closest      {:.1} m from the destination",
            self.closest_m
        )?;
        writeln!(f, "min height   {:.2} m above ground", self.min_agl_m)?;
        writeln!(
            f,
            "flown        {:.0} m over ground, {} decisions",
            self.distance_m, self.decisions
        )
    }
}

/// Why the demo flight could not be flown.
#[derive(Debug, Error)]
pub enum DemoError {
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
    Fly(#[from] super::fly::FlyError),
    #[error(transparent)]
    Link(#[from] crate::link::LinkError),
    #[error(transparent)]
    Address(#[from] crate::link::AddressError),
}

/// The `leeway-sitl` binary beside this executable, or `$LEEWAY_SITL`.
pub fn default_sitl() -> PathBuf {
    if let Some(p) = std::env::var_os("LEEWAY_SITL") {
        return PathBuf::from(p);
    }
    std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(|d| d.join("leeway-sitl")))
        .unwrap_or_else(|| PathBuf::from("leeway-sitl"))
}

/// Start the SITL child and read the address it listens on.
async fn start_sitl(d: &DemoFlight) -> Result<(tokio::process::Child, String), DemoError> {
    let args: Vec<String> = vec![
        "--mission".into(),
        d.mission_path.display().to_string(),
        "--start".into(),
        d.start.clone(),
        "--wind".into(),
        d.truth.clone(),
        "--listen".into(),
        "udpin:127.0.0.1:0".into(),
        "--speedup".into(),
        d.speedup.to_string(),
        "--max-time".into(),
        (d.max_time_s + 60.0).to_string(),
    ];
    spawn_sitl(&d.sitl, &args).await
}

/// Start `sitl` with `args` (which must include `--listen udpin:127.0.0.1:0` or another
/// address) and read the address it listens on from its first stdout line
/// ([`SITL_LISTENING`]). The child is killed when dropped.
pub async fn spawn_sitl(
    sitl: &Path,
    args: &[String],
) -> Result<(tokio::process::Child, String), DemoError> {
    let mut child = tokio::process::Command::new(sitl)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .map_err(|source| DemoError::Spawn {
            path: sitl.to_path_buf(),
            source,
        })?;
    let stdout = child
        .stdout
        .take()
        .ok_or_else(|| DemoError::SitlAddress("no stdout".into()))?;
    let mut lines = BufReader::new(stdout).lines();
    let line = tokio::time::timeout(Duration::from_secs(30), lines.next_line())
        .await
        .map_err(|_| DemoError::SitlAddress("nothing within 30 s".into()))?
        .map_err(|e| DemoError::SitlAddress(e.to_string()))?
        .ok_or_else(|| DemoError::SitlAddress("it exited".into()))?;
    let addr = line
        .strip_prefix(SITL_LISTENING)
        .ok_or_else(|| DemoError::SitlAddress(format!("unexpected line {line:?}")))?
        .trim()
        .to_string();
    // Keep draining its stdout so it never blocks on a full pipe.
    tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
    Ok((child, addr))
}

/// Fly the demo: SITL child, daemon in this process, and a ground station watching.
pub async fn fly(d: &DemoFlight, mission: &Mission) -> Result<DemoReport, DemoError> {
    let (mut child, sitl_addr) = start_sitl(d).await?;
    let report = fly_against(d, mission, &sitl_addr).await;
    let _ = child.start_kill();
    let _ = child.wait().await;
    report
}

/// Fly the demo against a vehicle already listening at `sitl_addr` (`HOST:PORT`): the daemon
/// in this process, and a ground station watching.
pub async fn fly_against(
    d: &DemoFlight,
    mission: &Mission,
    sitl_addr: &str,
) -> Result<DemoReport, DemoError> {
    fly_against_with(d, mission, sitl_addr, RawFlyConfig::default()).await
}

/// [`fly_against`] with daemon settings of the caller's (`rule`, `rate_source`, ...) over the
/// demo's (mission, policy, links, autostart).
pub async fn fly_against_with(
    d: &DemoFlight,
    mission: &Mission,
    sitl_addr: &str,
    extra: RawFlyConfig,
) -> Result<DemoReport, DemoError> {
    let config = FlyConfig::from_raw(extra.over(RawFlyConfig {
        mission: Some(d.mission_path.clone()),
        policy: Some(d.policy_path.clone()),
        fc: Some(format!("udpout:{sitl_addr}")),
        gcs: Some("udpin:127.0.0.1:0".into()),
        autostart: Some(true),
        ..RawFlyConfig::default()
    }))?;
    let (policy_mission, policy) = daemon::load(&config).map_err(super::fly::FlyError::from)?;
    let (fc_link, gcs_link) = daemon::open_links(&config)
        .await
        .map_err(super::fly::FlyError::from)?;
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
    let report = watch(&watcher, mission, d.max_time_s).await;
    let _ = stop_tx.send(());
    let summary = tokio::time::timeout(Duration::from_secs(10), daemon_task).await;
    match summary {
        Ok(Ok(Err(e))) => Err(super::fly::FlyError::from(e).into()),
        _ => Ok(report),
    }
}

/// Watch the flight as a ground station: heartbeats out, track and status in, until the goal,
/// a crash, a hold, or the time limit (all in vehicle time, bounded in wall time too).
async fn watch(gcs: &UdpLink, mission: &Mission, max_time_s: f64) -> DemoReport {
    let hb = crate::link::messages::gcs_heartbeat();
    let mut r = DemoReport {
        ending: "time limit".into(),
        reached: false,
        crashed: false,
        flight_time_s: 0.0,
        closest_m: f64::INFINITY,
        min_agl_m: f64::INFINITY,
        distance_m: 0.0,
        decisions: 0,
        track: Vec::new(),
        track_time_s: Vec::new(),
        track_agl_m: Vec::new(),
    };
    let dest = mission.destination;
    let mut t_first: Option<f64> = None;
    let mut t_last = 0.0;
    let g = &mission.grid;
    let goal = (Some(mission.goal_cell().0), Some(mission.goal_cell().1));
    let in_goal = |x: f64, y: f64| (g.x.index_of(x), g.y.index_of(y)) == goal;
    let wall_limit = tokio::time::Instant::now() + Duration::from_secs(600);
    let mut next_hb = tokio::time::Instant::now();
    // The daemon sends its own messages ahead of forwarded telemetry, so the position report
    // that entered the goal may arrive just after "goal reached": after the ending, keep
    // reading briefly, and keep positions only until the track has entered the goal.
    let mut ended: Option<tokio::time::Instant> = None;
    let mut entered_goal = false;
    loop {
        let now = tokio::time::Instant::now();
        if ended.is_some_and(|e| now > e) {
            break;
        }
        if now > wall_limit {
            r.ending = "wall-clock limit (600 s) reached".into();
            break;
        }
        if now >= next_hb {
            let _ = gcs.broadcast(&hb).await;
            next_hb = now + Duration::from_millis(500);
        }
        let Ok(Ok(dgram)) = tokio::time::timeout(Duration::from_millis(100), gcs.recv()).await
        else {
            continue;
        };
        for f in dgram.frames {
            let Content::Message(m) = &f.content else {
                continue;
            };
            match m {
                MavMessage::LOCAL_POSITION_NED(p) if f.header.component_id == 1 => {
                    let t = p.time_boot_ms as f64 / 1000.0;
                    let (x, y) = (p.x as f64, p.y as f64);
                    if entered_goal || (ended.is_some() && !r.reached) {
                        continue;
                    }
                    entered_goal = in_goal(x, y);
                    if let Some(last) = r.track.last() {
                        r.distance_m += (x - last[0]).hypot(y - last[1]);
                    }
                    r.track.push([x, y]);
                    r.closest_m = r.closest_m.min((x - dest[0]).hypot(y - dest[1]));
                    let agl = -(p.z as f64) - mission.terrain.height(x, y);
                    r.min_agl_m = r.min_agl_m.min(agl);
                    r.track_time_s.push(t);
                    r.track_agl_m.push(agl);
                    t_first.get_or_insert(t);
                    t_last = t;
                }
                // The vehicle reports a crash in every heartbeat (the crash STATUSTEXT is
                // said once, and a ground station that falls behind may miss it).
                MavMessage::HEARTBEAT(h)
                    if f.header.component_id == 1
                        && h.system_status == MavState::MAV_STATE_EMERGENCY
                        && ended.is_none() =>
                {
                    r.ending = "vehicle emergency (crashed)".into();
                    r.crashed = true;
                    ended = Some(tokio::time::Instant::now() + Duration::from_millis(200));
                }
                MavMessage::NAMED_VALUE_FLOAT(v)
                    if v.name.to_str().unwrap_or("") == crate::daemon::gcs::DECISION_NAMES[0] =>
                {
                    r.decisions += 1;
                }
                MavMessage::STATUSTEXT(s) if ended.is_none() => {
                    let text = s.text.to_str().unwrap_or("").to_string();
                    let lower = text.to_lowercase();
                    if lower.contains("goal reached") {
                        r.ending = text;
                        r.reached = true;
                    } else if lower.contains("crash") {
                        r.ending = text;
                        r.crashed = true;
                    } else if f.header.component_id == 191
                        && ["hold", "failsafe", "pilot override", "refused:"]
                            .iter()
                            .any(|p| lower.starts_with(p))
                    {
                        // A hold ends the flight; so do a failsafe, a pilot's takeover and a
                        // refused arm (each waits for a resume that nobody here sends).
                        r.ending = text;
                    } else {
                        continue;
                    }
                    ended = Some(tokio::time::Instant::now() + Duration::from_millis(200));
                }
                _ => {}
            }
        }
        if t_first.is_some_and(|t0| t_last - t0 > max_time_s) {
            break;
        }
    }
    r.flight_time_s = t_last - t_first.unwrap_or(t_last);
    r
}

/// Where the demo's figures go.
pub fn track_plot_path(out: &Path, start: &str) -> PathBuf {
    out.join(format!("flight-{start}.png"))
}
