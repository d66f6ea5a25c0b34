//! `leeway identify` as a user runs it: real tlog files (frames encoded as a flight
//! controller and the daemon send them, stamped as the daemon's `--tlog` writes them) given to
//! the real binary; what it prints, and the exit code of a log it cannot use.

use leeway::link::dialect::{MavMessage, ATTITUDE_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA};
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

/// A flight's tlog: yaw-rate steps of ±2 deg/s held 30 s each, setpoints at 10 Hz from the
/// companion (191), ATTITUDE at 10 Hz from a vehicle whose yaw-rate loop is a 1.5 s lag that
/// holds 90 % of the rate asked.
fn write_flight(path: &Path) {
    let mut log = TlogWriter::create(path).unwrap();
    let (dt, tau, gain) = (0.1f64, 1.5f64, 0.9f64);
    let a = (-dt / tau).exp();
    let mut rate = 0.0f64;
    for k in 0..3600u32 {
        let asked = match (k / 300) % 4 {
            0 => 0.0,
            1 => 2.0,
            2 => -2.0,
            _ => 1.0,
        };
        let us = 1_700_000_000_000_000 + u64::from(k) * 100_000;
        let sp = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            yaw_rate: (asked as f32).to_radians(),
            ..Default::default()
        });
        log.write_frame(us, &frame(&sp, 191)).unwrap();
        let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 10_000 + k * 100,
            yawspeed: (rate as f32).to_radians(),
            ..Default::default()
        });
        log.write_frame(us + 50_000, &frame(&att, 1)).unwrap();
        rate = a * rate + (1.0 - a) * gain * asked;
    }
    log.finish().unwrap();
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
