//! Stream links for real: the daemon's flight-controller link over a serial pseudo-terminal
//! (openpty, relayed to the UDP SITL) and over TCP with a drop and reconnect mid-flight, the
//! ground link over TCP, and the `leeway fly` binary on a pty stopped by SIGTERM mid-flight:
//! hold commanded and seen by the vehicle, tlog complete, exit 0.

use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::link::frame::{parse_datagram, StreamParser};
use leeway::link::{Address, Content};
use nix::pty::PtyMaster;
use std::net::SocketAddr;
use std::os::unix::fs::OpenOptionsExt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::unix::AsyncFd;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::UdpSocket;

/// Messages that crossed a relay, stamped with the wall clock.
#[derive(Default)]
struct Seen {
    to_vehicle: Vec<(Instant, MavMessage)>,
    from_vehicle: Vec<(Instant, MavMessage)>,
}

fn messages(frames: Vec<leeway::link::Frame>) -> impl Iterator<Item = MavMessage> {
    frames.into_iter().filter_map(|f| match f.content {
        Content::Message(m) => Some(m),
        _ => None,
    })
}

fn is_hold_command(m: &MavMessage) -> bool {
    matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE && c.param2 == 3.0)
}

/// A serial line made of a pseudo-terminal: the daemon opens the slave as
/// `serial:/dev/pts/N:921600`, the relay moves bytes between the master and a UDP socket
/// talking to the SITL, and parses both directions.
struct PtyRelay {
    path: String,
    seen: Arc<Mutex<Seen>>,
    /// Held open so the master never reads EIO before the daemon opens the slave.
    _slave: std::fs::File,
    task: tokio::task::JoinHandle<()>,
}

async fn write_master(fd: &AsyncFd<PtyMaster>, mut data: &[u8]) {
    while !data.is_empty() {
        let Ok(mut g) = fd.writable().await else {
            return;
        };
        match g.try_io(|m| nix::unistd::write(m.get_ref(), data).map_err(std::io::Error::from)) {
            Ok(Ok(n)) => data = &data[n..],
            Ok(Err(_)) => return,
            Err(_would_block) => continue,
        }
    }
}

impl PtyRelay {
    async fn start(sitl: SocketAddr) -> PtyRelay {
        use nix::fcntl::OFlag;
        let master =
            nix::pty::posix_openpt(OFlag::O_RDWR | OFlag::O_NOCTTY | OFlag::O_NONBLOCK).unwrap();
        nix::pty::grantpt(&master).unwrap();
        nix::pty::unlockpt(&master).unwrap();
        let path = nix::pty::ptsname_r(&master).unwrap();
        let slave = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(nix::libc::O_NOCTTY)
            .open(&path)
            .unwrap();
        let mut t = nix::sys::termios::tcgetattr(&slave).unwrap();
        nix::sys::termios::cfmakeraw(&mut t);
        nix::sys::termios::tcsetattr(&slave, nix::sys::termios::SetArg::TCSANOW, &t).unwrap();
        // SAFETY: the PtyMaster owns its descriptor and keeps it open until it is dropped,
        // which only happens with the AsyncFd.
        let master = unsafe { AsyncFd::register(master) }
            .map_err(|e| e.to_string())
            .unwrap();
        let udp = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let seen = Arc::new(Mutex::new(Seen::default()));
        let s = seen.clone();
        let task = tokio::spawn(async move {
            let mut buf = vec![0u8; 4096];
            let mut ubuf = vec![0u8; 65536];
            let mut parser = StreamParser::new();
            loop {
                tokio::select! {
                    g = master.readable() => {
                        let Ok(mut g) = g else { return };
                        match g.try_io(|m| nix::unistd::read(m.get_ref(), &mut buf).map_err(std::io::Error::from)) {
                            Ok(Ok(n)) if n > 0 => {
                                let _ = udp.send_to(&buf[..n], sitl).await;
                                let now = Instant::now();
                                let (frames, _) = parser.push(&buf[..n], None);
                                s.lock().unwrap().to_vehicle.extend(messages(frames).map(|m| (now, m)));
                            }
                            // EIO while no one holds the slave (not while we do): wait.
                            Ok(_) => tokio::time::sleep(Duration::from_millis(10)).await,
                            Err(_would_block) => {}
                        }
                    }
                    r = udp.recv_from(&mut ubuf) => {
                        let Ok((n, _)) = r else { continue };
                        write_master(&master, &ubuf[..n]).await;
                        let now = Instant::now();
                        let (frames, _) = parse_datagram(&ubuf[..n], None);
                        s.lock().unwrap().from_vehicle.extend(messages(frames).map(|m| (now, m)));
                    }
                }
            }
        });
        PtyRelay {
            path,
            seen,
            _slave: slave,
            task,
        }
    }

    fn address(&self) -> String {
        format!("serial:{}:921600", self.path)
    }

    /// Point `link` at this pty's slave, replacing any older link atomically (as udev keeps
    /// `/dev/serial/by-id/...` pointing at whatever `ttyUSBn` the adapter came back as).
    fn link_as(&self, link: &std::path::Path) {
        let tmp = link.with_extension("new");
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(&self.path, &tmp).unwrap();
        std::fs::rename(&tmp, link).unwrap();
    }
}

impl Drop for PtyRelay {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// A TCP server standing in for a flight controller's TCP port (e.g. a SITL's 5760): it
/// relays one client at a time to the UDP SITL. While `cut`, it drops the client and every
/// new one at once (the link is down, the daemon keeps reconnecting).
struct TcpRelay {
    addr: SocketAddr,
    cut: Arc<AtomicBool>,
    task: tokio::task::JoinHandle<()>,
}

impl TcpRelay {
    async fn start(sitl: SocketAddr) -> TcpRelay {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let udp = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let cut = Arc::new(AtomicBool::new(false));
        let c = cut.clone();
        let task = tokio::spawn(async move {
            let mut buf = vec![0u8; 4096];
            let mut ubuf = vec![0u8; 65536];
            loop {
                // No client: the vehicle's datagrams go nowhere (they are stale by the time
                // a client comes).
                let mut stream = tokio::select! {
                    r = listener.accept() => match r {
                        Ok((s, _)) if !c.load(Ordering::Relaxed) => s,
                        _ => continue,
                    },
                    _ = udp.recv_from(&mut ubuf) => continue,
                };
                // As a flight controller's TCP server does: without it, Nagle's algorithm
                // and the daemon's delayed ACKs hold telemetry back up to 40 ms of wall
                // time, more than a second of vehicle time at 30x, long enough for the
                // vehicle's setpoint timeout.
                let _ = stream.set_nodelay(true);
                let mut poll = tokio::time::interval(Duration::from_millis(20));
                loop {
                    tokio::select! {
                        r = stream.read(&mut buf) => match r {
                            Ok(n) if n > 0 => { let _ = udp.send_to(&buf[..n], sitl).await; }
                            _ => break,
                        },
                        r = udp.recv_from(&mut ubuf) => {
                            let Ok((n, _)) = r else { continue };
                            if stream.write_all(&ubuf[..n]).await.is_err() {
                                break;
                            }
                        }
                        _ = poll.tick() => if c.load(Ordering::Relaxed) { break },
                    }
                }
            }
        });
        TcpRelay { addr, cut, task }
    }
}

impl Drop for TcpRelay {
    fn drop(&mut self) {
        self.task.abort();
    }
}

fn is_decision(m: &MavMessage) -> bool {
    matches!(m, MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str().unwrap_or("").starts_with("lw_action"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flies_to_the_goal_over_a_serial_pseudo_terminal() {
    let sitl = start_sitl("I", 30.0).await;
    let relay = PtyRelay::start(sitl.addr).await;
    let daemon = start_daemon(fly_config(
        sitl.addr,
        RawFlyConfig {
            fc: Some(relay.address()),
            ..Default::default()
        },
    ))
    .await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    assert!(
        gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
            .await,
        "no telemetry through the pty: {:?}",
        gcs.statustexts()
    );
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    let (summary, _) = finish_at_goal(&mut gcs, daemon, sitl).await;
    assert!(!gcs.named("lw_action").is_empty());
    assert!(summary.decisions.len() >= 5, "{}", summary.decisions.len());
    let s = summary.fc_stats;
    assert_eq!((s.connects, s.drops), (1, 0), "{s:?}");
    assert!(s.rx_frames > 1000, "{s:?}");
    // Every byte on the line was a frame.
    assert_eq!(s.rx_bad, 0, "{s:?}");
    let seen = relay.seen.lock().unwrap();
    let setpoints = seen
        .to_vehicle
        .iter()
        .filter(|(_, m)| matches!(m, MavMessage::SET_POSITION_TARGET_LOCAL_NED(_)))
        .count();
    assert!(
        setpoints as u64 >= summary.setpoints_sent / 2,
        "{setpoints}"
    );
    assert!(seen.from_vehicle.iter().any(
        |(_, m)| matches!(m, MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_AIRSHIP)
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flies_over_tcp_and_recovers_from_a_dropped_connection() {
    // 20x, slower than the other flights: the link stays cut for 0.5 s of wall time plus the
    // time to notice and reconnect, all of it vehicle time drifting in hold, and on a loaded
    // machine at 30x that once drifted far enough that the resumed flight left the area.
    let sitl = start_sitl("II", 20.0).await;
    let relay = TcpRelay::start(sitl.addr).await;
    let daemon = start_daemon(fly_config(
        sitl.addr,
        RawFlyConfig {
            fc: Some(format!("tcpout:{}", relay.addr)),
            gcs: Some("tcpin:127.0.0.1:0".into()),
            telemetry_timeout: Some(1.0),
            ..Default::default()
        },
    ))
    .await;
    let to: Address = format!("tcpout:{}", daemon.gcs_addr).parse().unwrap();
    let mut gcs = Gcs::connect(&to).await;
    assert!(
        gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
            .await,
        "no telemetry over tcp: {:?}",
        gcs.statustexts()
    );
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    let mut decisions = 0;
    assert!(
        gcs.until(30.0, |m| {
            decisions += is_decision(m) as usize;
            decisions >= 2
        })
        .await
    );
    // The TCP link to the vehicle drops and stays down: failsafe.
    relay.cut.store(true, Ordering::Relaxed);
    assert!(
        gcs.until(10.0, |m| is_text(m, "failsafe")).await,
        "no failsafe: {:?}",
        gcs.statustexts()
    );
    tokio::time::sleep(Duration::from_millis(500)).await;
    relay.cut.store(false, Ordering::Relaxed);
    // The daemon reconnects on its own; telemetry returns; the ground station resumes.
    let summary = resume_and_finish_at_goal(&mut gcs, daemon, sitl).await;
    let s = summary.fc_stats;
    assert!(s.drops >= 1 && s.reconnects >= 1, "{s:?}");
    assert_eq!(s.connects, s.reconnects + 1, "{s:?}");
    // The ground station's TCP connection was served all along.
    assert_eq!(summary.gcs_stats.connects, 1, "{:?}", summary.gcs_stats);
    assert_eq!(summary.gcs_stats.drops, 0, "{:?}", summary.gcs_stats);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_serial_device_that_goes_away_is_reopened_when_it_comes_back() {
    let sitl = start_sitl("I", 30.0).await;
    let dir = tempfile::tempdir().unwrap();
    let by_id = dir.path().join("ttyFC");
    let first = PtyRelay::start(sitl.addr).await;
    first.link_as(&by_id);
    let daemon = start_daemon(fly_config(
        sitl.addr,
        RawFlyConfig {
            fc: Some(format!("serial:{}:921600", by_id.display())),
            ..Default::default()
        },
    ))
    .await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    let telemetry = |m: &MavMessage| matches!(m, MavMessage::LOCAL_POSITION_NED(_));
    assert!(gcs.until(20.0, telemetry).await, "{:?}", gcs.statustexts());
    // Unplugged: the pty disappears (the daemon reads a hang-up), then a new one appears
    // under the same name.
    drop(first);
    tokio::time::sleep(Duration::from_millis(300)).await;
    let second = PtyRelay::start(sitl.addr).await;
    second.link_as(&by_id);
    let replugged = std::time::Instant::now();
    gcs.seen.clear();
    assert!(gcs.until(20.0, telemetry).await, "{:?}", gcs.statustexts());
    let back_after = replugged.elapsed();
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    let s = summary.fc_stats;
    assert!(s.drops >= 1 && s.reconnects >= 1, "{s:?}");
    assert_eq!(s.connects, s.reconnects + 1, "{s:?}");
    assert!(
        second
            .seen
            .lock()
            .unwrap()
            .to_vehicle
            .iter()
            .any(|(_, m)| matches!(m, MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_ONBOARD_CONTROLLER)),
        "the daemon talks on the new device"
    );
    eprintln!("serial link back {back_after:?} after the device reappeared");
}

/// Wait for the child to exit, at most `secs`; kills it and panics after.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_binary_on_a_pty_holds_flushes_and_exits_on_sigterm() {
    let sitl = start_sitl("I", 30.0).await;
    let relay = PtyRelay::start(sitl.addr).await;
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("fc.tlog");
    let fc = relay.address();
    let (mut child, rx) = spawn_fly(&[
        "--fc",
        &fc,
        "--gcs",
        "udpin:127.0.0.1:0",
        "--autostart",
        "--log-format",
        "json",
        "--tlog",
        tlog.to_str().unwrap(),
    ]);
    let mut lines = Vec::new();
    let gcs_addr = gcs_addr_from_log(&rx, &mut lines);
    let mut gcs = Gcs::open(gcs_addr).await;
    // Mid-flight: after the second decision.
    let mut decisions = 0;
    let flying = gcs
        .until(60.0, |m| {
            decisions += is_decision(m) as usize;
            decisions >= 2 || is_text(m, "goal reached")
        })
        .await;
    assert!(flying && decisions >= 2, "{:?}", gcs.statustexts());
    let signalled = Instant::now();
    // SAFETY: kill(2) on our own child's pid.
    let r = unsafe { nix::libc::kill(child.id() as i32, nix::libc::SIGTERM) };
    assert_eq!(r, 0);
    let status = wait_exit(&mut child, Duration::from_secs(20), "leeway fly (SIGTERM)");
    let took = signalled.elapsed();
    eprintln!("leeway fly: SIGTERM to exit in {took:?}");
    while let Ok(l) = rx.recv_timeout(Duration::from_millis(500)) {
        lines.push(l);
    }
    // The vehicle answers the hold even though the daemon is gone (relay still listening).
    let vehicle_held = eventually_async(Duration::from_secs(10), Duration::from_millis(20), || {
        relay
            .seen
            .lock()
            .unwrap()
            .from_vehicle
            .iter()
            .any(|(t, m)| *t >= signalled && is_text(m, "mode LOITER (hold)"))
            .then_some(())
    })
    .await
    .is_some();
    let _ = sitl.stop().await;
    assert!(status.success(), "{status}: {lines:?}");
    // The bound: under 1 s. Measured: about 5 ms on a loaded 2-core machine (the daemon waits at
    // most 0.5 s for its queues, and only when a link is stuck).
    assert!(took < Duration::from_secs(1), "{took:?}");
    let hold_sent = relay
        .seen
        .lock()
        .unwrap()
        .to_vehicle
        .iter()
        .any(|(t, m)| *t >= signalled && is_hold_command(m));
    assert!(
        hold_sent,
        "no hold command on the serial line after SIGTERM"
    );
    assert!(
        vehicle_held,
        "the vehicle did not report hold after SIGTERM"
    );
    // The tlog is complete: every record parses, up to and including the hold.
    let bytes = std::fs::read(&tlog).expect("tlog written");
    let records = leeway::link::tlog::read_tlog(&bytes).expect("tlog parses to its end");
    let logged: Vec<MavMessage> = records
        .iter()
        .flat_map(|(_, f)| messages(parse_datagram(f, None).0))
        .collect();
    assert_eq!(logged.len(), records.len(), "every record is one frame");
    let hold_at = logged
        .iter()
        .rposition(is_hold_command)
        .expect("the hold command is in the tlog");
    // After the hold only what was already in flight: nothing but a few frames.
    assert!(
        logged.len() - hold_at < 50,
        "{} after the hold",
        logged.len() - hold_at
    );
    assert!(
        lines.iter().any(|l| l.contains("stopping: hold commanded")),
        "{lines:?}"
    );
    assert!(
        gcs.statustexts()
            .iter()
            .any(|t| t == "leeway: stopping, hold commanded")
            || gcs.until(2.0, |m| is_text(m, "leeway: stopping")).await,
        "{:?}",
        gcs.statustexts()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_missing_serial_device_is_named_and_refused() {
    let _slot = flight_slot().await;
    let (mut child, rx) = spawn_fly(&[
        "--fc",
        "serial:/dev/leeway-no-such-uart:921600",
        "--gcs",
        "udpin:127.0.0.1:0",
    ]);
    let status = wait_exit(&mut child, Duration::from_secs(60), "leeway fly");
    let lines: Vec<String> = rx.iter().collect();
    assert!(!status.success());
    assert!(
        lines
            .iter()
            .any(|l| l.contains("/dev/leeway-no-such-uart") && l.contains("cannot open serial")),
        "{lines:?}"
    );
}
