//! `leeway identify` as a user runs it: real tlog files (frames encoded as a flight
//! controller and the daemon send them, stamped as the daemon's `--tlog` writes them) given to
//! the real binary; what it prints, and the exit code of a log it cannot use.

use leeway::link::dialect::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, ATTITUDE_DATA, HEARTBEAT_DATA,
    LOCAL_POSITION_NED_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA, WIND_COV_DATA,
};
use leeway::link::tlog::TlogWriter;
use leeway::link::MavHeader;
use std::path::Path;
use std::process::{Command, Output};

fn leeway(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_leeway"))
        .args(args)
        .output()
        .expect("run leeway")
}

fn frame(msg: &MavMessage, component_id: u8) -> Vec<u8> {
    let header = MavHeader {
        system_id: 1,
        component_id,
        sequence: 0,
    };
    leeway::link::frame::encode(header, msg, None)
}

/// A tlog's bytes, as `TlogWriter` writes them.
struct RawTlog(Vec<u8>);

impl RawTlog {
    fn write_frame(&mut self, epoch_us: u64, frame: &[u8]) -> Result<(), std::io::Error> {
        self.0.extend_from_slice(&epoch_us.to_be_bytes());
        self.0.extend_from_slice(frame);
        Ok(())
    }
}

/// A flight's tlog: yaw-rate steps of ±2 deg/s held 30 s each, setpoints at 10 Hz from the
/// companion (191), ATTITUDE at 10 Hz from a vehicle whose yaw-rate loop is a 1.5 s lag that
/// holds 90 % of the rate asked; then (with `climb`) a 30 m climb step flown by a height loop
/// that ramps its climb rate at 0.02 m/s² up to 0.3 m/s, with LOCAL_POSITION_NED, a calm
/// WIND_COV and the flight controller's HEARTBEAT (of vehicle type `mavtype`).
fn write_flight_of(path: &Path, mavtype: MavType, climb: bool) {
    // Written record by record in the tlog format (the 8-byte stamp, then the frame), not
    // through TlogWriter, whose queue may drop frames of a burst this long on a loaded machine.
    let mut log = RawTlog(Vec::new());
    let (dt, tau, gain) = (0.1f64, 1.5f64, 0.9f64);
    let a = (-dt / tau).exp();
    let (mut rate, mut h, mut w) = (0.0f64, 10.0f64, 0.0f64);
    let n = if climb { 3600 + 1500 } else { 3600 };
    for k in 0..n as u32 {
        let asked = match k {
            3600.. => 0.0,
            _ => match (k / 300) % 4 {
                0 => 0.0,
                1 => 2.0,
                2 => -2.0,
                _ => 1.0,
            },
        };
        let target = if k >= 3650 { 40.0 } else { 10.0 };
        let us = 1_700_000_000_000_000 + u64::from(k) * 100_000;
        let sp = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            yaw_rate: (asked as f32).to_radians(),
            vx: 1.0,
            z: -target as f32,
            ..Default::default()
        });
        log.write_frame(us, &frame(&sp, 191)).unwrap();
        let ms = 10_000 + k * 100;
        if k % 10 == 0 {
            let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 4,
                mavtype,
                autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            });
            log.write_frame(us + 50_000, &frame(&hb, 1)).unwrap();
            if climb {
                let wind = MavMessage::WIND_COV(WIND_COV_DATA {
                    time_usec: u64::from(ms) * 1000,
                    ..Default::default()
                });
                log.write_frame(us + 50_000, &frame(&wind, 1)).unwrap();
            }
        }
        let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            yawspeed: (rate as f32).to_radians(),
            ..Default::default()
        });
        log.write_frame(us + 50_000, &frame(&att, 1)).unwrap();
        if climb {
            let lpn = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: ms,
                z: -h as f32,
                vx: 1.0,
                vz: -w as f32,
                ..Default::default()
            });
            log.write_frame(us + 50_000, &frame(&lpn, 1)).unwrap();
        }
        rate = a * rate + (1.0 - a) * gain * asked;
        let e = target - h;
        let want = e.signum() * (0.2 * e.abs()).min(0.3).min((0.02 * e.abs()).sqrt());
        w += (0.5 * (want - w)).clamp(-0.02, 0.02) * dt;
        h += w * dt;
    }
    std::fs::write(path, log.0).unwrap();
}

fn write_flight(path: &Path) {
    write_flight_of(path, MavType::MAV_TYPE_AIRSHIP, false)
}

#[test]
fn a_flights_tlog_gives_the_yaw_loop_and_the_rates_held_each_way() {
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("flight.tlog");
    write_flight(&tlog);
    let out = leeway(&["identify", tlog.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = |key: &str| {
        text.lines()
            .find(|l| l.trim_start().starts_with(key))
            .unwrap_or_else(|| panic!("no {key:?} in {text}"))
            .to_string()
    };
    let first_number = |l: &str| -> f64 {
        l.split_whitespace()
            .find_map(|w| w.parse::<f64>().ok())
            .unwrap_or_else(|| panic!("no number in {l:?}"))
    };
    // The logged f32 radians round the lag a little; the interval is what the fit claims.
    let tau = first_number(&line("time constant"));
    assert!((tau - 1.5).abs() < 0.05, "{text}");
    let gain = first_number(&line("gain"));
    assert!((gain - 0.9).abs() < 0.01, "{text}");
    assert!(
        (first_number(&line("held, +")) - 1.8).abs() < 0.01,
        "{text}"
    );
    assert!(
        (first_number(&line("held, -")) + 1.8).abs() < 0.01,
        "{text}"
    );
    assert!(line("not identified").contains("climb_mps"), "{text}");
    assert!(line("alpha_deg_s2").contains("yaw-rate steps"), "{text}");
}

#[test]
fn a_tlog_without_setpoints_is_refused_naming_what_it_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("gcs.tlog");
    let mut log = TlogWriter::create(&tlog).unwrap();
    for k in 0..50u32 {
        let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: k * 100,
            ..Default::default()
        });
        log.write_frame(1_000_000 + u64::from(k) * 100_000, &frame(&att, 1))
            .unwrap();
    }
    log.finish().unwrap();
    let out = leeway(&["identify", tlog.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("gcs.tlog") && err.contains("0 yaw-rate setpoints"),
        "{err}"
    );
    assert!(err.contains("SET_POSITION_TARGET_LOCAL_NED"), "{err}");

    let missing = dir.path().join("none.tlog");
    let out = leeway(&["identify", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("none.tlog"));
}

#[test]
fn dash_o_writes_the_identified_keys_atomically_as_a_vehicle_file_that_check_accepts() {
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("flight.tlog");
    write_flight_of(&tlog, MavType::MAV_TYPE_AIRSHIP, true);
    let out_file = dir.path().join("vehicle.toml");
    let out = leeway(&[
        "identify",
        tlog.to_str().unwrap(),
        "-o",
        out_file.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&out_file).unwrap();
    let v = leeway::mission::vehicle_file::parse(&text, &out_file).unwrap();
    let close = |got: Option<f64>, want: f64, tol: f64| {
        got.is_some_and(|g| (g - want).abs() <= tol * want.abs())
    };
    assert!(close(v.climb_mps, 0.3, 0.02), "{text}\n{stdout}");
    assert!(close(v.a_h, 0.02, 0.1), "{text}");
    assert!(close(v.rate_max_deg_s, 1.8, 0.01), "{text}");
    assert!(close(v.rate_min_deg_s, -1.8, 0.01), "{text}");
    assert!(close(v.v_x0, 1.0, 0.001), "{text}");
    let climb = &v.identified["climb_mps"];
    assert!(climb.lo <= 0.3 && 0.3 <= climb.hi, "{text}");
    // The surge was never stepped: its lag is not identified, and the file says what to fly.
    assert!(v.surge_lag_s.is_none());
    assert!(
        v.not_identified["surge_lag_s"].contains("fly surge steps"),
        "{text}"
    );
    // Written whole, through a temporary file that is gone.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    let out = leeway(&["check", out_file.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("climb_mps"));
}

#[test]
fn logs_of_another_vehicle_or_without_excitation_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out_file = dir.path().join("vehicle.toml");
    std::fs::write(&out_file, "kept").unwrap();
    let quad = dir.path().join("quad.tlog");
    write_flight_of(&quad, MavType::MAV_TYPE_QUADROTOR, false);
    let out = leeway(&[
        "identify",
        quad.to_str().unwrap(),
        "-o",
        out_file.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("quad.tlog") && err.contains("not an airship"),
        "{err}"
    );

    // Setpoints and telemetry, but the command never moves and nothing climbs.
    let still = dir.path().join("still.tlog");
    let mut log = TlogWriter::create(&still).unwrap();
    for k in 0..600u32 {
        let us = 1_000_000 + u64::from(k) * 100_000;
        let sp = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            ..Default::default()
        });
        log.write_frame(us, &frame(&sp, 191)).unwrap();
        let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: k * 100,
            ..Default::default()
        });
        log.write_frame(us + 50_000, &frame(&att, 1)).unwrap();
    }
    log.finish().unwrap();
    let out = leeway(&[
        "identify",
        still.to_str().unwrap(),
        "-o",
        out_file.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for want in [
        "identify no vehicle key",
        "alpha_deg_s2",
        "climb_mps",
        "raise the height target",
    ] {
        assert!(err.contains(want), "{want:?} missing from {err}");
    }
    assert_eq!(std::fs::read_to_string(&out_file).unwrap(), "kept");
}

/// A real flight of ArduPilot's own Blimp SITL flown by the ardupilot-blimp profile
/// (`leeway fly --identify`), cut to the +3 deg/s hold and the −3 deg/s hold after it
/// (`scripts/tlog-cut.py … 540 645`: its parameters, the flight controller's HEARTBEATs,
/// ATTITUDE and the daemon's RC overrides, byte for byte): identified through the sticks'
/// scaling read from the log's PARAM_VALUEs, so CI without the firmware still checks it.
#[test]
fn an_ardupilot_blimp_tlog_is_identified_through_its_rc_overrides() {
    let dir = tempfile::tempdir().unwrap();
    let log =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ardupilot-blimp-identify.tlog");
    let out_file = dir.path().join("ardupilot.vehicle.toml");
    let out = leeway(&[
        "identify",
        log.to_str().unwrap(),
        "-o",
        out_file.to_str().unwrap(),
    ]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{said}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = leeway::mission::vehicle_file::load(&out_file).unwrap();
    // The firmware holds a little less than the 3.008 deg/s the sticks asked (1583 / 1417 µs
    // of MAX_VEL_YAW 0.4 rad/s through a 20 µs dead zone) each way.
    let max = file.rate_max_deg_s.expect("rate_max_deg_s");
    let min = file.rate_min_deg_s.expect("rate_min_deg_s");
    assert!((2.6..3.05).contains(&max), "{max}: {said}");
    assert!((-3.05..-2.8).contains(&min), "{min}: {said}");
    assert!(
        said.contains("asked 3.008") && said.contains("asked -3.008"),
        "{said}"
    );
    let lag = file.yaw_lag_s.expect("yaw_lag_s");
    assert!((0.2..1.0).contains(&lag), "{lag}: {said}");
    // No height target is on the wire, and no wind in the log: said, not guessed.
    assert!(file.climb_mps.is_none() && file.v_x0.is_none(), "{said}");
    assert!(said.contains("throttle is a climb rate"), "{said}");
    let check = leeway(&["check", out_file.to_str().unwrap()]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
}
