//! A test mission over `terrain`: the grid's x-y extent is the area the vehicle may fly, calm
//! air, the default vehicle keys, nothing else.

use leeway::grid::{Axis, Grid};
use leeway::mission::{Mission, Rewards, Vehicle};
use leeway::terrain::Terrain;
use leeway::wind::WindRule;

pub fn mission(terrain: Terrain, x: [f64; 2], y: [f64; 2]) -> Mission {
    Mission {
        name: "test".into(),
        site: None,
        grid: Grid {
            x: Axis::new(x[0], x[1], 20),
            y: Axis::new(y[0], y[1], 10),
            psi: Axis::new(0.0, 360.0, 24),
            rate: Axis::new(-3.0, 3.0, 7),
        },
        vehicle: Vehicle::PAPER,
        terrain,
        wind: WindRule::Uniform {
            speed: 0.0,
            towards_deg: 0.0,
        },
        wind_field: None,
        flow_ground: Default::default(),
        destination: [0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1])],
        starts: vec![],
        obstacles: vec![],
        rewards: Rewards::default(),
    }
}
