//! What the daemon's replan of the bundled paper mission (`mission/paper-hills.toml`, its own
//! wind rule, 56 000 states) is made of, on one solver thread as the daemon's worker runs it:
//! the problem (mission tables: terrain, designated wind), the model (fresh, and reused from
//! the previous destination's: [`leeway::mdp::Model::build_reusing`]), the sweeps and the
//! policy assembly, then the whole [`leeway::replan::replan`] and
//! [`leeway::replan::replan_reusing`], each the fastest of `--repeat N` runs (default 20;
//! the machine may be shared) with the load average. Destinations alternate between two
//! points, so every reused replan moves the goal. `--f32` and `--sweep from-goal` plan the
//! first policy with `f32` values or sweeps outward from the goal, and every replan then
//! solves as that policy's solver record says. At load average 10.1 on one shared core
//! (`taskset -c 1`, `--repeat 10`): the reused replan 85 ms, value iteration 62 ms of it (47
//! sweeps); `--sweep from-goal` 88 sweeps.
//!
//! Run: `cargo build --release --example replan_parts && taskset -c 0
//! target/release/examples/replan_parts`.

#[path = "common/solver_flags.rs"]
mod solver_flags;
use leeway::mdp::model::Rebuilt;
use leeway::mdp::solve::{solve, SolverSettings};
use leeway::mdp::{MissionTables, Model, Problem};
use leeway::mission::Mission;
use leeway::policy::Policy;
use leeway::replan::{replan, replan_reusing, ReplanRequest};
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let repeat: usize = args
        .iter()
        .position(|a| a == "--repeat")
        .and_then(|i| args.get(i + 1))
        .map_or(20, |n| n.parse().expect("--repeat N"));
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mission/paper-hills.toml");
    let m = leeway::mission::load(std::path::Path::new(path)).expect("the paper mission");
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a pool");
    let (values, order) = solver_flags::solver_flags(&args);
    let settings = SolverSettings {
        values,
        order,
        ..SolverSettings::new(m.rewards.epsilon)
    };
    println!("solver: values {values}, sweep order {order}");
    one.install(|| run(&m, settings, repeat));
    println!(
        "load average {}",
        std::fs::read_to_string("/proc/loadavg")
            .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
            .unwrap_or_else(|_| "unavailable".into())
    );
}

fn run(m: &Mission, settings: SolverSettings, repeat: usize) {
    let here = leeway::planning::plan_mission(
        m,
        None,
        settings,
        &std::env::temp_dir().join("replan_parts.policy"),
        leeway::planning::Progress::Log,
    )
    .expect("the paper plan")
    .0;
    let to = [[-45.0, 75.0], [85.0, -85.0]];
    let mut parts: [Vec<Duration>; 6] = Default::default();
    let sweeps = time_parts(m, &here, to, repeat, &mut parts);
    let whole = time_replans(m, &here, to, repeat, &mut parts[5]);
    print(&parts, sweeps, &whole);
}

/// The parts of `repeat` replans (destinations alternating between `to`) into `parts[0..5]`;
/// returns the sweeps of the last.
fn time_parts(
    m: &Mission,
    here: &Policy,
    to: [[f64; 2]; 2],
    repeat: usize,
    parts: &mut [Vec<Duration>; 6],
) -> u32 {
    let moved = to.map(|d| Mission {
        destination: d,
        ..m.clone()
    });
    let mut previous = None;
    let mut sweeps = 0;
    for i in 0..repeat {
        let mm = &moved[i % 2];
        let t = Instant::now();
        let tables = MissionTables::new(mm, None).expect("tables");
        let p = Problem::from_mission(mm, &tables).expect("problem");
        parts[0].push(t.elapsed());
        let t = Instant::now();
        let fresh = Model::build(&p);
        parts[1].push(t.elapsed());
        let t = Instant::now();
        let model = match previous.take() {
            Some(prev) => {
                let model = Model::build_reusing(&p, &prev).0;
                parts[2].push(t.elapsed());
                model
            }
            None => fresh,
        };
        let t = Instant::now();
        let sol = solve(&model, here.meta.solver);
        parts[3].push(t.elapsed());
        sweeps = sol.sweeps;
        let t = Instant::now();
        let policy = Policy::new(
            &p,
            mm.canonical_digest(),
            here.meta.wind_rule,
            here.meta.solver,
            sol,
        );
        parts[4].push(t.elapsed());
        std::hint::black_box(policy);
        previous = Some(model);
    }
    sweeps
}

/// `repeat` whole replans from a fresh model (into `fresh_times`) and from the last one's (returned,
/// with how the model was made and the sweeps), checked to give the same policy.
fn time_replans(
    m: &Mission,
    here: &Policy,
    to: [[f64; 2]; 2],
    repeat: usize,
    fresh_times: &mut Vec<Duration>,
) -> Vec<(Duration, Rebuilt, u32)> {
    let mut cache = None;
    let mut whole = Vec::new();
    for i in 0..repeat {
        let req = ReplanRequest {
            destination: Some(to[i % 2]),
            ..Default::default()
        };
        let t = Instant::now();
        let fresh = replan(m, here, &req).expect("replan");
        fresh_times.push(t.elapsed());
        let t = Instant::now();
        let reused = replan_reusing(m, here, &req, &mut cache).expect("replan");
        whole.push((t.elapsed(), reused.rebuilt, reused.sweeps));
        assert_eq!(fresh.policy.actions, reused.policy.actions);
        assert_eq!(fresh.policy.values, reused.policy.values);
    }
    whole
}

fn print(parts: &[Vec<Duration>; 6], sweeps: u32, whole: &[(Duration, Rebuilt, u32)]) {
    let ms = |d: &Duration| d.as_secs_f64() * 1e3;
    let min = |v: &[Duration]| v.iter().min().map_or(f64::NAN, ms);
    let names = [
        "problem (mission tables)",
        "model, fresh build",
        "model, reused (goal moved)",
        "value iteration",
        "policy assembly",
        "replan (fresh model)",
    ];
    for (name, v) in names.iter().zip(parts) {
        println!("{name:28} {:8.2} ms (fastest of {})", min(v), v.len());
    }
    println!("value iteration: {sweeps} sweeps");
    let reused: Vec<Duration> = whole.iter().skip(1).map(|w| w.0).collect();
    println!(
        "{:28} {:8.2} ms (fastest of {}; {:?}, {} sweeps)",
        "replan (reused model)",
        min(&reused),
        reused.len(),
        whole.last().map(|w| w.1),
        whole.last().map_or(0, |w| w.2)
    );
}
