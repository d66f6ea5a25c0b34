//! PURE: the watch over a held vehicle. After the daemon's own hold (the goal reached, or any
//! other hold) the vehicle is the flight controller's and the pilot's: the daemon commands
//! nothing more for it. But its flight controller's hold may not hold (a wind beyond its
//! authority, a LOITER that drifts), so the daemon goes on reading the position it receives
//! and says once, as a warning, when the vehicle leaves the mission's area, and once when its
//! clearance over the terrain (under the hull now, or along where it is drifting over the
//! terrain guard's look-ahead, at its height) drops below the guard's minimum. Both are said
//! on a change only: a vehicle already outside, or already that low, when the hold began was
//! told by the hold's own text.

use super::terrain_lookahead::{ground_under_hull, Track};
use crate::grid::Grid;
use crate::terrain::HeightMap;

/// What the watch has seen since the hold began.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HoldWatch {
    /// Seen inside the area / at or above the minimum clearance (armed for a warning).
    inside: bool,
    clear: bool,
    /// Already warned (once each per hold).
    said_area: bool,
    said_ground: bool,
}

/// The limits the watch judges by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchLimits {
    /// The terrain guard's minimum clearance, m.
    pub min_agl_m: f64,
    /// The guard's look-ahead, s.
    pub lookahead_s: f64,
}

/// A warning about the held vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drift {
    /// It left the area at (x, y).
    LeftArea { x: f64, y: f64 },
    /// Its clearance, m (now or ahead), is below the minimum, m.
    LowOverGround { clearance_m: f64, min_agl_m: f64 },
}

impl Drift {
    /// The STATUSTEXT (at most 50 characters; the schema's `held vehicle:`).
    pub fn text(&self) -> String {
        match self {
            Drift::LeftArea { x, y } => {
                format!("held vehicle: out of the area at ({x:.0}, {y:.0})")
            }
            Drift::LowOverGround {
                clearance_m,
                min_agl_m,
            } => format!("held vehicle: {clearance_m:.1} m over ground, min {min_agl_m:.1}"),
        }
    }
}

impl HoldWatch {
    /// Judge one position report of the held vehicle: where it is (`track`: position,
    /// height, ground velocity, with `limits.lookahead_s` as its horizon) over `terrain`, in
    /// `grid`'s area. The warnings to say now (each at most once per hold).
    pub fn watch(
        &mut self,
        grid: &Grid,
        terrain: &dyn HeightMap,
        track: &Track,
        limits: &WatchLimits,
    ) -> Vec<Drift> {
        let mut out = Vec::new();
        let finite = [track.x, track.y, track.height_m]
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            return out;
        }
        let inside = grid.x.index_of(track.x).is_some() && grid.y.index_of(track.y).is_some();
        if inside {
            self.inside = true;
        } else if self.inside && !self.said_area {
            self.said_area = true;
            out.push(Drift::LeftArea {
                x: track.x,
                y: track.y,
            });
        }
        // At its height (a hold keeps it): no climb in the look-ahead.
        let now = track.height_m - ground_under_hull(terrain, track.x, track.y);
        let drifting = Track {
            horizon_s: limits.lookahead_s,
            ..*track
        };
        let clearance = now.min(drifting.lowest_clearance(terrain, 0.0));
        if clearance >= limits.min_agl_m {
            self.clear = true;
        } else if self.clear && !self.said_ground && clearance.is_finite() {
            self.said_ground = true;
            out.push(Drift::LowOverGround {
                clearance_m: clearance,
                min_agl_m: limits.min_agl_m,
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;
    use crate::terrain::{AnalyticTerrain, Hill, Terrain};

    fn grid() -> Grid {
        Grid {
            x: Axis::new(-100.0, 100.0, 20),
            y: Axis::new(-100.0, 100.0, 20),
            psi: Axis::new(0.0, 360.0, 8),
            rate: Axis::new(-3.0, 3.0, 7),
        }
    }

    /// Flat at 0 m with one 30 m hill at (50, 0), radius 20 m.
    fn terrain() -> Terrain {
        Terrain::Analytic(AnalyticTerrain {
            base: 0.0,
            slope_x: 0.0,
            slope_y: 0.0,
            x0: 0.0,
            y0: 0.0,
            hills: vec![Hill {
                name: "A".into(),
                x: 50.0,
                y: 0.0,
                radius: 20.0,
                height: 30.0,
            }],
        })
    }

    const LIMITS: WatchLimits = WatchLimits {
        min_agl_m: 3.0,
        lookahead_s: 20.0,
    };

    fn at(x: f64, y: f64, height_m: f64, v: [f64; 2]) -> Track {
        Track {
            x,
            y,
            height_m,
            velocity_ned: [v[0], v[1], 0.0],
            horizon_s: 0.0,
        }
    }

    #[test]
    fn a_held_vehicle_that_stays_is_not_warned_about() {
        let mut w = HoldWatch::default();
        for k in 0..100 {
            let x = -50.0 + 0.01 * f64::from(k);
            assert!(w
                .watch(&grid(), &terrain(), &at(x, 0.0, 10.0, [0.0; 2]), &LIMITS)
                .is_empty());
        }
    }

    #[test]
    fn leaving_the_area_is_said_once() {
        let mut w = HoldWatch::default();
        let (g, t) = (grid(), terrain());
        assert!(w
            .watch(&g, &t, &at(-95.0, 0.0, 10.0, [0.0; 2]), &LIMITS)
            .is_empty());
        let said = w.watch(&g, &t, &at(-101.0, 2.0, 10.0, [0.0; 2]), &LIMITS);
        assert_eq!(said, vec![Drift::LeftArea { x: -101.0, y: 2.0 }]);
        assert_eq!(said[0].text(), "held vehicle: out of the area at (-101, 2)");
        // Back in and out again: not again this hold.
        assert!(w
            .watch(&g, &t, &at(-99.0, 0.0, 10.0, [0.0; 2]), &LIMITS)
            .is_empty());
        assert!(w
            .watch(&g, &t, &at(-102.0, 0.0, 10.0, [0.0; 2]), &LIMITS)
            .is_empty());
    }

    #[test]
    fn drifting_towards_a_hill_is_said_before_it_is_under_the_hull() {
        let mut w = HoldWatch::default();
        let (g, t) = (grid(), terrain());
        // 10 m up over flat ground, at rest: clear.
        assert!(w
            .watch(&g, &t, &at(0.0, 0.0, 10.0, [0.0; 2]), &LIMITS)
            .is_empty());
        // Drifting north at 2 m/s towards the hill 40 m ahead: in the 20 s look-ahead it
        // passes over the hill top, 30 m high.
        let said = w.watch(&g, &t, &at(10.0, 0.0, 10.0, [2.0, 0.0]), &LIMITS);
        assert_eq!(said.len(), 1, "{said:?}");
        let Drift::LowOverGround { clearance_m, .. } = said[0] else {
            panic!("{said:?}")
        };
        assert!(clearance_m < 3.0, "{clearance_m}");
        assert!(said[0].text().len() <= 50 && said[0].text().starts_with("held vehicle: "));
        // Said once.
        assert!(w
            .watch(&g, &t, &at(20.0, 0.0, 10.0, [2.0, 0.0]), &LIMITS)
            .is_empty());
    }

    #[test]
    fn what_the_hold_began_with_is_not_said_again() {
        // Already outside and already low (a terrain hold): neither is said.
        let mut w = HoldWatch::default();
        let (g, t) = (grid(), terrain());
        assert!(w
            .watch(&g, &t, &at(-120.0, 0.0, 1.0, [0.0; 2]), &LIMITS)
            .is_empty());
        assert!(w
            .watch(&g, &t, &at(-121.0, 0.0, 0.5, [0.0; 2]), &LIMITS)
            .is_empty());
        // A report with no position known is no judgement.
        let mut w = HoldWatch::default();
        assert!(w
            .watch(&g, &t, &at(f64::NAN, 0.0, 10.0, [0.0; 2]), &LIMITS)
            .is_empty());
        assert_eq!(w, HoldWatch::default());
    }
}
