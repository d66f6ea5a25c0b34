//! The [`Checker`] of a mission or vehicle file's values: each refusal a [`MissionError`]
//! naming the file, the key with its line and column, what was found and what was expected.
//! Its own file below the mission's checks ([`super::check`]) and the vehicle file's
//! ([`super::vehicle_file`]), which both check through it and one of which reads the other.

use super::error::{Location, MissionError};
use super::vehicle::MAX_SWAY_PER_YAW_RATE;
use std::path::Path;

/// The checks of one file's values: its text (for the line and column of a key) and its
/// path (for the message).
pub(crate) struct Checker<'a> {
    pub(crate) text: &'a str,
    pub(crate) path: &'a Path,
}

impl Checker<'_> {
    /// Line and column of a dotted key (`grid.psi.n`, `starts[1].x`) in the file: the value's
    /// position, or the deepest enclosing table present when the key itself is absent.
    pub(super) fn locate(&self, key: &str) -> Option<Location> {
        let doc = toml::de::DeTable::parse(self.text).ok()?;
        let mut segments = Vec::new();
        for part in key.split('.') {
            let (name, rest) = part.split_once('[').unwrap_or((part, ""));
            segments.push(Err(name));
            for idx in rest.split('[') {
                if let Ok(i) = idx.trim_end_matches(']').parse::<usize>() {
                    segments.push(Ok(i));
                }
            }
        }
        let (first, rest) = segments.split_first()?;
        let Err(first) = first else { return None };
        let mut here = doc.get_ref().get(*first)?;
        for seg in rest {
            let next = match seg {
                Err(name) => here.get_ref().get(*name),
                Ok(i) => here.get_ref().get(*i),
            };
            match next {
                Some(v) => here = v,
                None => break,
            }
        }
        Some(Location::of_offset(self.text, here.span().start))
    }

    pub(crate) fn invalid(
        &self,
        key: &str,
        found: impl Into<String>,
        expected: &str,
    ) -> MissionError {
        MissionError::Invalid {
            path: self.path.to_path_buf(),
            location: self.locate(key),
            key: key.to_string(),
            found: found.into(),
            expected: expected.to_string(),
        }
    }

    /// `v` if it is finite and within `[-bound, bound]`.
    pub(super) fn within(
        &self,
        key: &str,
        v: f64,
        bound: f64,
        expected: &str,
    ) -> Result<f64, MissionError> {
        let v = self.finite(key, v)?;
        if (-bound..=bound).contains(&v) {
            Ok(v)
        } else {
            Err(self.invalid(key, format!("is {}", num(v)), expected))
        }
    }

    pub(super) fn finite(&self, key: &str, v: f64) -> Result<f64, MissionError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.invalid(key, format!("is {}", num(v)), "a finite number"))
        }
    }

    /// A sway gain: finite, at most [`MAX_SWAY_PER_YAW_RATE`] either way (a mission's key and
    /// a vehicle file's, `key` naming it).
    pub(crate) fn sway_gain(&self, key: &str, v: f64) -> Result<f64, MissionError> {
        if v.is_finite() && v.abs() <= MAX_SWAY_PER_YAW_RATE {
            Ok(v)
        } else {
            Err(self.invalid(
                key,
                format!("is {}", num(v)),
                &format!(
                    "a number from -{MAX_SWAY_PER_YAW_RATE} to {MAX_SWAY_PER_YAW_RATE} (m/s of \
                     sway to starboard per deg/s of yaw rate)"
                ),
            ))
        }
    }

    pub(crate) fn positive(&self, key: &str, v: f64, unit: &str) -> Result<f64, MissionError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.invalid(
                key,
                format!("is {}", num(v)),
                &format!("a number > 0 ({unit})"),
            ))
        }
    }
}

/// A number as a person writes it: `100`, `0.05`, `-3.5`, but `1e308` rather than 309 digits.
pub(crate) fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
