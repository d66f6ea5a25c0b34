//! `leeway plot track MISSION --csv TRACK.csv -o track.png`: a flown track from a CSV file
//! (as `scripts/interop-ardupilot.sh` records one from real telemetry) over the mission.
//!
//! The CSV has a header row naming its columns; the `x` and `y` columns (metres, local NED;
//! or `x_m` and `y_m`, as the SITL's `--log` names them) are drawn in row order, the others are
//! ignored.

use crate::mission::Mission;
use std::path::Path;

/// Why a track file cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    #[error("{path}: {source}")]
    Read {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {why}")]
    Format {
        path: std::path::PathBuf,
        why: String,
    },
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
}

/// PURE: the `[x, y]` points of a CSV text with a header naming `x` and `y`.
pub fn parse(text: &str) -> Result<Vec<[f64; 2]>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or("empty: expected a header row naming x and y")?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| {
        cols.iter().position(|c| *c == name).ok_or(format!(
            "line 1: no `{name}` column in the header {header:?}"
        ))
    };
    // `x`, `y`, or the SITL's CSV log's `x_m`, `y_m`.
    let either = |a: &str, b: &str| col(a).or_else(|e| col(b).map_err(|_| e));
    let (ix, iy) = (either("x", "x_m")?, either("y", "y_m")?);
    let mut points = Vec::new();
    for (n, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let value = |i: usize, name: &str| -> Result<f64, String> {
            let f = fields
                .get(i)
                .ok_or(format!("line {}: no `{name}` field", n + 1))?;
            f.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or(format!(
                    "line {}, column `{name}`: {f:?} is not a finite number",
                    n + 1
                ))
        };
        points.push([value(ix, "x")?, value(iy, "y")?]);
    }
    if points.is_empty() {
        return Err("no points after the header".into());
    }
    Ok(points)
}

/// Read `csv` and draw it as `label` over `mission` to `output`.
pub fn plot(mission: &Mission, csv: &Path, label: &str, output: &Path) -> Result<(), TrackError> {
    let text = std::fs::read_to_string(csv).map_err(|source| TrackError::Read {
        path: csv.to_path_buf(),
        source,
    })?;
    let points = parse(&text).map_err(|why| TrackError::Format {
        path: csv.to_path_buf(),
        why,
    })?;
    crate::plot::plot_trajectory(mission, &[(label, points)], output)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_x_and_y_columns_and_names_bad_fields() {
        let p = parse("t,x,y,z\n0.0,1.5,-2,0\n\n0.1,1.25,-2.5,0.1\n").unwrap();
        assert_eq!(p, vec![[1.5, -2.0], [1.25, -2.5]]);
        assert_eq!(parse("t_s,x_m,y_m\n0,3,4\n").unwrap(), vec![[3.0, 4.0]]);
        let e = parse("t,x,y\n0,1,nan\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("`y`"), "{e}");
        let e = parse("t,x\n0,1\n").unwrap_err();
        assert!(e.contains("no `y` column"), "{e}");
        assert!(parse("x,y\n").unwrap_err().contains("no points"));
        assert!(parse("").is_err());
        let e = parse("x,y\n1\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("no `y` field"), "{e}");
    }
}
