//! leeway: MDP-based guidance for an under-actuated blimp flying low over hills in wind.
//!
//! # Layout
//! - [`mission`]: mission files, raw TOML → validated [`mission::Mission`].
//! - [`terrain`]: height maps `Zg(x, y)`: analytic hills and ESRI ASCII rasters.
//! - [`wind`]: the designated planning wind (paper section IV).
//! - [`link`]: the MAVLink layer (addresses, multi-peer UDP, signing, setpoint contract, tlog).
//! - [`mdp`]: PURE: grid, displacement (eqs. 6-10), transitions (eq. 11), rewards (eqs. 12-13),
//!   value iteration.

pub mod link;
pub mod mdp;
pub mod mission;
pub mod terrain;
pub mod wind;
