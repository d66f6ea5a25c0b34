//! `leeway-sitl batch`, the flight worker of `leeway eval`, as a real child process: jobs in as
//! JSON lines, one reply per job out; bad lines get an error naming the field and the worker
//! goes on; a flight equals the same flight flown by `inprocess::fly` directly.

#[path = "support/fly_job.rs"]
mod fly_job;

use fly_job::fly_job;
use leeway::eval::job::{Ending, FlyJob, Job, Reply, SampleJob};
use leeway::mdp::solve::SolverSettings;
use leeway_sitl::dynamics::Params;
use leeway_sitl::inprocess::{fly, FlightConfig};
use leeway_sitl::sim::{SimConfig, Simulator, StartPose};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn the_worker_answers_every_line_and_flies_like_inprocess_fly() {
    let mission_path = repo().join("mission/paper-hills.toml");
    let m = leeway::mission::load(&mission_path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let policy_path = dir.path().join("terrain.policy");
    let (policy, _) = leeway::planning::plan_mission(
        &m,
        Some(&"terrain:0.4".parse().unwrap()),
        SolverSettings::new(m.rewards.epsilon),
        &policy_path,
        leeway::planning::Progress::Log,
    )
    .unwrap();
    let job = FlyJob {
        id: 11,
        start: "II".into(),
        offset_m: [1.0, -1.5],
        seed: 5,
        turbulence: true,
        ..fly_job(mission_path.clone(), policy_path.clone())
    };
    let sample = SampleJob {
        id: 12,
        mission: mission_path.clone(),
        truth: "uniform:0.3:90".parse().unwrap(),
        height_agl_m: 5.0,
    };
    let lines = [
        serde_json::to_string(&Job::Fly(job.clone())).unwrap(),
        "this is not json".to_string(),
        serde_json::to_string(&Job::Fly(FlyJob {
            id: 13,
            start: "III".into(),
            ..job.clone()
        }))
        .unwrap(),
        // A truth the worker cannot read, on the wire as the spec's text.
        serde_json::to_string(&Job::Fly(FlyJob {
            id: 14,
            ..job.clone()
        }))
        .unwrap()
        .replace(r#""truth":"analytic:0.4""#, r#""truth":"storm:3""#),
        r#"{"kind":"fly","id":15,"seed":1}"#.to_string(),
        serde_json::to_string(&Job::Sample(sample)).unwrap(),
        serde_json::to_string(&Job::Fly(FlyJob {
            id: 16,
            vary: vec!["tail.force=0.1".into()],
            ..job.clone()
        }))
        .unwrap(),
        serde_json::to_string(&Job::Fly(FlyJob {
            id: 17,
            vary: vec![
                "hull.heaviness_n=-0.2".into(),
                "vehicle=realistic".into(),
                "hull.heaviness_n=0.3".into(),
            ],
            ..job.clone()
        }))
        .unwrap(),
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_leeway-sitl"))
        .arg("batch")
        .current_dir(dir.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    {
        let mut stdin = child.stdin.take().unwrap();
        for l in &lines {
            writeln!(stdin, "{l}").unwrap();
        }
    } // closing stdin ends the worker
    let replies: Vec<Reply> = BufReader::new(child.stdout.take().unwrap())
        .lines()
        .map(|l| serde_json::from_str(&l.unwrap()).unwrap())
        .collect();
    assert!(child.wait().unwrap().success());
    assert_eq!(replies.len(), lines.len(), "{replies:?}");

    // The same flight, flown directly.
    let problem = policy.problem(&m).unwrap();
    let mut start = StartPose::from(m.start("II").unwrap());
    start.x += 1.0;
    start.y -= 1.5;
    let fly_direct = |params: Params| {
        let mut cfg = SimConfig::new(m.clone(), start);
        cfg.wind = "analytic:0.4".parse().unwrap();
        cfg.turbulence = true;
        cfg.seed = 5;
        cfg.params = params;
        fly(
            &mut Simulator::new(cfg).unwrap(),
            &problem,
            &policy.values,
            &FlightConfig {
                rule: "expected".parse().unwrap(),
                ..FlightConfig::default()
            },
        )
    };
    let direct = fly_direct(Params::default());
    let Reply::Flown(f) = &replies[0] else {
        panic!("{:?}", replies[0])
    };
    assert_eq!(f.id, 11);
    assert_eq!(f.ending, Ending::Goal, "{f:?}");
    assert_eq!(f.time_s, direct.time_s);
    assert_eq!(f.decisions, direct.decisions.len());
    // Through JSON: serde_json reads floats back to within an ulp or so.
    let same = |a: f64, b: f64| assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
    same(f.min_agl_m, direct.min_agl());
    same(f.distance_m, direct.distance());
    let (c, at) = direct.closest_approach(m.destination);
    same(f.closest_m, c);
    same(f.closest_at_s, at);
    assert_eq!(f.start_m, [96.0, -16.5]);
    // 1 Hz decimation, first and last point kept.
    let last = direct.track.last().unwrap();
    assert_eq!(f.track.first().unwrap()[0], 0.0);
    let want = [
        last.time_s,
        last.position_ned[0],
        last.position_ned[1],
        last.height_agl,
    ];
    for (a, b) in f.track.last().unwrap().iter().zip(want) {
        same(*a, b);
    }
    assert!((f.track.len() as f64 - direct.time_s).abs() <= 2.0);

    let error = |k: usize| match &replies[k] {
        Reply::Error(e) => e.clone(),
        other => panic!("line {k}: {other:?}"),
    };
    let e = error(1);
    assert!(
        e.id.is_none() && e.to_string().contains("not JSON"),
        "{e:?}"
    );
    let e = error(2);
    assert_eq!(e.id, Some(13));
    assert!(
        e.to_string().contains("field `start`") && e.to_string().contains("III"),
        "{e:?}"
    );
    let e = error(3);
    assert!(
        e.to_string().contains("field `truth`") && e.to_string().contains("storm"),
        "{e:?}"
    );
    let e = error(4);
    assert!(
        e.id == Some(15) && e.to_string().contains("field `mission`: missing"),
        "{e:?}"
    );
    let Reply::Sampled(w) = &replies[5] else {
        panic!("{:?}", replies[5])
    };
    assert_eq!((w.id, w.nx, w.ny, w.cells.len()), (12, 20, 20, 400));
    for c in &w.cells {
        assert!(
            c[0].abs() < 1e-12 && (c[1] - 0.3).abs() < 1e-12 && c[2] == 0.0,
            "{c:?}"
        );
    }
    let e = error(6);
    assert!(
        e.id == Some(16)
            && e.to_string().contains("field `vary`")
            && e.to_string().contains("force"),
        "{e:?}"
    );
    // A varied vehicle flies the preset with the override, as a direct flight with the same
    // parameters does.
    let Reply::Flown(f) = &replies[7] else {
        panic!("{:?}", replies[7])
    };
    let direct = fly_direct(
        Params::vehicle("realistic")
            .unwrap()
            .with_overrides(&[("hull.heaviness_n".into(), "0.3".into())])
            .unwrap(),
    );
    assert_eq!((f.id, f.time_s), (17, direct.time_s));
    same(f.min_agl_m, direct.min_agl());
    assert_ne!(
        f.time_s,
        match &replies[0] {
            Reply::Flown(f0) => f0.time_s,
            _ => unreachable!(),
        }
    );
}

#[test]
fn batch_refuses_arguments() {
    let out = Command::new(env!("CARGO_BIN_EXE_leeway-sitl"))
        .args(["batch", "--jobs", "3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unexpected argument `--jobs`"));
}
