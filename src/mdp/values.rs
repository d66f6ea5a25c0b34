//! PURE: the number type value iteration stores its values and ψ-ψ̇ mixings in.
//!
//! A sweep reads and writes four arrays of one number per state (`V` and the three `U_a`,
//! [`super::solve`]); on a big grid it is bound by memory, not arithmetic. [`Values::F64`]
//! (the default, every committed plan) stores `f64`; [`Values::F32`] stores `f32`, half the
//! bytes per state, while every backup and mixing still computes in `f64` (a stored number is
//! widened when read and rounded once when written). The values move by the rounding, about
//! `6e-8` at the values' scale of 1, and at the fixed point by at most that over `1 - γ`:
//! within the reference agreement `max |ΔV| ≤ 1e-4` against `f64` (tested), and an action can
//! change only where two Q values are that close.
//!
//! With `f64` the widening and rounding are the identity, so the `f64` path is the same
//! arithmetic, bit for bit, as before the choice existed.

use std::fmt;
use std::str::FromStr;

/// A stored value: widened to `f64` to compute, rounded back to store.
pub trait Value: Copy + Default + Send + Sync + PartialEq + fmt::Debug + 'static {
    /// The [`Values`] that names this type.
    const KIND: Values;
    fn to_f64(self) -> f64;
    fn from_f64(x: f64) -> Self;
    /// `dst[i] = src[i].to_f64()` for every `i` (equal lengths). Its own method so that
    /// `f64` copies the slice (`copy_from_slice`, a `memcpy`) as the sweep did before the
    /// choice existed, rather than widening element by element.
    fn widen_into(src: &[Self], dst: &mut [f64]);
}

impl Value for f64 {
    const KIND: Values = Values::F64;
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn widen_into(src: &[Self], dst: &mut [f64]) {
        dst.copy_from_slice(src);
    }
}

impl Value for f32 {
    const KIND: Values = Values::F32;
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn widen_into(src: &[Self], dst: &mut [f64]) {
        assert_eq!(src.len(), dst.len());
        for (d, s) in dst.iter_mut().zip(src) {
            *d = f64::from(*s);
        }
    }
}

/// Which number type a solve stores its values in (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Values {
    /// 8 bytes per stored number: the default, and the reference.
    #[default]
    F64,
    /// 4 bytes per stored number: half the solver's memory and memory traffic; values within
    /// `1e-4` of the `f64` solve's.
    F32,
}

impl Values {
    /// Bytes of one stored number.
    pub fn bytes(self) -> usize {
        match self {
            Values::F64 => 8,
            Values::F32 => 4,
        }
    }
}

impl fmt::Display for Values {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Values::F64 => "f64",
            Values::F32 => "f32",
        })
    }
}

/// `values` that is neither `f64` nor `f32`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("values: expected \"f64\" or \"f32\", got {0:?}")]
pub struct ValuesError(pub String);

impl FromStr for Values {
    type Err = ValuesError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "f64" => Ok(Values::F64),
            "f32" => Ok(Values::F32),
            other => Err(ValuesError(other.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_are_named() {
        for v in [Values::F64, Values::F32] {
            assert_eq!(v.to_string().parse::<Values>(), Ok(v));
        }
        let e = "f16".parse::<Values>().unwrap_err();
        assert!(e.to_string().contains("\"f16\""), "{e}");
        assert_eq!(Values::default(), Values::F64);
    }

    #[test]
    fn f64_is_the_identity_and_f32_rounds_once() {
        let x = 0.1_f64 + 0.2;
        assert_eq!(f64::from_f64(x).to_bits(), x.to_bits());
        assert_eq!(f32::from_f64(x).to_f64(), f64::from(x as f32));
        assert!((f32::from_f64(x).to_f64() - x).abs() < 1e-7);
    }
}
