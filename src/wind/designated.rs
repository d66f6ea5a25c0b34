//! The designated planning wind of paper section IV, read as the spec's "Designated wind"
//! section fixes it, as a per-cell field ([`CellWind`]).

use super::flow::{designate_flow, FlowError, FlowSettings};
use super::{CellWind, WindRule};
use crate::grid::Grid;
use crate::terrain::HeightMap;

/// Sample spacing along the main-flow line when the terrain has no finer resolution, metres.
pub const SAMPLE_STEP: f64 = 1.0;

/// On a raster, a peak less than this far above the higher of the two valleys beside it is
/// noise and is ignored (spec), metres.
pub const RASTER_PROMINENCE: f64 = 0.5;

/// Slack, in units of the sample index, when deciding whether a sample lies in the closed
/// area: it keeps a sample that lands on the boundary up to rounding (the paper's `x = ±100`).
const INDEX_SLACK: f64 = 1e-9;

/// The designated wind of a rule over a grid: the paper's rules ([`designate_paper`]) or the
/// flow wind ([`super::flow::designate_flow`], which reads `flow` and may fail).
pub fn designate(
    rule: &WindRule,
    grid: &Grid,
    terrain: &dyn HeightMap,
    flow: &FlowSettings,
) -> Result<CellWind, FlowError> {
    match *rule {
        WindRule::Flow { speed, towards_deg } => {
            designate_flow(speed, towards_deg, grid, terrain, flow)
        }
        WindRule::Uniform { .. } | WindRule::Terrain { .. } => {
            Ok(designate_paper(rule, grid, terrain))
        }
    }
}

/// The designated wind of one of the paper's rules over a grid (paper section IV, spec
/// "Designated wind"); horizontal (`w = 0`).
///
/// - `uniform`: `f = U w` in every cell.
/// - `terrain`: for every cell centre `c`, `Zg` is sampled at `c + k δ w` for every integer
///   `k` whose point lies in the closed area `[lo, hi]` in x and y, with `δ = 1 m` or the
///   terrain's resolution if finer. A peak is a sample with a sample on each side that is
///   strictly higher than both; on a raster (a terrain with a resolution) a peak less than
///   0.5 m above the higher of the two valleys beside it is ignored. The cell is calm
///   (`f = 0`) iff there is a peak strictly upwind (`k < 0`) and `Zg(c)` is lower than the
///   nearest such peak; otherwise `f = U w`.
/// - `flow`: not a paper rule; its free stream uniformly (what [`designate`] never returns
///   for it: callers that only need the paper's rules, such as the lee test of the wind
///   learning, read this).
pub fn designate_paper(rule: &WindRule, grid: &Grid, terrain: &dyn HeightMap) -> CellWind {
    let w = rule.direction();
    let free = [rule.speed() * w[0], rule.speed() * w[1]];
    match rule {
        WindRule::Uniform { .. } | WindRule::Flow { .. } => CellWind::uniform(grid, free),
        WindRule::Terrain { .. } => {
            let delta = match terrain.resolution() {
                Some(r) if r > 0.0 && r < SAMPLE_STEP => r,
                _ => SAMPLE_STEP,
            };
            let on_raster = terrain.resolution().is_some();
            let mut f = Vec::with_capacity(grid.xy_len());
            let mut heights = Vec::new();
            for ix in 0..grid.x.n {
                for iy in 0..grid.y.n {
                    let c = [grid.x.centre(ix), grid.y.centre(iy)];
                    let centre = sample_line(grid, terrain, c, w, delta, &mut heights);
                    let calm = in_lee(&heights, centre, on_raster);
                    f.push(if calm { [0.0, 0.0] } else { free });
                }
            }
            let vertical = vec![0.0; f.len()];
            CellWind {
                x: grid.x,
                y: grid.y,
                f,
                w: vertical,
            }
        }
    }
}

/// Fills `heights` with `Zg(c + k δ w)` for every `k` whose point lies in the closed area,
/// in increasing `k`, and returns the position of `k = 0` in it.
fn sample_line(
    grid: &Grid,
    terrain: &dyn HeightMap,
    c: [f64; 2],
    w: [f64; 2],
    delta: f64,
    heights: &mut Vec<f64>,
) -> usize {
    let (mut k_lo, mut k_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (axis, ci, wi) in [(&grid.x, c[0], w[0]), (&grid.y, c[1], w[1])] {
        if wi.abs() < 1e-15 {
            continue; // c is inside the area on this axis and the line does not move along it
        }
        let a = (axis.lo - ci) / (delta * wi);
        let b = (axis.hi - ci) / (delta * wi);
        k_lo = k_lo.max(a.min(b));
        k_hi = k_hi.min(a.max(b));
    }
    let k_min = (k_lo - INDEX_SLACK).ceil() as i64;
    let k_max = (k_hi + INDEX_SLACK).floor() as i64;
    heights.clear();
    for k in k_min..=k_max {
        let s = k as f64 * delta;
        heights.push(terrain.height(c[0] + s * w[0], c[1] + s * w[1]));
    }
    (-k_min) as usize
}

/// The calm decision on one sampled line: is `heights[centre]` lower than the nearest peak
/// strictly upwind (at a smaller index)?
fn in_lee(z: &[f64], centre: usize, on_raster: bool) -> bool {
    // A peak at j needs samples at j-1 and j+1; j < centre keeps it strictly upwind.
    for j in (1..centre).rev() {
        if is_peak(z, j, on_raster) {
            return z[centre] < z[j];
        }
    }
    false
}

/// Whether sample `j` (with a neighbour on each side) is a peak: strictly higher than both
/// neighbours, and on a raster at least [`RASTER_PROMINENCE`] above the higher of the two
/// valleys beside it. A valley is where the line stops descending from the peak (or the last
/// sample of the line).
fn is_peak(z: &[f64], j: usize, on_raster: bool) -> bool {
    if !(z[j] > z[j - 1] && z[j] > z[j + 1]) {
        return false;
    }
    if !on_raster {
        return true;
    }
    let mut l = j;
    while l > 0 && z[l - 1] <= z[l] {
        l -= 1;
    }
    let mut r = j;
    while r + 1 < z.len() && z[r + 1] <= z[r] {
        r += 1;
    }
    z[j] - z[l].max(z[r]) >= RASTER_PROMINENCE
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;
    use crate::terrain::{AnalyticTerrain, Hill};

    fn paper_grid() -> Grid {
        Grid {
            x: Axis::new(-100.0, 100.0, 20),
            y: Axis::new(-100.0, 100.0, 20),
            psi: Axis::new(90.0, 270.0, 20),
            rate: Axis::new(-3.0, 3.0, 7),
        }
    }

    fn hill(x: f64, y: f64, radius: f64, height: f64) -> Hill {
        Hill {
            name: String::new(),
            x,
            y,
            radius,
            height,
        }
    }

    fn paper_terrain() -> AnalyticTerrain {
        AnalyticTerrain {
            base: 0.0,
            slope_x: 0.03,
            slope_y: 0.0,
            x0: -100.0,
            y0: 0.0,
            hills: vec![hill(0.0, 0.0, 50.0, 30.0), hill(-20.0, 20.0, 15.0, 40.0)],
        }
    }

    fn terrain(rule: &str) -> WindRule {
        rule.parse().unwrap()
    }

    /// A height map from a closure, optionally pretending to be a raster of resolution `res`.
    struct Ground<F: std::ops::Fn(f64, f64) -> f64 + Send + Sync>(F, Option<f64>);
    impl<F: std::ops::Fn(f64, f64) -> f64 + Send + Sync> HeightMap for Ground<F> {
        fn height(&self, x: f64, y: f64) -> f64 {
            (self.0)(x, y)
        }
        fn resolution(&self) -> Option<f64> {
            self.1
        }
    }

    #[test]
    fn paper_scenario_has_88_calm_cells_of_400() {
        let g = paper_grid();
        let f = designate_paper(&terrain("terrain:0.4"), &g, &paper_terrain());
        assert_eq!(f.cells().len(), 400);
        assert_eq!(f.calm_cells(), 88);
        for c in f.cells() {
            assert!(*c == [0.0, 0.0] || *c == [0.4, 0.0], "{c:?}");
        }
        // The windward side of hill A is in the free stream, the lee right behind its top
        // (downwind is +x) is calm.
        assert!(!f.is_calm(g.x.index_of(-35.0).unwrap(), g.y.index_of(5.0).unwrap()));
        assert!(f.is_calm(g.x.index_of(15.0).unwrap(), g.y.index_of(5.0).unwrap()));
        // Far from the hills the slope rises steadily downwind: no peak, free stream.
        assert!(!f.is_calm(19, 0));
    }

    #[test]
    fn uniform_rule_is_u_w_everywhere() {
        let g = paper_grid();
        let f = designate_paper(&terrain("uniform:0.2:90"), &g, &paper_terrain());
        assert!(f.cells().iter().all(|c| *c == [0.0, 0.2]));
        assert_eq!(f.calm_cells(), 0);
        let f = designate_paper(&terrain("uniform:0"), &g, &paper_terrain());
        assert_eq!(f.calm_cells(), 400);
    }

    #[test]
    fn at_uses_the_cell_and_the_nearest_cell_outside() {
        let g = paper_grid();
        let mut cells = vec![[0.0, 0.0]; 400];
        cells[g.xy_index(19, 0)] = [1.0, 2.0];
        cells[g.xy_index(3, 4)] = [5.0, 6.0];
        let f = CellWind::from_cells(&g, cells).unwrap();
        assert_eq!(f.at(-65.0, -55.0), [5.0, 6.0]);
        assert_eq!(f.at(-70.0, -60.0), [5.0, 6.0]); // lower cell boundary belongs to the cell
        assert_eq!(f.at(500.0, -500.0), [1.0, 2.0]);
        assert_eq!(f.at(100.0, -100.0), [1.0, 2.0]);
        assert!(CellWind::from_cells(&g, vec![[0.0, 0.0]; 3]).is_none());
    }

    /// A 1-D grid line along x: 10 cells of 10 m in x, one cell in y.
    fn line_grid() -> Grid {
        Grid {
            x: Axis::new(0.0, 100.0, 10),
            y: Axis::new(0.0, 10.0, 1),
            psi: Axis::new(0.0, 360.0, 4),
            rate: Axis::new(-1.0, 1.0, 1),
        }
    }

    fn calm_pattern(f: &CellWind) -> Vec<bool> {
        (0..f.nx()).map(|ix| f.is_calm(ix, 0)).collect()
    }

    #[test]
    fn branch_no_upwind_peak_is_free_stream() {
        // Rising ground all the way downwind: no peak at all.
        let t = Ground(|x: f64, _y: f64| 0.1 * x, None);
        let f = designate_paper(&terrain("terrain:0.4"), &line_grid(), &t);
        assert_eq!(f.calm_cells(), 0);
    }

    #[test]
    fn branch_lower_than_the_upwind_peak_is_calm_and_higher_is_free() {
        // A tent peak at x = 30 (height 10), then a slope rising to 16 at x = 100.
        let t = Ground(
            |x: f64, _y: f64| {
                if x <= 30.0 {
                    x / 3.0
                } else if x <= 50.0 {
                    10.0 - (x - 30.0) / 2.0
                } else {
                    (x - 50.0) * 16.0 / 50.0
                }
            },
            None,
        );
        let f = designate_paper(&terrain("terrain:0.4"), &line_grid(), &t);
        // Centres 5, 15, 25: no peak upwind. 35..95: peak at 30 upwind; calm while Zg < 10,
        // i.e. until x = 81.25 on the far slope (85 has 11.2, 95 has 14.4).
        assert_eq!(
            calm_pattern(&f),
            [false, false, false, true, true, true, true, true, false, false]
        );
        assert_eq!(f.at_cell(9, 0), [0.4, 0.0]);
    }

    #[test]
    fn branch_the_nearest_upwind_peak_decides() {
        // A high peak at x = 20 (height 20), a low peak at x = 60 (height 5), flat 0 between.
        let t = Ground(
            |x: f64, _y: f64| {
                let tent = |c: f64, h: f64| (h - (x - c).abs() * h / 5.0).max(0.0);
                tent(20.0, 20.0) + tent(60.0, 5.0)
            },
            None,
        );
        let f = designate_paper(&terrain("terrain:0.4"), &line_grid(), &t);
        // Centre 65 (height 0) is behind the low peak at 60 -> calm. Centre 55 (height 0) is
        // behind the high one -> calm. Centre 75 is behind 60 -> calm (0 < 5).
        let p = calm_pattern(&f);
        assert_eq!(
            p,
            [false, false, true, true, true, true, true, true, true, true]
        );
        // Now make the far cells higher than the low peak but lower than the high one: the
        // nearest (low) peak decides, so they are free.
        let t2 = Ground(
            |x: f64, _y: f64| {
                let tent = |c: f64, h: f64| (h - (x - c).abs() * h / 5.0).max(0.0);
                tent(20.0, 20.0) + tent(60.0, 5.0) + if x > 70.0 { 8.0 } else { 0.0 }
            },
            None,
        );
        let p2 = calm_pattern(&designate_paper(&terrain("terrain:0.4"), &line_grid(), &t2));
        assert_eq!(
            p2,
            [false, false, true, true, true, true, true, false, false, false]
        );
    }

    #[test]
    fn branch_equal_height_is_not_calm_and_plateau_is_not_a_peak() {
        // A mesa: flat top from 20 to 40 at height 10: no sample is strictly higher than both
        // neighbours, so no peak; everything is free stream.
        let mesa = Ground(
            |x: f64, _y: f64| {
                if (20.0..=40.0).contains(&x) {
                    10.0
                } else {
                    0.0
                }
            },
            None,
        );
        assert_eq!(
            designate_paper(&terrain("terrain:0.4"), &line_grid(), &mesa).calm_cells(),
            0
        );
        // A peak at 30 of height 10 and a cell centre at exactly the same height: not calm.
        let t = Ground(
            |x: f64, _y: f64| {
                if x <= 30.0 {
                    x / 3.0
                } else if x < 50.0 {
                    0.0
                } else {
                    10.0
                }
            },
            None,
        );
        let p = calm_pattern(&designate_paper(&terrain("terrain:0.4"), &line_grid(), &t));
        assert_eq!(
            p,
            [false, false, false, true, true, false, false, false, false, false]
        );
    }

    #[test]
    fn branch_a_peak_on_the_area_edge_has_no_outer_neighbour() {
        // The ground falls from x = 0 on: the highest sample is on the boundary, where it has
        // no upwind neighbour, so it is not a peak.
        let t = Ground(|x: f64, _y: f64| 100.0 - x, None);
        assert_eq!(
            designate_paper(&terrain("terrain:0.4"), &line_grid(), &t).calm_cells(),
            0
        );
        // The same ground with a peak 1 m inside the area is a peak.
        let t = Ground(|x: f64, _y: f64| 100.0 - (x - 1.0).abs(), None);
        assert_eq!(
            designate_paper(&terrain("terrain:0.4"), &line_grid(), &t).calm_cells(),
            10
        );
    }

    #[test]
    fn branch_raster_prominence_rule_ignores_small_bumps() {
        // A 0.4 m bump at x = 30 on flat ground: a peak on analytic terrain, noise on a
        // raster. A 0.6 m bump counts on both.
        let bump = |h: f64| move |x: f64, _y: f64| (h - (x - 30.0).abs() * h / 2.0).max(0.0);
        let g = line_grid();
        let rule = terrain("terrain:0.4");
        assert_eq!(
            designate_paper(&rule, &g, &Ground(bump(0.4), None)).calm_cells(),
            7
        );
        assert_eq!(
            designate_paper(&rule, &g, &Ground(bump(0.4), Some(1.0))).calm_cells(),
            0
        );
        assert_eq!(
            designate_paper(&rule, &g, &Ground(bump(0.6), Some(1.0))).calm_cells(),
            7
        );
    }

    #[test]
    fn branch_raster_prominence_uses_the_higher_valley() {
        // Up from 0 to 5 m at x = 30, down to 4.7 m at x = 31, then flat: 5 m above the
        // valley upwind but only 0.3 m above the one downwind, so on a raster it is noise.
        let step = |x: f64, _y: f64| {
            if x <= 20.0 {
                0.0
            } else if x <= 30.0 {
                (x - 20.0) / 2.0
            } else if x <= 31.0 {
                5.0 - 0.3 * (x - 30.0)
            } else {
                4.7
            }
        };
        let g = line_grid();
        let rule = terrain("terrain:0.4");
        assert_eq!(
            designate_paper(&rule, &g, &Ground(step, None)).calm_cells(),
            7
        );
        assert_eq!(
            designate_paper(&rule, &g, &Ground(step, Some(1.0))).calm_cells(),
            0
        );
    }

    #[test]
    fn raster_resolution_finer_than_a_metre_sets_the_step() {
        // A spike only 0.5 m wide at x = 30.25: the 1 m samples miss it, 0.25 m samples hit it.
        let spike = |x: f64, _y: f64| if (x - 30.25).abs() < 0.1 { 5.0 } else { 0.0 };
        let g = line_grid();
        let rule = terrain("terrain:0.4");
        assert_eq!(
            designate_paper(&rule, &g, &Ground(spike, Some(2.0))).calm_cells(),
            0
        );
        assert_eq!(
            designate_paper(&rule, &g, &Ground(spike, Some(0.25))).calm_cells(),
            7
        );
    }

    #[test]
    fn wind_towards_minus_x_looks_the_other_way() {
        // Tent peak at x = 30: with wind towards -x the lee is at x < 30.
        let t = Ground(|x: f64, _y: f64| (10.0 - (x - 30.0).abs()).max(0.0), None);
        let f = designate_paper(&terrain("terrain:0.4:180"), &line_grid(), &t);
        assert_eq!(
            calm_pattern(&f),
            [true, true, true, false, false, false, false, false, false, false]
        );
        assert_eq!(f.at_cell(5, 0), [-0.4, 0.0]);
    }

    #[test]
    fn rotating_terrain_and_wind_by_90_degrees_rotates_the_pattern() {
        // Rotate the paper terrain by +90° (x north → y east): a point (x, y) of the rotated
        // terrain has the height of the paper terrain at (y, -x). The wind rotates from +x to
        // +y. Cell (ix, iy) of the rotated field matches cell (iy, n-1-ix) of the original.
        let g = paper_grid();
        let base = paper_terrain();
        let original = designate_paper(&terrain("terrain:0.4:0"), &g, &base);
        let base2 = base.clone();
        let rotated_terrain = Ground(move |x: f64, y: f64| base2.height(y, -x), None);
        let rotated = designate_paper(&terrain("terrain:0.4:90"), &g, &rotated_terrain);
        assert_eq!(rotated.calm_cells(), 88);
        for ix in 0..20 {
            for iy in 0..20 {
                assert_eq!(
                    rotated.is_calm(ix, iy),
                    original.is_calm(iy, 19 - ix),
                    "cell ({ix}, {iy})"
                );
            }
        }
        assert!(rotated
            .cells()
            .iter()
            .all(|c| *c == [0.0, 0.0] || *c == [0.0, 0.4]));
    }

    #[test]
    fn diagonal_wind_samples_stay_inside_the_closed_area() {
        // Peak along the diagonal: wind towards 45° over a ridge across it.
        let g = paper_grid();
        let ridge = Ground(
            |x: f64, y: f64| (10.0 - ((x + y) / 2f64.sqrt()).abs()).max(0.0),
            None,
        );
        let f = designate_paper(&terrain("terrain:0.4:45"), &g, &ridge);
        // Every cell centre with x + y > 0 and ridge height below the top is calm, provided
        // its upwind line crosses the ridge top inside the area (it does for all of them,
        // as the line through the centre in direction (1,1) meets x + y = 0 inside).
        for ix in 0..20 {
            for iy in 0..20 {
                let (x, y) = (g.x.centre(ix), g.y.centre(iy));
                let expect = x + y > 1.5; // the sampled top is within 1/sqrt(2) m of x+y=0
                assert_eq!(f.is_calm(ix, iy), expect, "cell ({ix}, {iy}) at ({x}, {y})");
            }
        }
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use crate::grid::Axis;
    use crate::terrain::{AnalyticTerrain, Hill};
    use proptest::prelude::*;

    fn grid(n: usize) -> Grid {
        Grid {
            x: Axis::new(-50.0, 50.0, n),
            y: Axis::new(-50.0, 50.0, n),
            psi: Axis::new(0.0, 360.0, 8),
            rate: Axis::new(-1.0, 1.0, 3),
        }
    }

    fn hills() -> impl Strategy<Value = Vec<Hill>> {
        prop::collection::vec(
            (-45.0..45.0f64, -45.0..45.0f64, 5.0..30.0f64, 1.0..30.0f64).prop_map(
                |(x, y, radius, height)| Hill {
                    name: String::new(),
                    x,
                    y,
                    radius,
                    height,
                },
            ),
            0..4,
        )
    }

    fn terrain(hills: Vec<Hill>, slope: f64) -> AnalyticTerrain {
        AnalyticTerrain {
            base: 0.0,
            slope_x: slope,
            slope_y: -slope / 2.0,
            x0: 0.0,
            y0: 0.0,
            hills,
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Mirroring the terrain north-south and the wind with it mirrors the calm pattern.
        #[test]
        fn mirror_symmetry(h in hills(), slope in -0.1..0.1f64, towards in 0.0..360.0f64) {
            let g = grid(10);
            let t = terrain(h, slope);
            let t2 = t.clone();
            struct Mirror(AnalyticTerrain);
            impl HeightMap for Mirror {
                fn height(&self, x: f64, y: f64) -> f64 {
                    self.0.height(-x, y)
                }
            }
            let a = designate_paper(&WindRule::Terrain { speed: 0.3, towards_deg: towards }, &g, &t);
            let b = designate_paper(
                &WindRule::Terrain { speed: 0.3, towards_deg: 180.0 - towards },
                &g,
                &Mirror(t2),
            );
            for ix in 0..10 {
                for iy in 0..10 {
                    prop_assert_eq!(a.is_calm(ix, iy), b.is_calm(9 - ix, iy), "cell ({}, {})", ix, iy);
                }
            }
        }

        /// Every cell is either calm or the free stream `U w`; a flat or monotone ground has
        /// no peak, hence no calm cell; the uniform rule is never calm for U > 0.
        #[test]
        fn values_are_calm_or_free_stream(h in hills(), towards in -360.0..360.0f64, u in 0.01..2.0f64) {
            let g = grid(8);
            let w = crate::wind::unit_towards(towards);
            let free = [u * w[0], u * w[1]];
            let f = designate_paper(&WindRule::Terrain { speed: u, towards_deg: towards }, &g, &terrain(h, 0.02));
            prop_assert!(f.cells().iter().all(|c| *c == [0.0, 0.0] || *c == free));
            let plane = terrain(vec![], 0.05);
            let f = designate_paper(&WindRule::Terrain { speed: u, towards_deg: towards }, &g, &plane);
            prop_assert_eq!(f.calm_cells(), 0);
            let f = designate_paper(&WindRule::Uniform { speed: u, towards_deg: towards }, &g, &plane);
            prop_assert!(f.cells().iter().all(|c| *c == free));
        }
    }
}
