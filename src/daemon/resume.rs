//! The replanned plan on disk, so that a restart flies what the daemon flew.
//!
//! A policy planned in flight has another destination than the mission file, hence another
//! mission digest: the digest check at start-up (`daemon::load`) would rightly refuse it in
//! place of the operator's policy. So the operator's `--policy` file is never overwritten;
//! beside it the daemon keeps two files:
//! - `<policy>.replan-<12 hex digits of its digest>`: the new policy (the policy format,
//!   digest of the mission *with the new destination*);
//! - `<policy>.replan.toml`, the **resume record**: the digest of the mission file and the
//!   CRC-32 of the policy file it replanned from, the new destination, and the file name of
//!   that policy.
//!
//! Both are written atomically, the policy first; renaming the record into place is the
//! commit (a crash before it leaves the previous record and its policy, both intact). Then
//! the previous replanned policy, if another file, is removed.
//!
//! At start-up, after the operator's policy passed its check, a record beside it is
//! honoured when its mission digest is that of the mission file given now and its origin
//! that of the policy file given now (its CRC-32: a policy installed anew wins): the mission
//! takes the record's destination (checked like any new destination) and the replanned
//! policy must carry the digest of that mission; a failure there refuses the start, naming
//! the file. A record of another mission file (the operator changed the mission) is left
//! alone with a warning and the operator's policy is flown (likewise a record of another
//! operator's policy file). To go back to the original
//! plan, delete `<policy>.replan.toml`.

use crate::mission::Mission;
use crate::policy::{hex, Policy};
use crate::replan::Replanned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The resume record's contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// Hex SHA-256 canonical digest of the mission file the replan started from.
    pub mission_digest: String,
    /// The operator's policy file it started from: its CRC-32 (the file's last 4 bytes), hex.
    /// A policy installed anew (another file) makes the record stale.
    pub origin: String,
    /// The replanned destination, local `[x, y]` m.
    pub destination: [f64; 2],
    /// The replanned policy's file name, in the record's directory.
    pub policy: String,
}

/// Why the resume record or its policy cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    #[error("resume record {path}: {reason}")]
    Record { path: PathBuf, reason: String },
    #[error("replanned policy {path}: {reason}")]
    Policy { path: PathBuf, reason: String },
}

/// `<policy>.replan.toml`.
pub fn record_path(policy: &Path) -> PathBuf {
    with_suffix(policy, ".replan.toml")
}

fn with_suffix(p: &Path, suffix: &str) -> PathBuf {
    let mut s = p.as_os_str().to_os_string();
    s.push(suffix);
    PathBuf::from(s)
}

/// PURE: the record's text.
pub fn encode(r: &Record) -> String {
    let body = toml::to_string(r).expect("a record serialises");
    format!(
        "# leeway fly: the plan replanned in flight, flown again after a restart.\n\
         # Delete this file to fly the original policy.\n{body}"
    )
}

/// PURE: read a record's text.
pub fn decode(text: &str) -> Result<Record, String> {
    let r: Record = toml::from_str(text).map_err(|e| e.message().trim_end().to_string())?;
    if r.policy.contains(['/', '\\']) || r.policy.is_empty() || r.policy.starts_with('.') {
        return Err(format!(
            "policy = {:?}: expected a file name in the record's directory",
            r.policy
        ));
    }
    if !r.destination.iter().all(|v| v.is_finite()) {
        return Err(format!("destination = {:?}: not finite", r.destination));
    }
    Ok(r)
}

/// Where a plan comes from: the mission file's digest and the operator's policy ([`origin`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Base {
    pub mission_digest: [u8; 32],
    pub origin: String,
}

/// The tag of an operator's policy in a record: its file's CRC-32, hex.
pub fn origin(p: &Policy) -> String {
    let b = p.to_bytes();
    hex(&b[b.len() - 4..])
}

/// Write a replanned policy and its record beside the operator's `policy` file (see the
/// module doc). Returns the new policy's path. Blocking I/O: the daemon runs it on the
/// replan worker's thread.
pub fn save(policy: &Path, base: &Base, r: &Replanned) -> Result<PathBuf, String> {
    let digest = hex(&r.policy.meta.mission_digest);
    let file = with_suffix(policy, &format!(".replan-{}", &digest[..12]));
    let name = file
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("{}: not a file name", file.display()))?
        .to_string();
    crate::policy::write_atomic(&file, &r.policy).map_err(|e| e.to_string())?;
    let record_file = record_path(policy);
    let previous = read_record(&record_file).ok().and_then(|t| decode(&t).ok());
    let record = Record {
        mission_digest: hex(&base.mission_digest),
        origin: base.origin.clone(),
        destination: r.mission.destination,
        policy: name.clone(),
    };
    crate::atomic_file::write(&record_file, encode(&record).as_bytes())
        .map_err(|e| format!("{}: {e}", record_file.display()))?;
    if let Some(old) = previous.filter(|p| p.policy != name) {
        let _ = std::fs::remove_file(file.with_file_name(old.policy));
    }
    Ok(file)
}

/// What start-up found beside the operator's policy.
#[derive(Debug)]
pub enum Resumed {
    /// No record: fly the operator's plan.
    None,
    /// A record of another mission file: left alone, the operator's plan flown.
    Stale { record: PathBuf },
    /// The replanned plan: the mission with its destination, and its policy.
    Plan {
        mission: Box<Mission>,
        policy: Box<Policy>,
        record: PathBuf,
    },
}

/// A resume record's text: a regular file of at most
/// [`crate::bounded_file::MAX_TEXT_BYTES`] (a FIFO or `/dev/zero` in its place is refused
/// rather than read at start-up).
fn read_record(path: &Path) -> std::io::Result<String> {
    crate::bounded_file::read_text(path, crate::bounded_file::MAX_TEXT_BYTES)
        .map_err(std::io::Error::from)
}

/// Look for a resume record beside `policy` (the operator's path) and load what it names
/// for `mission` (the mission file's, validated) flown with `original` (the operator's
/// policy, already checked against it).
pub fn load(policy: &Path, mission: &Mission, original: &Policy) -> Result<Resumed, ResumeError> {
    let path = record_path(policy);
    let text = match read_record(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Resumed::None),
        Err(e) => {
            return Err(ResumeError::Record {
                path,
                reason: e.to_string(),
            })
        }
    };
    let bad = |reason: String| ResumeError::Record {
        path: path.clone(),
        reason,
    };
    let record = decode(&text).map_err(bad)?;
    if record.mission_digest != hex(&mission.canonical_digest())
        || record.origin != origin(original)
    {
        return Ok(Resumed::Stale { record: path });
    }
    crate::replan::validate_destination(mission, original, record.destination)
        .map_err(|e| bad(e.to_string()))?;
    let mut m = mission.clone();
    m.destination = record.destination;
    let file = path.with_file_name(&record.policy);
    let p = crate::policy::load(&file, Some(&m.canonical_digest())).map_err(|e| {
        ResumeError::Policy {
            path: file.clone(),
            reason: e.to_string(),
        }
    })?;
    Ok(Resumed::Plan {
        mission: Box::new(m),
        policy: Box::new(p),
        record: path,
    })
}

/// Where the plan flown comes from, for the next record: the current record's when `policy`
/// is the one it names with `mission`'s destination (a resumed plan), else `mission` and
/// `policy` themselves. Reads the record (start-up only, never in the control loop).
pub fn base(policy_path: &Path, mission: &Mission, policy: &Policy) -> Base {
    let own = mission.canonical_digest();
    let record = read_record(&record_path(policy_path))
        .ok()
        .and_then(|t| decode(&t).ok());
    let resumed = record.filter(|r| {
        r.destination == mission.destination
            && policy.meta.mission_digest == own
            && r.policy.ends_with(&hex(&own)[..12])
    });
    resumed
        .and_then(|r| {
            Some(Base {
                mission_digest: parse_hex(&r.mission_digest)?,
                origin: r.origin,
            })
        })
        .unwrap_or_else(|| Base {
            mission_digest: own,
            origin: origin(policy),
        })
}

fn parse_hex(s: &str) -> Option<[u8; 32]> {
    if s.len() != 64 || !s.is_ascii() {
        return None;
    }
    let mut d = [0u8; 32];
    for (i, b) in d.iter_mut().enumerate() {
        *b = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).ok()?;
    }
    Some(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_and_bad_ones_say_which_field() {
        let r = Record {
            mission_digest: "ab".repeat(32),
            origin: "0123abcd".into(),
            destination: [-45.0, 75.5],
            policy: "terrain.policy.replan-0123456789ab".into(),
        };
        let text = encode(&r);
        assert!(text.starts_with("# leeway fly"));
        assert_eq!(decode(&text).unwrap(), r);
        let e = decode(&text.replace("terrain.policy", "../x")).unwrap_err();
        assert!(e.contains("policy = \"../x"), "{e}");
        let e =
            decode("mission_digest = \"ab\"\norigin = \"0\"\ndestination = [1.0]\npolicy = \"p\"")
                .unwrap_err();
        assert!(e.contains("2 elements") || e.contains("length"), "{e}");
        let e = decode(&format!("{text}\nextra = 1")).unwrap_err();
        assert!(e.contains("extra"), "{e}");
        let d: [u8; 32] = std::array::from_fn(|i| i as u8 * 7);
        assert_eq!(parse_hex(&hex(&d)), Some(d));
        assert_eq!(parse_hex("zz"), None);
    }
}
