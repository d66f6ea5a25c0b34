//! Replays every committed fuzz corpus file (`fuzz/corpus/TARGET/`) and every kept crash
//! (`fuzz/regressions/TARGET/`) through the same target bodies the nightly fuzzer runs
//! (`leeway::fuzzing`), so `cargo test` on stable keeps what the fuzzer found. The crashes
//! found so far also have named tests of their own in the modules they broke. It also checks
//! that the fuzz dictionaries (`fuzz/dict/`) name every key the TOML parsers accept and every
//! parameter the daemon serves.

use std::path::{Path, PathBuf};

fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut out = Vec::new();
    for dir in ["corpus", "regressions"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir).join(target)) else {
            continue;
        };
        for e in entries {
            let path = e.expect("corpus entry").path();
            let bytes = std::fs::read(&path).expect("corpus file");
            out.push((path, bytes));
        }
    }
    out.sort();
    assert!(!out.is_empty(), "no corpus for fuzz target {target}");
    out
}

fn replay(target: &str, body: fn(&[u8])) {
    for (path, bytes) in inputs(target) {
        let run = std::panic::catch_unwind(|| body(&bytes));
        assert!(
            run.is_ok(),
            "fuzz target {target} panicked on {}",
            path.display()
        );
    }
}

#[test]
fn frame_unsigned_corpus() {
    replay("frame_unsigned", leeway::fuzzing::frame_unsigned);
    // The corpus holds real frames, not only junk: the replay above checked real parses.
    let frames: usize = inputs("frame_unsigned")
        .iter()
        .map(|(_, b)| leeway::link::frame::parse_datagram(b, None).0.len())
        .sum();
    assert!(frames > 0);
}

#[test]
fn frame_signed_corpus() {
    replay("frame_signed", leeway::fuzzing::frame_signed);
    // After the fix-up, some of the corpus passes the signature check with the target's key.
    let accepted: usize = inputs("frame_signed")
        .iter()
        .map(|(_, b)| {
            let key = leeway::fuzzing::KEY;
            let fixed = leeway::fuzzing::fix_frames(b, Some(&key));
            let signing = leeway::link::Signing::new(key, 0);
            leeway::link::frame::parse_datagram(&fixed, Some(&signing))
                .0
                .len()
        })
        .sum();
    assert!(accepted > 0);
}

#[test]
fn mission_corpus() {
    replay("mission", leeway::fuzzing::mission);
}

#[test]
fn plan_step_corpus() {
    replay("plan_step", leeway::fuzzing::plan_step);
}

#[test]
fn policy_corpus() {
    replay("policy", leeway::fuzzing::policy);
}

#[test]
fn fly_config_corpus() {
    replay("fly_config", leeway::fuzzing::fly_config);
}

#[test]
fn gcs_corpus() {
    replay("gcs", leeway::fuzzing::gcs);
}

#[test]
fn esri_ascii_corpus() {
    replay("esri_ascii", leeway::fuzzing::esri_ascii);
}

#[test]
fn geotiff_corpus() {
    replay("geotiff", leeway::fuzzing::geotiff);
}

#[test]
fn geokeys_corpus() {
    replay("geokeys", leeway::fuzzing::geokeys);
}

#[test]
fn prj_corpus() {
    replay("prj", leeway::fuzzing::prj);
}

#[test]
fn vtk_corpus() {
    replay("vtk", |b| {
        let _ = leeway_sitl::wind::vtk::parse(b, "fuzz.vtk");
    });
}

/// The entries of a libFuzzer dictionary (`fuzz/dict/TARGET.dict`), decoded: one `"…"` (or
/// `name="…"`) per line with `\\`, `\"` and `\xNN` escapes; `#` lines are comments. A line in
/// any other form fails here, as libFuzzer would refuse the file.
fn dictionary(target: &str) -> Vec<Vec<u8>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/dict")
        .join(format!("{target}.dict"));
    let text = std::fs::read_to_string(&path).expect("dictionary file");
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        // `name="…"`: the name is anything before the first `=` outside the quotes.
        let quoted = match line.split_once('=') {
            Some((name, rest)) if !name.starts_with('"') => rest,
            _ => line,
        };
        let body = quoted
            .strip_prefix('"')
            .and_then(|q| q.strip_suffix('"'))
            .unwrap_or_else(|| panic!("{}:{}: not a quoted entry: {line}", path.display(), i + 1));
        let mut bytes = Vec::new();
        let mut it = body.bytes();
        while let Some(b) = it.next() {
            if b != b'\\' {
                bytes.push(b);
                continue;
            }
            match it.next() {
                Some(b'\\') => bytes.push(b'\\'),
                Some(b'"') => bytes.push(b'"'),
                Some(b'x') => {
                    let hex: Vec<u8> = it.by_ref().take(2).collect();
                    let hex = std::str::from_utf8(&hex).expect("ascii");
                    bytes.push(u8::from_str_radix(hex, 16).unwrap_or_else(|_| {
                        panic!("{}:{}: bad \\x escape: {line}", path.display(), i + 1)
                    }));
                }
                _ => panic!("{}:{}: bad escape: {line}", path.display(), i + 1),
            }
        }
        out.push(bytes);
    }
    out
}

/// The keys a `deny_unknown_fields` table accepts, read from serde's refusal of an unknown
/// one ("unknown field `zz_unknown`, expected one of `a`, `b`"), so the list is the parser's
/// own and a key added to a struct shows up here without anyone remembering the dictionary.
fn accepted_keys(error: &str) -> Vec<String> {
    let (_, list) = error
        .split_once("expected")
        .unwrap_or_else(|| panic!("not an unknown-field error: {error}"));
    let list = list.split(['\n', '\r']).next().unwrap_or_default();
    list.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

#[test]
fn fuzz_dictionaries_name_every_key() {
    // Mission: an unknown key in each table, the table alone in the file (serde refuses the
    // unknown key before it misses the required ones).
    let mission = dictionary("mission");
    let origin = Path::new(env!("CARGO_MANIFEST_DIR")).join("mission/fuzz.toml");
    let tables = [
        "",
        "[site]",
        "[grid]",
        "[grid.x]",
        "[vehicle]",
        "[terrain]",
        "[[terrain.hills]]",
        "[wind]",
        "[destination]",
        "[[starts]]",
        "[[obstacles]]",
        "[rewards]",
        "[solver]",
    ];
    let mut top = Vec::new();
    for table in tables {
        let text = format!("{table}\nzz_unknown = 1\n");
        let e = leeway::mission::parse(&text, &origin)
            .err()
            .unwrap_or_else(|| panic!("{table}: an unknown key was accepted"))
            .to_string();
        let keys = accepted_keys(&e);
        assert!(keys.len() >= 2, "{table}: keys {keys:?} from {e}");
        if table.is_empty() {
            top = keys.clone();
        }
        for k in keys {
            assert!(
                mission.contains(&k.clone().into_bytes()),
                "fuzz/dict/mission.dict lacks the key `{k}` of {table:?}"
            );
        }
        if !table.is_empty() {
            assert!(
                mission.contains(&table.as_bytes().to_vec()),
                "fuzz/dict/mission.dict lacks the header {table}"
            );
        }
    }
    // Every table of the file is one of those probed above (a new table fails here).
    for k in &top {
        let header = |t: &&str| t.trim_matches(['[', ']']).split('.').next() == Some(k);
        assert!(
            k == "name" || tables.iter().any(header),
            "the mission table `{k}` is not probed here"
        );
    }

    // The fly configuration: one flat table.
    let fly = dictionary("fly_config");
    let e = leeway::daemon::config::parse_toml("zz_unknown = 1\n", Path::new("fuzz.toml"))
        .expect_err("an unknown key was accepted")
        .to_string();
    let keys = accepted_keys(&e);
    assert!(keys.len() >= 20, "keys {keys:?} from {e}");
    for k in keys {
        assert!(
            fly.contains(&k.clone().into_bytes()),
            "fuzz/dict/fly_config.dict lacks the key `{k}`"
        );
    }

    // The ground-station target: every parameter the daemon serves.
    let gcs = dictionary("gcs");
    for name in leeway::daemon::params::NAMES {
        assert!(
            gcs.contains(&name.as_bytes().to_vec()),
            "fuzz/dict/gcs.dict lacks the parameter {name}"
        );
    }
}
