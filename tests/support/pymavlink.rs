//! The pymavlink venv and its ground-station scripts (`tests/gcs/*.py`), for the tests of
//! both crates that talk to a real pymavlink: the daemon's (`tests/daemon/`) and the SITL's
//! (`sitl/tests/pymavlink.rs`). Included by `#[path]` from each, so it needs nothing but std
//! and serde_json. The tests never skip: when the venv cannot be built they fail and say why.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The workspace's root: the including crate's manifest directory or the first folder above
/// it that holds `tests/pyenv.sh` (the SITL's crate sits one below).
pub fn workspace_root() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest
        .ancestors()
        .find(|d| d.join("tests/pyenv.sh").is_file())
        .unwrap_or_else(|| panic!("no tests/pyenv.sh at or above {}", manifest.display()))
        .to_path_buf()
}

/// The venv's python with pymavlink: `LEEWAY_PYTHON` (as `scripts/test.sh` exports it), else
/// the one `tests/pyenv.sh` builds, once per test process.
pub fn python() -> PathBuf {
    if let Ok(p) = std::env::var("LEEWAY_PYTHON") {
        return PathBuf::from(p);
    }
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        let out = Command::new("bash")
            .arg(workspace_root().join("tests/pyenv.sh"))
            .stderr(Stdio::inherit())
            .output()
            .expect("run tests/pyenv.sh");
        assert!(
            out.status.success(),
            "tests/pyenv.sh could not build the pymavlink venv (status {})",
            out.status
        );
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
    })
    .clone()
}

/// Run `tests/gcs/<script>` with `args` under the venv's python (MAVLink 2), killed after
/// `within`; its last stdout line parsed as JSON and checked `"ok": true`.
pub fn run_gcs_script(script: &str, args: &[String], within: Duration) -> serde_json::Value {
    let mut child = Command::new(python())
        .arg(workspace_root().join("tests/gcs").join(script))
        .args(args)
        .env("MAVLINK20", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python");
    let deadline = Instant::now() + within;
    while child.try_wait().expect("wait for python").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{script} {args:?} did not finish within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("python's output");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let line = stdout.lines().last().unwrap_or("");
    let v: serde_json::Value = serde_json::from_str(line)
        .unwrap_or_else(|e| panic!("{script} {args:?}: bad output ({e}): {stdout}\n{stderr}"));
    assert!(
        v["ok"] == serde_json::Value::Bool(true),
        "{script} {args:?} failed: {v}\nstderr: {stderr}"
    );
    v
}
