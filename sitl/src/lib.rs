//! leeway-sitl: a software-in-the-loop blimp for leeway.
//!
//! # Layout
//! - [`vehicle`]: the MAVLink vehicle (telemetry, commands, setpoints) around a [`vehicle::Plant`].

pub mod vehicle;
