//! PURE: the ground the vehicle will fly over in the next τ seconds, from where it is and its
//! measured ground velocity (wind included): the height target's look-ahead (the highest
//! ground along that track plus `cruise_agl`) and the guard's prediction (the lowest
//! clearance along it, climbing as the vehicle can).
//!
//! ArduPlane's terrain following looks ahead along its path too (`TERRAIN_LOOKAHD`), there
//! as a climb it adds to the target for the ground it cannot climb in time; here the target
//! simply is the highest ground within the horizon, and the horizon comes from the climb
//! ([`super::settings::GuardSettings::lookahead_s`]).

use crate::terrain::HeightMap;

/// Spacing of the samples along the track, m, unless the terrain's own is finer: the
/// bundled hills are tens of metres wide and the rasters 1-30 m a cell, so no crest falls
/// between two samples.
pub const SAMPLE_STEP_M: f64 = 1.0;
/// Samples also this far either side of the track, m: the hull is 2 m in diameter, so ground
/// 1 m beside the track is under its side; and the track drifts sideways with the wind.
pub const LATERAL_MARGIN_M: f64 = 1.0;

/// How far from the hull's centre the ground still lies under the hull, m: the bundled
/// airship's half-length (a 5 m hull; its fins and gondola lie within it). On a slope the
/// ground under the nose or the tail is higher than under the centre: 1.25 m at a slope of
/// 0.5, which is how a centre 2.06 m above the ground still touched on the cone's flank.
pub const HULL_RADIUS_M: f64 = 2.5;

/// The highest ground under the hull at `(x, y)`: the ground below the centre and at eight
/// points [`HULL_RADIUS_M`] round it, whatever the heading. The guard's clearance "now" is
/// measured from it, so a hull over a slope is judged by its lowest point's ground.
pub fn ground_under_hull(terrain: &dyn HeightMap, x: f64, y: f64) -> f64 {
    HULL_RING
        .iter()
        .map(|&(dx, dy)| terrain.height(x + dx, y + dy))
        .fold(terrain.height(x, y), f64::max)
}

/// The eight offsets of [`ground_under_hull`]'s ring, `HULL_RADIUS_M (cos a, sin a)` at `a = k
/// π/4`: computed once, not at every telemetry message the guard judges.
static HULL_RING: std::sync::LazyLock<[(f64, f64); 8]> = std::sync::LazyLock::new(|| {
    std::array::from_fn(|k| {
        let a = k as f64 * std::f64::consts::FRAC_PI_4;
        (HULL_RADIUS_M * a.cos(), HULL_RADIUS_M * a.sin())
    })
});

/// Where the vehicle is and how it moves, in the mission's frame (x north, y east, heights
/// up), and how far ahead to look.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    pub x: f64,
    pub y: f64,
    /// Height of the hull's centre above the datum, m.
    pub height_m: f64,
    /// Measured ground velocity north, east, down, m/s.
    pub velocity_ned: [f64; 3],
    /// How long to look ahead, s.
    pub horizon_s: f64,
}

/// What one walk along a [`Track`] finds ([`Track::ahead`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ahead {
    /// [`Track::lowest_clearance`], m.
    pub lowest_clearance_m: f64,
    /// [`Track::highest_ground`], m.
    pub highest_ground_m: f64,
}

/// One place along the track: the time the vehicle gets there and the highest ground there
/// (across the lateral margin).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    t_s: f64,
    ground_m: f64,
}

impl Track {
    /// Horizontal ground speed, m/s (0 when the measured velocity is not finite).
    fn speed(&self) -> f64 {
        let [vn, ve, _] = self.velocity_ned;
        let v = vn.hypot(ve);
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }

    /// The ground along the next `horizon_s` of the track, from the vehicle (t = 0) on, at
    /// [`SAMPLE_STEP_M`] or the terrain's finer spacing, each the highest of the track and
    /// [`LATERAL_MARGIN_M`] either side. An iterator, not a list: the guard judges it at every
    /// telemetry message, in the control loop, and nothing is allocated for it.
    fn samples<'a>(&self, terrain: &'a dyn HeightMap) -> impl Iterator<Item = Sample> + 'a {
        let v = self.speed();
        let horizon = if self.horizon_s.is_finite() {
            self.horizon_s.max(0.0)
        } else {
            0.0
        };
        let length = v * horizon;
        let step = terrain
            .resolution()
            .filter(|r| r.is_finite() && *r > 0.0)
            .map_or(SAMPLE_STEP_M, |r| r.min(SAMPLE_STEP_M));
        let [vn, ve, _] = self.velocity_ned;
        // Standing still (or no finite velocity): the one sample under the vehicle.
        let (un, ue, n) = if length < 1e-9 {
            (0.0, 0.0, 0)
        } else {
            (vn / v, ve / v, (length / step).ceil() as usize)
        };
        // Square to the track (a quarter turn of the direction of travel).
        let (ln, le) = (-ue * LATERAL_MARGIN_M, un * LATERAL_MARGIN_M);
        let (x, y) = (self.x, self.y);
        (0..=n).map(move |k| {
            let s = (k as f64 * step).min(length);
            let (px, py) = (x + un * s, y + ue * s);
            let ground_m = if n == 0 {
                terrain.height(px, py)
            } else {
                terrain
                    .height(px, py)
                    .max(terrain.height(px + ln, py + le))
                    .max(terrain.height(px - ln, py - le))
            };
            Sample {
                t_s: if n == 0 { 0.0 } else { s / v },
                ground_m,
            }
        })
    }

    /// [`Track::lowest_clearance`] and [`Track::highest_ground`] from one walk along the
    /// track: the guard asks for the one and the height target for the other in the same
    /// tick, and the terrain look-ups are most of what either costs. The same numbers, bit
    /// for bit, as the two asked apart.
    pub fn ahead(&self, terrain: &dyn HeightMap, up_mps: f64) -> Ahead {
        let up = if up_mps.is_finite() { up_mps } else { 0.0 };
        let mut a = Ahead {
            lowest_clearance_m: f64::INFINITY,
            highest_ground_m: terrain.height(self.x, self.y),
        };
        for s in self.samples(terrain) {
            a.lowest_clearance_m = a
                .lowest_clearance_m
                .min(self.height_m + up * s.t_s - s.ground_m);
            a.highest_ground_m = a.highest_ground_m.max(s.ground_m);
        }
        a
    }

    /// The highest ground along the track, never below the ground under the vehicle now
    /// (falling ground ahead does not lower the target), m.
    pub fn highest_ground(&self, terrain: &dyn HeightMap) -> f64 {
        self.samples(terrain)
            .map(|s| s.ground_m)
            .fold(terrain.height(self.x, self.y), f64::max)
    }

    /// The lowest clearance along the track, m: the vehicle's height, climbing from now on at
    /// `up_mps` (the climb it can hold, when the guard asks whether the plan's own climb is
    /// enough), above the ground it will be over. The measured vertical speed is not used: it
    /// is nought whenever the target has just risen, and the FC climbs at once.
    pub fn lowest_clearance(&self, terrain: &dyn HeightMap, up_mps: f64) -> f64 {
        let up = if up_mps.is_finite() { up_mps } else { 0.0 };
        self.samples(terrain)
            .map(|s| self.height_m + up * s.t_s - s.ground_m)
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Flat until x = 0, then rising at `slope` towards +x.
    struct Ramp {
        slope: f64,
    }
    impl HeightMap for Ramp {
        fn height(&self, x: f64, _y: f64) -> f64 {
            self.slope * x.max(0.0)
        }
    }

    /// A 0.5 m wide ridge 1 m east of the x axis, 6 m high.
    struct SideRidge;
    impl HeightMap for SideRidge {
        fn height(&self, _x: f64, y: f64) -> f64 {
            if (y - 1.0).abs() < 0.25 {
                6.0
            } else {
                0.0
            }
        }
    }

    fn track(x: f64, v: [f64; 3], horizon_s: f64) -> Track {
        Track {
            x,
            y: 0.0,
            height_m: 5.0,
            velocity_ned: v,
            horizon_s,
        }
    }

    #[test]
    fn the_ground_under_the_hull_is_its_highest_point_within_the_hull() {
        let r = Ramp { slope: 0.5 };
        // Over the foot of the ramp: the nose 2.5 m up the slope sees 1.25 m of ground.
        assert!((ground_under_hull(&r, 0.0, 0.0) - 1.25).abs() < 1e-12);
        // Well before the foot, flat: the centre's ground.
        assert_eq!(ground_under_hull(&r, -10.0, 0.0), 0.0);
        // A narrow crest a hull's half-length beside the centre: counted.
        assert_eq!(ground_under_hull(&SideRidge, 0.0, 1.0 - HULL_RADIUS_M), 6.0);
    }

    #[test]
    fn the_target_is_the_highest_ground_ahead_plus_cruise() {
        let ramp = Ramp { slope: 0.3 };
        // 10 m short of the ramp at 1 m/s north, 20 s ahead: 10 m of ramp, 3 m of rise.
        let t = track(-10.0, [1.0, 0.0, 0.0], 20.0);
        assert!((t.highest_ground(&ramp) - 3.0).abs() < 1e-9);
        assert!((t.highest_ground(&ramp) + 5.0 - 8.0).abs() < 1e-9);
        // The same vehicle drifting backwards (south, the wind stronger than its airspeed)
        // flies away from the ramp: the ground under it is the target.
        let back = track(-10.0, [-0.5, 0.0, 0.0], 20.0);
        assert_eq!(back.highest_ground(&ramp) + 5.0, 5.0);
        // Hovering: the ground under it.
        let still = track(4.0, [0.0, 0.0, 0.0], 20.0);
        assert!((still.highest_ground(&ramp) + 5.0 - 6.2).abs() < 1e-9);
    }

    #[test]
    fn falling_ground_ahead_never_lowers_the_target() {
        let ramp = Ramp { slope: 0.3 };
        // On the ramp, flying down it (south): the ground under the vehicle is the highest.
        let t = track(20.0, [-1.0, 0.0, 0.0], 30.0);
        assert!((t.highest_ground(&ramp) + 5.0 - 11.0).abs() < 1e-9);
        // And a horizon that is not a number looks at the ground under the vehicle only.
        let nan = track(20.0, [f64::NAN, 0.0, 0.0], f64::NAN);
        assert!((nan.highest_ground(&ramp) + 5.0 - 11.0).abs() < 1e-9);
    }

    #[test]
    fn a_narrow_crest_beside_the_track_is_seen() {
        // A 0.5 m wide ridge 1 m east of a northbound track: only the lateral samples see it.
        let t = track(0.0, [1.0, 0.0, 0.0], 10.0);
        assert_eq!(t.highest_ground(&SideRidge), 6.0);
        // Flying east, across it: the samples along the track (1 m apart) see it too.
        let across = Track {
            velocity_ned: [0.0, 1.0, 0.0],
            ..t
        };
        assert_eq!(across.highest_ground(&SideRidge), 6.0);
    }

    #[test]
    fn the_lowest_clearance_climbs_as_told_from_now_on() {
        let ramp = Ramp { slope: 0.3 };
        // At 5 m, 10 m short of a 0.3 ramp, 1 m/s, 20 s: the ramp rises 3 m under the track.
        let t = track(-10.0, [1.0, 0.0, 0.0], 20.0);
        assert!((t.lowest_clearance(&ramp, 0.0) - 2.0).abs() < 1e-9);
        // Climbing at 0.1 m/s: 2 m more at the horizon, where the ramp is highest.
        assert!((t.lowest_clearance(&ramp, 0.1) - 4.0).abs() < 1e-9);
        // At 0.25 m/s the horizon has 7 m, so the lowest is now, 5 m.
        assert!((t.lowest_clearance(&ramp, 0.25) - 5.0).abs() < 1e-9);
        // Over 40 s: 30 m of ramp (9 m) against 4 m of climb at 0.1 m/s.
        let long = Track {
            horizon_s: 40.0,
            ..t
        };
        assert!((long.lowest_clearance(&ramp, 0.1) - 0.0).abs() < 1e-9);
        // The measured vertical speed plays no part; a climb that is not a number is none.
        let rising = Track {
            velocity_ned: [1.0, 0.0, -2.0],
            ..t
        };
        assert_eq!(
            rising.lowest_clearance(&ramp, 0.0),
            t.lowest_clearance(&ramp, 0.0)
        );
        assert_eq!(
            t.lowest_clearance(&ramp, f64::NAN),
            t.lowest_clearance(&ramp, 0.0)
        );
    }

    /// The one walk gives both answers bit for bit, on the ramp and beside the ridge, in
    /// every direction, with and without a climb.
    #[test]
    fn one_walk_gives_the_clearance_and_the_highest_ground_of_two() {
        let ramp = Ramp { slope: 0.3 };
        let maps: [&dyn HeightMap; 2] = [&ramp, &SideRidge];
        for terrain in maps {
            for (k, up) in [(0, 0.0), (1, 0.1), (2, f64::NAN), (5, 0.25)] {
                let a = f64::from(k) * 0.7;
                let t = Track {
                    x: -7.3,
                    y: 0.4,
                    height_m: 4.1,
                    velocity_ned: [0.9 * a.cos(), 0.9 * a.sin(), 0.1],
                    horizon_s: 17.0 + f64::from(k),
                };
                let got = t.ahead(terrain, up);
                assert_eq!(
                    got.lowest_clearance_m.to_bits(),
                    t.lowest_clearance(terrain, up).to_bits()
                );
                assert_eq!(
                    got.highest_ground_m.to_bits(),
                    t.highest_ground(terrain).to_bits()
                );
            }
        }
    }

    #[test]
    fn samples_follow_a_finer_raster_and_end_at_the_horizon() {
        struct Fine;
        impl HeightMap for Fine {
            fn height(&self, x: f64, _y: f64) -> f64 {
                x
            }
            fn resolution(&self) -> Option<f64> {
                Some(0.25)
            }
        }
        let t = track(0.0, [0.5, 0.0, 0.0], 3.0);
        let s: Vec<Sample> = t.samples(&Fine).collect();
        assert_eq!(s.len(), 7, "1.5 m in 0.25 m steps, both ends");
        assert!((s[6].t_s - 3.0).abs() < 1e-12);
        assert!((s[6].ground_m - 1.5).abs() < 1e-12);
    }
}
