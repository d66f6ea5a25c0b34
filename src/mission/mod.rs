//! Mission files: raw TOML structs (`raw`) checked into a validated [`Mission`] (`check`),
//! the raw → checked pattern of ripgrep's flags. Every error names the file, the key and what
//! was expected.

use crate::mdp::grid::Grid;
use crate::terrain::Terrain;
use crate::wind::WindRule;
use serde::{Deserialize, Serialize};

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
