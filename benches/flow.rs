//! Speed of the flow wind (`flow:`, src/wind/flow): the mass-consistent solve and the
//! sampling at cruise height, on one thread (the solve is sequential).
//!
//! - `paper-hills`: the bundled paper mission at the planner's needs (its 20 × 20 grid of
//!   10 m cells: 5 m columns over the area and its margin, 20 layers), `flow:0.4`;
//! - `2 km square`: a 2 km × 2 km area of 20 m planning cells (10 m columns) over five
//!   cosine hills 30-60 m high, `flow:0.4:30`.
//!
//! Each case prints its mesh, conjugate-gradient iterations and the solve's memory
//! estimate (`flow::mesh_bytes`) once. Run: `cargo bench --bench flow`.

use criterion::{criterion_group, criterion_main, Criterion};
use leeway::grid::{Axis, Grid};
use leeway::terrain::{AnalyticTerrain, HeightMap, Hill};
use leeway::wind::flow::mesh::{MeshSpec, LAYERS};
use leeway::wind::flow::{designate_flow, mesh_bytes, solve_flow, FlowSettings};
use std::hint::black_box;
use std::time::Duration;

fn paper() -> leeway::mission::Mission {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mission/paper-hills.toml");
    leeway::mission::load(std::path::Path::new(path)).unwrap()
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

/// Five hills over a 2 km square.
fn hills() -> AnalyticTerrain {
    AnalyticTerrain {
        base: 0.0,
        slope_x: 0.01,
        slope_y: 0.0,
        x0: -1000.0,
        y0: 0.0,
        hills: vec![
            hill(-400.0, -300.0, 300.0, 60.0),
            hill(300.0, 200.0, 250.0, 45.0),
            hill(-100.0, 500.0, 200.0, 30.0),
            hill(500.0, -500.0, 150.0, 40.0),
            hill(0.0, 0.0, 120.0, 35.0),
        ],
    }
}

fn square_grid() -> Grid {
    Grid {
        x: Axis::new(-1000.0, 1000.0, 100),
        y: Axis::new(-1000.0, 1000.0, 100),
        psi: Axis::new(0.0, 360.0, 20),
        rate: Axis::new(-3.0, 3.0, 7),
    }
}

/// Prints the mesh, iterations and memory of one solve.
fn describe(name: &str, grid: &Grid, terrain: &dyn HeightMap, s: &FlowSettings, free: [f64; 2]) {
    let spec = MeshSpec::for_area(grid, terrain, s.cruise_agl);
    let t = std::time::Instant::now();
    let f = solve_flow(spec, terrain, free, s).unwrap();
    eprintln!(
        "{name}: mesh {} x {} x {LAYERS} of {} m columns ({} cells), top {:.0} m, {} CG \
         iterations to {:.1e}, {:.2} s, memory estimate {:.1} MiB",
        spec.nx,
        spec.ny,
        spec.h,
        spec.cells(),
        spec.top,
        f.iterations,
        f.relative_residual,
        t.elapsed().as_secs_f64(),
        mesh_bytes(spec.nx, spec.ny, LAYERS) as f64 / (1u64 << 20) as f64
    );
}

fn bench(c: &mut Criterion) {
    let m = paper();
    let s = m.flow_settings();
    describe("paper-hills", &m.grid, &m.terrain, &s, [0.4, 0.0]);
    let mut g = c.benchmark_group("flow");
    g.sample_size(10);
    g.bench_function("designate flow:0.4 paper-hills (1 thread)", |b| {
        b.iter(|| designate_flow(black_box(0.4), 0.0, &m.grid, &m.terrain, &s).unwrap())
    });
    let square = square_grid();
    let terrain = hills();
    let d = leeway::wind::unit_towards(30.0);
    describe(
        "2 km square",
        &square,
        &terrain,
        &s,
        [0.4 * d[0], 0.4 * d[1]],
    );
    g.measurement_time(Duration::from_secs(60));
    g.bench_function(
        "designate flow:0.4:30 2 km square, 10 m columns (1 thread)",
        |b| b.iter(|| designate_flow(black_box(0.4), 30.0, &square, &terrain, &s).unwrap()),
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
