//! The solver flags the planner's measurement examples share: `--f32` (values stored as f32)
//! and `--sweep ORDER` (the Gauss-Seidel visiting order), read from the command line.

use leeway::mdp::solve::{SweepOrder, Values};

/// The values' number type and the sweep order `args` ask for (f64 and alternating unless
/// told). A bad order is a usage error of a measurement program: it stops with the flag named.
pub fn solver_flags(args: &[String]) -> (Values, SweepOrder) {
    let values = if args.iter().any(|a| a == "--f32") {
        Values::F32
    } else {
        Values::F64
    };
    let order = args
        .iter()
        .position(|a| a == "--sweep")
        .and_then(|i| args.get(i + 1))
        .map_or(SweepOrder::Alternating, |o| {
            o.parse().expect("--sweep ORDER")
        });
    (values, order)
}
