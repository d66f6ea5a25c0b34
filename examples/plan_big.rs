//! Build and solve a 10-million-state MDP (200 × 200 × 36 × 7 over 2 km, five hills, ψ
//! wrapping) and print the time of each part: tables, displacements + transitions + rewards,
//! every sweep, the total, the displacements alone, and the peak resident memory (`VmHWM` of
//! `/proc/self/status`, Linux) with the load average (the machine may be shared). Run with
//! `cargo build --release --example plan_big && target/release/examples/plan_big`.
//! Pass `paper` as the first argument for the 56 000-state paper MDP instead, `--jacobi` for
//! plain Jacobi sweeps, `--blocks N` for at most N Gauss-Seidel blocks (default 4), `--repeat N` to build and solve N times and report the fastest run
//! (robust on a loaded machine), `--build-only` / `--no-alone` to count one part's
//! instructions under callgrind (build only; build and solve without the displacements
//! pass), `--write PATH` to plan once more through `leeway plan`'s
//! library path (`planning::run`) and write the policy file (e.g. for `leeway policy info`),
//! `--distinct-wind` to add 10⁻⁶ k m/s across the flow in x-y cell k (a wind that differs in
//! every cell, like `flow:`'s, so no cell shares its moves with another), `--f32` to store the
//! values as `f32` (`leeway::mdp::values`), `--sweep from-goal` for Gauss-Seidel sweeps
//! outward from the goal (`leeway::mdp::sweep_order`), `--compare` to solve with these
//! settings and then the default ones (`f64`, alternating) and print `max |ΔV|` and how many
//! actions differ (two solutions held: not for the peak).
//!
//! Measured at load average 9.5-10 on the shared 2-core machine (docs/performance.md): the
//! big grid with `--f32` in 53 sweeps alternating, 46 from the goal, 25.7-25.8 s wall, 221 MB
//! peak; `paper` 20 sweeps alternating, 30 from the goal (max |ΔV| 9.9e-7, no action
//! differs); callgrind on `paper --no-alone`: the sweep's blocks 156.6 M instructions
//! (157.3 M before values could be `f32`, 167.3 M with them before `Value::widen_into` and
//! `mix_cell` never inlined).

#[path = "common/solver_flags.rs"]
mod solver_flags;
use leeway::mdp::solve::{solve_reporting, Scheme, SolverSettings};
use leeway::mdp::{Model, Problem};
use leeway::mission::Rewards;
use rayon::prelude::*;
use std::time::Instant;

#[path = "../benches/scenarios.rs"]
mod scenarios;

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "big".into());
    let args: Vec<String> = std::env::args().collect();
    let jacobi = args.iter().any(|a| a == "--jacobi");
    let (values, order) = solver_flags::solver_flags(&args);
    let compare = args.iter().any(|a| a == "--compare");
    // For instruction counts of one part (`valgrind --tool=callgrind`): build only, or build
    // and solve without the separate displacements pass.
    let build_only = args.iter().any(|a| a == "--build-only");
    let no_alone = build_only || args.iter().any(|a| a == "--no-alone");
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
    let write = args
        .iter()
        .position(|a| a == "--write")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let mut sc = match which.as_str() {
        "paper" => scenarios::paper(true),
        _ => scenarios::big(),
    };
    // A wind that differs in every cell (as `flow:` and `field:` give), which shares no
    // moves between cells: the per-cell path of the move table.
    if args.iter().any(|a| a == "--distinct-wind") {
        for (k, f) in sc.wind.iter_mut().enumerate() {
            f[1] += 1e-6 * k as f64;
        }
    }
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
    // With --write, only the plan through `planning::run` (its report has the timings).
    let runs = if write.is_some() { 0 } else { repeat };
    for _ in 0..runs {
        let t0 = Instant::now();
        let model = Model::build(&p);
        let built = t0.elapsed();
        if build_only {
            println!("build {:.1} ms", built.as_secs_f64() * 1e3);
            continue;
        }
        let scheme = if jacobi {
            Scheme::Jacobi
        } else {
            Scheme::GaussSeidel { blocks }
        };
        let settings = SolverSettings {
            scheme,
            values,
            order,
            ..SolverSettings::new(1e-6)
        };
        let run = report(&model, settings);
        if compare {
            let default = SolverSettings {
                scheme,
                ..SolverSettings::new(1e-6)
            };
            let other = report(&model, default);
            let worst = run
                .values
                .iter()
                .zip(&other.values)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let moved = run
                .actions
                .iter()
                .zip(&other.actions)
                .filter(|(a, b)| a != b)
                .count();
            println!(
                "{values}, {order} against f64, alternating: max |dV| {worst:.3e}, {moved} of {} \
                 actions differ",
                run.actions.len()
            );
        }
        let total = t0.elapsed();
        println!(
            "total {:.1} ms (build {:.1} ms)",
            total.as_secs_f64() * 1e3,
            built.as_secs_f64() * 1e3
        );
        best = Some(best.map_or(total, |b: std::time::Duration| b.min(total)));
        if no_alone {
            continue;
        }
        // The displacements alone (the build fuses them with transitions and rewards).
        let td = Instant::now();
        let g = *model.grid();
        let sum: f64 = (0..g.len())
            .into_par_iter()
            .map(|s| model.tables.xy_displacements(g.cell(s))[0][0])
            .sum();
        println!(
            "displacements alone (all states, 3 actions): {:.1} ms (checksum {sum:.3})",
            td.elapsed().as_secs_f64() * 1e3
        );

        drop(run);
    }
    if let Some(path) = write {
        let settings = SolverSettings {
            scheme: Scheme::GaussSeidel { blocks },
            values,
            order,
            ..SolverSettings::new(1e-6)
        };
        let (_, report) = leeway::planning::run(
            &p,
            [0; 32],
            None,
            settings,
            std::path::Path::new(&path),
            leeway::planning::Progress::Auto,
        )
        .expect("plan");
        println!("plan -> {path}: {report}");
    }
    if runs > 1 {
        println!(
            "fastest of {repeat}: {:.1} ms",
            best.unwrap().as_secs_f64() * 1e3
        );
    }
    println!(
        "peak memory (VmHWM) {}, load average {}",
        proc_field("/proc/self/status", "VmHWM:").unwrap_or_else(|| "unavailable".into()),
        std::fs::read_to_string("/proc/loadavg")
            .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
            .unwrap_or_else(|_| "unavailable".into())
    );
}

/// The value of the `/proc` line starting with `key`, e.g. `VmHWM:  919028 kB`.
fn proc_field(path: &str, key: &str) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    Some(line[key.len()..].trim().to_string())
}

fn report(model: &Model, settings: SolverSettings) -> leeway::mdp::Solution {
    let sc_len = model.grid().len();
    println!(
        "{} states, {} threads: tables {:.3} s, displacements+transitions+rewards {:.3} s, model {:.0} MB ({:?} distinct shape and reward blocks), reach {} rows",
        sc_len,
        rayon::current_num_threads(),
        model.timings.tables.as_secs_f64(),
        model.timings.moves.as_secs_f64(),
        model.heap_bytes() as f64 / 1e6,
        model.moves().distinct(),
        model.reach_rows()
    );
    let (values, order) = (settings.values, settings.order);
    let jacobi = settings.scheme == Scheme::Jacobi;
    let padded = model.layout().len();
    let arrays = if jacobi { 5 } else { 4 };
    println!(
        "solver arrays ({values}): {arrays} x {padded} padded values = {:.0} MB, actions {:.0} MB",
        (arrays * padded * values.bytes()) as f64 / 1e6,
        sc_len as f64 / 1e6
    );
    let mut times = Vec::new();
    let mut last = Instant::now();
    let on_sweep = |s: u32, r: f64| {
        times.push(last.elapsed());
        last = Instant::now();
        if s.is_multiple_of(20) {
            eprintln!("sweep {s}: residual {r:.3e}");
        }
    };
    let sol = solve_reporting(model, settings, on_sweep);
    let ms: Vec<String> = times
        .iter()
        .map(|t| format!("{:.1}", t.as_secs_f64() * 1e3))
        .collect();
    println!("sweep times (ms): {}", ms.join(" "));
    println!(
        "{:?} {values} {order}: {} sweeps in {:.3} s ({:.1} ms/sweep), residual {:.3e}, {:?}",
        settings.scheme,
        sol.sweeps,
        sol.sweep_time.as_secs_f64(),
        sol.sweep_time.as_secs_f64() * 1e3 / f64::from(sol.sweeps.max(1)),
        sol.residual,
        sol.termination
    );
    sol
}
