//! leeway-sitl: a software-in-the-loop airship for leeway.
//!
//! # Layout
//! - [`dynamics`]: PURE: parameters, Lamb added mass, actuators, the nonlinear 6-DOF airship,
//!   paper eqs. 4-5 (linearised), RK4.
//! - [`controller`]: PURE: the simulated flight controller (PI loops, allocation to thrust and
//!   vector angle).
//! - [`wind`]: wind models (uniform, analytic terrain-disturbed, gridded VTK field) and Dryden
//!   turbulence.
//! - [`sim`]: the stepping simulator: the airship, its controller, the wind and the terrain,
//!   with events (crash, leaving the area, setpoint timeout).
//! - [`log`]: the per-run CSV log.
//! - [`inprocess`]: leeway's pilot flying the simulator directly (tests, Monte Carlo).
//! - [`fc_interface`]: the in-process flights' interface: leeway's contract or ArduPilot
//!   Blimp's RC overrides (the daemon's wire into the SITL's `ardupilot-blimp` profile).
//! - [`batch`]: `leeway-sitl batch`, the flight worker of `leeway eval` (JSON lines in and out).
//! - [`vehicle`]: the MAVLink vehicle (telemetry, commands, setpoints) around a [`vehicle::Plant`].
//! - [`cfd`]: the OpenFOAM case generator of a mission's CFD wind (binary `leeway-cfd`).
//! - [`cli`]: the `leeway-sitl` arguments and [`cli::serve`] (link + vehicle + shutdown).

pub mod batch;
pub mod cfd;
pub mod cli;
pub mod controller;
pub mod dynamics;
pub mod fc_interface;
pub mod inprocess;
pub mod log;
pub mod sim;
pub mod vehicle;
pub mod wind;
