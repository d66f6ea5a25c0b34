//! The state grid (spec "State grid"): four axes X, Y, ψ, ψ̇, each `[lo, hi)` split into `n`
//! equal cells, and the flat state index `s = ((ix*ny + iy)*npsi + ipsi)*nrate + irate`.
//!
//! Axis values are kept in the mission's units (metres, degrees, degrees per second) because
//! the spec computes cell indices in those units, so that a heading of exactly 180° lands in
//! ψ cell 10 of the paper grid whatever the floating-point path.

use serde::{Deserialize, Serialize};

/// Tolerance added before flooring a cell coordinate (spec: `floor((v - lo)/w + 1e-9)`).
pub const INDEX_EPS: f64 = 1e-9;

/// `u.floor() as i64` without a libm call (on targets without a rounding instruction `floor`
/// is a function call, and the planner floors twice per sub-step). Exact: truncation, minus one
/// for negative non-integers; saturates like `as i64` (and NaN gives 0, like `as i64`).
#[inline]
pub fn floor_i64(u: f64) -> i64 {
    let t = u as i64;
    t.saturating_sub(i64::from(u < t as f64))
}

/// One axis `[lo, hi)` split into `n` equal cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub n: usize,
}

impl Axis {
    /// An axis; callers (mission validation) guarantee `lo < hi`, `n > 0`, both finite.
    pub fn new(lo: f64, hi: f64, n: usize) -> Self {
        debug_assert!(lo < hi && n > 0);
        Axis { lo, hi, n }
    }

    /// Width of one cell.
    pub fn width(&self) -> f64 {
        (self.hi - self.lo) / self.n as f64
    }

    /// Length of the whole axis, `hi - lo`.
    pub fn span(&self) -> f64 {
        self.hi - self.lo
    }

    /// Centre of cell `i`: `lo + (i + 0.5) w`.
    pub fn centre(&self, i: usize) -> f64 {
        self.lo + (i as f64 + 0.5) * self.width()
    }

    /// Lower edge of cell `i`: `lo + i w`.
    pub fn cell_lo(&self, i: usize) -> f64 {
        self.lo + i as f64 * self.width()
    }

    /// The unbounded cell coordinate of `v`: `floor((v - lo)/w + 1e-9)`; may be negative or
    /// `>= n` for values outside the axis.
    pub fn raw_index(&self, v: f64) -> i64 {
        floor_i64((v - self.lo) / self.width() + INDEX_EPS)
    }

    /// The cell holding `v`, or `None` outside `[lo, hi)` (and for NaN).
    pub fn index_of(&self, v: f64) -> Option<usize> {
        if !v.is_finite() {
            return None;
        }
        let i = self.raw_index(v);
        (0..self.n as i64).contains(&i).then_some(i as usize)
    }

    /// The cell holding `v`, clamped to the edge cells (used for the saturating ψ̇ axis and for
    /// "a point outside the area uses the nearest cell").
    pub fn clamped_index(&self, v: f64) -> usize {
        if v.is_nan() {
            return 0;
        }
        self.raw_index(v).clamp(0, self.n as i64 - 1) as usize
    }
}

/// A ψ axis spanning exactly 360° wraps around (spec); any other does not.
pub fn psi_axis_wraps(psi: &Axis) -> bool {
    (psi.span() - 360.0).abs() < 1e-9
}

/// The four-axis state grid. `psi` is in degrees, `rate` in degrees per second.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub x: Axis,
    pub y: Axis,
    pub psi: Axis,
    pub rate: Axis,
}

impl Grid {
    /// The paper's grid (section V-A; spec "The paper's scenario"), the grid of
    /// `mission/paper-hills.toml`: 20 × 20 cells over [-100, 100)² m, ψ in [90°, 270°) in 20,
    /// the yaw rate in [-3, 3) °/s in 7 (56 000 states). The one copy the tests, benchmarks
    /// and examples build the paper's problem from without reading the mission file.
    pub const PAPER: Grid = Grid {
        x: Axis {
            lo: -100.0,
            hi: 100.0,
            n: 20,
        },
        y: Axis {
            lo: -100.0,
            hi: 100.0,
            n: 20,
        },
        psi: Axis {
            lo: 90.0,
            hi: 270.0,
            n: 20,
        },
        rate: Axis {
            lo: -3.0,
            hi: 3.0,
            n: 7,
        },
    };
}

/// A state's cell indices `[ix, iy, ipsi, irate]`.
pub type Cell = [usize; 4];

impl Grid {
    /// Number of states `nx * ny * npsi * nrate`.
    pub fn len(&self) -> usize {
        self.x.n * self.y.n * self.psi.n * self.rate.n
    }

    /// Always false for a validated grid; present for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of x-y cells `nx * ny`.
    pub fn xy_len(&self) -> usize {
        self.x.n * self.y.n
    }

    /// Whether the ψ axis wraps (spans exactly 360°).
    pub fn psi_wraps(&self) -> bool {
        psi_axis_wraps(&self.psi)
    }

    /// Flat state index `((ix*ny + iy)*npsi + ipsi)*nrate + irate`.
    pub fn index(&self, c: Cell) -> usize {
        ((c[0] * self.y.n + c[1]) * self.psi.n + c[2]) * self.rate.n + c[3]
    }

    /// Inverse of [`Grid::index`].
    pub fn cell(&self, s: usize) -> Cell {
        let irate = s % self.rate.n;
        let r = s / self.rate.n;
        let ipsi = r % self.psi.n;
        let r = r / self.psi.n;
        let iy = r % self.y.n;
        let ix = r / self.y.n;
        [ix, iy, ipsi, irate]
    }

    /// Flat x-y cell index `ix*ny + iy` (the layout of per-cell wind and terrain tables).
    pub fn xy_index(&self, ix: usize, iy: usize) -> usize {
        ix * self.y.n + iy
    }

    /// Cell centres `(x, y, ψ°, ψ̇°/s)` of a state.
    pub fn centre(&self, c: Cell) -> [f64; 4] {
        [
            self.x.centre(c[0]),
            self.y.centre(c[1]),
            self.psi.centre(c[2]),
            self.rate.centre(c[3]),
        ]
    }

    /// The ψ cell of a heading in degrees: wrapped into the axis when it spans 360°, `None`
    /// outside a non-wrapping axis.
    pub fn psi_index(&self, psi_deg: f64) -> Option<usize> {
        if self.psi_wraps() {
            let v = self.psi.lo + (psi_deg - self.psi.lo).rem_euclid(360.0);
            Some(self.psi.clamped_index(v))
        } else {
            self.psi.index_of(psi_deg)
        }
    }

    /// The state cell holding a point, with the spec's rules: `None` when x or y is outside
    /// the area or ψ is outside a non-wrapping axis; ψ̇ saturates to the edge cells.
    pub fn locate(&self, x: f64, y: f64, psi_deg: f64, rate_deg_s: f64) -> Option<Cell> {
        Some([
            self.x.index_of(x)?,
            self.y.index_of(y)?,
            self.psi_index(psi_deg)?,
            self.rate.clamped_index(rate_deg_s),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_i64_is_floor() {
        for u in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999999,
            -2.000001,
            1e15 + 0.5,
            -7.0,
            1e300,
            -1e300,
        ] {
            assert_eq!(floor_i64(u), u.floor() as i64, "{u}");
        }
        assert_eq!(floor_i64(f64::NAN), 0);
    }

    #[test]
    fn heading_180_is_psi_cell_10_in_the_paper_grid() {
        assert_eq!(Grid::PAPER.psi.index_of(180.0), Some(10));
    }

    #[test]
    fn boundary_belongs_to_upper_cell_and_hi_is_outside() {
        let g = Grid::PAPER;
        assert_eq!(g.x.index_of(-100.0), Some(0));
        assert_eq!(g.x.index_of(-90.0), Some(1));
        assert_eq!(g.x.index_of(99.999), Some(19));
        assert_eq!(g.x.index_of(100.0), None);
        assert_eq!(g.x.index_of(-100.001), None);
        assert_eq!(g.x.index_of(f64::NAN), None);
    }

    #[test]
    fn index_round_trips_and_follows_spec_order() {
        let g = Grid::PAPER;
        assert_eq!(g.len(), 56_000);
        assert_eq!(g.index([0, 0, 0, 1]), 1);
        assert_eq!(g.index([0, 0, 1, 0]), 7);
        assert_eq!(g.index([0, 1, 0, 0]), 140);
        assert_eq!(g.index([1, 0, 0, 0]), 2800);
        for s in [0, 1, 139, 2801, 55_999] {
            assert_eq!(g.index(g.cell(s)), s);
        }
    }

    #[test]
    fn centres_are_mid_cell() {
        let g = Grid::PAPER;
        assert_eq!(g.centre([0, 19, 10, 3]), [-95.0, 95.0, 184.5, 0.0]);
    }

    #[test]
    fn locate_saturates_rate_and_rejects_out_of_range_heading() {
        let g = Grid::PAPER;
        assert_eq!(g.locate(95.0, 5.0, 180.0, 10.0), Some([19, 10, 10, 6]));
        assert_eq!(g.locate(95.0, 5.0, 180.0, -10.0), Some([19, 10, 10, 0]));
        assert_eq!(g.locate(95.0, 5.0, 80.0, 0.0), None);
        assert_eq!(g.locate(100.0, 5.0, 180.0, 0.0), None);
    }

    #[test]
    fn wrapping_psi_axis_wraps() {
        let mut g = Grid::PAPER;
        g.psi = Axis::new(0.0, 360.0, 36);
        assert!(g.psi_wraps());
        assert_eq!(g.psi_index(365.0), Some(0));
        assert_eq!(g.psi_index(-5.0), Some(35));
        assert!(!Grid::PAPER.psi_wraps());
    }
}
