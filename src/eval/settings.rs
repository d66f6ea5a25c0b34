//! The checked settings of an evaluation: what `leeway eval`'s arguments become once the
//! mission is loaded and the rules between the flags are checked (`crate::cli::eval::settings`),
//! and what the planning, the flights and the files read.

use super::matrix::Matrix;
use super::shard::Shard;
use crate::fc::FcProfile;
use crate::mission::Mission;
use crate::pilot::settings::RateSource;
use crate::wind::truth::TruthWind;
use crate::wind::weight::AirDataUse;
use std::path::PathBuf;

/// How the flights are flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Via {
    /// The pilot and the simulator joined in worker processes (`leeway-sitl batch`).
    Inprocess,
    /// The daemon and a `leeway-sitl` child in lockstep over loopback UDP.
    Udp,
}

impl Via {
    /// What the table says about it.
    pub fn describe(self) -> &'static str {
        match self {
            Via::Inprocess => "in-process: leeway's pilot (the daemon's decision and eq. 6 setpoint code) joined to the SITL simulator in `leeway-sitl batch` workers",
            Via::Udp => "UDP: the `leeway fly` daemon and a `leeway-sitl` child in lockstep over loopback MAVLink",
        }
    }
}

/// The checked arguments of an evaluation.
#[derive(Debug, Clone)]
pub struct Settings {
    pub mission_path: PathBuf,
    pub mission: Mission,
    pub matrix: Matrix,
    /// `--truth`, the SITL's actual wind.
    pub truth: TruthWind,
    pub rate_source: RateSource,
    /// `--fc-profile`.
    pub fc_profile: FcProfile,
    /// Not `--no-wind-report`: the decisions fly the measured wind.
    pub wind_report: bool,
    /// Not `--no-wind-feed-forward` (`ardupilot-blimp` only).
    pub wind_feed_forward: bool,
    /// Not `--no-terrain-guard`.
    pub terrain_guard: bool,
    /// `--air-data`.
    pub air_data: AirDataUse,
    /// `--calibrate`.
    pub calibrate: bool,
    pub max_time_s: f64,
    pub jobs: usize,
    pub out: PathBuf,
    pub via: Via,
    pub sitl: PathBuf,
    /// The base vehicle (`--vehicle`).
    pub vehicle: String,
    /// `--shard`: fly only this shard and write a shard directory.
    pub shard: Option<Shard>,
}
