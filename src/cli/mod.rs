//! The library side of the `leeway` subcommands, each returning a typed result or error, so
//! that `main.rs` is mostly argument parsing and printing. Some take loaded data; others load,
//! plan, write or fly themselves (`eval`, `fly`, `demo`); planning itself is
//! [`crate::planning`].
//! - [`policy`]: `leeway policy info` and `leeway policy export --csv`.
//! - [`gcs_map`]: `leeway policy map`: the JSON a ground-station map reads.
//! - [`inspect`]: `leeway mdp inspect`: one (state, action) in full.
//! - [`check`]: `leeway check`: the one-screen mission summary.
//! - [`heights`]: `leeway check --heights`: the terrain's heights at given points.
//! - [`eval`]: `leeway eval`: the paper's experiment (plan, fly the matrix, table, figures).
//! - [`plot_policy`]: `leeway plot policy`: one (ψ, ψ̇) slice of a policy.
//! - [`plot_track`]: `leeway plot track`: a flown track from a CSV over the mission.
//! - [`export`]: `leeway export`: mission, wind, actions and a flown track as GeoJSON
//!   (built by the pure [`geojson`]).
//! - [`identify`]: `leeway identify`: the yaw-rate loop fitted from tlogs.
//! - [`fly`]: `leeway fly`: loading, links and the daemon's run, for the binary.
//! - [`demo`]: `leeway demo`'s flight, over the [`crate::harness`].

pub mod check;
pub mod demo;
pub mod eval;
pub mod export;
pub mod fly;
pub mod gcs_map;
pub mod geojson;
pub mod heights;
pub mod identify;
pub mod inspect;
pub mod plot_policy;
pub mod plot_track;
pub mod policy;
