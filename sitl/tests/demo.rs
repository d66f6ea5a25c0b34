//! `leeway demo`'s flight for real: the `leeway-sitl` binary as a child process (its first
//! stdout line says where it listens), the daemon in this process over UDP on 127.0.0.1, and a
//! ground station watching; the paper mission's terrain policy from start I must arrive.

use leeway::harness::{fly, Flight};
use leeway::mdp::solve::SolverSettings;
use leeway::pilot::ending::Ending;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_demo_flies_start_i_to_the_destination_through_the_daemon() {
    let mission_path = repo().join("mission/paper-hills.toml");
    let m = leeway::mission::load(&mission_path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let policy_path = dir.path().join("terrain.policy");
    leeway::planning::plan_mission(
        &m,
        None,
        SolverSettings::new(m.rewards.epsilon),
        &policy_path,
        leeway::planning::Progress::Log,
    )
    .unwrap();
    let flight = Flight {
        mission_path,
        policy_path,
        start: "I".into(),
        truth: "analytic:0.4".parse().unwrap(),
        speedup: 40.0,
        max_time_s: 1200.0,
        sitl: PathBuf::from(env!("CARGO_BIN_EXE_leeway-sitl")),
    };
    let r = fly(&flight, &m).await.unwrap();
    assert!(r.reached() && !r.crashed(), "{r}");
    assert_eq!(r.ending, Some(Ending::Goal));
    assert_eq!(r.said, "goal reached");
    assert!(r.closest_m < 10.0, "{r}");
    assert!(r.min_agl_m > 3.0, "{r}");
    assert!(r.decisions >= 10, "{r}");
    assert!(r.flight_time_s > 200.0 && r.flight_time_s < 600.0, "{r}");
    // The track starts at start I and enters the goal cell (the ground station's last
    // position report may come a moment after, when the hull has drifted on).
    let first = r.track[0];
    assert!(
        (first[0] - 95.0).abs() < 1.0 && (first[1] - 5.0).abs() < 1.0,
        "{first:?}"
    );
    let goal = (Some(m.goal_cell().0), Some(m.goal_cell().1));
    assert!(r
        .track
        .iter()
        .any(|p| (m.grid.x.index_of(p[0]), m.grid.y.index_of(p[1])) == goal));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_missing_sitl_binary_is_a_clear_error() {
    let m = leeway::mission::load(&repo().join("mission/paper-hills.toml")).unwrap();
    let flight = Flight {
        mission_path: repo().join("mission/paper-hills.toml"),
        policy_path: repo().join("no.policy"),
        start: "I".into(),
        truth: "analytic:0.4".parse().unwrap(),
        speedup: 40.0,
        max_time_s: 10.0,
        sitl: repo().join("no-such-leeway-sitl"),
    };
    let e = fly(&flight, &m).await.unwrap_err().to_string();
    assert!(
        e.contains("cannot start the SITL") && e.contains("cargo build"),
        "{e}"
    );
}
