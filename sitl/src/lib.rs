//! leeway-sitl: a software-in-the-loop blimp for leeway.
//!
//! # Layout
//! - [`cli`]: the `leeway-sitl` arguments and [`cli::serve`] (link + vehicle + shutdown).
//! - [`vehicle`]: the MAVLink vehicle (telemetry, commands, setpoints) around a [`vehicle::Plant`].

pub mod cli;
pub mod vehicle;
