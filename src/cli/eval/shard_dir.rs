//! A shard directory: what `leeway eval --shard K/N -o DIR` writes and `leeway eval merge`
//! reads. It holds
//! - `shard.json`: the [`Manifest`] (the command, the shard, the fingerprint, the flight ids);
//! - `flights.jsonl`: each flight's reply line exactly as the `leeway-sitl batch` worker wrote
//!   it, in flight order (the merge parses the same bytes the one-machine run parses);
//! - `truth.json`: the worker's sample of the truth wind (for the merged figures);
//! - `policies/`: the planned policies; `command.txt`: the shard's own command line.
//!
//! The directory is made under a temporary name beside DIR and renamed to DIR only when every
//! file is written and synced: a shard killed halfway leaves a `.DIR.partial-*` directory that
//! no merge reads, never a DIR that looks complete.

use super::fingerprint::{self, Fingerprint};
use super::output::write_atomic;
use super::{EvalError, EvalReport, Settings};
use crate::eval::shard::{CommandLine, Manifest, Shard, FORMAT};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub const MANIFEST: &str = "shard.json";
pub const FLIGHTS: &str = "flights.jsonl";
pub const TRUTH: &str = "truth.json";

/// Fly shard `shard` of `s`'s matrix and write its directory at `s.out`.
pub fn run(mut s: Settings, shard: Shard, line: &CommandLine) -> Result<EvalReport, EvalError> {
    let dest = s.out.clone();
    if dest.exists() {
        return Err(EvalError::Shard {
            path: dest,
            why: "already exists: a shard directory is written whole, under a new name".into(),
        });
    }
    let parent = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let io = |what, path: &Path| {
        let path = path.to_path_buf();
        move |source| EvalError::Io { what, path, source }
    };
    std::fs::create_dir_all(&parent).map_err(io("creating", &parent))?;
    let name = dest
        .file_name()
        .map_or_else(|| "shard".into(), |n| n.to_string_lossy().into_owned());
    let staging = tempfile::Builder::new()
        .prefix(&format!(".{name}.partial-"))
        .tempdir_in(&parent)
        .map_err(io("creating", &parent))?;
    s.out = staging.path().to_path_buf();

    let cases = shard.select(&s.matrix.cases());
    let workers = s.jobs.min(cases.len()).max(1);
    let mut pool = super::Pool::start(&s.sitl, workers)?;
    let (_, truth_line) = super::sample_truth(&s, &mut pool)?;
    let policies = super::plan_all(&s)?;
    let t0 = Instant::now();
    let flown = super::fly_inprocess(&s, &mut pool, &cases, &policies)?;
    let fly_wall_s = t0.elapsed().as_secs_f64();
    drop(pool);

    let mut print: Fingerprint = fingerprint::inputs(&s)?;
    print.append(&mut fingerprint::policies(&policies)?);
    print.append(&mut fingerprint::binaries(&s)?);
    let manifest = Manifest {
        format: FORMAT.into(),
        shard,
        command: line.normalized(),
        fingerprint: print,
        flights: flown.iter().map(|(f, _)| f.case.id).collect(),
        fly_wall_s,
        workers,
    };
    let mut lines = String::new();
    for (_, l) in &flown {
        lines.push_str(l);
        lines.push('\n');
    }
    let json = serde_json::to_string_pretty(&manifest).map_err(|e| EvalError::Shard {
        path: dest.clone(),
        why: format!("cannot encode the manifest: {e}"),
    })?;
    for (file, text) in [
        (FLIGHTS, lines),
        (TRUTH, format!("{truth_line}\n")),
        ("command.txt", format!("{}\n", line.shell())),
        (MANIFEST, format!("{json}\n")),
    ] {
        write_atomic(&s.out.join(file), text.as_bytes())?;
    }
    let staged = staging.keep();
    std::fs::rename(&staged, &dest).map_err(|source| {
        let _ = std::fs::remove_dir_all(&staged);
        EvalError::Io {
            what: "renaming the finished shard to",
            path: dest.clone(),
            source,
        }
    })?;
    crate::atomic_file::sync_dir(&parent);
    Ok(EvalReport {
        flights: flown.into_iter().map(|(f, _)| f).collect(),
        rows: Vec::new(),
        fly_wall_s,
        workers,
        files: vec![dest.join(MANIFEST), dest.join(FLIGHTS), dest.join(TRUTH)],
    })
}

/// A shard directory as read back: its manifest and the lines of its files.
pub struct ShardDir {
    pub dir: PathBuf,
    pub manifest: Manifest,
    /// `flights.jsonl`'s lines.
    pub flights: Vec<String>,
    /// `truth.json`'s line.
    pub truth: String,
}

/// Read a shard directory, refusing one that is not (or not yet) a whole shard.
pub fn read(dir: &Path) -> Result<ShardDir, EvalError> {
    let bad = |why: String| EvalError::Shard {
        path: dir.to_path_buf(),
        why,
    };
    let text = |file: &str| {
        std::fs::read_to_string(dir.join(file)).map_err(|e| {
            bad(if e.kind() == std::io::ErrorKind::NotFound {
                format!("no {file}: not a shard directory, or a shard not finished (a shard is renamed into place only when complete)")
            } else {
                format!("cannot read {file}: {e}")
            })
        })
    };
    let manifest: Manifest = serde_json::from_str(&text(MANIFEST)?)
        .map_err(|e| bad(format!("{MANIFEST}: {e}")))?;
    let flights: Vec<String> = text(FLIGHTS)?.lines().map(String::from).collect();
    if flights.len() != manifest.flights.len() {
        return Err(bad(format!(
            "{FLIGHTS} has {} lines, {MANIFEST} field `flights` lists {}",
            flights.len(),
            manifest.flights.len()
        )));
    }
    let truth = text(TRUTH)?.trim_end().to_string();
    Ok(ShardDir {
        dir: dir.to_path_buf(),
        manifest,
        flights,
        truth,
    })
}
