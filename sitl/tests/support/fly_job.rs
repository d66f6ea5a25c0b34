//! The fly job the worker's tests start from (`leeway_sitl::batch::Worker`, the eval's
//! in-process flight): start I of `mission` with `policy`, in analytic 0.4 m/s without
//! turbulence, the expected rule, the default vehicle on leeway's own interface, 20 minutes
//! at most. A test writes only what it changes: `FlyJob { seed: 5, ..fly_job(m, p) }`.

use leeway::eval::job::FlyJob;
use std::path::PathBuf;

pub fn fly_job(mission: PathBuf, policy: PathBuf) -> FlyJob {
    FlyJob {
        id: 1,
        mission,
        policy,
        start: "I".into(),
        offset_m: [0.0, 0.0],
        truth: "analytic:0.4".parse().unwrap(),
        seed: 0,
        turbulence: false,
        rule: leeway::pilot::decision::Rule::Expected,
        rate_source: leeway::pilot::settings::RateSource::Target,
        max_time_s: 1200.0,
        track_period_s: 1.0,
        vehicle: "default".into(),
        vary: vec![],
        learn: None,
        fc_profile: leeway::fc::FcProfile::Leeway,
        wind_report: true,
        wind_feed_forward: true,
        terrain_guard: true,
        air_data: leeway::wind::weight::AirDataUse::Off,
        calibrate: false,
    }
}
