//! Ready for the airship: the `leeway fly` binary against the in-process SITL over loopback.
//!
//! - SIGKILL mid-flight: the numbered tlog is there under its final name and pymavlink's
//!   `mavutil` reads it to within 1 s of the kill; the flight mark says engaged.
//! - The daemon restarted after that (with `--autostart`): it does not engage on its own,
//!   tells the ground station why, tells systemd READY=1 and WATCHDOG=1, and flies when
//!   a start command comes; a tlog that reaches its budget stops with a STATUSTEXT and the
//!   flight goes on; a clean stop writes the mark "stopped".
//! - An unsigned ground link off this machine, or a key others may read: refused at start.

#[allow(dead_code)]
#[path = "daemon/support.rs"]
mod support;

use leeway::daemon::flight_state::{self, Mark, HOLD_OFF_TEXT};
use leeway::link::dialect::*;
use std::os::unix::net::UnixDatagram;
use std::process::Command;
use std::time::{Duration, Instant};
use support::*;

/// What pymavlink reads from a tlog: messages, and the last one's stamp (s since the epoch).
fn mavutil_reads(tlog: &std::path::Path) -> (u64, f64) {
    let script = r#"
import json, sys
from pymavlink import mavutil
m = mavutil.mavlink_connection(sys.argv[1], dialect="common")
n, last = 0, None
while True:
    msg = m.recv_match(blocking=False)
    if msg is None:
        break
    n += 1
    last = msg._timestamp
print(json.dumps({"messages": n, "last": last}))
"#;
    let out = Command::new(python())
        .arg("-c")
        .arg(script)
        .arg(tlog)
        .env("MAVLINK20", "1")
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "mavutil: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    (
        v["messages"].as_u64().unwrap(),
        v["last"].as_f64().unwrap_or(0.0),
    )
}

fn now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

fn is_phase(m: &MavMessage, code: f32) -> bool {
    matches!(m, MavMessage::NAMED_VALUE_FLOAT(n)
        if n.name.to_str().unwrap_or("").trim_end_matches('\0') == "lw_phase" && n.value == code)
}

/// Datagrams received on `sock` until `want` is among them (at most 60 s).
fn notified(sock: &UnixDatagram, want: &str, seen: &mut Vec<String>) -> bool {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut buf = [0u8; 256];
    while Instant::now() < deadline {
        if let Ok(k) = sock.recv(&mut buf) {
            let s = String::from_utf8_lossy(&buf[..k]).into_owned();
            let hit = s == want;
            seen.push(s);
            if hit {
                return true;
            }
        }
    }
    false
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_kill_mid_flight_keeps_the_log_and_the_restarted_daemon_waits_for_a_start() {
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("logs");
    std::fs::create_dir(&logs).unwrap();
    let state = dir.path().join("flight.state");
    policy_path();
    let sitl = start_sitl("I", 5.0).await;
    let fc = format!("udpout:{}", sitl.addr);
    let logs_arg = format!("{}/", logs.display());
    let state_arg = state.display().to_string();
    let common = [
        "--fc",
        fc.as_str(),
        "--gcs",
        "udpin:127.0.0.1:0",
        "--log-format",
        "json",
        "--autostart",
        "--state-file",
        state_arg.as_str(),
    ];

    // 1. Fly, then SIGKILL in the middle of the flight.
    let mut args = common.to_vec();
    args.extend(["--tlog", logs_arg.as_str()]);
    let (mut child, rx) = spawn_fly(&args);
    let mut lines = Vec::new();
    let gcs_addr = gcs_addr_from_log(&rx, &mut lines);
    let mut gcs = Gcs::open(gcs_addr).await;
    assert!(
        gcs.until(120.0, |m| is_phase(m, 2.0)).await,
        "never flying: {:?}",
        gcs.statustexts()
    );
    // Some seconds into the flight, SIGKILL just after a frame arrived through the daemon
    // (it recorded that frame before it sent it on), so even a starved machine cannot make
    // the kill look later than the daemon's last word.
    let flying_since = Instant::now();
    loop {
        let heard = gcs.until(0.5, |_| true).await;
        if heard && flying_since.elapsed() >= Duration::from_secs(3) {
            break;
        }
        assert!(
            flying_since.elapsed() < Duration::from_secs(60),
            "the daemon fell silent"
        );
    }
    child.kill().unwrap();
    let killed_at = now_s();
    child.wait().unwrap();
    let log = logs.join("00000001.tlog");
    assert_eq!(
        std::fs::read_dir(&logs).unwrap().count(),
        1,
        "one log, under its final name"
    );
    let (messages, last) = mavutil_reads(&log);
    assert!(messages > 50, "{messages} messages");
    println!(
        "{messages} messages read by mavutil, the last {:.3} s before the kill",
        killed_at - last
    );
    assert!(
        killed_at - last < 1.0 && last <= killed_at,
        "the log ends {:.3} s before the kill",
        killed_at - last
    );
    match flight_state::read(&state).unwrap() {
        Some(Mark::Engaged { pid, .. }) => assert_eq!(pid, child.id()),
        other => panic!("the mark after the kill: {other:?}"),
    }

    // 2. Restarted (as systemd would, watchdog and all) with --autostart: it waits.
    let logs2 = dir.path().join("logs2");
    std::fs::create_dir(&logs2).unwrap();
    let config = dir.path().join("fly.toml");
    std::fs::write(
        &config,
        format!(
            "tlog = \"{}/\"\ntlog_keep_bytes = \"40K\"\n",
            logs2.display()
        ),
    )
    .unwrap();
    let notify = dir.path().join("notify");
    let sock = UnixDatagram::bind(&notify).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let notify_arg = notify.display().to_string();
    let config_arg = config.display().to_string();
    let mut args = common.to_vec();
    args.extend(["--config", config_arg.as_str()]);
    let (mut child, rx) = spawn_fly_env(
        &args,
        &[
            ("NOTIFY_SOCKET", notify_arg.as_str()),
            ("WATCHDOG_USEC", "10000000"),
        ],
    );
    let mut lines = Vec::new();
    let gcs_addr = gcs_addr_from_log(&rx, &mut lines);
    let mut notes = Vec::new();
    assert!(notified(&sock, "READY=1", &mut notes), "{notes:?}");
    assert!(notified(&sock, "WATCHDOG=1", &mut notes), "{notes:?}");
    let mut gcs = Gcs::open(gcs_addr).await;
    // Said to the ground station (again every 10 s, so a late one hears it too).
    assert!(
        gcs.until(60.0, |m| is_text(m, HOLD_OFF_TEXT)).await,
        "{:?}",
        gcs.statustexts()
    );
    // Telemetry is in (autostart would have engaged at the first): it stays idle.
    assert!(
        log_until(&rx, &mut lines, "flight controller found"),
        "{lines:?}"
    );
    gcs.until(2.0, |_| false).await;
    assert!(
        gcs.named("lw_phase").iter().all(|&(_, p)| p == 0.0),
        "engaged on its own: {:?}",
        gcs.named("lw_phase")
    );
    // A start command flies it.
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    assert!(
        gcs.until(60.0, |m| is_phase(m, 2.0)).await,
        "{:?}",
        gcs.statustexts()
    );
    // The small log budget runs out (before the start or in flight): said, and the flight
    // goes on.
    let said = |g: &Gcs| {
        g.statustexts()
            .iter()
            .any(|t| t.contains("leeway: tlog stopped"))
    };
    if !said(&gcs) {
        assert!(
            gcs.until(120.0, |m| is_text(m, "leeway: tlog stopped"))
                .await,
            "{:?}",
            gcs.statustexts()
        );
    }
    // Still deciding and publishing after the log stopped (the daemon did not stop with it).
    let decisions = gcs.named("lw_action").len();
    assert!(
        gcs.until(60.0, |m| matches!(m, MavMessage::NAMED_VALUE_FLOAT(n)
            if n.name.to_str().unwrap_or("").trim_end_matches('\0') == "lw_action"))
            .await,
        "no decision after the log stopped: {:?}",
        gcs.statustexts()
    );
    assert!(gcs.named("lw_action").len() > decisions);
    assert!(child.try_wait().unwrap().is_none(), "the daemon exited");
    println!("texts heard after the restart: {:?}", gcs.statustexts());
    // A clean stop: the mark says stopped.
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let status = wait_exit(&mut child, Duration::from_secs(30), "leeway fly");
    assert!(status.success(), "{status}");
    assert_eq!(flight_state::read(&state).unwrap(), Some(Mark::Stopped));
    let kept: Vec<_> = std::fs::read_dir(&logs2).unwrap().collect();
    assert_eq!(kept.len(), 1);
    assert!(
        std::fs::metadata(logs2.join("00000001.tlog"))
            .unwrap()
            .len()
            <= 40 << 10
    );
    let _ = sitl.stop().await;
}

/// Read the child's log lines (kept in `lines`) until one contains `text`, at most 60 s.
fn log_until(rx: &std::sync::mpsc::Receiver<String>, lines: &mut Vec<String>, text: &str) -> bool {
    if lines.iter().any(|l| l.contains(text)) {
        return true;
    }
    let deadline = Instant::now() + Duration::from_secs(60);
    while let Ok(l) = rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
        let hit = l.contains(text);
        lines.push(l);
        if hit {
            return true;
        }
    }
    false
}

/// `leeway fly` with `args` must refuse to start (exit 2) saying all of `says`.
fn refused(args: &[&str], says: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_leeway"))
        .arg("fly")
        .args([
            "--mission",
            "m.toml",
            "--policy",
            "p.policy",
            "--fc",
            "udpout:127.0.0.1:9",
        ])
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for s in says {
        assert!(err.contains(s), "{s:?} not in: {err}");
    }
}

#[test]
fn an_open_ground_link_or_a_key_others_may_read_is_refused_at_start() {
    refused(
        &["--gcs", "udpin:0.0.0.0:14551"],
        &["signing_key", "/dev/urandom", "allow_unsigned_gcs = true"],
    );
    refused(
        &["--gcs", "serial:/dev/ttyUSB0:57600"],
        &["signing_key", "allow_unsigned_gcs"],
    );
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("signing.key");
    std::fs::write(&key, "5a".repeat(32)).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).unwrap();
    let key_arg = key.display().to_string();
    refused(
        &["--gcs", "udpin:0.0.0.0:14551", "--signing-key", &key_arg],
        &["signing.key", "0644", "chmod 0600"],
    );
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
    std::fs::write(&key, "5a".repeat(31)).unwrap();
    refused(
        &["--gcs", "udpin:0.0.0.0:14551", "--signing-key", &key_arg],
        &["signing.key", "64 hex digits"],
    );
}
