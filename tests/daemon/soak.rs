//! The soak, for what only shows over many flights (leaks, drift): one `leeway fly` process (the
//! binary, so its memory and file descriptors are its own) flies the paper mission again and again
//! against the SITL in lockstep with turbulence, as fast as the two answer each other, while a
//! second ground station now and then connects for a mission and leaves. Each mission is a fresh
//! vehicle (a new SITL: the flight controller powered up again at the start point, its clock from
//! zero) behind the same UDP address ([`FaultProxy`] with no faults, retargeted). Measured per
//! mission: the daemon's VmRSS, its open fds and the size of its tlog (written through the disk
//! hand-off); at the end, its own count of dropped messages, its link counters and the tlog's
//! frames. Every mission must end as the same mission flown alone by a fresh daemon.
//!
//! `scripts/soak.sh` runs it (`SOAK_VEHICLE_HOURS`, default 24, and `SOAK_WALL_MIN`, default
//! 45, whichever comes first) and prints the figures; it is not part of the test command.

use crate::fault_proxy::{FaultProxy, Faults};
use crate::support::*;
use leeway::harness::watch;
use leeway::link::dialect::*;
use std::path::Path;
use std::time::{Duration, Instant};

/// The missions flown in turn: (start, SITL seed). Both starts, turbulence seeded apart.
const CYCLE: [(&str, u64); 4] = [("II", 1), ("I", 2), ("II", 3), ("I", 4)];

/// How one mission ended, as the ground station read it.
#[derive(Debug, Clone, PartialEq)]
struct Ended {
    /// The daemon's or the vehicle's words ("goal reached", "hold: left the area", ...).
    ending: String,
    /// Vehicle seconds from the first position report to the last.
    vehicle_s: f64,
    decisions: usize,
    /// The closest the track came to the destination, m.
    closest_m: f64,
    /// The ending was read from `lw_phase`: its STATUSTEXT never arrived.
    from_phase: bool,
}

fn ending_of(m: &MavMessage) -> Option<String> {
    match m {
        MavMessage::STATUSTEXT(s) => {
            let t = s
                .text
                .to_str()
                .unwrap_or("")
                .trim_end_matches('\0')
                .to_string();
            let l = t.to_lowercase();
            [
                "goal reached",
                "hold:",
                "crash",
                "pilot override",
                "refused",
                "failsafe",
            ]
            .iter()
            .any(|k| l.contains(k))
            .then_some(t)
        }
        _ => None,
    }
}

/// The ending `lw_phase` gives (sent with every daemon heartbeat, 1 Hz) when its STATUSTEXT
/// was lost: in lockstep the station's socket takes a flood of telemetry, and a full receive
/// buffer drops a datagram, the daemon's one "goal reached" too. The harness's own reading
/// ([`watch::lost`]: a hold in the goal cell is the goal), in its words.
fn ending_of_phase(code: f32, in_goal: bool) -> Option<String> {
    watch::lost(code, in_goal).map(|(_, words)| words)
}

/// An ending without its numbers ("hold: left the area at (x, y)" → "hold: left the area at (").
fn category(ending: &str) -> &str {
    ending
        .split(|c: char| c.is_ascii_digit())
        .next()
        .unwrap_or("")
}

/// Whether two missions ended the same way: by their texts without the numbers, or, when
/// either was read from `lw_phase` (its text lost), by the phase (and goal) alone.
fn same_ending(a: &Ended, b: &Ended) -> bool {
    let kind = |e: &str| {
        e.split([':', '('])
            .next()
            .unwrap_or("")
            .trim()
            .to_lowercase()
    };
    if a.from_phase || b.from_phase {
        kind(&a.ending) == kind(&b.ending)
    } else {
        category(&a.ending) == category(&b.ending)
    }
}

/// Fly one mission on a fresh SITL behind `proxy`, with the daemon at `gcs`.
async fn fly_one(gcs: &mut Gcs, proxy: &FaultProxy, start: &str, seed: u64) -> Ended {
    let mission = mission_path();
    let seed_s = seed.to_string();
    let sitl = start_sitl_args(&[
        "leeway-sitl",
        "--mission",
        mission.to_str().unwrap(),
        "--start",
        start,
        "--listen",
        "udpin:127.0.0.1:0",
        "--lockstep",
        "--seed",
        &seed_s,
        "--turbulence",
        "--wind",
        "analytic:0.4",
        "--max-time",
        "1500",
    ])
    .await;
    proxy.retarget(sitl.addr);
    let m = leeway::mission::load(&mission).unwrap();
    let dest = m.destination;
    let goal = m.goal_cell();
    let in_goal = |x: f64, y: f64| {
        (m.grid.x.index_of(x), m.grid.y.index_of(y)) == (Some(goal.0), Some(goal.1))
    };
    let mut at_goal = false;
    // Flying was seen in lw_phase: a later hold, failsafe, ... is this mission's ending.
    let mut flew = false;
    let mut from_phase = false;
    // This vehicle's reports (its clock starts at zero; an earlier vehicle's are older).
    let mut first: Option<f64> = None;
    let (mut last, mut closest, mut decisions) = (0.0, f64::INFINITY, 0usize);
    let mut ending: Option<String> = None;
    // The last word heard, for a mission that ends in none of those.
    let mut last_said = String::new();
    let mut started = false;
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut next_start = Instant::now();
    while ending.is_none() && Instant::now() < deadline {
        // `until` heartbeats only in calls over a second: keep this station known.
        gcs.send(&gcs_heartbeat()).await;
        if !started && first.is_some() && Instant::now() >= next_start {
            gcs.send(&start_cmd()).await;
            next_start = Instant::now() + Duration::from_secs(1);
        }
        gcs.until(0.5, |m| {
            match m {
                MavMessage::LOCAL_POSITION_NED(p) => {
                    let t = p.time_boot_ms as f64 / 1000.0;
                    // The new vehicle: a clock near zero at first.
                    if first.is_none() && t < 5.0 {
                        first = Some(t);
                    }
                    if first.is_some() {
                        last = t;
                        let d = (p.x as f64 - dest[0]).hypot(p.y as f64 - dest[1]);
                        closest = closest.min(d);
                        at_goal = in_goal(p.x as f64, p.y as f64);
                    }
                }
                MavMessage::COMMAND_ACK(a)
                    if a.command == MavCmd::MAV_CMD_MISSION_START
                        && a.result == MavResult::MAV_RESULT_ACCEPTED =>
                {
                    started = true;
                }
                MavMessage::NAMED_VALUE_FLOAT(n)
                    if started && n.name.to_str().unwrap_or("").starts_with("lw_action") =>
                {
                    decisions += 1;
                }
                // Engaging or flying: the start was taken even if its ack was lost (in
                // lockstep the station's socket takes a flood of telemetry and drops some).
                MavMessage::NAMED_VALUE_FLOAT(n)
                    if n.name.to_str().unwrap_or("").trim_end_matches('\0') == "lw_phase"
                        && (n.value == 1.0 || n.value == 2.0) =>
                {
                    started = true;
                    flew |= n.value == 2.0;
                }
                // The ending's text lost: its phase says it (every second).
                MavMessage::NAMED_VALUE_FLOAT(n)
                    if flew
                        && ending.is_none()
                        && n.name.to_str().unwrap_or("").trim_end_matches('\0') == "lw_phase" =>
                {
                    ending = ending_of_phase(n.value, at_goal);
                    from_phase = ending.is_some();
                }
                _ => {}
            }
            if let MavMessage::STATUSTEXT(t) = m {
                last_said = t
                    .text
                    .to_str()
                    .unwrap_or("")
                    .trim_end_matches('\0')
                    .to_string();
            }
            if started && ending.is_none() {
                ending = ending_of(m);
            }
            ending.is_some()
        })
        .await;
    }
    // Let the last position reports in (the daemon's own texts overtake forwarded ones).
    gcs.until(0.3, |_| false).await;
    let _ = sitl.stop().await;
    gcs.seen.clear();
    Ended {
        ending: ending.unwrap_or_else(|| {
            format!("NO ENDING within 300 s of wall time (last heard: {last_said})")
        }),
        vehicle_s: last - first.unwrap_or(last),
        decisions,
        closest_m: closest,
        from_phase,
    }
}

/// `leeway fly` as a child: lockstep simulator, no learning (each mission flies the plan as
/// flown alone), tlog in `dir`. Returns the child, its log lines and its ground address.
fn spawn_daemon(
    dir: &Path,
    fc: std::net::SocketAddr,
) -> (
    std::process::Child,
    std::sync::mpsc::Receiver<String>,
    std::net::SocketAddr,
) {
    let conf = dir.join("soak.toml");
    std::fs::write(&conf, "lockstep_sim = true\nlearn = false\n").unwrap();
    let fc_arg = format!("udpout:{fc}");
    let tlog = dir.join("fc.tlog");
    let (child, rx) = spawn_fly(&[
        "--config",
        conf.to_str().unwrap(),
        "--fc",
        &fc_arg,
        "--gcs",
        "udpin:127.0.0.1:0",
        "--tlog",
        tlog.to_str().unwrap(),
        "--log-format",
        "json",
    ]);
    let mut lines = Vec::new();
    let gcs = gcs_addr_from_log(&rx, &mut lines);
    (child, rx, gcs)
}

fn vm_rss_kb(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

fn open_fds(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .count()
}

/// The size of the tlog being written (under its final name from the start, flushed per
/// batch).
fn tlog_bytes(dir: &Path) -> u64 {
    std::fs::metadata(dir.join("fc.tlog")).map_or(0, |m| m.len())
}

/// SIGTERM the child and collect its remaining log lines (bounded).
fn stop_daemon(
    child: &mut std::process::Child,
    rx: &std::sync::mpsc::Receiver<String>,
) -> Vec<String> {
    let _ = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut lines = Vec::new();
    while Instant::now() < deadline {
        match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(l) => lines.push(l),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            Err(_) => {
                if let Ok(Some(_)) = child.try_wait() {
                    // Drain what is left, then stop.
                    while let Ok(l) = rx.recv_timeout(Duration::from_millis(200)) {
                        lines.push(l);
                    }
                    break;
                }
            }
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    lines
}

/// A proxy without faults: the one address the daemon knows, in front of each new vehicle.
async fn switchboard() -> FaultProxy {
    FaultProxy::start(
        "127.0.0.1:9".parse().unwrap(),
        Faults::default(),
        Faults::default(),
        0,
    )
    .await
}

/// One mission flown alone: a fresh daemon, a fresh vehicle.
async fn alone(start: &str, seed: u64) -> Ended {
    let dir = tempfile::tempdir().unwrap();
    let proxy = switchboard().await;
    let (mut child, rx, gcs_addr) = spawn_daemon(dir.path(), proxy.front);
    let mut gcs = Gcs::open(gcs_addr).await;
    let e = fly_one(&mut gcs, &proxy, start, seed).await;
    stop_daemon(&mut child, &rx);
    e
}

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "the soak, up to a day of vehicle time: scripts/soak.sh"]
async fn soak_repeated_missions_in_lockstep() {
    let vehicle_limit_s = env_f64("SOAK_VEHICLE_HOURS", 24.0) * 3600.0;
    let wall_limit = Duration::from_secs_f64(env_f64("SOAK_WALL_MIN", 45.0) * 60.0);
    // Each mission of the cycle flown alone first: the reference endings.
    let mut reference = Vec::new();
    for (start, seed) in CYCLE {
        let e = alone(start, seed).await;
        println!("alone {start} seed {seed}: {e:?}");
        reference.push(e);
    }
    let t0 = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let proxy = switchboard().await;
    let (mut child, rx, gcs_addr) = spawn_daemon(dir.path(), proxy.front);
    let pid = child.id();
    let mut gcs = Gcs::open(gcs_addr).await;
    println!("mission,start,seed,vehicle_h,wall_s,rss_kb,fds,tlog_mb,visitor_msgs,ending,vehicle_s,decisions,closest_m");
    let (mut vehicle_s, mut missions, mut visitors) = (0.0, 0usize, 0usize);
    let mut rss = Vec::new();
    let mut fds = Vec::new();
    let mut differ = Vec::new();
    let mut from_phase = 0usize;
    while vehicle_s < vehicle_limit_s && t0.elapsed() < wall_limit {
        let k = missions % CYCLE.len();
        let (start, seed) = CYCLE[k];
        // Every third mission a second ground station watches it, then leaves.
        let visitor = if missions % 3 == 1 {
            visitors += 1;
            let (stop, mut stopped) = tokio::sync::oneshot::channel::<()>();
            let task = tokio::spawn(async move {
                let mut v = Gcs::open(gcs_addr).await;
                let mut heard = 0usize;
                loop {
                    v.send(&gcs_heartbeat()).await;
                    v.until(1.0, |_| false).await;
                    heard += v.seen.len();
                    v.seen.clear();
                    if stopped.try_recv().is_ok() {
                        return heard;
                    }
                }
            });
            Some((stop, task))
        } else {
            None
        };
        let e = fly_one(&mut gcs, &proxy, start, seed).await;
        let heard = match visitor {
            Some((stop, task)) => {
                let _ = stop.send(());
                tokio::time::timeout(Duration::from_secs(5), task)
                    .await
                    .map(|r| r.unwrap_or(0))
                    .unwrap_or(0)
            }
            None => 0,
        };
        missions += 1;
        vehicle_s += e.vehicle_s;
        let (r, f) = (vm_rss_kb(pid), open_fds(pid));
        rss.push(r);
        fds.push(f);
        println!(
            "{missions},{start},{seed},{:.2},{:.0},{r},{f},{:.2},{heard},{},{:.1},{},{:.2}",
            vehicle_s / 3600.0,
            t0.elapsed().as_secs_f64(),
            tlog_bytes(dir.path()) as f64 / 1e6,
            e.ending,
            e.vehicle_s,
            e.decisions,
            e.closest_m
        );
        let r0 = &reference[k];
        from_phase += e.from_phase as usize;
        if !same_ending(&e, r0) {
            differ.push(format!("mission {missions}: {e:?} alone {r0:?}"));
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let lines = stop_daemon(&mut child, &rx);
    let tail: Vec<&String> = lines
        .iter()
        .filter(|l| {
            l.starts_with("leeway fly: stopped")
                || l.starts_with("fc:")
                || l.starts_with("gcs:")
                || l.contains("dropped")
        })
        .collect();
    let tlog = std::fs::read(dir.path().join("fc.tlog")).unwrap();
    let frames = leeway::link::tlog::read_tlog(&tlog).unwrap().len();
    println!(
        "soak: {missions} missions, {:.2} h of vehicle time in {:.0} s of wall time ({:.0}x real time), {visitors} visiting ground stations",
        vehicle_s / 3600.0,
        wall,
        vehicle_s / wall
    );
    let warm = rss[(rss.len() / 4).min(rss.len() - 1)];
    println!(
        "daemon VmRSS kB: first mission {}, after a quarter {warm}, max {}, last {}; open fds: first {}, max {}, last {}",
        rss[0],
        rss.iter().max().unwrap(),
        rss.last().unwrap(),
        fds[0],
        fds.iter().max().unwrap(),
        fds.last().unwrap()
    );
    println!("tlog: {:.1} MB, {frames} frames", tlog.len() as f64 / 1e6);
    for l in &tail {
        println!("daemon: {l}");
    }
    println!("missions ending otherwise than alone: {}", differ.len());
    println!("endings read from lw_phase (the station's socket dropped the text): {from_phase}");
    for d in &differ {
        println!("  {d}");
    }
    assert!(missions >= CYCLE.len(), "fewer missions than one cycle");
    assert!(differ.is_empty(), "{differ:#?}");
    assert_eq!(
        fds.iter().max(),
        fds.iter().min(),
        "open fds moved: {fds:?}"
    );
    // Flat: after the first quarter (allocator warm-up), RSS grows by less than 8 MB.
    assert!(*rss.last().unwrap() < warm + 8 * 1024, "RSS grew: {rss:?}");
    let stopped = tail
        .iter()
        .find(|l| l.starts_with("leeway fly: stopped"))
        .unwrap_or_else(|| panic!("{lines:?}"));
    // Forwarded traffic may be shed when a station cannot keep up (by design); our own
    // messages and what the vehicle and the stations sent us must all have been taken.
    for kind in ["own 0,", "inbound 0)"] {
        assert!(stopped.contains(kind), "dropped: {stopped}");
    }
    assert!(
        !lines
            .iter()
            .any(|l| l.contains("frames dropped (the disk fell behind)")),
        "tlog hand-off dropped frames"
    );
}

/// An ending whose text was lost is read from its phase, and compared by its phase alone.
#[test]
fn soak_an_ending_read_from_the_phase_compares_by_the_phase() {
    let e = |t: &str, from_phase| Ended {
        ending: t.into(),
        vehicle_s: 0.0,
        decisions: 0,
        closest_m: 0.0,
        from_phase,
    };
    let goal = e(&ending_of_phase(3.0, true).unwrap(), true);
    assert!(same_ending(&goal, &e("goal reached", false)), "{goal:?}");
    assert_eq!(ending_of_phase(2.0, false), None, "flying is no ending");
    let lost = e(&ending_of_phase(3.0, false).unwrap(), true);
    let alone = e("hold: position outside the grid area", false);
    assert!(same_ending(&lost, &alone));
    assert!(!same_ending(&lost, &e("goal reached", false)));
    assert!(!same_ending(
        &e("failsafe (its text lost; lw_phase 4)", true),
        &alone
    ));
    // Both with their texts: the numbers aside, the words must agree.
    assert!(same_ending(
        &e("hold: left mission area at x=-100.0", false),
        &e("hold: left mission area at x=-99.1", false)
    ));
    assert!(!same_ending(&e("hold: heading outside", false), &alone));
}
