//! Mission files: raw TOML structs ([`raw`]) checked into a validated [`Mission`]
//! ([`check`]), the raw → checked pattern of ripgrep's flags. Every error ([`MissionError`])
//! names the file, the key and what was expected. `mission/README.md` documents every key.

pub mod budget;
pub mod check;
pub mod digest;
pub mod error;
pub mod obstacle;
pub mod raw;
pub mod site;
pub mod vehicle_file;

pub use error::{Location, MissionError};
pub use site::Site;

use crate::grid::Grid;
use crate::terrain::Terrain;
use crate::wind::gridded::PlanningWind;
use crate::wind::{designate, CellWind, FlowError, FlowSettings, WindRule};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Reads and validates a mission file (a regular file of at most
/// [`crate::bounded_file::MAX_TEXT_BYTES`]) within the default memory budget
/// ([`budget::DEFAULT_MAX_MEMORY`]).
pub fn load(path: &Path) -> Result<Mission, MissionError> {
    load_within(path, budget::DEFAULT_MAX_MEMORY)
}

/// [`load`] within a memory budget of `max_memory` bytes: a mission whose plan would need
/// more ([`budget`]) is refused before its terrain is read.
pub fn load_within(path: &Path, max_memory: u64) -> Result<Mission, MissionError> {
    parse_within(&read_text(path)?, path, max_memory)
}

/// The text of a mission or vehicle file: a regular file of at most
/// [`crate::bounded_file::MAX_TEXT_BYTES`].
pub(crate) fn read_text(path: &Path) -> Result<String, MissionError> {
    crate::bounded_file::read_text(path, crate::bounded_file::MAX_TEXT_BYTES).map_err(|e| {
        MissionError::Io {
            path: path.to_path_buf(),
            source: e.into(),
        }
    })
}

/// Parses and validates the text of a mission file within the default memory budget.
/// `origin` is the file's path: it names the file in messages and anchors a relative
/// `terrain.file`.
pub fn parse(text: &str, origin: &Path) -> Result<Mission, MissionError> {
    parse_within(text, origin, budget::DEFAULT_MAX_MEMORY)
}

/// [`parse`] within a memory budget of `max_memory` bytes.
pub fn parse_within(text: &str, origin: &Path, max_memory: u64) -> Result<Mission, MissionError> {
    let raw: raw::RawMission = toml::from_str(text).map_err(|e| MissionError::Toml {
        path: origin.to_path_buf(),
        location: e.span().map(|s| Location::of_offset(text, s.start)),
        message: e.message().trim_end().to_string(),
    })?;
    check::check(raw, text, origin, max_memory)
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
    /// The steady climb rate through the air the airship holds at cruise airspeed `v_x0` with
    /// full heave authority (a climb on flat ground in calm air), m/s: what the climb check
    /// ([`crate::mdp::climb_demand`]) holds the ground ahead against.
    pub climb_mps: f64,
    /// The yaw-rate lag of the displacement model, seconds: `None` for the paper's eqs. 6-10
    /// (the yaw rate is eq. 6's command); `Some(τ)` when the mission gives `[vehicle]
    /// yaw_lag_s` or a plan selects the identified lag (`leeway plan --vehicle F --yaw-lag`),
    /// [`crate::mdp::displacement::lagged_yaw`]. The daemon decides with the mission's, so a
    /// lagged plan flies with the lag it was planned with.
    pub yaw_lag_s: Option<f64>,
    /// The sway of the displacement model, m/s to starboard per deg/s of yaw rate: `None`
    /// for the paper's eqs. 7-8 (the airship moves along its heading); `Some(s)` when the
    /// mission gives `[vehicle] sway_per_yaw_rate` or a plan selects the identified one
    /// (`leeway plan --vehicle F --sway`), [`crate::mdp::displacement::Steps::air_advance`].
    pub sway_per_yaw_rate: Option<f64>,
}

impl Vehicle {
    /// `climb_mps` when a mission does not give it, m/s: below the 0.290 m/s that the bundled
    /// SITL airship climbs at 1 m/s airspeed (`sitl/tests/climb.rs`; 0.305 m/s from its
    /// parameter file by `leeway_sitl::dynamics::climb`), so a mission that says nothing does
    /// not count on more climb than the airship has.
    pub const DEFAULT_CLIMB_MPS: f64 = 0.25;

    /// The paper's vehicle (section V-A; spec "The paper's scenario"): α = 0.05 °/s²,
    /// a_h = 0.02 m/s², T = 20 s, v_x0 = 1 m/s, 5 m above ground, with the default climb.
    pub const PAPER: Vehicle = Vehicle {
        alpha_deg_s2: 0.05,
        a_h: 0.02,
        period_s: 20.0,
        v_x0: 1.0,
        cruise_agl: 5.0,
        climb_mps: Vehicle::DEFAULT_CLIMB_MPS,
        yaw_lag_s: None,
        sway_per_yaw_rate: None,
    };
}

/// Which test makes a transition steep (`[rewards] steep_rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SteepRule {
    /// The paper's eqs. 12-13 (spec "Rewards"): the climb angle changes by more than the heave
    /// acceleration allows over one period.
    #[default]
    Paper,
    /// The climb the ground ahead asks along the action's path is more than the vehicle's
    /// `climb_mps` ([`crate::mdp::climb_demand`]).
    Climb,
    /// Either of the two.
    Both,
}

impl SteepRule {
    /// Whether the climb check ([`crate::mdp::climb_demand`]) takes part.
    pub fn uses_climb(self) -> bool {
        self != SteepRule::Paper
    }

    /// The verdict of this rule from the verdicts of the two tests. The one place the rule
    /// combines them: value iteration and the onboard decision both ask here.
    pub fn judge(self, paper_steep: bool, climb_steep: bool) -> bool {
        match self {
            SteepRule::Paper => paper_steep,
            SteepRule::Climb => climb_steep,
            SteepRule::Both => paper_steep || climb_steep,
        }
    }
}

impl std::fmt::Display for SteepRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SteepRule::Paper => "paper",
            SteepRule::Climb => "climb",
            SteepRule::Both => "both",
        })
    }
}

impl std::str::FromStr for SteepRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(SteepRule::Paper),
            "climb" => Ok(SteepRule::Climb),
            "both" => Ok(SteepRule::Both),
            _ => Err(format!(
                "unknown steep rule {s:?}: expected \"paper\", \"climb\" or \"both\""
            )),
        }
    }
}

serde_by_name!(SteepRule);

/// Reward values, discount and stop threshold (spec "Rewards" and "Value iteration").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rewards {
    pub goal: f64,
    pub out: f64,
    pub obstacle: f64,
    pub steep: f64,
    pub gamma: f64,
    pub epsilon: f64,
    /// Which test makes a transition steep (and so earns `steep`).
    pub steep_rule: SteepRule,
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
            steep_rule: SteepRule::Paper,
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

#[cfg(test)]
pub(crate) mod tests;
