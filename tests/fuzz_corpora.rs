//! Replays every committed fuzz corpus file (`fuzz/corpus/TARGET/`) and every kept crash
//! (`fuzz/regressions/TARGET/`) through the same target bodies the nightly fuzzer runs
//! (`leeway::fuzzing`), so `cargo test` on stable keeps what the fuzzer found. The crashes
//! found so far also have named tests of their own in the modules they broke.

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
