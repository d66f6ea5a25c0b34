//! Issue 30's synthetic ramps, flown by the simulated flight controller alone: straight at 1 m/s
//! airspeed into a 0.6 m/s headwind with a 0.1 m/s downdraft, the height target 5 m above the
//! ground under the vehicle (no look-ahead, no guard: those are the pilot's), over ramps rising
//! 5 m in 17 m, 10 m in 35 m and 6 m in 12 m. With the heave loop climbing as fast as the
//! airframe can, none of them is flown into the ground.

#[path = "support/mission.rs"]
mod support;

use leeway::mission::Mission;
use leeway::terrain::{HeightMap, Raster, Terrain};
use leeway_sitl::sim::{Mode, Setpoint, SimConfig, Simulator, StartPose};
use leeway_sitl::wind::{vtk, TruthWind, WindGrid};

/// Where each ramp starts, m north of the start point.
const RAMP_X: f64 = 40.0;

/// Flat ground, then a straight rise of `rise` m over `run` m starting at [`RAMP_X`], then a
/// plateau: a raster of 0.5 m cells along x (two columns: the same along y).
fn ramp(rise: f64, run: f64) -> Terrain {
    let cell = 0.5;
    let (x0, rows) = (-50.0, 700);
    let mut z = Vec::with_capacity(rows * 2);
    for i in 0..rows {
        let x = x0 + i as f64 * cell;
        let h = rise * ((x - RAMP_X) / run).clamp(0.0, 1.0);
        z.extend([h, h]);
    }
    Terrain::Raster(Raster::from_local(rows, 2, cell, x0, 0.0, z).unwrap())
}

fn mission(terrain: Terrain) -> Mission {
    support::mission(terrain, [-50.0, 300.0], [-50.0, 50.0])
}

/// The lowest height of the centre of buoyancy above the ground from the start to 30 m past
/// the ramp's top, and whether it crashed.
fn fly_ramp(rise: f64, run: f64, field: &std::path::Path) -> (f64, bool) {
    let terrain = ramp(rise, run);
    let mut cfg = SimConfig::new(
        mission(terrain.clone()),
        StartPose {
            x: 0.0,
            y: 0.0,
            heading_deg: 0.0,
        },
    );
    cfg.wind = TruthWind::Field {
        path: field.to_path_buf(),
    };
    let mut s = Simulator::new(cfg).unwrap();
    s.set_armed(true).unwrap();
    s.set_mode(Mode::Guided);
    let mut lowest = f64::INFINITY;
    let end = RAMP_X + run + 30.0;
    for _ in 0..4000 {
        let o = s.observe();
        lowest = lowest.min(o.height_agl);
        if o.crashed || o.position_ned[0] > end {
            return (lowest, o.crashed);
        }
        let ground = terrain.height(o.position_ned[0], o.position_ned[1]);
        let sp = Setpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: -(ground + 5.0),
        };
        s.set_setpoint(sp, s.time_s());
        s.step_for(0.1);
    }
    panic!("{rise} m in {run} m: never reached the end of the ramp");
}

#[test]
fn the_ramps_are_climbed_into_a_headwind_and_a_downdraft() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("headwind-downdraft.vtk");
    // Air towards the south (against the vehicle) at 0.6 m/s, sinking at 0.1 m/s.
    let g = WindGrid::from_fn(
        [-60.0, -60.0, -5.0],
        [5.0, 5.0, 5.0],
        [75, 25, 12],
        |_, _, _| [-0.6, 0.0, -0.1],
    );
    vtk::write(&g, &field, vtk::Encoding::Binary).unwrap();
    for (rise, run) in [(5.0, 17.0), (10.0, 35.0), (6.0, 12.0)] {
        let (lowest, crashed) = fly_ramp(rise, run, &field);
        println!("{rise} m in {run} m: lowest {lowest:.2} m above the ground, crashed {crashed}");
        assert!(
            !crashed && lowest > 2.0,
            "{rise} m in {run} m: lowest {lowest}, crashed {crashed}"
        );
    }
}
