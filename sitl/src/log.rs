//! The per-run CSV log, one row per [`Observation`], for plots.
//!
//! Written through a buffer to a temporary file beside the target and renamed into place by
//! [`CsvLog::finish`] (or, best effort, on drop), so a reader never sees half a log under the
//! final name.

use crate::sim::{Mode, Observation};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The header row; units are in the names.
pub const HEADER: &str = "t_s,x_m,y_m,z_m,agl_m,terrain_m,roll_rad,pitch_rad,yaw_rad,yaw_deg,\
p_rad_s,q_rad_s,r_rad_s,yaw_rate_deg_s,vn_mps,ve_mps,vd_mps,u_air_mps,v_air_mps,w_air_mps,\
wind_n_mps,wind_e_mps,wind_d_mps,sp_surge_mps,sp_yaw_rate_rad_s,sp_z_m,\
cmd_thrust_n,cmd_vector_rad,cmd_tail_n,thrust_n,vector_rad,tail_n,armed,mode,crashed,outside";

/// Errors writing a log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("cannot write log {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

/// A CSV log being written.
pub struct CsvLog {
    path: PathBuf,
    out: Option<BufWriter<tempfile::NamedTempFile>>,
    /// Seconds of simulation time between rows written by [`CsvLog::maybe_write`].
    interval_s: f64,
    /// Simulation time at which the next such row is due.
    next_s: f64,
}

impl CsvLog {
    /// Start a log that will appear at `path` when finished.
    pub fn create(path: &Path) -> Result<CsvLog, LogError> {
        Self::create_every(path, 0.0)
    }

    /// Start a log whose [`CsvLog::maybe_write`] keeps one row per `1/hz` seconds of
    /// simulation time (every row when `hz` is not positive).
    pub fn create_every(path: &Path, hz: f64) -> Result<CsvLog, LogError> {
        let err = |source| LogError::Io {
            path: path.display().to_string(),
            source,
        };
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let tmp = tempfile::NamedTempFile::new_in(dir).map_err(err)?;
        let mut out = BufWriter::new(tmp);
        writeln!(out, "{HEADER}").map_err(err)?;
        Ok(CsvLog {
            path: path.to_path_buf(),
            out: Some(out),
            interval_s: if hz > 0.0 { 1.0 / hz } else { 0.0 },
            next_s: f64::NEG_INFINITY,
        })
    }

    fn err(&self, source: std::io::Error) -> LogError {
        LogError::Io {
            path: self.path.display().to_string(),
            source,
        }
    }

    /// Append one row.
    pub fn write(&mut self, o: &Observation) -> Result<(), LogError> {
        let row = row(o);
        let out = self
            .out
            .as_mut()
            .expect("a log is only written before finish");
        writeln!(out, "{row}").map_err(|e| LogError::Io {
            path: self.path.display().to_string(),
            source: e,
        })
    }

    /// Append a row if one is due at `o.time_s` (see [`CsvLog::create_every`]).
    pub fn maybe_write(&mut self, o: &Observation) -> Result<(), LogError> {
        if o.time_s + 1e-9 < self.next_s {
            return Ok(());
        }
        self.next_s = if self.next_s.is_finite() {
            (self.next_s + self.interval_s).max(o.time_s)
        } else {
            o.time_s + self.interval_s
        };
        self.write(o)
    }

    /// Flush and move the log into place.
    pub fn finish(mut self) -> Result<PathBuf, LogError> {
        self.persist()?;
        Ok(self.path.clone())
    }

    fn persist(&mut self) -> Result<(), LogError> {
        let Some(out) = self.out.take() else {
            return Ok(());
        };
        let tmp = out.into_inner().map_err(|e| self.err(e.into_error()))?;
        tmp.persist(&self.path).map_err(|e| self.err(e.error))?;
        Ok(())
    }
}

impl Drop for CsvLog {
    fn drop(&mut self) {
        if let Err(e) = self.persist() {
            tracing::warn!("{e}");
        }
    }
}

/// One CSV row for an observation.
pub fn row(o: &Observation) -> String {
    let a = o.attitude_rpy;
    let b = o.body_rates;
    let mut cols: Vec<String> = Vec::with_capacity(36);
    let mut push = |v: f64| cols.push(format!("{v:.6}"));
    push(o.time_s);
    o.position_ned.iter().for_each(|&v| push(v));
    push(o.height_agl);
    push(o.terrain_height);
    a.iter().for_each(|&v| push(v));
    push(a[2].to_degrees());
    b.iter().for_each(|&v| push(v));
    push(b[2].to_degrees());
    o.velocity_ned.iter().for_each(|&v| push(v));
    o.airspeed_body.iter().for_each(|&v| push(v));
    o.wind_ned.iter().for_each(|&v| push(v));
    push(o.setpoint.surge_mps);
    push(o.setpoint.yaw_rate_rad_s);
    push(o.setpoint.z_ned_m);
    for act in [o.actuator_commands, o.actuators] {
        push(act.thrust_n);
        push(act.vector_rad);
        push(act.tail_n);
    }
    cols.push((o.armed as u8).to_string());
    cols.push(
        match o.mode {
            Mode::Hold => "hold",
            Mode::Guided => "guided",
        }
        .to_string(),
    );
    cols.push((o.crashed as u8).to_string());
    cols.push((o.outside_area as u8).to_string());
    cols.join(",")
}
