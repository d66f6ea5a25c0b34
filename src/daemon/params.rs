//! PURE: the daemon's settings as MAVLink parameters (`PARAM_REQUEST_LIST`, `PARAM_REQUEST_READ`,
//! `PARAM_SET` → `PARAM_VALUE`), all `MAV_PARAM_TYPE_REAL32`:
//! - `LW_RULE`: decision rule, 0 = paper, 1 = expected;
//! - `LW_RATE_SRC`: yaw-rate source, 0 = target, 1 = measured;
//! - `LW_SP_HZ`: setpoint rate, Hz, (0, 100];
//! - `LW_TLM_TMO`: telemetry timeout, s, > 0.

use super::config::RateSource;
use crate::pilot::decision::Rule;

/// The settings a ground station may read and change in flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tunables {
    pub rule: Rule,
    pub rate_source: RateSource,
    pub setpoint_hz: f64,
    pub telemetry_timeout_s: f64,
}

/// Parameter names in index order.
pub const NAMES: [&str; 4] = ["LW_RULE", "LW_RATE_SRC", "LW_SP_HZ", "LW_TLM_TMO"];

/// Why a `PARAM_SET` was not applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("unknown parameter {0:?}")]
    Unknown(String),
    #[error("parameter {name} = {value}: {why}")]
    Value {
        name: &'static str,
        value: f32,
        why: &'static str,
    },
}

impl Tunables {
    /// The value of parameter `index` (see [`NAMES`]).
    pub fn get(&self, index: usize) -> Option<f32> {
        Some(match index {
            0 => match self.rule {
                Rule::Paper => 0.0,
                Rule::Expected => 1.0,
            },
            1 => match self.rate_source {
                RateSource::Target => 0.0,
                RateSource::Measured => 1.0,
            },
            2 => self.setpoint_hz as f32,
            3 => self.telemetry_timeout_s as f32,
            _ => return None,
        })
    }

    /// The index of a parameter name.
    pub fn index(name: &str) -> Option<usize> {
        NAMES.iter().position(|n| *n == name)
    }

    /// Apply `PARAM_SET name = value`; returns the parameter's index.
    pub fn set(&mut self, name: &str, value: f32) -> Result<usize, ParamError> {
        let i = Self::index(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        let bad = |why| ParamError::Value {
            name: NAMES[i],
            value,
            why,
        };
        match i {
            0 => {
                self.rule = if value == 0.0 {
                    Rule::Paper
                } else if value == 1.0 {
                    Rule::Expected
                } else {
                    return Err(bad("expected 0 (paper) or 1 (expected)"));
                }
            }
            1 => {
                self.rate_source = if value == 0.0 {
                    RateSource::Target
                } else if value == 1.0 {
                    RateSource::Measured
                } else {
                    return Err(bad("expected 0 (target) or 1 (measured)"));
                }
            }
            2 => {
                if !(value.is_finite() && value > 0.0 && value <= 100.0) {
                    return Err(bad("expected a rate in (0, 100] Hz"));
                }
                self.setpoint_hz = f64::from(value);
            }
            _ => {
                if !(value.is_finite() && value > 0.0) {
                    return Err(bad("expected a positive number of seconds"));
                }
                self.telemetry_timeout_s = f64::from(value);
            }
        }
        Ok(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t() -> Tunables {
        Tunables {
            rule: Rule::Paper,
            rate_source: RateSource::Target,
            setpoint_hz: 10.0,
            telemetry_timeout_s: 2.0,
        }
    }

    #[test]
    fn read_and_set_every_parameter() {
        let mut p = t();
        assert_eq!(
            (0..4).map(|i| p.get(i).unwrap()).collect::<Vec<_>>(),
            vec![0.0, 0.0, 10.0, 2.0]
        );
        assert_eq!(p.get(4), None);
        assert_eq!(p.set("LW_RULE", 1.0), Ok(0));
        assert_eq!(p.rule, Rule::Expected);
        assert_eq!(p.set("LW_RATE_SRC", 1.0), Ok(1));
        assert_eq!(p.rate_source, RateSource::Measured);
        assert_eq!(p.set("LW_SP_HZ", 5.0), Ok(2));
        assert_eq!(p.set("LW_TLM_TMO", 0.5), Ok(3));
        assert_eq!((p.setpoint_hz, p.telemetry_timeout_s), (5.0, 0.5));
    }

    #[test]
    fn bad_sets_change_nothing() {
        let mut p = t();
        assert!(matches!(
            p.set("LW_RULE", 2.0),
            Err(ParamError::Value { .. })
        ));
        assert!(p.set("LW_SP_HZ", f32::NAN).is_err());
        assert!(p.set("LW_SP_HZ", 500.0).is_err());
        assert!(p.set("LW_TLM_TMO", 0.0).is_err());
        assert_eq!(p.set("NOPE", 1.0), Err(ParamError::Unknown("NOPE".into())));
        assert_eq!(p, t());
    }
}
