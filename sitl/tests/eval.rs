//! `leeway eval` end to end with real worker processes (this package's `leeway-sitl` binary):
//! a tiny matrix of the paper mission whose files must agree with its per-flight results, and
//! one case flown both in-process and through the daemon over UDP, which must give the same
//! trajectory.
//!
//! The leeway binary cannot be built from this package, so the tests call
//! `leeway::cli::eval::run`, the function `leeway eval` runs, with arguments parsed by the same
//! clap definition; the binary's own argument errors are tested in the leeway package
//! (`tests/eval_cli.rs`).

use clap::Parser;
use leeway::cli::eval::{run, CommandLine, EvalArgs, EvalReport};
use leeway::eval::job::Flown;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// One evaluation at a time: the UDP flight shares the two cores with nothing else.
static SERIAL: Mutex<()> = Mutex::new(());

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    eval: EvalArgs,
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn eval(out: &Path, extra: &[&str]) -> EvalReport {
    let mission = repo().join("mission/paper-hills.toml");
    let mut argv: Vec<String> = vec![
        "leeway-eval".into(),
        mission.display().to_string(),
        "-o".into(),
        out.display().to_string(),
        "--sitl".into(),
        env!("CARGO_BIN_EXE_leeway-sitl").into(),
    ];
    argv.extend(extra.iter().map(|s| s.to_string()));
    let cli = Cli::try_parse_from(&argv).unwrap();
    run(&cli.eval, &CommandLine::from_argv(&argv)).unwrap()
}

/// The command line of a run that fails before it writes one.
fn line() -> CommandLine {
    CommandLine::from_argv(&["leeway".into(), "eval".into()])
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_tiny_matrix_writes_a_table_that_matches_its_flights() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let r = eval(
        &out,
        &[
            "--starts",
            "II",
            "--winds",
            "uniform:0.4,terrain:0.4",
            "--truth",
            "analytic:0.4",
            "--rule",
            "paper",
            "--seeds",
            "2",
            "--jitter",
            "2",
            "--jobs",
            "2",
        ],
    );
    assert_eq!(r.flights.len(), 4);
    assert_eq!(r.workers, 2);
    assert_eq!(r.rows.len(), 2);
    for name in [
        "command.txt",
        "table.md",
        "table.csv",
        "flights.csv",
        "flights.jsonl",
        "timing.txt",
        "tracks-II-paper.png",
        "wind-terrain_0.4_0-vs-actual.png",
        "policies/uniform_0.4_0.policy",
        "policies/terrain_0.4_0.policy",
    ] {
        let p = out.join(name);
        assert!(p.is_file() && p.metadata().unwrap().len() > 0, "{name}");
    }
    assert!(read(&out.join("command.txt")).contains("--seeds 2"));

    // Per-flight files: one line per flight, seeds 1 and 2 with turbulence and jitter ≤ 2 m.
    let flights_csv = read(&out.join("flights.csv"));
    let lines: Vec<Vec<String>> = flights_csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(lines.len(), 4);
    let jsonl = read(&out.join("flights.jsonl"));
    assert_eq!(jsonl.lines().count(), 4);
    for (k, f) in r.flights.iter().enumerate() {
        assert!(f.case.turbulence && (1..=2).contains(&f.case.seed));
        assert!(f.case.offset_m[0].hypot(f.case.offset_m[1]) <= 2.0);
        let start = f.flown.track[0];
        let ii = [95.0 + f.case.offset_m[0], -15.0 + f.case.offset_m[1]];
        assert!((start[1] - ii[0]).abs() < 0.05 && (start[2] - ii[1]).abs() < 0.05);
        assert_eq!(lines[k][9], f.flown.ending.name(), "{:?}", lines[k]);
    }

    // The table's rows recomputed from the per-flight CSV.
    let table_csv = read(&out.join("table.csv"));
    let rows: Vec<Vec<&str>> = table_csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2);
    for row in &rows {
        let of_row: Vec<&Vec<String>> = lines.iter().filter(|l| l[3] == row[2]).collect();
        assert_eq!(of_row.len(), 2, "{row:?}");
        assert_eq!((row[0], row[1]), ("default", "II"));
        assert_eq!(row[4], "2");
        let reached = of_row.iter().filter(|l| l[9] == "goal").count();
        assert_eq!(row[5], reached.to_string(), "{row:?}");
        let held = of_row.iter().filter(|l| l[9] == "terrain hold").count();
        assert_eq!(row[9], held.to_string(), "{row:?}");
        let num = |s: &str| s.parse::<f64>().unwrap();
        let closest: Vec<f64> = of_row.iter().map(|l| num(&l[11])).collect();
        let mean = (closest[0] + closest[1]) / 2.0;
        assert!((num(row[10]) - mean).abs() < 2e-3, "{row:?} vs {closest:?}");
        let sd = (closest[0] - closest[1]).abs() / 2f64.sqrt();
        assert!((num(row[11]) - sd).abs() < 2e-3, "{row:?} vs {closest:?}");
        let min_agl = of_row
            .iter()
            .map(|l| num(&l[13]))
            .fold(f64::INFINITY, f64::min);
        assert!((num(row[20]) - min_agl).abs() < 2e-3, "{row:?}");
    }
    let md = read(&out.join("table.md"));
    assert!(md.contains("in-process"), "{md}");
    assert!(md.contains("truth (actual) wind: `analytic:0.4`"), "{md}");
    assert!(!md.contains("flights per minute"), "{md}");
    let timing = read(&out.join("timing.txt"));
    assert!(timing.contains("4 flights in"), "{timing}");
    assert!(timing.contains("simulated flights per minute"), "{timing}");
    assert!(md.contains("| II | terrain:0.4:0 | paper |"), "{md}");

    // A second run reuses the planned policies.
    let before = std::fs::metadata(out.join("policies/terrain_0.4_0.policy"))
        .unwrap()
        .modified()
        .unwrap();
    let r2 = eval(
        &out,
        &[
            "--starts",
            "II",
            "--winds",
            "terrain:0.4",
            "--truth",
            "analytic:0.4",
            "--jobs",
            "1",
        ],
    );
    assert_eq!(r2.flights.len(), 1);
    let after = std::fs::metadata(out.join("policies/terrain_0.4_0.policy"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(before, after);
}

#[test]
fn vehicle_variants_fly_the_matrix_each_and_a_bad_key_is_named() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let common = [
        "--starts",
        "II",
        "--winds",
        "terrain:0.4",
        "--truth",
        "analytic:0.4",
        "--jobs",
        "2",
    ];
    let mut args: Vec<&str> = common.to_vec();
    args.extend([
        "--vary",
        "base:",
        "--vary",
        "weak tail:tail.force_max_n=0.04;controller.yaw_accel_max=0.0044",
    ]);
    let r = eval(&out, &args);
    assert_eq!(r.flights.len(), 2);
    assert_eq!(r.rows.len(), 2);
    assert_eq!(
        (r.rows[0].variant.as_str(), r.rows[1].variant.as_str()),
        ("base", "weak tail")
    );
    // Same seed, same start: only the vehicle differs, and it shows.
    let (a, b) = (&r.flights[0].flown, &r.flights[1].flown);
    assert_eq!(a.track[0], b.track[0]);
    assert_ne!(a.time_s, b.time_s);
    let md = read(&out.join("table.md"));
    assert!(
        md.contains("## Reached (crashes) per vehicle variant"),
        "{md}"
    );
    assert!(
        md.contains("| start | planning wind | rule | base | weak tail |"),
        "{md}"
    );
    assert!(
        md.contains("`weak tail`: `tail.force_max_n=0.04; controller.yaw_accel_max=0.0044`"),
        "{md}"
    );
    assert!(
        md.contains("| weak tail | II | terrain:0.4:0 | paper |"),
        "{md}"
    );
    let csv = read(&out.join("table.csv"));
    assert!(
        csv.lines().nth(2).unwrap().starts_with("weak tail,II,"),
        "{csv}"
    );

    // A key the SITL does not know fails the run and names it.
    let mission = repo().join("mission/paper-hills.toml");
    let sitl = env!("CARGO_BIN_EXE_leeway-sitl");
    let out2 = dir.path().join("bad");
    let mut argv: Vec<&str> = vec![
        "leeway-eval",
        mission.to_str().unwrap(),
        "-o",
        out2.to_str().unwrap(),
        "--sitl",
        sitl,
        "--vary",
        "tail.force=0.1",
    ];
    argv.extend(common);
    let cli = Cli::try_parse_from(&argv).unwrap();
    let e = run(&cli.eval, &line()).unwrap_err().to_string();
    assert!(
        e.contains("field `vary`") && e.contains("no parameter `force`"),
        "{e}"
    );
    // A malformed one is refused as the arguments are read, naming the flag and the value.
    let argv_bad: Vec<&str> = argv
        .iter()
        .map(|a| {
            if *a == "tail.force=0.1" {
                "tail.force_max_n"
            } else {
                a
            }
        })
        .collect();
    let e = Cli::try_parse_from(&argv_bad).err().unwrap().to_string();
    assert!(
        e.contains("'tail.force_max_n' for '--vary") && e.contains("KEY=VALUE"),
        "{e}"
    );
}

/// Largest distance from a point of `a` to the polyline `b` (x, y of the track points).
fn deviation(a: &[[f64; 4]], b: &[[f64; 4]]) -> f64 {
    let seg = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        let (dx, dy) = (r[0] - q[0], r[1] - q[1]);
        let l = dx * dx + dy * dy;
        let t = if l == 0.0 {
            0.0
        } else {
            (((p[0] - q[0]) * dx + (p[1] - q[1]) * dy) / l).clamp(0.0, 1.0)
        };
        (p[0] - q[0] - t * dx).hypot(p[1] - q[1] - t * dy)
    };
    a.iter()
        .map(|p| {
            b.windows(2)
                .map(|w| seg([p[1], p[2]], [w[0][1], w[0][2]], [w[1][1], w[1][2]]))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// One case (start I, terrain policy, analytic truth, no turbulence) flown in-process by a
/// worker and through the daemon and a lockstep SITL child over UDP.
///
/// Tolerance: [`TRACK_TOLERANCE_M`] between the tracks over the time both flew (either way, and between points at the same time), 2 s
/// in flight time, the same ending (the ground station's decision count is only a lower
/// bound: the daemon drops messages to a station that falls behind). The UDP path sees the state
/// through MAVLink's float32 fields (position, attitude, wind), applies each setpoint one
/// telemetry period (0.1 s) later, and starts after the arming handshake (a few 0.1 s lockstep
/// periods): together a few decimetres over the 300 s flight (0.3 m when this test was written).
/// One decision taken differently would turn the track by degrees for 20 s, metres apart.
#[test]
fn inprocess_and_udp_fly_the_same_trajectory() {
    let (a, b) = fly_both_ways("terrain:0.4", &[]);
    assert_eq!(a.ending, leeway::eval::job::Ending::Goal, "{a:?}");
    assert_same(&a, &b);
}

/// A crash ends both ways alike: the SITL over UDP reports it and the table counts it (the
/// uniform U = 0 policy from start I hits hill B's flank in the analytic wind, flown by the
/// paper's pilot: with the terrain look-ahead it climbs over, below).
#[test]
fn a_crash_ends_the_flight_both_ways() {
    let (a, b) = fly_both_ways("uniform:0", &["--no-terrain-guard"]);
    assert_eq!(a.ending, leeway::eval::job::Ending::Crash, "{a:?}");
    assert_same(&a, &b);
}

/// The same flight with the terrain look-ahead and guard (the default) clears hill B, both
/// ways alike.
#[test]
fn the_terrain_look_ahead_clears_hill_b_both_ways() {
    let (a, b) = fly_both_ways("uniform:0", &[]);
    assert_ne!(a.ending, leeway::eval::job::Ending::Crash, "{a:?}");
    assert!(a.min_agl_m > 2.0, "{a:?}");
    assert_same(&a, &b);
}

/// Start I in the analytic wind, no turbulence, planned with `wind`: in-process, then UDP.
fn fly_both_ways(wind: &'static str, extra: &[&'static str]) -> (Flown, Flown) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let case = [
        "--starts",
        "I",
        "--winds",
        wind,
        "--truth",
        "analytic:0.4",
        "--seeds",
        "0",
    ];
    let with = |via: &'static str| {
        let mut a = case.to_vec();
        a.extend(["--via", via]);
        a.extend(extra);
        a
    };
    let inproc = eval(&dir.path().join("inprocess"), &with("inprocess"));
    let udp = eval(&dir.path().join("udp"), &with("udp"));
    let md = read(&dir.path().join("udp/table.md"));
    assert!(md.contains("UDP: the `leeway fly` daemon"), "{md}");
    (
        inproc.flights[0].flown.clone(),
        udp.flights[0].flown.clone(),
    )
}

/// How far apart the two ways' tracks may be over the time both flew, m: a few decimetres
/// (0.0-0.35 m measured). One decision taken differently parts them by metres.
const TRACK_TOLERANCE_M: f64 = 1.0;

fn assert_same(a: &Flown, b: &Flown) {
    assert_eq!(b.ending, a.ending, "{b:?}");
    // Decisions as the ground station counted them: a lower bound, since the daemon drops
    // messages to a ground station that falls behind (lockstep runs hundreds of times faster
    // than real time) and routes nothing before it has heard the station. The track, not the
    // count, is what must agree.
    assert!(
        b.decisions <= a.decisions && 2 * b.decisions >= a.decisions,
        "{} vs {} decisions",
        b.decisions,
        a.decisions
    );
    assert!(
        (a.time_s - b.time_s).abs() <= 2.0,
        "{} vs {} s",
        a.time_s,
        b.time_s
    );
    // Each track's points up to the time both flew are compared with the other's whole path:
    // the flight-time check above bounds how much later one of them ended, and the metre the
    // later one flies meanwhile (at 0.8 m/s over the ground) is no difference of the track.
    let end = a.time_s.min(b.time_s);
    let common = |t: &[[f64; 4]]| {
        t.iter()
            .copied()
            .filter(|p| p[0] <= end)
            .collect::<Vec<_>>()
    };
    let (ta, tb) = (common(&a.track), common(&b.track));
    let (ab, ba) = (deviation(&ta, &b.track), deviation(&tb, &a.track));
    assert!(
        ab <= TRACK_TOLERANCE_M && ba <= TRACK_TOLERANCE_M,
        "tracks {ab:.2} m / {ba:.2} m apart"
    );
    for p in &tb {
        let q = ta
            .iter()
            .min_by(|x, y| (x[0] - p[0]).abs().total_cmp(&(y[0] - p[0]).abs()))
            .unwrap();
        let d = (p[1] - q[1]).hypot(p[2] - q[2]);
        assert!(d <= TRACK_TOLERANCE_M, "at {:.1} s: {d:.2} m apart", p[0]);
    }
    assert!((a.min_agl_m - b.min_agl_m).abs() < 0.2);
    assert!((a.closest_m - b.closest_m).abs() < 1.0);
}

/// A truth wind of the right form that the SITL cannot use is bad input, found by the worker
/// before any planning, and named.
#[test]
fn a_truth_wind_the_sitl_refuses_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let mission = repo().join("mission/paper-hills.toml");
    let out = dir.path().join("run");
    let sitl = env!("CARGO_BIN_EXE_leeway-sitl");
    // A file that exists but is no VTK wind field: only the SITL's reader can refuse it.
    let truth = format!("field:{}", mission.display());
    let argv = [
        "leeway-eval",
        mission.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--sitl",
        sitl,
        "--truth",
        &truth,
    ];
    let cli = Cli::try_parse_from(argv).unwrap();
    let e = run(&cli.eval, &line()).unwrap_err();
    assert!(e.is_input(), "{e}");
    let text = e.to_string();
    assert!(text.contains(&format!("--truth `{truth}`")), "{text}");
    assert!(!out.join("policies").exists(), "nothing was planned");
}
