//! The fingerprint of a shard: a `sha256:` digest of every file its flights depend on, so that
//! `leeway eval merge` refuses shards flown from different inputs or by different binaries.
//! Kept apart as `inputs` (what the merge itself reads again and checks), `policies` and
//! `binaries` (what only the shards used).

use super::{EvalError, Settings};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};

pub type Fingerprint = BTreeMap<String, String>;

/// `sha256:HEX` of a file's bytes, read in blocks (a debug binary is 100 MB).
pub fn file_digest(path: &Path) -> Result<String, EvalError> {
    let io = |source| EvalError::Io {
        what: "fingerprinting",
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(io)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(format!("sha256:{}", hex(&h.finalize())))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The mission file and what it loads (its canonical digest covers the terrain it reads),
/// the truth wind's field file, and the vehicle files the base vehicle or a variant names.
pub fn inputs(s: &Settings) -> Result<Fingerprint, EvalError> {
    let mut f = Fingerprint::new();
    f.insert("mission".into(), file_digest(&s.mission_path)?);
    f.insert(
        "mission digest".into(),
        format!("sha256:{}", hex(&s.mission.canonical_digest())),
    );
    let truth: crate::eval::truth_wind::TruthWind =
        s.truth.parse().map_err(|e: crate::eval::truth_wind::TruthWindError| {
            EvalError::Truth {
                given: s.truth.clone(),
                why: e.message,
            }
        })?;
    if let Some(path) = truth.field_path() {
        f.insert("truth field".into(), file_digest(path)?);
    }
    let named = std::iter::once(s.vehicle.as_str()).chain(
        s.matrix
            .variants
            .iter()
            .flat_map(|v| &v.vary)
            .filter_map(|o| o.trim().strip_prefix("vehicle="))
            .map(str::trim),
    );
    for name in named {
        let path = Path::new(name);
        if path.is_file() {
            f.insert(format!("vehicle {name}"), file_digest(path)?);
        }
    }
    Ok(f)
}

/// Each planned policy, by its file name.
pub fn policies(paths: &[PathBuf]) -> Result<Fingerprint, EvalError> {
    let mut f = Fingerprint::new();
    for p in paths {
        let name = p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        f.insert(format!("policy {name}"), file_digest(p)?);
    }
    Ok(f)
}

/// The `leeway` binary running this and the `leeway-sitl` it flies with.
pub fn binaries(s: &Settings) -> Result<Fingerprint, EvalError> {
    let exe = std::env::current_exe().map_err(|source| EvalError::Io {
        what: "finding",
        path: PathBuf::from("the running leeway binary"),
        source,
    })?;
    let mut f = Fingerprint::new();
    f.insert("leeway binary".into(), file_digest(&exe)?);
    f.insert("leeway-sitl binary".into(), file_digest(&s.sitl)?);
    Ok(f)
}
