//! PURE: the daemon's settings as MAVLink parameters (`PARAM_REQUEST_LIST`, `PARAM_REQUEST_READ`,
//! `PARAM_SET` → `PARAM_VALUE`), all `MAV_PARAM_TYPE_REAL32`, each with the range a flight can
//! live with. [`SPECS`] is the one source of truth for those ranges: `PARAM_SET` and the
//! config file / flags ([`super::config`]) are checked against it, and the table of
//! `docs/mavlink-and-ground-stations.md` shows it (a unit test keeps the two equal).
//!
//! | name | min | max | unit | in flight |
//! |---|---|---|---|---|
//! | `LW_RULE` | 0 | 1 | 0 = paper, 1 = expected | refused |
//! | `LW_RATE_SRC` | 0 | 1 | 0 = target, 1 = measured | refused |
//! | `LW_SP_HZ` | 2 | 50 | Hz | applied at the next setpoint |
//! | `LW_TLM_TMO` | 0.2 | 5 | s | applied at the next watchdog tick |
//! | `LW_LEARN` | 0 | 1 | 0 = off, 1 = on | applied at the next wind sample |
//! | `LW_WPIN` | 0 | 1 | 0 = off, 1 = on | replans at once (after a running replan) |
//! | `LW_WPIN_SPD` | 0 | 5 | m/s | read when `LW_WPIN` goes to 1; refused while pinned |
//! | `LW_WPIN_DIR` | 0 | 360 | deg towards | read when `LW_WPIN` goes to 1; refused while pinned |
//!
//! Why these ranges:
//! - `LW_SP_HZ` ≥ 2 Hz: the flight controller holds when no setpoint came for its own
//!   setpoint timeout (the SITL's 1.5 s, ArduPilot's `GUID_TIMEOUT` 3 s); at 2 Hz three
//!   setpoints fall inside the SITL's 1.5 s, so one or two lost datagrams never trip it. The
//!   daemon also asks for telemetry at this rate, and ArduPilot's stream rates (`SRx_*`) stop
//!   at 50 Hz, which a 921 600-baud serial link carries with room to spare: ≤ 50 Hz.
//! - `LW_TLM_TMO` ≥ 0.2 s: two telemetry periods at the 10 Hz default, less would fail safe
//!   on ordinary jitter. ≤ 5 s: an airship at 1 m/s airspeed in a 2-3 m/s wind drifts 15-20 m
//!   in 5 s, about one planning cell, before the failsafe holds; ArduCopter's ground-station
//!   failsafe timeout (`FS_GCS_TIMEOUT`) defaults to 5 s. Default 2 s. Without a bound a `PARAM_SET`
//!   of 3.4e38 turned the failsafe off. A lockstep simulator's longer wall-clock allowance is
//!   a configuration fact (`lockstep_sim`, [`super::watchdog::timeout_s`]), not this value.
//! - `LW_RULE` and `LW_RATE_SRC` are refused while a flight is under way (`Flying` or
//!   `Failsafe`): a flight decided by two rules is neither rule's flight, and switching the
//!   rate source mid-action makes `r0` jump. They are accepted while idle or holding (the next
//!   start or resume uses them).
//!
//! - `LW_LEARN` (wind learning, [`super::learning`]) defaults to on: a replan with the learned
//!   wind keeps the destination and changes the plan only, never the vehicle's mode, arming
//!   or the pilot's authority; it is switched in at a decision, learned only from a measured
//!   wind, at most `max_replans` times a flight. Off keeps the estimate (and its values) and
//!   asks no replan. May change in flight: turning it off stops the next replan, never a
//!   running one.
//!
//! - `LW_WPIN` pins the free-stream wind ([`super::learning`]): going to 1 replans once with
//!   `LW_WPIN_SPD` m/s towards `LW_WPIN_DIR` (degrees from north, clockwise, the direction
//!   the air moves TOWARDS, as `lw_lw_dir` and `--wind` say it) under the plan's own
//!   designation rule, the destination kept, counted against the learning's `max_replans`;
//!   while pinned nothing learned asks a replan (the estimate and its values go on). Going
//!   to 0 resumes learning (when `LW_LEARN` is 1), from the pinned plan. The speed and
//!   direction are refused while pinned: a pin is one replan with one wind, and two
//!   `PARAM_SET`s (speed, then direction) would otherwise be two replans, the first with a
//!   wind nobody meant. Their start values are the flown plan's own free stream, so
//!   `LW_WPIN 1` alone goes back to the planned wind. `LW_WPIN_SPD` ≤ 5 m/s: five times the
//!   fastest airspeed of the bundled vehicles (1 m/s); in a stronger wind no state of such a
//!   plan reaches the goal and the replan is refused as unreachable. Set the pin before a
//!   flight and the plan is replanned at once (nothing is flown meanwhile); planning offline
//!   with `leeway plan --wind` and `learn = false` is the same plan, so the pin has no
//!   config-file key.
//!
//! A refused `PARAM_SET` leaves the value as it was; the daemon echoes the current value back in
//! a `PARAM_VALUE` (as ArduPilot does) and says why in a `STATUSTEXT`.

use crate::pilot::decision::Rule;
use crate::pilot::settings::{RateSource, Settings};

/// One parameter: its name, its range and unit, and whether it may change in flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spec {
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
    /// Unit, or the meaning of each value of an enumeration.
    pub unit: &'static str,
    /// Only whole numbers (an enumeration).
    pub integer: bool,
    /// May be set while a flight is under way.
    pub in_flight: bool,
}

/// Every parameter, in index order.
pub const SPECS: [Spec; 8] = [
    Spec {
        name: "LW_RULE",
        min: 0.0,
        max: 1.0,
        unit: "0 = paper, 1 = expected",
        integer: true,
        in_flight: false,
    },
    Spec {
        name: "LW_RATE_SRC",
        min: 0.0,
        max: 1.0,
        unit: "0 = target, 1 = measured",
        integer: true,
        in_flight: false,
    },
    Spec {
        name: "LW_SP_HZ",
        min: 2.0,
        max: 50.0,
        unit: "Hz",
        integer: false,
        in_flight: true,
    },
    Spec {
        name: "LW_TLM_TMO",
        min: 0.2,
        max: 5.0,
        unit: "s",
        integer: false,
        in_flight: true,
    },
    switch("LW_LEARN"),
    switch("LW_WPIN"),
    Spec {
        name: "LW_WPIN_SPD",
        min: 0.0,
        max: 5.0,
        unit: "m/s",
        integer: false,
        in_flight: true,
    },
    Spec {
        name: "LW_WPIN_DIR",
        min: 0.0,
        max: 360.0,
        unit: "deg towards",
        integer: false,
        in_flight: true,
    },
];

/// An on/off parameter that may change in flight.
const fn switch(name: &'static str) -> Spec {
    Spec {
        name,
        min: 0.0,
        max: 1.0,
        unit: "0 = off, 1 = on",
        integer: true,
        in_flight: true,
    }
}

/// Index of `LW_SP_HZ` in [`SPECS`].
pub const SETPOINT_HZ: usize = 2;
/// Index of `LW_TLM_TMO` in [`SPECS`].
pub const TELEMETRY_TIMEOUT: usize = 3;
/// The index of `LW_LEARN`.
pub const LEARN: usize = 4;
/// The indices of `LW_WPIN`, `LW_WPIN_SPD` and `LW_WPIN_DIR`.
pub const WIND_PIN: usize = 5;
pub const WIND_PIN_SPEED: usize = 6;
pub const WIND_PIN_DIR: usize = 7;

/// Parameter names in index order.
pub const NAMES: [&str; 8] = [
    SPECS[0].name,
    SPECS[1].name,
    SPECS[2].name,
    SPECS[3].name,
    SPECS[4].name,
    SPECS[5].name,
    SPECS[6].name,
    SPECS[7].name,
];

/// Why a `PARAM_SET` was not applied. The texts fit a `STATUSTEXT` (50 characters).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("unknown parameter {0:?}")]
    Unknown(String),
    #[error("{name} {value} refused: {why}")]
    Value {
        name: &'static str,
        /// The refused value, written short (`3.4e38`).
        value: String,
        why: String,
    },
    #[error("{0} refused: not while flying")]
    InFlight(&'static str),
    #[error("{0} refused: set LW_WPIN 0 first")]
    Pinned(&'static str),
    #[error("{name} refused: peer is read-only")]
    ReadOnly { name: String },
}

impl Spec {
    /// `value` if it lies in the range (a whole number for an enumeration), else why not.
    pub fn check(&self, value: f64) -> Result<f64, String> {
        let unit = if self.integer { "integer" } else { self.unit };
        if !value.is_finite()
            || value < self.min
            || value > self.max
            || (self.integer && value.fract() != 0.0)
        {
            return Err(format!("range {}..{} {unit}", self.min, self.max));
        }
        Ok(value)
    }
}

/// A value as a ground station would type it, short enough for a `STATUSTEXT`.
fn short(v: f32) -> String {
    if v.is_finite() && v != 0.0 && !(1e-3..1e5).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The settings a ground station may read and change: the pilot's own [`Settings`] (of which
/// `LW_RULE`, `LW_RATE_SRC` and `LW_SP_HZ` are parameters, the rest fixed by the config file
/// for the daemon's life) and what only the daemon has, its watchdog, the wind learning's
/// switch and the operator's wind pin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tunables {
    /// What the flight logic reads at every tick, as the parameters have set it.
    pub settings: Settings,
    /// Seconds of wall time without telemetry before the failsafe (`LW_TLM_TMO`).
    pub telemetry_timeout_s: f64,
    /// Whether a learned wind may ask for a replan (`LW_LEARN`).
    pub learn: bool,
    /// The operator's wind pin (`LW_WPIN`, `LW_WPIN_SPD`, `LW_WPIN_DIR`).
    pub pin: WindPin,
}

/// The free stream an operator pins (module doc): on or off, its speed and the direction
/// the air moves towards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindPin {
    pub on: bool,
    pub speed_mps: f64,
    pub towards_deg: f64,
}

impl WindPin {
    /// The pinned free stream, when on.
    pub fn free(&self) -> Option<crate::replan::FreeStream> {
        self.on.then_some(crate::replan::FreeStream {
            speed: self.speed_mps,
            towards_deg: self.towards_deg,
        })
    }
}

impl Tunables {
    /// The value of parameter `index` (see [`NAMES`]).
    pub fn get(&self, index: usize) -> Option<f32> {
        Some(match index {
            0 => match self.settings.rule {
                Rule::Paper => 0.0,
                Rule::Expected => 1.0,
            },
            1 => match self.settings.rate_source {
                RateSource::Target => 0.0,
                RateSource::Measured => 1.0,
            },
            SETPOINT_HZ => self.settings.setpoint_hz as f32,
            TELEMETRY_TIMEOUT => self.telemetry_timeout_s as f32,
            LEARN => f32::from(u8::from(self.learn)),
            WIND_PIN => f32::from(u8::from(self.pin.on)),
            WIND_PIN_SPEED => self.pin.speed_mps as f32,
            WIND_PIN_DIR => self.pin.towards_deg as f32,
            _ => return None,
        })
    }

    /// The index of a parameter name.
    pub fn index(name: &str) -> Option<usize> {
        NAMES.iter().position(|n| *n == name)
    }

    /// Apply `PARAM_SET name = value` while a flight is (`flying`) or is not under way;
    /// returns the parameter's index. A refusal changes nothing.
    pub fn set(&mut self, name: &str, value: f32, flying: bool) -> Result<usize, ParamError> {
        let i = Self::index(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        let spec = &SPECS[i];
        let v = spec
            .check(f64::from(value))
            .map_err(|why| ParamError::Value {
                name: spec.name,
                value: short(value),
                why,
            })?;
        if flying && !spec.in_flight {
            return Err(ParamError::InFlight(spec.name));
        }
        if self.pin.on && matches!(i, WIND_PIN_SPEED | WIND_PIN_DIR) {
            return Err(ParamError::Pinned(spec.name));
        }
        match i {
            0 => self.settings.rule = [Rule::Paper, Rule::Expected][v as usize],
            1 => self.settings.rate_source = [RateSource::Target, RateSource::Measured][v as usize],
            SETPOINT_HZ => self.settings.setpoint_hz = v,
            LEARN => self.learn = v == 1.0,
            WIND_PIN => self.pin.on = v == 1.0,
            WIND_PIN_SPEED => self.pin.speed_mps = v,
            WIND_PIN_DIR => self.pin.towards_deg = v,
            _ => self.telemetry_timeout_s = v,
        }
        Ok(i)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The parameters at the config's defaults, with `pin`.
    pub(crate) fn tunables(pin: WindPin) -> Tunables {
        let raw = super::super::config::RawFlyConfig::with_required(
            std::path::Path::new("m.toml"),
            std::path::Path::new("p.policy"),
            "udpout:127.0.0.1:14550",
            "udpin:127.0.0.1:14551",
        );
        super::super::config::FlyConfig::from_raw(raw)
            .unwrap()
            .tunables_at_start(pin)
    }

    /// The defaults, the pin off at 0.4 m/s towards north.
    fn t() -> Tunables {
        tunables(WindPin {
            on: false,
            speed_mps: 0.4,
            towards_deg: 0.0,
        })
    }

    #[test]
    fn read_and_set_every_parameter() {
        let mut p = t();
        assert_eq!(
            (0..8).map(|i| p.get(i).unwrap()).collect::<Vec<_>>(),
            vec![0.0, 0.0, 10.0, 2.0, 1.0, 0.0, 0.4, 0.0]
        );
        assert_eq!(p.get(8), None);
        assert_eq!(p.set("LW_LEARN", 0.0, true), Ok(LEARN));
        assert!(!p.learn);
        assert_eq!(p.get(LEARN), Some(0.0));
        assert_eq!(p.set("LW_LEARN", 1.0, true), Ok(LEARN));
        assert!(p.learn);
        assert_eq!(p.set("LW_RULE", 1.0, false), Ok(0));
        assert_eq!(p.settings.rule, Rule::Expected);
        assert_eq!(p.set("LW_RATE_SRC", 1.0, false), Ok(1));
        assert_eq!(p.settings.rate_source, RateSource::Measured);
        assert_eq!(p.set("LW_SP_HZ", 5.0, true), Ok(2));
        assert_eq!(p.set("LW_TLM_TMO", 0.5, true), Ok(3));
        assert_eq!((p.settings.setpoint_hz, p.telemetry_timeout_s), (5.0, 0.5));
        // The ends of every range are in it.
        for s in &SPECS {
            assert_eq!(s.check(s.min), Ok(s.min));
            assert_eq!(s.check(s.max), Ok(s.max));
        }
    }

    #[test]
    fn bad_sets_change_nothing() {
        let mut p = t();
        for (name, v) in [
            ("LW_RULE", 2.0),
            ("LW_RULE", 0.5),
            ("LW_RATE_SRC", -1.0),
            ("LW_SP_HZ", f32::NAN),
            ("LW_SP_HZ", 500.0),
            ("LW_SP_HZ", 1e-45),
            ("LW_SP_HZ", 1.9),
            ("LW_TLM_TMO", 0.0),
            ("LW_TLM_TMO", 3.4e38),
            ("LW_TLM_TMO", f32::INFINITY),
            ("LW_TLM_TMO", 30.5),
            ("LW_LEARN", 0.5),
            ("LW_LEARN", 2.0),
            ("LW_WPIN", 0.5),
            ("LW_WPIN_SPD", -0.1),
            ("LW_WPIN_SPD", 5.5),
            ("LW_WPIN_SPD", f32::NAN),
            ("LW_WPIN_DIR", -1.0),
            ("LW_WPIN_DIR", 361.0),
        ] {
            let e = p.set(name, v, false).unwrap_err();
            assert!(matches!(e, ParamError::Value { .. }), "{name} {v}: {e}");
            assert!(e.to_string().contains("range"), "{e}");
            assert!(e.to_string().len() <= 50, "{e}");
        }
        assert_eq!(
            p.set("NOPE", 1.0, false),
            Err(ParamError::Unknown("NOPE".into()))
        );
        assert_eq!(p, t());
        let e = p.set("LW_TLM_TMO", 3.4e38, false).unwrap_err().to_string();
        assert_eq!(e, "LW_TLM_TMO 3.4e38 refused: range 0.2..5 s");
        let e = p.set("LW_SP_HZ", 1e-45, false).unwrap_err().to_string();
        assert_eq!(e, "LW_SP_HZ 1e-45 refused: range 2..50 Hz");
        let e = p.set("LW_RULE", 0.5, false).unwrap_err().to_string();
        assert_eq!(e, "LW_RULE 0.5 refused: range 0..1 integer");
    }

    #[test]
    fn rule_and_rate_source_are_refused_in_flight() {
        let mut p = t();
        assert_eq!(
            p.set("LW_RULE", 1.0, true),
            Err(ParamError::InFlight("LW_RULE"))
        );
        assert_eq!(
            p.set("LW_RATE_SRC", 1.0, true),
            Err(ParamError::InFlight("LW_RATE_SRC"))
        );
        assert_eq!(p, t());
        // An out-of-range value says so first.
        assert!(matches!(
            p.set("LW_RULE", 7.0, true),
            Err(ParamError::Value { .. })
        ));
        assert!(SPECS
            .iter()
            .all(|s| ParamError::InFlight(s.name).to_string().len() <= 50));
    }

    #[test]
    fn the_pin_is_set_whole_and_its_wind_is_refused_while_pinned() {
        let mut p = t();
        assert_eq!(p.pin.free(), None);
        assert_eq!(p.set("LW_WPIN_SPD", 0.6, true), Ok(WIND_PIN_SPEED));
        assert_eq!(p.set("LW_WPIN_DIR", 30.0, true), Ok(WIND_PIN_DIR));
        assert_eq!(p.set("LW_WPIN", 1.0, true), Ok(WIND_PIN));
        let f = p.pin.free().unwrap();
        assert!((f.speed - 0.6).abs() < 1e-6 && (f.towards_deg - 30.0).abs() < 1e-6);
        assert_eq!(
            (p.get(WIND_PIN), p.get(WIND_PIN_DIR)),
            (Some(1.0), Some(30.0))
        );
        let pinned = p;
        for name in ["LW_WPIN_SPD", "LW_WPIN_DIR"] {
            let e = p.set(name, 0.2, false).unwrap_err();
            assert!(matches!(e, ParamError::Pinned(_)), "{e}");
            assert_eq!(
                e.to_string(),
                format!("{name} refused: set LW_WPIN 0 first")
            );
            assert!(e.to_string().len() <= 50);
        }
        assert_eq!(p, pinned, "a refused pin wind changes nothing");
        assert_eq!(p.set("LW_WPIN", 0.0, true), Ok(WIND_PIN));
        assert_eq!(p.pin.free(), None);
        assert_eq!(p.set("LW_WPIN_SPD", 0.2, true), Ok(WIND_PIN_SPEED));
    }

    /// The parameter table of docs/mavlink-and-ground-stations.md is this module's [`SPECS`].
    #[test]
    fn docs_table_shows_the_ranges() {
        const DOC: &str = "docs/mavlink-and-ground-stations.md";
        let doc =
            std::fs::read_to_string(format!("{}/{DOC}", env!("CARGO_MANIFEST_DIR"))).expect(DOC);
        for s in &SPECS {
            let row = format!("| `{}` | {} | {} | {} |", s.name, s.min, s.max, s.unit);
            assert!(doc.contains(&row), "{DOC} lacks the row {row}");
        }
    }
}
