//! The terrain-following mesh of the flow wind: square columns on a horizontal grid over the
//! mission area and a margin, each split into the same stretched layers between its ground and
//! a flat top (σ coordinates, `z = g + s (top - g)`, `s` from 0 at the ground to 1 at the top).
//!
//! Resolution rules ([`MeshSpec::for_area`]):
//! - **Horizontal cell** `h`: half the planning cell (the smaller of the x and y widths), so
//!   that every planning cell centre is a column corner's neighbour and the ground under a
//!   planning cell is seen by four columns; never finer than the terrain's own resolution (a
//!   raster's cell: finer columns only resolve its bilinear facets).
//! - **Margin**: `max(2 × relief, 5 h)` on every side, rounded up to whole columns, where
//!   `relief` is the highest minus the lowest ground sampled over the area. The adjustment λ
//!   decays away from a hill over a distance of the order of the domain depth, and the open
//!   boundaries (λ = 0) must not sit on the hills the planner flies over.
//! - **Top**: `max(3 × relief, 10 × cruise_agl)` above the highest ground: several hill
//!   heights, so that the lid does not squeeze the flow over the crests.
//! - **Layers**: [`LAYERS`], geometrically stretched from a first layer of
//!   `min(cruise_agl / 5, depth / LAYERS)` at the lowest ground (1 m at the usual 5 m cruise),
//!   so that the log profile near the ground and the cruise height are resolved by several
//!   layers while the top stays a few wide layers.

use super::settings::FlowError;
use crate::grid::Grid;
use crate::terrain::HeightMap;

/// Vertical layers of every column.
pub const LAYERS: usize = 20;

/// Horizontal columns, in relief-lengths of margin beyond the mission area (module doc).
pub const MARGIN_RELIEFS: f64 = 2.0;

/// The least margin, in horizontal cells.
pub const MARGIN_CELLS: f64 = 5.0;

/// Depth of the domain above the highest ground, in reliefs (or [`TOP_CRUISES`] cruise
/// heights if more).
pub const TOP_RELIEFS: f64 = 3.0;

/// The least depth above the highest ground, in cruise heights.
pub const TOP_CRUISES: f64 = 10.0;

/// Ground samples per planning-cell width when measuring the area's relief.
const RELIEF_SAMPLES_PER_CELL: usize = 4;

/// The shape of a mesh before any ground is sampled on it: what [`super::mesh_bytes`] needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshSpec {
    /// Centre of column `(0, 0)`, metres (x north, y east).
    pub x0: f64,
    pub y0: f64,
    /// Horizontal cell size, metres.
    pub h: f64,
    /// Columns along x and y.
    pub nx: usize,
    pub ny: usize,
    /// Height of the flat top, metres (the terrain's datum).
    pub top: f64,
    /// Thickness of the first layer at the lowest ground, metres.
    pub first_layer: f64,
}

impl MeshSpec {
    /// Cells of the mesh, `nx · ny · LAYERS`.
    pub fn cells(&self) -> usize {
        self.nx.saturating_mul(self.ny).saturating_mul(LAYERS)
    }

    /// The mesh the resolution rules of the module doc give for a planning grid, its terrain
    /// and the cruise height.
    pub fn for_area(grid: &Grid, terrain: &dyn HeightMap, cruise_agl: f64) -> MeshSpec {
        let cell = grid.x.width().min(grid.y.width());
        let h = match terrain.resolution() {
            Some(r) if r > cell / 2.0 => r,
            _ => cell / 2.0,
        };
        let (lo, hi) = ground_range(grid, terrain);
        let relief = hi - lo;
        let margin = (MARGIN_RELIEFS * relief).max(MARGIN_CELLS * h);
        let cols = |span: f64| ((span + 2.0 * margin) / h).ceil().max(1.0) as usize;
        let (nx, ny) = (cols(grid.x.span()), cols(grid.y.span()));
        // Centred on the area, so the margin is the same on both sides.
        let x0 = 0.5 * (grid.x.lo + grid.x.hi) - 0.5 * (nx as f64 - 1.0) * h;
        let y0 = 0.5 * (grid.y.lo + grid.y.hi) - 0.5 * (ny as f64 - 1.0) * h;
        let top = hi + (TOP_RELIEFS * relief).max(TOP_CRUISES * cruise_agl);
        let depth = top - lo;
        MeshSpec {
            x0,
            y0,
            h,
            nx,
            ny,
            top,
            first_layer: (cruise_agl / 5.0).min(depth / LAYERS as f64),
        }
    }
}

/// The lowest and highest ground sampled over the planning area (four samples per cell
/// width, edges included).
fn ground_range(grid: &Grid, terrain: &dyn HeightMap) -> (f64, f64) {
    let n = |a: &crate::grid::Axis| a.n * RELIEF_SAMPLES_PER_CELL;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..=n(&grid.x) {
        let x = grid.x.lo + grid.x.span() * i as f64 / n(&grid.x) as f64;
        for j in 0..=n(&grid.y) {
            let y = grid.y.lo + grid.y.span() * j as f64 / n(&grid.y) as f64;
            let z = terrain.height(x, y);
            lo = lo.min(z);
            hi = hi.max(z);
        }
    }
    (lo, hi)
}

/// A terrain-following mesh with its ground sampled: plain data the solver reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub spec: MeshSpec,
    /// Ground height at each column centre, layout `i * ny + j`.
    pub ground: Vec<f64>,
    /// σ levels `s_0 = 0 < … < s_LAYERS = 1` of the layer interfaces.
    pub sigma: Vec<f64>,
}

impl Mesh {
    /// Samples the ground at every column centre and stretches the layers. Errors when the
    /// ground reaches the top or is not finite.
    pub fn new(spec: MeshSpec, terrain: &dyn HeightMap) -> Result<Mesh, FlowError> {
        let mut ground = Vec::with_capacity(spec.nx * spec.ny);
        for i in 0..spec.nx {
            for j in 0..spec.ny {
                let (x, y) = (spec.x0 + i as f64 * spec.h, spec.y0 + j as f64 * spec.h);
                let z = terrain.height(x, y);
                if !(z.is_finite() && z < spec.top) {
                    return Err(FlowError::Ground {
                        x,
                        y,
                        z,
                        top: spec.top,
                    });
                }
                ground.push(z);
            }
        }
        let lowest = ground.iter().copied().fold(f64::INFINITY, f64::min);
        let sigma = stretched_levels(spec.first_layer / (spec.top - lowest), LAYERS);
        Ok(Mesh {
            spec,
            ground,
            sigma,
        })
    }

    /// Columns along x.
    pub fn nx(&self) -> usize {
        self.spec.nx
    }

    /// Columns along y.
    pub fn ny(&self) -> usize {
        self.spec.ny
    }

    /// Layers per column.
    pub fn nz(&self) -> usize {
        self.sigma.len() - 1
    }

    /// Index of column `(i, j)`.
    #[inline]
    pub fn col(&self, i: usize, j: usize) -> usize {
        i * self.spec.ny + j
    }

    /// Index of cell `(i, j, k)`: columns in order, layers contiguous within a column.
    #[inline]
    pub fn cell(&self, i: usize, j: usize, k: usize) -> usize {
        self.col(i, j) * self.nz() + k
    }

    /// Depth of column `c` from its ground to the top, metres.
    #[inline]
    pub fn depth(&self, c: usize) -> f64 {
        self.spec.top - self.ground[c]
    }

    /// Thickness of layer `k` in column `c`, metres.
    #[inline]
    pub fn dz(&self, c: usize, k: usize) -> f64 {
        self.depth(c) * (self.sigma[k + 1] - self.sigma[k])
    }

    /// Height above ground of the centre of layer `k` in column `c`, metres.
    #[inline]
    pub fn centre_agl(&self, c: usize, k: usize) -> f64 {
        self.depth(c) * 0.5 * (self.sigma[k] + self.sigma[k + 1])
    }

    /// Height above ground of interface `k` (0 the ground, `nz` the top) in column `c`.
    #[inline]
    pub fn level_agl(&self, c: usize, k: usize) -> f64 {
        self.depth(c) * self.sigma[k]
    }

    /// The ground slope `[∂g/∂x, ∂g/∂y]` at column `(i, j)`: central differences of the
    /// column grounds, one-sided at the mesh's edges.
    pub fn ground_slope(&self, i: usize, j: usize) -> [f64; 2] {
        let g = |i: usize, j: usize| self.ground[self.col(i, j)];
        let d = |lo: usize, hi: usize| ((hi - lo) as f64 * self.spec.h).max(f64::MIN_POSITIVE);
        let (il, ih) = (i.saturating_sub(1), (i + 1).min(self.nx() - 1));
        let (jl, jh) = (j.saturating_sub(1), (j + 1).min(self.ny() - 1));
        let sx = if ih > il {
            (g(ih, j) - g(il, j)) / d(il, ih)
        } else {
            0.0
        };
        let sy = if jh > jl {
            (g(i, jh) - g(i, jl)) / d(jl, jh)
        } else {
            0.0
        };
        [sx, sy]
    }
}

/// `n + 1` σ levels from 0 to 1 whose first step is `first` (as a fraction of the depth) and
/// whose steps grow by a constant ratio (found by bisection); uniform when `first ≥ 1/n`.
pub fn stretched_levels(first: f64, n: usize) -> Vec<f64> {
    let uniform = 1.0 / n as f64;
    let ratio = if first.is_nan() || first <= 0.0 || first >= uniform {
        1.0
    } else {
        // Σ_{k<n} first·r^k = 1: the sum grows with r, from n·first < 1 at r = 1.
        let sum = |r: f64| first * (0..n).map(|k| r.powi(k as i32)).sum::<f64>();
        let (mut lo, mut hi) = (1.0, 2.0);
        while sum(hi) < 1.0 {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if sum(mid) < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let step0 = if ratio == 1.0 { uniform } else { first };
    let mut s = Vec::with_capacity(n + 1);
    let mut z = 0.0;
    s.push(0.0);
    for k in 0..n {
        z += step0 * ratio.powi(k as i32);
        s.push(z);
    }
    // Exactly 1 at the top, whatever the rounding of the sum.
    let last = s[n];
    for v in &mut s {
        *v /= last;
    }
    s
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::grid::Axis;
    use crate::terrain::AnalyticTerrain;

    /// The paper's 200 m square of 10 m cells (the flow tests' area too).
    pub(in crate::wind::flow) fn grid() -> Grid {
        Grid {
            x: Axis::new(-100.0, 100.0, 20),
            y: Axis::new(-100.0, 100.0, 20),
            psi: Axis::new(0.0, 360.0, 4),
            rate: Axis::new(-1.0, 1.0, 1),
        }
    }

    #[test]
    fn levels_start_with_the_first_layer_and_end_at_one() {
        let s = stretched_levels(0.02, 20);
        assert_eq!(s.len(), 21);
        assert_eq!(s[0], 0.0);
        assert_eq!(s[20], 1.0);
        assert!((s[1] - 0.02).abs() < 1e-9, "{}", s[1]);
        for k in 1..20 {
            assert!(s[k + 1] - s[k] > s[k] - s[k - 1], "steps grow");
        }
        let u = stretched_levels(0.5, 4);
        assert!((u[1] - 0.25).abs() < 1e-15 && (u[3] - 0.75).abs() < 1e-15);
    }

    #[test]
    fn flat_area_gets_half_cells_a_margin_and_a_lid() {
        let s = MeshSpec::for_area(&grid(), &AnalyticTerrain::flat(3.0), 5.0);
        assert_eq!(s.h, 5.0);
        // No relief: the margin is 5 cells each side, 200 m + 50 m over 5 m cells.
        assert_eq!((s.nx, s.ny), (50, 50));
        assert!((s.x0 - (-122.5)).abs() < 1e-12, "{}", s.x0);
        assert_eq!(s.top, 53.0);
        assert_eq!(s.first_layer, 1.0);
        let m = Mesh::new(s, &AnalyticTerrain::flat(3.0)).unwrap();
        assert!((m.dz(0, 0) - 1.0).abs() < 1e-9);
        assert!((m.level_agl(7, LAYERS) - 50.0).abs() < 1e-9);
        assert_eq!(m.ground_slope(10, 10), [0.0, 0.0]);
    }

    #[test]
    fn ground_above_the_top_is_refused() {
        let mut s = MeshSpec::for_area(&grid(), &AnalyticTerrain::flat(0.0), 5.0);
        s.top = -1.0;
        let e = Mesh::new(s, &AnalyticTerrain::flat(0.0)).unwrap_err();
        assert!(e.to_string().contains("top"), "{e}");
    }
}
