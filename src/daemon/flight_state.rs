//! The daemon's flight mark: a small file in the service's state directory that says whether
//! the last daemon was engaged (it had left idle: flying, holding, failsafe, a pilot's
//! takeover) when it ended. A daemon started after one that died engaged — a crash, a
//! SIGKILL, the systemd watchdog, a power cut of the companion alone — does not engage on its
//! own whatever `autostart` says: the airship may be in the air, held by its flight
//! controller's own failsafe or by a pilot, and only a person who has seen why may start it
//! again.
//!
//! The mark is written atomically ([`crate::atomic_file`]): `engaged` when the daemon leaves
//! idle, `stopped` when a daemon that engaged stops cleanly (SIGTERM/SIGINT). A daemon that
//! never engaged leaves the mark as it found it, so a restart of a waiting daemon keeps
//! waiting. Parsing and the decision are pure; [`read`] and [`write`] are the file edges.

use std::path::{Path, PathBuf};

/// The file's largest size: two short lines; anything longer is not ours.
const MAX_BYTES: u64 = 4096;

/// What the last daemon left.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Mark {
    /// It had engaged and had not stopped cleanly (yet): `pid` was its process id and
    /// `since_unix_s` when it engaged.
    Engaged { pid: u32, since_unix_s: u64 },
    /// It stopped cleanly after its flight.
    Stopped,
}

/// Why the mark could not be read.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("state_file {path}: cannot read it: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("state_file {path}: corrupt ({why})")]
    Corrupt { path: PathBuf, why: String },
    #[error("state_file {path}: cannot write it: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// PURE: the file's text for `mark`.
pub fn format(mark: &Mark) -> String {
    match mark {
        Mark::Engaged { pid, since_unix_s } => {
            format!("state = \"engaged\"\npid = {pid}\nsince_unix_s = {since_unix_s}\n")
        }
        Mark::Stopped => "state = \"stopped\"\n".to_string(),
    }
}

/// PURE: the mark in `text`, or why it is not one (naming the field).
pub fn parse(text: &str) -> Result<Mark, String> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Raw {
        state: String,
        pid: Option<i64>,
        since_unix_s: Option<i64>,
    }
    /// A whole number field in the range of `T`, or why not (naming it).
    fn field<T: TryFrom<i64>>(name: &str, v: Option<i64>) -> Result<T, String> {
        let v = v.ok_or_else(|| format!("`{name}` is missing"))?;
        T::try_from(v).map_err(|_| format!("`{name}` = {v} is out of range"))
    }
    let raw: Raw = toml::from_str(text).map_err(|e| e.message().to_string())?;
    match raw.state.as_str() {
        "engaged" => Ok(Mark::Engaged {
            pid: field("pid", raw.pid)?,
            since_unix_s: field("since_unix_s", raw.since_unix_s)?,
        }),
        "stopped" => Ok(Mark::Stopped),
        s => Err(format!(
            "`state` is {s:?}: expected \"engaged\" or \"stopped\""
        )),
    }
}

/// The mark at `path`: `None` if there is none (a first start).
pub fn read(path: &Path) -> Result<Option<Mark>, StateError> {
    let text = match crate::bounded_file::read_text(path, MAX_BYTES) {
        Ok(t) => t,
        Err(e) => {
            let e: std::io::Error = e.into();
            if e.kind() == std::io::ErrorKind::NotFound {
                return Ok(None);
            }
            if e.kind() == std::io::ErrorKind::InvalidData {
                return Err(StateError::Corrupt {
                    path: path.to_path_buf(),
                    why: e.to_string(),
                });
            }
            return Err(StateError::Read {
                path: path.to_path_buf(),
                source: e,
            });
        }
    };
    parse(&text).map(Some).map_err(|why| StateError::Corrupt {
        path: path.to_path_buf(),
        why,
    })
}

/// Write `mark` to `path` atomically (synced before it replaces the old one).
pub fn write(path: &Path, mark: &Mark) -> Result<(), StateError> {
    crate::atomic_file::write(path, format(mark).as_bytes()).map_err(|source| StateError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// PURE: why this daemon must wait for a start command instead of engaging on its own, given
/// what the last one left; `None` when it may follow `autostart`. A mark that cannot be read
/// is treated as an engaged one: not knowing is no reason to fly.
pub fn hold_off(found: &Result<Option<Mark>, StateError>) -> Option<String> {
    match found {
        Ok(None) | Ok(Some(Mark::Stopped)) => None,
        Ok(Some(Mark::Engaged { pid, .. })) => Some(format!(
            "leeway: restarted after a daemon (pid {pid}) ended while engaged: not engaging on its own, send start"
        )),
        Err(e) => Some(format!(
            "leeway: {e}: not engaging on its own, send start"
        )),
    }
}

/// The short form a `STATUSTEXT` carries (at most 50 characters).
pub const HOLD_OFF_TEXT: &str = "leeway: restarted mid-flight: send start to fly";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mark_reads_back_as_written_and_replaces_the_old_one() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("flight.state");
        assert!(read(&p).unwrap().is_none());
        let m = Mark::Engaged {
            pid: 4242,
            since_unix_s: 1_800_000_000,
        };
        write(&p, &m).unwrap();
        assert_eq!(read(&p).unwrap(), Some(m));
        write(&p, &Mark::Stopped).unwrap();
        assert_eq!(read(&p).unwrap(), Some(Mark::Stopped));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn only_a_clean_stop_or_no_mark_lets_autostart_engage() {
        assert_eq!(hold_off(&Ok(None)), None);
        assert_eq!(hold_off(&Ok(Some(Mark::Stopped))), None);
        let engaged = Ok(Some(Mark::Engaged {
            pid: 7,
            since_unix_s: 1,
        }));
        assert!(hold_off(&engaged).unwrap().contains("pid 7"));
        let corrupt = Err(StateError::Corrupt {
            path: "/var/lib/leeway/flight.state".into(),
            why: "x".into(),
        });
        let why = hold_off(&corrupt).unwrap();
        assert!(
            why.contains("corrupt") && why.contains("flight.state"),
            "{why}"
        );
        assert!(HOLD_OFF_TEXT.len() <= 50);
    }

    #[test]
    fn a_corrupt_mark_is_an_error_naming_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("flight.state");
        for (text, names) in [
            ("state = \"flying\"\n", "state"),
            ("state = \"engaged\"\npid = 3\n", "since_unix_s"),
            ("state = \"engaged\"\npid = -3\nsince_unix_s = 1\n", "pid"),
            ("\u{0}\u{1}garbage", ""),
            ("", "state"),
        ] {
            std::fs::write(&p, text).unwrap();
            let e = read(&p).unwrap_err();
            assert!(matches!(e, StateError::Corrupt { .. }), "{text:?}: {e}");
            assert!(e.to_string().contains(names), "{text:?}: {e}");
        }
        // Too long to be a mark.
        std::fs::write(&p, "x".repeat(10_000)).unwrap();
        assert!(read(&p).is_err());
    }

    #[test]
    fn an_unwritable_place_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/dir/flight.state");
        let e = write(&p, &Mark::Stopped).unwrap_err();
        assert!(e.to_string().contains("flight.state"), "{e}");
    }
}
