//! Planning scenarios shared by `benches/planner.rs` and `examples/plan_big.rs`.

#![allow(dead_code)]

use leeway::grid::{Axis, Grid};
use leeway::mission::Vehicle;
use leeway::terrain::{AnalyticTerrain, Hill};

/// Owned data of a planning problem.
pub struct Scenario {
    pub grid: Grid,
    pub vehicle: Vehicle,
    pub terrain: AnalyticTerrain,
    pub wind: Vec<[f64; 2]>,
    pub blocked: Vec<bool>,
    pub goal: (usize, usize),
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

/// The paper's vehicle: α = 0.05 °/s², a_h = 0.02 m/s², T = 20 s, v_x0 = 1 m/s.
pub fn paper_vehicle() -> Vehicle {
    Vehicle::PAPER
}

/// `U` towards +x, except calm in cells downwind of a hill (within its radius across the
/// flow, up to three radii behind its centre and lower than its top): the shape of the
/// spec's terrain rule, to exercise the per-sub-step wind lookup of a non-uniform field.
pub fn lee_wind(grid: &Grid, hills: &[Hill], speed: f64) -> Vec<[f64; 2]> {
    let mut w = Vec::with_capacity(grid.xy_len());
    for ix in 0..grid.x.n {
        for iy in 0..grid.y.n {
            let (x, y) = (grid.x.centre(ix), grid.y.centre(iy));
            let lee = hills.iter().any(|h| {
                x > h.x + 0.2 * h.radius && x < h.x + 3.0 * h.radius && (y - h.y).abs() < h.radius
            });
            w.push(if lee { [0.0, 0.0] } else { [speed, 0.0] });
        }
    }
    w
}

/// The paper's MDP (56 000 states): 20 × 20 × 20 × 7 over [-100, 100)², ψ in [90°, 270°),
/// destination (-95, -5). `terrain_like` selects the lee-shaped wind, else uniform 0.4 m/s.
pub fn paper(terrain_like: bool) -> Scenario {
    let grid = Grid::PAPER;
    let terrain = AnalyticTerrain {
        base: 0.0,
        slope_x: 0.03,
        slope_y: 0.0,
        x0: -100.0,
        y0: 0.0,
        hills: vec![hill(0.0, 0.0, 50.0, 30.0), hill(-20.0, 20.0, 15.0, 40.0)],
    };
    let wind = if terrain_like {
        lee_wind(&grid, &terrain.hills, 0.4)
    } else {
        vec![[0.4, 0.0]; grid.xy_len()]
    };
    let goal = (
        grid.x.index_of(-95.0).unwrap(),
        grid.y.index_of(-5.0).unwrap(),
    );
    Scenario {
        blocked: vec![false; grid.xy_len()],
        grid,
        vehicle: paper_vehicle(),
        terrain,
        wind,
        goal,
    }
}

/// A 10-million-state problem: 200 × 200 × 36 × 7 (10 080 000 states) over a 2 km square
/// with five hills, ψ wrapping 360°, lee-shaped wind of 0.4 m/s, destination (-950, -50).
pub fn big() -> Scenario {
    let grid = Grid {
        x: Axis::new(-1000.0, 1000.0, 200),
        y: Axis::new(-1000.0, 1000.0, 200),
        psi: Axis::new(0.0, 360.0, 36),
        rate: Axis::new(-3.0, 3.0, 7),
    };
    let terrain = AnalyticTerrain {
        base: 0.0,
        slope_x: 0.01,
        slope_y: 0.0,
        x0: -1000.0,
        y0: 0.0,
        hills: vec![
            hill(0.0, 0.0, 300.0, 60.0),
            hill(-400.0, 300.0, 150.0, 80.0),
            hill(500.0, -400.0, 200.0, 40.0),
            hill(-600.0, -500.0, 120.0, 50.0),
            hill(300.0, 600.0, 250.0, 30.0),
        ],
    };
    let wind = lee_wind(&grid, &terrain.hills, 0.4);
    let goal = (
        grid.x.index_of(-950.0).unwrap(),
        grid.y.index_of(-50.0).unwrap(),
    );
    Scenario {
        blocked: vec![false; grid.xy_len()],
        grid,
        vehicle: paper_vehicle(),
        terrain,
        wind,
        goal,
    }
}
