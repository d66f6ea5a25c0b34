//! The sampling grid of the CFD wind, the points OpenFOAM samples at, reading its `raw` output,
//! and assembling the [`WindGrid`] the SITL loads.

use super::CfdError;
use crate::wind::field::WindGrid;
use leeway::terrain::HeightMap;

/// A regular grid in the mission frame (north, east, absolute height), as [`WindGrid`] stores it.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleGrid {
    pub origin: [f64; 3],
    pub spacing: [f64; 3],
    pub dims: [usize; 3],
}

impl SampleGrid {
    /// The grid over `area = [x_lo, x_hi, y_lo, y_hi]` every `dxy` m horizontally (edges
    /// included; the area is widened to a whole number of steps) and every `dz` m from the
    /// lowest ground (rounded down to a whole `dz`) to `agl_top` above the highest.
    pub fn over_area(
        terrain: &dyn HeightMap,
        area: [f64; 4],
        dxy: f64,
        dz: f64,
        agl_top: f64,
    ) -> SampleGrid {
        let (g_lo, g_hi) = super::ground::ground_range(terrain, area, dxy.min(1.0));
        let z_lo = (g_lo / dz).floor() * dz;
        let z_hi = g_hi + agl_top;
        let n = |lo: f64, hi: f64, d: f64| ((hi - lo) / d - 1e-9).ceil().max(1.0) as usize + 1;
        SampleGrid {
            origin: [area[0], area[2], z_lo],
            spacing: [dxy, dxy, dz],
            dims: [
                n(area[0], area[1], dxy),
                n(area[2], area[3], dxy),
                n(z_lo, z_hi, dz),
            ],
        }
    }

    /// `(north, east, height)` of grid point `(i, j, k)`.
    pub fn at(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [
            self.origin[0] + i as f64 * self.spacing[0],
            self.origin[1] + j as f64 * self.spacing[1],
            self.origin[2] + k as f64 * self.spacing[2],
        ]
    }

    /// The points OpenFOAM must sample, ENU `(east, north, up)`: every grid point above the
    /// ground (those at or below it hold zero without asking).
    pub fn points(&self, terrain: &dyn HeightMap) -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        for k in 0..self.dims[2] {
            for i in 0..self.dims[0] {
                for j in 0..self.dims[1] {
                    let [x, y, h] = self.at(i, j, k);
                    if h > terrain.height(x, y) {
                        out.push([y, x, h]);
                    }
                }
            }
        }
        out
    }
}

/// The `points ( (x y z) ... );` entry of the cloud set in `system/sampleDict`.
pub fn format_points(points: &[[f64; 3]]) -> String {
    let mut s = String::with_capacity(points.len() * 24 + 64);
    s.push_str("points\n(\n");
    for p in points {
        s.push_str(&format!("({} {} {})\n", p[0], p[1], p[2]));
    }
    s.push_str(");\n");
    s
}

/// One sample: position and velocity, both ENU.
pub type Sample = ([f64; 3], [f64; 3]);

/// Parse a `raw` set file (`x y z Ux Uy Uz` per line, `#` comments), ENU.
pub fn parse_raw(text: &str, name: &str) -> Result<Vec<Sample>, CfdError> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let v: Vec<f64> = l
            .split_whitespace()
            .map(|w| w.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect::<Option<Vec<f64>>>()
            .filter(|v| v.len() == 6)
            .ok_or_else(|| CfdError::Parse {
                path: name.to_string(),
                line: n + 1,
                message: format!("expected six finite numbers `x y z Ux Uy Uz`, found `{l}`"),
            })?;
        out.push(([v[0], v[1], v[2]], [v[3], v[4], v[5]]));
    }
    Ok(out)
}

/// The wind grid from OpenFOAM's samples (ENU, as [`parse_raw`] gives them). Points at or
/// below the ground hold zero (no-slip); a point above the ground with no sample is allowed
/// only within `tolerance` m of the ground (OpenFOAM's ground is the terrain faceted at the
/// mesh's column spacing, so a sliver above the true ground can lie outside the mesh), and
/// holds zero too; anywhere else a missing sample is an error naming the point.
pub fn assemble(
    grid: &SampleGrid,
    terrain: &dyn HeightMap,
    samples: &[Sample],
    tolerance: f64,
    name: &str,
) -> Result<WindGrid, CfdError> {
    let n = grid.dims[0] * grid.dims[1] * grid.dims[2];
    let mut data: Vec<Option<[f64; 3]>> = vec![None; n];
    let index = |p: [f64; 3]| -> Option<usize> {
        // ENU → mission frame.
        let q = [p[1], p[0], p[2]];
        let mut ijk = [0usize; 3];
        for a in 0..3 {
            let f = (q[a] - grid.origin[a]) / grid.spacing[a];
            let r = f.round();
            if (f - r).abs() > 1e-3 || r < 0.0 || r as usize >= grid.dims[a] {
                return None;
            }
            ijk[a] = r as usize;
        }
        Some((ijk[2] * grid.dims[0] + ijk[0]) * grid.dims[1] + ijk[1])
    };
    for (n_line, (p, u)) in samples.iter().enumerate() {
        let at = index(*p).ok_or_else(|| CfdError::Parse {
            path: name.to_string(),
            line: n_line + 1,
            message: format!(
                "sample at ({}, {}, {}) is not a grid point",
                p[0], p[1], p[2]
            ),
        })?;
        data[at] = Some([u[1], u[0], u[2]]);
    }
    let mut out = WindGrid {
        origin: grid.origin,
        spacing: grid.spacing,
        dims: grid.dims,
        data: Vec::with_capacity(n),
        columns: None,
    };
    for k in 0..grid.dims[2] {
        for i in 0..grid.dims[0] {
            for j in 0..grid.dims[1] {
                let [x, y, h] = grid.at(i, j, k);
                let g = terrain.height(x, y);
                let v = match data[out.index(i, j, k)] {
                    _ if h <= g => [0.0; 3],
                    Some(v) => v,
                    None if h <= g + tolerance => [0.0; 3],
                    None => {
                        return Err(CfdError::Missing {
                            path: name.to_string(),
                            x,
                            y,
                            h,
                            agl: h - g,
                        })
                    }
                };
                out.data.push(v);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Slope;
    impl HeightMap for Slope {
        fn height(&self, x: f64, _y: f64) -> f64 {
            0.5 * x
        }
    }

    #[test]
    fn grid_spans_the_area_and_the_heights() {
        let g = SampleGrid::over_area(&Slope, [0.0, 10.0, -4.0, 4.0], 2.0, 1.0, 3.0);
        assert_eq!(g.origin, [0.0, -4.0, 0.0]);
        assert_eq!(g.dims, [6, 5, 9]); // heights 0..=8 (ground 5 + 3)
        let pts = g.points(&Slope);
        // All strictly above ground, ENU.
        assert!(pts.iter().all(|p| p[2] > 0.5 * p[1]));
        assert!(pts.contains(&[-4.0, 10.0, 6.0]));
        assert!(!pts.contains(&[-4.0, 10.0, 5.0]));
    }

    #[test]
    fn assemble_places_samples_and_zeroes_the_ground() {
        let g = SampleGrid::over_area(&Slope, [0.0, 2.0, 0.0, 2.0], 2.0, 1.0, 2.0);
        let pts = g.points(&Slope);
        // Velocity (east, north, up) = (1, 2, 3) everywhere but at north 0, east 0, height 1
        // (1 m above the ground there), whose sample is missing.
        let samples: Vec<_> = pts
            .iter()
            .filter(|p| **p != [0.0, 0.0, 1.0])
            .map(|p| (*p, [1.0, 2.0, 3.0]))
            .collect();
        let w = assemble(&g, &Slope, &samples, 1.0, "raw").unwrap();
        assert_eq!(w.sample(2.0, 0.0, 1.0).unwrap(), [0.0; 3]); // below ground 1
        assert_eq!(w.sample(0.0, 0.0, 1.0).unwrap(), [0.0; 3]); // missing, within tolerance
        assert_eq!(w.sample(0.0, 2.0, 2.0).unwrap(), [2.0, 1.0, 3.0]); // NEU order
        let e = assemble(&g, &Slope, &samples, 0.5, "raw")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x = 0.0 m, y = 0.0 m, height 1.0 m"), "{e}");
    }

    #[test]
    fn raw_files_parse_and_bad_lines_are_named() {
        let s = parse_raw("# x y z U_x U_y U_z\n1 2 3 0.1 0.2 0.3\n\n", "r").unwrap();
        assert_eq!(s, vec![([1.0, 2.0, 3.0], [0.1, 0.2, 0.3])]);
        let e = parse_raw("1 2 3 0.1 0.2\n", "r").unwrap_err().to_string();
        assert!(e.contains("r, line 1"), "{e}");
        assert!(format_points(&[[1.0, 2.0, 3.5]]).contains("(1 2 3.5)"));
    }
}
