//! Replan speed, since the daemon flies the old plan until the new one is ready: from a request (a
//! new destination) to the new policy in memory, through the one function the daemon's worker runs
//! (`leeway::replan::replan`: tables, model, sweeps from V = 0, policy assembly; the file write is
//! not included, it happens after, on the worker's thread). Two grids:
//! - `paper`: the bundled paper mission (20 × 20 × 20 × 7 = 56 000 states), `terrain:0.4`;
//! - `big`: the same terrain and vehicle over a 1 km square in 10 m cells with a wrapping
//!   heading axis (100 × 100 × 20 × 7 = 1 400 000 states).
//!
//! Each on one solver thread (`1_thread`: the daemon's worker, `DAEMON_THREADS`) and on
//! rayon's default pool (`all_threads`), from a fresh model, and on one thread from the
//! previous replan's model as the daemon's worker keeps it (`1_thread_reused`:
//! `leeway::replan::replan_reusing`, destinations alternating between two points so the goal
//! moves every time). For a Raspberry-Pi-class estimate run the one-thread
//! cases pinned to a core: `taskset -c 0 cargo bench --bench replan -- 1_thread` (see the
//! issue-16 note for the factor applied). Run: `cargo bench --bench replan`.

use criterion::{criterion_group, criterion_main, Criterion};
use leeway::grid::{Axis, Grid};
use leeway::mdp::solve::{Solution, SolverSettings, Termination};
use leeway::mdp::{MissionTables, Problem};
use leeway::mission::Mission;
use leeway::policy::Policy;
use leeway::replan::{replan, replan_reusing, ReplanRequest};
use std::hint::black_box;

fn paper() -> Mission {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mission/paper-hills.toml");
    leeway::mission::load(std::path::Path::new(path)).unwrap()
}

/// The paper mission over a 1 km square (1.4 million states).
fn big() -> Mission {
    let mut m = paper();
    m.grid = Grid {
        x: Axis::new(-500.0, 500.0, 100),
        y: Axis::new(-500.0, 500.0, 100),
        psi: Axis::new(0.0, 360.0, 20),
        rate: m.grid.rate,
    };
    m.destination = [-450.0, -5.0];
    m
}

/// The policy flown now: the mission's tables with zero values (a replan starts from V = 0
/// and reads only the current policy's wind, obstacle cells and solver settings).
fn current(m: &Mission) -> Policy {
    let rule = "terrain:0.4".parse().unwrap();
    let t = MissionTables::new(m, Some(&rule)).unwrap();
    let p = Problem::from_mission(m, &t).unwrap();
    let n = m.grid.len();
    let solution = Solution {
        values: vec![0.0; n],
        actions: vec![0; n],
        sweeps: 0,
        residual: 0.0,
        termination: Termination::Converged,
        sweep_time: std::time::Duration::ZERO,
    };
    Policy::new(
        &p,
        m.canonical_digest(),
        Some(rule),
        SolverSettings::new(m.rewards.epsilon),
        solution,
    )
}

fn bench_grid(c: &mut Criterion, name: &str, m: &Mission, to: [[f64; 2]; 2], samples: usize) {
    let now = current(m);
    let [req, back] = to.map(|d| ReplanRequest {
        destination: Some(d),
        ..Default::default()
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let r = one.install(|| replan(m, &now, &req)).unwrap();
    eprintln!(
        "{name}: {} states, {} sweeps, {:.1} ms once on 1 thread",
        m.grid.len(),
        r.sweeps,
        r.elapsed.as_secs_f64() * 1e3
    );
    let mut g = c.benchmark_group(format!("replan_{name}"));
    g.sample_size(samples);
    g.bench_function("1_thread", |b| {
        b.iter(|| one.install(|| black_box(replan(m, &now, &req).unwrap())))
    });
    g.bench_function("all_threads", |b| {
        b.iter(|| black_box(replan(m, &now, &req).unwrap()))
    });
    let mut model = None;
    let mut flip = false;
    g.bench_function("1_thread_reused", |b| {
        b.iter(|| {
            flip = !flip;
            let r = if flip { &req } else { &back };
            one.install(|| black_box(replan_reusing(m, &now, r, &mut model).unwrap()))
        })
    });
    g.finish();
}

fn replans(c: &mut Criterion) {
    bench_grid(c, "paper", &paper(), [[-45.0, 75.0], [85.0, -85.0]], 30);
    bench_grid(c, "big", &big(), [[-200.0, 300.0], [300.0, -200.0]], 10);
}

criterion_group!(benches, replans);
criterion_main!(benches);
