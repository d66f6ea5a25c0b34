//! PURE: the onboard decision (paper eqs. 15-19) and the setpoint profile (eq. 6).
//! - [`decision`]: `df`, the compensated displacement, the predicted cell and the choice.
//! - [`setpoint`]: yaw-rate ramp, surge and height targets during an action.

pub mod decision;
pub mod setpoint;
