//! The `leeway fly` binary itself: JSON logs, `--autostart`, a flight to the goal against the
//! in-process SITL, SIGTERM → a clean exit with the summary.

use crate::support::*;
use leeway::link::dialect::*;
use std::process::Command;
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_binary_flies_with_autostart_and_json_logs() {
    let sitl = start_sitl("I", 30.0).await;
    let fc = format!("udpout:{}", sitl.addr);
    let (mut child, rx) = spawn_fly(&[
        "--fc",
        &fc,
        "--gcs",
        "udpin:127.0.0.1:0",
        "--autostart",
        "--log-format",
        "json",
    ]);
    // The JSON start-up line names the bound ground-station address.
    let mut lines = Vec::new();
    let gcs_addr = gcs_addr_from_log(&rx, &mut lines);
    let mut gcs = Gcs::open(gcs_addr).await;
    let reached = gcs
        .until(100.0, |m| is_text(m, "goal reached") || is_text(m, "hold:"))
        .await;
    // SIGTERM: a clean stop with the summary.
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let status = wait_exit(&mut child, Duration::from_secs(20), "leeway fly (SIGTERM)");
    while let Ok(l) = rx.recv_timeout(Duration::from_secs(2)) {
        lines.push(l);
    }
    let _ = sitl.stop().await;
    assert!(reached, "{:?}", gcs.statustexts());
    assert!(
        gcs.statustexts().iter().any(|t| t == "goal reached"),
        "{:?}",
        gcs.statustexts()
    );
    assert!(status.success(), "{status}: {lines:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("leeway fly: stopped (goal reached)")),
        "{lines:?}"
    );
    // Every log line before the summary is JSON.
    let json = lines.iter().filter(|l| l.starts_with('{')).count();
    assert!(json >= 5, "{lines:?}");
    assert!(gcs
        .seen
        .iter()
        .any(|(h, m)| h.component_id == 191 && matches!(m, MavMessage::HEARTBEAT(_))));
}
