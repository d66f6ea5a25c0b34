//! A plan made with the mission's `[vehicle] yaw_lag_s` (the lagged displacement model) is
//! the daemon's to fly: `leeway fly`'s start-up accepts it with that mission and refuses it
//! with the same mission without the key (the digest tells them apart), and the daemon's
//! guidance flies it to the goal on the bundled SITL (the eval worker's in-process flight,
//! the pilot that `leeway fly` runs).

#[path = "support/fly_job.rs"]
mod fly_job;

use fly_job::fly_job;
use leeway::daemon::{self, FlyConfig, RawFlyConfig, StartError};
use leeway::eval::job::Ending;
use leeway::mdp::solve::SolverSettings;
use leeway_sitl::batch::Worker;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The daemon's start-up settings for `mission` and `policy` (links on loopback; `load`
/// opens none of them).
fn fly_config(mission: &Path, policy: &Path) -> FlyConfig {
    FlyConfig::from_raw(RawFlyConfig {
        mission: Some(mission.to_path_buf()),
        policy: Some(policy.to_path_buf()),
        fc: Some("udpout:127.0.0.1:14550".into()),
        gcs: Some("udpin:127.0.0.1:0".into()),
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn a_policy_planned_with_the_yaw_lag_key_is_flown_by_the_daemon_and_reaches() {
    let dir = tempfile::tempdir().unwrap();
    let plain_path = repo().join("mission/paper-hills.toml");
    // A lag of the default SITL vehicle's order: its identified `yaw_lag_s` was 4.119 s before
    // the flight controller's yaw-loop fix and is 3.686 s on it
    // (results/identification/default.vehicle.toml); any lag of seconds exercises the key.
    let text = std::fs::read_to_string(&plain_path).unwrap().replacen(
        "cruise_agl = 5.0",
        "cruise_agl = 5.0\nyaw_lag_s = 4.119",
        1,
    );
    let mission_path = dir.path().join("paper-hills-lagged.toml");
    std::fs::write(&mission_path, text).unwrap();
    let m = leeway::mission::load(&mission_path).unwrap();
    assert_eq!(m.vehicle.yaw_lag_s, Some(4.119));
    let policy_path = dir.path().join("terrain.policy");
    leeway::planning::plan_mission(
        &m,
        Some(&"terrain:0.4".parse().unwrap()),
        SolverSettings::new(m.rewards.epsilon),
        &policy_path,
        leeway::planning::Progress::Log,
    )
    .unwrap();

    let (flown_mission, _) = daemon::load(&fly_config(&mission_path, &policy_path)).unwrap();
    assert_eq!(flown_mission.vehicle.yaw_lag_s, Some(4.119));
    match daemon::load(&fly_config(&plain_path, &policy_path)) {
        Err(StartError::Policy { .. }) => {}
        other => panic!("the paper-model mission flew a lagged policy: {other:?}"),
    }

    let job = fly_job(mission_path.clone(), policy_path.clone());
    let flown = Worker::new().fly(&job).unwrap();
    assert_eq!(flown.ending, Ending::Goal, "{flown:?}");
}
