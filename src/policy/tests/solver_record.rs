//! Version 4's solver record: the number type of the values and the sweep order, written,
//! read back exactly, named by `policy info`, refused by field when malformed; version 3 read
//! as `f64` values in the alternating order, the only ones then.

use super::super::*;
use super::{as_version, cached, patched};
use crate::mdp::solve::{SweepOrder, Values};

/// A version-3 file (before the solver recorded its values and order) loads as `f64` values
/// in the alternating order and says so; written back as the current version with the same
/// content.
#[test]
fn version_3_files_load_as_f64_values_in_the_alternating_order() {
    let (p, bytes) = cached();
    let v3 = as_version(bytes, 3);
    assert_eq!(v3.len(), bytes.len() - 2);
    let q = from_bytes(&v3, Some(&[7u8; 32])).unwrap();
    assert_eq!(q.meta.format_version, 3);
    assert_eq!(q.meta.solver.values, Values::F64);
    assert_eq!(q.meta.solver.order, SweepOrder::Alternating);
    let mut current = q.clone();
    current.meta.format_version = format::VERSION;
    assert_eq!(&current, p);
    assert_eq!(q.to_bytes(), *bytes, "written back as the current version");
    let s = info(&q, &[]);
    assert!(
        s.contains(
            "format version   3 (older than this build's 4: values f64 in the alternating sweep \
             order, as planned)"
        ),
        "{s}"
    );
}

/// The solver's values and order round-trip, the file's bytes tell them apart, `policy info`
/// names them, and a byte that is neither is refused naming its field.
#[test]
fn solver_values_and_sweep_order_round_trip_and_are_named() {
    let (p, bytes) = cached();
    assert!(info(p, &[]).contains("values f64, sweep order alternating"));
    for (values, order) in [
        (Values::F32, SweepOrder::Alternating),
        (Values::F64, SweepOrder::FromGoal),
        (Values::F32, SweepOrder::FromGoal),
    ] {
        let mut q = p.clone();
        q.meta.solver.values = values;
        q.meta.solver.order = order;
        let encoded = q.to_bytes();
        assert_ne!(&encoded, bytes, "the file tells {values}, {order} apart");
        let back = from_bytes(&encoded, None).unwrap();
        assert_eq!(back, q);
        let s = info(&back, &[]);
        assert!(
            s.contains(&format!("values {values}, sweep order {order}")),
            "{s}"
        );
    }
    let e = from_bytes(&patched(bytes, 284, &[2]), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "policy field solver values at byte 284: expected 0 (f64) or 1 (f32), found 2"
    );
    let e = from_bytes(&patched(bytes, 285, &[7]), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "policy field sweep order at byte 285: expected 0 (alternating) or 1 (from the goal), \
         found 7"
    );
}
