//! The SITL's own flight log: one CSV row of the plant's [`Observation`] per `1/hz` seconds of
//! simulation time. Written to a temporary file beside the target and renamed into place when
//! the run ends, so a reader never sees half a log under the final name.

use super::plant::{Mode, Observation};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use tempfile::NamedTempFile;

/// The header row; one column per field, SI units, local NED, radians.
pub const HEADER: &str = "time_s,x,y,z,vx,vy,vz,roll,pitch,yaw,p,q,r,air_u,air_v,air_w,\
wind_n,wind_e,wind_d,height_agl,terrain_height,armed,mode,crashed,outside_area";

#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

pub struct CsvLog {
    path: PathBuf,
    out: BufWriter<NamedTempFile>,
    interval_s: f64,
    next_s: f64,
}

impl CsvLog {
    pub fn create(path: &Path, hz: f64) -> Result<Self, CsvError> {
        let io = |source| CsvError::Io {
            path: path.to_path_buf(),
            source,
        };
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".sitl-log-")
            .tempfile_in(dir)
            .map_err(io)?;
        let mut out = BufWriter::new(tmp);
        writeln!(out, "{HEADER}").map_err(io)?;
        Ok(CsvLog {
            path: path.to_path_buf(),
            out,
            interval_s: if hz > 0.0 { 1.0 / hz } else { f64::INFINITY },
            next_s: 0.0,
        })
    }

    /// Write a row if one is due at `obs.time_s`.
    pub fn maybe_write(&mut self, obs: &Observation) -> Result<(), CsvError> {
        if obs.time_s + 1e-6 < self.next_s {
            return Ok(());
        }
        self.next_s += self.interval_s;
        if self.next_s + 1e-6 <= obs.time_s {
            self.next_s = obs.time_s + self.interval_s;
        }
        let mut cols: Vec<String> = vec![format!("{:.3}", obs.time_s)];
        for v in obs
            .position_ned
            .iter()
            .chain(&obs.velocity_ned)
            .chain(&obs.attitude_rpy)
            .chain(&obs.body_rates)
            .chain(&obs.airspeed_body)
            .chain(&obs.wind_ned)
            .chain([&obs.height_agl, &obs.terrain_height])
        {
            cols.push(format!("{v:.4}"));
        }
        cols.push((obs.armed as u8).to_string());
        cols.push(
            match obs.mode {
                Mode::Hold => "hold",
                Mode::Guided => "guided",
            }
            .into(),
        );
        cols.push((obs.crashed as u8).to_string());
        cols.push((obs.outside_area as u8).to_string());
        writeln!(self.out, "{}", cols.join(",")).map_err(|source| CsvError::Io {
            path: self.path.clone(),
            source,
        })
    }

    /// Flush and move the log into place.
    pub fn finish(self) -> Result<PathBuf, CsvError> {
        let path = self.path;
        let tmp = self.out.into_inner().map_err(|e| CsvError::Io {
            path: path.clone(),
            source: e.into_error(),
        })?;
        tmp.persist(&path).map_err(|e| CsvError::Io {
            path: path.clone(),
            source: e.error,
        })?;
        Ok(path)
    }
}
