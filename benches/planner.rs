//! Planner speed: the paper MDP (56 000 states, 3 actions) built and solved, target < 20 ms
//! on the 2-core build machine. Run with `cargo bench --bench planner`. The target figure is
//! `paper_mission/build_and_solve`: the bundled `mission/paper-hills.toml` with its planning
//! wind `terrain:0.4` (88 calm cells), as `leeway plan` builds it. Parts: `tables`
//! (climb angles, yaw moves, sub-step headings), `displacements` (eqs. 6-10 of every state
//! and action, alone), `build` (tables + displacements + transitions + rewards), one
//! Gauss-Seidel `sweep`, the solves (`solve_f32`: values stored as `f32`), `build_reused` (the
//! model of a moved goal from the previous one's, as the replan worker makes it), and
//! `build_and_solve` (the target). The 10-million-state
//! case is measured by `examples/plan_big.rs` (too slow for criterion's repetitions).

use criterion::{criterion_group, criterion_main, Criterion};
use leeway::mdp::solve::ValueIteration;
use leeway::mdp::solve::{solve, solve_with, Scheme, SolverSettings, Values};
use leeway::mdp::{Model, Problem, Tables};
use leeway::mission::Rewards;
use rayon::prelude::*;
use std::hint::black_box;

mod scenarios;

fn planner(c: &mut Criterion) {
    for (name, terrain_like) in [("uniform", false), ("lee", true)] {
        let sc = scenarios::paper(terrain_like);
        let p = Problem::new(
            sc.grid,
            sc.vehicle,
            Rewards::default(),
            &sc.terrain,
            &sc.wind,
            sc.goal,
            &sc.blocked,
        )
        .unwrap();
        let settings = SolverSettings::new(1e-6);
        let model = Model::build(&p);
        let mut g = c.benchmark_group(format!("paper_{name}"));
        g.sample_size(30);
        g.bench_function("tables", |b| b.iter(|| black_box(Tables::new(&p))));
        let grid = *model.grid();
        g.bench_function("displacements", |b| {
            b.iter(|| {
                (0..grid.len())
                    .into_par_iter()
                    .map(|s| model.tables.xy_displacements(grid.cell(s))[0][0])
                    .sum::<f64>()
            })
        });
        g.bench_function("build", |b| b.iter(|| black_box(Model::build(&p))));
        g.bench_function("sweep", |b| {
            b.iter_batched(
                || ValueIteration::init(&model, settings),
                |mut vi| black_box(vi.step()),
                criterion::BatchSize::LargeInput,
            )
        });
        g.bench_function("solve_gauss_seidel", |b| {
            b.iter(|| black_box(solve(&model, settings)))
        });
        let jacobi = SolverSettings {
            scheme: Scheme::Jacobi,
            ..settings
        };
        g.bench_function("solve_jacobi", |b| {
            b.iter(|| black_box(solve(&model, jacobi)))
        });
        g.bench_function("build_and_solve", |b| {
            b.iter(|| black_box(solve(&Model::build(&p), settings)))
        });
        g.finish();
    }
}

/// The bundled paper mission under `terrain:0.4`, as `leeway plan` plans it.
fn paper_mission(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mission/paper-hills.toml");
    let m = leeway::mission::load(std::path::Path::new(path)).unwrap();
    let rule = "terrain:0.4".parse().unwrap();
    let t = leeway::mdp::MissionTables::new(&m, Some(&rule)).unwrap();
    let p = Problem::from_mission(&m, &t).unwrap();
    let settings = SolverSettings::new(m.rewards.epsilon);
    let model = Model::build(&p);
    let mut g = c.benchmark_group("paper_mission");
    g.sample_size(50);
    g.bench_function("build", |b| b.iter(|| black_box(Model::build(&p))));
    g.bench_function("solve", |b| b.iter(|| black_box(solve(&model, settings))));
    g.bench_function("solve_f32", |b| {
        b.iter(|| black_box(solve_with(&model, settings, Values::F32)))
    });
    let (gx, gy) = p.goal_xy;
    let moved = Problem {
        goal_xy: (gx + 3, gy + 4),
        ..p
    };
    g.bench_function("build_reused", |b| {
        b.iter(|| black_box(Model::build_reusing(&moved, &model)))
    });
    g.bench_function("build_and_solve", |b| {
        b.iter(|| black_box(solve(&Model::build(&p), settings)))
    });
    g.finish();
}

criterion_group!(benches, paper_mission, planner);
criterion_main!(benches);
