//! leeway: MDP-based guidance for an under-actuated blimp flying low over hills in wind.
//!
//! # Layout
//! - [`grid`]: PURE: the planning grid's axes, cells and state index (below everything that
//!   uses them: missions, wind, the MDP, policies, plots).
//! - [`mission`]: mission files, raw TOML → validated [`mission::Mission`].
//! - [`terrain`]: height maps `Zg(x, y)`: analytic hills, ESRI ASCII and GeoTIFF rasters.
//! - [`wind`]: the designated planning wind (paper section IV).
//! - [`plot`]: figures (PNG/SVG): designated wind, policy slices, tracks over the terrain.
//! - [`link`]: the MAVLink layer (addresses, multi-peer UDP, signing, setpoint contract, tlog).
//! - [`mdp`]: PURE: grid, displacement (eqs. 6-10), transitions (eq. 11), rewards (eqs. 12-13),
//!   value iteration.
//! - [`policy`]: the policy file (versioned, checksummed), its loader, `info` and CSV export.
//! - [`planning`]: a mission planned into a policy file (tables, model, value iteration with
//!   progress, the write) and its cost checked first; `leeway plan`, the demo, the
//!   evaluation and the daemon call it.
//! - [`replan`]: PURE core of replanning in flight (a new destination or free stream → a new
//!   policy) and the worker thread that runs it off the daemon's control loop.
//! - [`pilot`]: PURE: the one flight logic: the onboard decision (eqs. 15-19), setpoints during
//!   an action (eq. 6) and the guidance state machine on the vehicle clock (phases, failsafe,
//!   takeovers) that the daemon and the in-process evaluation flight both run.
//! - [`fc`]: PURE: flight-controller profiles: how the pilot's setpoints reach a flight
//!   controller (`leeway`, `ardupilot-blimp`), its modes, stick maps, height loop, PWM, the
//!   stick watch and the checks of its parameters; the daemon, the SITL and the eval use it.
//! - [`daemon`]: `leeway fly`: the pilot's guidance over MAVLink: ground-station routing,
//!   parameters, config (pure) and the tokio tasks around them.
//! - [`harness`]: one flight of the whole stack on one machine (the `leeway-sitl` child, the
//!   daemon in process, a ground station watching): `leeway demo` and `leeway eval --via udp`.
//! - [`eval`]: PURE: `leeway eval`'s job contract with the SITL workers, scenario matrix, table.
//! - [`identify`]: PURE: the vehicle model fitted from logged commands and responses (a
//!   first-order lag's gain and time constant, the levels held each way), with intervals.
//! - [`signal`]: shutdown on SIGINT/SIGTERM for the long-running binaries.
//! - [`handoff`]: bounded, lossy hand-off of bytes to a writer thread (tlog, log lines): the
//!   flight path never waits on a disk or a terminal.
//! - [`atomic_file`]: write a whole file atomically (temporary file, sync, rename).
//! - [`bounded_file`]: read an operator-named input file with its size bounded (regular files
//!   only, never blocking on a FIFO).
//! - `fuzzing` (hidden): the bodies of the `fuzz/` targets, replayed on stable by
//!   `tests/fuzz_corpora.rs`.
//! - [`cli`]: the library side of the `leeway` subcommands (check, policy, inspect, plot,
//!   fly, demo, eval).

/// Serde for a settings enum through its `Display` and `FromStr`: one spelling for the flags,
/// the config file and the evaluation's job lines, and `FromStr`'s message (what was expected)
/// when a job line holds another word.
macro_rules! serde_by_name {
    ($t:ty) => {
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.collect_str(self)
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                String::deserialize(d)?
                    .parse()
                    .map_err(serde::de::Error::custom)
            }
        }
    };
}

pub mod atomic_file;
pub mod bounded_file;
pub mod cli;
pub mod daemon;
pub mod eval;
pub mod fc;
#[doc(hidden)]
pub mod fuzzing;
pub mod grid;
pub mod handoff;
pub mod harness;
pub mod identify;
pub mod link;
pub mod mdp;
pub mod mission;
pub mod pilot;
pub mod planning;
pub mod plot;
pub mod policy;
pub mod replan;
pub mod signal;
pub mod table_only;
pub mod terrain;
pub mod wind;
