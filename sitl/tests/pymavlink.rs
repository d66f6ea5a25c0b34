//! The SITL vehicle against a real pymavlink ground station (`tests/gcs/gcs_check.py`, in the
//! venv `tests/pyenv.sh` builds), over UDP on 127.0.0.1 with port 0, with the
//! bundled 6-DOF airship at start I of the paper mission. Also: signing interoperates with
//! pymavlink, and pymavlink reads our `.tlog`.
//! These tests never skip: if the venv cannot be built, they fail and show why.

#[path = "../../tests/support/pymavlink.rs"]
mod pymavlink_venv;

use clap::Parser;
use leeway_sitl::cli::{serve, settings, simulator, SitlArgs};
use leeway_sitl::vehicle::RunSummary;
use pymavlink_venv::{python, run_gcs_script};
use std::path::{Path, PathBuf};
use std::time::Duration;
use tokio::sync::oneshot;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

struct Sitl {
    port: u16,
    stop: oneshot::Sender<()>,
    task: tokio::task::JoinHandle<RunSummary>,
}

async fn start_sitl(extra: &[&str]) -> Sitl {
    let mission = repo().join("mission/paper-hills.toml");
    let mut argv = vec![
        "leeway-sitl",
        "--mission",
        mission.to_str().unwrap(),
        "--start",
        "I",
        "--wind",
        "uniform:0.4",
        "--listen",
        "udpin:127.0.0.1:0",
        "--speedup",
        "20",
    ];
    argv.extend_from_slice(extra);
    let args = SitlArgs::try_parse_from(argv).unwrap();
    let s = settings(&args).unwrap();
    let plant = simulator(&args).unwrap();
    let (port_tx, port_rx) = oneshot::channel();
    let (stop, stop_rx) = oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        serve(
            s,
            plant,
            move |a| {
                let _ = port_tx.send(a.port());
            },
            async {
                let _ = stop_rx.await;
            },
        )
        .await
        .expect("serve")
    });
    let port = tokio::time::timeout(Duration::from_secs(10), port_rx)
        .await
        .unwrap()
        .unwrap();
    Sitl { port, stop, task }
}

async fn stop(s: Sitl) -> RunSummary {
    s.stop.send(()).unwrap();
    tokio::time::timeout(Duration::from_secs(10), s.task)
        .await
        .expect("sitl stops")
        .unwrap()
}

async fn gcs_async(args: Vec<String>) -> serde_json::Value {
    tokio::task::spawn_blocking(move || {
        run_gcs_script("gcs_check.py", &args, Duration::from_secs(180))
    })
    .await
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymavlink_flies_the_vehicle_and_reads_its_tlog() {
    python();
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("run.tlog");
    let csv = dir.path().join("run.csv");
    let sitl = start_sitl(&[
        "--tlog",
        tlog.to_str().unwrap(),
        "--log",
        csv.to_str().unwrap(),
    ])
    .await;
    // A turn the hull can make (0.03 rad/s, below the paper's 3 °/s), 5 m above the ground
    // at start I, measured after the hull's lag.
    let v = gcs_async(
        [
            "vehicle",
            "--port",
            &sitl.port.to_string(),
            "--turn-rate",
            "0.03",
            "--z",
            "-10.85",
            "--settle",
            "15",
            "--window",
            "20",
            "--tolerance",
            "0.004",
        ]
        .map(String::from)
        .to_vec(),
    )
    .await;
    assert_eq!(v["mode_name"], "LOITER", "{v}");
    assert_eq!(v["guided_mode_name"], "VELOCITY", "{v}");
    assert!(
        (v["turn_rate"].as_f64().unwrap() - 0.03).abs() < 0.004,
        "{v}"
    );
    // The plant's wind is 0.4 m/s towards north: it comes from the south.
    assert!(
        (v["wind_from_deg"].as_f64().unwrap() - 180.0).abs() < 0.01,
        "{v}"
    );
    let summary = stop(sitl).await;
    assert!(summary.link.rx_bad >= 2, "garbage counted: {summary:?}");
    assert_eq!(summary.autopilot.setpoints_refused, 1, "{summary:?}");
    assert!(summary.autopilot.commands_unsupported >= 2, "{summary:?}");

    let t = gcs_async(vec![
        "tlog".into(),
        "--path".into(),
        tlog.to_str().unwrap().into(),
    ])
    .await;
    let counts = &t["counts"];
    assert!(counts["ATTITUDE"].as_u64().unwrap() > 10, "{t}");
    assert!(counts["COMMAND_LONG"].as_u64().unwrap() >= 5, "{t}");
    assert!(
        counts["SET_POSITION_TARGET_LOCAL_NED"].as_u64().unwrap() >= 2,
        "{t}"
    );
    // Timestamps are wall-clock epoch seconds, in order.
    let (a, b) = (
        t["first_timestamp"].as_f64().unwrap(),
        t["last_timestamp"].as_f64().unwrap(),
    );
    assert!(a > 1.6e9 && b >= a, "{t}");

    let log = std::fs::read_to_string(&csv).unwrap();
    let mut lines = log.lines();
    assert!(lines.next().unwrap().starts_with(leeway_sitl::log::HEADER));
    assert!(lines.count() > 50);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn signing_interoperates_with_pymavlink() {
    python();
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("key.hex");
    std::fs::write(&key, format!("{}\n", "5a".repeat(32))).unwrap();
    let sitl = start_sitl(&["--signing-key-file", key.to_str().unwrap()]).await;
    let v = gcs_async(
        [
            "vehicle",
            "--port",
            &sitl.port.to_string(),
            "--key-file",
            key.to_str().unwrap(),
            "--turn-rate",
            "0.03",
            "--z",
            "-10.85",
            "--settle",
            "15",
            "--window",
            "20",
            "--tolerance",
            "0.004",
        ]
        .map(String::from)
        .to_vec(),
    )
    .await;
    assert_eq!(v["signed"], true, "{v}");
    gcs_async(vec![
        "unsigned-ignored".into(),
        "--port".into(),
        sitl.port.to_string(),
    ])
    .await;
    let summary = stop(sitl).await;
    assert!(summary.link.rx_unsigned >= 1, "{summary:?}");
}
