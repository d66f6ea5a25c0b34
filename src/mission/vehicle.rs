//! The vehicle's planning parameters, plain data that the planner ([`crate::mdp`]) reads and
//! the mission's checks fill. Its own file, below everything else of the mission, so that
//! the planner can stand on it while the mission's memory budget stands on the planner.

use serde::{Deserialize, Serialize};

/// The largest `vehicle.climb_mps`, m/s: more than any airship climbs, so a larger number is
/// a slip of units (cm/s, ft/min) rather than a vehicle.
pub const MAX_CLIMB_MPS: f64 = 10.0;

/// The longest `vehicle.yaw_lag_s`, seconds: ten minutes, far beyond any airship's yaw
/// response (the bundled SITL's slowest preset identifies 24 s), so a larger number is a slip
/// of units (milliseconds). It also keeps the lagged displacement's closed form well
/// conditioned: its `a α τ` terms cancel one another, and grow with τ.
pub const MAX_YAW_LAG_S: f64 = 600.0;

/// The largest `vehicle.sway_per_yaw_rate` either way, m/s per deg/s: at the paper's 3 deg/s
/// that is 3 m/s sideways, three times its airspeed; more is a slip of units (per rad/s is
/// 57 times as much), not an airship (the bundled SITL's 0.065).
pub const MAX_SWAY_PER_YAW_RATE: f64 = 1.0;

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
