//! The paper mission planned 200 times in a row, with the best, median and 90th-percentile
//! time of each part: the model build (and its tables and moves), the solver's set-up, and
//! the sweeps. Criterion (`cargo bench --bench planner -- paper_mission`) gives the means;
//! this shows the spread on a shared machine. Run with
//! `cargo run --release --example plan_parts [-- WIND]` (default `terrain:0.4`).

use leeway::mdp::solve::{SolverSettings, ValueIteration};
use leeway::mdp::{MissionTables, Model, Problem};
use std::time::Instant;

const RUNS: usize = 200;

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mission/paper-hills.toml");
    let m = leeway::mission::load(std::path::Path::new(path)).expect("the bundled mission");
    let wind = std::env::args().nth(1).unwrap_or("terrain:0.4".into());
    let rule = wind.parse().expect("a planning wind such as terrain:0.4");
    let t = MissionTables::new(&m, Some(&rule)).unwrap();
    let p = Problem::from_mission(&m, &t).expect("the bundled mission's problem");
    let settings = SolverSettings::new(m.rewards.epsilon);
    let names = ["build", "tables", "moves", "init", "sweeps", "total"];
    let mut runs: Vec<[f64; 6]> = Vec::with_capacity(RUNS);
    for _ in 0..RUNS {
        let t0 = Instant::now();
        let model = Model::build(&p);
        let t1 = Instant::now();
        let vi = ValueIteration::init(&model, settings);
        let t2 = Instant::now();
        let solution = vi.run(|_, _| {});
        let t3 = Instant::now();
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
        runs.push([
            ms(t1 - t0),
            ms(model.timings.tables),
            ms(model.timings.moves),
            ms(t2 - t1),
            ms(t3 - t2),
            ms(t3 - t0),
        ]);
        assert!(solution.residual < settings.epsilon);
    }
    println!(
        "paper mission, {wind}, {RUNS} plans, {} threads (ms):",
        rayon::current_num_threads()
    );
    println!("{:>8} {:>7} {:>7} {:>7}", "part", "best", "median", "p90");
    for (i, name) in names.iter().enumerate() {
        let mut v: Vec<f64> = runs.iter().map(|r| r[i]).collect();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q) as usize];
        println!(
            "{name:>8} {:>7.2} {:>7.2} {:>7.2}",
            at(0.0),
            at(0.5),
            at(0.9)
        );
    }
    let mean = runs.iter().map(|r| r[5]).sum::<f64>() / runs.len() as f64;
    println!("mean total {mean:.2} ms");
}
