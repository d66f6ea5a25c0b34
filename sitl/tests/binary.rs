//! The `leeway-sitl` binary's argument handling, run as a real process.

use std::process::Command;

fn sitl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_leeway-sitl"))
        .args(args)
        .output()
        .expect("run leeway-sitl")
}

#[test]
fn bad_arguments_fail_with_a_message_naming_them() {
    let out = sitl(&["--mission", "m.toml", "--speedup=-2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--speedup"), "{err}");

    let out = sitl(&["--mission", "m.toml", "--listen", "udp:127.0.0.1:1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no known scheme"), "{err}");

    let out = sitl(&["--mission", "m.toml", "--lockstep", "--speedup", "3"]);
    assert!(!out.status.success());
}

#[test]
fn help_lists_the_documented_options() {
    let out = sitl(&["--help"]);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for opt in [
        "--mission",
        "--start",
        "--wind",
        "--listen",
        "--speedup",
        "--lockstep",
        "--seed",
        "--log",
        "--params",
    ] {
        assert!(help.contains(opt), "{opt} missing from --help");
    }
}
