//! `leeway check MISSION --heights POINTS.csv`: the mission's terrain height at given local
//! points, as the planner, the pilot and the SITL read it (the resampled lattice of a
//! georeferenced raster and its bilinear between nodes, a local raster, or the analytic
//! shapes), one CSV row `x,y,height_m` per point.
//!
//! It is how a check from outside reads what leeway made of a DEM: `tests/dem/test_gdal.py`
//! compares these heights with GDAL's own sampling of the same file at the same places. The
//! points file is the CSV `leeway plot track` reads (a header naming `x` and `y`, or `x_m` and
//! `y_m`, local metres north and east). A raster terrain holds its edge values outside its
//! extent, so points outside it are refused rather than answered with a held value.

use super::plot_track;
use crate::terrain::{HeightMap, Terrain};
use std::path::{Path, PathBuf};

/// The largest points file read: 64 MiB (about two million points).
pub const MAX_POINTS_BYTES: u64 = 64 << 20;

/// Why the heights cannot be given.
#[derive(Debug, thiserror::Error)]
pub enum HeightsError {
    #[error("{path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {why}")]
    Format { path: PathBuf, why: String },
}

/// PURE: the CSV text `x,y,height_m` of `terrain`'s heights at `points` (`[x, y]` local
/// metres), or why a point has none: a point outside a raster terrain's extent, named by its
/// number (1 = the first after the header) and position.
pub fn heights_csv(terrain: &Terrain, points: &[[f64; 2]]) -> Result<String, String> {
    use std::fmt::Write;
    let extent = match terrain {
        Terrain::Raster(r) => Some(r.extent()),
        Terrain::Analytic(_) => None,
    };
    let mut s = String::from("x,y,height_m\n");
    for (n, &[x, y]) in points.iter().enumerate() {
        if let Some(e) = &extent {
            if !(e.x_lo..=e.x_hi).contains(&x) || !(e.y_lo..=e.y_hi).contains(&y) {
                return Err(format!(
                    "point {} (x {x}, y {y}) lies outside the terrain's extent ({e}): \
                     expected points inside it",
                    n + 1
                ));
            }
        }
        let _ = writeln!(s, "{x},{y},{}", terrain.height(x, y));
    }
    Ok(s)
}

/// The `[x, y]` points of the CSV file `path` (at most [`MAX_POINTS_BYTES`]).
pub fn read_points(path: &Path) -> Result<Vec<[f64; 2]>, HeightsError> {
    use std::io::Read;
    let read_err = |source| HeightsError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(read_err)?;
    let mut text = String::new();
    // One byte past the limit tells a file at the limit from a longer one (or one that grows).
    file.take(MAX_POINTS_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(read_err)?;
    let format = |why: String| HeightsError::Format {
        path: path.to_path_buf(),
        why,
    };
    if text.len() as u64 > MAX_POINTS_BYTES {
        return Err(format(format!(
            "longer than {MAX_POINTS_BYTES} bytes: expected at most that many (split the points \
             into several files)"
        )));
    }
    plot_track::parse(&text).map_err(format)
}

/// The heights of `terrain` at the points of the CSV file `path`, as CSV text.
pub fn heights(terrain: &Terrain, path: &Path) -> Result<String, HeightsError> {
    let points = read_points(path)?;
    heights_csv(terrain, &points).map_err(|why| HeightsError::Format {
        path: path.to_path_buf(),
        why,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{AnalyticTerrain, Hill, Raster};

    #[test]
    fn analytic_heights_are_the_terrains_own() {
        let mut t = AnalyticTerrain::flat(3.0);
        t.slope_x = 0.1;
        t.hills.push(Hill {
            name: "A".into(),
            x: 10.0,
            y: -5.0,
            radius: 30.0,
            height: 12.0,
        });
        let terrain = Terrain::Analytic(t.clone());
        let s = heights_csv(&terrain, &[[10.0, -5.0], [-200.0, 7.5]]).unwrap();
        let rows: Vec<&str> = s.lines().collect();
        assert_eq!(rows[0], "x,y,height_m");
        assert_eq!(rows[1], format!("10,-5,{}", t.height(10.0, -5.0)));
        assert_eq!(rows[2], format!("-200,7.5,{}", t.height(-200.0, 7.5)));
        assert_eq!(rows.len(), 3);
    }

    #[test]
    fn raster_heights_are_bilinear_and_points_outside_are_refused() {
        // Centres at x 5, 15 (rows, north first in the text) and y 5, 15: rows 2, 1 north.
        let asc = "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\n3 4\n1 2\n";
        let terrain =
            Terrain::Raster(Raster::parse_asc(asc, Path::new("t.asc"), [0.0, 0.0]).unwrap());
        let s = heights_csv(&terrain, &[[10.0, 10.0], [5.0, 15.0]]).unwrap();
        assert_eq!(s, "x,y,height_m\n10,10,2.5\n5,15,2\n");
        let e = heights_csv(&terrain, &[[10.0, 10.0], [10.0, 20.5]]).unwrap_err();
        assert!(e.contains("point 2") && e.contains("y 20.5"), "{e}");
    }

    #[test]
    fn a_bad_points_file_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let terrain = Terrain::Analytic(AnalyticTerrain::flat(0.0));
        let p = dir.path().join("p.csv");
        std::fs::write(&p, "x,y\n1,2\n3,oops\n").unwrap();
        let e = heights(&terrain, &p).unwrap_err().to_string();
        assert!(
            e.contains("p.csv") && e.contains("line 3") && e.contains("`y`"),
            "{e}"
        );
        std::fs::write(&p, "north,east\n1,2\n").unwrap();
        let e = heights(&terrain, &p).unwrap_err().to_string();
        assert!(e.contains("no `x` column"), "{e}");
        let e = heights(&terrain, &dir.path().join("none.csv")).unwrap_err();
        assert!(matches!(e, HeightsError::Read { .. }), "{e}");
        std::fs::write(&p, "x_m,y_m\n1,2\n").unwrap();
        assert_eq!(heights(&terrain, &p).unwrap(), "x,y,height_m\n1,2,0\n");
    }
}
