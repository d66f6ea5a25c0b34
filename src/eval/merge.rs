//! The process work of `leeway eval merge` (`crate::cli::eval::merge`): read the shard
//! directories, check them against each other and against the inputs as they are now, and
//! write the one-machine run's files from their flights ([`super::output`]), byte for byte.
//! Each flight comes from exactly one shard, so none is counted twice.

use super::error::EvalError;
use super::fingerprint;
use super::job::Reply;
use super::matrix::Case;
use super::report::{EvalReport, FlownCase};
use super::settings::Settings;
use super::shard::{self, fingerprint_difference, CommandLine};
use super::shard_dir;
pub use super::shard_dir::ShardDir;
use std::path::PathBuf;

/// Read every shard directory and check that they are the shards of one campaign, each once.
pub fn read_all(dirs: &[PathBuf]) -> Result<Vec<ShardDir>, EvalError> {
    let shards: Vec<ShardDir> = dirs
        .iter()
        .map(|d| shard_dir::read(d))
        .collect::<Result<_, _>>()?;
    let named: Vec<(String, shard::Manifest)> = shards
        .iter()
        .map(|s| (s.dir.display().to_string(), s.manifest.clone()))
        .collect();
    shard::check_set(&named)?;
    Ok(shards)
}

/// The inputs `s` reads (mission, wind and vehicle files) as the shards' fingerprint has them.
pub fn check_inputs(first: &ShardDir, s: &Settings) -> Result<(), EvalError> {
    let now = super::run::input_fingerprint(s)?;
    let then: fingerprint::Fingerprint = first
        .manifest
        .fingerprint
        .iter()
        .filter(|(k, _)| now.contains_key(*k))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    if let Some(why) = fingerprint_difference(&then, &now) {
        return Err(EvalError::Shard {
            path: first.dir.join(shard_dir::MANIFEST),
            why: format!(
                "field `fingerprint`: an input changed since the shards were flown: {why}"
            ),
        });
    }
    Ok(())
}

/// Write the merged run's files into `s.out` (its command line `line`).
pub fn merge(
    shards: &[ShardDir],
    s: &Settings,
    line: &CommandLine,
) -> Result<EvalReport, EvalError> {
    let first = &shards[0];
    let flights = flights_of(shards, &s.matrix.cases())?;
    let truth = match serde_json::from_str(&first.truth) {
        Ok(Reply::Sampled(w)) => w,
        _ => {
            return Err(EvalError::Shard {
                path: first.dir.join(shard_dir::TRUTH),
                why: "not the worker's wind sample".into(),
            })
        }
    };
    copy_policies(first, &s.out)?;
    let mut report = EvalReport {
        flights,
        rows: Vec::new(),
        fly_wall_s: shards.iter().map(|d| d.manifest.fly_wall_s).sum(),
        workers: shards.iter().map(|d| d.manifest.workers).sum(),
        files: Vec::new(),
    };
    let timing = timing(shards, report.flights.len());
    super::output::write_all(s, &truth, &line.shell(), &timing, &mut report)?;
    Ok(report)
}

/// Every shard's flights, each checked to be the shard's own, in case order.
fn flights_of(shards: &[ShardDir], cases: &[Case]) -> Result<Vec<FlownCase>, EvalError> {
    let mut flights: Vec<FlownCase> = Vec::with_capacity(cases.len());
    for sd in shards {
        let dir = sd.dir.display().to_string();
        shard::check_flights(&dir, &sd.manifest, cases)?;
        for (k, (text, &id)) in sd.flights.iter().zip(&sd.manifest.flights).enumerate() {
            let bad = |why: String| EvalError::Shard {
                path: sd.dir.join(shard_dir::FLIGHTS),
                why: format!("line {}: {why}", k + 1),
            };
            let flown = match serde_json::from_str(text) {
                Ok(Reply::Flown(f)) => f,
                Ok(_) => return Err(bad("not a flight".into())),
                Err(e) => return Err(bad(format!("not a reply line: {e}"))),
            };
            if flown.id != id {
                return Err(bad(format!(
                    "field `id` is {}, {} lists {id} here",
                    flown.id,
                    shard_dir::MANIFEST
                )));
            }
            flights.push(FlownCase {
                case: cases[id as usize],
                flown,
            });
        }
    }
    flights.sort_by_key(|f| f.case.id);
    Ok(flights)
}

/// `timing.txt` of a merge: each shard's flying, and their sum.
fn timing(shards: &[ShardDir], flights: usize) -> String {
    let mut sorted: Vec<&ShardDir> = shards.iter().collect();
    sorted.sort_by_key(|d| d.manifest.shard.index);
    let mut t = String::new();
    let mut total = 0.0;
    for d in sorted {
        let m = &d.manifest;
        total += m.fly_wall_s;
        t.push_str(&format!(
            "shard {}: {} flights in {:.1} s of wall time on {} worker{} ({})\n",
            m.shard,
            m.flights.len(),
            m.fly_wall_s,
            m.workers,
            if m.workers == 1 { "" } else { "s" },
            d.dir.display()
        ));
    }
    t.push_str(&format!(
        "{flights} flights in {} shards, {total:.1} s of wall time summed over the shards\n",
        shards.len()
    ));
    t
}

/// The first shard's policies into `OUT/policies` (the shards' are the same: their
/// fingerprints agree).
fn copy_policies(first: &ShardDir, out: &std::path::Path) -> Result<(), EvalError> {
    let from = first.dir.join("policies");
    let to = out.join("policies");
    std::fs::create_dir_all(&to).map_err(|source| EvalError::Io {
        what: "creating",
        path: to.clone(),
        source,
    })?;
    let entries = std::fs::read_dir(&from).map_err(|source| EvalError::Io {
        what: "reading",
        path: from.clone(),
        source,
    })?;
    for e in entries.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "policy") {
            let bytes = std::fs::read(&p).map_err(|source| EvalError::Io {
                what: "reading",
                path: p.clone(),
                source,
            })?;
            super::output::write_atomic(&to.join(e.file_name()), &bytes)?;
        }
    }
    Ok(())
}
