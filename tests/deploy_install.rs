//! `deploy/install.sh` and `deploy/cross-build.sh` run as an operator runs them: bash, the real
//! `leeway` binary, a real (small) raster mission planned by `leeway plan`, installed into a
//! temporary prefix. The cross-build itself is too slow for the test command; only its argument
//! handling is checked here (see deploy/README.md for the build and its measured sizes).

use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn bash(script: &str, args: &[&str]) -> Output {
    Command::new("bash")
        .arg(repo().join("deploy").join(script))
        .args(args)
        .output()
        .expect("run bash")
}

fn install(prefix: &Path, extra: &[&str], mission: &Path, policy: &Path) -> Output {
    let mut args = vec![
        "--prefix",
        prefix.to_str().unwrap(),
        "--binary",
        env!("CARGO_BIN_EXE_leeway"),
    ];
    args.extend_from_slice(extra);
    args.push(mission.to_str().unwrap());
    args.push(policy.to_str().unwrap());
    bash("install.sh", &args)
}

/// A copy of `mission/ridge.toml` (raster terrain `ridge.asc` beside it) on a grid small enough
/// to plan in well under a second, with its destination moved to `dest_x`.
fn small_ridge_mission(dir: &Path, name: &str, dest_x: f64) -> PathBuf {
    let src = fs::read_to_string(repo().join("mission/ridge.toml")).unwrap();
    let small = src
        .replace(
            "x = { lo = -100.0, hi = 100.0, n = 20 }",
            "x = { lo = -100.0, hi = 100.0, n = 10 }",
        )
        .replace(
            "y = { lo = -100.0, hi = 100.0, n = 20 }",
            "y = { lo = -100.0, hi = 100.0, n = 10 }",
        )
        .replace("n = 24 }", "n = 8 }")
        .replace(
            "rate = { lo = -3.0, hi = 3.0, n = 7 }",
            "rate = { lo = -3.0, hi = 3.0, n = 3 }",
        )
        .replace(
            "[destination]\nx = 75.0",
            &format!("[destination]\nx = {dest_x:.1}"),
        );
    assert_ne!(small, src, "ridge.toml changed shape; update this test");
    assert!(small.contains(&format!("x = {dest_x:.1}")));
    fs::copy(repo().join("mission/ridge.asc"), dir.join("ridge.asc")).unwrap();
    let path = dir.join(name);
    fs::write(&path, small).unwrap();
    path
}

fn plan(mission: &Path, policy: &Path) {
    let out = Command::new(env!("CARGO_BIN_EXE_leeway"))
        .args([
            "plan",
            mission.to_str().unwrap(),
            "-o",
            policy.to_str().unwrap(),
        ])
        .output()
        .expect("run leeway plan");
    assert!(
        out.status.success(),
        "leeway plan failed: {}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
}

fn mode(p: &Path) -> u32 {
    fs::metadata(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .permissions()
        .mode()
        & 0o7777
}

/// Every regular file under `dir`, relative to it, sorted.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

struct Inputs {
    _dir: tempfile::TempDir,
    mission: PathBuf,
    policy: PathBuf,
    other_mission: PathBuf,
}

fn inputs() -> Inputs {
    let dir = tempfile::tempdir().unwrap();
    let mission = small_ridge_mission(dir.path(), "small-ridge.toml", 75.0);
    let other_mission = small_ridge_mission(dir.path(), "other-ridge.toml", 55.0);
    let policy = dir.path().join("small-ridge.policy");
    plan(&mission, &policy);
    Inputs {
        _dir: dir,
        mission,
        policy,
        other_mission,
    }
}

#[test]
fn install_puts_every_file_in_place_with_its_mode_and_refuses_an_existing_config() {
    let inp = inputs();
    let prefix = tempfile::tempdir().unwrap();
    let root = prefix.path();

    let out = install(root, &[], &inp.mission, &inp.policy);
    let log = format!("{}{}", text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{log}");
    assert!(
        log.contains("skipping the leeway user under prefix"),
        "{log}"
    );

    let want = [
        ("usr/local/bin/leeway", 0o755),
        ("etc/systemd/system/leeway.service", 0o644),
        ("etc/leeway/leeway.toml", 0o640),
        ("etc/leeway/signing.key", 0o640),
        ("etc/leeway/signing.passphrase", 0o600),
        ("etc/leeway/mission.toml", 0o644),
        ("etc/leeway/ridge.asc", 0o644),
        ("var/lib/leeway/mission.policy", 0o644),
        ("usr/local/share/doc/leeway/README.md", 0o644),
    ];
    let installed: Vec<PathBuf> = want.iter().map(|(p, _)| PathBuf::from(p)).collect();
    let mut sorted = installed.clone();
    sorted.sort();
    assert_eq!(
        files_under(root),
        sorted,
        "exactly these files, no temporaries"
    );
    for (p, m) in want {
        assert_eq!(mode(&root.join(p)), m, "mode of {p}");
    }
    assert_eq!(mode(&root.join("var/lib/leeway")), 0o750);
    assert_eq!(mode(&root.join("var/log/leeway")), 0o750);
    // The signing key is the SHA-256 of the passphrase printed (what MAVProxy and QGC take),
    // and the daemon reads it.
    use sha2::Digest;
    let passphrase = fs::read_to_string(root.join("etc/leeway/signing.passphrase")).unwrap();
    assert!(passphrase.len() >= 20 && !passphrase.contains(char::is_whitespace));
    assert!(
        log.contains(&format!("signing setup {passphrase}")),
        "{log}"
    );
    let key = leeway::daemon::config::read_key(&root.join("etc/leeway/signing.key")).unwrap();
    assert_eq!(
        key.as_slice(),
        sha2::Sha256::digest(passphrase.as_bytes()).as_slice()
    );
    assert_eq!(mode(&root.join("etc/leeway")), 0o755);
    let same = |a: &Path, b: &Path| assert_eq!(fs::read(a).unwrap(), fs::read(b).unwrap());
    same(
        &root.join("usr/local/bin/leeway"),
        Path::new(env!("CARGO_BIN_EXE_leeway")),
    );
    same(
        &root.join("etc/leeway/leeway.toml"),
        &repo().join("deploy/leeway.toml"),
    );
    same(
        &root.join("etc/systemd/system/leeway.service"),
        &repo().join("deploy/leeway.service"),
    );
    same(&root.join("etc/leeway/mission.toml"), &inp.mission);
    same(&root.join("var/lib/leeway/mission.policy"), &inp.policy);

    // The installed binary, mission (its raster found beside it) and policy fit together.
    let check = Command::new(root.join("usr/local/bin/leeway"))
        .args(["policy", "info"])
        .arg(root.join("var/lib/leeway/mission.policy"))
        .arg("--mission")
        .arg(root.join("etc/leeway/mission.toml"))
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}{}",
        text(&check.stdout),
        text(&check.stderr)
    );

    // A second install refuses to overwrite the config and writes nothing at all.
    let config = root.join("etc/leeway/leeway.toml");
    fs::write(
        &config,
        "# edited on the airfield\nfc = \"serial:/dev/ttyUSB0:57600\"\n",
    )
    .unwrap();
    fs::remove_file(root.join("usr/local/bin/leeway")).unwrap();
    let out = install(root, &[], &inp.mission, &inp.policy);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("refusing to overwrite the existing config") && err.contains("leeway.toml"),
        "{err}"
    );
    assert!(
        !root.join("usr/local/bin/leeway").exists(),
        "half-installed"
    );
    assert!(fs::read_to_string(&config).unwrap().contains("airfield"));

    // --keep-config upgrades everything else and leaves the operator's config alone.
    let out = install(root, &["--keep-config"], &inp.mission, &inp.policy);
    let log = format!("{}{}", text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{log}");
    assert!(log.contains("kept the existing config"), "{log}");
    assert!(log.contains("kept the existing signing key"), "{log}");
    assert_eq!(
        fs::read_to_string(root.join("etc/leeway/signing.passphrase")).unwrap(),
        passphrase,
        "the key is never replaced"
    );
    assert!(root.join("usr/local/bin/leeway").exists());
    assert!(fs::read_to_string(&config).unwrap().contains("airfield"));
    assert_eq!(files_under(root), sorted);
}

#[test]
fn install_checks_everything_before_writing_anything() {
    let inp = inputs();
    let prefix = tempfile::tempdir().unwrap();
    let root = prefix.path();
    let nothing_written = || assert_eq!(files_under(root), Vec::<PathBuf>::new());

    // A policy planned for another mission.
    let out = install(root, &[], &inp.other_mission, &inp.policy);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("does not fit mission"), "{err}");
    nothing_written();

    // A missing policy file, a missing binary, a mission whose raster is gone.
    let out = install(root, &[], &inp.mission, &root.join("nope.policy"));
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("nope.policy is not a readable file"));
    let out = bash(
        "install.sh",
        &[
            "--prefix",
            root.to_str().unwrap(),
            "--binary",
            "/nonexistent/leeway",
            inp.mission.to_str().unwrap(),
            inp.policy.to_str().unwrap(),
        ],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("/nonexistent/leeway does not exist"));
    let lonely = tempfile::tempdir().unwrap();
    let m = lonely.path().join("m.toml");
    fs::copy(&inp.mission, &m).unwrap();
    let out = install(root, &[], &m, &inp.policy);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("ridge.asc") && err.contains("not a readable file"),
        "{err}"
    );
    nothing_written();

    // Bad arguments: exit 2 and a message naming what was expected.
    let out = bash("install.sh", &["--prefix", root.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("expected MISSION POLICY"));
    let out = bash("install.sh", &["--frobnicate", "a", "b"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("unknown option --frobnicate"));
    nothing_written();
}

#[test]
fn the_installed_unit_passes_systemd_analyze_verify() {
    let Ok(probe) = Command::new("systemd-analyze").arg("--version").output() else {
        eprintln!("systemd-analyze not installed; skipping the unit check");
        return;
    };
    assert!(probe.status.success());
    let inp = inputs();
    let prefix = tempfile::tempdir().unwrap();
    let root = prefix.path();
    let out = install(root, &[], &inp.mission, &inp.policy);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    // `--root` would want a whole systemd tree; instead verify the installed unit with its
    // ExecStart pointed at the installed binary (verify checks that it is executable).
    let unit = fs::read_to_string(root.join("etc/systemd/system/leeway.service")).unwrap();
    let bin = root.join("usr/local/bin/leeway");
    let unit = unit.replace("/usr/local/bin/leeway", bin.to_str().unwrap());
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("leeway.service"), unit).unwrap();
    let out = Command::new("systemd-analyze")
        .args(["verify", "--man=no"])
        .arg(dir.path().join("leeway.service"))
        .output()
        .unwrap();
    let log = format!("{}{}", text(&out.stdout), text(&out.stderr));
    assert!(out.status.success(), "{log}");
    assert!(
        !log.contains("leeway.service:"),
        "warnings about the unit: {log}"
    );
}

#[test]
fn cross_build_refuses_unknown_targets_and_describes_known_ones() {
    for args in [&[][..], &["a", "b"][..]] {
        let out = bash("cross-build.sh", args);
        assert_eq!(out.status.code(), Some(2));
        assert!(text(&out.stderr).contains("expected exactly one TARGET"));
    }
    let out = bash("cross-build.sh", &["x86_64-pc-windows-gnu"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("unknown target 'x86_64-pc-windows-gnu'"));
    let out = bash(
        "cross-build.sh",
        &["--only", "leeway-cfd", "aarch64-unknown-linux-gnu"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--only leeway-cfd: expected leeway or leeway-sitl"));
    let out = bash(
        "cross-build.sh",
        &["--dry-run", "--only", "leeway", "aarch64-unknown-linux-gnu"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).ends_with("-p leeway --bin leeway\n"),
        "{}",
        text(&out.stdout)
    );
    let out = bash(
        "cross-build.sh",
        &["--release", "aarch64-unknown-linux-gnu"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("unknown option --release"));
    for (target, linker, machine) in [
        (
            "aarch64-unknown-linux-gnu",
            "aarch64-linux-gnu-gcc",
            "AArch64",
        ),
        (
            "armv7-unknown-linux-gnueabihf",
            "arm-linux-gnueabihf-gcc",
            "ARM",
        ),
    ] {
        let out = bash("cross-build.sh", &["--dry-run", target]);
        let stdout = text(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        for want in [
            format!("readelf Machine {machine}"),
            format!("_LINKER={linker}"),
            format!("--target {target}"),
            "RUSTC=/usr/bin/rustc".to_string(),
        ] {
            assert!(stdout.contains(&want), "`{want}` missing from\n{stdout}");
        }
    }
}

/// The example config is a valid `leeway fly` config (parsed and checked by the daemon's own
/// config type, unknown keys being errors) whose paths point where install.sh puts the files.
#[test]
fn example_config_is_a_valid_fly_config() {
    use leeway::daemon::config::read_file;
    use leeway::daemon::FlyConfig;
    let path = repo().join("deploy/leeway.toml");
    let mut raw = read_file(&path).unwrap();
    // Signed by default, with the key install.sh makes (a stand-in here: the real one is on
    // the companion computer).
    assert_eq!(
        raw.signing_key.as_deref(),
        Some(Path::new("/etc/leeway/signing.key"))
    );
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("signing.key");
    fs::write(&key, format!("{}\n", "5a".repeat(32))).unwrap();
    use std::os::unix::fs::PermissionsExt;
    fs::set_permissions(&key, fs::Permissions::from_mode(0o640)).unwrap();
    raw.signing_key = Some(key);
    let c = FlyConfig::from_raw(raw).unwrap();
    assert_eq!(c.signing_key, Some([0x5a; 32]));
    assert!(!c.allow_unsigned_gcs);
    assert_eq!(
        c.state_file.as_deref(),
        Some(Path::new("/var/lib/leeway/flight.state"))
    );
    assert_eq!(c.settings.rule.to_string(), "paper");
    assert_eq!(c.settings.setpoint_hz, 10.0);
    assert_eq!(c.telemetry_timeout_s, 2.0);
    assert!(!c.autostart);
    assert_eq!(c.mission, Path::new("/etc/leeway/mission.toml"));
    assert_eq!(c.policy, Path::new("/var/lib/leeway/mission.policy"));
    assert!(c
        .tlog
        .as_deref()
        .is_some_and(|t| t.starts_with("/var/log/leeway/")));
}
