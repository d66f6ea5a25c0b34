//! PURE: the mesh box's frame (along and across the wind) and the ground's height range over
//! a box of it, which both the case (the mesh's bottom and top) and the sampler (the heights
//! it reads the field at) need.

use leeway::terrain::HeightMap;

/// The frame of the mesh box: `a` along the wind, `c` across it (to the right of the wind,
/// so that (c, a, up) is right-handed like ENU). For a wind towards north, `a` is the
/// mission's `x` and `c` its `y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindFrame {
    /// Where the air goes, degrees from north towards east.
    pub towards_deg: f64,
}

impl WindFrame {
    /// Mission `(north, east)` of the point `(a, c)`.
    pub fn to_mission(&self, a: f64, c: f64) -> [f64; 2] {
        let (s, co) = self.towards_deg.to_radians().sin_cos();
        [a * co - c * s, a * s + c * co]
    }

    /// `(a, c)` of the mission point `(north, east)`.
    pub fn from_mission(&self, x: f64, y: f64) -> [f64; 2] {
        let (s, co) = self.towards_deg.to_radians().sin_cos();
        [x * co + y * s, -x * s + y * co]
    }

    /// The direction of the wind in ENU `(east, north)`.
    pub fn flow_enu(&self) -> [f64; 2] {
        let (s, co) = self.towards_deg.to_radians().sin_cos();
        [s, co]
    }
}

/// The lowest and highest ground over `domain = [x_lo, x_hi, y_lo, y_hi]` of the mission
/// frame, sampled every `step` m.
pub fn ground_range(terrain: &dyn HeightMap, domain: [f64; 4], step: f64) -> (f64, f64) {
    ground_range_in(terrain, WindFrame { towards_deg: 0.0 }, domain, step)
}

/// [`ground_range`] over a box `[a_lo, a_hi, c_lo, c_hi]` of `frame`.
pub fn ground_range_in(
    terrain: &dyn HeightMap,
    frame: WindFrame,
    domain: [f64; 4],
    step: f64,
) -> (f64, f64) {
    let nx = ((domain[1] - domain[0]) / step).ceil() as usize;
    let ny = ((domain[3] - domain[2]) / step).ceil() as usize;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..=nx {
        for j in 0..=ny {
            let a = domain[0] + (domain[1] - domain[0]) * i as f64 / nx as f64;
            let c = domain[2] + (domain[3] - domain[2]) * j as f64 / ny as f64;
            let [x, y] = frame.to_mission(a, c);
            let g = terrain.height(x, y);
            lo = lo.min(g);
            hi = hi.max(g);
        }
    }
    (lo, hi)
}
