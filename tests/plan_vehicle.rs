//! `leeway plan --vehicle F`, a mission's `[vehicle] include = "F"` and `leeway check F` as a
//! user runs them: a vehicle file equal to the mission's own keys plans the same bytes, held
//! rates narrower than the axis plan differently, and bad vehicle files exit 2 naming the key.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn leeway(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_leeway"))
        .args(args)
        .output()
        .expect("run leeway")
}

fn paper() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("mission/paper-hills.toml")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn plan(mission: &Path, vehicle: Option<&Path>, out: &Path) -> Vec<u8> {
    let mut args = vec![
        "plan".to_string(),
        mission.display().to_string(),
        "-o".into(),
        out.display().to_string(),
    ];
    if let Some(v) = vehicle {
        args.extend(["--vehicle".into(), v.display().to_string()]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = leeway(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    std::fs::read(out).unwrap()
}

/// The paper mission's own vehicle as a vehicle file (rates held: the axis's bounds).
const OWN_KEYS: &str = "[vehicle]\nalpha_deg_s2 = 0.05\na_h = 0.02\nv_x0 = 1.0\n\
                        climb_mps = 0.25\nrate_max_deg_s = 3.0\nrate_min_deg_s = -3.0\n";

#[test]
fn a_vehicle_file_of_the_missions_own_keys_plans_the_same_bytes_and_held_rates_narrow_the_axis() {
    let dir = tempfile::tempdir().unwrap();
    let own = dir.path().join("own.vehicle.toml");
    std::fs::write(&own, OWN_KEYS).unwrap();
    let plain = plan(&paper(), None, &dir.path().join("plain.policy"));
    let with = plan(&paper(), Some(&own), &dir.path().join("with.policy"));
    assert!(plain == with, "the same vehicle planned different bytes");

    // The same through the mission's include (relative to the mission's directory).
    let text_m = std::fs::read_to_string(paper()).unwrap().replacen(
        "cruise_agl = 5.0      # cruise height above ground, m",
        "cruise_agl = 5.0\ninclude = \"own.vehicle.toml\"",
        1,
    );
    let m = dir.path().join("paper-hills.toml");
    std::fs::write(&m, text_m).unwrap();
    let included = plan(&m, None, &dir.path().join("included.policy"));
    assert!(
        plain == included,
        "the included vehicle planned different bytes"
    );

    // A vehicle that holds only +2 deg/s turning right: the rate axis ends there.
    let narrow = dir.path().join("narrow.vehicle.toml");
    std::fs::write(
        &narrow,
        OWN_KEYS.replace("rate_max_deg_s = 3.0", "rate_max_deg_s = 2.0"),
    )
    .unwrap();
    let narrowed = plan(&paper(), Some(&narrow), &dir.path().join("narrow.policy"));
    assert!(narrowed != plain);
    let p = leeway::policy::load(&dir.path().join("narrow.policy"), None).unwrap();
    assert_eq!(
        (p.meta.grid.rate.lo, p.meta.grid.rate.hi, p.meta.grid.rate.n),
        (-3.0, 2.0, 7)
    );
}

#[test]
fn check_validates_a_vehicle_file_and_refuses_a_bad_one_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("v.toml");
    std::fs::write(&good, OWN_KEYS).unwrap();
    let o = leeway(&["check", good.to_str().unwrap()]);
    let out = text(&o.stdout);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        out.contains("vehicle file") && out.contains("rate_max_deg_s  3 deg/s"),
        "{out}"
    );
    assert!(out.contains("yaw_lag_s       not given"), "{out}");

    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, OWN_KEYS.replace("a_h = 0.02", "a_h = -0.02")).unwrap();
    for args in [
        vec!["check", bad.to_str().unwrap()],
        vec![
            "plan",
            paper().to_str().unwrap().to_owned().leak(),
            "--vehicle",
            bad.to_str().unwrap(),
            "-o",
            dir.path()
                .join("p.policy")
                .to_str()
                .unwrap()
                .to_owned()
                .leak(),
        ],
    ] {
        let o = leeway(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("bad.toml") && err.contains("vehicle.a_h"),
            "{err}"
        );
    }
    assert!(!dir.path().join("p.policy").exists());

    // A mission including a missing vehicle file names it.
    let text_m = std::fs::read_to_string(paper()).unwrap().replacen(
        "cruise_agl = 5.0      # cruise height above ground, m",
        "cruise_agl = 5.0\ninclude = \"absent.toml\"",
        1,
    );
    let m = dir.path().join("m.toml");
    std::fs::write(&m, text_m).unwrap();
    let o = leeway(&["check", m.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("absent.toml"),
        "{}",
        text(&o.stderr)
    );
}

/// The identified yaw-rate lag is a model a plan selects (`--yaw-lag`), never a default: a
/// vehicle file with `yaw_lag_s` plans the same bytes as without it unless the flag is given;
/// with it the displacement model changes and so does the policy (and its mission digest); a
/// file without the key is refused naming it.
#[test]
fn the_yaw_lag_model_is_only_used_when_selected() {
    let dir = tempfile::tempdir().unwrap();
    let own = dir.path().join("own.vehicle.toml");
    std::fs::write(&own, OWN_KEYS).unwrap();
    let lagged = dir.path().join("lagged.vehicle.toml");
    std::fs::write(&lagged, format!("{OWN_KEYS}yaw_lag_s = 1.9\n")).unwrap();
    let plain = plan(&paper(), Some(&own), &dir.path().join("own.policy"));
    let with_key = plan(&paper(), Some(&lagged), &dir.path().join("key.policy"));
    assert!(plain == with_key, "an unselected lag changed the plan");

    let out = dir.path().join("lag.policy");
    let o = leeway(&[
        "plan",
        paper().to_str().unwrap(),
        "--vehicle",
        lagged.to_str().unwrap(),
        "--yaw-lag",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let selected = std::fs::read(&out).unwrap();
    assert!(
        selected != plain,
        "the selected lag did not change the plan"
    );

    let o = leeway(&[
        "plan",
        paper().to_str().unwrap(),
        "--vehicle",
        own.to_str().unwrap(),
        "--yaw-lag",
        "-o",
        dir.path().join("none.policy").to_str().unwrap(),
    ]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("vehicle.yaw_lag_s"), "{err}");
}
