//! PURE: a raster as its file holds it, in its own map coordinates `(X, Y)` (easting and
//! northing, or longitude and latitude), before it is placed in the mission's local frame:
//! north-up pixels of `dx` × `dy` map units, missing values ("no data") kept as NaN.
//!
//! A local raster becomes a [`Raster`] by a shift ([`MapGrid::into_local`]); a georeferenced
//! one is sampled node by node onto the local frame ([`super::resample`]) with
//! [`MapGrid::sample`]: bilinear between pixel centres in the raster's own coordinates, the
//! edge values held in the outer half pixel (pixel-is-area: the raster covers its extent
//! corner to corner), exactly as [`Raster`] interpolates.

use super::raster::Raster;

/// Heights on north-up pixels in map coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct MapGrid {
    /// Rows (along Y) and columns (along X), each at least 2.
    pub rows: usize,
    pub cols: usize,
    /// Pixel size along X and along Y, map units, > 0.
    pub dx: f64,
    pub dy: f64,
    /// X of the western column's centre.
    pub x0: f64,
    /// Y of the southern row's centre.
    pub y0: f64,
    /// Heights, row-major, the southern row first (`z[i * cols + j]`); NaN where the file
    /// has no data.
    pub z: Vec<f64>,
    /// Where these pixels are in the file, to name one in a message.
    pub file: FileIndex,
}

/// Where grid pixel `(i, j)` (row from the south, column from the west) is in its file:
/// row `row0 + row_step * i` and column `col0 + col_step * j`, counted from 1 as the file
/// stores them (row 1 the first written: the northernmost of a north-up raster, the
/// southernmost of a bottom-up one). A window of a large file starts inside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileIndex {
    pub row0: i64,
    pub row_step: i64,
    pub col0: i64,
    pub col_step: i64,
}

impl FileIndex {
    /// A whole north-up raster of `rows` rows, written north first and west first.
    pub fn north_up(rows: usize) -> FileIndex {
        FileIndex {
            row0: rows as i64,
            row_step: -1,
            col0: 1,
            col_step: 1,
        }
    }

    /// The file's row and column of grid pixel `(i, j)`.
    pub fn of(&self, i: usize, j: usize) -> (usize, usize) {
        let at = |a: i64, step: i64, k: usize| (a + step * k as i64).max(0) as usize;
        (
            at(self.row0, self.row_step, i),
            at(self.col0, self.col_step, j),
        )
    }
}

/// What [`MapGrid::sample`] finds at a map point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sample {
    Height(f64),
    /// Outside the raster's extent (corner to corner).
    Outside,
    /// The interpolation needs a pixel that has no data: its row and column in the file,
    /// counted from 1 ([`FileIndex`]).
    NoData {
        row: usize,
        col: usize,
    },
}

/// A lower sample index and fraction on an axis of `n >= 2` centres, edges held.
fn locate(u: f64, n: usize) -> (usize, f64) {
    let u = u.clamp(0.0, (n - 1) as f64);
    let i = (u.floor() as usize).min(n - 2);
    (i, u - i as f64)
}

impl MapGrid {
    /// `[x_lo, x_hi, y_lo, y_hi]`: the raster's extent, corner to corner, in map units.
    pub fn extent(&self) -> [f64; 4] {
        [
            self.x0 - self.dx / 2.0,
            self.x0 + (self.cols as f64 - 0.5) * self.dx,
            self.y0 - self.dy / 2.0,
            self.y0 + (self.rows as f64 - 0.5) * self.dy,
        ]
    }

    /// Pixels without data.
    pub fn nodata_count(&self) -> usize {
        self.z.iter().filter(|v| v.is_nan()).count()
    }

    /// The height at map point `(x, y)`: bilinear between centres, the edge held in the outer
    /// half pixel (module doc).
    pub fn sample(&self, x: f64, y: f64) -> Sample {
        let u = (x - self.x0) / self.dx;
        let v = (y - self.y0) / self.dy;
        // A billionth of a pixel of slack absorbs the rounding of a point on the edge.
        let tol = 1e-9;
        let inside = |w: f64, n: usize| w >= -0.5 - tol && w <= n as f64 - 0.5 + tol;
        if !(inside(u, self.cols) && inside(v, self.rows)) {
            return Sample::Outside;
        }
        let (j, fx) = locate(u, self.cols);
        let (i, fy) = locate(v, self.rows);
        let mut h = 0.0;
        for (di, wy) in [(0, 1.0 - fy), (1, fy)] {
            for (dj, wx) in [(0, 1.0 - fx), (1, fx)] {
                let w = wx * wy;
                if w == 0.0 {
                    continue;
                }
                let z = self.z[(i + di) * self.cols + j + dj];
                if z.is_nan() {
                    let (row, col) = self.file.of(i + di, j + dj);
                    return Sample::NoData { row, col };
                }
                h += w * z;
            }
        }
        Sample::Height(h)
    }

    /// The local raster of a grid in plain metres whose map point `origin = [north, east]`
    /// is the local origin (easting is `y`, northing `x`). `None` unless the pixels are
    /// square and every value is finite (the readers say which is not, first).
    pub fn into_local(self, origin: [f64; 2]) -> Option<Raster> {
        if (self.dx - self.dy).abs() > 1e-9 * self.dx.max(self.dy) {
            return None;
        }
        Raster::from_local(
            self.rows,
            self.cols,
            self.dx,
            self.y0 - origin[0],
            self.x0 - origin[1],
            self.z,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 columns x 2 rows of 10 x 5 map units, south row 4 5 6, north row 1 2 NaN.
    fn grid() -> MapGrid {
        MapGrid {
            rows: 2,
            cols: 3,
            dx: 10.0,
            dy: 5.0,
            x0: 105.0,
            y0: 202.5,
            z: vec![4.0, 5.0, 6.0, 1.0, 2.0, f64::NAN],
            file: FileIndex::north_up(2),
        }
    }

    #[test]
    fn bilinear_in_map_units_with_edges_held_and_nodata_named() {
        let g = grid();
        assert_eq!(g.extent(), [100.0, 130.0, 200.0, 210.0]);
        assert_eq!(g.sample(105.0, 202.5), Sample::Height(4.0));
        assert_eq!(
            g.sample(110.0, 205.0),
            Sample::Height((4.0 + 5.0 + 1.0 + 2.0) / 4.0)
        );
        assert_eq!(g.sample(100.0, 200.0), Sample::Height(4.0));
        assert_eq!(g.sample(115.0, 209.0), Sample::Height(2.0));
        // The NaN pixel is row 1 (north), column 3; its neighbours still read.
        assert_eq!(g.sample(125.0, 207.5), Sample::NoData { row: 1, col: 3 });
        assert_eq!(g.sample(118.0, 203.0), Sample::NoData { row: 1, col: 3 });
        assert_eq!(g.sample(125.0, 202.5), Sample::Height(6.0));
        assert_eq!(g.sample(99.9, 205.0), Sample::Outside);
        assert_eq!(g.sample(110.0, 210.1), Sample::Outside);
        assert_eq!(g.sample(f64::NAN, 205.0), Sample::Outside);
        assert_eq!(g.nodata_count(), 1);
        // Non-square pixels do not make a local raster.
        assert!(g.into_local([0.0; 2]).is_none());
    }
}
