//! `leeway demo`: the README's main job. The binary plans the bundled paper mission (or reuses
//! a cached policy whose digest and wind match) and draws it; this module flies start I through
//! the [`crate::harness`] (the real daemon against the bundled SITL over UDP, faster than
//! real time, watched as a ground station would), prints a summary and draws the track.

use crate::harness::{self, Flight, HarnessError, Report};
use crate::mission::Mission;
use crate::plot::{self, PlotError};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why the demo's flight failed.
#[derive(Debug, Error)]
pub enum DemoError {
    #[error("starting the async runtime: {0}")]
    Runtime(std::io::Error),
    #[error(transparent)]
    Harness(#[from] HarnessError),
    /// Not transparent: the binary's exit code looks for the [`PlotError`] in the chain.
    #[error("{0}")]
    Plot(#[from] PlotError),
    #[error("the demo flight did not reach the destination: {0}")]
    NotReached(String),
}

/// Where the demo's figures go.
pub fn track_plot_path(out: &Path, start: &str) -> PathBuf {
    out.join(format!("flight-{start}.png"))
}

/// Fly `flight` over `mission`, print what the ground station saw, and draw the track into
/// `out`. A flight that does not reach the destination is an error, after its report.
pub fn fly(flight: &Flight, mission: &Mission, out: &Path) -> Result<Report, DemoError> {
    println!(
        "flying start {} in leeway-sitl ({} wind, {}x real time) through leeway fly over UDP...",
        flight.start, flight.truth, flight.speedup
    );
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(DemoError::Runtime)?;
    let report = runtime.block_on(harness::fly(flight, mission))?;
    print!("{report}");
    let path = track_plot_path(out, &flight.start);
    let label = format!("start {} ({})", flight.start, report.said);
    plot::plot_trajectory(mission, &[(label, report.track.clone())], &path)?;
    println!("wrote {}", path.display());
    if !report.reached() {
        return Err(DemoError::NotReached(report.said));
    }
    Ok(report)
}
