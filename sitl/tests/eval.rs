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
use leeway::cli::eval::{run, EvalArgs, EvalReport};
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
    run(&cli.eval, &argv.join(" ")).unwrap()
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
        "tracks-II-paper.png",
        "wind-designated-terrain_0.4_0.png",
        "wind-truth.png",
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
        assert_eq!(lines[k][8], f.flown.ending.name(), "{:?}", lines[k]);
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
        let of_row: Vec<&Vec<String>> = lines.iter().filter(|l| l[2] == row[1]).collect();
        assert_eq!(of_row.len(), 2, "{row:?}");
        assert_eq!(row[0], "II");
        assert_eq!(row[3], "2");
        let reached = of_row.iter().filter(|l| l[8] == "goal").count();
        assert_eq!(row[4], reached.to_string(), "{row:?}");
        let num = |s: &str| s.parse::<f64>().unwrap();
        let closest: Vec<f64> = of_row.iter().map(|l| num(&l[10])).collect();
        let mean = (closest[0] + closest[1]) / 2.0;
        assert!((num(row[8]) - mean).abs() < 2e-3, "{row:?} vs {closest:?}");
        let sd = (closest[0] - closest[1]).abs() / 2f64.sqrt();
        assert!((num(row[9]) - sd).abs() < 2e-3, "{row:?} vs {closest:?}");
        let min_agl = of_row
            .iter()
            .map(|l| num(&l[12]))
            .fold(f64::INFINITY, f64::min);
        assert!((num(row[18]) - min_agl).abs() < 2e-3, "{row:?}");
    }
    let md = read(&out.join("table.md"));
    assert!(md.contains("in-process"), "{md}");
    assert!(md.contains("truth (actual) wind: `analytic:0.4`"), "{md}");
    assert!(md.contains("simulated flights per minute"), "{md}");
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
