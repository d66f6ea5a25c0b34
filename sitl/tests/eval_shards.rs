//! `leeway eval --shard K/N` and `leeway eval merge`: three shards of a small matrix merged
//! give the one-machine run's files byte for byte, and every kind of bad shard set is refused
//! with an error naming the shard and the field. Calls `leeway::cli::eval::run` and
//! `merge::run`, the functions the binary runs, with this package's `leeway-sitl` as the
//! flight worker.

use clap::Parser;
use leeway::cli::eval::{merge, run, CommandLine, EvalArgs, MergeArgs};
use serde_json::Value;
use std::path::{Path, PathBuf};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    eval: EvalArgs,
}

/// The paper mission on a coarser grid (a tenth of the states): quick to plan unoptimised.
fn small_mission(dir: &Path) -> PathBuf {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(repo.join("mission/paper-hills.toml")).unwrap();
    let text = text
        .replace(
            "x = { lo = -100.0, hi = 100.0, n = 20 }",
            "x = { lo = -100.0, hi = 100.0, n = 10 }",
        )
        .replace(
            "y = { lo = -100.0, hi = 100.0, n = 20 }",
            "y = { lo = -100.0, hi = 100.0, n = 10 }",
        )
        .replace(
            "psi = { lo = 90.0, hi = 270.0, n = 20 }",
            "psi = { lo = 90.0, hi = 270.0, n = 10 }",
        );
    assert!(text.contains("n = 10 }"));
    let path = dir.join("small.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// `leeway eval MISSION ... -o OUT [EXTRA]`, as the binary would run it.
fn eval(mission: &Path, out: &Path, extra: &[&str]) -> Result<(), String> {
    let mut argv: Vec<String> = [
        "leeway",
        "eval",
        mission.to_str().unwrap(),
        "--starts",
        "I,II",
        "--winds",
        "uniform:0.4",
        "--truth",
        "analytic:0.4",
        "--rule",
        "paper,expected",
        "--seeds",
        "2",
        "--jitter",
        "2",
        "--max-time",
        "40",
        "--jobs",
        "1",
        "--sitl",
        env!("CARGO_BIN_EXE_leeway-sitl"),
        "-o",
        out.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    argv.extend(extra.iter().map(|s| s.to_string()));
    let cli = Cli::try_parse_from(&argv[1..]).unwrap();
    run(&cli.eval, &CommandLine::from_argv(&argv))
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn merged(shards: &[&Path], out: &Path) -> Result<(), String> {
    merge::run(&MergeArgs {
        shards: shards.iter().map(|p| p.to_path_buf()).collect(),
        output: out.to_path_buf(),
    })
    .map(|_| ())
    .map_err(|e| e.to_string())
}

/// A copy of shard directory `from` at `to`, its manifest edited by `edit`.
fn edited(from: &Path, to: &Path, edit: impl FnOnce(&mut Value)) -> PathBuf {
    std::fs::create_dir_all(to.join("policies")).unwrap();
    for rel in ["shard.json", "flights.jsonl", "truth.json", "command.txt"] {
        std::fs::copy(from.join(rel), to.join(rel)).unwrap();
    }
    for e in std::fs::read_dir(from.join("policies")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join("policies").join(e.file_name())).unwrap();
    }
    let path = to.join("shard.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    to.to_path_buf()
}

#[test]
fn shards_merge_into_the_one_machine_files_and_bad_sets_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let mission = small_mission(d);
    let out = d.join("out");
    eval(&mission, &out, &[]).unwrap();
    std::fs::rename(&out, d.join("one")).unwrap();
    let s: Vec<PathBuf> = (0..3).map(|k| d.join(format!("s{k}"))).collect();
    for (k, dir) in s.iter().enumerate() {
        eval(&mission, dir, &["--shard", &format!("{k}/3")]).unwrap();
        assert!(dir.join("shard.json").is_file());
    }
    // No staging directory is left beside a finished shard.
    let names: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|n| n.contains(".partial-")), "{names:?}");

    merged(&[&s[2], &s[0], &s[1]], &out).unwrap();
    for name in [
        "table.md",
        "table.csv",
        "flights.csv",
        "flights.jsonl",
        "command.txt",
        "tracks-I-paper.png",
        "wind-uniform_0.4_0-vs-actual.png",
        "policies/uniform_0.4_0.policy",
    ] {
        let a = std::fs::read(d.join("one").join(name)).unwrap();
        let b = std::fs::read(out.join(name)).unwrap();
        assert!(a == b, "{name} differs from the one-machine run's");
    }
    let timing = std::fs::read_to_string(out.join("timing.txt")).unwrap();
    assert!(timing.contains("8 flights in 3 shards"), "{timing}");

    let err = |dirs: &[&Path]| merged(dirs, &d.join("refused")).unwrap_err();
    let e = err(&[&s[0], &s[1]]);
    assert_eq!(e, "shards missing: 2/3");
    let e = err(&[&s[0], &s[1], &s[2], &s[1]]);
    assert!(e.starts_with("shard 1/3 given twice: "), "{e}");

    let other = edited(&s[2], &d.join("other-command"), |v| {
        let args = v["command"]["args"].as_array_mut().unwrap();
        let at = args.iter().position(|a| a == "--max-time").unwrap();
        args[at + 1] = "41".into();
    });
    let e = err(&[&s[0], &s[1], &other]);
    assert!(
        e.contains("other-command: shard.json field `command` differs")
            && e.contains("`40` against `41`"),
        "{e}"
    );
    let other = edited(&s[1], &d.join("other-sitl"), |v| {
        v["fingerprint"]["leeway-sitl binary"] = "sha256:00".into();
    });
    let e = err(&[&s[0], &other, &s[2]]);
    assert!(
        e.contains("other-sitl: shard.json field `fingerprint` differs")
            && e.contains("`leeway-sitl binary` is sha256:00"),
        "{e}"
    );
    let lacking = edited(&s[1], &d.join("lacking"), |v| {
        v["flights"].as_array_mut().unwrap().pop();
    });
    let e = err(&[&s[0], &lacking, &s[2]]);
    assert!(
        e.contains("flights.jsonl has 3 lines, shard.json field `flights` lists 2"),
        "{e}"
    );
    let text = std::fs::read_to_string(lacking.join("flights.jsonl")).unwrap();
    let two: Vec<&str> = text.lines().take(2).collect();
    std::fs::write(lacking.join("flights.jsonl"), two.join("\n") + "\n").unwrap();
    let e = err(&[&s[0], &lacking, &s[2]]);
    assert!(
        e.ends_with("shard 1/3 lacks flights 7 of the matrix"),
        "{e}"
    );
    let doubled = edited(&s[1], &d.join("doubled"), |v| {
        let ids = v["flights"].as_array_mut().unwrap();
        ids.push(ids[0].clone());
    });
    let text = std::fs::read_to_string(doubled.join("flights.jsonl")).unwrap();
    let first = text.lines().next().unwrap().to_string();
    std::fs::write(doubled.join("flights.jsonl"), text + &first + "\n").unwrap();
    let e = err(&[&s[0], &doubled, &s[2]]);
    assert!(
        e.ends_with("shard 1/3 holds flights 1 that are not its own (or twice)"),
        "{e}"
    );
    let renamed = edited(&s[0], &d.join("renamed"), |v| {
        let ids = v.as_object_mut().unwrap().remove("flights").unwrap();
        v["flights_flown"] = ids;
    });
    let e = err(&[&renamed, &s[1], &s[2]]);
    assert!(
        e.contains("renamed: shard.json: unknown field `flights_flown`"),
        "{e}"
    );

    // A shard killed halfway leaves only its staging directory, which is not a shard.
    let half = d.join(".s3.partial-x");
    std::fs::create_dir_all(&half).unwrap();
    std::fs::copy(s[0].join("flights.jsonl"), half.join("flights.jsonl")).unwrap();
    let e = err(&[&half, &s[1], &s[2]]);
    assert!(
        e.contains("no shard.json: not a shard directory, or a shard not finished"),
        "{e}"
    );
    // A shard is never written over another.
    let e = eval(&mission, &s[0], &["--shard", "0/3"]).unwrap_err();
    assert!(e.contains("already exists"), "{e}");

    // The mission changed since the shards were flown.
    let mut text = std::fs::read_to_string(&mission).unwrap();
    text.push_str("# edited\n");
    std::fs::write(&mission, text).unwrap();
    let e = err(&[&s[0], &s[1], &s[2]]);
    assert!(
        e.contains("an input changed since the shards were flown: `mission` is"),
        "{e}"
    );
}
