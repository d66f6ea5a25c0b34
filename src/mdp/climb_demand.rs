//! The climb check (`[rewards] steep_rule = "climb"` or `"both"`): the climb rate through the
//! air that one action asks of the vehicle so that it keeps its height above the ground along
//! the path it flies, against the climb it can hold, `vehicle.climb_mps`. A transition that
//! asks more is steep.
//!
//! The paper's eqs. 12-13 ([`super::reward`]) limit how fast the climb *angle* may change; they
//! never see a constant slope, however steep, nor the ground between the cell centres, nor
//! a climb-rate limit. This check does:
//!
//! - **The path, not its ends.** The action's path is the walk of eqs. 6-10 from the cell
//!   centre with the designated wind ([`super::displacement::walk`]): `N` sub-steps of
//!   `dt = T/N` (at most 0.5 s). The demand is the steepest climb over those sub-steps,
//!   `max_k (Zg(p_k+1) - Zg(p_k)) / dt`: the ground speed times the slope along the track,
//!   where the track is, wind and turn included. The rise from the start to the end over `T`
//!   would be the average; a vehicle that must hold `cruise_agl` at every point must climb at
//!   the steepest rate on the way, and a ridge crossed between two cell centres (up and down
//!   again, no rise end to end) asks for a climb the average does not show.
//! - **Sinking air.** Air that sinks at `-w` m/s (the designated wind's vertical part,
//!   [`Problem::vertical_wind_at`]) adds `-w` to the climb the vehicle needs over the ground.
//!   Rising air is not counted on: the designated wind is a plan, not a measurement, and a
//!   climb that needs lift to succeed fails where the lift is not.
//! - **Only climbs.** Falling ground asks for a descent, which is never steep here.
//!
//! The same function serves value iteration ([`super::model::Tables`], per state and action
//! from the cell centre) and the onboard decision (`pilot::decision`, from the centre of the
//! cell holding the measured point, as the paper's penalty is), so the plan and the flight
//! judge a transition alike.

use super::displacement::{substeps, walk};
use super::problem::Problem;
use crate::grid::Cell;
use crate::terrain::HeightMap;

/// The climb rate through the air (m/s) that holding a constant height above the ground asks
/// along `path`, points `dt` seconds apart: the largest, over consecutive points `p`, `q`, of
/// `(Zg(q) - Zg(p)) / dt` plus the sinking air at `p` (`max(0, -w(p))`, `w` the vertical wind,
/// up positive). Negative when the ground only falls; `-∞` for a path of fewer than two points.
pub fn demand_along(
    terrain: &dyn HeightMap,
    vertical_wind: &dyn Fn(f64, f64) -> f64,
    path: impl IntoIterator<Item = [f64; 2]>,
    dt: f64,
) -> f64 {
    let mut worst = f64::NEG_INFINITY;
    let mut last: Option<([f64; 2], f64)> = None;
    for q in path {
        let zq = terrain.height(q[0], q[1]);
        if let Some((p, zp)) = last {
            let sink = (-vertical_wind(p[0], p[1])).max(0.0);
            worst = worst.max((zq - zp) / dt + sink);
        }
        last = Some((q, zq));
    }
    worst
}

/// The climb demand (m/s, [`demand_along`]) of action `a` from the centre of cell `c`, on the
/// path of eqs. 6-10 with the designated wind.
pub fn demand(p: &Problem, c: Cell, action: i8) -> f64 {
    let q = p.grid.centre(c);
    let origin = [q[0], q[1]];
    let mut path = Vec::with_capacity(substeps(p.vehicle.period_s) + 1);
    path.push(origin);
    walk(
        &p.vehicle,
        &p.grid.rate,
        &|x, y| p.wind_at(x, y),
        q,
        action,
        |d| path.push([origin[0] + d[0], origin[1] + d[1]]),
    );
    let dt = p.vehicle.period_s / substeps(p.vehicle.period_s) as f64;
    demand_along(p.terrain, &|x, y| p.vertical_wind_at(x, y), path, dt)
}

/// Whether a climb demand is more than the vehicle's `climb_mps`: the climb check's verdict.
pub fn exceeds(demand: f64, climb_mps: f64) -> bool {
    demand > climb_mps
}

/// Whether action `a` from cell `c` asks more climb than the vehicle has ([`demand`] against
/// `vehicle.climb_mps`).
pub fn is_climb_steep(p: &Problem, c: Cell, action: i8) -> bool {
    exceeds(demand(p, c, action), p.vehicle.climb_mps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Axis, Grid};
    use crate::mission::{Rewards, Vehicle};

    /// Ground rising along +x at `slope` (m per m) from x = 0, flat before it.
    struct Ramp(f64);
    impl HeightMap for Ramp {
        fn height(&self, x: f64, _: f64) -> f64 {
            self.0 * x.max(0.0)
        }
    }

    fn calm(_: f64, _: f64) -> f64 {
        0.0
    }

    /// A straight path along x at `speed` m/s over ground, 0.5 s sub-steps for 20 s.
    fn straight(x0: f64, speed: f64) -> Vec<[f64; 2]> {
        (0..=40)
            .map(|k| [x0 + speed * 0.5 * k as f64, 0.0])
            .collect()
    }

    #[test]
    fn a_ramp_asks_ground_speed_times_slope() {
        // 1 m/s up a 0.3 slope asks 0.3 m/s; 0.2 asks 0.2.
        let d = demand_along(&Ramp(0.3), &calm, straight(10.0, 1.0), 0.5);
        assert!((d - 0.3).abs() < 1e-12, "{d}");
        assert!(exceeds(d, 0.25));
        let d = demand_along(&Ramp(0.2), &calm, straight(10.0, 1.0), 0.5);
        assert!((d - 0.2).abs() < 1e-12, "{d}");
        assert!(!exceeds(d, 0.25));
    }

    #[test]
    fn a_descent_is_never_steep() {
        // Flying -x down a 0.5 slope: the ground falls 0.5 m/s.
        let d = demand_along(&Ramp(0.5), &calm, straight(30.0, -1.0), 0.5);
        assert!((d + 0.5).abs() < 1e-12, "{d}");
        assert!(!exceeds(d, 0.01));
    }

    #[test]
    fn the_steepest_stretch_counts_not_the_average() {
        // From flat ground onto the ramp: 10 s flat, 10 s up 0.4. End to end the rise is 4 m
        // in 20 s (0.2 m/s, under 0.25); on the ramp it is 0.4 m/s.
        let d = demand_along(&Ramp(0.4), &calm, straight(-10.0, 1.0), 0.5);
        assert!((d - 0.4).abs() < 1e-12, "{d}");
        assert!(exceeds(d, 0.25));
    }

    #[test]
    fn sinking_air_adds_to_the_climb_and_rising_air_is_not_counted_on() {
        let down = |_: f64, _: f64| -0.1;
        let up = |_: f64, _: f64| 0.3;
        let d = demand_along(&Ramp(0.2), &down, straight(10.0, 1.0), 0.5);
        assert!((d - 0.3).abs() < 1e-12, "{d}");
        let d = demand_along(&Ramp(0.2), &up, straight(10.0, 1.0), 0.5);
        assert!((d - 0.2).abs() < 1e-12, "{d}");
        // Level ground in sinking air asks for the sink.
        let d = demand_along(&Ramp(0.0), &down, straight(10.0, 1.0), 0.5);
        assert!((d - 0.1).abs() < 1e-12, "{d}");
        assert_eq!(
            demand_along(&Ramp(0.2), &calm, [[0.0, 0.0]], 0.5),
            f64::NEG_INFINITY
        );
    }

    /// One x-y cell of the ramp problem: 20 cells of 10 m along x from 0, heading north (0°),
    /// one yaw-rate cell; `wind` towards +x everywhere.
    fn ramp_demand(slope: f64, wind: f64, climb_mps: f64) -> (f64, bool) {
        let grid = Grid {
            x: Axis::new(0.0, 200.0, 20),
            y: Axis::new(-10.0, 10.0, 1),
            psi: Axis::new(-5.0, 5.0, 1),
            rate: Axis::new(-1.0, 1.0, 1),
        };
        let vehicle = Vehicle {
            climb_mps,
            ..Vehicle::PAPER
        };
        let terrain = Ramp(slope);
        let winds = vec![[wind, 0.0]; 20];
        let blocked = vec![false; 20];
        let p = Problem::new(
            grid,
            vehicle,
            Rewards::default(),
            &terrain,
            &winds,
            (19, 0),
            &blocked,
        )
        .unwrap();
        let c = [5, 0, 0, 0];
        (demand(&p, c, 0), is_climb_steep(&p, c, 0))
    }

    #[test]
    fn a_transition_up_a_steeper_ramp_than_the_climb_allows_is_steep() {
        // At 1 m/s over ground the limit slope is climb_mps / 1 = 0.25.
        let (d, steep) = ramp_demand(0.3, 0.0, 0.25);
        assert!((d - 0.3).abs() < 1e-9, "{d}");
        assert!(steep);
        let (d, steep) = ramp_demand(0.2, 0.0, 0.25);
        assert!((d - 0.2).abs() < 1e-9, "{d}");
        assert!(!steep);
    }

    #[test]
    fn a_tailwind_raising_the_ground_speed_makes_a_ramp_steep() {
        // 0.2 slope: 0.2 m/s in calm air, 0.28 m/s with 0.4 m/s behind (1.4 m/s over ground).
        let (d, steep) = ramp_demand(0.2, 0.4, 0.25);
        assert!((d - 0.28).abs() < 1e-9, "{d}");
        assert!(steep);
        // A headwind slows the vehicle over ground: 0.6 m/s up 0.3 asks 0.18.
        let (d, steep) = ramp_demand(0.3, -0.4, 0.25);
        assert!((d - 0.18).abs() < 1e-9, "{d}");
        assert!(!steep);
    }
}
