//! `leeway eval --via udp`: each flight through the real stack, the `leeway fly` daemon in this
//! process and a `leeway-sitl` child over loopback MAVLink, watched by a ground station
//! ([`crate::harness::fly_against_with`]). The SITL runs in lockstep (it advances 0.1 s of
//! simulated time per message from the daemon), so the flight does not depend on how busy the
//! machine is; flights run one at a time.

use super::error::EvalError;
use super::job::{Ending, Flown, TrackPoint, DEFAULT_TRACK_PERIOD_S};
use super::matrix::Case;
use super::report::FlownCase;
use super::settings::Settings;
use crate::daemon::RawFlyConfig;
use crate::fc::FcProfile;
use crate::harness::{self, Flight, HarnessError, Report};
use std::path::PathBuf;

/// Give up on one UDP flight after this much wall time.
pub const UDP_FLIGHT_WALL_LIMIT: std::time::Duration = std::time::Duration::from_secs(120);

/// The `leeway-sitl` arguments of a case.
pub fn sitl_args(s: &Settings, c: &Case) -> Vec<String> {
    let mut a: Vec<String> = vec![
        "--mission".into(),
        s.mission_path.display().to_string(),
        "--start".into(),
        s.matrix.starts[c.start].clone(),
        "--wind".into(),
        s.truth.to_string(),
        "--listen".into(),
        "udpin:127.0.0.1:0".into(),
        "--lockstep".into(),
        "--seed".into(),
        c.seed.to_string(),
        "--max-time".into(),
        (s.max_time_s + 60.0).to_string(),
    ];
    if c.offset_m != [0.0, 0.0] {
        a.push("--start-offset".into());
        a.push(format!("{},{}", c.offset_m[0], c.offset_m[1]));
    }
    if c.turbulence {
        a.push("--turbulence".into());
    }
    if s.fc_profile != FcProfile::Leeway {
        a.push("--fc-profile".into());
        a.push(s.fc_profile.to_string());
    }
    if !s.wind_report {
        a.push("--no-wind-report".into());
    }
    a
}

/// The contract's view of what the ground station saw. Times count from the first position
/// report. `decisions` is the number the station received, a lower bound: the daemon drops
/// messages to a ground station that falls behind rather than stall the flight.
pub fn flown(id: u64, r: &Report, destination: [f64; 2]) -> Result<Flown, String> {
    let did_not_fly = || Err(format!("the UDP flight did not fly: {}", r.said));
    let ending = match r.ending {
        // The wall-clock bound, or the daemon's failsafe.
        None => return did_not_fly(),
        Some(e @ (Ending::Goal | Ending::Crash | Ending::TimeLimit)) => e,
        Some(_) if r.track.is_empty() => return did_not_fly(),
        // The terrain hold, or another hold, a pilot's takeover, a refused arm: the flight
        // stopped short of the goal.
        Some(e) => e,
    };
    // Times from the launch, as an in-process flight counts them (the time on the mast
    // while the daemon checks the vehicle is not flight).
    let t0 = r.launch_time_s;
    let mut closest = (f64::INFINITY, 0.0);
    let mut track: Vec<TrackPoint> = Vec::new();
    let mut next = f64::NEG_INFINITY;
    for (k, p) in r.track.iter().enumerate() {
        let t = r.track_time_s[k] - t0;
        if t < 0.0 && k + 1 < r.track.len() {
            continue;
        }
        let t = t.max(0.0);
        let d = (p[0] - destination[0]).hypot(p[1] - destination[1]);
        if d < closest.0 {
            closest = (d, t);
        }
        if t >= next - 1e-9 || k + 1 == r.track.len() {
            track.push([t, p[0], p[1], r.track_agl_m[k]]);
            next = t + DEFAULT_TRACK_PERIOD_S;
        }
    }
    Ok(Flown {
        id,
        ending,
        time_s: r.flight_time_s,
        closest_m: closest.0,
        closest_at_s: closest.1,
        min_agl_m: r.min_agl_m,
        distance_m: r.distance_m,
        decisions: r.decisions,
        start_m: r.track.first().copied().unwrap_or([f64::NAN, f64::NAN]),
        track,
        replans: Vec::new(),
        learned: None,
        air_data: None,
    })
}

/// Fly every case over UDP, one at a time.
pub fn fly_all(
    s: &Settings,
    cases: &[Case],
    policies: &[PathBuf],
    bar: &indicatif::ProgressBar,
) -> Result<Vec<FlownCase>, EvalError> {
    // One thread for the daemon's tasks (its receivers, control loop and senders): they hand
    // each other every period's telemetry and setpoint, and on one thread a hand-over is not a
    // wake-up of another thread. A lockstep period's wall time is mostly such wake-ups.
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(EvalError::Runtime)?;
    let mut out = Vec::new();
    for c in cases {
        let d = Flight {
            mission_path: s.mission_path.clone(),
            policy_path: policies[c.wind].clone(),
            start: s.matrix.starts[c.start].clone(),
            truth: s.truth.clone(),
            speedup: 1.0,
            max_time_s: s.max_time_s,
            sitl: s.sitl.clone(),
        };
        let extra = RawFlyConfig {
            rule: Some(s.matrix.rules[c.rule]),
            rate_source: Some(s.rate_source),
            fc_profile: Some(s.fc_profile),
            // In lockstep the vehicle's clock stops while the daemon is slow, so a stale
            // telemetry stream on the wall clock means a busy machine, not a lost vehicle:
            // the daemon's lockstep watchdog rule, not a longer telemetry timeout.
            lockstep_sim: Some(true),
            // The in-process eval flies the fixed plan unless `--learn` says otherwise
            // (which udp refuses): so does the daemon here.
            learn: Some(false),
            wind_feed_forward: (s.fc_profile == FcProfile::ArdupilotBlimp)
                .then_some(s.wind_feed_forward),
            terrain_guard: Some(s.terrain_guard),
            air_data: Some(s.air_data),
            calibrate: s.calibrate.then_some(true),
            ..RawFlyConfig::default()
        };
        let args = sitl_args(s, c);
        let report = runtime.block_on(async {
            let (mut child, addr) = harness::spawn_sitl(&s.sitl, &args).await?;
            let r = tokio::time::timeout(
                UDP_FLIGHT_WALL_LIMIT,
                harness::fly_against_with(&d, &s.mission, &addr, extra),
            )
            .await;
            let _ = child.start_kill();
            let _ = child.wait().await;
            Ok::<_, HarnessError>(r)
        })?;
        let report = report.map_err(|_| EvalError::Flight {
            id: c.id.to_string(),
            message: format!(
                "the UDP flight took more than {} s of wall time (a lockstep flight takes seconds)",
                UDP_FLIGHT_WALL_LIMIT.as_secs()
            ),
        })??;
        let f =
            flown(c.id, &report, s.mission.destination).map_err(|message| EvalError::Flight {
                id: c.id.to_string(),
                message,
            })?;
        out.push(FlownCase { case: *c, flown: f });
        bar.inc(1);
    }
    Ok(out)
}
