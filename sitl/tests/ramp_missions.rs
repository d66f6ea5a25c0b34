//! Never into the ground, on the terrain-safety review's three synthetic ramps
//! (`mission/ramps/`, `scripts/make-ramps.py`): the blimp flies south at 1 m/s through the
//! air into a 0.6 m/s headwind with a 0.1 m/s downdraft over ground rising 5 m in 17 m,
//! 10 m in 35 m and 6 m in 12 m, planned with the headwind it meets (`uniform:0.6`). Each
//! flight, calm and in Dryden turbulence, must end without touching the ground and stay at
//! or above the clearance guard's floor, reaching the goal on the plateau or stopping in the
//! guard's hold, which names the terrain. Before the guard and the climb fix the three
//! lowest passes were 2.60 m, contact and contact (`leeway eval` on each ramp, `--truth
//! uniform:0.6:0:-0.1`).

use leeway::mdp::solve::{solve, Scheme, SolverSettings};
use leeway::mdp::{MissionTables, Model, Problem};
use leeway::mission::Mission;
use leeway::pilot::decision::Rule;
use leeway::pilot::settings::GuardSettings;
use leeway_sitl::inprocess::{fly, Ending, Flight, FlightConfig};
use leeway_sitl::sim::{SimConfig, Simulator, StartPose};
use std::path::Path;

/// The ramps, by file name.
const RAMPS: [&str; 3] = ["ramp-5m-in-17m", "ramp-10m-in-35m", "ramp-6m-in-12m"];
/// The truth wind: 0.6 m/s towards north (a headwind for a blimp flying south), 0.1 m/s down.
const TRUTH: &str = "uniform:0.6:0:-0.1";

fn mission(name: &str) -> Mission {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    leeway::mission::load(&root.join(format!("mission/ramps/{name}.toml"))).unwrap()
}

fn flight(m: &Mission, rule: Rule, seed: Option<u64>) -> Flight {
    flight_in(m, TRUTH, rule, seed)
}

fn flight_in(m: &Mission, truth: &str, rule: Rule, seed: Option<u64>) -> Flight {
    let tables = MissionTables::new(m, None).unwrap();
    let problem = Problem::from_mission(m, &tables).unwrap();
    let settings = SolverSettings {
        max_sweeps: 10_000,
        scheme: Scheme::default(),
        ..SolverSettings::new(m.rewards.epsilon)
    };
    let values = solve(&Model::build(&problem), settings).values;
    let mut cfg = SimConfig::new(m.clone(), StartPose::from(m.start("north").unwrap()));
    cfg.wind = truth.parse().unwrap();
    if let Some(s) = seed {
        cfg.turbulence = true;
        cfg.seed = s;
    }
    let mut sim = Simulator::new(cfg).unwrap();
    let fc = FlightConfig {
        rule,
        ..FlightConfig::default()
    };
    fly(&mut sim, &problem, &values, &fc)
}

#[test]
fn no_ramp_flight_touches_the_ground_or_passes_below_the_floor() {
    let floor = GuardSettings::default().min_agl_m;
    let mut report = Vec::new();
    for name in RAMPS {
        let m = mission(name);
        let seeded = (1..=4).map(|s| (Rule::Expected, Some(s)));
        for (rule, seed) in [(Rule::Paper, None), (Rule::Expected, None)]
            .into_iter()
            .chain(seeded)
        {
            let f = flight(&m, rule, seed);
            let line = format!(
                "{name} {rule} seed {seed:?}: {:?} at {:.0} s, min AGL {:.2} m",
                f.ending,
                f.time_s,
                f.min_agl()
            );
            println!("{line}");
            assert!(f.track.iter().all(|o| !o.crashed), "{line}");
            assert_ne!(f.ending, Some(Ending::Crash), "{line}");
            assert!(f.min_agl() >= floor, "{line}: below the {floor} m floor");
            report.push(line);
        }
    }
    assert_eq!(report.len(), 18);
}

/// Air sinking at 0.6 m/s, faster than the airship climbs even hovering (0.48 m/s in the
/// SITL): no flight can go on, and each must end in the guard's hold, which names the
/// terrain, while still clear of the ground, never in it.
#[test]
fn a_downdraft_stronger_than_the_climb_ends_in_the_terrain_hold_not_the_ground() {
    let contact = leeway::pilot::settings::CONTACT_AGL_M;
    for name in RAMPS {
        let m = mission(name);
        for seed in [None, Some(1)] {
            let f = flight_in(&m, "uniform:0.6:0:-0.6", Rule::Expected, seed);
            let line = format!(
                "{name} seed {seed:?}: {:?} ({:?}) at {:.0} s, min AGL {:.2} m",
                f.ending,
                f.phase,
                f.time_s,
                f.min_agl()
            );
            println!("{line}");
            assert_eq!(f.ending, Some(Ending::TerrainHold), "{line}");
            assert!(f.phase.to_string().contains("hold: terrain"), "{line}");
            assert!(f.track.iter().all(|o| !o.crashed), "{line}");
            assert!(f.min_agl() > contact, "{line}");
        }
    }
}
