//! Fly the paper mission in-process: plan, then fly each start and print what happened.
//! `cargo run --release -p leeway-sitl --example fly_paper -- [PLAN_WIND] [TRUE_WIND] [paper|expected]`

use leeway::mdp::solve::{solve, Scheme, SolverSettings};
use leeway::mdp::{MissionTables, Model, Problem};
use leeway_sitl::inprocess::{fly, FlightConfig};
use leeway_sitl::sim::{SimConfig, Simulator, StartPose};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let plan_wind = args.first().map(String::as_str).unwrap_or("terrain:0.4");
    let true_wind = args.get(1).map(String::as_str).unwrap_or("analytic:0.4");
    let rule = args
        .get(2)
        .map(String::as_str)
        .unwrap_or("paper")
        .parse()
        .map_err(anyhow::Error::msg)?;
    let m = leeway::mission::load(Path::new("mission/paper-hills.toml"))?;
    let tables = MissionTables::new(&m, Some(&plan_wind.parse()?))?;
    let problem = Problem::from_mission(&m, &tables)?;
    let model = Model::build(&problem);
    let sol = solve(
        &model,
        SolverSettings {
            max_sweeps: 10_000,
            scheme: Scheme::default(),
            ..SolverSettings::new(m.rewards.epsilon)
        },
    );
    for start in &m.starts {
        let mut cfg = SimConfig::new(m.clone(), StartPose::from(start));
        cfg.wind = true_wind.parse()?;
        let mut sim = Simulator::new(cfg)?;
        let t0 = std::time::Instant::now();
        let f = fly(
            &mut sim,
            &problem,
            &sol.values,
            &FlightConfig {
                rule,
                ..Default::default()
            },
        );
        let (closest, at) = f.closest_approach(m.destination);
        println!(
            "start {}: {:?} at t = {:.0} s, closest {:.1} m at {:.0} s, min AGL {:.2} m, flown {:.0} m, {} decisions, {:.2} s wall",
            start.name, f.ending, f.time_s, closest, at, f.min_agl(), f.distance(), f.decisions.len(), t0.elapsed().as_secs_f64()
        );
        let track: Vec<[f64; 2]> = f
            .track
            .iter()
            .map(|o| [o.position_ned[0], o.position_ned[1]])
            .collect();
        leeway::plot::plot_trajectory(
            &m,
            &[(format!("start {}", start.name), track)],
            Path::new(&format!("/tmp/fly-{}.png", start.name)),
        )?;
    }
    Ok(())
}
