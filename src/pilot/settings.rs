//! PURE: the settings the flight logic ([`super::guidance::Guidance`]) reads at every tick.
//! The daemon keeps them as MAVLink parameters (`daemon::params::Tunables`, changeable from a
//! ground station); the in-process flight fixes them per flight.

use super::decision::Rule;
use crate::mission::Vehicle;
use crate::wind::weight::AirDataUse;

/// Where the decision's `r0` (the yaw rate an action starts from) comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RateSource {
    /// The previous action's final target yaw rate (spec default: what the plan assumed).
    #[default]
    Target,
    /// The yaw rate the vehicle measures (`ATTITUDE.yawspeed`).
    Measured,
}

impl std::fmt::Display for RateSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RateSource::Target => "target",
            RateSource::Measured => "measured",
        })
    }
}

impl std::str::FromStr for RateSource {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "target" => Ok(RateSource::Target),
            "measured" => Ok(RateSource::Measured),
            _ => Err(format!(
                "unknown yaw-rate source {s:?}: expected \"target\" or \"measured\""
            )),
        }
    }
}

serde_by_name!(RateSource);

/// How a flight is flown: the decision rule, where `r0` comes from, the setpoint rate, the
/// terrain guard, the air-data calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub rule: Rule,
    pub rate_source: RateSource,
    /// Setpoints per second of vehicle time.
    pub setpoint_hz: f64,
    pub guard: GuardSettings,
    /// How the reported wind reaches the decisions ([`super::air_data`],
    /// [`crate::wind::weight`]); `Off` is the paper's.
    pub air_data: AirDataUse,
    /// Whether the surge setpoints are corrected by the calibrated surge bias: true where the
    /// flight controller holds the commanded surge as a measured AIRSPEED (the `leeway`
    /// profile); false where the setpoint becomes a ground velocity (`ardupilot-blimp`).
    pub correct_surge: bool,
}

/// The clearance guard's and the look-ahead's settings ([`super::terrain_guard`],
/// [`super::terrain_lookahead`]): heights of the hull's centre above the ground under it, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardSettings {
    /// Whether the look-ahead and the guard run. Off flies the paper's pilot, which had
    /// neither: the height target is the ground under the vehicle plus `cruise_agl`.
    pub enabled: bool,
    /// Below this height above the ground (now, or predicted along the look-ahead track) the
    /// guard gives up ground speed and climbs with full authority, m.
    pub min_agl_m: f64,
    /// Below this height above the ground (now) the flight holds, before contact, m.
    pub hard_floor_m: f64,
    /// The climb the vehicle can hold through the air, m/s: sets the look-ahead horizon and
    /// the climb the guard's prediction counts on. `None`: the mission's `[vehicle]
    /// climb_mps`, the figure the planner's climb check uses, so plan and guard agree.
    pub climb_mps: Option<f64>,
    /// The look-ahead horizon, s; `None`: derived from the climb
    /// ([`GuardSettings::lookahead_s`]).
    pub lookahead_s: Option<f64>,
}

/// Where the SITL's airship touches the ground, m of its hull's centre above it: the gondola's
/// bottom hangs 1.35 m below the centre of buoyancy (the lower fin 1.3 m), and a few degrees
/// of pitch or a slope under the gondola's corners bring contact up to about 1.5 m.
pub const CONTACT_AGL_M: f64 = 1.5;
/// Default hard floor: contact plus 0.5 m, what the hold mode needs to stop a sink of
/// 0.1-0.2 m/s (heave at `a_h` 0.02 m/s²) within a few seconds.
pub const DEFAULT_HARD_FLOOR_M: f64 = CONTACT_AGL_M + 0.5;
/// Default guard floor: contact plus 1.5 m, one metre above the hard floor, so a climb that
/// starts here has the time a full-authority climb needs to win the sink back (≈ 5 s).
pub const DEFAULT_MIN_AGL_M: f64 = CONTACT_AGL_M + 1.5;

impl Default for GuardSettings {
    fn default() -> Self {
        GuardSettings {
            enabled: true,
            min_agl_m: DEFAULT_MIN_AGL_M,
            hard_floor_m: DEFAULT_HARD_FLOOR_M,
            climb_mps: None,
            lookahead_s: None,
        }
    }
}

/// The shortest and longest derived horizon, s: shorter than a few seconds sees nothing the
/// ground under the vehicle does not; longer than two minutes climbs for ground the plan may
/// never reach.
pub const LOOKAHEAD_MIN_S: f64 = 5.0;
pub const LOOKAHEAD_MAX_S: f64 = 120.0;

impl GuardSettings {
    /// Whether a mission's cruise height can be flown with these floors: above `min_agl`, or
    /// the guard would take over from every level flight. Off, anything goes.
    pub fn check_cruise(&self, cruise_agl_m: f64) -> Result<(), String> {
        if !self.enabled || cruise_agl_m > self.min_agl_m {
            Ok(())
        } else {
            Err(format!(
                "the mission's cruise_agl {cruise_agl_m} m is not above the guard's terrain_min_agl {} m: lower terrain_min_agl and terrain_hard_floor for this vehicle, or fly with terrain_guard = false",
                self.min_agl_m
            ))
        }
    }

    /// The climb to count on, m/s: the one set, else the vehicle's (`[vehicle] climb_mps`).
    pub fn climb_mps(&self, vehicle: &Vehicle) -> f64 {
        self.climb_mps.unwrap_or(vehicle.climb_mps)
    }

    /// The look-ahead horizon for `vehicle`: the one set, else the time the vehicle needs to
    /// climb the whole cruise clearance at [`GuardSettings::climb_mps`] (a rise of one cruise
    /// height inside the horizon is then climbed before the vehicle is over it), within
    /// [`LOOKAHEAD_MIN_S`]..=[`LOOKAHEAD_MAX_S`].
    pub fn lookahead_s(&self, vehicle: &Vehicle) -> f64 {
        match self.lookahead_s {
            Some(t) => t,
            None => (vehicle.cruise_agl / self.climb_mps(vehicle))
                .clamp(LOOKAHEAD_MIN_S, LOOKAHEAD_MAX_S),
        }
    }
}
