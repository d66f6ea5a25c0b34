//! The pymavlink ground station (`tests/gcs/gcs_daemon.py`, in the venv `tests/pyenv.sh`
//! builds) on a signed ground link: both heartbeats, parameters, an unsigned command refused,
//! a signed MISSION_START, the decisions and "goal reached". Never skips: if the venv cannot
//! be built, the test fails and says why.

use crate::support::*;
use leeway::daemon::guidance::{HoldReason, Phase};
use leeway::daemon::RawFlyConfig;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn python() -> PathBuf {
    if let Ok(p) = std::env::var("LEEWAY_PYTHON") {
        return PathBuf::from(p);
    }
    let out = Command::new("bash")
        .arg(repo().join("tests/pyenv.sh"))
        .stderr(Stdio::inherit())
        .output()
        .expect("run tests/pyenv.sh");
    assert!(
        out.status.success(),
        "tests/pyenv.sh failed: {}",
        out.status
    );
    PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
}

fn run_gcs(args: Vec<String>) -> serde_json::Value {
    let mut child = Command::new(python())
        .arg(repo().join("tests/gcs/gcs_daemon.py"))
        .args(&args)
        .env("MAVLINK20", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python");
    let deadline = Instant::now() + Duration::from_secs(200);
    while child.try_wait().expect("wait python").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("gcs_daemon.py did not finish within 200 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().last().unwrap_or("");
    let v: serde_json::Value = serde_json::from_str(line).unwrap_or_else(|e| {
        panic!(
            "gcs_daemon.py: bad output ({e}): {stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert_eq!(v["ok"], serde_json::Value::Bool(true), "gcs_daemon.py: {v}");
    v
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymavlink_ground_station_on_a_signed_link() {
    let py = python();
    assert!(py.exists(), "{}", py.display());
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("key.hex");
    std::fs::write(&key, format!("{}\n", "5a".repeat(32))).unwrap();
    let sitl = start_sitl("I", 25.0).await;
    let cfg = fly_config(
        sitl.addr,
        RawFlyConfig {
            signing_key: Some(key.clone()),
            ..Default::default()
        },
    );
    let daemon = start_daemon(cfg).await;
    let port = daemon.gcs_addr.port();
    // A ground station with the WRONG key: its signed start is refused and counted.
    let mut wrong = leeway::link::LinkConfig::new(250, 190);
    wrong.signing = Some(leeway::link::Signing::new([0x33; 32], 0));
    let out: leeway::link::Address = format!("udpout:{}", daemon.gcs_addr).parse().unwrap();
    let rogue = leeway::link::UdpLink::open(&out, wrong).await.unwrap();
    rogue
        .send_to(
            daemon.gcs_addr,
            &leeway::link::messages::command_long(
                (1, 191),
                leeway::link::dialect::MavCmd::MAV_CMD_MISSION_START,
                [0.0; 7],
            ),
        )
        .await
        .unwrap();
    let v = tokio::task::spawn_blocking(move || {
        run_gcs(vec![
            "fly".into(),
            "--port".into(),
            port.to_string(),
            "--key-file".into(),
            key.to_str().unwrap().into(),
        ])
    })
    .await
    .unwrap();
    let summary = daemon.stop().await;
    let _ = sitl.stop().await;
    assert_eq!(v["vehicle_component"], 1, "{v}");
    assert_eq!(v["params"]["LW_SP_HZ"], 10.0, "{v}");
    assert_eq!(summary.phase, Phase::Hold(HoldReason::GoalReached));
    assert_eq!(
        v["decisions"].as_u64().unwrap() as usize,
        summary.decisions.len(),
        "{v}"
    );
    assert!(
        summary.gcs_stats.rx_unsigned >= 2,
        "{:?}",
        summary.gcs_stats
    );
}
