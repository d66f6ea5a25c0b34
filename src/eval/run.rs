//! An evaluation from its checked [`Settings`] to its files: plan each planning wind, start
//! the workers, fly every case (in-process, [`super::inprocess`], or over UDP,
//! [`super::udp`]), and write the table, the flights and the figures ([`super::output`]); with
//! a shard, fly only the shard and write its directory ([`super::shard_dir`]).

use super::error::EvalError;
use super::fingerprint;
use super::inprocess::{self, progress_bar, sample_truth};
use super::output;
use super::pool::Pool;
use super::report::{EvalReport, FlownCase};
use super::settings::{Settings, Via};
use super::shard::{CommandLine, Shard};
use super::shard_dir;
use super::udp;
use crate::mdp::solve::SolverSettings;
use std::path::PathBuf;
use std::time::Instant;

/// Plan each planning wind (or reuse a policy in `DIR/policies` whose digest and wind match).
fn plan_all(s: &Settings) -> Result<Vec<PathBuf>, EvalError> {
    let dir = s.out.join("policies");
    std::fs::create_dir_all(&dir).map_err(|source| EvalError::Io {
        what: "creating",
        path: dir.clone(),
        source,
    })?;
    let mut paths = Vec::new();
    for w in &s.matrix.winds {
        let path = dir.join(format!("{}.policy", w.slug()));
        if crate::planning::cached(&path, &s.mission, w).is_some() {
            tracing::info!(wind = %w, path = %path.display(), "using the cached policy");
        } else {
            tracing::info!(wind = %w, "planning");
            crate::planning::plan_wind(
                &s.mission,
                w,
                SolverSettings::new(s.mission.rewards.epsilon),
                &path,
                crate::planning::Progress::Auto,
            )
            .map_err(|source| EvalError::Plan {
                wind: w.to_string(),
                source,
            })?;
        }
        paths.push(path);
    }
    Ok(paths)
}

/// Run an evaluation: plan, fly, write the table, the per-flight files, the plots and
/// `command.txt` (holding `line`). With a shard, fly the shard and write its directory.
pub fn run(s: Settings, line: &CommandLine) -> Result<EvalReport, EvalError> {
    if let Some(shard) = s.shard {
        return run_shard(s, shard, line);
    }
    std::fs::create_dir_all(&s.out).map_err(|source| EvalError::Io {
        what: "creating",
        path: s.out.clone(),
        source,
    })?;
    let cases = s.matrix.cases();
    // The workers first (one is enough to sample the truth wind for UDP flights), and the
    // truth wind loaded: a missing worker or a bad wind file fails before minutes of planning.
    let workers = match s.via {
        Via::Inprocess => s.jobs.min(cases.len()).max(1),
        Via::Udp => 1,
    };
    let mut pool = Pool::start(&s.sitl, workers)?;
    let (truth_wind, _) = sample_truth(&s, &mut pool)?;
    let policies = plan_all(&s)?;
    let t0 = Instant::now();
    let flights = match s.via {
        Via::Inprocess => inprocess::fly_all(&s, &mut pool, &cases, &policies)?
            .into_iter()
            .map(|(f, _)| f)
            .collect(),
        Via::Udp => {
            drop(pool);
            let bar = progress_bar(cases.len());
            let f = udp::fly_all(&s, &cases, &policies, &bar)?;
            bar.finish_and_clear();
            f
        }
    };
    let fly_wall_s = t0.elapsed().as_secs_f64();
    let mut report = EvalReport {
        rows: Vec::new(),
        flights,
        fly_wall_s,
        workers,
        files: Vec::new(),
    };
    let timing = output::timing_line(&report);
    output::write_all(&s, &truth_wind, &line.shell(), &timing, &mut report)?;
    Ok(report)
}

/// The fingerprint of what `s`'s flights read besides the policies and binaries: the
/// mission, the truth field, the vehicle files ([`fingerprint::inputs`]).
pub fn input_fingerprint(s: &Settings) -> Result<fingerprint::Fingerprint, EvalError> {
    let vehicles = std::iter::once(s.vehicle.as_str()).chain(
        s.matrix
            .variants
            .iter()
            .flat_map(|v| &v.vary)
            .filter_map(|o| o.trim().strip_prefix("vehicle="))
            .map(str::trim),
    );
    Ok(fingerprint::inputs(
        &s.mission_path,
        &s.mission.canonical_digest(),
        s.truth.field_path(),
        vehicles,
    )?)
}

/// Fly shard `shard` of `s`'s matrix and write its directory at `s.out` ([`super::shard_dir`]):
/// planned, flown and written in a staging directory that is renamed into place at the end.
fn run_shard(mut s: Settings, shard: Shard, line: &CommandLine) -> Result<EvalReport, EvalError> {
    let staging = shard_dir::stage(&s.out)?;
    s.out = staging.path().to_path_buf();
    let cases = shard.select(&s.matrix.cases());
    let workers = s.jobs.min(cases.len()).max(1);
    let mut pool = Pool::start(&s.sitl, workers)?;
    let (_, truth_line) = sample_truth(&s, &mut pool)?;
    let policies = plan_all(&s)?;
    let t0 = Instant::now();
    let flown = inprocess::fly_all(&s, &mut pool, &cases, &policies)?;
    let fly_wall_s = t0.elapsed().as_secs_f64();
    drop(pool);
    let mut print = input_fingerprint(&s)?;
    print.append(&mut fingerprint::policies(&policies)?);
    print.append(&mut fingerprint::binaries(&s.sitl)?);
    let (flights, lines): (Vec<FlownCase>, Vec<String>) = flown.into_iter().unzip();
    let manifest = super::shard::Manifest {
        format: super::shard::FORMAT.into(),
        shard,
        command: line.normalized(),
        fingerprint: print,
        flights: flights.iter().map(|f| f.case.id).collect(),
        fly_wall_s,
        workers,
    };
    let dir = shard_dir::finish(staging, &manifest, &lines, &truth_line, &line.shell())?;
    Ok(EvalReport {
        flights,
        rows: Vec::new(),
        fly_wall_s,
        workers,
        files: [shard_dir::MANIFEST, shard_dir::FLIGHTS, shard_dir::TRUTH]
            .iter()
            .map(|f| dir.join(f))
            .collect(),
    })
}
