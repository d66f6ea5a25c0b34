//! A validated [`Mission`] and the parts only it holds (starts, the flow wind's ground):
//! what the planner, the pilot and the SITL read once the checks ([`super::check`]) have
//! passed. Its own file so that the checks, the budget, the digest and the vehicle file all
//! stand on it without reaching into the loader.

use super::{Obstacle, Rewards, Site, Vehicle};
use crate::grid::Grid;
use crate::terrain::Terrain;
use crate::wind::gridded::PlanningWind;
use crate::wind::{designate, CellWind, FlowError, FlowSettings, WindRule};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A named start point with its initial heading (for simulation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Start {
    pub name: String,
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
}

/// The ground under the flow wind (`[wind]` keys, read by the `flow` rule only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowGround {
    /// Roughness length `z0` of the log profile, metres (default
    /// [`crate::wind::flow::DEFAULT_ROUGHNESS_M`], grass).
    pub roughness_m: f64,
    /// Height above ground of the free stream's speed, metres; `None`: the cruise height.
    pub reference_agl: Option<f64>,
    /// The ground the profile's height is counted from (default the local ground).
    pub profile_datum: crate::wind::flow::ProfileDatum,
}

impl Default for FlowGround {
    /// What a mission without the keys gets: grass, the free stream's speed at cruise height.
    fn default() -> Self {
        FlowGround {
            roughness_m: crate::wind::flow::DEFAULT_ROUGHNESS_M,
            reference_agl: None,
            profile_datum: crate::wind::flow::ProfileDatum::Local,
        }
    }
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
    /// The wind designation used for planning (may be overridden with `--wind`). With a
    /// [`wind_field`](Self::wind_field) it is the field's free stream as a uniform rule: what
    /// reads a free stream of the plan (the wind pin's start values, the wind learning).
    pub wind: WindRule,
    /// `[wind] rule = "field"`: the wind field file planned with (resolved against the
    /// mission file's directory), the mission's own planning wind in place of `wind`.
    pub wind_field: Option<PathBuf>,
    /// The ground under the `flow` rule's wind (`[wind] roughness_m`, `reference_agl`).
    pub flow_ground: FlowGround,
    pub destination: [f64; 2],
    pub starts: Vec<Start>,
    pub obstacles: Vec<Obstacle>,
    pub rewards: Rewards,
}

impl Mission {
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

    /// The mission's own planning wind: its field file when it has one, else its rule.
    pub fn planning_wind(&self) -> PlanningWind {
        match &self.wind_field {
            Some(file) => PlanningWind::Field(file.clone()),
            None => PlanningWind::Rule(self.wind),
        }
    }

    /// The designated wind of `rule` (the mission's own rule when `None`) over this mission's
    /// grid and terrain. Only the `flow` rule can fail (a mesh too large, a solve that does
    /// not converge).
    pub fn designated_wind(&self, rule: Option<&WindRule>) -> Result<CellWind, FlowError> {
        designate(
            rule.unwrap_or(&self.wind),
            &self.grid,
            &self.terrain,
            &self.flow_settings(),
        )
    }

    /// What the `flow` rule reads of this mission: the ground's roughness, the reference
    /// height of the free stream (the cruise height unless set) and the cruise height.
    pub fn flow_settings(&self) -> FlowSettings {
        FlowSettings {
            roughness_m: self.flow_ground.roughness_m,
            reference_agl: self
                .flow_ground
                .reference_agl
                .unwrap_or(self.vehicle.cruise_agl),
            cruise_agl: self.vehicle.cruise_agl,
            profile_datum: self.flow_ground.profile_datum,
        }
    }
}
