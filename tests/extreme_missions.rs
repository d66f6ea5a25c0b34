//! Valid missions with extreme but finite values (tiny and immense cells and areas, grids of
//! one cell, yaw-rate ranges of 1e-9 to 1e6 deg/s, periods of 1e-9 to 1e300 s, speeds and
//! rewards up to 1e300, obstacles that cover everything, destinations outside) either plan
//! within the budget the mission's values give ([`leeway::mission::budget`]), or are refused
//! by `check` with a mission error (exit 2): never a panic, an abort or a hang.
//!
//! Each case is checked (and its summary printed) as `leeway check` does, then planned as
//! `leeway plan` does when its budget is within this test's small limits (32 MiB, 3·10⁷ loop
//! steps: a fraction of a second each in debug); a case over them is a refusal like any
//! other. The model the plan built must hold no more than the budget said. The whole run is
//! on a thread with a deadline, so a regression that hangs fails instead of stalling CI.

use leeway::bounded_file::testing::{within, within_deadline};
use leeway::mdp::SolverSettings;
use leeway::mission::budget::{Budget, Plan};
use leeway::mission::{self, MissionError};
use leeway::planning::{plan_mission, PlanError, Progress};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::Path;

const MAX_MEMORY: u64 = 32 << 20;
const MAX_STEPS: u64 = 30_000_000;
/// About five seconds in debug on a loaded two-core machine (4096 cases took 38 s).
const CASES: u32 = 512;

/// A finite value from a few decades apart, each sign.
fn magnitude() -> impl Strategy<Value = f64> {
    prop::sample::select(vec![
        1e-300, 1e-9, 1e-3, 0.05, 1.0, 20.0, 1e3, 1e7, 1e15, 1e300,
    ])
}

fn signed() -> impl Strategy<Value = f64> {
    (magnitude(), any::<bool>(), any::<bool>()).prop_map(|(m, neg, zero)| {
        if zero {
            0.0
        } else if neg {
            -m
        } else {
            m
        }
    })
}

/// `{ lo, hi, n }` with a span of any magnitude (an immense one at ±1e300 stays finite).
fn axis(max_n: i64) -> impl Strategy<Value = (f64, f64, i64)> {
    (signed(), magnitude(), 1..=max_n).prop_map(|(lo, span, n)| {
        let lo = lo.clamp(-1e300, 1e300);
        let span = if lo + span == lo {
            span.max(lo.abs())
        } else {
            span
        };
        (lo, lo + span, n)
    })
}

fn psi_axis() -> impl Strategy<Value = (f64, f64, i64)> {
    (
        -720.0..720.0f64,
        prop::sample::select(vec![1e-6, 1.0, 90.0, 180.0, 359.999, 360.0]),
        1..=12i64,
    )
        .prop_map(|(lo, span, n)| (lo, lo + span, n))
}

#[derive(Debug, Clone)]
struct Case {
    x: (f64, f64, i64),
    y: (f64, f64, i64),
    psi: (f64, f64, i64),
    rate: (f64, f64, i64),
    vehicle: [f64; 6],
    wind: (bool, f64, f64),
    rewards: [f64; 4],
    solver: (f64, f64),
    steep_rule: u8,
    hills: Vec<[f64; 4]>,
    obstacles: Vec<(bool, [f64; 3])>,
    /// The destination as fractions of the area (outside it beyond [0, 1)).
    at: [f64; 2],
}

fn case() -> impl Strategy<Value = Case> {
    (
        (axis(12), axis(12), psi_axis(), axis(7)),
        prop::array::uniform6(magnitude()),
        (
            any::<bool>(),
            prop::sample::select(vec![0.0, 0.4, 3.0, 1e6, 1e300]),
            -720.0..720.0f64,
        ),
        (
            prop::array::uniform4(signed()),
            prop::sample::select(vec![0.0, 0.5, 0.95, 0.999_999]),
            magnitude(),
            0u8..3,
        ),
        prop::collection::vec(prop::array::uniform4(signed()), 0..3),
        prop::collection::vec((any::<bool>(), prop::array::uniform3(signed())), 0..3),
        prop::array::uniform2(prop::sample::select(vec![-0.5, 0.0, 0.3, 0.5, 0.999, 1.0])),
    )
        .prop_map(
            |(
                (x, y, psi, rate),
                vehicle,
                wind,
                (rewards, gamma, epsilon, steep_rule),
                hills,
                obstacles,
                at,
            )| Case {
                x,
                y,
                psi,
                rate,
                vehicle,
                wind,
                rewards,
                solver: (gamma, epsilon),
                steep_rule,
                hills,
                obstacles,
                at,
            },
        )
}

/// The case as a mission file (every number written as Rust's shortest round-trip form,
/// which TOML reads back exactly).
fn toml(c: &Case) -> String {
    let axis = |name: &str, a: (f64, f64, i64)| {
        format!(
            "{name} = {{ lo = {:?}, hi = {:?}, n = {} }}\n",
            a.0, a.1, a.2
        )
    };
    let v = c.vehicle;
    let mut s = String::from("[grid]\n");
    s += &axis("x", c.x);
    s += &axis("y", c.y);
    s += &axis("psi", c.psi);
    s += &axis("rate", c.rate);
    s += &format!(
        "[vehicle]\nalpha_deg_s2 = {:?}\na_h = {:?}\nperiod_s = {:?}\nv_x0 = {:?}\ncruise_agl = {:?}\nclimb_mps = {:?}\n",
        v[0], v[1], v[2], v[3], v[4], v[5].min(10.0)
    );
    s += "[terrain]\nkind = \"analytic\"\nbase = 1.0\nslope_x = 0.01\n";
    for h in &c.hills {
        s += &format!(
            "[[terrain.hills]]\nx = {:?}\ny = {:?}\nradius = {:?}\nheight = {:?}\n",
            h[0],
            h[1],
            h[2].abs().max(1e-300),
            h[3]
        );
    }
    let rule = if c.wind.0 { "terrain" } else { "uniform" };
    s += &format!(
        "[wind]\nrule = \"{rule}\"\nspeed = {:?}\ntowards_deg = {:?}\n",
        c.wind.1, c.wind.2
    );
    let at = |a: (f64, f64, i64), f: f64| a.0 + f * (a.1 - a.0);
    s += &format!(
        "[destination]\nx = {:?}\ny = {:?}\n",
        at(c.x, c.at[0]),
        at(c.y, c.at[1])
    );
    for (circle, o) in &c.obstacles {
        if *circle {
            s += &format!(
                "[[obstacles]]\nkind = \"circle\"\nx = {:?}\ny = {:?}\nradius = {:?}\n",
                o[0],
                o[1],
                o[2].abs().max(1e-300)
            );
        } else {
            // A square of side |o[2]| round (o[0], o[1]): 1e300 covers any area.
            let h = o[2].abs().max(1e-3);
            s += &format!(
                "[[obstacles]]\nkind = \"polygon\"\nvertices = [[{:?}, {:?}], [{:?}, {:?}], [{:?}, {:?}], [{:?}, {:?}]]\n",
                o[0] - h, o[1] - h, o[0] + h, o[1] - h, o[0] + h, o[1] + h, o[0] - h, o[1] + h
            );
        }
    }
    let r = c.rewards;
    let rule = ["paper", "climb", "both"][c.steep_rule as usize];
    s += &format!(
        "[rewards]\ngoal = {:?}\nout = {:?}\nobstacle = {:?}\nsteep = {:?}\nsteep_rule = \"{rule}\"\n",
        r[0], r[1], r[2], r[3]
    );
    s += &format!(
        "[solver]\ngamma = {:?}\nepsilon = {:?}\n",
        c.solver.0, c.solver.1
    );
    s
}

/// What happened to one case.
#[derive(Debug, PartialEq, Eq, Clone, Copy)]
enum Outcome {
    Refused,
    Planned,
    NotConverged,
}

fn run(c: &Case, dir: &Path) -> Outcome {
    let text = toml(c);
    let path = dir.join("extreme.toml");
    let m = match mission::parse_within(&text, &path, MAX_MEMORY) {
        Ok(m) => m,
        // Every mission error is bad input: `check` exits 2.
        Err(e) => {
            let _: &MissionError = &e;
            return Outcome::Refused;
        }
    };
    let settings = SolverSettings {
        max_sweeps: 5_000,
        ..SolverSettings::new(m.rewards.epsilon)
    };
    let budget = Budget::of_mission(&m, None, &settings);
    if budget
        .check_within(MAX_MEMORY, MAX_STEPS, Some(&Plan::of(&m, None, &settings)))
        .is_err()
    {
        return Outcome::Refused;
    }
    // What `check` prints, then what `plan` does.
    let summary = leeway::cli::check::summary(&m, &path, None);
    assert!(summary.contains("states"), "{summary}");
    let _ = budget.table(MAX_MEMORY);
    match plan_mission(&m, None, settings, &dir.join("p.policy"), Progress::Log) {
        Ok((_, report)) => {
            assert!(
                report.model_bytes as u64 <= budget.bytes(),
                "the model holds {} bytes, the budget said {}\n{text}",
                report.model_bytes,
                budget.bytes()
            );
            Outcome::Planned
        }
        // A sweep limit reached is a clean error (exit 1), not a crash.
        Err(PlanError::NotConverged { .. }) => Outcome::NotConverged,
        Err(e) => panic!("planning failed: {e}\n{text}"),
    }
}

#[test]
fn extreme_but_valid_missions_plan_within_their_budget_or_are_refused() {
    // Generous for a loaded machine: the cases take about a second in all.
    let counts = within(std::time::Duration::from_secs(300), || {
        let dir = tempfile::tempdir().unwrap();
        let mut runner = TestRunner::new(Config {
            cases: CASES,
            failure_persistence: None,
            ..Config::default()
        });
        let counts = std::sync::Mutex::new([0usize; 3]);
        let result = runner.run(&case(), |c| {
            let o = run(&c, dir.path());
            counts.lock().unwrap()[o as usize] += 1;
            Ok(())
        });
        if let Err(e) = result {
            panic!("{e}");
        }
        counts.into_inner().unwrap()
    })
    .expect("a case hung (deadline passed)");
    eprintln!(
        "planned, refused, not converged: {:?}",
        [counts[1], counts[0], counts[2]]
    );
    // Both outcomes occur: the generator reaches plans and refusals alike.
    assert!(counts[Outcome::Planned as usize] > 0, "{counts:?}");
    assert!(counts[Outcome::Refused as usize] > 0, "{counts:?}");
}

/// The issue's own examples: each is refused with a mission error, fast.
#[test]
fn the_missions_that_took_the_machine_down_are_refused() {
    let paper = std::fs::read_to_string("mission/paper-hills.toml").unwrap();
    let path = Path::new("mission/extreme.toml");
    for (from, to, names) in [
        ("period_s = 20.0", "period_s = 1e9", "vehicle.period_s"),
        ("period_s = 20.0", "period_s = 1e300", "vehicle.period_s"),
        (
            "x = { lo = -100.0, hi = 100.0, n = 20 }",
            "x = { lo = -1e300, hi = 1e300, n = 20 }",
            "grid.x.lo",
        ),
        (
            "x = { lo = -100.0, hi = 100.0, n = 20 }",
            "x = { lo = -1e7, hi = 1e7, n = 20 }",
            "terrain wind rule: heights along the wind through each x-y cell [wind.rule, grid.x",
        ),
    ] {
        assert!(paper.contains(from), "{from}");
        let text = paper.replacen(from, to, 1);
        let e = within_deadline(move || {
            mission::parse(&text, path)
                .err()
                .map(|e| (e.to_string(), matches!(e, MissionError::Budget { .. })))
        })
        .expect("the check hung");
        let (e, budget) = e.unwrap_or_else(|| panic!("{to} was accepted"));
        assert!(budget && e.contains(names), "{to}: {e}");
    }
}
