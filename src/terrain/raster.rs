//! Raster terrain read from an ESRI ASCII grid (`.asc`, as WindNinja and GDAL write it), with
//! bilinear interpolation between cell centres.
//!
//! # Frames
//! A raster lives in map coordinates: easting `E` (columns, west to east) and northing `N`
//! (rows, written north first). Our local frame is `x` north, `y` east, so a raster point
//! `(E, N)` is the local point
//!
//! ```text
//! x = N - origin_north,    y = E - origin_east
//! ```
//!
//! where `(origin_north, origin_east)` is the map position of the local origin (the mission
//! file's `terrain.origin_north` / `terrain.origin_east`, default 0). Rows are stored south
//! first internally, so row index grows with `x` like the grid's `ix`.
//!
//! # Values between and beyond the centres
//! Each value belongs to its cell centre. Between centres the height is bilinear; in the outer
//! half cell, and anywhere outside the raster, the nearest edge value is held (GIS "pixel is
//! area": the raster covers its whole extent, corner to corner). Missions refuse rasters whose
//! extent does not cover the area plus the gradient stencil margin, so the held edge only
//! matters for queries outside the area (for example the SITL drifting out).

use super::extent::Extent;
use super::georef::Georef;
pub use super::raster_error::RasterError;
use super::HeightMap;

/// The most cells a raster may have (2^28, 2 GB of heights): a bigger header is refused
/// before anything is allocated.
pub const MAX_CELLS: usize = 1 << 28;

/// A height raster on square cells, in the local frame (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Number of rows (along local x, south to north).
    rows: usize,
    /// Number of columns (along local y, west to east).
    cols: usize,
    /// Cell size, metres.
    cell: f64,
    /// Local `x` of the centre of the southern row.
    x0: f64,
    /// Local `y` of the centre of the western column.
    y0: f64,
    /// Heights, row-major with row 0 the southernmost: `z[i*cols + j]`.
    z: Vec<f64>,
    /// The georeferenced raster these heights were resampled from, if any.
    georef: Option<Box<Georef>>,
}

impl Raster {
    /// A raster from heights in local-frame order (`z[i*cols + j]`, row `i` from the south at
    /// local `x = x0 + i*cell`, column `j` from the west at `y = y0 + j*cell`). `None` unless
    /// there are at least 2 x 2 finite heights, `z.len() == rows*cols`, and `cell > 0`.
    pub fn from_local(
        rows: usize,
        cols: usize,
        cell: f64,
        x0: f64,
        y0: f64,
        z: Vec<f64>,
    ) -> Option<Self> {
        let ok = rows >= 2
            && cols >= 2
            && z.len() == rows * cols
            && cell.is_finite()
            && cell > 0.0
            && x0.is_finite()
            && y0.is_finite()
            && z.iter().all(|v| v.is_finite());
        ok.then_some(Raster {
            rows,
            cols,
            cell,
            x0,
            y0,
            z,
            georef: None,
        })
    }

    /// Writes the raster as an ESRI ASCII grid (`xllcorner`/`yllcorner`, north row first),
    /// with map coordinates for the given origin, so that [`Raster::parse_asc`] with the same
    /// origin reads it back.
    pub fn to_asc(&self, origin: [f64; 2]) -> String {
        let mut s = format!(
            "ncols {}\nnrows {}\nxllcorner {}\nyllcorner {}\ncellsize {}\n",
            self.cols,
            self.rows,
            self.y0 + origin[1] - self.cell / 2.0,
            self.x0 + origin[0] - self.cell / 2.0,
            self.cell
        );
        for i in (0..self.rows).rev() {
            let row: Vec<String> = self.z[i * self.cols..(i + 1) * self.cols]
                .iter()
                .map(|v| format!("{v}"))
                .collect();
            s.push_str(&row.join(" "));
            s.push('\n');
        }
        s
    }

    /// This raster, noted as resampled from the georeferenced raster `g`.
    pub fn with_georef(mut self, g: Georef) -> Self {
        self.georef = Some(Box::new(g));
        self
    }

    /// The georeferenced raster these heights were resampled from; `None` for a raster in
    /// local map metres.
    pub fn georef(&self) -> Option<&Georef> {
        self.georef.as_deref()
    }

    /// Number of rows (along x) and columns (along y).
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// Cell size, metres.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Local `(x, y)` of the centre of the south-west cell.
    pub fn first_centre(&self) -> [f64; 2] {
        [self.x0, self.y0]
    }

    /// Heights in local order, `z[i*cols + j]`, row 0 the southernmost.
    pub fn values(&self) -> &[f64] {
        &self.z
    }

    /// The rectangle the raster covers, corner to corner, in the local frame.
    pub fn extent(&self) -> Extent {
        let h = self.cell / 2.0;
        Extent {
            x_lo: self.x0 - h,
            x_hi: self.x0 + (self.rows - 1) as f64 * self.cell + h,
            y_lo: self.y0 - h,
            y_hi: self.y0 + (self.cols - 1) as f64 * self.cell + h,
        }
    }

    /// Whether the raster's extent contains `[x_lo, x_hi] x [y_lo, y_hi]`.
    pub fn covers(&self, x_lo: f64, x_hi: f64, y_lo: f64, y_hi: f64) -> bool {
        let e = self.extent();
        // A millimetre-fraction of slack absorbs decimal rounding in the header.
        let tol = 1e-9 * self.cell.max(1.0);
        e.x_lo <= x_lo + tol && e.x_hi >= x_hi - tol && e.y_lo <= y_lo + tol && e.y_hi >= y_hi - tol
    }
}

/// Splits a continuous index `u` on an axis of `n >= 2` samples into a lower sample and a
/// fraction, holding the edges.
fn locate(u: f64, n: usize) -> (usize, f64) {
    let u = if u.is_nan() {
        0.0
    } else {
        u.clamp(0.0, (n - 1) as f64)
    };
    let i = (u.floor() as usize).min(n - 2);
    (i, u - i as f64)
}

impl HeightMap for Raster {
    /// Bilinear between cell centres, the edge values held outside them (module doc).
    fn height(&self, x: f64, y: f64) -> f64 {
        let (i, fx) = locate((x - self.x0) / self.cell, self.rows);
        let (j, fy) = locate((y - self.y0) / self.cell, self.cols);
        let z = |i: usize, j: usize| self.z[i * self.cols + j];
        let south = z(i, j) * (1.0 - fy) + z(i, j + 1) * fy;
        let north = z(i + 1, j) * (1.0 - fy) + z(i + 1, j + 1) * fy;
        south * (1.0 - fx) + north * fx
    }

    fn resolution(&self) -> Option<f64> {
        Some(self.cell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn p() -> &'static Path {
        Path::new("t.asc")
    }

    const SMALL: &str = "ncols 3\nnrows 2\nxllcorner 100\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n1 2 3\n4 5 6\n";

    #[test]
    fn rows_are_north_first_and_easting_is_y() {
        let r = Raster::parse_asc(SMALL, p(), [0.0, 0.0]).unwrap();
        assert_eq!(r.shape(), (2, 3));
        // South-west centre: easting 105, northing 205 -> local x = 205, y = 105.
        assert_eq!(r.first_centre(), [205.0, 105.0]);
        // The south row is the second written: 4 5 6.
        assert_eq!(r.height(205.0, 105.0), 4.0);
        assert_eq!(r.height(205.0, 125.0), 6.0);
        assert_eq!(r.height(215.0, 105.0), 1.0);
        assert_eq!(r.resolution(), Some(10.0));
        let e = r.extent();
        assert_eq!(
            (e.x_lo, e.x_hi, e.y_lo, e.y_hi),
            (200.0, 220.0, 100.0, 130.0)
        );
    }

    #[test]
    fn origin_offset_shifts_the_local_frame_and_centre_keys_work() {
        let text = "NCOLS 3\nNROWS 2\nXLLCENTER 105\nYLLCENTER 205\nCELLSIZE 10\n1 2 3\n4 5 6\n";
        let r = Raster::parse_asc(text, p(), [200.0, 100.0]).unwrap();
        assert_eq!(r.first_centre(), [5.0, 5.0]);
        assert_eq!(r.height(5.0, 5.0), 4.0);
    }

    #[test]
    fn bilinear_between_centres_and_edges_held() {
        let r = Raster::parse_asc(SMALL, p(), [200.0, 100.0]).unwrap();
        // Centres: x 5 (south: 4 5 6), 15 (north: 1 2 3); y 5, 15, 25.
        assert!((r.height(10.0, 10.0) - (4.0 + 5.0 + 1.0 + 2.0) / 4.0).abs() < 1e-12);
        assert!((r.height(5.0, 20.0) - 5.5).abs() < 1e-12);
        assert!((r.height(12.5, 5.0) - (4.0 * 0.25 + 1.0 * 0.75)).abs() < 1e-12);
        // Outer half cell and beyond hold the edge.
        assert_eq!(r.height(0.0, 0.0), 4.0);
        assert_eq!(r.height(-50.0, 99.0), 6.0);
        assert_eq!(r.height(19.9, 29.9), 3.0);
        // Bilinear reproduces a plane exactly.
        let z: Vec<f64> = (0..4)
            .flat_map(|i| (0..5).map(move |j| 2.0 + 0.3 * i as f64 - 0.7 * j as f64))
            .collect();
        let plane = Raster::from_local(4, 5, 1.0, 0.0, 0.0, z).unwrap();
        assert!((plane.height(1.3, 2.9) - (2.0 + 0.3 * 1.3 - 0.7 * 2.9)).abs() < 1e-12);
    }

    #[test]
    fn nodata_and_nan_name_row_and_column() {
        let t = SMALL.replace("4 5 6", "4 -9999 6");
        let e = Raster::parse_asc(&t, p(), [0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 8: row 2, column 2 has no data (NODATA_value -9999)"),
            "{e}"
        );
        let t = SMALL.replace("1 2 3", "NaN 2 3");
        let e = Raster::parse_asc(&t, p(), [0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(e.contains("row 1, column 1 has no data (`NaN`)"), "{e}");
        let t = SMALL.replace("1 2 3", "1 x 3");
        let e = Raster::parse_asc(&t, p(), [0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(e.contains("row 1, column 2: `x` is not a number"), "{e}");
    }

    #[test]
    fn bad_headers_and_counts_are_clear() {
        let e = |t: &str| Raster::parse_asc(t, p(), [0.0; 2]).unwrap_err().to_string();
        assert!(e(&SMALL.replace("ncols 3\n", "")).contains("`ncols` is missing"));
        assert!(
            e(&SMALL.replace("cellsize 10", "cellsize -1")).contains("expected a cell size > 0")
        );
        assert!(e(&SMALL.replace("nrows 2", "nrows two")).contains("line 2: `nrows` is `two`"));
        assert!(e(&SMALL.replace("cellsize 10", "dx 10")).contains("non-square"));
        assert!(e(&SMALL.replace("cellsize 10", "cellsize 10\nzunit m"))
            .contains("unknown header key `zunit`"));
        assert!(e(&SMALL.replace("4 5 6\n", "4 5\n"))
            .contains("expected 6 values (nrows x ncols), found 5"));
        assert!(e(&SMALL.replace("4 5 6", "4 5 6 7")).contains("found 7"));
        // Regression (found by the never-panics property): extra words, then more numbers.
        assert!(e(&SMALL.replace("4 5 6", "4 5 6 !\n0")).contains("found 8"));
        assert!(
            e(&SMALL.replace("1 2 3", "x 2 3")).contains("row 1, column 1: `x` is not a number")
        );
    }

    /// Hardening from the fuzz work: a header claiming 2^14 x 2^14 cells over two values
    /// used to reserve (and zero) 2 GiB before reading them; now the values are collected as
    /// read and the error names the count.
    #[test]
    fn fuzz_header_claiming_max_cells_reserves_only_the_data() {
        let t = SMALL.replace("ncols 3\nnrows 2", "ncols 16384\nnrows 16384");
        let e = Raster::parse_asc(&t, p(), [0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expected 268435456 values (nrows x ncols), found 6"),
            "{e}"
        );
    }

    #[test]
    fn writes_what_it_reads() {
        let r = Raster::parse_asc(SMALL, p(), [3.0, -7.0]).unwrap();
        let back = Raster::parse_asc(&r.to_asc([3.0, -7.0]), p(), [3.0, -7.0]).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn coverage_is_corner_to_corner() {
        let r = Raster::parse_asc(SMALL, p(), [200.0, 100.0]).unwrap();
        assert!(r.covers(0.0, 20.0, 0.0, 30.0));
        assert!(!r.covers(-0.5, 20.0, 0.0, 30.0));
        assert!(!r.covers(0.0, 20.0, 0.0, 30.5));
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Bilinear interpolation returns the data at the centres and stays within the
        /// data's range everywhere (it is a convex combination).
        #[test]
        fn exact_at_centres_and_bounded(
            z in prop::collection::vec(-50.0..50.0f64, 12),
            cell in 0.1..10.0f64,
            px in -1.0..5.0f64,
            py in -1.0..6.0f64,
        ) {
            let r = Raster::from_local(3, 4, cell, 10.0, -20.0, z.clone()).unwrap();
            for i in 0..3 {
                for j in 0..4 {
                    let h = r.height(10.0 + i as f64 * cell, -20.0 + j as f64 * cell);
                    prop_assert!((h - z[i * 4 + j]).abs() < 1e-9);
                }
            }
            let (lo, hi) = z.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
            let h = r.height(10.0 + px * cell, -20.0 + py * cell);
            prop_assert!(h >= lo - 1e-9 && h <= hi + 1e-9);
        }
    }
}
