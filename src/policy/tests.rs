//! Policy files on disk: round trip, every load check, random corruption, CSV export.

use super::*;
use crate::grid::{Axis, Grid};
use crate::mdp::solve::{solve, Scheme, SolverSettings};
use crate::mdp::Model;
use crate::mdp::Problem;
use crate::mission::SteepRule;
use crate::mission::{Rewards, Vehicle};
use crate::terrain::{AnalyticTerrain, Hill};
use crate::wind::WindRule;
use proptest::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

mod solver_record;
mod vertical;

pub(crate) fn small_policy() -> Policy {
    let grid = Grid {
        x: Axis::new(-50.0, 50.0, 5),
        y: Axis::new(-40.0, 40.0, 4),
        psi: Axis::new(0.0, 360.0, 6),
        rate: Axis::new(-3.0, 3.0, 3),
    };
    let vehicle = Vehicle::PAPER;
    let terrain = AnalyticTerrain {
        base: 0.0,
        slope_x: 0.03,
        slope_y: 0.0,
        x0: -50.0,
        y0: 0.0,
        hills: vec![Hill {
            name: "A".into(),
            x: 0.0,
            y: 0.0,
            radius: 30.0,
            height: 20.0,
        }],
    };
    let wind: Vec<[f64; 2]> = (0..20)
        .map(|i| if i % 3 == 0 { [0.0, 0.0] } else { [0.4, 0.0] })
        .collect();
    let mut blocked = vec![false; 20];
    blocked[grid.xy_index(2, 3)] = true;
    let p = Problem::new(
        grid,
        vehicle,
        Rewards::default(),
        &terrain,
        &wind,
        (0, 1),
        &blocked,
    )
    .unwrap();
    let model = Model::build(&p);
    let settings = SolverSettings::new(1e-6);
    let sol = solve(&model, settings);
    let rule = WindRule::Terrain {
        speed: 0.4,
        towards_deg: 0.0,
    };
    Policy::new(&p, [7u8; 32], Some(rule), settings, sol)
}

fn cached() -> &'static (Policy, Vec<u8>) {
    static P: OnceLock<(Policy, Vec<u8>)> = OnceLock::new();
    P.get_or_init(|| {
        let p = small_policy();
        let b = p.to_bytes();
        (p, b)
    })
}

#[test]
fn round_trip_through_a_real_file() {
    let (p, _) = cached();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("small.policy");
    write_atomic(&path, p).unwrap();
    // Only the policy itself is left in the directory (the temporary file was renamed).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let q = load(&path, Some(&[7u8; 32])).unwrap();
    assert_eq!(&q, p);
    assert_eq!(
        std::fs::metadata(&path).unwrap().len() as usize,
        format::file_len(20, 360, false)
    );
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&path), 0o644);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&path, p).unwrap();
        assert_eq!(mode(&path), 0o640, "overwriting keeps the permissions");
    }
    // Overwriting is atomic too.
    write_atomic(&path, p).unwrap();
    assert_eq!(load(&path, None).unwrap(), *p);
    // The accessors.
    assert_eq!(q.grid().len(), 360);
    assert_eq!(q.wind().len(), 20);
    assert_eq!(q.wind_at(-45.0, -35.0), [0.0, 0.0]);
    assert_eq!(q.value([0, 1, 2, 1]), 0.0);
    assert_eq!(q.action([0, 1, 2, 1]), 0);
    assert!(q.is_goal(0, 1) && q.is_blocked(2, 3) && !q.is_blocked(0, 0));
    assert!(q.values.iter().any(|&v| v > 0.0));
}

#[test]
fn each_failed_check_has_its_own_error() {
    let (_, bytes) = cached();
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, b: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, b).unwrap();
        path
    };
    let e = load(&dir.path().join("missing.policy"), None).unwrap_err();
    assert!(matches!(e, PolicyError::Io { action: "read", .. }), "{e}");

    let e = load(&write("other", &bytes[..]), Some(&[8u8; 32])).unwrap_err();
    assert!(matches!(e, PolicyError::DigestMismatch { .. }), "{e}");
    assert!(e.to_string().contains(&"07".repeat(32)), "{e}");

    let e = load(&write("trunc", &bytes[..bytes.len() - 1]), None).unwrap_err();
    assert!(
        matches!(e, PolicyError::Truncated { expected, found } if expected == found + 1),
        "{e}"
    );
    let e = load(&write("short", &bytes[..10]), None).unwrap_err();
    assert!(matches!(e, PolicyError::Truncated { .. }), "{e}");
    let e = load(&write("empty", &[]), None).unwrap_err();
    assert!(matches!(e, PolicyError::Truncated { .. }), "{e}");

    let mut longer = bytes.clone();
    longer.push(0);
    let e = load(&write("long", &longer), None).unwrap_err();
    assert!(matches!(e, PolicyError::TrailingBytes { .. }), "{e}");

    let e = load(
        &write(
            "foreign.png",
            b"\x89PNG\r\n\x1a\n0000000000000000000000000000",
        ),
        None,
    )
    .unwrap_err();
    assert!(matches!(e, PolicyError::BadMagic), "{e}");
    let e = load(&write("foreign.txt", b"[mission]\nname = \"x\"\n"), None).unwrap_err();
    assert!(matches!(e, PolicyError::BadMagic), "{e}");

    for version in [0u8, 5] {
        let mut other = bytes.clone();
        other[8] = version;
        let e = load(&write("other-version", &other), None).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::UnsupportedVersion {
                    found,
                    oldest: 1,
                    newest: 4
                } if found == u32::from(version)
            ),
            "{e}"
        );
        assert!(e.to_string().contains("reads versions 1 to 4"), "{e}");
    }

    let mut flipped = bytes.clone();
    flipped[format::HEADER_LEN + 3] ^= 0x10;
    let e = load(&write("flip", &flipped), None).unwrap_err();
    assert!(matches!(e, PolicyError::ChecksumMismatch { .. }), "{e}");

    // A well-formed checksum over a bad action byte: the field is named.
    let mut bad = bytes[..bytes.len() - 4].to_vec();
    let last = bad.len() - 1;
    bad[last] = 5;
    let crc = crc32fast::hash(&bad);
    bad.extend_from_slice(&crc.to_le_bytes());
    let e = load(&write("bad-action", &bad), None).unwrap_err();
    assert!(
        matches!(
            e,
            PolicyError::Malformed {
                field: "actions",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        format!("policy field actions at byte {last}: expected -1, 0 or 1, found 5")
    );

    // A grid that does not match the length.
    let mut bad = bytes[..bytes.len() - 4].to_vec();
    bad[52 + 16] = 6; // x.n = 6
    let crc = crc32fast::hash(&bad);
    bad.extend_from_slice(&crc.to_le_bytes());
    let e = load(&write("bad-grid", &bad), None).unwrap_err();
    assert!(
        matches!(e, PolicyError::Malformed { field: "grid", .. }),
        "{e}"
    );
}

/// Found by the `policy` fuzz target (fuzz/regressions/policy/grid-overflow): four axis
/// counts near u32::MAX overflowed the u128 length check (`9 * states`: `attempt to multiply
/// with overflow`) before the length could refuse them.
#[test]
fn fuzz_huge_axis_counts_are_a_length_error_not_an_overflow() {
    let (_, bytes) = cached();
    let mut bad = bytes[..bytes.len() - 4].to_vec();
    for axis in 0..4 {
        let at = 52 + 20 * axis + 16;
        bad[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    }
    let crc = crc32fast::hash(&bad);
    bad.extend_from_slice(&crc.to_le_bytes());
    let e = from_bytes(&bad, None).unwrap_err();
    assert!(
        matches!(e, PolicyError::Malformed { field: "grid", .. }),
        "{e}"
    );
}

/// `bytes` (a whole file) with `at..` overwritten by `with` and the checksum made good again.
fn patched(bytes: &[u8], at: usize, with: &[u8]) -> Vec<u8> {
    let mut b = bytes[..bytes.len() - 4].to_vec();
    b[at..at + with.len()].copy_from_slice(with);
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// Found by the `policy` fuzz target (fuzz/regressions/policy/jacobi-with-blocks): the
/// Jacobi scheme with a nonzero block count, and a per-cell wind field (kind 0) with a speed
/// or direction, loaded as the policy without them and so re-encoded to other bytes. A file
/// has one encoding: both are refused, naming the field.
#[test]
fn fuzz_fields_the_format_says_are_zero_must_be_zero() {
    let (_, bytes) = cached();
    // Scheme byte at 237, blocks u32 at 238.
    let jacobi = patched(bytes, 237, &[0, 4, 0, 0, 0]);
    let e = from_bytes(&jacobi, None).unwrap_err();
    assert!(
        matches!(
            e,
            PolicyError::Malformed {
                field: "solver blocks",
                offset: 238,
                ..
            }
        ),
        "{e}"
    );
    // Jacobi with 0 blocks loads and re-encodes to itself.
    let clean = patched(bytes, 237, &[0, 0, 0, 0, 0]);
    assert_eq!(from_bytes(&clean, None).unwrap().to_bytes(), clean);
    // Wind kind byte at 220, speed f64 at 221, direction f64 at 229 (-0.0 is not 0.0 here).
    for (at, v) in [(221, 0.5f64), (229, 90.0), (229, -0.0)] {
        let mut with = vec![0u8; 17];
        with[at - 220..at - 220 + 8].copy_from_slice(&v.to_le_bytes());
        let e = from_bytes(&patched(bytes, 220, &with), None).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::Malformed {
                    field: "wind rule",
                    offset: 220,
                    ..
                }
            ),
            "{e}"
        );
    }
    let per_cell = patched(bytes, 220, &[0; 17]);
    assert_eq!(from_bytes(&per_cell, None).unwrap().to_bytes(), per_cell);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Flipping 1 to 3 random bits never panics and never loads different content.
    #[test]
    fn random_bit_flips_are_rejected(flips in prop::collection::vec((any::<prop::sample::Index>(), 0..8u8), 1..=3)) {
        let (p, bytes) = cached();
        let mut b = bytes.clone();
        for (i, bit) in &flips {
            let at = i.index(b.len());
            b[at] ^= 1 << bit;
        }
        match from_bytes(&b, None) {
            Ok(q) => prop_assert!(b == *bytes && q == *p, "corrupt file loaded"),
            Err(_) => prop_assert!(b != *bytes),
        }
    }

    /// Any prefix, and any junk, is an error and not a panic.
    #[test]
    fn prefixes_and_junk_are_rejected(cut in any::<prop::sample::Index>(), junk in prop::collection::vec(any::<u8>(), 0..400)) {
        let (_, bytes) = cached();
        let n = cut.index(bytes.len());
        prop_assert!(from_bytes(&bytes[..n], None).is_err());
        prop_assert!(from_bytes(&junk, None).is_err());
        let mut with_magic = format::MAGIC.to_vec();
        with_magic.extend_from_slice(&junk);
        prop_assert!(from_bytes(&with_magic, None).is_err());
    }
}

#[test]
fn csv_export_has_one_row_per_state_in_index_order() {
    let (p, _) = cached();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.csv");
    export_csv_file(p, &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("ix,iy,ipsi,irate,value,action"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), p.grid().len());
    for (s, row) in rows.iter().enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        let c: Vec<usize> = f[..4].iter().map(|x| x.parse().unwrap()).collect();
        assert_eq!(p.grid().index([c[0], c[1], c[2], c[3]]), s);
        assert_eq!(f[4].parse::<f64>().unwrap(), p.values[s]);
        assert_eq!(f[5].parse::<i8>().unwrap(), p.actions[s]);
        if (c[0], c[1]) == (0, 1) {
            assert_eq!((f[4], f[5]), ("0", "0"));
        }
    }
}

#[test]
fn info_reports_grid_parameters_convergence_digest_and_starts() {
    let (p, _) = cached();
    let probes = [
        Probe {
            name: "I".into(),
            x: 45.0,
            y: 5.0,
            heading_deg: 180.0,
            rate_deg_s: 0.0,
        },
        Probe {
            name: "far".into(),
            x: 500.0,
            y: 0.0,
            heading_deg: 0.0,
            rate_deg_s: 0.0,
        },
    ];
    let s = info(p, &probes);
    assert!(s.contains(&"07".repeat(32)), "{s}");
    assert!(s.contains("360 (5 x 4 x 6 x 3)"), "{s}");
    assert!(s.contains(&format!("{} sweeps", p.meta.sweeps)), "{s}");
    assert!(s.contains("terrain 0.4 m/s towards 0 deg"), "{s}");
    assert!(s.contains("psi wraps"), "{s}");
    let c = p.grid().locate(45.0, 5.0, 180.0, 0.0).unwrap();
    assert!(
        s.contains(&format!(
            "V = {:.6}, action {}",
            p.value(c),
            action_name(p.action(c))
        )),
        "{s}"
    );
    assert!(s.contains("far") && s.contains("outside the grid"), "{s}");
    // Sanity: the default solver was used.
    assert_eq!(p.meta.solver.scheme, Scheme::default());
}

/// `bytes` (a whole current-version file of a horizontal-wind `f64`, alternating-order
/// policy) as an older `version` wrote it: the version field, no solver values and order
/// bytes (version 3), nor vertical-wind byte (version 2), nor steepness block (version 1), the
/// length and checksum made good.
fn as_version(bytes: &[u8], version: u32) -> Vec<u8> {
    let body = &bytes[..bytes.len() - 4];
    assert_eq!(body[format::HEADER_LEN_V2], 0, "a horizontal wind");
    assert_eq!(
        body[format::HEADER_LEN_V3..format::HEADER_LEN],
        [0, 0],
        "f64, alternating"
    );
    let header = match version {
        1 => format::HEADER_LEN_V1,
        2 => format::HEADER_LEN_V2,
        _ => format::HEADER_LEN_V3,
    };
    let mut b = body[..header].to_vec();
    b.extend_from_slice(&body[format::HEADER_LEN..]);
    b[8..12].copy_from_slice(&version.to_le_bytes());
    let len = (b.len() + 4) as u64;
    b[12..20].copy_from_slice(&len.to_le_bytes());
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn steep_rule_and_climb_rate_round_trip() {
    let (p, _) = cached();
    for (rule, climb) in [
        (SteepRule::Climb, 0.31),
        (SteepRule::Both, 0.125),
        (SteepRule::Paper, 0.4),
    ] {
        let mut q = p.clone();
        q.meta.rewards.steep_rule = rule;
        q.meta.vehicle.climb_mps = climb;
        let bytes = q.to_bytes();
        assert_eq!(bytes.len(), format::file_len(20, 360, false));
        let back = from_bytes(&bytes, None).unwrap();
        assert_eq!(back, q);
        assert_eq!(back.meta.rewards.steep_rule, rule);
        assert_eq!(back.meta.vehicle.climb_mps, climb);
    }
    // Steepness block at 274: climb_mps f64, steep_rule u8.
    let e = from_bytes(&patched(&p.to_bytes(), 282, &[3]), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "policy field rewards.steep_rule at byte 282: expected 0 (paper), 1 (climb) or 2 \
         (both), found 3"
    );
    for bad in [0.0f64, -0.25] {
        let e = from_bytes(&patched(&p.to_bytes(), 274, &bad.to_le_bytes()), None).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::Malformed {
                    field: "vehicle.climb_mps",
                    offset: 274,
                    ..
                }
            ),
            "{e}"
        );
    }
}

/// A version-1 file (before the climb check) loads with the rule it was planned with (the
/// paper's) and the default climb rate, says it is version 1, and is written back as the
/// current version with the same content.
#[test]
fn version_1_files_load_with_the_paper_rule_and_the_default_climb() {
    let (p, bytes) = cached();
    let v1 = as_version(bytes, 1);
    assert_eq!(v1.len(), bytes.len() - 12);
    let q = from_bytes(&v1, Some(&[7u8; 32])).unwrap();
    assert_eq!(q.meta.format_version, 1);
    assert_eq!(q.meta.rewards.steep_rule, SteepRule::Paper);
    assert_eq!(q.meta.vehicle.climb_mps, Vehicle::DEFAULT_CLIMB_MPS);
    assert_eq!((&q.values, &q.actions), (&p.values, &p.actions));
    let mut current = q.clone();
    current.meta.format_version = format::VERSION;
    assert_eq!(&current, p);
    assert_eq!(q.to_bytes(), *bytes, "written back as the current version");
    let s = info(&q, &[]);
    assert!(
        s.contains("format version   1 (older than this build's 4: planned with steep rule paper"),
        "{s}"
    );
    // A version-1 file's length is that of version 1: the current layout's is refused.
    let mut wrong = bytes.clone();
    wrong[8] = 1;
    let n = wrong.len();
    let crc = crc32fast::hash(&wrong[..n - 4]);
    wrong[n - 4..].copy_from_slice(&crc.to_le_bytes());
    let e = from_bytes(&wrong, None).unwrap_err();
    assert!(
        matches!(e, PolicyError::Malformed { field: "grid", .. }),
        "{e}"
    );
}

/// A policy the version-1 writer made (`src/policy/fixtures/v1-small.policy`, planned from
/// `v1-small.toml` by the build before the climb check): it loads against the mission's digest
/// today (a paper-rule mission keeps its digest), and its plan is the one this build makes.
#[test]
fn a_policy_written_by_version_1_loads_and_matches_todays_plan() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/policy/fixtures");
    let m = crate::mission::load(&dir.join("v1-small.toml")).unwrap();
    let old = load(&dir.join("v1-small.policy"), Some(&m.canonical_digest())).unwrap();
    assert_eq!(old.meta.format_version, 1);
    assert_eq!(old.meta.rewards, m.rewards);
    assert_eq!(old.meta.vehicle, m.vehicle);
    let tables = crate::mdp::MissionTables::new(&m, None).unwrap();
    let p = Problem::from_mission(&m, &tables).unwrap();
    let sol = solve(&Model::build(&p), SolverSettings::new(m.rewards.epsilon));
    assert_eq!(old.actions, sol.actions);
    assert_eq!(old.values, sol.values);
}

#[test]
fn the_daemons_start_up_files_refuse_a_fifo_a_device_and_an_oversized_policy() {
    use crate::bounded_file::testing::{fifo, within_deadline};
    let dir = tempfile::tempdir().unwrap();
    let f = fifo(dir.path(), "p.policy");
    let (pf, cf, mf) = (f.clone(), f.clone(), f);
    let e = within_deadline(move || load(&pf, None).unwrap_err().to_string())
        .expect("loading a FIFO policy blocked");
    assert!(e.contains("p.policy"), "{e}");
    let e = within_deadline(move || {
        crate::daemon::config::read_file(&cf)
            .unwrap_err()
            .to_string()
    })
    .expect("reading a FIFO config blocked");
    assert!(e.contains("is a FIFO, expected a regular file"), "{e}");
    let e = within_deadline(move || crate::mission::load(&mf).unwrap_err().to_string())
        .expect("reading a FIFO mission blocked");
    assert!(e.contains("is a FIFO, expected a regular file"), "{e}");
    let e = within_deadline(|| {
        let e = load(Path::new("/dev/zero"), None).unwrap_err();
        format!("{e}: {}", std::error::Error::source(&e).unwrap())
    })
    .expect("loading /dev/zero did not stop");
    assert!(e.contains("/dev/zero: is a device"), "{e}");
    // A policy file over half the memory budget is refused by its size, before it is read.
    let p = dir.path().join("big.policy");
    let bytes = small_policy().to_bytes();
    std::fs::write(&p, &bytes).unwrap();
    let n = bytes.len() as u64;
    assert_eq!(load_within(&p, None, 2 * n).unwrap(), small_policy());
    let e = load_within(&p, None, 2 * n - 2).unwrap_err();
    assert!(
        matches!(e, PolicyError::TooLarge { bytes, .. } if bytes == n),
        "{e}"
    );
}
