//! The daemon's flight benchmark: the real `leeway fly` and the real `leeway-sitl`,
//! each its own process, over UDP on 127.0.0.1, for a whole flight of the
//! `benches/fixtures/long-hills.toml` mission (the paper's scenario stretched south: start I
//! flies more than 10 minutes of vehicle time). Both record the flight-controller link to a
//! `.tlog`; [`cadence`] (beside this file) reads the two back. Prints one table:
//! - decision latency: telemetry in → setpoint out inside the daemon, and telemetry sent by
//!   the vehicle → setpoint received by it (the whole loop, kernel queues included);
//! - setpoint intervals on the vehicle clock (`time_boot_ms`) and on the daemon's wall clock
//!   (× speed-up, so 100 ms is on time at any speed-up): median, p99, max, gaps > 150 ms;
//! - the cause of every vehicle-clock gap (see `cadence`);
//! - the DAEMON's CPU (utime + stime of its /proc/PID/stat over its life) and peak RSS
//!   (VmHWM), sampled every 200 ms;
//! - the load average before and after.
//!
//! ```text
//! cargo build --release -p leeway --bin leeway -p leeway-sitl --bin leeway-sitl
//! cargo run --release --example fly_measure -- [--speedup 10] [--stress 0] [--max-time 900]
//! ```
//! `--stress N` spins N busy threads in this process during the flight (a loaded machine on
//! demand). The binaries are taken from this example's target directory.

mod cadence;

use cadence::{Cadence, Dist, GapCause};
use clap::Parser;
use leeway::link::tlog::read_tlog;
use leeway::mdp::solve::SolverSettings;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

#[derive(Parser)]
struct Args {
    /// Mission to fly (its policy is planned first).
    #[arg(long, default_value = "benches/fixtures/long-hills.toml")]
    mission: PathBuf,
    #[arg(long, default_value = "I")]
    start: String,
    /// The SITL's speed-up over real time.
    #[arg(long, default_value_t = 10.0)]
    speedup: f64,
    /// The SITL stops after this much vehicle time, s.
    #[arg(long, default_value_t = 900.0)]
    max_time: f64,
    /// Busy threads to spin during the flight.
    #[arg(long, default_value_t = 0)]
    stress: usize,
    /// Where the policy, the tlogs and the logs go (default: a temporary directory).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Gap threshold, ms (vehicle clock, and wall clock × speed-up).
    #[arg(long, default_value_t = 150.0)]
    gap_ms: f64,
    /// Stop this process (`sitl` or `daemon`) with SIGSTOP for --stall-ms every
    /// --stall-every seconds of wall time: a descheduled process, on demand.
    #[arg(long)]
    stall: Option<String>,
    #[arg(long, default_value_t = 150)]
    stall_ms: u64,
    #[arg(long, default_value_t = 5.0)]
    stall_every: f64,
    /// The SITL's cap on catching up after a stall, s of vehicle time (its --max-lag).
    #[arg(long)]
    max_lag: Option<f64>,
    /// Run the SITL and the daemon with real-time priority (`chrt -f PRIO`, SCHED_FIFO; needs
    /// root or CAP_SYS_NICE): what a companion computer should do, and the test of whether
    /// gaps come from the OS scheduler.
    #[arg(long)]
    chrt: Option<u8>,
    /// Send the daemon a new destination every this many seconds of wall time
    /// (`MAV_CMD_DO_REPOSITION` in `MAV_FRAME_LOCAL_NED`, alternately one cell east of the
    /// mission's and the mission's own): the setpoint cadence while it replans (a replan must not
    /// stall the control loop).
    #[arg(long)]
    replan_every: Option<f64>,
    /// Use these binaries instead of the ones beside this example.
    #[arg(long)]
    sitl: Option<PathBuf>,
    #[arg(long)]
    leeway: Option<PathBuf>,
}

/// The daemon's ground port from its JSON start-up line (`"local_gcs":"127.0.0.1:PORT"`).
fn local_gcs_port(line: &str) -> Option<u16> {
    let rest = &line[line.find("\"local_gcs\":\"")? + 13..];
    let addr = &rest[..rest.find('"')?];
    addr.rsplit(':').next()?.parse().ok()
}

/// A ground station's `MAV_CMD_DO_REPOSITION` to the daemon: local `to`, m.
fn reposition(to: [f64; 2]) -> Vec<u8> {
    use leeway::link::dialect::*;
    let h = leeway::link::MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let m = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: (to[0] * 1e4).round() as i32,
        y: (to[1] * 1e4).round() as i32,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    leeway::link::frame::encode(h, &m, None)
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .split_whitespace()
        .take(3)
        .collect::<Vec<_>>()
        .join(" ")
}

/// CPU seconds (utime + stime) and VmHWM (kB) of a live process.
fn sample(pid: u32, ticks: f64) -> Option<(f64, u64)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let f: Vec<&str> = stat.rsplit(')').next()?.split_whitespace().collect();
    let t = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok());
    let cpu = (t(11)? + t(12)?) / ticks;
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let hwm = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some((cpu, hwm))
}

/// Per thread of a live process: (name, seconds on a CPU, seconds runnable but waiting for
/// one), from /proc/PID/task/TID/schedstat. Waiting is the OS scheduler's doing: a thread
/// that waits there cannot answer telemetry, whatever the code does.
fn run_queue_waits(pid: u32) -> Vec<(String, f64, f64)> {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for t in tasks.flatten() {
        let p = t.path();
        let name = std::fs::read_to_string(p.join("comm")).unwrap_or_default();
        let st = std::fs::read_to_string(p.join("schedstat")).unwrap_or_default();
        let f: Vec<f64> = st
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        if f.len() >= 2 {
            out.push((name.trim().to_string(), f[0] / 1e9, f[1] / 1e9));
        }
    }
    out
}

fn clock_ticks() -> f64 {
    Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(100.0)
}

fn sigterm_and_wait(child: &mut Child, name: &str) {
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(15) {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    eprintln!("{name} did not stop on SIGTERM; killing it");
    let _ = child.kill();
    let _ = child.wait();
}

/// Forward a child's output lines to `tx` (and to `file`), on a thread of its own.
fn drain(r: impl std::io::Read + Send + 'static, file: PathBuf, tx: mpsc::Sender<String>) {
    std::thread::spawn(move || {
        use std::io::Write;
        let mut out = std::fs::File::create(file).ok();
        for line in BufReader::new(r).lines().map_while(Result::ok) {
            if let Some(o) = out.as_mut() {
                let _ = writeln!(o, "{line}");
            }
            let _ = tx.send(line);
        }
    });
}

fn row(name: &str, unit: &str, d: &Dist, extra: &str) {
    println!(
        "| {name} | {unit} | {} | {:.1} | {:.1} | {:.1} | {extra} |",
        d.n, d.p50, d.p99, d.max
    );
}

fn report(c: &Cadence, a: &Args, flight_s: f64) {
    println!("| measure | unit | n | median | p99 | max | note |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    row(
        "latency in the daemon (telemetry in → setpoint out)",
        "µs",
        &c.daemon_latency_us,
        &format!("{} setpoints unmatched", c.unmatched),
    );
    row(
        "loop latency (vehicle sends telemetry → receives setpoint)",
        "µs",
        &c.loop_latency_us,
        "",
    );
    row(
        "setpoint interval, vehicle clock",
        "ms",
        &c.vehicle_interval_ms,
        &format!("{} gaps > {} ms", c.gaps.len(), a.gap_ms),
    );
    row(
        &format!("setpoint interval, daemon wall clock × {}", a.speedup),
        "ms",
        &c.wall_interval_ms,
        &format!("{} gaps > {} ms", c.wall_gaps, a.gap_ms),
    );
    println!(
        "\nflight {flight_s:.0} s of vehicle time; vehicle-clock gaps by cause: clock jump {}, daemon backlog {}, telemetry lost {}, daemon skipped {}; telemetry intervals the vehicle ran ahead on: {}",
        c.count(GapCause::VehicleClockJump),
        c.count(GapCause::DaemonBacklog),
        c.count(GapCause::TelemetryLost),
        c.count(GapCause::DaemonSkipped),
        c.vehicle_fast_intervals
    );
    let mut longest = c.gaps.clone();
    longest.sort_by_key(|g| std::cmp::Reverse(g.to_ms - g.from_ms));
    println!("the longest:");
    for g in longest.iter().take(8) {
        println!(
            "  gap {} → {} ms ({} ms): {:?}, vehicle sent its telemetry over {:.1} ms wall, longest queue {:.1} ms",
            g.from_ms,
            g.to_ms,
            g.to_ms - g.from_ms,
            g.cause,
            g.burst_wall_ms,
            g.max_queue_ms
        );
    }
}

/// The steps of a measurement in the order they must run: the binaries and the plan, the
/// SITL (its port is the daemon's link), the daemon, the flight watched to its end with the
/// load (stress, stalls, replans) applied, both stopped, their tlogs read back.
fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let (leeway, sitl) = binaries(&a)?;
    let tmp = tempfile::tempdir()?;
    let out = a.out.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    std::fs::create_dir_all(&out)?;
    let m = leeway::mission::load(&a.mission)?;
    let policy = out.join("bench.policy");
    let t = Instant::now();
    leeway::planning::plan_mission(
        &m,
        None,
        SolverSettings::new(m.rewards.epsilon),
        &policy,
        leeway::planning::Progress::Log,
    )?;
    eprintln!(
        "planned {} in {:.1} s",
        a.mission.display(),
        t.elapsed().as_secs_f64()
    );

    let load_before = loadavg();
    let (sitl_tlog, daemon_tlog) = (out.join("sitl.tlog"), out.join("daemon.tlog"));
    // `leeway fly` never overwrites a log (it would write daemon-1.tlog beside it): a run in
    // the same --out replaces the last one's on purpose.
    let _ = std::fs::remove_file(&daemon_tlog);
    let (mut sitl_child, sitl_rx, addr) = spawn_sitl(&a, &sitl, &sitl_tlog, &out)?;
    let wall0 = Instant::now();
    let (mut daemon, log_rx) = spawn_daemon(&a, &leeway, &policy, &addr, &daemon_tlog, &out)?;
    let pid = daemon.id();
    let stop = Arc::new(AtomicBool::new(false));
    let stressors = stress(a.stress, &stop);
    let w = watch(&a, &m, &mut sitl_child, &mut daemon, &log_rx, wall0, &out)?;
    let waits = run_queue_waits(pid);
    stop.store(true, Ordering::Relaxed);
    for s in stressors {
        let _ = s.join();
    }
    let load_after = loadavg();
    sigterm_and_wait(&mut daemon, "leeway fly");
    sigterm_and_wait(&mut sitl_child, "leeway-sitl");
    // The children's last words (their summaries).
    std::thread::sleep(Duration::from_millis(200));
    let sitl_summary: Vec<String> = sitl_rx.try_iter().collect();
    let daemon_tail: Vec<String> = log_rx
        .try_iter()
        .filter(|l| l.starts_with("leeway fly: stopped"))
        .collect();

    let v = cadence::link_log(&read_tlog(&std::fs::read(&sitl_tlog)?).map_err(anyhow::Error::msg)?);
    let d =
        cadence::link_log(&read_tlog(&std::fs::read(&daemon_tlog)?).map_err(anyhow::Error::msg)?);
    let c = cadence::analyse(&v, &d, a.speedup, a.gap_ms);
    let flight_s = match (d.setpoints.first(), d.setpoints.last()) {
        (Some(x), Some(y)) => f64::from(y.boot_ms - x.boot_ms) / 1000.0,
        _ => 0.0,
    };
    print_flight(&a, &w, [&load_before, &load_after]);
    for l in sitl_summary.iter().chain(&daemon_tail) {
        println!("{l}");
    }
    println!();
    report(&c, &a, flight_s);
    print_daemon_use(w.last, &waits);
    if a.out.is_some() {
        println!("logs and tlogs in {}", out.display());
    }
    Ok(())
}

/// The daemon flying `policy` over the SITL at `addr`, logging JSON and its tlog: the child
/// and its log lines.
fn spawn_daemon(
    a: &Args,
    leeway: &Path,
    policy: &Path,
    addr: &str,
    tlog: &Path,
    out: &Path,
) -> anyhow::Result<(Child, mpsc::Receiver<String>)> {
    let mut daemon = command(a.chrt, leeway)
        .arg("fly")
        .arg("--mission")
        .arg(&a.mission)
        .arg("--policy")
        .arg(policy)
        .args([
            "--fc",
            &format!("udpout:{addr}"),
            "--gcs",
            "udpin:127.0.0.1:0",
        ])
        .args(["--autostart", "--log-format", "json", "--tlog"])
        .arg(tlog)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?;
    let (log_tx, log_rx) = mpsc::channel();
    drain(
        daemon.stderr.take().expect("piped"),
        out.join("daemon.log"),
        log_tx,
    );
    Ok((daemon, log_rx))
}

/// The flight's line: the mission, the load put on it, how it ended, the load average around
/// it (`load`: before, after) and the replans.
fn print_flight(a: &Args, w: &Watched, load: [&str; 2]) {
    println!(
        "\n{} from start {} at {}× with {} busy threads, {} stalls of {} ms of {}, {}; ended: {}",
        a.mission.display(),
        a.start,
        a.speedup,
        a.stress,
        w.stalls,
        a.stall_ms,
        a.stall.as_deref().unwrap_or("nothing"),
        a.chrt
            .map_or("normal priority".to_string(), |p| format!("SCHED_FIFO {p}")),
        w.ended,
    );
    println!("load average before {}, after {}", load[0], load[1]);
    if a.replan_every.is_some() {
        println!(
            "replans: {} destinations sent, {} switched in",
            w.replans_sent,
            w.replanned.len()
        );
        for l in w.replanned.iter().take(3) {
            println!("  {l}");
        }
    }
}

/// `leeway` and `leeway-sitl`: the arguments', else the ones beside this example.
fn binaries(a: &Args) -> anyhow::Result<(PathBuf, PathBuf)> {
    let exe = std::env::current_exe()?;
    let bin_dir = exe
        .parent()
        .and_then(Path::parent)
        .ok_or_else(|| anyhow::anyhow!("no target directory above {}", exe.display()))?;
    let leeway = a.leeway.clone().unwrap_or_else(|| bin_dir.join("leeway"));
    let sitl = a
        .sitl
        .clone()
        .unwrap_or_else(|| bin_dir.join("leeway-sitl"));
    for b in [&leeway, &sitl] {
        anyhow::ensure!(
            b.exists(),
            "{} is missing: cargo build --release -p leeway --bin leeway -p leeway-sitl --bin leeway-sitl",
            b.display()
        );
    }
    Ok((leeway, sitl))
}

/// `program`'s command, under `chrt -f PRIO` when asked (`chrt` execs the program: the
/// child's pid stays the program's).
fn command(chrt: Option<u8>, program: &Path) -> Command {
    match chrt {
        Some(p) => {
            let mut c = Command::new("chrt");
            c.args(["-f", &p.to_string()]).arg(program);
            c
        }
        None => Command::new(program),
    }
}

/// The SITL listening on a free port with its tlog: the child, its stdout lines after the
/// first, and the address that first line names.
fn spawn_sitl(
    a: &Args,
    sitl: &Path,
    tlog: &Path,
    out: &Path,
) -> anyhow::Result<(Child, mpsc::Receiver<String>, String)> {
    let mut sitl_cmd = command(a.chrt, sitl);
    if let Some(l) = a.max_lag {
        sitl_cmd.args(["--max-lag", &l.to_string()]);
    }
    let mut child = sitl_cmd
        .arg("--mission")
        .arg(&a.mission)
        .args(["--start", &a.start, "--wind", "analytic:0.4"])
        .args(["--listen", "udpin:127.0.0.1:0"])
        .args(["--speedup", &a.speedup.to_string()])
        .args(["--max-time", &a.max_time.to_string()])
        .arg("--tlog")
        .arg(tlog)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(out.join("sitl.stderr"))?)
        .spawn()?;
    let (tx, rx) = mpsc::channel();
    drain(
        child.stdout.take().expect("piped"),
        out.join("sitl.stdout"),
        tx,
    );
    let first = rx.recv_timeout(Duration::from_secs(30))?;
    let addr = leeway::link::listening::listening_address(&first)
        .ok_or_else(|| anyhow::anyhow!("unexpected first line from the SITL: {first:?}"))?
        .to_string();
    Ok((child, rx, addr))
}

/// `n` busy threads spinning until `stop`.
fn stress(n: usize, stop: &Arc<AtomicBool>) -> Vec<std::thread::JoinHandle<()>> {
    (0..n)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect()
}

/// What the watch saw: the daemon's last CPU and memory sample with its wall time, why the
/// flight ended, the stalls done, the destinations sent and the replans switched in.
struct Watched {
    last: Option<((f64, u64), Duration)>,
    ended: String,
    stalls: u32,
    replans_sent: u32,
    replanned: Vec<String>,
}

/// Until the daemon leaves `flying` (goal, hold, failsafe), the SITL stops, or time is up:
/// the daemon sampled every 200 ms, the stalls and the new destinations sent when due.
fn watch(
    a: &Args,
    m: &leeway::mission::Mission,
    sitl_child: &mut Child,
    daemon: &mut Child,
    log_rx: &mpsc::Receiver<String>,
    wall0: Instant,
    out: &Path,
) -> anyhow::Result<Watched> {
    let pid = daemon.id();
    let stalled = match a.stall.as_deref() {
        None => None,
        Some("sitl") => Some(sitl_child.id()),
        Some("daemon") => Some(pid),
        Some(o) => anyhow::bail!("--stall {o}: expected sitl or daemon"),
    };
    let mut w = Watched {
        last: None,
        ended: String::from("time limit"),
        stalls: 0,
        replans_sent: 0,
        replanned: Vec::new(),
    };
    let mut next_stall = Duration::from_secs_f64(a.stall_every);
    let ticks = clock_ticks();
    let limit = Duration::from_secs_f64(a.max_time / a.speedup + 60.0);
    let replan_sock = std::net::UdpSocket::bind("127.0.0.1:0")?;
    let mut gcs_port: Option<u16> = None;
    let mut next_replan = a.replan_every.map(Duration::from_secs_f64);
    'watch: while wall0.elapsed() < limit {
        if let Some(s) = sample(pid, ticks) {
            w.last = Some((s, wall0.elapsed()));
        }
        while let Ok(line) = log_rx.try_recv() {
            if gcs_port.is_none() {
                gcs_port = local_gcs_port(&line);
            }
            if line.contains("replanned: (") {
                w.replanned.push(line.clone());
            }
            if line.contains("state change")
                && !line.contains("\"phase\":\"flying\"")
                && !line.contains("\"phase\":\"engaging")
            {
                w.ended = format!("daemon: {line}");
                break 'watch;
            }
        }
        if let Ok(Some(_)) = sitl_child.try_wait() {
            w.ended = "the SITL stopped (max time)".into();
            break;
        }
        if let Ok(Some(st)) = daemon.try_wait() {
            anyhow::bail!("the daemon exited early ({st}); see {}", out.display());
        }
        if let (Some(victim), true) = (stalled, wall0.elapsed() >= next_stall) {
            stall(victim, a.stall_ms);
            w.stalls += 1;
            next_stall += Duration::from_secs_f64(a.stall_every);
        }
        if let (Some(every), Some(due), Some(port)) = (a.replan_every, next_replan, gcs_port) {
            if wall0.elapsed() >= due {
                let east = if w.replans_sent.is_multiple_of(2) {
                    m.grid.y.width()
                } else {
                    0.0
                };
                let to = [m.destination[0], m.destination[1] + east];
                replan_sock.send_to(&reposition(to), ("127.0.0.1", port))?;
                w.replans_sent += 1;
                next_replan = Some(due + Duration::from_secs_f64(every));
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    if let Some(s) = sample(pid, ticks) {
        w.last = Some((s, wall0.elapsed()));
    }
    Ok(w)
}

/// Process `victim` stopped (SIGSTOP) for `ms`, then continued: a descheduled process.
fn stall(victim: u32, ms: u64) {
    let signal = |sig: &str| {
        let _ = Command::new("kill")
            .args([sig, &victim.to_string()])
            .status();
    };
    signal("-STOP");
    std::thread::sleep(Duration::from_millis(ms));
    signal("-CONT");
}

/// The daemon's CPU share and peak memory from its last sample, and its threads' time on a
/// CPU against their time waiting for one.
fn print_daemon_use(last: Option<((f64, u64), Duration)>, waits: &[(String, f64, f64)]) {
    if let Some(((cpu, hwm), wall)) = last {
        let w = wall.as_secs_f64();
        println!(
            "daemon process: CPU {cpu:.2} s over {w:.1} s wall = {:.1} % of one core; peak RSS (VmHWM) {:.1} MB",
            100.0 * cpu / w,
            hwm as f64 / 1024.0
        );
    }
    let threads: Vec<String> = waits
        .iter()
        .map(|(n, run, wait)| format!("{n} {run:.2} s on CPU / {wait:.2} s waiting"))
        .collect();
    println!(
        "daemon threads (on a CPU / runnable but waiting for one): {}",
        threads.join(", ")
    );
}
