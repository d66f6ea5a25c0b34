//! The wind, planned and flown. For planning: the designation rules of paper section IV
//! ([`designated`]), the mass-consistent flow wind ([`flow`]), a gridded field from a file
//! ([`gridded`]: a CFD run as the planning wind `field:FILE`) and the per-cell field they
//! produce ([`CellWind`]). In flight (PURE, plain data in and out; the daemon and the
//! in-process flight only feed them): the free stream learned from the exposed cells and when
//! to replan with it ([`learning`]), the companion's own estimate where the flight controller
//! reports no wind ([`estimate`]), and the measured wind weighed by its uncertainty before the
//! decision uses it ([`weight`]).
//!
//! The simulated world's wind (the truth the SITL flies in) is `leeway-sitl`'s `wind`; the
//! truth-wind grammar of `leeway eval --truth`, `leeway demo` and `leeway-sitl --wind` is
//! [`truth`].
//!
//! A rule is written `uniform:SPEED[:TOWARDS_DEG]`, `terrain:SPEED[:TOWARDS_DEG]` or
//! `flow:SPEED[:TOWARDS_DEG]` on the command line (see
//! [`WindRule::from_str`](std::str::FromStr)) and as a `[wind]` table in a mission file.

mod cell_wind;
pub mod designated;
pub mod estimate;
pub mod flow;
pub mod gridded;
pub mod learning;
pub mod truth;
pub mod weight;

pub use cell_wind::CellWind;
pub use designated::{designate, designate_paper};
pub use flow::{FlowError, FlowSettings};

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// How the planning wind is designated. Directions are the way the air moves *towards*, in
/// degrees from north (x) towards east (y); `0` is the paper's `+x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WindRule {
    /// `f = U w` everywhere.
    Uniform { speed: f64, towards_deg: f64 },
    /// The paper's rule: calm in the lee of the nearest upwind peak, `U w` elsewhere.
    Terrain { speed: f64, towards_deg: f64 },
    /// The mass-consistent flow of the free stream `U w` over the terrain ([`flow`]), its
    /// vertical part included.
    Flow { speed: f64, towards_deg: f64 },
}

impl WindRule {
    /// The main-flow speed `U`, m/s.
    pub fn speed(&self) -> f64 {
        match *self {
            WindRule::Uniform { speed, .. }
            | WindRule::Terrain { speed, .. }
            | WindRule::Flow { speed, .. } => speed,
        }
    }

    /// The direction the air moves towards, degrees from north towards east.
    pub fn towards_deg(&self) -> f64 {
        match *self {
            WindRule::Uniform { towards_deg, .. }
            | WindRule::Terrain { towards_deg, .. }
            | WindRule::Flow { towards_deg, .. } => towards_deg,
        }
    }

    /// The unit main-flow direction `w = (cos θ, sin θ)` in the local frame (x north, y east).
    /// Exact at multiples of 90° so that the paper's `+x` samples stay on the line `y = y_c`.
    pub fn direction(&self) -> [f64; 2] {
        unit_towards(self.towards_deg())
    }

    /// The same kind of rule with another free stream (the replan after the wind learning
    /// measured it).
    pub fn with_free_stream(&self, speed: f64, towards_deg: f64) -> WindRule {
        match self {
            WindRule::Uniform { .. } => WindRule::Uniform { speed, towards_deg },
            WindRule::Terrain { .. } => WindRule::Terrain { speed, towards_deg },
            WindRule::Flow { .. } => WindRule::Flow { speed, towards_deg },
        }
    }

    /// The file-name form: `terrain_0.4_0` (the policy files of `leeway eval` and
    /// `leeway demo`, the eval's wind figures).
    pub fn slug(&self) -> String {
        self.to_string().replace(':', "_")
    }
}

/// `(cos θ, sin θ)` of a heading in degrees (from north towards east), exact at multiples
/// of 90°.
pub fn unit_towards(deg: f64) -> [f64; 2] {
    let d = deg.rem_euclid(360.0);
    for (q, v) in [
        (0.0, [1.0, 0.0]),
        (90.0, [0.0, 1.0]),
        (180.0, [-1.0, 0.0]),
        (270.0, [0.0, -1.0]),
        (360.0, [1.0, 0.0]),
    ] {
        if (d - q).abs() < 1e-12 {
            return v;
        }
    }
    let r = d.to_radians();
    [r.cos(), r.sin()]
}

impl fmt::Display for WindRule {
    /// The same `kind:speed:towards_deg` form that [`FromStr`] reads.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = match self {
            WindRule::Uniform { .. } => "uniform",
            WindRule::Terrain { .. } => "terrain",
            WindRule::Flow { .. } => "flow",
        };
        write!(f, "{kind}:{}:{}", self.speed(), self.towards_deg())
    }
}

/// A wind rule string that does not parse; the message says which part and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindRuleError {
    #[error(
        "wind rule `{0}`: expected KIND:SPEED[:TOWARDS_DEG] with KIND `uniform`, `terrain` or \
         `flow`"
    )]
    Shape(String),
    #[error("wind rule `{rule}`: unknown kind `{kind}`, expected `uniform`, `terrain` or `flow`")]
    Kind { rule: String, kind: String },
    #[error("wind rule `{rule}`: speed `{text}` is not a finite number >= 0 (m/s)")]
    Speed { rule: String, text: String },
    #[error("wind rule `{rule}`: direction `{text}` is not a finite number of degrees")]
    Direction { rule: String, text: String },
}

impl FromStr for WindRule {
    type Err = WindRuleError;

    /// Parses `uniform:0.2`, `terrain:0.4`, `flow:0.4`, `uniform:0.4:90`: kind, speed in m/s, and the
    /// direction the air moves towards in degrees from north (default 0, the paper's `+x`).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.trim().split(':').map(str::trim).collect();
        if parts.len() < 2 || parts.len() > 3 {
            return Err(WindRuleError::Shape(s.to_string()));
        }
        let speed = parts[1]
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| WindRuleError::Speed {
                rule: s.to_string(),
                text: parts[1].to_string(),
            })?;
        let towards_deg = match parts.get(2) {
            None => 0.0,
            Some(t) => t
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| WindRuleError::Direction {
                    rule: s.to_string(),
                    text: t.to_string(),
                })?,
        };
        match parts[0].to_ascii_lowercase().as_str() {
            "uniform" => Ok(WindRule::Uniform { speed, towards_deg }),
            "terrain" => Ok(WindRule::Terrain { speed, towards_deg }),
            "flow" => Ok(WindRule::Flow { speed, towards_deg }),
            _ => Err(WindRuleError::Kind {
                rule: s.to_string(),
                kind: parts[0].to_string(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_forms() {
        assert_eq!(
            "uniform:0.2".parse::<WindRule>().unwrap(),
            WindRule::Uniform {
                speed: 0.2,
                towards_deg: 0.0
            }
        );
        assert_eq!(
            "terrain:0.4".parse::<WindRule>().unwrap(),
            WindRule::Terrain {
                speed: 0.4,
                towards_deg: 0.0
            }
        );
        assert_eq!(
            "flow:0.4".parse::<WindRule>().unwrap(),
            WindRule::Flow {
                speed: 0.4,
                towards_deg: 0.0
            }
        );
        assert_eq!(
            " Uniform : 0.4 : 90 ".parse::<WindRule>().unwrap(),
            WindRule::Uniform {
                speed: 0.4,
                towards_deg: 90.0
            }
        );
    }

    #[test]
    fn display_round_trips() {
        for r in [
            "uniform:0.2:0",
            "terrain:0.4:-45",
            "uniform:0:270",
            "flow:0.4:30",
        ] {
            let rule: WindRule = r.parse().unwrap();
            assert_eq!(rule.to_string().parse::<WindRule>().unwrap(), rule);
        }
    }

    #[test]
    fn bad_rules_say_what_is_wrong() {
        let e = |s: &str| s.parse::<WindRule>().unwrap_err().to_string();
        assert!(e("breeze:0.2").contains("unknown kind `breeze`"));
        assert!(e("uniform").contains("expected KIND:SPEED"));
        assert!(e("uniform:0.2:3:4").contains("expected KIND:SPEED"));
        assert!(e("uniform:fast").contains("speed `fast`"));
        assert!(e("uniform:-1").contains("speed `-1`"));
        assert!(e("terrain:0.4:north").contains("direction `north`"));
        assert!(e("terrain:0.4:inf").contains("direction `inf`"));
    }

    #[test]
    fn direction_is_exact_on_the_axes() {
        assert_eq!(unit_towards(0.0), [1.0, 0.0]);
        assert_eq!(unit_towards(90.0), [0.0, 1.0]);
        assert_eq!(unit_towards(-90.0), [0.0, -1.0]);
        assert_eq!(unit_towards(540.0), [-1.0, 0.0]);
        let d = unit_towards(45.0);
        assert!((d[0] - d[1]).abs() < 1e-15);
    }
}
