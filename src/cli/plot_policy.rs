//! `leeway plot policy POLICY --mission M --psi DEG --rate DEG_S -o FILE`: one (ψ, ψ̇) slice of
//! a policy over its mission's terrain.

use crate::mission::Mission;
use crate::plot::{self, PlotError};
use crate::policy::Policy;
use std::path::Path;
use thiserror::Error;

/// Why a policy slice cannot be drawn.
#[derive(Debug, Error)]
pub enum PlotPolicyError {
    #[error("--psi {psi}: outside the policy's heading axis [{lo}, {hi}) deg")]
    HeadingOutside { psi: f64, lo: f64, hi: f64 },
    #[error("--rate {0}: not a finite number")]
    BadRate(f64),
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// Draw the slice of `policy` holding heading `psi_deg` and yaw rate `rate_deg_s` (saturated
/// onto the ψ̇ axis, as the planner does) over the terrain of `mission`.
pub fn plot(
    policy: &Policy,
    mission: &Mission,
    psi_deg: f64,
    rate_deg_s: f64,
    path: &Path,
) -> Result<(), PlotPolicyError> {
    let g = policy.grid();
    let psi_cell = g
        .psi_index(psi_deg)
        .ok_or(PlotPolicyError::HeadingOutside {
            psi: psi_deg,
            lo: g.psi.lo,
            hi: g.psi.hi,
        })?;
    if !rate_deg_s.is_finite() {
        return Err(PlotPolicyError::BadRate(rate_deg_s));
    }
    let rate_cell = g.rate.clamped_index(rate_deg_s);
    plot::plot_policy(
        g,
        &mission.terrain,
        &policy.values,
        &policy.actions,
        psi_cell,
        rate_cell,
        policy.meta.goal_xy,
        path,
    )?;
    Ok(())
}
