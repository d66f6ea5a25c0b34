//! Wind for planning: the designation rules of paper section IV and the per-cell field they
//! produce.

use serde::{Deserialize, Serialize};

/// How the planning wind is designated. Directions are the way the air moves *towards*, in
/// degrees from north (x) towards east (y); `0` is the paper's `+x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WindRule {
    /// `f = U w` everywhere.
    Uniform { speed: f64, towards_deg: f64 },
    /// The paper's rule: calm in the lee of the nearest upwind peak, `U w` elsewhere.
    Terrain { speed: f64, towards_deg: f64 },
}
