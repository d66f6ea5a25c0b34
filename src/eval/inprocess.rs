//! The in-process flights of an evaluation: each case a job for the `leeway-sitl batch`
//! workers ([`super::pool`]), which join leeway's pilot to the SITL's simulator; and the
//! truth wind sampled by a worker through the SITL's own wind code.

use super::error::EvalError;
use super::job::{FlyJob, Job, JobError, Reply, SampleJob, Sampled};
use super::matrix::Case;
use super::pool::Pool;
use super::report::FlownCase;
use super::settings::Settings;
use std::io::IsTerminal;
use std::path::PathBuf;

/// The job of a case.
pub fn fly_job(s: &Settings, c: &Case, policies: &[PathBuf]) -> FlyJob {
    FlyJob {
        id: c.id,
        mission: s.mission_path.clone(),
        policy: policies[c.wind].clone(),
        start: s.matrix.starts[c.start].clone(),
        offset_m: c.offset_m,
        truth: s.truth.clone(),
        seed: c.seed,
        turbulence: c.turbulence,
        rule: s.matrix.rules[c.rule],
        rate_source: s.rate_source,
        max_time_s: s.max_time_s,
        track_period_s: super::job::DEFAULT_TRACK_PERIOD_S,
        vehicle: s.vehicle.clone(),
        vary: s.matrix.variants[c.variant].vary.clone(),
        learn: c.learn.then(crate::wind::learning::LearnSettings::default),
        fc_profile: s.fc_profile,
        wind_report: s.wind_report,
        wind_feed_forward: s.wind_feed_forward,
        terrain_guard: s.terrain_guard,
        air_data: s.air_data,
        calibrate: s.calibrate,
    }
}

/// A progress bar of flights, drawn only when stderr is a terminal.
pub fn progress_bar(n: usize) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(n as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} flights [{elapsed_precise} < {eta}] {per_sec}",
        )
        .expect("static template"),
    );
    b
}

/// The truth wind at cruise height, sampled by a worker through the SITL's wind code, and the
/// worker's reply line. Any error here is the truth wind's (the mission loaded already): bad
/// input.
pub fn sample_truth(s: &Settings, pool: &mut Pool) -> Result<(Sampled, String), EvalError> {
    let job = Job::Sample(SampleJob {
        id: u64::MAX,
        mission: s.mission_path.clone(),
        truth: s.truth.clone(),
        height_agl_m: s.mission.vehicle.cruise_agl,
    });
    let replies = pool.run(vec![job], |_| true);
    match replies.into_iter().next().map(|a| (a.reply, a.line)) {
        Some((Reply::Sampled(w), line)) => Ok((w, line)),
        Some((Reply::Error(e), _)) => Err(match e.error() {
            JobError::Field { field, why } if field == "truth" => EvalError::Truth {
                given: s.truth.to_string(),
                why,
            },
            other => EvalError::Flight {
                id: "sample".into(),
                message: other.to_string(),
            },
        }),
        _ => Err(EvalError::Flight {
            id: "sample".into(),
            message: "the worker gave no wind sample".into(),
        }),
    }
}

/// Fly every case on the in-process workers: each flight, and the worker's reply line, in
/// case order.
pub fn fly_all(
    s: &Settings,
    pool: &mut Pool,
    cases: &[Case],
    policies: &[PathBuf],
) -> Result<Vec<(FlownCase, String)>, EvalError> {
    let jobs: Vec<Job> = cases
        .iter()
        .map(|c| Job::Fly(fly_job(s, c, policies)))
        .collect();
    let bar = progress_bar(jobs.len());
    let mut failed = None;
    let replies = pool.run(jobs, |r| {
        bar.inc(1);
        if let Reply::Error(e) = r {
            failed.get_or_insert_with(|| e.clone());
            return false;
        }
        true
    });
    bar.finish_and_clear();
    if let Some(e) = failed {
        return Err(EvalError::Flight {
            id: e.id.map_or("?".into(), |i| i.to_string()),
            message: e.to_string(),
        });
    }
    let mut flights: Vec<(FlownCase, String)> = replies
        .into_iter()
        .filter_map(|a| match a.reply {
            Reply::Flown(f) => Some((f, a.line)),
            _ => None,
        })
        .filter_map(|(flown, line)| {
            cases
                .binary_search_by_key(&flown.id, |c| c.id)
                .ok()
                .map(|k| {
                    (
                        FlownCase {
                            case: cases[k],
                            flown,
                        },
                        line,
                    )
                })
        })
        .collect();
    flights.sort_by_key(|f| f.0.case.id);
    if flights.len() != cases.len() {
        return Err(EvalError::Flight {
            id: "?".into(),
            message: format!("{} of {} flights answered", flights.len(), cases.len()),
        });
    }
    Ok(flights)
}
