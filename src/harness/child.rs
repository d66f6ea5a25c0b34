//! The `leeway-sitl` child of a harness flight: where the binary is, how it is started, and
//! how it says where it listens.

use super::HarnessError;
use crate::link::listening::listening_address;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, BufReader};

/// How long the child may take to say where it listens.
const ADDRESS_WAIT: Duration = Duration::from_secs(30);

/// The `leeway-sitl` binary beside this executable, or `$LEEWAY_SITL`.
pub fn default_sitl() -> PathBuf {
    if let Some(p) = std::env::var_os("LEEWAY_SITL") {
        return PathBuf::from(p);
    }
    std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(|d| d.join("leeway-sitl")))
        .unwrap_or_else(|| PathBuf::from("leeway-sitl"))
}

/// Start `sitl` with `args` (which must include `--listen udpin:127.0.0.1:0` or another
/// address) and read the address it listens on from its first stdout line
/// ([`crate::link::listening`]). The child is killed when dropped.
pub async fn spawn_sitl(
    sitl: &Path,
    args: &[String],
) -> Result<(tokio::process::Child, String), HarnessError> {
    let mut child = tokio::process::Command::new(sitl)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .map_err(|source| HarnessError::Spawn {
            path: sitl.to_path_buf(),
            source,
        })?;
    let stdout = child
        .stdout
        .take()
        .ok_or_else(|| HarnessError::SitlAddress("no stdout".into()))?;
    let mut lines = BufReader::new(stdout).lines();
    let line = tokio::time::timeout(ADDRESS_WAIT, lines.next_line())
        .await
        .map_err(|_| HarnessError::SitlAddress("nothing within 30 s".into()))?
        .map_err(|e| HarnessError::SitlAddress(e.to_string()))?
        .ok_or_else(|| HarnessError::SitlAddress("it exited".into()))?;
    let addr = listening_address(&line)
        .ok_or_else(|| HarnessError::SitlAddress(format!("unexpected line {line:?}")))?
        .to_string();
    // Keep draining its stdout so it never blocks on a full pipe.
    tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
    Ok((child, addr))
}
