//! `serve` with `shutdown_signal()` stops cleanly on SIGTERM, as under systemd. Its own test
//! binary, so the signal handler it installs touches no other test.

mod plant {
    pub use leeway_sitl::vehicle::plant::*;
}
#[path = "support/kinematic_plant.rs"]
mod kinematic_plant;

use clap::Parser;
use kinematic_plant::KinematicPlant;
use leeway_sitl::cli::{serve, settings, shutdown_signal, SitlArgs};
use std::time::Duration;

#[cfg(unix)]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_stops_the_vehicle() {
    let args = SitlArgs::try_parse_from([
        "leeway-sitl",
        "--mission",
        "unused.toml",
        "--listen",
        "udpin:127.0.0.1:0",
    ])
    .unwrap();
    let s = settings(&args).unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel();
    let shutdown = shutdown_signal(); // installs the SIGTERM handler now
    let task = tokio::spawn(serve(
        s,
        KinematicPlant::new(0.0, 0.0, 5.0, 0.0, [0.0; 3]),
        move |_| {
            let _ = tx.send(());
        },
        shutdown,
    ));
    tokio::time::timeout(Duration::from_secs(10), rx)
        .await
        .unwrap()
        .unwrap();
    let status = std::process::Command::new("kill")
        .args(["-TERM", &std::process::id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let summary = tokio::time::timeout(Duration::from_secs(10), task)
        .await
        .expect("serve stopped within 10 s of SIGTERM")
        .unwrap()
        .expect("clean stop");
    assert!(summary.sim_time_s >= 0.0);
}
