//! PURE: the onboard decision (paper eqs. 15-19) and the setpoint profile (eq. 6).

pub mod setpoint;
