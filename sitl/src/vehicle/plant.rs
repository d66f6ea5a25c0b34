//! What the MAVLink vehicle needs from the simulated airship: the [`Plant`] trait. The vehicle
//! code knows nothing of the dynamics; the simulator implements this trait (and the tests use
//! a small kinematic test double).

/// A body-frame setpoint as the companion sends it (see `leeway::link::setpoint`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Surge airspeed, m/s.
    pub surge_mps: f64,
    /// Yaw rate, rad/s, positive from north towards east.
    pub yaw_rate_rad_s: f64,
    /// Local NED z target, m (down positive: `-height`).
    pub z_ned_m: f64,
}

/// Flight mode of the simulated flight controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Hold position and height (ignore setpoints).
    Hold,
    /// Follow the companion's setpoints.
    Guided,
}

/// Everything the vehicle reports, in SI units and the local NED frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Simulation time since boot, s.
    pub time_s: f64,
    pub position_ned: [f64; 3],
    pub velocity_ned: [f64; 3],
    /// Roll, pitch, yaw, rad.
    pub attitude_rpy: [f64; 3],
    /// p, q, r, rad/s.
    pub body_rates: [f64; 3],
    /// Air-relative velocity in body axes, m/s.
    pub airspeed_body: [f64; 3],
    /// Measured wind, the velocity of the air (towards), NED, m/s.
    pub wind_ned: [f64; 3],
    pub height_agl: f64,
    pub terrain_height: f64,
    pub armed: bool,
    pub mode: Mode,
    pub crashed: bool,
    pub outside_area: bool,
}

/// Something that happened in the simulation that the ground should hear about.
#[derive(Debug, Clone, PartialEq)]
pub enum SimEvent {
    /// No setpoint arrived for too long: the controller fell back to holding.
    SetpointTimeout,
    /// The hull touched the ground (or an obstacle) at this NED position.
    Crashed { x: f64, y: f64, z: f64 },
    /// The vehicle left the mission area at this position.
    LeftArea { x: f64, y: f64 },
    /// Any other message for the operator.
    Text(String),
}

/// The simulated airship with its flight controller, stepped at a fixed rate.
pub trait Plant: Send {
    /// Advance one fixed step of [`Plant::dt`] seconds of simulation time.
    fn step(&mut self);
    /// The fixed step, s.
    fn dt(&self) -> f64;
    /// Simulation time since boot, s.
    fn time_s(&self) -> f64;
    /// A new setpoint, received at simulation time `now_s`.
    fn set_setpoint(&mut self, sp: Setpoint, now_s: f64);
    /// Arm or disarm; `Err` says why it was refused.
    fn set_armed(&mut self, armed: bool) -> Result<(), String>;
    fn set_mode(&mut self, mode: Mode);
    fn observe(&self) -> Observation;
    /// Events since the last call.
    fn take_events(&mut self) -> Vec<SimEvent>;
}

/// A boxed plant is a plant (the binary picks the simulator at run time).
impl<P: Plant + ?Sized> Plant for Box<P> {
    fn step(&mut self) {
        (**self).step()
    }
    fn dt(&self) -> f64 {
        (**self).dt()
    }
    fn time_s(&self) -> f64 {
        (**self).time_s()
    }
    fn set_setpoint(&mut self, sp: Setpoint, now_s: f64) {
        (**self).set_setpoint(sp, now_s)
    }
    fn set_armed(&mut self, armed: bool) -> Result<(), String> {
        (**self).set_armed(armed)
    }
    fn set_mode(&mut self, mode: Mode) {
        (**self).set_mode(mode)
    }
    fn observe(&self) -> Observation {
        (**self).observe()
    }
    fn take_events(&mut self) -> Vec<SimEvent> {
        (**self).take_events()
    }
}
