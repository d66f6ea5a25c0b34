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

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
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
    let tmp = tempfile::tempdir()?;
    let out = a.out.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    std::fs::create_dir_all(&out)?;
    let m = leeway::mission::load(&a.mission)?;
    let policy = out.join("bench.policy");
    let t = Instant::now();
    leeway::cli::plan::plan_mission(
        &m,
        None,
        SolverSettings::new(m.rewards.epsilon),
        &policy,
        leeway::cli::plan::Progress::Log,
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
    // `chrt` execs the program: the child's pid stays the program's.
    let command = |program: &Path| match a.chrt {
        Some(p) => {
            let mut c = Command::new("chrt");
            c.args(["-f", &p.to_string()]).arg(program);
            c
        }
        None => Command::new(program),
    };
    let mut sitl_cmd = command(&sitl);
    if let Some(l) = a.max_lag {
        sitl_cmd.args(["--max-lag", &l.to_string()]);
    }
    let mut sitl_child = sitl_cmd
        .arg("--mission")
        .arg(&a.mission)
        .args(["--start", &a.start, "--wind", "analytic:0.4"])
        .args(["--listen", "udpin:127.0.0.1:0"])
        .args(["--speedup", &a.speedup.to_string()])
        .args(["--max-time", &a.max_time.to_string()])
        .arg("--tlog")
        .arg(&sitl_tlog)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(out.join("sitl.stderr"))?)
        .spawn()?;
    let (sitl_tx, sitl_rx) = mpsc::channel();
    drain(
        sitl_child.stdout.take().expect("piped"),
        out.join("sitl.stdout"),
        sitl_tx,
    );
    let first = sitl_rx.recv_timeout(Duration::from_secs(30))?;
    let addr = first
        .strip_prefix(leeway::cli::sitl_harness::SITL_LISTENING)
        .ok_or_else(|| anyhow::anyhow!("unexpected first line from the SITL: {first:?}"))?
        .trim()
        .to_string();

    let wall0 = Instant::now();
    let mut daemon = command(&leeway)
        .arg("fly")
        .arg("--mission")
        .arg(&a.mission)
        .arg("--policy")
        .arg(&policy)
        .args([
            "--fc",
            &format!("udpout:{addr}"),
            "--gcs",
            "udpin:127.0.0.1:0",
        ])
        .args(["--autostart", "--log-format", "json", "--tlog"])
        .arg(&daemon_tlog)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?;
    let pid = daemon.id();
    let (log_tx, log_rx) = mpsc::channel();
    drain(
        daemon.stderr.take().expect("piped"),
        out.join("daemon.log"),
        log_tx,
    );
    let stop = Arc::new(AtomicBool::new(false));
    let stressors: Vec<_> = (0..a.stress)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();

    // Until the daemon leaves `flying` (goal, hold, failsafe), the SITL stops, or time is up.
    let stalled = match a.stall.as_deref() {
        None => None,
        Some("sitl") => Some(sitl_child.id()),
        Some("daemon") => Some(pid),
        Some(o) => anyhow::bail!("--stall {o}: expected sitl or daemon"),
    };
    let mut stalls = 0;
    let mut next_stall = Duration::from_secs_f64(a.stall_every);
    let ticks = clock_ticks();
    let limit = Duration::from_secs_f64(a.max_time / a.speedup + 60.0);
    let mut last = None;
    let mut ended = String::from("time limit");
    let replan_sock = std::net::UdpSocket::bind("127.0.0.1:0")?;
    let mut gcs_port: Option<u16> = None;
    let mut next_replan = a.replan_every.map(Duration::from_secs_f64);
    let (mut replans_sent, mut replanned) = (0u32, Vec::<String>::new());
    'watch: while wall0.elapsed() < limit {
        if let Some(s) = sample(pid, ticks) {
            last = Some((s, wall0.elapsed()));
        }
        while let Ok(line) = log_rx.try_recv() {
            if gcs_port.is_none() {
                gcs_port = local_gcs_port(&line);
            }
            if line.contains("replanned: (") {
                replanned.push(line.clone());
            }
            if line.contains("state change")
                && !line.contains("\"phase\":\"flying\"")
                && !line.contains("\"phase\":\"engaging")
            {
                ended = format!("daemon: {line}");
                break 'watch;
            }
        }
        if let Ok(Some(_)) = sitl_child.try_wait() {
            ended = "the SITL stopped (max time)".into();
            break;
        }
        if let Ok(Some(st)) = daemon.try_wait() {
            anyhow::bail!("the daemon exited early ({st}); see {}", out.display());
        }
        if let (Some(victim), true) = (stalled, wall0.elapsed() >= next_stall) {
            let signal = |sig: &str| {
                let _ = Command::new("kill")
                    .args([sig, &victim.to_string()])
                    .status();
            };
            signal("-STOP");
            std::thread::sleep(Duration::from_millis(a.stall_ms));
            signal("-CONT");
            stalls += 1;
            next_stall += Duration::from_secs_f64(a.stall_every);
        }
        if let (Some(every), Some(due), Some(port)) = (a.replan_every, next_replan, gcs_port) {
            if wall0.elapsed() >= due {
                let east = if replans_sent % 2 == 0 {
                    m.grid.y.width()
                } else {
                    0.0
                };
                let to = [m.destination[0], m.destination[1] + east];
                replan_sock.send_to(&reposition(to), ("127.0.0.1", port))?;
                replans_sent += 1;
                next_replan = Some(due + Duration::from_secs_f64(every));
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    if let Some(s) = sample(pid, ticks) {
        last = Some((s, wall0.elapsed()));
    }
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
    println!(
        "\n{} from start {} at {}× with {} busy threads, {stalls} stalls of {} ms of {}, {}; ended: {ended}",
        a.mission.display(),
        a.start,
        a.speedup,
        a.stress,
        a.stall_ms,
        a.stall.as_deref().unwrap_or("nothing"),
        a.chrt
            .map_or("normal priority".to_string(), |p| format!("SCHED_FIFO {p}")),
    );
    println!("load average before {load_before}, after {load_after}");
    if a.replan_every.is_some() {
        println!(
            "replans: {replans_sent} destinations sent, {} switched in",
            replanned.len()
        );
        for l in replanned.iter().take(3) {
            println!("  {l}");
        }
    }
    for l in sitl_summary.iter().chain(&daemon_tail) {
        println!("{l}");
    }
    println!();
    report(&c, &a, flight_s);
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
    if a.out.is_some() {
        println!("logs and tlogs in {}", out.display());
    }
    Ok(())
}
