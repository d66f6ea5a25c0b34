//! PURE: identification of the planner's vehicle model from what the airship did.
//!
//! The planner assumes the mission file's vehicle (α, the rate axis, v_x0, the climb); a user
//! rarely knows those numbers for their envelope. These are the fits that turn logged
//! commands and responses into them, each with an interval and its residuals, and each
//! refusing (rather than guessing) when the log does not excite what it fits:
//! - [`series`]: a logged command/response pair, checked and resampled onto a uniform clock;
//! - [`lag_fit`]: a first-order response `τ ẏ = K u − y` (the yaw-rate and surge loops of a
//!   flight controller, seen from outside), by least squares on the sampled model;
//! - [`held`]: the levels the vehicle settles at while a command is held (the yaw rates it
//!   actually holds, each sign; the climb it sustains);
//! - [`rise`]: the slope of a response rising towards a large step: the acceleration limit
//!   that the planner's α and a_h are (a linear ramp, paper eq. 6), not a lag's initial slope;
//! - [`climb`]: the climb held at a climb step, and the ramp to it (a_h);
//! - [`sway`]: the hull's sideways slide per yaw rate in held turns (the displacement
//!   model's optional sway);
//! - [`estimate`]: a value with its 95 % interval.
//!
//! - [`from_tlog`]: the yaw-rate series of a tlog's bytes (the setpoint in force beside each
//!   `ATTITUDE`, on the flight controller's clock);
//! - [`sticks`]: the rates the `ardupilot-blimp` profile's RC-override sticks ask for, scaled
//!   by the flight controller's parameters.

pub mod climb;
pub mod estimate;
pub mod from_tlog;
pub mod held;
pub mod lag_fit;
pub mod rise;
pub mod series;
pub mod sticks;
pub mod sway;

pub use estimate::Estimate;
pub use held::{held_levels, HeldLevel, HeldLimits};
pub use lag_fit::{fit_first_order, LagFit};
pub use series::{resample, FitError, Sample};
