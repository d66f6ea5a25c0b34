//! Vehicle files: the `[vehicle]` keys that `leeway identify` measured, read by
//! `leeway plan --vehicle F`, a mission's `[vehicle] include = "F"` and `leeway check F`.
//!
//! A vehicle file holds only what a flight can tell: α, a_h, v_x0 and climb_mps (the
//! mission's keys), and the extras the planner may use — the yaw rates the airship holds each
//! way (`rate_max_deg_s`, `rate_min_deg_s`) and the lags of its yaw-rate and surge loops. The
//! decision period and the cruise height are the mission's choices and stay in the mission.
//! Each key it gives replaces the mission's; the rate axis is narrowed to the rates held
//! (never widened: the mission's axis is what the user asked to plan over). A file whose keys
//! equal the mission's and whose held rates reach the axis's bounds changes nothing, so the
//! plan is byte-identical.
//!
//! Beside the values, `[vehicle.identified.KEY]` records each value's 95 % interval, residual
//! and the manoeuvre it came from, and `[vehicle.not_identified]` says for each key a log did
//! not identify why, and what to fly. `check` holds the two consistent with the values.

use super::checker::{num, Checker};
use super::error::{Location, MissionError};
use super::vehicle::{MAX_CLIMB_MPS, MAX_YAW_LAG_S};
use super::Mission;
use crate::grid::Axis;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The keys a vehicle file may give, with their units (for messages and the written file).
pub const KEYS: [(&str, &str); 9] = [
    ("alpha_deg_s2", "deg/s^2"),
    ("a_h", "m/s^2"),
    ("v_x0", "m/s"),
    ("climb_mps", "m/s"),
    ("rate_max_deg_s", "deg/s"),
    ("rate_min_deg_s", "deg/s"),
    ("yaw_lag_s", "s"),
    ("surge_lag_s", "s"),
    ("sway_per_yaw_rate", "m/s per deg/s"),
];

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    vehicle: RawVehicle,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicle {
    alpha_deg_s2: Option<f64>,
    a_h: Option<f64>,
    v_x0: Option<f64>,
    climb_mps: Option<f64>,
    rate_max_deg_s: Option<f64>,
    rate_min_deg_s: Option<f64>,
    yaw_lag_s: Option<f64>,
    surge_lag_s: Option<f64>,
    sway_per_yaw_rate: Option<f64>,
    #[serde(default)]
    identified: BTreeMap<String, Interval>,
    #[serde(default)]
    not_identified: BTreeMap<String, String>,
}

/// A value's 95 % interval and where it came from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interval {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
    /// Root mean square of the fit's residuals, in the key's units (per second for a lag).
    pub residual_rms: f64,
    /// The segments and the fit it came from.
    pub from: String,
}

/// A checked vehicle file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VehicleFile {
    pub alpha_deg_s2: Option<f64>,
    pub a_h: Option<f64>,
    pub v_x0: Option<f64>,
    pub climb_mps: Option<f64>,
    /// The fastest yaw rate held turning right (positive) and left (negative), deg/s.
    pub rate_max_deg_s: Option<f64>,
    pub rate_min_deg_s: Option<f64>,
    /// Time constants of the yaw-rate and surge responses, seconds.
    pub yaw_lag_s: Option<f64>,
    pub surge_lag_s: Option<f64>,
    /// The hull's sway in turns, m/s to starboard per deg/s of yaw rate.
    pub sway_per_yaw_rate: Option<f64>,
    pub identified: BTreeMap<String, Interval>,
    pub not_identified: BTreeMap<String, String>,
}

impl VehicleFile {
    /// The value of key `name` (one of [`KEYS`]).
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "alpha_deg_s2" => self.alpha_deg_s2,
            "a_h" => self.a_h,
            "v_x0" => self.v_x0,
            "climb_mps" => self.climb_mps,
            "rate_max_deg_s" => self.rate_max_deg_s,
            "rate_min_deg_s" => self.rate_min_deg_s,
            "yaw_lag_s" => self.yaw_lag_s,
            "surge_lag_s" => self.surge_lag_s,
            "sway_per_yaw_rate" => self.sway_per_yaw_rate,
            _ => None,
        }
    }

    /// The mission with this file's keys in place of its own and the rate axis narrowed to
    /// the rates held (its cell count kept). `origin` names this file in messages.
    ///
    /// α is the exception among the keys: in the plan it is the ramp an action commands
    /// (`r(t) = r0 + a·α·t`, a planning choice that sets how far one decision turns), while
    /// the file's α is the most the airship's yaw can accelerate. So it bounds the mission's α
    /// and never raises it, as the held rates bound the rate axis: a mission asking a ramp the
    /// airship cannot follow plans with the airship's, one asking less keeps its own.
    pub fn apply(&self, mission: Mission, origin: &Path) -> Result<Mission, MissionError> {
        self.apply_with(mission, origin, false)
    }

    /// [`VehicleFile::apply`], and with `yaw_lag` the displacement model's yaw-rate lag set to
    /// the file's `yaw_lag_s` (the first-order model of
    /// [`crate::mdp::displacement::lagged_yaw`] instead of the paper's eqs. 6 and 9); an
    /// error naming the key when the file has none.
    pub fn apply_with(
        &self,
        mut mission: Mission,
        origin: &Path,
        yaw_lag: bool,
    ) -> Result<Mission, MissionError> {
        if yaw_lag {
            let tau = self.yaw_lag_s.ok_or_else(|| MissionError::Invalid {
                path: origin.to_path_buf(),
                location: None,
                key: "vehicle.yaw_lag_s".into(),
                found: "is not in the file".into(),
                expected: "an identified yaw-rate lag to plan with (--yaw-lag)".into(),
            })?;
            mission.vehicle.yaw_lag_s = Some(tau);
        }
        let v = &mut mission.vehicle;
        v.alpha_deg_s2 = self
            .alpha_deg_s2
            .map_or(v.alpha_deg_s2, |most| most.min(v.alpha_deg_s2));
        v.a_h = self.a_h.unwrap_or(v.a_h);
        v.v_x0 = self.v_x0.unwrap_or(v.v_x0);
        v.climb_mps = self.climb_mps.unwrap_or(v.climb_mps);
        let r = mission.grid.rate;
        let lo = self.rate_min_deg_s.map_or(r.lo, |m| m.max(r.lo));
        let hi = self.rate_max_deg_s.map_or(r.hi, |m| m.min(r.hi));
        if lo >= hi {
            return Err(MissionError::Invalid {
                path: origin.to_path_buf(),
                location: None,
                key: "vehicle.rate_min_deg_s".into(),
                found: format!(
                    "is {} with rate_max_deg_s {} on the mission's rate axis [{}, {}]",
                    num(lo),
                    num(hi),
                    num(r.lo),
                    num(r.hi)
                ),
                expected: "held rates that leave some of the axis".into(),
            });
        }
        if (lo, hi) != (r.lo, r.hi) {
            mission.grid.rate = Axis::new(lo, hi, r.n);
        }
        Ok(mission)
    }

    /// The mission with the displacement model's sway set to the file's `sway_per_yaw_rate`
    /// (`leeway plan --sway`); an error naming the key when the file has none.
    pub fn select_sway(
        &self,
        mut mission: Mission,
        origin: &Path,
    ) -> Result<Mission, MissionError> {
        let gain = self
            .sway_per_yaw_rate
            .ok_or_else(|| MissionError::Invalid {
                path: origin.to_path_buf(),
                location: None,
                key: "vehicle.sway_per_yaw_rate".into(),
                found: "is not in the file".into(),
                expected: "an identified sway per yaw rate to plan with (--sway)".into(),
            })?;
        mission.vehicle.sway_per_yaw_rate = Some(gain);
        Ok(mission)
    }

    /// The file's text: the values under `[vehicle]` (each with its interval as a comment),
    /// then the intervals and the reasons as tables. `header` becomes the leading comment.
    pub fn to_toml(&self, header: &str) -> String {
        let mut s = String::new();
        for line in header.lines() {
            let _ = writeln!(s, "# {line}");
        }
        s.push_str("[vehicle]\n");
        for (key, unit) in KEYS {
            if let Some(v) = self.get(key) {
                let note = self
                    .identified
                    .get(key)
                    .map(|i| format!("   # {unit}, 95 % {} .. {}", i.lo, i.hi))
                    .unwrap_or_else(|| format!("   # {unit}"));
                let _ = writeln!(s, "{key} = {v:?}{note}");
            }
        }
        for (key, i) in &self.identified {
            let _ = writeln!(
                s,
                "\n[vehicle.identified.{key}]\nvalue = {:?}\nlo = {:?}\nhi = {:?}\nresidual_rms = {:?}\nfrom = {}",
                i.value,
                i.lo,
                i.hi,
                i.residual_rms,
                toml_string(&i.from)
            );
        }
        if !self.not_identified.is_empty() {
            s.push_str("\n[vehicle.not_identified]\n");
            for (key, why) in &self.not_identified {
                let _ = writeln!(s, "{key} = {}", toml_string(why));
            }
        }
        s
    }
}

/// Whether `path` holds a vehicle file rather than a mission: TOML whose only table is
/// `[vehicle]` (a file that cannot be read or parsed is left to the mission reader's message).
pub fn is_vehicle_file(path: &Path) -> bool {
    crate::bounded_file::read_text(path, crate::bounded_file::MAX_TEXT_BYTES)
        .ok()
        .and_then(|text| text.parse::<toml::Table>().ok())
        .is_some_and(|t| t.len() == 1 && t.contains_key("vehicle"))
}

impl VehicleFile {
    /// What `leeway check` prints of a vehicle file: each key, its interval, or why not.
    pub fn summary(&self, path: &Path) -> String {
        let mut s = format!("vehicle file {}\n", path.display());
        for (key, unit) in KEYS {
            let line = match (self.get(key), self.identified.get(key)) {
                (Some(v), Some(i)) => format!(
                    "{v} {unit} (95 % {} .. {}, residual rms {}): {}",
                    i.lo, i.hi, i.residual_rms, i.from
                ),
                (Some(v), None) => format!("{v} {unit}"),
                (None, _) => match self.not_identified.get(key) {
                    Some(why) => format!("not identified: {why}"),
                    None => "not given (the mission's value)".into(),
                },
            };
            let _ = writeln!(s, "  {key:<15} {line}");
        }
        s
    }
}

fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Reads and checks a vehicle file (a regular file of at most
/// [`crate::bounded_file::MAX_TEXT_BYTES`]).
pub fn load(path: &Path) -> Result<VehicleFile, MissionError> {
    parse(&super::text::read_text(path)?, path)
}

/// Parses and checks the text of a vehicle file; `origin` names it in messages.
pub fn parse(text: &str, origin: &Path) -> Result<VehicleFile, MissionError> {
    let raw: RawFile = toml::from_str(text).map_err(|e| MissionError::Toml {
        path: origin.to_path_buf(),
        location: e.span().map(|s| Location::of_offset(text, s.start)),
        message: e.message().trim_end().to_string(),
    })?;
    let c = Checker { text, path: origin };
    let r = raw.vehicle;
    let key = |k: &str| format!("vehicle.{k}");
    let positive =
        |k: &str, v: Option<f64>, unit: &str| v.map(|v| c.positive(&key(k), v, unit)).transpose();
    let file = VehicleFile {
        alpha_deg_s2: positive("alpha_deg_s2", r.alpha_deg_s2, "deg/s^2")?,
        a_h: positive("a_h", r.a_h, "m/s^2")?,
        v_x0: positive("v_x0", r.v_x0, "m/s")?,
        climb_mps: positive("climb_mps", r.climb_mps, "m/s")?,
        rate_max_deg_s: positive("rate_max_deg_s", r.rate_max_deg_s, "deg/s")?,
        rate_min_deg_s: r
            .rate_min_deg_s
            .map(|v| {
                if v.is_finite() && v < 0.0 {
                    Ok(v)
                } else {
                    Err(c.invalid(
                        &key("rate_min_deg_s"),
                        format!("is {}", num(v)),
                        "a number < 0 (deg/s: the fastest rate held turning left)",
                    ))
                }
            })
            .transpose()?,
        yaw_lag_s: positive("yaw_lag_s", r.yaw_lag_s, "s")?,
        surge_lag_s: positive("surge_lag_s", r.surge_lag_s, "s")?,
        sway_per_yaw_rate: r
            .sway_per_yaw_rate
            .map(|g| c.sway_gain(&key("sway_per_yaw_rate"), g))
            .transpose()?,
        identified: r.identified,
        not_identified: r.not_identified,
    };
    if let Some(v) = file.climb_mps.filter(|&v| v > MAX_CLIMB_MPS) {
        return Err(c.invalid(
            &key("climb_mps"),
            format!("is {}", num(v)),
            &format!("a climb rate of at most {MAX_CLIMB_MPS} m/s"),
        ));
    }
    if let Some(v) = file.yaw_lag_s.filter(|&v| v > MAX_YAW_LAG_S) {
        return Err(c.invalid(
            &key("yaw_lag_s"),
            format!("is {}", num(v)),
            &format!("a yaw-rate lag of at most {MAX_YAW_LAG_S} s"),
        ));
    }
    for (k, i) in &file.identified {
        let at = format!("vehicle.identified.{k}");
        if !KEYS.iter().any(|(name, _)| name == k) {
            return Err(c.invalid(&at, "is not a vehicle key", &known_keys()));
        }
        if !(i.lo <= i.value && i.value <= i.hi && i.residual_rms >= 0.0) {
            return Err(c.invalid(
                &at,
                format!(
                    "has value {} outside lo {} .. hi {} (or residual_rms {} < 0)",
                    num(i.value),
                    num(i.lo),
                    num(i.hi),
                    num(i.residual_rms)
                ),
                "lo <= value <= hi and residual_rms >= 0",
            ));
        }
        if file.get(k) != Some(i.value) {
            return Err(c.invalid(
                &at,
                format!(
                    "has value {} but vehicle.{k} is {}",
                    num(i.value),
                    file.get(k).map_or("absent".into(), num)
                ),
                "the interval of the value the file gives",
            ));
        }
    }
    for k in file.not_identified.keys() {
        let at = format!("vehicle.not_identified.{k}");
        if !KEYS.iter().any(|(name, _)| name == k) {
            return Err(c.invalid(&at, "is not a vehicle key", &known_keys()));
        }
        if file.get(k).is_some() {
            return Err(c.invalid(&at, format!("but vehicle.{k} is given"), "one of the two"));
        }
    }
    Ok(file)
}

fn known_keys() -> String {
    let names: Vec<&str> = KEYS.iter().map(|(k, _)| *k).collect();
    format!("one of {}", names.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> VehicleFile {
        let mut f = VehicleFile {
            alpha_deg_s2: Some(1.3),
            climb_mps: Some(0.29),
            rate_max_deg_s: Some(2.3),
            rate_min_deg_s: Some(-2.1),
            ..VehicleFile::default()
        };
        f.identified.insert(
            "alpha_deg_s2".into(),
            Interval {
                value: 1.3,
                lo: 1.25,
                hi: 1.35,
                residual_rms: 0.01,
                from: "6 yaw-rate steps \"of 6 deg/s\"".into(),
            },
        );
        f.not_identified
            .insert("a_h".into(), "climb: no climb step; fly one".into());
        f
    }

    #[test]
    fn a_written_file_reads_back_as_itself() {
        let f = sample();
        let text = f.to_toml("identified by a test\nfrom two logs");
        assert!(text.starts_with("# identified by a test\n# from two logs\n[vehicle]\n"));
        assert_eq!(parse(&text, Path::new("v.toml")).unwrap(), f);
    }

    #[test]
    fn bad_files_are_refused_naming_the_key() {
        let p = Path::new("v.toml");
        for (text, want) in [
            ("[vehicle]\nalpha_deg_s2 = -1.0\n", "vehicle.alpha_deg_s2"),
            ("[vehicle]\nrate_min_deg_s = 2.0\n", "vehicle.rate_min_deg_s"),
            ("[vehicle]\nclimb_mps = 29.0\n", "vehicle.climb_mps"),
            ("[vehicle]\nyaw_lag_s = 4100.0\n", "vehicle.yaw_lag_s"),
            ("[vehicle]\nsway_per_yaw_rate = 3.7\n", "vehicle.sway_per_yaw_rate"),
            ("[vehicle]\nperiod_s = 20.0\n", "period_s"),
            (
                "[vehicle]\na_h = 0.02\n[vehicle.identified.a_h]\nvalue = 0.03\nlo = 0.0\nhi = 1.0\nresidual_rms = 0.0\nfrom = \"x\"\n",
                "vehicle.identified.a_h",
            ),
            (
                "[vehicle]\na_h = 0.02\n[vehicle.not_identified]\na_h = \"no climb\"\n",
                "vehicle.not_identified.a_h",
            ),
        ] {
            let e = parse(text, p).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains("v.toml"), "{text}: {e}");
        }
    }

    #[test]
    fn applying_narrows_the_rate_axis_to_the_rates_held_and_never_widens_it() {
        let m = crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
        let out = sample().apply(m.clone(), Path::new("v.toml")).unwrap();
        assert_eq!(out.grid.rate, Axis::new(-2.1, 2.3, 7));
        // The airship's α (1.3) is more than the mission's ramp (0.05): the ramp stays; an
        // airship slower than the ramp lowers it.
        assert_eq!(out.vehicle.alpha_deg_s2, m.vehicle.alpha_deg_s2);
        let slow = VehicleFile {
            alpha_deg_s2: Some(0.03),
            ..VehicleFile::default()
        };
        let out = slow.apply(m.clone(), Path::new("v.toml")).unwrap();
        assert_eq!(out.vehicle.alpha_deg_s2, 0.03);
        assert_eq!(out.vehicle.period_s, m.vehicle.period_s);
        let wide = VehicleFile {
            rate_max_deg_s: Some(5.0),
            rate_min_deg_s: Some(-5.0),
            ..VehicleFile::default()
        };
        assert_eq!(wide.apply(m.clone(), Path::new("v.toml")).unwrap(), m);
    }
}
