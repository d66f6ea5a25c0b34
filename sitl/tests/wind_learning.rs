//! Wind learning in the in-process flight, where the eval measures it: the pilot flies the 6-DOF
//! simulator, learns the free stream from the winds it measures in exposed cells, replans
//! with it and flies the new policy from the next decision instant.

use leeway::mdp::solve::SolverSettings;
use leeway::mission::Mission;
use leeway::pilot::decision::Rule;
use leeway::planning::{plan_mission, Progress};
use leeway::policy::Policy;
use leeway::wind::learning::LearnSettings;
use leeway::wind::WindRule;
use leeway_sitl::batch::replan_wind;
use leeway_sitl::inprocess::{fly, fly_learning, Flight, FlightConfig, Learning};
use leeway_sitl::sim::{SimConfig, Simulator, StartPose};
use std::path::Path;

fn mission() -> Mission {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    leeway::mission::load(&root.join("mission/paper-hills.toml")).unwrap()
}

fn planned(m: &Mission, rule: &WindRule) -> Policy {
    let dir = tempfile::tempdir().unwrap();
    let (p, _) = plan_mission(
        m,
        Some(rule),
        SolverSettings::new(m.rewards.epsilon),
        &dir.path().join("p.policy"),
        Progress::Log,
    )
    .unwrap();
    p
}

fn sim(m: &Mission, start: &str, truth: &str, seed: u64) -> Simulator {
    let mut cfg = SimConfig::new(m.clone(), StartPose::from(m.start(start).unwrap()));
    cfg.wind = truth.parse().unwrap();
    cfg.turbulence = true;
    cfg.seed = seed;
    Simulator::new(cfg).unwrap()
}

fn fc() -> FlightConfig {
    FlightConfig {
        rule: Rule::Expected,
        ..FlightConfig::default()
    }
}

fn learn(m: &Mission, policy: &Policy, plan: WindRule, s: &mut Simulator) -> Flight {
    let mut replan = |r: &WindRule| replan_wind(m, policy, r);
    fly_learning(
        s,
        &fc(),
        Learning {
            mission: m,
            policy: policy.clone(),
            plan_rule: plan,
            settings: LearnSettings::default(),
            replan: &mut replan,
        },
    )
}

#[test]
fn learning_converges_to_the_sitls_free_stream_and_replans_with_it() {
    let m = mission();
    let plan: WindRule = "terrain:0.4".parse().unwrap();
    let policy = planned(&m, &plan);
    // A uniform truth: the SITL's free stream is exactly 0.6 m/s towards 30°, turbulence on.
    let (speed, towards) = (0.6f64, 30f64);
    let truth = [
        speed * towards.to_radians().cos(),
        speed * towards.to_radians().sin(),
    ];
    for (start, seed) in [("I", 3), ("II", 4)] {
        let mut s = sim(&m, start, &format!("uniform:{speed}:{towards}"), seed);
        let f = learn(&m, &policy, plan, &mut s);
        let e = f.learned.expect("an estimate");
        let err = (e.mean[0] - truth[0]).hypot(e.mean[1] - truth[1]);
        assert!(
            err < (3.0 * e.se_mps).max(0.03),
            "start {start}: learned {:?} ± {}, truth {truth:?}",
            e.mean,
            e.se_mps
        );
        // Dryden gusts of about 0.12 m/s per axis, correlated over 36 s: one flight resolves
        // the wind to about the trigger's margin.
        assert!(
            e.se_mps < LearnSettings::default().margin_mps,
            "start {start}: {e:?}"
        );
        assert!(e.samples >= 10, "start {start}: {e:?}");
        // The plan's 0.4 m/s towards 0° is 0.31 m/s away: it replanned, once the estimate
        // had 30 s of samples from exposed cells (both starts lie in the plan's lee, where none
        // is taken) and had differed for 20 s, and flew the new plan.
        let r = f.replans.first().expect("a replan");
        assert!(r.error.is_none(), "{r:?}");
        assert!((50.0..=f.time_s).contains(&r.asked_s), "{r:?}");
        let from = r.flown_from_s.expect("flown");
        assert!(
            from >= r.asked_s && from - r.asked_s <= 20.0 + 1e-6,
            "{r:?}"
        );
        assert!(f.decisions.iter().any(|d| (d.time_s - from).abs() < 1e-9));
        match r.rule {
            WindRule::Terrain {
                speed: s,
                towards_deg,
            } => {
                assert!((s - speed).abs() < 0.1, "{r:?}");
                assert!((towards_deg - towards).abs() < 10.0, "{r:?}");
            }
            other => panic!("the designation rule's kind is kept: {other:?}"),
        }
        assert!(f.replans.len() <= LearnSettings::default().max_replans as usize);
    }
}

#[test]
fn a_fixed_flight_of_the_same_seed_never_replans_and_a_matching_wind_is_left_alone() {
    let m = mission();
    let plan: WindRule = "uniform:0.4".parse().unwrap();
    let policy = planned(&m, &plan);
    let problem = policy.problem(&m).unwrap();
    let f = fly(
        &mut sim(&m, "II", "uniform:0.6:30", 3),
        &problem,
        &policy.values,
        &fc(),
    );
    assert!(f.replans.is_empty() && f.learned.is_none());
    // The truth IS the plan's wind: learning learns it and asks for nothing.
    let f = learn(&m, &policy, plan, &mut sim(&m, "II", "uniform:0.4", 3));
    let e = f.learned.expect("an estimate");
    assert!((e.speed() - 0.4).abs() < 0.05, "{e:?}");
    assert!(f.replans.is_empty(), "{:?}", f.replans);
}
