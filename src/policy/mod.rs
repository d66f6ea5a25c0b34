//! The policy file: what `leeway plan` writes and the onboard pilot reads. A versioned,
//! checksummed binary ([`format`] documents the bytes) holding the mission digest, the grid,
//! the parameters, the solver's convergence, the designated wind per x-y cell, the obstacle
//! mask, `V` and the actions.
//!
//! Files are written atomically (a temporary file in the same directory, then a rename), so
//! a reader never sees half a policy.

pub mod format;
pub mod problem;

pub use problem::FitError;

use crate::grid::{Cell, Grid};
use crate::mdp::problem::wind_at;
use crate::mdp::solve::{Solution, SolverSettings};
use crate::mdp::Problem;
use crate::mission::{Rewards, Vehicle};
use crate::wind::WindRule;
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a policy file cannot be read or written. Each check of [`load`] has its own variant.
#[derive(Debug, Error)]
pub enum PolicyError {
    #[error("cannot {action} policy file {path}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("not a leeway policy file (the first 8 bytes are not \"LEEWAYPL\")")]
    BadMagic,
    #[error(
        "policy format version {found} is not supported (this build reads versions {oldest} to \
         {newest})"
    )]
    UnsupportedVersion {
        found: u32,
        oldest: u32,
        newest: u32,
    },
    #[error("policy file is truncated: expected {expected} bytes, found {found}")]
    Truncated { expected: u64, found: u64 },
    #[error("policy file has trailing bytes: expected {expected} bytes, found {found}")]
    TrailingBytes { expected: u64, found: u64 },
    #[error("policy file is corrupt: stored checksum {stored:08x}, computed {computed:08x}")]
    ChecksumMismatch { stored: u32, computed: u32 },
    #[error("policy field {field} at byte {offset}: {reason}")]
    Malformed {
        field: &'static str,
        offset: usize,
        reason: String,
    },
    #[error(
        "policy was planned for another mission: mission digest {expected}, policy digest {found}"
    )]
    DigestMismatch { expected: String, found: String },
    #[error(
        "policy file is {bytes} bytes: loading it takes about twice that, more than the memory \
         budget of {max_memory} bytes (raise the budget, or plan a smaller grid)"
    )]
    TooLarge { bytes: u64, max_memory: u64 },
}

/// Everything in a policy file but the per-cell and per-state tables.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyMeta {
    /// The format version the policy was read in ([`format::VERSION`] for one made here; an
    /// older one was read with the defaults it was planned with, see [`format`]).
    pub format_version: u32,
    /// SHA-256 of the canonical mission the policy was planned for.
    pub mission_digest: [u8; 32],
    pub grid: Grid,
    pub vehicle: Vehicle,
    pub rewards: Rewards,
    /// The designation rule of the wind field; `None` when the field was given directly.
    pub wind_rule: Option<WindRule>,
    pub solver: SolverSettings,
    pub sweeps: u32,
    /// `max |ΔV|` of the last sweep.
    pub residual: f64,
    pub goal_xy: (usize, usize),
}

/// A solved policy: values and actions per state, and what the pilot needs to use them.
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    pub meta: PolicyMeta,
    /// Designated wind `[fx, fy]` per x-y cell (the pilot's `f_designated`).
    pub wind: Vec<[f64; 2]>,
    /// Its vertical part `w` (m/s, up) per x-y cell, same layout, as the plan's climb check
    /// read it; empty for a horizontal wind (the paper's rules, and every policy read from a
    /// file older than version 3).
    pub vertical: Vec<f64>,
    /// Obstacle x-y cells.
    pub blocked: Vec<bool>,
    /// `V(s)`, state-index order.
    pub values: Vec<f64>,
    /// Action -1, 0, +1, state-index order.
    pub actions: Vec<i8>,
}

impl Policy {
    /// Assemble a policy from a solved problem.
    pub fn new(
        problem: &Problem,
        mission_digest: [u8; 32],
        wind_rule: Option<WindRule>,
        solver: SolverSettings,
        solution: Solution,
    ) -> Self {
        Policy {
            meta: PolicyMeta {
                format_version: format::VERSION,
                mission_digest,
                grid: problem.grid,
                vehicle: problem.vehicle,
                rewards: problem.rewards,
                wind_rule,
                solver,
                sweeps: solution.sweeps,
                residual: solution.residual,
                goal_xy: problem.goal_xy,
            },
            wind: problem.wind.to_vec(),
            vertical: problem.vertical.map(<[f64]>::to_vec).unwrap_or_default(),
            blocked: problem.blocked_xy.to_vec(),
            values: solution.values,
            actions: solution.actions,
        }
    }

    pub fn grid(&self) -> &Grid {
        &self.meta.grid
    }

    /// The designated wind per x-y cell, layout `grid.xy_index(ix, iy)`.
    pub fn wind(&self) -> &[[f64; 2]] {
        &self.wind
    }

    /// The designated wind at a point (its cell's; outside the area, the nearest cell's).
    pub fn wind_at(&self, x: f64, y: f64) -> [f64; 2] {
        wind_at(&self.meta.grid, &self.wind, x, y)
    }

    /// Whether the policy was planned with a vertical wind it does not carry: a flow policy
    /// read from a version-2 file (see [`format`]), flown with `w = 0`.
    pub fn lost_its_vertical_wind(&self) -> bool {
        self.vertical.is_empty()
            && self.meta.format_version < 3
            && matches!(self.meta.wind_rule, Some(WindRule::Flow { .. }))
    }

    /// `V` of a state (0 for goal and obstacle states).
    pub fn value(&self, cell: Cell) -> f64 {
        self.values[self.meta.grid.index(cell)]
    }

    /// The planned action of a state (0 for goal and obstacle states).
    pub fn action(&self, cell: Cell) -> i8 {
        self.actions[self.meta.grid.index(cell)]
    }

    /// Whether an x-y cell is the goal.
    pub fn is_goal(&self, ix: usize, iy: usize) -> bool {
        (ix, iy) == self.meta.goal_xy
    }

    /// Whether an x-y cell is an obstacle.
    pub fn is_blocked(&self, ix: usize, iy: usize) -> bool {
        self.blocked[self.meta.grid.xy_index(ix, iy)]
    }

    /// The file bytes ([`format`]).
    pub fn to_bytes(&self) -> Vec<u8> {
        format::encode(self)
    }
}

/// An action as people write it: `-1`, `0`, `+1`.
pub fn action_name(a: i8) -> &'static str {
    match a {
        -1 => "-1",
        0 => "0",
        1 => "+1",
        _ => "?",
    }
}

/// Lower-case hex of a digest.
pub fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Write bytes to `path` atomically: a temporary file in the same directory, flushed and
/// synced, then renamed over `path` (keeping the replaced file's permissions, else 0644).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), PolicyError> {
    let io = |action, source| PolicyError::Io {
        action,
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp =
        tempfile::NamedTempFile::new_in(dir).map_err(|e| io("create a temporary file for", e))?;
    tmp.write_all(bytes).map_err(|e| io("write", e))?;
    // A temporary file is private (0600); give the result the permissions a plain write
    // would: those of the file it replaces, else rw-r--r--.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path).map_or(0o644, |m| m.permissions().mode() & 0o7777);
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(mode))
            .map_err(|e| io("set permissions of", e))?;
    }
    tmp.as_file().sync_all().map_err(|e| io("sync", e))?;
    tmp.persist(path).map_err(|e| io("rename into", e.error))?;
    Ok(())
}

/// Write a policy file atomically.
pub fn write_atomic(path: &Path, policy: &Policy) -> Result<(), PolicyError> {
    write_bytes_atomic(path, &policy.to_bytes())
}

/// Read a policy file and check magic, version, length and checksum; with `mission_digest`
/// also check that it was planned for that mission.
pub fn load(path: &Path, mission_digest: Option<&[u8; 32]>) -> Result<Policy, PolicyError> {
    load_within(
        path,
        mission_digest,
        crate::mission::budget::DEFAULT_MAX_MEMORY,
    )
}

/// [`load`] within a memory budget of `max_memory` bytes: a loaded policy holds the file's
/// bytes and their decoding (about as large), so a file over half the budget is refused by
/// its size before it is read. The file must be a regular one ([`crate::bounded_file`]: a
/// FIFO or a device in its place is refused, not waited on or read without end), and at most
/// its length at opening plus one byte is read (a file that grows meanwhile fails the stated
/// length check).
pub fn load_within(
    path: &Path,
    mission_digest: Option<&[u8; 32]>,
    max_memory: u64,
) -> Result<Policy, PolicyError> {
    use crate::bounded_file::FileError;
    use std::io::Read;
    let io = |source: std::io::Error| PolicyError::Io {
        action: "read",
        path: path.to_path_buf(),
        source,
    };
    let max_file = max_memory / 2;
    let too_large = |bytes| PolicyError::TooLarge { bytes, max_memory };
    let (file, len) = crate::bounded_file::open(path, max_file).map_err(|e| match e {
        FileError::TooLarge { bytes, .. } => too_large(bytes),
        e => io(e.into()),
    })?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(len + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > max_file {
        return Err(too_large(bytes.len() as u64));
    }
    from_bytes(&bytes, mission_digest)
}

/// [`load`] from bytes in memory.
pub fn from_bytes(bytes: &[u8], mission_digest: Option<&[u8; 32]>) -> Result<Policy, PolicyError> {
    let p = format::decode(bytes)?;
    if let Some(d) = mission_digest {
        if *d != p.meta.mission_digest {
            return Err(PolicyError::DigestMismatch {
                expected: hex(d),
                found: hex(&p.meta.mission_digest),
            });
        }
    }
    Ok(p)
}

/// A point to report in [`info`]: name, x, y (m), heading (°), yaw rate (°/s).
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub name: String,
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
    pub rate_deg_s: f64,
}

/// A human-readable summary: grid, parameters, convergence, digest, values at `probes`.
pub fn info(p: &Policy, probes: &[Probe]) -> String {
    let m = &p.meta;
    let g = &m.grid;
    let mut s = String::new();
    let _ = writeln!(s, "format version   {}", version_note(p));
    let _ = writeln!(s, "mission digest   {}", hex(&m.mission_digest));
    let _ = writeln!(
        s,
        "states           {} ({} x {} x {} x {})",
        g.len(),
        g.x.n,
        g.y.n,
        g.psi.n,
        g.rate.n
    );
    for (name, a, unit) in [
        ("x", g.x, "m"),
        ("y", g.y, "m"),
        ("psi", g.psi, "deg"),
        ("rate", g.rate, "deg/s"),
    ] {
        let _ = writeln!(
            s,
            "  {name:<5} [{}, {}) {unit} in {} cells of {}",
            a.lo,
            a.hi,
            a.n,
            a.width()
        );
    }
    if g.psi_wraps() {
        let _ = writeln!(s, "  psi wraps around (spans 360 deg)");
    }
    let v = &m.vehicle;
    let _ = writeln!(
        s,
        "vehicle          alpha {} deg/s^2, a_h {} m/s^2, T {} s, v_x0 {} m/s, cruise {} m agl, \
         climb {} m/s",
        v.alpha_deg_s2, v.a_h, v.period_s, v.v_x0, v.cruise_agl, v.climb_mps
    );
    let r = &m.rewards;
    let _ = writeln!(
        s,
        "rewards          goal {}, out {}, obstacle {}, steep {} (rule {}); gamma {}, epsilon {}",
        r.goal, r.out, r.obstacle, r.steep, r.steep_rule, r.gamma, r.epsilon
    );
    let rule = match m.wind_rule {
        None => "given per-cell field".to_string(),
        Some(WindRule::Uniform { speed, towards_deg }) => {
            format!("uniform {speed} m/s towards {towards_deg} deg")
        }
        Some(WindRule::Terrain { speed, towards_deg }) => {
            format!("terrain {speed} m/s towards {towards_deg} deg")
        }
        Some(WindRule::Flow { speed, towards_deg }) => {
            format!("flow {speed} m/s towards {towards_deg} deg")
        }
    };
    let calm = p.wind.iter().filter(|f| f[0] == 0.0 && f[1] == 0.0).count();
    let _ = writeln!(
        s,
        "wind             {rule} ({calm} of {} x-y cells calm)",
        p.wind.len()
    );
    if !p.vertical.is_empty() {
        let sinking = p.vertical.iter().filter(|w| **w < 0.0).count();
        let (lo, hi) = p
            .vertical
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &w| {
                (lo.min(w), hi.max(w))
            });
        let _ = writeln!(
            s,
            "vertical wind    w from {lo:.3} to {hi:.3} m/s; the air sinks in {sinking} cells"
        );
    }
    let _ = writeln!(
        s,
        "goal cell        ({}, {}); {} obstacle cells",
        m.goal_xy.0,
        m.goal_xy.1,
        p.blocked.iter().filter(|&&b| b).count()
    );
    let _ = writeln!(
        s,
        "solver           {:?}, epsilon {}, max {} sweeps",
        m.solver.scheme, m.solver.epsilon, m.solver.max_sweeps
    );
    let _ = writeln!(
        s,
        "convergence      {} sweeps, final residual {:.3e}",
        m.sweeps, m.residual
    );
    for pr in probes {
        match g.locate(pr.x, pr.y, pr.heading_deg, pr.rate_deg_s) {
            Some(c) => {
                let _ = writeln!(
                    s,
                    "start {:<10} ({}, {}, {} deg, {} deg/s) -> cell {:?}: V = {:.6}, action {}",
                    pr.name,
                    pr.x,
                    pr.y,
                    pr.heading_deg,
                    pr.rate_deg_s,
                    c,
                    p.value(c),
                    action_name(p.action(c))
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "start {:<10} ({}, {}, {} deg, {} deg/s) is outside the grid",
                    pr.name, pr.x, pr.y, pr.heading_deg, pr.rate_deg_s
                );
            }
        }
    }
    s
}

/// The format version and, for an older one, what it was read with ([`format`]).
fn version_note(p: &Policy) -> String {
    let m = &p.meta;
    let v = m.format_version;
    let newest = format::VERSION;
    if v == newest {
        v.to_string()
    } else if v == 1 {
        format!(
            "1 (older than this build's {newest}: planned with steep rule {}, read with the \
             default climb {} m/s, which that rule does not use)",
            m.rewards.steep_rule, m.vehicle.climb_mps
        )
    } else if p.lost_its_vertical_wind() {
        format!(
            "{v} (older than this build's {newest}: a flow wind planned with a vertical wind \
             the file does not hold; flown with w = 0: re-plan to carry it)"
        )
    } else {
        format!("{v} (older than this build's {newest}: a horizontal wind, as planned)")
    }
}

/// Write `ix,iy,ipsi,irate,value,action`, one row per state in state-index order. Values are
/// printed with Rust's shortest round-trip formatting, so parsing them gives the same `f64`.
pub fn export_csv(p: &Policy, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(out);
    writeln!(w, "ix,iy,ipsi,irate,value,action")?;
    let g = p.grid();
    for (s, (v, a)) in p.values.iter().zip(&p.actions).enumerate() {
        let [ix, iy, ipsi, irate] = g.cell(s);
        writeln!(w, "{ix},{iy},{ipsi},{irate},{v},{a}")?;
    }
    w.flush()
}

/// [`export_csv`] into a file, atomically.
pub fn export_csv_file(p: &Policy, path: &Path) -> Result<(), PolicyError> {
    let mut bytes = Vec::with_capacity(p.values.len() * 24);
    export_csv(p, &mut bytes).expect("writing to memory cannot fail");
    write_bytes_atomic(path, &bytes)
}

#[cfg(test)]
pub(crate) mod tests;
