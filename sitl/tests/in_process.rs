//! The whole loop without sockets: leeway plans the paper mission, its pilot flies the 6-DOF
//! simulator in the analytic terrain-disturbed wind, and the flight must reach the goal.

use leeway::mdp::solve::{solve, Scheme, SolverSettings};
use leeway::mdp::{MissionTables, Model, Problem};
use leeway::mission::Mission;
use leeway::pilot::decision::{decide, Measured, NoDecision, Rule};
use leeway::pilot::phase::{HoldReason, Phase};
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
        max_sweeps: 10_000,
        scheme: Scheme::default(),
        ..SolverSettings::new(m.rewards.epsilon)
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
    let tables = MissionTables::new(&m, Some(&"terrain:0.4".parse().unwrap())).unwrap();
    let v = values(&m, &tables);
    let problem = Problem::from_mission(&m, &tables).unwrap();
    for rule in [Rule::Paper, Rule::Expected] {
        for start in ["I", "II"] {
            let f = flight(&m, &problem, &v, start, rule);
            let (closest, _) = f.closest_approach(m.destination);
            assert_eq!(
                f.ending,
                Some(Ending::Goal),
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
    let tables = MissionTables::new(&m, Some(&"terrain:0.4".parse().unwrap())).unwrap();
    let v = values(&m, &tables);
    let problem = Problem::from_mission(&m, &tables).unwrap();
    let f = flight(&m, &problem, &v, "I", Rule::Paper);
    assert!(f.decisions.len() >= 10, "{} decisions", f.decisions.len());
    // The first action starts from the yaw rate the vehicle measures, each later one from the
    // previous action's final target (the guidance's rule for `--rate-source target`).
    let mut r0 = f.track[0].body_rates[2].to_degrees();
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
        let measured = Measured {
            x: o.position_ned[0],
            y: o.position_ned[1],
            psi_deg: o.attitude_rpy[2].to_degrees(),
            r0_deg_s: r0,
            wind: [o.wind_ned[0], o.wind_ned[1]],
        };
        assert_eq!(d.measured, measured);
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

/// An obstacle cell is absorbing: the guidance checks the position on every observation, so
/// the flight ends the moment the vehicle enters one, between decisions, its phase saying it
/// was an obstacle and its ending leaving the planned state space (the copy of the flight logic this replaced noticed it only at the next decision,
/// as "left the area"). The cells just ahead of start I are blocked; the first action runs
/// 20 s, and the vehicle crosses into them after about 10.
#[test]
fn entering_an_obstacle_cell_ends_the_flight_between_decisions() {
    let m = mission();
    let mut tables = MissionTables::new(&m, None).unwrap();
    let g = m.grid;
    let ix = g.x.index_of(85.0).unwrap();
    for y in [-5.0, 5.0, 15.0] {
        tables.blocked[g.xy_index(ix, g.y.index_of(y).unwrap())] = true;
    }
    let problem = Problem::from_mission(&m, &tables).unwrap();
    // The choice does not matter here, only where the track goes: zero values.
    let values = vec![0.0; problem.grid.len()];
    let f = flight(&m, &problem, &values, "I", Rule::Paper);
    assert_eq!(
        f.ending,
        Some(Ending::LeftArea),
        "{:?} at {} s",
        f.phase,
        f.time_s
    );
    assert_eq!(
        f.phase,
        Phase::Hold(HoldReason::NoDecision(NoDecision::InObstacle))
    );
    assert_eq!(f.decisions.len(), 1, "{:?}", f.decisions);
    assert!(
        f.time_s > 0.0 && f.time_s < m.vehicle.period_s,
        "ended at {} s, not between the first two decisions",
        f.time_s
    );
    // It ended at the first observation inside the obstacle.
    let cell = |o: &leeway_sitl::sim::Observation| g.x.index_of(o.position_ned[0]);
    let [.., before, last] = &f.track[..] else {
        panic!("a track of {} points", f.track.len())
    };
    assert_eq!(cell(last), Some(ix));
    assert_ne!(cell(before), Some(ix));
}
