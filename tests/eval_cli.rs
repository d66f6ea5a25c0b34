//! The `leeway eval` binary's input errors: each exits 2 with a message naming what is wrong,
//! before planning or flying anything; a missing worker binary exits 1 and says how to build it.

use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn eval(extra: &[&str]) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_leeway"))
        .current_dir(repo())
        .args(["eval", "mission/paper-hills.toml", "-o"])
        .arg(dir.path().join("out"))
        .args(extra)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_arguments_exit_2_naming_them() {
    let truth = ["--truth", "analytic:0.4"];
    for (args, needles) in [
        (
            vec!["--winds", "uniform:0,storm:0.4"],
            vec!["'storm:0.4' for '--winds", "unknown kind `storm`"],
        ),
        (
            vec!["--winds", "terrain:fast"],
            vec!["'terrain:fast' for '--winds", "speed `fast`"],
        ),
        (
            vec!["--starts", "I,III"],
            vec!["--starts", "no start `III`", "I, II"],
        ),
        (
            vec!["--rule", "paper,greedy"],
            vec!["'greedy' for '--rule", "\"paper\" or \"expected\""],
        ),
        (
            vec!["--rate-source", "gyro"],
            vec!["'gyro' for '--rate-source", "\"target\" or \"measured\""],
        ),
        (
            vec!["--fc-profile", "px4"],
            vec!["'px4' for '--fc-profile", "ardupilot-blimp"],
        ),
        (
            vec!["--learn", "fixed,smart"],
            vec!["'smart' for '--learn", "`fixed` or `learning`"],
        ),
        (
            vec!["--air-data", "on"],
            vec!["'on' for '--air-data", "weigh"],
        ),
        (vec!["--jitter", "-1"], vec!["--jitter"]),
        (vec!["--jobs", "0"], vec!["--jobs"]),
        (
            vec!["--winds", "uniform:0,uniform:0.0"],
            vec!["--winds", "twice"],
        ),
        (
            vec!["--no-wind-report", "--fc-profile", "ardupilot-blimp"],
            vec!["--no-wind-report", "leeway"],
        ),
        (
            vec!["--no-wind-report", "--learn", "fixed,learning"],
            vec!["--no-wind-report", "measured wind"],
        ),
    ] {
        let mut all = truth.to_vec();
        all.extend(args.iter());
        let (code, err) = eval(&all);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
        }
    }
    for (t, needle) in [
        ("storm:3", "'storm:3' for '--truth"),
        ("storm:3", "unknown wind kind `storm`"),
        ("uniform:fast", "'uniform:fast' for '--truth"),
        ("uniform:fast", "SPEED `fast` is not a number"),
        (
            "field:/no/such.vtk",
            "no such wind field file `/no/such.vtk`",
        ),
    ] {
        let (code, err) = eval(&["--truth", t]);
        assert_eq!(code, Some(2), "{t}: {err}");
        assert!(err.contains(needle), "{t}: {err}");
    }
    let (code, err) = eval(&[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--truth"), "{err}");
}

#[test]
fn a_missing_worker_is_a_runtime_error_that_says_how_to_build_it() {
    let (code, err) = eval(&["--truth", "analytic:0.4", "--sitl", "/no/such/leeway-sitl"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("cannot start the flight worker") && err.contains("cargo build"),
        "{err}"
    );
}
