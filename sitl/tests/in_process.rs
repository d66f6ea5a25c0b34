//! The whole loop without sockets: leeway plans the paper mission, its pilot flies the 6-DOF
//! simulator in the analytic terrain-disturbed wind, and the flight must reach the goal.

use leeway::mdp::solve::{solve, Scheme, SolverSettings};
use leeway::mdp::{MissionTables, Model, Problem};
use leeway::mission::Mission;
use leeway::pilot::decision::{decide, Rule};
use leeway::pilot::setpoint::ActiveAction;
use leeway_sitl::inprocess::{fly, Ending, Flight, FlightConfig};
use leeway_sitl::sim::{SimConfig, Simulator, StartPose};
use std::path::Path;

fn mission() -> Mission {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    leeway::mission::load(&root.join("mission/paper-hills.toml")).unwrap()
}

fn values(m: &Mission, tables: &MissionTables) -> Vec<f64> {
    let problem = Problem::from_mission(m, tables).unwrap();
    let settings = SolverSettings {
        epsilon: m.rewards.epsilon,
        max_sweeps: 10_000,
        scheme: Scheme::default(),
    };
    solve(&Model::build(&problem), settings).values
}

fn flight(m: &Mission, problem: &Problem, values: &[f64], start: &str, rule: Rule) -> Flight {
    let mut cfg = SimConfig::new(m.clone(), StartPose::from(m.start(start).unwrap()));
    cfg.wind = "analytic:0.4".parse().unwrap();
    let mut sim = Simulator::new(cfg).unwrap();
    let fc = FlightConfig {
        rule,
        ..FlightConfig::default()
    };
    fly(&mut sim, problem, values, &fc)
}

#[test]
fn terrain_policy_reaches_the_goal_from_both_starts_with_both_rules() {
    let m = mission();
    let tables = MissionTables::new(&m, Some(&"terrain:0.4".parse().unwrap()));
    let v = values(&m, &tables);
    let problem = Problem::from_mission(&m, &tables).unwrap();
    for rule in [Rule::Paper, Rule::Expected] {
        for start in ["I", "II"] {
            let f = flight(&m, &problem, &v, start, rule);
            let (closest, _) = f.closest_approach(m.destination);
            assert_eq!(
                f.ending,
                Ending::Goal,
                "start {start}, {rule}: {:?} at {} s",
                f.ending,
                f.time_s
            );
            assert!(closest < 10.0, "start {start}, {rule}: closest {closest} m");
            assert!(
                f.min_agl() > 3.0,
                "start {start}, {rule}: min AGL {}",
                f.min_agl()
            );
            assert!(f.track.iter().all(|o| !o.crashed));
            assert!(f.time_s < 600.0, "start {start}, {rule}: {} s", f.time_s);
        }
    }
}

#[test]
fn every_logged_decision_follows_from_the_telemetry_logged_with_it() {
    let m = mission();
    let tables = MissionTables::new(&m, Some(&"terrain:0.4".parse().unwrap()));
    let v = values(&m, &tables);
    let problem = Problem::from_mission(&m, &tables).unwrap();
    let f = flight(&m, &problem, &v, "I", Rule::Paper);
    assert!(f.decisions.len() >= 10, "{} decisions", f.decisions.len());
    let mut r0 = 0.0;
    for (i, d) in f.decisions.iter().enumerate() {
        // Decisions come every T seconds of vehicle time.
        let due = i as f64 * m.vehicle.period_s;
        assert!(
            (d.time_s - due).abs() < 0.11,
            "decision {i} at {} s",
            d.time_s
        );
        // The measurement is the telemetry at that instant; r0 chains the targets (eq. 6).
        let o = f.track.iter().find(|o| o.time_s == d.time_s).unwrap();
        assert_eq!(d.measured, leeway_sitl::inprocess::measure(o, r0));
        assert_eq!(
            decide(&problem, &v, &d.measured, Rule::Paper).unwrap(),
            d.decision
        );
        let act = ActiveAction {
            action: d.decision.action,
            r0_deg_s: r0,
            started_s: d.time_s,
        };
        r0 = act.final_rate(&m.vehicle, &m.grid.rate);
    }
}
