//! What the MAVLink vehicle needs from the simulated airship: the [`Plant`] trait. The vehicle
//! code knows nothing of the dynamics; the simulator implements this trait (and the tests use
//! a small kinematic test double).

pub use crate::controller::{SurgeAuthority, VelocityCommand};
use crate::sim::Simulator;
pub use crate::sim::{Mode, Observation, Setpoint, SimEvent};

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
    /// A body-frame ground-velocity command instead (the `ardupilot-blimp` profile's
    /// VELOCITY), received at simulation time `now_s`.
    fn set_velocity(&mut self, cmd: VelocityCommand, now_s: f64);
    /// Arm or disarm; `Err` says why it was refused.
    fn set_armed(&mut self, armed: bool) -> Result<(), String>;
    fn set_mode(&mut self, mode: Mode);
    /// What hold mode flies from the next step (the autopilot's station keeping, given every
    /// step), instead of zero airspeed at the hold height; forgotten at a mode change.
    fn set_hold_targets(&mut self, targets: Setpoint);
    /// Held on the mast (`true`: the vehicle does not move at all) or let go.
    fn set_moored(&mut self, moored: bool);
    /// The steady airspeeds along its heading the vehicle can hold against its drag, forward
    /// and backward: the authority a hold has against the wind.
    fn surge_authority(&self) -> SurgeAuthority;
    fn observe(&self) -> Observation;
    /// Events since the last call.
    fn take_events(&mut self) -> Vec<SimEvent>;
    /// The mission's site and the terrain's height (AMSL) at its anchor: the frame the
    /// plant's positions are in (none: a local frame tied to nothing).
    fn site(&self) -> Option<(leeway::mission::Site, f64)> {
        None
    }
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
    fn set_velocity(&mut self, cmd: VelocityCommand, now_s: f64) {
        (**self).set_velocity(cmd, now_s)
    }
    fn set_armed(&mut self, armed: bool) -> Result<(), String> {
        (**self).set_armed(armed)
    }
    fn set_mode(&mut self, mode: Mode) {
        (**self).set_mode(mode)
    }
    fn set_hold_targets(&mut self, targets: Setpoint) {
        (**self).set_hold_targets(targets)
    }
    fn set_moored(&mut self, moored: bool) {
        (**self).set_moored(moored)
    }
    fn surge_authority(&self) -> SurgeAuthority {
        (**self).surge_authority()
    }
    fn observe(&self) -> Observation {
        (**self).observe()
    }
    fn take_events(&mut self) -> Vec<SimEvent> {
        (**self).take_events()
    }
    fn site(&self) -> Option<(leeway::mission::Site, f64)> {
        (**self).site()
    }
}

/// The bundled 6-DOF simulator is the plant the `leeway-sitl` binary flies.
impl Plant for Simulator {
    fn step(&mut self) {
        Simulator::step(self)
    }
    fn dt(&self) -> f64 {
        Simulator::dt(self)
    }
    fn time_s(&self) -> f64 {
        Simulator::time_s(self)
    }
    fn set_setpoint(&mut self, sp: Setpoint, now_s: f64) {
        Simulator::set_setpoint(self, sp, now_s)
    }
    fn set_velocity(&mut self, cmd: VelocityCommand, now_s: f64) {
        Simulator::set_velocity(self, cmd, now_s)
    }
    fn set_armed(&mut self, armed: bool) -> Result<(), String> {
        Simulator::set_armed(self, armed).map_err(|e| e.to_string())
    }
    fn set_mode(&mut self, mode: Mode) {
        Simulator::set_mode(self, mode)
    }
    fn set_hold_targets(&mut self, targets: Setpoint) {
        Simulator::set_hold_targets(self, targets)
    }
    fn set_moored(&mut self, moored: bool) {
        Simulator::set_moored(self, moored)
    }
    fn surge_authority(&self) -> SurgeAuthority {
        Simulator::surge_authority(self)
    }
    fn observe(&self) -> Observation {
        Simulator::observe(self)
    }
    fn take_events(&mut self) -> Vec<SimEvent> {
        Simulator::take_events(self)
    }
    fn site(&self) -> Option<(leeway::mission::Site, f64)> {
        Simulator::site(self)
    }
}
