//! PURE: the pilot, the one flight logic that the daemon (over MAVLink) and the in-process
//! evaluation flight (against the simulator) both run.
//! - [`calibration_manoeuvre`]: reciprocal legs near the start before a mission's first
//!   decision, so the air-data calibration knows the bias; back to the start, then the mission.
//! - [`decision`]: the onboard decision (paper eqs. 15-19): `df`, the compensated displacement,
//!   the predicted cell and the choice; the terminal x-y cells.
//! - [`ending`]: how a flight ended (the goal, a crash, left the area, the time limit, the
//!   terrain hold), named by the guidance's phase at the end.
//! - [`frames`]: the flight controller's local frame (about its EKF origin) and the mission's
//!   (a site's tangent plane, heights AMSL), both ways.
//! - [`setpoint`]: yaw-rate ramp, surge and height targets during an action (eq. 6).
//! - [`guidance`]: the flight state machine: engaging, decisions every T s of vehicle time,
//!   setpoints, holds, failsafe, takeovers.
//! - [`identification`]: the identification flight's script: held yaw-rate steps and doublets,
//!   surge and climb steps inside a box round the start, ending in a hold.
//! - [`hold_watch`]: after the daemon's own hold, a warning when the held vehicle leaves the
//!   area or drifts low over the terrain (never a command).
//! - [`phase`]: the phases and why a flight stops (hold reasons, takeovers, refusals).
//! - [`settings`]: what the flight logic reads at every tick (rule, `r0` source, setpoint rate,
//!   the terrain guard's floors and climb).
//! - [`terrain_lookahead`]: the ground along the track of the next τ s (the height target's
//!   look-ahead, the guard's predicted clearance).
//! - [`terrain_guard`]: the clearance guard: slow down and climb, resume, hold before contact.
//! - [`vehicle`]: the vehicle's state and the setpoint, as plain data (read from and written to
//!   MAVLink by `link/`).
//! - [`vehicle_checks`]: what a careful pilot does when the telemetry misbehaves (restarts,
//!   unknown positions, stalled or jumping clocks, skew, stale wind).
//!
//! The wind the pilot learns, estimates and weighs is the wind's own concept and lives in
//! [`crate::wind`] (`learning`, `estimate`, `weight`); the guidance reads it from there.

pub mod air_data;
pub mod calibration_manoeuvre;
pub mod decision;
pub mod ending;
pub mod frames;
pub mod guidance;
pub mod hold_watch;
pub mod identification;
pub mod phase;
pub mod setpoint;
pub mod settings;
pub mod terrain_guard;
pub mod terrain_lookahead;
pub mod vehicle;
pub mod vehicle_checks;
