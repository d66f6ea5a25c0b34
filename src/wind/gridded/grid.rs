//! A gridded 3-D wind field (from CFD, or written by a tool) with trilinear interpolation.
//!
//! The grid is regular in the local frame: north `x`, east `y`, and height `h` up (absolute,
//! the same datum as the terrain), with the velocity of the air stored as (north, east, up).
//! Points outside the grid have no data: the simulator checks at load time that the mission
//! area × flight heights are covered ([`WindGrid::check_covers`]) rather than inventing a zero.
//!
//! Near steep ground the plain trilinear stencil reaches below the ground: a CFD field holds 0
//! there, and on hill B's flanks (slope ~2 over the 2 m spacing) that pulled the wind at 5 m
//! above ground ~10 % low. With [`WindGrid::follow_terrain`] a stencil that touches a node
//! without air is replaced by terrain-following interpolation: each of the four columns is
//! read at the query's own height above ITS ground (its profile: zero at the ground, linear to
//! its lowest node with air, then the nodes), and the columns are blended bilinearly. Away from
//! the ground the plain trilinear result is used unchanged.

use super::WindError;
use crate::terrain::HeightMap;

/// A regular grid of wind vectors. Data order: east index fastest, then north, then height
/// (the VTK order of the file, whose x axis is east).
#[derive(Debug, Clone, PartialEq)]
pub struct WindGrid {
    /// `[north, east, height]` of the first point, m.
    pub origin: [f64; 3],
    /// Spacing along north, east, height, m (positive).
    pub spacing: [f64; 3],
    /// Points along north, east, height (each at least 2).
    pub dims: [usize; 3],
    /// `(north, east, up)` air velocity, m/s, `dims[0] * dims[1] * dims[2]` entries.
    pub data: Vec<[f64; 3]>,
    /// The ground under each column, when sampling follows the terrain.
    pub columns: Option<Columns>,
}

/// The ground under each grid column and its lowest node with air.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Ground height under column `(i, j)`, at `i * dims[1] + j`, m.
    ground: Vec<f64>,
    /// Lowest node `k` of the column above the ground holding a non-zero wind (`dims[2]` when
    /// none does).
    first: Vec<usize>,
}

impl WindGrid {
    /// A grid filled by `f(north, east, height) -> (north, east, up)`.
    pub fn from_fn(
        origin: [f64; 3],
        spacing: [f64; 3],
        dims: [usize; 3],
        mut f: impl FnMut(f64, f64, f64) -> [f64; 3],
    ) -> WindGrid {
        let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
        for k in 0..dims[2] {
            for i in 0..dims[0] {
                for j in 0..dims[1] {
                    data.push(f(
                        origin[0] + i as f64 * spacing[0],
                        origin[1] + j as f64 * spacing[1],
                        origin[2] + k as f64 * spacing[2],
                    ));
                }
            }
        }
        WindGrid {
            origin,
            spacing,
            dims,
            data,
            columns: None,
        }
    }

    /// Sample near the ground by following `terrain` (see the module doc): record the ground
    /// under every column and its lowest node with air.
    pub fn follow_terrain(&mut self, terrain: &dyn HeightMap) {
        let [ni, nj, nk] = self.dims;
        let mut ground = Vec::with_capacity(ni * nj);
        let mut first = Vec::with_capacity(ni * nj);
        for i in 0..ni {
            for j in 0..nj {
                let x = self.origin[0] + i as f64 * self.spacing[0];
                let y = self.origin[1] + j as f64 * self.spacing[1];
                let g = terrain.height(x, y);
                let k = (0..nk)
                    .find(|&k| {
                        let h = self.origin[2] + k as f64 * self.spacing[2];
                        h > g && self.data[self.index(i, j, k)] != [0.0; 3]
                    })
                    .unwrap_or(nk);
                ground.push(g);
                first.push(k);
            }
        }
        self.columns = Some(Columns { ground, first });
    }

    /// Column `(i, j)`'s profile at height `h`: zero at its ground, linear up to its lowest
    /// node with air, linear between nodes above.
    fn column_at(&self, c: &Columns, i: usize, j: usize, h: f64) -> [f64; 3] {
        let nk = self.dims[2];
        let col = i * self.dims[1] + j;
        let (g, kf) = (c.ground[col], c.first[col]);
        if kf >= nk {
            return [0.0; 3];
        }
        let h_first = self.origin[2] + kf as f64 * self.spacing[2];
        let vf = self.data[self.index(i, j, kf)];
        if h <= h_first {
            let s = ((h - g) / (h_first - g)).clamp(0.0, 1.0);
            return vf.map(|v| v * s);
        }
        if kf + 1 >= nk {
            return vf;
        }
        let f = ((h - self.origin[2]) / self.spacing[2]).clamp(kf as f64, (nk - 1) as f64);
        let k = (f.floor() as usize).min(nk - 2);
        let t = f - k as f64;
        let (lo, hi) = (
            self.data[self.index(i, j, k)],
            self.data[self.index(i, j, k + 1)],
        );
        [0, 1, 2].map(|a| lo[a] * (1.0 - t) + hi[a] * t)
    }

    /// Flat index of point `(i north, j east, k height)`.
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[0] + i) * self.dims[1] + j
    }

    /// `[lo, hi]` covered along axis `a` (0 north, 1 east, 2 height).
    pub fn range(&self, a: usize) -> [f64; 2] {
        [
            self.origin[a],
            self.origin[a] + (self.dims[a] - 1) as f64 * self.spacing[a],
        ]
    }

    /// Trilinear interpolation at `(north, east, height)`; `None` outside the grid (a point on
    /// the boundary is inside).
    pub fn sample(&self, x: f64, y: f64, h: f64) -> Option<[f64; 3]> {
        let p = [x, y, h];
        let mut idx = [0usize; 3];
        let mut t = [0.0; 3];
        for a in 0..3 {
            let f = (p[a] - self.origin[a]) / self.spacing[a];
            let max = (self.dims[a] - 1) as f64;
            // A hair of tolerance so that the far boundary itself counts as inside.
            if !(f >= -1e-9 && f <= max + 1e-9) {
                return None;
            }
            let f = f.clamp(0.0, max);
            let i = (f.floor() as usize).min(self.dims[a] - 2);
            idx[a] = i;
            t[a] = f - i as f64;
        }
        if let Some(c) = &self.columns {
            let col = |di: usize, dj: usize| (idx[0] + di) * self.dims[1] + idx[1] + dj;
            let touches = [(0, 0), (0, 1), (1, 0), (1, 1)]
                .iter()
                .any(|&(di, dj)| c.first[col(di, dj)] > idx[2]);
            if touches {
                let mut g = 0.0;
                let mut out = [0.0; 3];
                let w = |di: usize, dj: usize| {
                    (if di == 0 { 1.0 - t[0] } else { t[0] })
                        * (if dj == 0 { 1.0 - t[1] } else { t[1] })
                };
                for (di, dj) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    g += w(di, dj) * c.ground[col(di, dj)];
                }
                let agl = (h - g).max(0.0);
                for (di, dj) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    let wij = w(di, dj);
                    if wij == 0.0 {
                        continue;
                    }
                    let hc = c.ground[col(di, dj)] + agl;
                    let v = self.column_at(c, idx[0] + di, idx[1] + dj, hc);
                    for a in 0..3 {
                        out[a] += wij * v[a];
                    }
                }
                return Some(out);
            }
        }
        let mut out = [0.0; 3];
        for (dk, wk) in [(0, 1.0 - t[2]), (1, t[2])] {
            for (di, wi) in [(0, 1.0 - t[0]), (1, t[0])] {
                for (dj, wj) in [(0, 1.0 - t[1]), (1, t[1])] {
                    let w = wk * wi * wj;
                    if w == 0.0 {
                        continue;
                    }
                    let v = self.data[self.index(idx[0] + di, idx[1] + dj, idx[2] + dk)];
                    for c in 0..3 {
                        out[c] += w * v[c];
                    }
                }
            }
        }
        Some(out)
    }

    /// Check that every point of the area `[x_lo, x_hi] × [y_lo, y_hi]` (sampled at the grid
    /// spacing, edges included) has data at every height from `agl[0]` to `agl[1]` above the
    /// terrain; the error names the first uncovered point.
    pub fn check_covers(
        &self,
        name: &str,
        terrain: &dyn HeightMap,
        area: [f64; 4],
        agl: [f64; 2],
    ) -> Result<(), WindError> {
        let steps = |lo: f64, hi: f64, d: f64| {
            let n = ((hi - lo) / d).ceil().max(1.0) as usize;
            (0..=n).map(move |k| lo + (hi - lo) * k as f64 / n as f64)
        };
        for x in steps(area[0], area[1], self.spacing[0].min(5.0)) {
            for y in steps(area[2], area[3], self.spacing[1].min(5.0)) {
                let g = terrain.height(x, y);
                for h in [g + agl[0], g + agl[1]] {
                    if self.sample(x, y, h).is_none() {
                        return Err(WindError::NotCovered {
                            path: name.to_string(),
                            x,
                            y,
                            h,
                            x_range: self.range(0),
                            y_range: self.range(1),
                            h_range: self.range(2),
                        });
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear_grid() -> WindGrid {
        WindGrid::from_fn(
            [-10.0, -20.0, 0.0],
            [5.0, 4.0, 2.0],
            [5, 11, 6],
            |x, y, h| [0.1 * x + 0.02 * y, -0.03 * h, 0.5 + 0.001 * y],
        )
    }

    #[test]
    fn trilinear_is_exact_for_linear_fields_and_none_outside() {
        let g = linear_grid();
        let v = g.sample(1.3, 7.7, 3.1).unwrap();
        assert!((v[0] - (0.13 + 0.154)).abs() < 1e-12);
        assert!((v[1] + 0.093).abs() < 1e-12);
        assert!((v[2] - (0.5 + 0.0077)).abs() < 1e-12);
        // Corners and far boundaries are inside.
        assert!(g.sample(-10.0, -20.0, 0.0).is_some());
        assert!(g.sample(10.0, 20.0, 10.0).is_some());
        assert!(g.sample(10.01, 0.0, 1.0).is_none());
        assert!(g.sample(0.0, 0.0, -0.1).is_none());
        assert!(g.sample(f64::NAN, 0.0, 1.0).is_none());
    }

    #[test]
    fn near_steep_ground_sampling_follows_the_terrain() {
        // A 2:1 slope (hill B's flanks are that steep) under 0.4 m/s of wind at every height
        // with air, zero at and below the ground, as the CFD field stores it.
        struct Slope;
        impl HeightMap for Slope {
            fn height(&self, x: f64, _: f64) -> f64 {
                20.0 + 2.0 * x
            }
        }
        let mut g = WindGrid::from_fn(
            [-10.0, -10.0, 0.0],
            [2.0, 2.0, 1.0],
            [11, 11, 61],
            |x, y, h| {
                if h > Slope.height(x, y) {
                    [0.4, 0.0, 0.0]
                } else {
                    [0.0; 3]
                }
            },
        );
        // 2 m above the slope, between columns whose ground differs by 4 m: the stencil's
        // lower nodes on the uphill column are in the ground.
        let (x, y) = (1.3, 0.7);
        let h = Slope.height(x, y) + 2.0;
        let plain = g.sample(x, y, h).unwrap()[0];
        assert!(
            plain < 0.38,
            "the plain stencil picks up below-ground zeros: {plain}"
        );
        g.follow_terrain(&Slope);
        let follow = g.sample(x, y, h).unwrap()[0];
        assert!((follow - 0.4).abs() < 1e-9, "{follow}");
        // Far above the ground both agree; at the ground the wind is zero.
        let high = g.sample(x, y, 55.0).unwrap()[0];
        assert!((high - 0.4).abs() < 1e-12);
        let at_ground = g.sample(x, y, Slope.height(x, y)).unwrap()[0];
        assert!(at_ground.abs() < 1e-12, "{at_ground}");
        // Half a metre above ground: zero at the ground, linear to the first node with air.
        let low = g.sample(x, y, Slope.height(x, y) + 0.5).unwrap()[0];
        assert!(low > 0.0 && low < 0.4, "{low}");
    }

    #[test]
    fn coverage_check_names_the_missing_point() {
        struct Flat(f64);
        impl HeightMap for Flat {
            fn height(&self, _: f64, _: f64) -> f64 {
                self.0
            }
        }
        let g = linear_grid();
        assert!(g
            .check_covers("f.vtk", &Flat(1.0), [-10.0, 10.0, -20.0, 20.0], [0.0, 8.0])
            .is_ok());
        let e = g
            .check_covers("f.vtk", &Flat(1.0), [-10.0, 10.0, -20.0, 20.0], [0.0, 12.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.vtk") && e.contains("height 13.0"), "{e}");
        let e = g
            .check_covers("f.vtk", &Flat(1.0), [-10.0, 30.0, -20.0, 20.0], [0.0, 5.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("x = 15.0"), "{e}");
    }
}
