//! The fingerprint of a shard: a `sha256:` digest of every file its flights depend on, so that
//! `leeway eval merge` refuses shards flown from different inputs or by different binaries.
//! Kept apart as `inputs` (what the merge itself reads again and checks), `policies` and
//! `binaries` (what only the shards used). Plain paths in, digests out.

use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};

pub type Fingerprint = BTreeMap<String, String>;

/// A file that could not be read for its digest.
#[derive(Debug)]
pub struct Unreadable {
    pub path: PathBuf,
    pub source: std::io::Error,
}

/// `sha256:HEX` of a file's bytes, read in blocks (a debug binary is 100 MB).
pub fn file_digest(path: &Path) -> Result<String, Unreadable> {
    let io = |source| Unreadable {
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

pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// What the flights read besides the policies: the mission file and its canonical digest
/// (which covers the terrain it loads), the truth wind's field file, and each vehicle name
/// that is a file (a preset name is part of the binary).
pub fn inputs<'a>(
    mission: &Path,
    mission_digest: &[u8; 32],
    truth_field: Option<&Path>,
    vehicles: impl IntoIterator<Item = &'a str>,
) -> Result<Fingerprint, Unreadable> {
    let mut f = Fingerprint::new();
    f.insert("mission".into(), file_digest(mission)?);
    f.insert(
        "mission digest".into(),
        format!("sha256:{}", hex(mission_digest)),
    );
    if let Some(path) = truth_field {
        f.insert("truth field".into(), file_digest(path)?);
    }
    for name in vehicles {
        let path = Path::new(name);
        if path.is_file() {
            f.insert(format!("vehicle {name}"), file_digest(path)?);
        }
    }
    Ok(f)
}

/// Each planned policy, by its file name.
pub fn policies(paths: &[PathBuf]) -> Result<Fingerprint, Unreadable> {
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
pub fn binaries(sitl: &Path) -> Result<Fingerprint, Unreadable> {
    let exe = std::env::current_exe().map_err(|source| Unreadable {
        path: PathBuf::from("the running leeway binary"),
        source,
    })?;
    let mut f = Fingerprint::new();
    f.insert("leeway binary".into(), file_digest(&exe)?);
    f.insert("leeway-sitl binary".into(), file_digest(sitl)?);
    Ok(f)
}
