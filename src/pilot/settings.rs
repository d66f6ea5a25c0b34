//! PURE: the settings the flight logic ([`super::guidance::Guidance`]) reads at every tick.
//! The daemon keeps them as MAVLink parameters (`daemon::params::Tunables`, changeable from a
//! ground station); the in-process flight fixes them per flight.

use super::decision::Rule;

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

/// How a flight is flown: the decision rule, where `r0` comes from, the setpoint rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub rule: Rule,
    pub rate_source: RateSource,
    /// Setpoints per second of vehicle time.
    pub setpoint_hz: f64,
}
