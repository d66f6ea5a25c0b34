//! Shared harness: the paper mission's terrain policy (planned once), the SITL in-process on
//! 127.0.0.1 port 0, a cuttable UDP relay between daemon and SITL, the daemon, and a Rust
//! ground station. Every wait is bounded by a count and wall time.

#[path = "../support/pymavlink.rs"]
mod pymavlink_venv;

pub use pymavlink_venv::python;
use pymavlink_venv::run_gcs_script;

use clap::Parser;
use leeway::daemon::{self, FlyConfig, RawFlyConfig, Summary};
use leeway::link::dialect::*;
use leeway::link::{Address, Content, Link, LinkConfig, MavHeader};
use leeway::mdp::solve::SolverSettings;
use leeway::mission::Mission;
use leeway::pilot::phase::{HoldReason, Phase};
use leeway::policy::Policy;
use leeway_sitl::cli::{serve, settings, simulator, SitlArgs};
use leeway_sitl::vehicle::RunSummary;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;
use tokio::sync::oneshot;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn mission_path() -> PathBuf {
    repo().join("mission/paper-hills.toml")
}

/// The paper mission's text without its `[site]` (its last table): a mission whose frame is
/// the flight controller's local frame.
pub fn mission_text_without_site() -> String {
    let t = std::fs::read_to_string(mission_path()).unwrap();
    let at = t
        .find("\n[site]\n")
        .expect("the paper mission ends with its [site]");
    assert!(
        !t[at + 1..].trim_end().contains("\n["),
        "the [site] is the paper mission's last table"
    );
    format!("{}\n", t[..at].trim_end())
}

/// [`mission_text_without_site`] as `dir/paper-hills-local.toml` (the shared policy fits it:
/// a site is not in the digest).
pub fn siteless_mission(dir: &Path) -> PathBuf {
    let p = dir.join("paper-hills-local.toml");
    std::fs::write(&p, mission_text_without_site()).unwrap();
    p
}

/// [`siteless_mission`] written once per test process: the mission for the fake flight
/// controllers that send no EKF origin (they test links, timing and profiles in the FC's
/// local frame; a mission with a site would wait for an origin they never send).
pub fn local_mission_path() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| siteless_mission(&tempfile::tempdir().unwrap().keep()))
}

/// The SITL of [`local_mission_path`] (the paper mission without its site) from `start`,
/// and the daemon's config for it: for the tests that inject the vehicle's position reports
/// themselves (a fake FC's, in its local frame, with no `GLOBAL_POSITION_INT` beside them).
pub async fn start_local_sitl(start: &str, speedup: f64) -> Sitl {
    start_sitl_on(local_mission_path(), start, speedup, &[]).await
}

/// [`fly_config`] flying [`local_mission_path`].
pub fn local_fly_config(fc: SocketAddr) -> FlyConfig {
    fly_config(
        fc,
        RawFlyConfig {
            mission: Some(local_mission_path().to_path_buf()),
            ..Default::default()
        },
    )
}

/// The frame the bundled SITL puts a mission with a site in: its EKF origin at the site's
/// anchor at the terrain's height there, as MAVLink carries it (1e-7 degrees, millimetres)
/// and the daemon takes it: the daemon's own arithmetic turns the SITL's local positions into
/// the mission's with it (`FrameMap::to_mission`).
pub fn sitl_frame(m: &Mission) -> leeway::pilot::frames::FrameMap {
    use leeway::pilot::frames::{FrameMap, Geodetic};
    use leeway::terrain::HeightMap;
    let site = m.site.expect("a mission with a site");
    let (lat, lon, alt) = Geodetic {
        lat_deg: site.lat_deg,
        lon_deg: site.lon_deg,
        alt_m: m.terrain.height(0.0, 0.0),
    }
    .to_mavlink();
    FrameMap::Site {
        site,
        origin: Geodetic::from_mavlink(lat, lon, alt),
    }
}

pub fn mission() -> Mission {
    leeway::mission::load(&mission_path()).unwrap()
}

/// The paper mission planned with `terrain:0.4`, written once per test process.
pub fn policy_path() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let out = dir.join("terrain.policy");
        let m = mission();
        leeway::planning::plan_mission(
            &m,
            Some(&"terrain:0.4".parse().unwrap()),
            SolverSettings::new(m.rewards.epsilon),
            &out,
            leeway::planning::Progress::Log,
        )
        .unwrap();
        out
    })
}

pub fn policy() -> Policy {
    leeway::policy::load(policy_path(), Some(&mission().canonical_digest())).unwrap()
}

pub struct Sitl {
    pub addr: SocketAddr,
    stop: oneshot::Sender<()>,
    task: tokio::task::JoinHandle<RunSummary>,
    /// Held for the whole flight: flights run one at a time.
    _flight: tokio::sync::MutexGuard<'static, ()>,
}

/// One SITL flight at a time. The SITL runs many times faster than real time and holds when
/// setpoints stop for 1.5 s of vehicle time, which at 60x is 25 ms of wall time: several
/// flights at once on a loaded 2-core machine can starve a daemon for that long, and the test
/// would then measure the machine, not the daemon.
static FLIGHT: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// Hold the flight slot without a flight: for a test whose CPU burst (a `leeway fly` child
/// loading the policy) would otherwise starve a flight running at the same time.
pub async fn flight_slot() -> tokio::sync::MutexGuard<'static, ()> {
    FLIGHT.lock().await
}

/// The 6-DOF SITL of the paper mission from `start`, actual wind `analytic:0.4`.
pub async fn start_sitl(start: &str, speedup: f64) -> Sitl {
    start_sitl_with(start, speedup, &[]).await
}

/// [`start_sitl`] with more `leeway-sitl` arguments (e.g. `--refuse-arm TEXT`).
pub async fn start_sitl_with(start: &str, speedup: f64, extra: &[&str]) -> Sitl {
    start_sitl_on(&mission_path(), start, speedup, extra).await
}

/// [`start_sitl_with`] on another mission file.
pub async fn start_sitl_on(mission: &Path, start: &str, speedup: f64, extra: &[&str]) -> Sitl {
    let flight = FLIGHT.lock().await;
    let speed = speedup.to_string();
    let mut argv = vec![
        "leeway-sitl",
        "--mission",
        mission.to_str().unwrap(),
        "--start",
        start,
        "--listen",
        "udpin:127.0.0.1:0",
        "--speedup",
        &speed,
        "--max-time",
        "3000",
    ];
    // The mission's own wind unless the test says otherwise.
    if !extra.contains(&"--wind") {
        argv.extend_from_slice(&["--wind", "analytic:0.4"]);
    }
    argv.extend_from_slice(extra);
    start_sitl_argv(flight, &argv).await
}

/// The SITL in-process with exactly these `leeway-sitl` arguments (e.g. `--lockstep`, which
/// excludes [`start_sitl_on`]'s `--speedup`), holding the flight slot.
pub async fn start_sitl_args(argv: &[&str]) -> Sitl {
    let flight = FLIGHT.lock().await;
    start_sitl_argv(flight, argv).await
}

async fn start_sitl_argv(flight: tokio::sync::MutexGuard<'static, ()>, argv: &[&str]) -> Sitl {
    let args = SitlArgs::try_parse_from(argv).unwrap();
    let s = settings(&args).unwrap();
    let plant = simulator(&args).unwrap();
    let (addr_tx, addr_rx) = oneshot::channel();
    let (stop, stop_rx) = oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        serve(
            s,
            plant,
            move |a| {
                let _ = addr_tx.send(a);
            },
            async {
                let _ = stop_rx.await;
            },
        )
        .await
        .expect("sitl serve")
    });
    let addr = tokio::time::timeout(Duration::from_secs(10), addr_rx)
        .await
        .unwrap()
        .unwrap();
    Sitl {
        addr,
        stop,
        task,
        _flight: flight,
    }
}

impl Sitl {
    pub async fn stop(self) -> RunSummary {
        let _ = self.stop.send(());
        tokio::time::timeout(Duration::from_secs(20), self.task)
            .await
            .expect("sitl stops")
            .unwrap()
    }
}

/// Every message the daemon sent the vehicle through the relay (while not cut; passed on
/// unless `deaf` dropped it), with when it arrived.
pub type Passed = Arc<std::sync::Mutex<Vec<(Instant, MavHeader, MavMessage)>>>;

/// A UDP relay between the daemon and the SITL. While `cut`, it drops everything both ways
/// (the vehicle falls silent, as if it stopped or the radio failed). It records what the
/// daemon sends the vehicle ([`Relay::passed`], and the frames of message ids the dialect
/// does not know, byte for byte, in [`Relay::unknown`]); while `deaf`, it drops the daemon's
/// commands (`COMMAND_LONG`) only, as a vehicle that never hears them.
pub struct Relay {
    /// Where the daemon sends (its `--fc udpout:` address).
    pub front: SocketAddr,
    pub cut: Arc<AtomicBool>,
    pub deaf: Arc<AtomicBool>,
    pub passed: Passed,
    pub unknown: Arc<std::sync::Mutex<Vec<Vec<u8>>>>,
    front_sock: Arc<UdpSocket>,
    daemon: Arc<std::sync::Mutex<Option<SocketAddr>>>,
    task: tokio::task::JoinHandle<()>,
}

impl Relay {
    pub async fn start(sitl: SocketAddr) -> Relay {
        let front = Arc::new(UdpSocket::bind("127.0.0.1:0").await.unwrap());
        let back = Arc::new(UdpSocket::bind("127.0.0.1:0").await.unwrap());
        let cut = Arc::new(AtomicBool::new(false));
        let deaf = Arc::new(AtomicBool::new(false));
        let passed: Passed = Arc::default();
        let unknown: Arc<std::sync::Mutex<Vec<Vec<u8>>>> = Arc::default();
        let daemon = Arc::new(std::sync::Mutex::new(None::<SocketAddr>));
        let (f, b, c, d) = (front.clone(), back.clone(), cut.clone(), daemon.clone());
        let (deaf2, log, unknown2) = (deaf.clone(), passed.clone(), unknown.clone());
        let task = tokio::spawn(async move {
            let mut fb = vec![0u8; 65536];
            let mut bb = vec![0u8; 65536];
            loop {
                tokio::select! {
                    r = f.recv_from(&mut fb) => {
                        let Ok((n, from)) = r else { continue };
                        *d.lock().unwrap() = Some(from);
                        if c.load(Ordering::Relaxed) {
                            continue;
                        }
                        let (frames, _) = leeway::link::frame::parse_datagram(&fb[..n], None);
                        let now = Instant::now();
                        unknown2.lock().unwrap().extend(
                            frames
                                .iter()
                                .filter(|f| matches!(f.content, Content::Unknown { .. }))
                                .map(|f| f.raw.clone()),
                        );
                        let msgs: Vec<_> = frames
                            .into_iter()
                            .filter_map(|f| match f.content {
                                Content::Message(m) => Some((now, f.header, m)),
                                _ => None,
                            })
                            .collect();
                        let command = msgs
                            .iter()
                            .any(|(_, _, m)| matches!(m, MavMessage::COMMAND_LONG(_)));
                        log.lock().unwrap().extend(msgs);
                        if !(command && deaf2.load(Ordering::Relaxed)) {
                            let _ = b.send_to(&fb[..n], sitl).await;
                        }
                    }
                    r = b.recv_from(&mut bb) => {
                        let Ok((n, _)) = r else { continue };
                        let to = *d.lock().unwrap();
                        if let (Some(to), false) = (to, c.load(Ordering::Relaxed)) {
                            let _ = f.send_to(&bb[..n], to).await;
                        }
                    }
                }
            }
        });
        Relay {
            front: front.local_addr().unwrap(),
            cut,
            deaf,
            passed,
            unknown,
            front_sock: front,
            daemon,
            task,
        }
    }

    /// Send raw bytes to the daemon's flight-controller socket, as if from the vehicle.
    pub async fn inject(&self, bytes: &[u8]) {
        let to = *self.daemon.lock().unwrap();
        if let Some(to) = to {
            self.front_sock.send_to(bytes, to).await.unwrap();
        }
    }
}

impl Relay {
    /// The messages sent to the vehicle (the daemon's own and those it forwarded) at or
    /// after `since` for which `pred` holds.
    pub fn passed_since(&self, since: Instant, pred: impl Fn(&MavMessage) -> bool) -> usize {
        self.passed
            .lock()
            .unwrap()
            .iter()
            .filter(|(t, _, m)| *t >= since && pred(m))
            .count()
    }

    /// The daemon's OWN messages (component 191) to the vehicle in `[since, until)` for
    /// which `pred` holds.
    pub fn daemon_sent(
        &self,
        since: Instant,
        until: Option<Instant>,
        pred: impl Fn(&MavMessage) -> bool,
    ) -> usize {
        self.passed
            .lock()
            .unwrap()
            .iter()
            .filter(|(t, h, m)| {
                *t >= since && until.is_none_or(|u| *t < u) && h.component_id == 191 && pred(m)
            })
            .count()
    }

    /// When the first message for which `pred` holds passed at or after `since`.
    pub fn first_passed(
        &self,
        since: Instant,
        pred: impl Fn(&MavHeader, &MavMessage) -> bool,
    ) -> Option<Instant> {
        self.passed
            .lock()
            .unwrap()
            .iter()
            .find(|(t, h, m)| *t >= since && pred(h, m))
            .map(|(t, _, _)| *t)
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// The bound of a wait on a condition: at most `within` of wall time and at most
/// `within / every + 1` polls, whichever ends first; one item per poll allowed.
struct Patience {
    deadline: Instant,
    left: u128,
}

impl Patience {
    fn new(within: Duration, every: Duration) -> Patience {
        Patience {
            deadline: Instant::now() + within,
            left: within.as_nanos() / every.as_nanos().max(1) + 1,
        }
    }
}

impl Iterator for Patience {
    type Item = ();
    fn next(&mut self) -> Option<()> {
        let go = self.left > 0 && Instant::now() <= self.deadline;
        self.left = self.left.saturating_sub(1);
        go.then_some(())
    }
}

/// Poll `probe` every `every` until it gives a value, bounded by [`Patience`]: `None` if it
/// never did. Blocks the thread: for child processes and other threads (see
/// [`eventually_async`] on a runtime whose tasks make the condition true).
pub fn eventually<T>(
    within: Duration,
    every: Duration,
    mut probe: impl FnMut() -> Option<T>,
) -> Option<T> {
    Patience::new(within, every).find_map(|()| {
        probe().or_else(|| {
            std::thread::sleep(every);
            None
        })
    })
}

/// [`eventually`] on a tokio task: it sleeps on the runtime, so the runtime's other tasks
/// (the daemon's, a relay's) run meanwhile, even on a current-thread runtime.
pub async fn eventually_async<T>(
    within: Duration,
    every: Duration,
    mut probe: impl FnMut() -> Option<T>,
) -> Option<T> {
    for () in Patience::new(within, every) {
        match probe() {
            Some(v) => return Some(v),
            None => tokio::time::sleep(every).await,
        }
    }
    None
}

/// Wait for `child` (`what`, for the message) to exit, at most `within`; otherwise kill it and
/// panic.
pub fn wait_exit(
    child: &mut std::process::Child,
    within: Duration,
    what: &str,
) -> std::process::ExitStatus {
    eventually(within, Duration::from_millis(5), || {
        child.try_wait().expect("wait for the child")
    })
    .unwrap_or_else(|| {
        let _ = child.kill();
        let _ = child.wait();
        panic!("{what} did not exit within {within:?}")
    })
}

/// Run `tests/gcs/<script>` with `args` (at most 200 s) and return its JSON line, checked ok.
pub fn run_script(script: &str, args: Vec<String>) -> serde_json::Value {
    run_gcs_script(script, &args, Duration::from_secs(200))
}

/// Daemon settings for a test: links on loopback, everything else default.
pub fn fly_config(fc: SocketAddr, extra: RawFlyConfig) -> FlyConfig {
    let raw = RawFlyConfig {
        mission: Some(mission_path()),
        policy: Some(policy_path().to_path_buf()),
        fc: Some(format!("udpout:{fc}")),
        gcs: Some("udpin:127.0.0.1:0".into()),
        ..Default::default()
    };
    FlyConfig::from_raw(extra.over(raw)).unwrap()
}

pub struct Daemon {
    pub gcs_addr: SocketAddr,
    fc: Arc<Link>,
    stop: oneshot::Sender<()>,
    task: tokio::task::JoinHandle<Result<Summary, daemon::DaemonError>>,
}

pub async fn start_daemon(config: FlyConfig) -> Daemon {
    let (mission, policy) = daemon::load(&config).unwrap();
    let (fc, gcs) = daemon::open_links(&config).await.unwrap();
    let gcs_addr = gcs.local_addr().unwrap();
    let fc_keep = fc.clone();
    let (stop, stop_rx) = oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        daemon::run(&mission, &policy, &config, fc, gcs, async {
            let _ = stop_rx.await;
        })
        .await
    });
    Daemon {
        gcs_addr,
        fc: fc_keep,
        stop,
        task,
    }
}

impl Daemon {
    /// The flight-controller link's counters so far.
    pub fn fc_stats(&self) -> leeway::link::LinkStats {
        self.fc.stats()
    }

    pub async fn stop(self) -> Summary {
        let _ = self.stop.send(());
        let s = tokio::time::timeout(Duration::from_secs(20), self.task)
            .await
            .expect("daemon stops")
            .unwrap()
            .expect("daemon ran without error");
        self.fc.finish_tlog().expect("tlog closed");
        s
    }
}

/// A Rust ground station on the daemon's ground link (system 255).
pub struct Gcs {
    pub link: Link,
    /// Everything received, with the sender's header.
    pub seen: Vec<(MavHeader, MavMessage)>,
    /// The daemon's tlog of the flight-controller link, read after the flight (tests fill it).
    pub logged: Vec<MavMessage>,
}

pub use leeway::link::messages::gcs_heartbeat;

impl Gcs {
    /// Over UDP to a daemon's `udpin:` ground link.
    pub async fn open(daemon: SocketAddr) -> Gcs {
        Gcs::connect(&format!("udpout:{daemon}").parse().unwrap()).await
    }

    /// [`Gcs::open`], once the vehicle's first position has come through the daemon (within
    /// 20 s): where a flight test starts from.
    pub async fn open_with_vehicle(daemon: SocketAddr) -> Gcs {
        let mut gcs = Gcs::open(daemon).await;
        assert!(
            gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
                .await,
            "no vehicle position through the daemon within 20 s"
        );
        gcs
    }

    /// Over any link form (`tcpout:` to a daemon's `tcpin:` ground link, ...).
    pub async fn connect(to: &Address) -> Gcs {
        let link = Link::open(to, LinkConfig::new(255, 190)).await.unwrap();
        link.broadcast(&gcs_heartbeat()).await;
        Gcs {
            link,
            seen: Vec::new(),
            logged: Vec::new(),
        }
    }

    pub async fn send(&self, m: &MavMessage) {
        self.link.broadcast(m).await;
    }

    /// Receive until `pred` holds for a message, at most `secs` of wall time; a heartbeat
    /// every second keeps us in the daemon's peer table. Returns whether `pred` held.
    pub async fn until(&mut self, secs: f64, mut pred: impl FnMut(&MavMessage) -> bool) -> bool {
        let deadline = Instant::now() + Duration::from_secs_f64(secs);
        let mut next_hb = Instant::now() + Duration::from_secs(1);
        loop {
            let now = Instant::now();
            if now >= deadline {
                return false;
            }
            if now >= next_hb {
                self.send(&gcs_heartbeat()).await;
                next_hb = now + Duration::from_secs(1);
            }
            let wait = deadline.min(next_hb).saturating_duration_since(now);
            if let Ok(Ok(frames)) = tokio::time::timeout(wait, self.link.recv()).await {
                let mut hit = false;
                for f in frames {
                    if let Content::Message(m) = f.content {
                        hit |= pred(&m);
                        self.seen.push((f.header, m));
                    }
                }
                if hit {
                    return true;
                }
            }
        }
    }

    /// Wait for the flight's end as this station hears it (the goal, a hold or a crash): at
    /// most 100 s of wall time, i.e. 1500 s of flight at 30x, twice what a loaded machine
    /// needs. Returns whether it ended.
    pub async fn until_flight_ends(&mut self) -> bool {
        self.until(100.0, |m| {
            is_text(m, "goal reached") || is_text(m, "hold:") || is_text(m, "CRASH")
        })
        .await
    }

    /// The status texts heard, whole: chunks of one long text (a shared non-zero `id`, each a
    /// full 50 bytes but the last, cut anywhere, even mid-word) joined back as QGroundControl
    /// and MAVProxy join them; a text whose last chunk has not arrived yet, as far as it goes.
    pub fn statustexts(&self) -> Vec<String> {
        let mut texts: Vec<String> = Vec::new();
        // The text each sender's chunk id is building: ((system, component, id), index in texts).
        let mut open: Vec<((u32, u8, u16), usize)> = Vec::new();
        for (h, m) in &self.seen {
            let MavMessage::STATUSTEXT(s) = m else {
                continue;
            };
            let chunk = s.text.to_str().unwrap_or("").to_string();
            let full = chunk.len() >= 50;
            if s.id == 0 {
                texts.push(chunk);
                continue;
            }
            let key = (h.system_id, h.component_id, s.id);
            match open.iter().position(|(k, _)| *k == key) {
                Some(i) => {
                    let at = open[i].1;
                    texts[at].push_str(&chunk);
                    if !full {
                        open.remove(i);
                    }
                }
                None => {
                    texts.push(chunk);
                    if full {
                        open.push((key, texts.len() - 1));
                    }
                }
            }
        }
        texts
    }

    /// Listen up to `secs` for a whole status text (chunks joined: [`Gcs::statustexts`])
    /// containing `text`; returns whether one was heard.
    pub async fn until_text(&mut self, secs: f64, text: &str) -> bool {
        let from = self.statustexts().len();
        let heard = |g: &Gcs| {
            g.statustexts()[from.min(g.statustexts().len())..]
                .iter()
                .any(|t| t.contains(text))
        };
        let deadline = Instant::now() + Duration::from_secs_f64(secs);
        loop {
            if heard(self) {
                return true;
            }
            let left = deadline
                .saturating_duration_since(Instant::now())
                .as_secs_f64();
            if left <= 0.0 {
                return false;
            }
            // Wake on every status text; the whole text is judged above.
            self.until(left.min(1.0), |m| matches!(m, MavMessage::STATUSTEXT(_)))
                .await;
        }
    }

    pub fn named(&self, name: &str) -> Vec<(u32, f32)> {
        self.seen
            .iter()
            .filter_map(|(_, m)| match m {
                MavMessage::NAMED_VALUE_FLOAT(n)
                    if n.name.to_str().unwrap_or("").trim_end_matches('\0') == name =>
                {
                    Some((n.time_boot_ms, n.value))
                }
                _ => None,
            })
            .collect()
    }
}

pub fn is_text(m: &MavMessage, text: &str) -> bool {
    matches!(m, MavMessage::STATUSTEXT(s) if s.text.to_str().unwrap_or("").contains(text))
}

/// Wait for the flight's end, stop the daemon and the vehicle, and check that the flight
/// reached the goal without a crash. Returns the daemon's summary and the status texts the
/// station heard.
pub async fn finish_at_goal(gcs: &mut Gcs, daemon: Daemon, sitl: Sitl) -> (Summary, Vec<String>) {
    let ended = gcs.until_flight_ends().await;
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    let texts = gcs.statustexts();
    assert!(ended, "{texts:?}");
    assert!(!texts.iter().any(|t| t.contains("CRASH")), "{texts:?}");
    assert_eq!(
        summary.phase,
        Phase::Hold(HoldReason::GoalReached),
        "{texts:?}"
    );
    (summary, texts)
}

/// Start the `leeway fly` binary on the paper mission and policy with `args`; returns the
/// child and its stderr lines (read on a thread, so a full pipe never stalls the daemon).
pub fn spawn_fly(args: &[&str]) -> (std::process::Child, std::sync::mpsc::Receiver<String>) {
    spawn_fly_env(args, &[])
}

/// [`spawn_fly`] with these environment variables set (e.g. systemd's `NOTIFY_SOCKET`).
pub fn spawn_fly_env(
    args: &[&str],
    env: &[(&str, &str)],
) -> (std::process::Child, std::sync::mpsc::Receiver<String>) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_leeway"))
        .envs(env.iter().copied())
        .arg("fly")
        .arg("--mission")
        .arg(mission_path())
        .arg("--policy")
        .arg(policy_path())
        .args(args)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        for line in std::io::BufRead::lines(std::io::BufReader::new(stderr)) {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    (child, rx)
}

/// Read the `leeway fly` binary's JSON log lines (from [`spawn_fly`]) until the start-up line
/// that names the bound ground-station address, at most 30 s; every line read is kept in
/// `lines` for later checks.
pub fn gcs_addr_from_log(
    rx: &std::sync::mpsc::Receiver<String>,
    lines: &mut Vec<String>,
) -> SocketAddr {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let line = rx
            .recv_timeout(left)
            .expect("start-up log line within 30 s");
        lines.push(line.clone());
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(&line) {
            if let Some(a) = v["fields"]["local_gcs"].as_str() {
                let a = a.trim_start_matches("Some(").trim_end_matches(')');
                return a.parse().unwrap();
            }
        }
    }
}

/// The ground station's `MAV_CMD_MISSION_START` to the daemon.
pub fn start_cmd() -> MavMessage {
    leeway::link::messages::command_long((1, 191), MavCmd::MAV_CMD_MISSION_START, [0.0; 7])
}

/// The ground station's resume (`MAV_CMD_DO_PAUSE_CONTINUE` 1) to the daemon.
pub fn resume_cmd() -> MavMessage {
    leeway::link::messages::command_long(
        (1, 191),
        MavCmd::MAV_CMD_DO_PAUSE_CONTINUE,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// Send `cmd` until it is accepted (at most 10 tries of 2 s).
pub async fn command(gcs: &mut Gcs, cmd: &MavMessage, id: MavCmd) -> bool {
    for _ in 0..10 {
        gcs.send(cmd).await;
        if gcs
            .until(2.0, |m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == id && a.result == MavResult::MAV_RESULT_ACCEPTED))
            .await
        {
            return true;
        }
    }
    false
}

/// After a failsafe whose cause is gone: wait for "telemetry back", resume from the ground
/// station, fly to the goal ([`finish_at_goal`]) and check the daemon was flying again after
/// the failsafe. Returns the daemon's summary.
pub async fn resume_and_finish_at_goal(gcs: &mut Gcs, daemon: Daemon, sitl: Sitl) -> Summary {
    assert!(
        gcs.until(10.0, |m| is_text(m, "telemetry back")).await,
        "{:?}",
        gcs.statustexts()
    );
    assert!(command(gcs, &resume_cmd(), MavCmd::MAV_CMD_DO_PAUSE_CONTINUE).await);
    let (summary, texts) = finish_at_goal(gcs, daemon, sitl).await;
    let fail = texts.iter().position(|t| t.contains("failsafe")).unwrap();
    let back = texts.iter().rposition(|t| t == "flying").unwrap();
    assert!(back > fail, "flying again after the failsafe: {texts:?}");
    summary
}
