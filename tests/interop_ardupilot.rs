//! The interop test against the real firmware, since our SITL is only our reading of it:
//! `scripts/interop-ardupilot.sh` flies ArduPilot's own Blimp SITL with `leeway fly --fc-profile
//! ardupilot-blimp` from arming to the goal cell, and hands the vehicle over to its pilot (a mode
//! switch on the radio, a second station's sticks). Runs when the SITL binary is found
//! (`$ARDUPILOT_BLIMP_SITL`, else `../shared/ardupilot/blimp`) and says plainly that it skipped
//! otherwise (`scripts/test.sh` runs it with `--nocapture`, so the line shows). Its results go to a
//! temporary directory; the committed ones under `results/ardupilot-blimp/interop/` come from
//! running the script.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn sitl() -> Option<PathBuf> {
    let p = std::env::var_os("ARDUPILOT_BLIMP_SITL")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("../shared/ardupilot/blimp"));
    p.is_file().then_some(p)
}

/// The script's whole run, at most (it bounds itself to 240 s of wall time).
const WALL: Duration = Duration::from_secs(300);

/// One interop flight at a time: each is a real flight controller, a daemon and a watcher,
/// and two at once on a loaded 2-core machine starve both.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Run the script against `sitl` with `env`; the summary it wrote (the run must succeed).
fn run_script(sitl: &Path, env: &[(&str, &str)]) -> serde_json::Value {
    try_script(sitl, env).unwrap_or_else(|e| panic!("{e}"))
}

/// Run the script against `sitl` with `env`: the summary it wrote, or why the run failed.
fn try_script(sitl: &Path, env: &[(&str, &str)]) -> Result<serde_json::Value, String> {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = tempfile::tempdir().unwrap();
    // The script's output goes to files, not pipes: a pipe nobody reads while we wait would
    // stall a chatty run once its buffer filled.
    let said_out = out.path().join("script.stdout");
    let said_err = out.path().join("script.stderr");
    let mut child = Command::new("bash")
        .arg(repo().join("scripts/interop-ardupilot.sh"))
        .arg(sitl)
        .env("LEEWAY_BIN", env!("CARGO_BIN_EXE_leeway"))
        .env("INTEROP_OUT", out.path())
        .envs(env.iter().copied())
        .stdout(Stdio::from(std::fs::File::create(&said_out).unwrap()))
        .stderr(Stdio::from(std::fs::File::create(&said_err).unwrap()))
        .spawn()
        .expect("start scripts/interop-ardupilot.sh");
    let start = Instant::now();
    while child.try_wait().expect("wait for the script").is_none() {
        if start.elapsed() > WALL {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "scripts/interop-ardupilot.sh did not finish within {WALL:?}; it said:\n{}\n{}",
                std::fs::read_to_string(&said_out).unwrap_or_default(),
                std::fs::read_to_string(&said_err).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let status = child.wait().unwrap();
    let said = format!(
        "{}\n{}",
        std::fs::read_to_string(&said_out).unwrap_or_default(),
        std::fs::read_to_string(&said_err).unwrap_or_default()
    );
    println!(
        "interop_ardupilot: ran in {:.1} s wall:\n{said}",
        start.elapsed().as_secs_f64()
    );
    let log = |name: &str| std::fs::read_to_string(out.path().join(name)).unwrap_or_default();
    if !status.success() {
        return Err(format!(
            "the interop flight failed ({status}): {said}\ndaemon log:\n{}",
            log("daemon.log")
        ));
    }
    assert!(out.path().join("track.png").is_file(), "no track plot");
    let text = std::fs::read_to_string(out.path().join("summary.json")).expect("summary.json");
    let mut summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    // An identification flight's `leeway identify` reading, beside what the watcher measured.
    if let Ok(read) = std::fs::read_to_string(out.path().join("identify.txt")) {
        summary["identify_txt"] = serde_json::Value::String(read);
    }
    Ok(summary)
}

fn skipped(what: &str) {
    println!(
        "interop_ardupilot: SKIPPED {what}: no ArduPilot Blimp SITL (set ARDUPILOT_BLIMP_SITL or put it at ../shared/ardupilot/blimp)"
    );
}

#[test]
fn interop_ardupilot_blimp_sitl_reaches_the_goal_cell() {
    let Some(sitl) = sitl() else {
        return skipped("the flight to the goal");
    };
    // The real firmware runs on the wall clock (10x), so the flight is not the same twice.
    // The daemon's decision yaw rate is `target` (the spec's default, and this profile's since
    // 2026-12-17): each decision starts from the planned rate, and the flight is the same to a
    // few centimetres (4 of 4 reached, closest 0.92-0.94 m). With `measured` the fourth
    // decision (102 s) was a knife edge on the firmware's rate noise and missed the goal cell
    // 6 times in 9 (results/ardupilot-blimp/interop/README.md). One more flight is allowed,
    // two misses fail.
    let env: [(&str, &str); 0] = [];
    let summary = match try_script(&sitl, &env) {
        Ok(s) => s,
        Err(first) => {
            println!("interop_ardupilot: the first flight missed; flying once more:\n{first}");
            run_script(&sitl, &env)
        }
    };
    check_summary(&summary);
}

/// The pilot's radio switches the real firmware to MANUAL mid-flight: the daemon ends the
/// flight at once, never switches back, and its one release frame hands the sticks to the
/// radio within 1 s (without it they would stay ours for RC_OVERRIDE_TIME, 3 s).
#[test]
fn interop_ardupilot_blimp_sitl_pilot_mode_switch_ends_the_flight() {
    let Some(sitl) = sitl() else {
        return skipped("the pilot takeover");
    };
    let s = run_script(&sitl, &[("INTEROP_TAKEOVER_AT", "90")]);
    assert_eq!(s["ending"], "pilot override", "{s}");
    let t = &s["takeover"];
    let after = t["release_after_manual_s"]
        .as_f64()
        .expect("sticks released");
    assert!(after <= 1.0, "released {after} s after MANUAL: {s}");
    let texts = s["texts"].to_string();
    assert!(
        texts.contains("pilot override: mode changed to 1"),
        "{texts}"
    );
}

/// A second ground station takes the sticks on the real firmware's second MAVLink port
/// (SERIAL1, TCP), which the daemon does not hear, as system 255 like the daemon's own
/// overrides: the firmware's last writer wins, its RC_CHANNELS show the station's pulses, and
/// the daemon's stick watch ends the flight as a pilot override naming the channel, leaving the
/// station's override alone (no release, no more overrides: the FC keeps flying the station's
/// sticks).
#[test]
fn interop_ardupilot_blimp_sitl_second_station_sticks_end_the_flight() {
    let Some(sitl) = sitl() else {
        return skipped("the second station's sticks");
    };
    let s = run_script(&sitl, &[("INTEROP_STATION_AT", "90")]);
    assert_eq!(s["ending"], "pilot override", "{s}");
    let st = &s["station"];
    let after = st["declared_after_s"].as_f64().expect("declared");
    assert!(
        after <= 3.0,
        "declared {after} s after the station's first frame: {s}"
    );
    let (kept, all) = (
        st["reports_after_flying_the_station"].as_u64().unwrap(),
        st["reports_after"].as_u64().unwrap(),
    );
    assert!(all > 0 && kept * 20 >= all * 19, "{kept} of {all}: {s}");
    let texts = s["texts"].to_string();
    assert!(
        texts.contains("pilot override: channel 2 flies 1700 us, not ours"),
        "{texts}"
    );
}

/// The identification flight (`leeway fly --identify`) on the real firmware: it runs to
/// "identification done" in its box (the small grid of the interop mission cuts its legs, and
/// the script turns back inside it), and `leeway identify` on its tlog reads the profile's RC
/// overrides through the firmware's own parameters (logged as PARAM_VALUE) and identifies
/// the yaw rates held each way (the ±3.008 deg/s sticks) and the yaw-rate lag.
#[test]
fn interop_ardupilot_blimp_sitl_identification_flight_runs_to_done() {
    let Some(sitl) = sitl() else {
        return skipped("the identification flight");
    };
    let s = run_script(&sitl, &[("INTEROP_IDENTIFY", "1")]);
    let done = s["identification_done_at_s"].as_f64();
    assert!(done.is_some(), "{s}");
    assert_eq!(s["ending"], "hold", "{s}");
    let read = s["identify_txt"].as_str().unwrap_or("(not run)");
    println!("interop_ardupilot: identification done at {done:?} s; leeway identify on its tlog:\n{read}");
    for key in ["rate_max_deg_s ", "rate_min_deg_s ", "yaw_lag_s "] {
        let line = read.lines().find(|l| l.trim_start().starts_with(key));
        assert!(
            line.is_some_and(|l| !l.contains("not identified")),
            "{key}not identified from the firmware's flight:\n{read}"
        );
    }
    assert!(
        read.contains("asked 3.008") && read.contains("asked -3.008"),
        "{read}"
    );
}

/// What a good flight measured: the goal from the start within the bound, decisions on the
/// vehicle's clock, the cruise height held, the sticks the FC flew ours.
fn check_summary(s: &serde_json::Value) {
    assert_eq!(s["ending"], "hold", "{s}");
    assert_eq!(s["reached"], true, "{s}");
    let n = s["n_decisions"].as_u64().unwrap();
    assert!((5..=12).contains(&n), "decisions {n}: {s}");
    let [lo, hi] = [0, 1].map(|i| s["height_after_climb_min_max_m"][i].as_f64().unwrap());
    assert!(
        lo > 1.8 && hi < 2.2,
        "cruise height 2 m not held: {lo}..{hi}"
    );
    let surge = s["surge_over_ground_mean_mps"].as_f64().unwrap();
    assert!((surge - 0.15).abs() < 0.02, "surge over ground {surge}");
    // The FC flew our pitch: 1880 µs is 0.15 m/s through RC2's dead-zone scaling.
    let ours = s["rc_channels_1_4_most_seen"]
        .as_array()
        .unwrap()
        .iter()
        .any(|kv| kv[0][1] == 1880);
    assert!(ours, "RC_CHANNELS never showed pitch 1880: {s}");
}
