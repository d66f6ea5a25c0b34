//! Measure the companion daemon over a whole simulated flight: the bundled 6-DOF SITL and
//! the daemon in one process on 127.0.0.1, with a recording relay on the flight-controller
//! link. Prints
//! - latency: wall time from a telemetry datagram's arrival to its setpoint's hand-off to the
//!   send queue (telemetry in → setpoint out), percentiles;
//! - setpoint interval jitter: on the vehicle clock (`time_boot_ms` stamps) and on the wire
//!   (relay arrival times × speed-up, i.e. in vehicle seconds), against the 100 ms period;
//! - CPU time and peak RSS of the whole process (SITL included: an upper bound for the daemon).
//!
//! `cargo run --release --example fly_measure -- [START] [SPEEDUP] [MAX_SIM_S]`
//! (defaults I, 10, 600). It plans the paper mission's terrain policy first (≈1 s).

use clap::Parser;
use leeway::daemon::{self, FlyConfig, RawFlyConfig};
use leeway::link::dialect::MavMessage;
use leeway::link::frame::parse_datagram;
use leeway::link::Content;
use leeway::mdp::solve::SolverSettings;
use leeway_sitl::cli::{serve, settings, simulator, SitlArgs};
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn proc_status(key: &str) -> String {
    std::fs::read_to_string("/proc/self/status")
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with(key))
        .unwrap_or("")
        .to_string()
}

fn cpu_s() -> f64 {
    // utime + stime, fields 14 and 15 of /proc/self/stat, in clock ticks (100 Hz on Linux).
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let t = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (t(11) + t(12)) / 100.0
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let start = args.get(1).cloned().unwrap_or_else(|| "I".into());
    let speedup: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let max_sim: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(600.0);
    let dir = tempfile::tempdir().unwrap();
    let mission_path = std::path::PathBuf::from("mission/paper-hills.toml");
    let m = leeway::mission::load(&mission_path).unwrap();
    let policy_path = dir.path().join("terrain.policy");
    leeway::cli::plan::plan_mission(
        &m,
        Some(&"terrain:0.4".parse().unwrap()),
        SolverSettings::new(m.rewards.epsilon),
        &policy_path,
        leeway::cli::plan::Progress::Log,
    )
    .unwrap();
    // SITL.
    let speed = speedup.to_string();
    let max = max_sim.to_string();
    let sargs = SitlArgs::try_parse_from([
        "leeway-sitl",
        "--mission",
        mission_path.to_str().unwrap(),
        "--start",
        &start,
        "--wind",
        "analytic:0.4",
        "--listen",
        "udpin:127.0.0.1:0",
        "--speedup",
        &speed,
        "--max-time",
        &max,
    ])
    .unwrap();
    let (addr_tx, addr_rx) = tokio::sync::oneshot::channel();
    let (sitl_stop, sitl_stop_rx) = tokio::sync::oneshot::channel::<()>();
    let s = settings(&sargs).unwrap();
    let plant = simulator(&sargs).unwrap();
    let sitl = tokio::spawn(async move {
        serve(
            s,
            plant,
            move |a| {
                let _ = addr_tx.send(a);
            },
            async {
                let _ = sitl_stop_rx.await;
            },
        )
        .await
    });
    let sitl_addr: SocketAddr = addr_rx.await.unwrap();
    // Relay recording the daemon's setpoints (wall arrival, time_boot_ms).
    let front = Arc::new(UdpSocket::bind("127.0.0.1:0").await.unwrap());
    let back = Arc::new(UdpSocket::bind("127.0.0.1:0").await.unwrap());
    let front_addr = front.local_addr().unwrap();
    let record: Arc<Mutex<Vec<(Instant, u32)>>> = Arc::default();
    {
        let (f, b, rec) = (front.clone(), back.clone(), record.clone());
        tokio::spawn(async move {
            let (mut fb, mut bb) = (vec![0u8; 65536], vec![0u8; 65536]);
            let mut daemon = None;
            loop {
                tokio::select! {
                    Ok((n, from)) = f.recv_from(&mut fb) => {
                        let at = Instant::now();
                        daemon = Some(from);
                        for fr in parse_datagram(&fb[..n], None).0 {
                            if let Content::Message(MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp)) = fr.content {
                                rec.lock().unwrap().push((at, sp.time_boot_ms));
                            }
                        }
                        let _ = b.send_to(&fb[..n], sitl_addr).await;
                    }
                    Ok((n, _)) = b.recv_from(&mut bb) => {
                        if let Some(d) = daemon {
                            let _ = f.send_to(&bb[..n], d).await;
                        }
                    }
                }
            }
        });
    }
    let config: FlyConfig = FlyConfig::from_raw(RawFlyConfig {
        mission: Some(mission_path.clone()),
        policy: Some(policy_path.clone()),
        fc: Some(format!("udpout:{front_addr}")),
        gcs: Some("udpin:127.0.0.1:0".into()),
        autostart: Some(true),
        ..Default::default()
    })
    .unwrap();
    let (mission, policy) = daemon::load(&config).unwrap();
    let (fc, gcs) = daemon::open_links(&config).await.unwrap();
    let cpu0 = cpu_s();
    let wall0 = Instant::now();
    // Stop when the daemon holds (goal or otherwise) or the SITL's max time passes.
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let rec2 = record.clone();
    let limit = Duration::from_secs_f64(max_sim / speedup + 30.0);
    tokio::spawn(async move {
        // No setpoint for 3 s of wall time after the first ones: the flight has ended.
        let t0 = Instant::now();
        loop {
            tokio::time::sleep(Duration::from_millis(200)).await;
            let last = rec2.lock().unwrap().last().map(|r| r.0);
            let quiet = last.is_some_and(|l| l.elapsed() > Duration::from_secs(3));
            if quiet || t0.elapsed() > limit {
                let _ = stop_tx.send(());
                return;
            }
        }
    });
    let summary = daemon::run(&mission, &policy, &config, fc, gcs, async {
        let _ = stop_rx.await;
    })
    .await
    .unwrap();
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = cpu_s() - cpu0;
    let _ = sitl_stop.send(());
    let sitl_summary = sitl.await.unwrap().unwrap();

    let mut lat = summary.setpoint_latency_us.clone();
    if let Some((i, v)) = lat.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) {
        println!(
            "worst latency {v:.0} µs at setpoint {i} of {} (vehicle t = {} ms)",
            lat.len(),
            summary.setpoint_stamps_ms.get(i).copied().unwrap_or(0)
        );
    }
    let rec = record.lock().unwrap().clone();
    let mut stamp_iv: Vec<f64> = rec
        .windows(2)
        .map(|w| f64::from(w[1].1.wrapping_sub(w[0].1)))
        .collect();
    let mut wire_iv: Vec<f64> = rec
        .windows(2)
        .filter(|w| w[1].1.wrapping_sub(w[0].1) == 100)
        .map(|w| (w[1].0 - w[0].0).as_secs_f64() * 1000.0 * speedup)
        .collect();
    let mut wire_dev: Vec<f64> = wire_iv.iter().map(|v| (v - 100.0).abs()).collect();
    println!(
        "start {start}, speed-up {speedup}: {:.0} s simulated in {wall:.1} s wall; ended {}; {} decisions, {} setpoints ({} on the wire), {} dropped",
        sitl_summary.sim_time_s,
        summary.phase,
        summary.decisions.len(),
        summary.setpoints_sent,
        rec.len(),
        summary.dropped
    );
    println!(
        "latency telemetry in -> setpoint out (µs): p50 {:.0}, p99 {:.0}, max {:.0}",
        percentile(&mut lat, 0.5),
        percentile(&mut lat, 0.99),
        percentile(&mut lat, 1.0)
    );
    println!(
        "setpoint interval, vehicle stamps (ms): min {:.0}, p50 {:.0}, max {:.0}",
        percentile(&mut stamp_iv, 0.0),
        percentile(&mut stamp_iv, 0.5),
        percentile(&mut stamp_iv, 1.0)
    );
    println!(
        "setpoint interval on the wire x speed-up (vehicle ms): p50 {:.1}, |dev| p50 {:.1}, p99 {:.1}, max {:.1}",
        percentile(&mut wire_iv, 0.5),
        percentile(&mut wire_dev, 0.5),
        percentile(&mut wire_dev, 0.99),
        percentile(&mut wire_dev, 1.0)
    );
    println!(
        "process (SITL + daemon): CPU {cpu:.2} s over {wall:.1} s wall ({:.0} %), {}",
        100.0 * cpu / wall,
        proc_status("VmHWM")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    );
}
