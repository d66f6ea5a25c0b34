//! The SITL's MAVLink vehicle: system 1, component 1, `MAV_TYPE_AIRSHIP`, MAVLink 2 with the
//! ardupilotmega dialect, over a multi-peer UDP link (`leeway::link::UdpLink`).
//!
//! - [`plant`]: the [`plant::Plant`] trait the simulator implements.
//! - [`telemetry`]: PURE: observation → telemetry messages (frames, units, mode numbers).
//! - [`streams`]: PURE: message intervals in simulation time.
//! - [`autopilot`]: commands, setpoints and telemetry without I/O.
//! - [`station_keeping`]: PURE: the hold (LOITER) on the point where it began.
//! - [`clock`]: PURE: real-time pacing's clock, with its cap on catching up.
//! - [`run`]: the tasks and channels around it; `simulation`: the `Vehicle` the pacers drive.
//! - `realtime` and `lockstep`: the two pacings (real time × N, or one period per answer).
//!
//! The setpoint contract (frame `MAV_FRAME_BODY_NED`, mask 1523: `vx` surge airspeed,
//! `yaw_rate`, `z` local NED) is `leeway::link::setpoint`; see `sitl/README.md`.

pub mod autopilot;
pub mod blimp;
pub mod clock;
mod lockstep;
pub mod plant;
mod realtime;
pub mod run;
mod simulation;
pub mod station_keeping;
pub mod streams;
pub mod telemetry;

#[cfg(test)]
#[path = "../../tests/support/kinematic_plant.rs"]
mod kinematic_plant;

pub use autopilot::{ArmRefusal, Autopilot, AutopilotConfig, AutopilotStats, Outgoing, Payload};
pub use plant::{Mode, Observation, Plant, Setpoint, SimEvent};
pub use run::{run, Pacing, RunConfig, RunSummary, DEFAULT_MAX_LAG_S};
pub use simulation::RunError;
pub use telemetry::Home;
