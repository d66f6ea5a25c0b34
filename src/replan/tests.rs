use super::worker::{Busy, Job, Worker};
use super::*;
use crate::mdp::solve::SolverSettings;
use crate::mission::Obstacle;
use crate::planning::{plan_mission, Progress};
use std::path::Path;
use std::sync::Arc;

fn paper() -> Mission {
    crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap()
}

/// The mission planned offline, as `leeway plan` does (the reference a replan must match).
fn planned(m: &Mission, rule: Option<&WindRule>) -> Policy {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.policy");
    plan_mission(
        m,
        rule,
        SolverSettings::new(m.rewards.epsilon),
        &out,
        Progress::Log,
    )
    .unwrap()
    .0
}

#[test]
fn a_new_destination_gives_the_policy_an_offline_plan_of_that_destination_gives() {
    let m = paper();
    let current = planned(&m, None);
    let at = StatePoint {
        x: 95.0,
        y: 5.0,
        heading_deg: 180.0,
        rate_deg_s: 0.0,
    };
    let req = ReplanRequest {
        destination: Some([-45.0, 75.0]),
        value_at: Some(at),
        ..Default::default()
    };
    let r = replan(&m, &current, &req).unwrap();
    let mut moved = m.clone();
    moved.destination = [-45.0, 75.0];
    let reference = planned(&moved, None);
    assert_eq!(r.mission, moved);
    assert_eq!(r.policy.meta.goal_xy, moved.goal_cell());
    assert_ne!(r.policy.meta.goal_xy, current.meta.goal_xy);
    assert_eq!(r.policy.meta.mission_digest, moved.canonical_digest());
    assert_eq!(r.policy.values, reference.values);
    assert_eq!(r.policy.actions, reference.actions);
    assert_eq!(r.sweeps, reference.meta.sweeps);
    assert!(r.sweeps > 0 && r.elapsed > Duration::ZERO);
    let c = m.grid.locate(95.0, 5.0, 180.0, 0.0).unwrap();
    assert_eq!(r.value_at, Some(reference.value(c)));
    // The new policy flies over the moved mission (the daemon's problem builder).
    assert_eq!(r.policy.problem(&r.mission).unwrap().goal_xy, (5, 17));
}

#[test]
fn an_empty_request_replans_the_same_policy_and_a_wind_keeps_the_rule_kind() {
    let m = paper();
    let current = planned(&m, None);
    let same = replan(&m, &current, &ReplanRequest::default()).unwrap();
    assert_eq!(same.policy, current);
    let f = FreeStream {
        speed: 0.6,
        towards_deg: 30.0,
    };
    let req = ReplanRequest {
        wind: Some(f),
        ..Default::default()
    };
    let r = replan(&m, &current, &req).unwrap();
    let rule = WindRule::Terrain {
        speed: 0.6,
        towards_deg: 30.0,
    };
    assert_eq!(r.policy.meta.wind_rule, Some(rule));
    assert_eq!(r.policy, planned(&m, Some(&rule)));
    let bad = ReplanRequest {
        wind: Some(FreeStream {
            speed: -1.0,
            towards_deg: 0.0,
        }),
        ..Default::default()
    };
    assert!(matches!(
        replan(&m, &current, &bad),
        Err(ReplanError::BadWind { .. })
    ));
}

#[test]
fn destinations_outside_or_in_obstacles_are_refused_with_the_reason() {
    let mut m = paper();
    m.obstacles.push(Obstacle::Circle {
        x: 50.0,
        y: -50.0,
        radius: 8.0,
    });
    let mut current = planned(&paper(), None);
    current.blocked = m.obstacle_cells();
    let go = |d| {
        replan(
            &m,
            &current,
            &ReplanRequest {
                destination: Some(d),
                ..Default::default()
            },
        )
    };
    let e = go([150.0, 0.0]).unwrap_err();
    assert_eq!(e, ReplanError::Outside { x: 150.0, y: 0.0 });
    assert_eq!(e.to_string(), "(150.0, 0.0) is outside the area");
    let e = go([50.0, -50.0]).unwrap_err();
    assert!(matches!(e, ReplanError::InObstacle { index: 0, .. }), "{e}");
    assert!(e.to_string().contains("in obstacle 0"));
    // Outside the circle, but in a cell it overlaps.
    let e = go([57.0, -57.0]).unwrap_err();
    assert!(matches!(e, ReplanError::InObstacleCell { .. }), "{e}");
    assert!(matches!(
        go([f64::NAN, 0.0]),
        Err(ReplanError::NotFinite { .. })
    ));
}

#[test]
fn a_goal_in_a_sea_of_obstacle_cells_is_unreachable() {
    let m = paper();
    let current = planned(&m, None);
    let g = m.grid;
    let req = ReplanRequest {
        destination: Some([g.x.centre(10), g.y.centre(10)]),
        ..Default::default()
    };
    // A goal in a sea of obstacle cells is never reached.
    let mut sea = current.clone();
    sea.blocked.iter_mut().for_each(|b| *b = true);
    sea.blocked[g.xy_index(10, 10)] = false;
    assert_eq!(
        replan(&m, &sea, &req).unwrap_err(),
        ReplanError::Unreachable
    );
}

#[tokio::test]
async fn the_worker_replans_off_the_calling_thread_and_refuses_a_second_job() {
    let m = Arc::new(paper());
    let current = Arc::new(planned(&m, None));
    let mut w = Worker::spawn(1).unwrap();
    assert!(!w.busy() && w.try_take().is_none());
    let job = |tag| Job {
        tag,
        mission: m.clone(),
        policy: current.clone(),
        request: ReplanRequest {
            destination: Some([-45.0, 75.0]),
            ..Default::default()
        },
        check: None,
        persist: None,
    };
    w.submit(job(7)).unwrap();
    assert!(w.busy());
    assert_eq!(w.submit(job(8)).err(), Some(Busy));
    let done = tokio::time::timeout(Duration::from_secs(60), w.finished())
        .await
        .expect("the worker answers within 60 s");
    assert_eq!(done.tag, 7);
    assert_eq!(done.request.destination, Some([-45.0, 75.0]));
    let r = done.result.unwrap();
    assert_eq!(r.policy.meta.goal_xy, r.mission.goal_cell());
    assert!(!w.busy());
    // Free again: a refusal comes back the same way.
    assert!(done.persisted.is_none());
    // Free again: a refusal comes back the same way (and nothing is persisted).
    let mut far = job(9);
    far.request.destination = Some([500.0, 0.0]);
    far.persist = Some(Box::new(|_| panic!("a refusal is not persisted")));
    w.submit(far).unwrap();
    let done = tokio::time::timeout(Duration::from_secs(60), w.finished())
        .await
        .unwrap();
    assert!(matches!(done.result, Err(ReplanError::Outside { .. })));
    assert!(done.persisted.is_none());
    // A success is persisted on the worker's thread, and the word comes back.
    let mut saved = job(10);
    saved.persist = Some(Box::new(|r: &Replanned| {
        let name = std::thread::current().name().map(str::to_string);
        Ok(format!("{:?} {:?}", name, r.policy.meta.goal_xy))
    }));
    w.submit(saved).unwrap();
    let done = tokio::time::timeout(Duration::from_secs(60), w.finished())
        .await
        .unwrap();
    assert_eq!(
        done.persisted,
        Some(Ok("Some(\"leeway-replan\") (5, 17)".to_string()))
    );
    assert!(done.warnings.is_empty());
    // The caller's check runs first: a refusal is an error and nothing is persisted...
    let mut judged = job(11);
    judged.check = Some(Box::new(|_| Err("not from here".into())));
    judged.persist = Some(Box::new(|_| panic!("a judged plan is not persisted")));
    w.submit(judged).unwrap();
    let done = tokio::time::timeout(Duration::from_secs(60), w.finished())
        .await
        .unwrap();
    assert_eq!(
        done.result.unwrap_err(),
        ReplanError::Judged("not from here".into())
    );
    assert!(done.persisted.is_none());
    // ...and its warnings come back with a plan it passed, persisted.
    let mut warned = job(12);
    warned.check = Some(Box::new(|_| Ok(vec!["close to a hill".into()])));
    warned.persist = Some(Box::new(|_| Ok("saved".into())));
    w.submit(warned).unwrap();
    let done = tokio::time::timeout(Duration::from_secs(60), w.finished())
        .await
        .unwrap();
    assert!(done.result.is_ok());
    assert_eq!(done.warnings, vec!["close to a hill".to_string()]);
    assert_eq!(done.persisted, Some(Ok("saved".into())));
}

/// The plan of a new destination judged from the vehicle's state ([`reach::judge`]).
fn judged(
    m: &Mission,
    current: &Policy,
    goal: [f64; 2],
    at: Option<StatePoint>,
) -> reach::Judgement {
    let req = ReplanRequest {
        destination: Some(goal),
        ..Default::default()
    };
    let r = replan(m, current, &req).unwrap();
    let p = r.policy.problem(&r.mission).unwrap();
    reach::judge(
        &p,
        &r.policy.values,
        at,
        crate::pilot::decision::Rule::Paper,
    )
}

#[test]
fn a_destination_is_judged_by_the_plan_it_produces_from_the_vehicles_state() {
    let m = paper();
    let current = planned(&m, None);
    let at = |x, y, heading_deg| {
        Some(StatePoint {
            x,
            y,
            heading_deg,
            rate_deg_s: 0.0,
        })
    };
    // The paper's own flight: from start I to the west edge, nothing to say.
    assert_eq!(
        judged(&m, &current, m.destination, at(95.0, 5.0, 180.0)),
        Ok(vec![])
    );
    // The north edge from the south: the plan's headings (90-270, all southward) and a
    // 0.4 m/s wind towards north cannot take the vehicle there: refused.
    let north = judged(&m, &current, [95.0, 0.0], at(-80.0, 0.0, 180.0)).unwrap_err();
    assert!(
        north.starts_with("V -0.789") && north.contains("before the goal"),
        "{north}"
    );
    // The south-west corner: reachable, on the plan's easternmost headings.
    assert_eq!(
        judged(&m, &current, [-55.0, -95.0], at(95.0, 5.0, 180.0)),
        Ok(vec![
            "the new plan needs headings at the end of its range (90-270 deg): a gust there \
             holds the flight"
                .to_string()
        ])
    );
    // A vehicle heading north is outside every plan of this grid: said, not refused.
    let w = judged(&m, &current, m.destination, at(95.0, 5.0, 20.0)).unwrap();
    assert!(
        w[0].contains("heading outside the planned heading range"),
        "{w:?}"
    );
    // Unknown state: not judged.
    assert_eq!(judged(&m, &current, m.destination, None), Ok(vec![]));
}

/// A policy planned on a CFD field (no rule recorded) keeps its field when a free stream is
/// learned: the replan plans the same wind, `w` included, and records no rule; a bad free
/// stream is still refused.
#[test]
fn a_learned_free_stream_keeps_a_field_policy_on_its_field() {
    let m = paper();
    let cells =
        crate::planning::read_field_wind(Path::new("mission/paper-hills-cfd.vtk"), &m).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (current, _) = crate::planning::plan_mission_with_field(
        &m,
        &cells,
        SolverSettings::new(m.rewards.epsilon),
        &dir.path().join("field.policy"),
        Progress::Log,
    )
    .unwrap();
    let req = ReplanRequest {
        wind: Some(FreeStream {
            speed: 0.7,
            towards_deg: 45.0,
        }),
        ..Default::default()
    };
    let r = replan(&m, &current, &req).unwrap();
    assert_eq!(r.policy.meta.wind_rule, None);
    assert_eq!(r.policy.wind, current.wind);
    assert_eq!(r.policy.vertical, current.vertical);
    assert_eq!(r.policy.values, current.values);
    let bad = ReplanRequest {
        wind: Some(FreeStream {
            speed: f64::NAN,
            towards_deg: 0.0,
        }),
        ..Default::default()
    };
    assert!(matches!(
        replan(&m, &current, &bad),
        Err(ReplanError::BadWind { .. })
    ));
}

#[test]
fn replans_that_reuse_the_last_model_give_the_offline_plans_of_their_destinations() {
    let m = paper();
    let current = planned(&m, None);
    let mut model = None;
    // The first builds from scratch, each later one from the model of the one before.
    let mut expected_rebuilt = Rebuilt::Fresh;
    for to in [[-45.0, 75.0], [85.0, -85.0], [-45.0, 75.0], [5.0, 15.0]] {
        let req = ReplanRequest {
            destination: Some(to),
            ..Default::default()
        };
        let r = replan_reusing(&m, &current, &req, &mut model).unwrap();
        let mut moved = m.clone();
        moved.destination = to;
        let reference = planned(&moved, None);
        assert_eq!(r.policy.values, reference.values, "{to:?}");
        assert_eq!(r.policy.actions, reference.actions, "{to:?}");
        assert_eq!(r.sweeps, reference.meta.sweeps, "{to:?}");
        match (expected_rebuilt, r.rebuilt) {
            (Rebuilt::Fresh, Rebuilt::Fresh) => {}
            (Rebuilt::GoalMoved { .. }, Rebuilt::GoalMoved { cells, of }) => {
                assert!(cells < of / 4, "{to:?}: {cells} of {of} cells again")
            }
            (e, got) => panic!("{to:?}: expected {e:?}, got {got:?}"),
        }
        assert!(model.is_some(), "the model is kept for the next replan");
        expected_rebuilt = Rebuilt::GoalMoved { cells: 0, of: 0 };
    }
    // A new wind changes the moves themselves: built from scratch, and still the plan of
    // that wind (the same policy as a replan with no model kept).
    let req = ReplanRequest {
        wind: Some(FreeStream {
            speed: 0.3,
            towards_deg: 80.0,
        }),
        ..Default::default()
    };
    let r = replan_reusing(&m, &current, &req, &mut model).unwrap();
    assert_eq!(r.rebuilt, Rebuilt::Fresh);
    let alone = replan(&m, &current, &req).unwrap();
    assert_eq!(r.policy.values, alone.policy.values);
    assert_eq!(r.policy.actions, alone.policy.actions);
}

/// A wind replan waits for a decision, a destination does not; a replan asked for while one
/// waits is built on it (its wind kept) and supersedes it.
#[test]
fn a_waiting_wind_plan_waits_for_a_decision_and_a_destination_built_on_it_does_not() {
    let m = paper();
    let rule = WindRule::Terrain {
        speed: 0.4,
        towards_deg: 0.0,
    };
    let p = planned(&m, Some(&rule));
    let mut pending = pending::Pending::default();
    assert!(!pending.is_some() && pending.base().is_none());
    assert!(pending.take_due(true).is_none(), "nothing waits");
    let wind = ReplanRequest {
        wind: Some(FreeStream {
            speed: 0.6,
            towards_deg: 30.0,
        }),
        ..Default::default()
    };
    let w = replan(&m, &p, &wind).unwrap();
    let learned = w.policy.meta.wind_rule;
    assert_eq!(pending.keep(Box::new(w), wind), None);
    assert!(
        pending.take_due(false).is_none(),
        "a wind plan waits for a decision"
    );
    let dest = ReplanRequest {
        destination: Some([-95.0, 45.0]),
        ..Default::default()
    };
    let (base_m, base_p) = pending.base().expect("the waiting plan");
    let d = replan(base_m, base_p, &dest).unwrap();
    assert_eq!(
        d.policy.meta.wind_rule, learned,
        "built on it: its wind kept"
    );
    assert_eq!(pending.keep(Box::new(d), dest), Some(wind), "superseded");
    let (flown, asked) = pending
        .take_due(false)
        .expect("a destination does not wait");
    assert_eq!(asked, dest);
    assert_eq!(flown.mission.destination, [-95.0, 45.0]);
    assert_eq!(flown.policy.meta.wind_rule, learned);
    assert!(!pending.is_some());
}

/// The vehicle's state as the policy reads it: none before a position and a yaw, the heading
/// wrapped into 0..360°, an unknown yaw rate read as 0.
#[test]
fn the_state_point_of_a_vehicle_needs_its_position_and_yaw() {
    let mut st = crate::link::telemetry::VehicleState::default();
    assert_eq!(StatePoint::of(&st), None);
    st.position_ned = Some([3.0, -4.0, -5.0]);
    assert_eq!(StatePoint::of(&st), None, "no yaw yet");
    st.yaw_rad = Some(-std::f64::consts::FRAC_PI_2);
    let s = StatePoint::of(&st).unwrap();
    assert_eq!((s.x, s.y, s.rate_deg_s), (3.0, -4.0, 0.0));
    assert!((s.heading_deg - 270.0).abs() < 1e-12, "{}", s.heading_deg);
    st.yaw_rate_rad_s = Some(0.1);
    assert!((StatePoint::of(&st).unwrap().rate_deg_s - 0.1f64.to_degrees()).abs() < 1e-12);
}
