//! The daemon as a MAVLink citizen against the SITL, driven by the tools themselves:
//! `tests/gcs/gcs_citizen.py` (each request as pymavlink sends it as QGroundControl or
//! MAVProxy would: the parameter push, the MAVFTP NAK, unknown and out-of-range commands, the
//! mission edges, ping and timesync, COMMAND_INT start and the vehicle's acks kept off the
//! ground link) and `tests/gcs/gcs_mavproxy.py` (MAVProxy 1.8.75 typed at: `param fetch`,
//! `param set`, `wp clear`, `long 31337`). Each exchange is bounded (seconds); never skips.

use crate::pymavlink::run_script;
use crate::support::*;
use leeway::daemon::RawFlyConfig;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymavlink_and_mavproxy_get_every_request_answered() {
    let sitl = start_sitl("I", 5.0).await;
    let daemon = start_daemon(fly_config(sitl.addr, RawFlyConfig::default())).await;
    let port = daemon.gcs_addr.port().to_string();
    // MAVProxy first: its second run loads 191's parameters from an idle daemon.
    let p = port.clone();
    let mp = tokio::task::spawn_blocking(move || {
        run_script("gcs_mavproxy.py", vec!["--port".into(), p])
    })
    .await
    .unwrap();
    eprintln!("gcs_mavproxy.py: {mp}");
    let v = tokio::task::spawn_blocking(move || {
        run_script("gcs_citizen.py", vec!["--port".into(), port])
    })
    .await
    .unwrap();
    eprintln!("gcs_citizen.py: {v}");
    let summary = daemon.stop().await;
    assert_eq!(summary.dropped.own, 0, "{}", summary.dropped);
    let _ = sitl.stop().await;
}
