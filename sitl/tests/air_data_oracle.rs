//! The study's air-data oracle (`--vary 'oracle.air_data_bias=known'`): the in-process worker
//! hands the simulator's drawn bias to the calibration as known, and refuses it where there is
//! no calibration to tell.

#[path = "support/fly_job.rs"]
mod fly_job;

use fly_job::fly_job;
use leeway::eval::job::{FlyJob, JobError};
use leeway::mdp::solve::SolverSettings;
use leeway::wind::weight::AirDataUse;
use leeway_sitl::batch::Worker;
use std::path::Path;

fn job(dir: &Path, air_data: AirDataUse, vary: &[&str]) -> FlyJob {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mission = root.join("mission/paper-hills.toml");
    let policy = dir.join("terrain.policy");
    if !policy.exists() {
        let m = leeway::mission::load(&mission).unwrap();
        leeway::planning::plan_mission(
            &m,
            Some(&"terrain:0.4".parse().unwrap()),
            SolverSettings::new(m.rewards.epsilon),
            &policy,
            leeway::planning::Progress::Log,
        )
        .unwrap();
    }
    FlyJob {
        seed: 3,
        turbulence: true,
        // Two decisions: enough for the estimate to settle, short for a debug build.
        max_time_s: 40.0,
        vary: vary.iter().map(|s| s.to_string()).collect(),
        air_data,
        ..fly_job(mission, policy)
    }
}

#[test]
fn the_oracle_hands_the_drawn_bias_to_the_calibration_and_only_there() {
    let dir = tempfile::tempdir().unwrap();
    let mut w = Worker::new();
    let told = ["vehicle=realistic", "oracle.air_data_bias=known"];
    let known = w.fly(&job(dir.path(), AirDataUse::Weigh, &told)).unwrap();
    let e = known
        .air_data
        .expect("a calibrating flight reports its estimate");
    assert!(e.true_bias_mps[0].abs() > 0.01, "a bias was drawn: {e:?}");
    for i in 0..2 {
        assert!((e.bias_mps[i] - e.true_bias_mps[i]).abs() < 2e-3, "{e:?}");
        // Known at the start; the filter's slow bias walk (0.001 m/s per √s) has widened it
        // to about 0.006 m/s over the 40 s.
        assert!(e.bias_sd_mps[i] < 0.01, "{e:?}");
    }
    assert!(e.identified, "{e:?}");
    // Without it the same flight's one heading leaves the bias near its prior.
    let alone = w
        .fly(&job(dir.path(), AirDataUse::Weigh, &told[..1]))
        .unwrap();
    let a = alone.air_data.unwrap();
    assert_eq!(a.true_bias_mps, e.true_bias_mps, "the same draw");
    assert!(a.bias_sd_mps[0] > 0.1 && !a.identified, "{a:?}");

    // Nothing to tell without a calibration, and no other value than `known`.
    let mut refused = |air_data, vary: &[&str]| match w.fly(&job(dir.path(), air_data, vary)) {
        Err(JobError::Field { field, why }) => (field, why),
        other => panic!("expected a field error, got {other:?}"),
    };
    let (field, why) = refused(AirDataUse::Off, &told);
    assert_eq!(field, "vary");
    assert!(why.contains("calibrate or weigh"), "{why}");
    let (field, why) = refused(AirDataUse::Weigh, &["oracle.air_data_bias=guessed"]);
    assert_eq!(field, "vary");
    assert!(why.contains("known"), "{why}");
}
