//! Version 3's vertical wind: written only for a wind that has one, read back exactly, refused
//! by field when malformed; version 2 read as a horizontal wind, saying so for a flow policy.

use super::super::*;
use super::{as_version, cached, patched};
use crate::wind::WindRule;

/// The small policy with a vertical wind: air sinking in the first cells, rising in the last.
fn with_vertical() -> Policy {
    let (p, _) = cached();
    let mut q = p.clone();
    q.meta.wind_rule = Some(WindRule::Flow {
        speed: 0.4,
        towards_deg: 0.0,
    });
    q.vertical = (0..20).map(|i| 0.01 * f64::from(i) - 0.1).collect();
    q
}

#[test]
fn a_vertical_wind_round_trips_in_its_own_section() {
    let q = with_vertical();
    let bytes = q.to_bytes();
    assert_eq!(bytes.len(), format::file_len(20, 360, true));
    assert_eq!(bytes[format::HEADER_LEN_V2], 1);
    let back = from_bytes(&bytes, None).unwrap();
    assert_eq!(back, q);
    assert_eq!(back.vertical[0], -0.1);
    assert!(!back.lost_its_vertical_wind());
    let s = info(&back, &[]);
    assert!(
        s.contains("vertical wind    w from -0.100 to 0.090 m/s; the air sinks in 10 cells"),
        "{s}"
    );
    // A horizontal wind has the byte 0 and no section.
    let (_, horizontal) = cached();
    assert_eq!(horizontal[format::HEADER_LEN_V2], 0);
    assert_eq!(horizontal.len(), bytes.len() - 8 * 20);
    assert!(!info(&from_bytes(horizontal, None).unwrap(), &[]).contains("vertical wind"));
}

#[test]
fn a_malformed_vertical_wind_is_refused_naming_it() {
    let (_, horizontal) = cached();
    let e = from_bytes(&patched(horizontal, 283, &[2]), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "policy field vertical wind at byte 283: expected 0 (none) or 1 (a w section follows), \
         found 2"
    );
    // The byte says a section follows that is not there: the length is wrong for the grid.
    let e = from_bytes(&patched(horizontal, 283, &[1]), None).unwrap_err();
    assert!(
        matches!(e, PolicyError::Malformed { field: "grid", .. }),
        "{e}"
    );
    // A non-finite w, named with its byte.
    let bytes = with_vertical().to_bytes();
    let at = format::HEADER_LEN + 16 * 20 + 8 * 3;
    let e = from_bytes(&patched(&bytes, at, &f64::NAN.to_le_bytes()), None).unwrap_err();
    assert!(
        matches!(e, PolicyError::Malformed { field: "vertical wind w", offset, .. } if offset == at),
        "{e}"
    );
}

/// A version-2 file loads as the horizontal wind it holds and is written back as the current
/// with the same content; a version-2 flow policy says it lost its vertical wind.
#[test]
fn version_2_files_load_as_a_horizontal_wind() {
    let (p, bytes) = cached();
    let v2 = as_version(bytes, 2);
    assert_eq!(v2.len(), bytes.len() - 3);
    let q = from_bytes(&v2, Some(&[7u8; 32])).unwrap();
    assert_eq!(q.meta.format_version, 2);
    assert!(q.vertical.is_empty() && !q.lost_its_vertical_wind());
    let mut current = q.clone();
    current.meta.format_version = format::VERSION;
    assert_eq!(&current, p);
    assert_eq!(q.to_bytes(), *bytes, "written back as the current version");
    assert!(info(&q, &[])
        .contains("format version   2 (older than this build's 4: a horizontal wind, as planned)"));
    // The wind rule's kind byte at 220: 3 is flow.
    let flow = from_bytes(&patched(&v2, 220, &[3]), None).unwrap();
    assert!(flow.vertical.is_empty() && flow.lost_its_vertical_wind());
    let s = info(&flow, &[]);
    assert!(
        s.contains(
            "format version   2 (older than this build's 4: a flow wind planned with a vertical \
             wind the file does not hold; flown with w = 0: re-plan to carry it)"
        ),
        "{s}"
    );
    // A version-2 file's length is that of version 2: the current layout's is refused.
    let wrong = patched(bytes, 8, &2u32.to_le_bytes());
    let e = from_bytes(&wrong, None).unwrap_err();
    assert!(
        matches!(e, PolicyError::Malformed { field: "grid", .. }),
        "{e}"
    );
}
