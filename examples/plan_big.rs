//! Build and solve a 10-million-state MDP (200 × 200 × 36 × 7 over 2 km, five hills, ψ
//! wrapping) and print the time of each part. Measure the peak memory with
//! `cargo build --release --example plan_big && /usr/bin/time -v target/release/examples/plan_big`.
//! Pass `paper` as the first argument for the 56 000-state paper MDP instead, `--jacobi` for
//! plain Jacobi sweeps, `--blocks N` for at most N Gauss-Seidel blocks (default 4), `--repeat N` to build and solve N times and report the fastest run
//! (robust on a loaded machine).

use leeway::mdp::solve::{Scheme, SolverSettings, ValueIteration};
use leeway::mdp::{Model, Problem};
use leeway::mission::Rewards;
use std::time::Instant;

#[path = "../benches/scenarios.rs"]
mod scenarios;

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "big".into());
    let args: Vec<String> = std::env::args().collect();
    let jacobi = args.iter().any(|a| a == "--jacobi");
    let repeat: usize = args
        .iter()
        .position(|a| a == "--repeat")
        .and_then(|i| args.get(i + 1))
        .map_or(1, |n| n.parse().expect("--repeat N"));
    let blocks: u32 = args
        .iter()
        .position(|a| a == "--blocks")
        .and_then(|i| args.get(i + 1))
        .map_or(4, |n| n.parse().expect("--blocks N"));
    let sc = match which.as_str() {
        "paper" => scenarios::paper(true),
        _ => scenarios::big(),
    };
    let p = Problem::new(
        sc.grid,
        sc.vehicle,
        Rewards::default(),
        &sc.terrain,
        &sc.wind,
        sc.goal,
        &sc.blocked,
    )
    .expect("valid scenario");
    let mut best = None;
    for _ in 0..repeat {
        let t0 = Instant::now();
        let model = Model::build(&p);
        let built = t0.elapsed();
        let run = report(&model, jacobi, blocks);
        let total = t0.elapsed();
        println!(
            "total {:.1} ms (build {:.1} ms)",
            total.as_secs_f64() * 1e3,
            built.as_secs_f64() * 1e3
        );
        best = Some(best.map_or(total, |b: std::time::Duration| b.min(total)));
        drop(run);
    }
    if repeat > 1 {
        println!(
            "fastest of {repeat}: {:.1} ms",
            best.unwrap().as_secs_f64() * 1e3
        );
    }
}

fn report(model: &Model, jacobi: bool, blocks: u32) -> leeway::mdp::Solution {
    let sc_len = model.grid().len();
    println!(
        "{} states, {} threads: tables {:.3} s, displacements+transitions+rewards {:.3} s, model {:.0} MB, reach {} rows",
        sc_len,
        rayon::current_num_threads(),
        model.timings.tables.as_secs_f64(),
        model.timings.moves.as_secs_f64(),
        model.heap_bytes() as f64 / 1e6,
        model.reach_rows
    );
    let mut settings = SolverSettings::new(1e-6);
    settings.scheme = Scheme::GaussSeidel { blocks };
    if jacobi {
        settings.scheme = Scheme::Jacobi;
    }
    let sol = ValueIteration::init(model, settings).run(|s, r| {
        if s % 20 == 0 {
            eprintln!("sweep {s}: residual {r:.3e}");
        }
    });
    println!(
        "{:?}: {} sweeps in {:.3} s ({:.1} ms/sweep), residual {:.3e}, {:?}",
        settings.scheme,
        sol.sweeps,
        sol.sweep_time.as_secs_f64(),
        sol.sweep_time.as_secs_f64() * 1e3 / f64::from(sol.sweeps.max(1)),
        sol.residual,
        sol.termination
    );
    sol
}
