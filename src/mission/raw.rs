//! The mission file as written: plain serde structs that mirror the TOML, every table with
//! `deny_unknown_fields` so a misspelt key is an error, and read through
//! [`crate::table_only`] so that a table is a table, never an array of its values. Nothing here is checked beyond types;
//! [`super::check`] turns a [`RawMission`] into a validated [`super::Mission`].
//!
//! Tables that come in kinds (terrain, obstacles) are flat structs with a `kind` string and
//! optional fields, rather than serde-tagged enums, so that toml keeps line/column spans for
//! every key and the checker can say "`radius` is only for circles".

use crate::table_only::{option_table, option_tables, table, tables};
use serde::Deserialize;

/// The whole file. See `mission/README.md` for every key with units and defaults.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a mission table")]
pub struct RawMission {
    pub name: Option<String>,
    #[serde(default, deserialize_with = "option_table")]
    pub site: Option<RawSite>,
    #[serde(deserialize_with = "table")]
    pub grid: RawGrid,
    #[serde(deserialize_with = "table")]
    pub vehicle: RawVehicle,
    #[serde(deserialize_with = "table")]
    pub terrain: RawTerrain,
    #[serde(deserialize_with = "table")]
    pub wind: RawWind,
    #[serde(deserialize_with = "table")]
    pub destination: RawPoint,
    #[serde(default, deserialize_with = "tables")]
    pub starts: Vec<RawStart>,
    #[serde(default, deserialize_with = "tables")]
    pub obstacles: Vec<RawObstacle>,
    #[serde(default, deserialize_with = "table")]
    pub rewards: RawRewards,
    #[serde(default, deserialize_with = "table")]
    pub solver: RawSolver,
}

/// `[grid]`: the four axes.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGrid {
    #[serde(deserialize_with = "table")]
    pub x: RawAxis,
    #[serde(deserialize_with = "table")]
    pub y: RawAxis,
    #[serde(deserialize_with = "table")]
    pub psi: RawAxis,
    #[serde(deserialize_with = "table")]
    pub rate: RawAxis,
}

/// One axis `[lo, hi)` in `n` cells. `n` is read signed so that `n = 0` or `n = -3` reaches
/// the checker's message instead of a type error.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAxis {
    pub lo: f64,
    pub hi: f64,
    pub n: i64,
}

/// `[vehicle]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVehicle {
    pub alpha_deg_s2: f64,
    pub a_h: f64,
    pub period_s: f64,
    pub v_x0: f64,
    pub cruise_agl: f64,
    pub climb_mps: Option<f64>,
    /// The yaw-rate lag of the displacement model, seconds (absent: the paper's eqs. 6-10).
    pub yaw_lag_s: Option<f64>,
    /// The sway of the displacement model, m/s per deg/s of yaw rate (absent: none).
    pub sway_per_yaw_rate: Option<f64>,
    /// A vehicle file (`leeway identify -o`) whose keys replace these
    /// ([`super::vehicle_file`]), relative to the mission's directory.
    pub include: Option<String>,
}

/// `[terrain]`: `kind = "analytic"` (plane + hills) or `kind = "raster"` (ESRI ASCII grid).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTerrain {
    pub kind: String,
    // analytic
    pub base: Option<f64>,
    pub slope_x: Option<f64>,
    pub slope_y: Option<f64>,
    pub x0: Option<f64>,
    pub y0: Option<f64>,
    #[serde(default, deserialize_with = "option_tables")]
    pub hills: Option<Vec<RawHill>>,
    // raster
    pub file: Option<String>,
    pub origin_north: Option<f64>,
    pub origin_east: Option<f64>,
}

/// `[[terrain.hills]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHill {
    #[serde(default)]
    pub name: String,
    pub x: f64,
    pub y: f64,
    pub radius: f64,
    pub height: f64,
}

/// `[wind]`: the planning wind designation.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWind {
    pub rule: String,
    pub speed: f64,
    #[serde(default)]
    pub towards_deg: f64,
    /// Roughness length of the ground for the `flow` rule's log profile, metres.
    pub roughness_m: Option<f64>,
    /// Height above ground at which the `flow` rule's free stream has its speed, metres.
    pub reference_agl: Option<f64>,
    /// The ground the `flow` rule's profile height is counted from: "local" or "inflow".
    pub profile_datum: Option<String>,
    /// The wind field file of `rule = "field"`, relative to the mission file.
    pub file: Option<String>,
}

/// `[site]`: the WGS84 anchor of the local frame, and the terrain's height datum.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSite {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub datum: Option<String>,
    pub frame: Option<String>,
}

/// `[destination]`: local `x`, `y`, or `lat_deg`, `lon_deg` on a mission with a site.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPoint {
    pub x: Option<f64>,
    pub y: Option<f64>,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
}

/// `[[starts]]`: a name, a heading, and the point as in [`RawPoint`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStart {
    pub name: String,
    pub x: Option<f64>,
    pub y: Option<f64>,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
    pub heading_deg: f64,
}

impl RawStart {
    /// The point part of the start.
    pub fn point(&self) -> RawPoint {
        RawPoint {
            x: self.x,
            y: self.y,
            lat_deg: self.lat_deg,
            lon_deg: self.lon_deg,
        }
    }
}

/// `[[obstacles]]`: `kind = "circle"` (x, y, radius) or `kind = "polygon"` (vertices).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawObstacle {
    pub kind: String,
    pub x: Option<f64>,
    pub y: Option<f64>,
    pub radius: Option<f64>,
    pub vertices: Option<Vec<[f64; 2]>>,
}

/// `[rewards]`; every key optional, defaults per spec.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRewards {
    pub goal: Option<f64>,
    pub out: Option<f64>,
    pub obstacle: Option<f64>,
    pub steep: Option<f64>,
    /// Read as text so that a misspelt rule reaches the checker's message with its line.
    pub steep_rule: Option<String>,
}

/// `[solver]`: value-iteration discount and stop threshold; defaults per spec.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSolver {
    pub gamma: Option<f64>,
    pub epsilon: Option<f64>,
}

// What an error says was expected where a table is not a table ([`crate::table_only`]).
crate::impl_table! {
    RawGrid => "a table with axes x, y, psi and rate",
    RawAxis => "an axis table { lo, hi, n }",
    RawVehicle => "a table with alpha_deg_s2, a_h, period_s, v_x0, cruise_agl and climb_mps",
    RawTerrain => "a terrain table with kind = \"analytic\" or \"raster\"",
    RawHill => "a hill table { x, y, radius, height }",
    RawWind => "a wind table { rule, speed, towards_deg, roughness_m, reference_agl, profile_datum }",
    RawSite => "a site table { lat_deg, lon_deg, datum, frame }",
    RawPoint => "a point table { x, y } or { lat_deg, lon_deg }",
    RawStart => "a start table { name, x, y, heading_deg } or { name, lat_deg, lon_deg, heading_deg }",
    RawObstacle => "an obstacle table with kind = \"circle\" or \"polygon\"",
    RawRewards => "a rewards table",
    RawSolver => "a solver table { gamma, epsilon }",
}
