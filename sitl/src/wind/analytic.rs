//! The analytic terrain-disturbed wind: a log-law boundary layer, a speed-up over crests and
//! a slowdown in hollows (low-hill guidelines, capped), and a calm or slightly reversed wake in
//! the lee of crests whose lee slope separates the flow, below the crest height. It works for
//! any terrain through [`HeightMap`] and any direction.
//!
//! The horizontal quantities (relief along the wind, sheltering crest) need many terrain
//! samples per point, so they are tabulated once on a 2 m lattice over the area (plus a margin)
//! and interpolated bilinearly; outside the table the nearest edge value is used. The wind is
//! horizontal (no terrain-following vertical component).
//!
//! Numbers (defaults of [`AnalyticConfig`]) are chosen against the notes' coarse OpenFOAM run at
//! 5 m above a cosine hill in 0.4 m/s: 0.33 upstream, 0.20 at the windward foot, 0.54 on top,
//! −0.02…−0.08 in the lee.

use super::profile::{log_law, smoothstep, speed_up};
use super::MeanWind;
use leeway::terrain::HeightMap;
use nalgebra::Vector3;
use std::sync::Arc;

/// Tunables of the analytic model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalyticConfig {
    /// Roughness length z0, m (short grass / open country).
    pub z0: f64,
    /// Height above ground at which the nominal speed holds, m; the free stream above it.
    pub z_ref: f64,
    /// Speed-up coefficient B (≈1.6 for 3-D hills) and decay coefficient A (≈4).
    pub b: f64,
    pub a: f64,
    /// Cap and floor of the fractional speed-up.
    pub cap: f64,
    pub floor: f64,
    /// Half-width of the along-wind window over which the relief is measured, m; the hill
    /// half-length `L` of the formula is half of it.
    pub window: f64,
    /// Lee slope at which the flow separates (notes: ≈ 0.3); blended over ±0.1.
    pub separation_slope: f64,
    /// Wake length in hill heights.
    pub wake_lengths: f64,
    /// Reversed flow in the wake, as a fraction of the nominal speed.
    pub reverse_fraction: f64,
    /// How far upwind to look for a sheltering crest, m.
    pub max_fetch: f64,
    /// Lattice spacing of the tables, m, and their margin beyond the area, m.
    pub spacing: f64,
    pub margin: f64,
}

impl Default for AnalyticConfig {
    fn default() -> Self {
        AnalyticConfig {
            z0: 0.05,
            z_ref: 10.0,
            b: 1.6,
            a: 4.0,
            cap: 0.6,
            floor: -0.5,
            window: 50.0,
            separation_slope: 0.3,
            wake_lengths: 8.0,
            reverse_fraction: 0.1,
            max_fetch: 300.0,
            spacing: 2.0,
            margin: 60.0,
        }
    }
}

/// Per-lattice-node values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Node {
    /// Height above the along-wind mean terrain, m.
    relief: f64,
    /// Height of the sheltering crest (absolute), m, and its height above the lowest ground
    /// between it and the node.
    crest: f64,
    crest_rise: f64,
    /// Strength of the wake at this node in [0, 1] (separation and distance fades).
    shelter: f64,
}

/// The analytic wind over a terrain.
pub struct AnalyticWind {
    terrain: Arc<dyn HeightMap>,
    speed: f64,
    dir: [f64; 2],
    cfg: AnalyticConfig,
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
    nodes: Vec<Node>,
}

impl std::fmt::Debug for AnalyticWind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AnalyticWind")
            .field("speed", &self.speed)
            .field("dir", &self.dir)
            .field("cfg", &self.cfg)
            .finish_non_exhaustive()
    }
}

impl AnalyticWind {
    /// Nominal `speed` (m/s at `z_ref` above flat ground) towards `towards_deg` (from north
    /// towards east), tabulated over `x ∈ [x_lo, x_hi]`, `y ∈ [y_lo, y_hi]` plus the margin.
    pub fn new(
        terrain: Arc<dyn HeightMap>,
        speed: f64,
        towards_deg: f64,
        area: [f64; 4],
        cfg: AnalyticConfig,
    ) -> AnalyticWind {
        let (s, c) = towards_deg.to_radians().sin_cos();
        let x0 = area[0] - cfg.margin;
        let y0 = area[2] - cfg.margin;
        let nx = ((area[1] - area[0] + 2.0 * cfg.margin) / cfg.spacing).ceil() as usize + 1;
        let ny = ((area[3] - area[2] + 2.0 * cfg.margin) / cfg.spacing).ceil() as usize + 1;
        let mut w = AnalyticWind {
            terrain,
            speed,
            dir: [c, s],
            cfg,
            x0,
            y0,
            nx,
            ny,
            nodes: Vec::new(),
        };
        let mut nodes = Vec::with_capacity(nx * ny);
        for i in 0..nx {
            for j in 0..ny {
                nodes.push(w.node_at(x0 + i as f64 * cfg.spacing, y0 + j as f64 * cfg.spacing));
            }
        }
        w.nodes = nodes;
        w
    }

    fn zg_along(&self, x: f64, y: f64, s: f64) -> f64 {
        self.terrain
            .height(x + s * self.dir[0], y + s * self.dir[1])
    }

    /// Relief and shelter at one point, from terrain samples along the wind line through it.
    fn node_at(&self, x: f64, y: f64) -> Node {
        let cfg = &self.cfg;
        let here = self.terrain.height(x, y);
        let n = 20;
        let mean = (0..=n)
            .map(|k| self.zg_along(x, y, -cfg.window + 2.0 * cfg.window * k as f64 / n as f64))
            .sum::<f64>()
            / (n + 1) as f64;
        let relief = here - mean;

        // Walk upwind: find crests (local maxima along the line), track the lowest ground
        // between each and the point, and the steepest lee slope just downwind of it.
        let ds = 1.0;
        let steps = (cfg.max_fetch / ds) as usize;
        let mut best = Node {
            relief,
            crest: here,
            crest_rise: 1.0,
            shelter: 0.0,
        };
        let mut low = here;
        let mut prev = here; // sample at k-1 (downwind neighbour)
        let mut cur = self.zg_along(x, y, -ds);
        let mut steepest: f64 = ((cur - here) / ds).max(0.0); // lee slope seen so far
        for k in 1..steps {
            let next = self.zg_along(x, y, -(k as f64 + 1.0) * ds);
            let d = k as f64 * ds;
            if cur > prev && cur >= next {
                let rise = cur - low;
                if rise > 0.5 {
                    let sep = smoothstep((steepest - (cfg.separation_slope - 0.1)) / 0.2);
                    let len = cfg.wake_lengths * rise;
                    let dist = 1.0 - smoothstep((d - 0.7 * len) / (0.3 * len));
                    let shelter = sep * dist;
                    if shelter > 0.0 && (cur > best.crest || best.shelter == 0.0) {
                        best.crest = cur;
                        best.crest_rise = rise;
                        best.shelter = shelter;
                    }
                }
            }
            low = low.min(cur);
            // The lee slope of the terrain just downwind of the next candidate crest: rising
            // as we walk upwind means falling in the wind direction.
            let slope = (next - cur) / ds;
            if next > cur {
                steepest = steepest.max(slope);
            } else {
                // Past a crest going upwind: the next crest's lee starts afresh.
                steepest = 0.0f64.max(slope);
            }
            prev = cur;
            cur = next;
        }
        best
    }

    fn node(&self, i: usize, j: usize) -> &Node {
        &self.nodes[i * self.ny + j]
    }

    /// Bilinear interpolation of the tabulated node values (clamped to the table's edges).
    fn lookup(&self, x: f64, y: f64) -> Node {
        let fx = ((x - self.x0) / self.cfg.spacing).clamp(0.0, (self.nx - 1) as f64);
        let fy = ((y - self.y0) / self.cfg.spacing).clamp(0.0, (self.ny - 1) as f64);
        let i = (fx.floor() as usize).min(self.nx - 2);
        let j = (fy.floor() as usize).min(self.ny - 2);
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let w = [
            (1.0 - tx) * (1.0 - ty),
            (1.0 - tx) * ty,
            tx * (1.0 - ty),
            tx * ty,
        ];
        let n = [
            self.node(i, j),
            self.node(i, j + 1),
            self.node(i + 1, j),
            self.node(i + 1, j + 1),
        ];
        let mut out = Node::default();
        for (n, w) in n.iter().zip(w) {
            out.relief += w * n.relief;
            out.crest += w * n.crest;
            out.crest_rise += w * n.crest_rise;
            out.shelter += w * n.shelter;
        }
        out
    }

    /// The horizontal wind speed along the main direction (negative = reversed) at height
    /// `h` (up, absolute) above `(x, y)`.
    pub fn speed_at(&self, x: f64, y: f64, h: f64) -> f64 {
        let cfg = &self.cfg;
        let ground = self.terrain.height(x, y);
        let z = h - ground;
        if z <= 0.0 {
            return 0.0;
        }
        let n = self.lookup(x, y);
        let base = log_law(z, cfg.z0, cfg.z_ref, self.speed);
        let l = cfg.window / 2.0;
        let up = 1.0 + speed_up(n.relief, l, z, cfg.b, cfg.a, cfg.floor, cfg.cap);
        // Below the crest height the wake is full; it fades over the top quarter of the rise.
        let depth = (n.crest - h) / (0.25 * n.crest_rise.max(0.5));
        let wake = n.shelter * smoothstep(depth);
        (1.0 - wake) * base * up - wake * cfg.reverse_fraction * self.speed
    }
}

impl MeanWind for AnalyticWind {
    fn wind_ned(&self, x: f64, y: f64, z_ned: f64) -> Vector3<f64> {
        let s = self.speed_at(x, y, -z_ned);
        Vector3::new(s * self.dir[0], s * self.dir[1], 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use leeway::terrain::{AnalyticTerrain, Hill};

    fn terrain(hills: Vec<Hill>, slope_x: f64) -> Arc<dyn HeightMap> {
        Arc::new(AnalyticTerrain {
            base: 0.0,
            slope_x,
            slope_y: 0.0,
            x0: -100.0,
            y0: 0.0,
            hills,
        })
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

    const AREA: [f64; 4] = [-100.0, 100.0, -100.0, 100.0];

    /// Speed at `agl` metres above the ground at (x, y).
    fn at(w: &AnalyticWind, t: &dyn HeightMap, x: f64, y: f64, agl: f64) -> f64 {
        w.speed_at(x, y, t.height(x, y) + agl)
    }

    #[test]
    fn flat_ground_gives_the_log_profile() {
        let t = terrain(vec![], 0.0);
        let w = AnalyticWind::new(t.clone(), 0.4, 0.0, AREA, AnalyticConfig::default());
        for z in [0.5, 2.0, 5.0, 9.0] {
            let want = 0.4 * ((z + 0.05) / 0.05f64).ln() / (10.05f64 / 0.05).ln();
            assert!((at(&w, &*t, 10.0, -30.0, z) - want).abs() < 1e-9, "z = {z}");
        }
        assert!((at(&w, &*t, 0.0, 0.0, 50.0) - 0.4).abs() < 1e-12);
        assert_eq!(at(&w, &*t, 0.0, 0.0, -1.0), 0.0);
        // The gentle paper slope alone changes nothing.
        let t = terrain(vec![], 0.03);
        let w = AnalyticWind::new(t.clone(), 0.4, 0.0, AREA, AnalyticConfig::default());
        let want = 0.4 * (5.05f64 / 0.05).ln() / (10.05f64 / 0.05).ln();
        assert!((at(&w, &*t, 20.0, 10.0, 5.0) - want).abs() < 1e-3);
    }

    #[test]
    fn crest_speeds_up_lee_is_calm_windward_foot_slows() {
        // The paper's hill A in 0.4 m/s towards +x.
        let t = terrain(vec![hill(0.0, 0.0, 50.0, 30.0)], 0.0);
        let w = AnalyticWind::new(t.clone(), 0.4, 0.0, AREA, AnalyticConfig::default());
        let upstream = at(&w, &*t, -95.0, 0.0, 5.0);
        let top = at(&w, &*t, 0.0, 0.0, 5.0);
        let foot = at(&w, &*t, -45.0, 0.0, 5.0);
        assert!((upstream - 0.348).abs() < 0.03, "upstream {upstream}");
        assert!(top > 1.25 * upstream && top < 0.6, "top {top}");
        assert!(foot < 0.85 * upstream, "windward foot {foot}");
        for x in [30.0, 40.0, 50.0, 70.0] {
            let lee = at(&w, &*t, x, 0.0, 5.0);
            assert!((-0.08..=0.02).contains(&lee), "lee at x = {x}: {lee}");
        }
        // Above the crest height the lee is back in the free stream.
        assert!(w.speed_at(40.0, 0.0, 45.0) > 0.35);
        // Beside the hill the flow is undisturbed.
        assert!((at(&w, &*t, 40.0, 80.0, 5.0) - 0.348).abs() < 0.01);
    }

    #[test]
    fn any_direction_gives_the_same_flow_turned() {
        // Wind towards the east (90°) over the same hill: the lee is at +y.
        let t = terrain(vec![hill(0.0, 0.0, 50.0, 30.0)], 0.0);
        let north = AnalyticWind::new(t.clone(), 0.4, 0.0, AREA, AnalyticConfig::default());
        let east = AnalyticWind::new(t.clone(), 0.4, 90.0, AREA, AnalyticConfig::default());
        for (x, y) in [
            (-95.0, 0.0),
            (-45.0, 0.0),
            (0.0, 0.0),
            (40.0, 0.0),
            (20.0, 30.0),
        ] {
            let a = at(&north, &*t, x, y, 5.0);
            let b = at(&east, &*t, -y, x, 5.0);
            assert!((a - b).abs() < 0.02, "({x},{y}): {a} vs {b}");
        }
        let v = east.wind_ned(-95.0, 0.0, -5.0);
        assert!(v[0].abs() < 1e-12 && v[1] > 0.3 && v[2] == 0.0, "{v:?}");
    }

    /// Largest change between neighbouring samples `step` apart along a path.
    fn max_jump(f: impl Fn(f64) -> f64, lo: f64, hi: f64, step: f64) -> f64 {
        let n = ((hi - lo) / step).round() as usize;
        (1..=n)
            .map(|k| (f(lo + k as f64 * step) - f(lo + (k - 1) as f64 * step)).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn blending_is_smooth_across_the_wake_edge() {
        let t = terrain(vec![hill(0.0, 0.0, 50.0, 30.0)], 0.0);
        let w = AnalyticWind::new(t.clone(), 0.4, 0.0, AREA, AnalyticConfig::default());
        // Sideways across the lee at 5 m above ground, and upwards through the wake top: the
        // speed is continuous (halving the step halves the largest jump) and never jumps by
        // more than 0.1 m/s per metre.
        let side = |y: f64| at(&w, &*t, 40.0, y, 5.0);
        let up = |h: f64| w.speed_at(40.0, 0.0, h);
        for (f, lo, hi) in [
            (&side as &dyn Fn(f64) -> f64, -90.0, 90.0),
            (&up, 6.0, 56.0),
        ] {
            let j1 = max_jump(f, lo, hi, 0.5);
            let j2 = max_jump(f, lo, hi, 0.25);
            assert!(j1 < 0.06, "largest jump {j1} per 0.5 m");
            assert!(
                j2 < 0.7 * j1,
                "not continuous: {j2} per 0.25 m vs {j1} per 0.5 m"
            );
        }
    }
}
