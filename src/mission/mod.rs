//! Mission files: raw TOML structs ([`raw`]) checked into a validated [`Mission`]
//! ([`check`]), the raw → checked pattern of ripgrep's flags. Every error ([`MissionError`])
//! names the file, the key and what was expected. `mission/README.md` documents every key.

pub mod check;
pub mod digest;
pub mod error;
pub mod obstacle;
pub mod raw;
pub mod site;

pub use error::{Location, MissionError};
pub use site::Site;

use crate::grid::Grid;
use crate::terrain::Terrain;
use crate::wind::{designate, CellWind, WindRule};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Reads and validates a mission file.
pub fn load(path: &Path) -> Result<Mission, MissionError> {
    let text = std::fs::read_to_string(path).map_err(|source| MissionError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// Parses and validates the text of a mission file. `origin` is the file's path: it names
/// the file in messages and anchors a relative `terrain.file`.
pub fn parse(text: &str, origin: &Path) -> Result<Mission, MissionError> {
    let raw: raw::RawMission = toml::from_str(text).map_err(|e| MissionError::Toml {
        path: origin.to_path_buf(),
        location: e.span().map(|s| Location::of_offset(text, s.start)),
        message: e.message().trim_end().to_string(),
    })?;
    check::check(raw, text, origin)
}

/// The vehicle's planning parameters (paper section III and V-A).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vehicle {
    /// Yaw acceleration α of an action, degrees per second squared (eq. 6).
    pub alpha_deg_s2: f64,
    /// Maximum heave acceleration a_h, m/s² (eq. 13).
    pub a_h: f64,
    /// Decision period T, seconds.
    pub period_s: f64,
    /// Air-relative surge speed v_x0, m/s.
    pub v_x0: f64,
    /// Cruise height above ground, metres.
    pub cruise_agl: f64,
}

/// Reward values, discount and stop threshold (spec "Rewards" and "Value iteration").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rewards {
    pub goal: f64,
    pub out: f64,
    pub obstacle: f64,
    pub steep: f64,
    pub gamma: f64,
    pub epsilon: f64,
}

impl Default for Rewards {
    fn default() -> Self {
        Rewards {
            goal: 1.0,
            out: -1.0,
            obstacle: -1.0,
            steep: -1.0,
            gamma: 0.95,
            epsilon: 1e-6,
        }
    }
}

/// A named start point with its initial heading (for simulation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Start {
    pub name: String,
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
}

/// An obstacle in the x-y plane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Obstacle {
    Circle {
        x: f64,
        y: f64,
        radius: f64,
    },
    /// A simple polygon, vertices in order (either orientation), at least three.
    Polygon {
        vertices: Vec<[f64; 2]>,
    },
}

/// A validated mission: everything the planner, the pilot and the SITL need.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// The mission's name (file stem unless the file sets `name`).
    pub name: String,
    /// Where the local frame lies on the Earth (`[site]`); `None`: a local frame that nothing
    /// ties to the Earth (the flight controller's local frame is then taken as the mission's).
    pub site: Option<Site>,
    pub grid: Grid,
    pub vehicle: Vehicle,
    pub terrain: Terrain,
    /// The wind designation used for planning (may be overridden with `--wind`).
    pub wind: WindRule,
    pub destination: [f64; 2],
    pub starts: Vec<Start>,
    pub obstacles: Vec<Obstacle>,
    pub rewards: Rewards,
}

impl Mission {
    /// SHA-256 of the plan-relevant content (see [`digest`] for the exact encoding): excludes
    /// the wind rule, the name and the starts; includes the terrain's values.
    pub fn canonical_digest(&self) -> [u8; 32] {
        digest::canonical_digest(self)
    }

    /// The start point with this name.
    pub fn start(&self, name: &str) -> Option<&Start> {
        self.starts.iter().find(|s| s.name == name)
    }

    /// The x-y cell `(ix, iy)` holding the destination (validated to be inside the area).
    pub fn goal_cell(&self) -> (usize, usize) {
        (
            self.grid.x.clamped_index(self.destination[0]),
            self.grid.y.clamped_index(self.destination[1]),
        )
    }

    /// Per x-y cell (layout `Grid::xy_index`), whether the cell's rectangle overlaps an
    /// obstacle with positive area (spec "Rewards"; see [`obstacle`] for the reading of
    /// "intersects").
    pub fn obstacle_cells(&self) -> Vec<bool> {
        let g = &self.grid;
        let mut cells = vec![false; g.xy_len()];
        for ix in 0..g.x.n {
            let x0 = g.x.cell_lo(ix);
            let x1 = x0 + g.x.width();
            for iy in 0..g.y.n {
                let y0 = g.y.cell_lo(iy);
                let y1 = y0 + g.y.width();
                cells[g.xy_index(ix, iy)] = self
                    .obstacles
                    .iter()
                    .any(|o| o.overlaps_rect(x0, x1, y0, y1));
            }
        }
        cells
    }

    /// The designated wind of `rule` (the mission's own rule when `None`) over this mission's
    /// grid and terrain.
    pub fn designated_wind(&self, rule: Option<&WindRule>) -> CellWind {
        designate(rule.unwrap_or(&self.wind), &self.grid, &self.terrain)
    }
}

#[cfg(test)]
mod tests;
