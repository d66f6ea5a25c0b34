//! The companion's wind estimate ([`leeway::wind::estimate`]) on real 6-DOF flights:
//! the paper mission flown in-process from start I with the terrain policy, in the SITL's
//! uniform, analytic, CFD and Dryden winds. The estimator sees only what a flight controller
//! without a wind sensor reports (ground velocity, heading, yaw rate) and the surge being
//! held; its estimate is compared with the true wind at the vehicle (mean field plus gusts).
//! Prints the error per wind (`--nocapture`); the bounds are what an estimate the decisions
//! can use must meet (the paper's decision tolerates ~0.1 m/s).

use leeway::mdp::solve::{solve, Scheme, SolverSettings};
use leeway::mdp::{MissionTables, Model, Problem};
use leeway::pilot::decision::Rule;
use leeway::wind::estimate::{CompanionWind, Settings};
use leeway_sitl::inprocess::{fly, Ending, Flight, FlightConfig};
use leeway_sitl::sim::{SimConfig, Simulator, StartPose};
use std::path::Path;

/// The paper mission flown in-process from start I with the terrain policy (`Expected`
/// rule, seed 3) in `truth`: the flight and the designated wind at each decision's point.
fn flight(truth: &str, turbulence: bool, wind_report: bool) -> (Flight, Vec<[f64; 2]>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let m = leeway::mission::load(&root.join("mission/paper-hills.toml")).unwrap();
    let tables = MissionTables::new(&m, Some(&"terrain:0.4".parse().unwrap())).unwrap();
    let problem = Problem::from_mission(&m, &tables).unwrap();
    let settings = SolverSettings {
        max_sweeps: 10_000,
        scheme: Scheme::default(),
        ..SolverSettings::new(m.rewards.epsilon)
    };
    let values = solve(&Model::build(&problem), settings).values;
    let mut cfg = SimConfig::new(m.clone(), StartPose::from(m.start("I").unwrap()));
    cfg.wind = truth.parse().unwrap();
    cfg.turbulence = turbulence;
    cfg.seed = 3;
    let mut sim = Simulator::new(cfg).unwrap();
    let fc = FlightConfig {
        rule: Rule::Expected,
        wind_report,
        ..FlightConfig::default()
    };
    let f = fly(&mut sim, &problem, &values, &fc);
    let designated = f
        .decisions
        .iter()
        .map(|d| problem.wind_at(d.measured.x, d.measured.y))
        .collect();
    (f, designated)
}

/// RMS and largest error of the estimate against the true wind, the estimate's mean 1-σ,
/// over the track's samples once an estimate exists; and how many samples had one.
fn measure(truth: &str, turbulence: bool) -> (f64, f64, f64, usize, usize) {
    let (f, _) = flight(truth, turbulence, true);
    let mut e = CompanionWind::new(Settings::default());
    let (mut sq, mut worst, mut sd, mut n) = (0.0, 0.0f64, 0.0, 0usize);
    for o in &f.track {
        let v = o.velocity_ned;
        e.observe(
            o.time_s,
            [v[0], v[1]],
            o.attitude_rpy[2],
            o.body_rates[2],
            o.setpoint.surge_mps,
        );
        if let Some(est) = e.estimate() {
            // The true wind at the vehicle: with no air-data error and no noise configured,
            // the observation's wind is the truth (mean field plus gusts).
            let d = (est.wind_ne[0] - o.wind_ned[0]).hypot(est.wind_ne[1] - o.wind_ned[1]);
            sq += d * d;
            worst = worst.max(d);
            sd += est.sd_mps;
            n += 1;
        }
    }
    assert!(n > 0, "{truth}: no estimate in {} samples", f.track.len());
    let nf = n as f64;
    ((sq / nf).sqrt(), worst, sd / nf, n, f.track.len())
}

#[test]
fn the_companion_estimate_follows_the_sitls_winds() {
    let cfd = format!(
        "field:{}",
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../mission/paper-hills-cfd.vtk")
            .display()
    );
    for (truth, turb, rms_max) in [
        ("uniform:0.4", false, 0.05),
        ("analytic:0.4", false, 0.12),
        (cfd.as_str(), false, 0.12),
        ("uniform:0.4", true, 0.25),
    ] {
        let (rms, worst, sd, n, of) = measure(truth, turb);
        eprintln!(
            "companion wind, {truth}{}: rms {rms:.3} m/s, worst {worst:.3}, mean 1-sigma {sd:.3}, {n} of {of} samples",
            if turb { " + Dryden" } else { "" }
        );
        assert!(rms < rms_max, "{truth} turbulence {turb}: rms {rms:.3} m/s");
    }
}

/// `leeway eval --no-wind-report` in-process: the decisions fly what the daemon's `leeway`
/// profile flies when the flight controller reports no wind, the companion's estimate
/// (designated until it is ready), never the observation's wind; with a report they fly
/// the observation's wind exactly.
#[test]
fn without_a_wind_report_the_decisions_fly_the_companion_estimate() {
    let (with, _) = flight("uniform:0.4", false, true);
    let (without, designated) = flight("uniform:0.4", false, false);
    // Uniform 0.4 m/s towards north: the measured wind is exactly that.
    let truth = [0.4, 0.0];
    let off = |w: [f64; 2]| (w[0] - truth[0]).hypot(w[1] - truth[1]);
    assert!(with.decisions.iter().all(|d| off(d.measured.wind) < 1e-9));
    let winds: Vec<[f64; 2]> = without.decisions.iter().map(|d| d.measured.wind).collect();
    assert!(winds.len() >= 5, "{winds:?}");
    // The first decision, before the estimate is ready: the designated wind at its point.
    assert_eq!(winds[0], designated[0]);
    // Later: the estimate, near the truth but not the observation itself.
    let late = &winds[winds.len() / 2..];
    assert!(late.iter().all(|w| off(*w) < 0.1), "{late:?}");
    assert!(late.iter().any(|w| off(*w) > 1e-6), "{late:?}");
    assert!(
        winds.iter().zip(&designated).any(|(w, d)| w != d),
        "never the estimate: {winds:?}"
    );
    assert_eq!(without.ending, Some(Ending::Goal), "{:?}", without.phase);
    eprintln!(
        "no wind report: {} decisions, winds {:?}",
        winds.len(),
        &winds[..3]
    );
}
