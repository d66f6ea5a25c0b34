//! leeway: MDP-based guidance for an under-actuated blimp flying low over hills in wind.
//!
//! # Layout
//! - [`mission`]: mission files, raw TOML → validated [`mission::Mission`].
//! - [`terrain`]: height maps `Zg(x, y)`: analytic hills and ESRI ASCII rasters.
//! - [`wind`]: the designated planning wind (paper section IV).
//! - [`plot`]: figures (PNG/SVG): designated wind, policy slices, tracks over the terrain.
//! - [`mdp`]: PURE: grid, displacement (eqs. 6-10), transitions (eq. 11), rewards (eqs. 12-13),
//!   value iteration.
//! - [`pilot`]: PURE: the onboard decision (eqs. 15-19) and setpoints during an action (eq. 6).

pub mod mdp;
pub mod mission;
pub mod pilot;
pub mod plot;
pub mod terrain;
pub mod wind;
