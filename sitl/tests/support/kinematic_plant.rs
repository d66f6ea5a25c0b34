//! TEST DOUBLE, not a model of any airship: a kinematic plant for testing the MAVLink vehicle.
//! Surge and yaw rate follow the setpoint through first-order lags, height through a lag on z,
//! position integrates surge along the heading plus a constant wind. Flat ground at 0 m, a
//! square area of ±`half_size` metres, a setpoint timeout of 3 s. Disarmed it does not move
//! (so a mast changes nothing); in hold it flies the hold targets it is given, if any; its surge
//! authority is `top_airspeed` (1 m/s) both ways. Used by the vehicle's unit tests (through `#[path]`)
//! and by the integration tests.

use super::plant::{Mode, Observation, Plant, Setpoint, SimEvent, SurgeAuthority, VelocityCommand};

pub struct KinematicPlant {
    pub dt: f64,
    pub t: f64,
    pub pos: [f64; 3],
    pub yaw: f64,
    pub surge: f64,
    pub yaw_rate: f64,
    pub wind: [f64; 3],
    pub half_size: f64,
    pub tau_surge: f64,
    pub tau_yaw_rate: f64,
    pub tau_z: f64,
    pub setpoint_timeout_s: f64,
    pub top_airspeed: f64,
    /// The hold targets given for this step (none: zero airspeed at the hold height).
    hold_targets: Option<Setpoint>,
    armed: bool,
    mode: Mode,
    crashed: bool,
    outside: bool,
    setpoint: Option<(Setpoint, f64)>,
    hold_z: f64,
    timed_out: bool,
    events: Vec<SimEvent>,
    /// The site its positions are anchored at, and the ground's height there (none: a
    /// frame tied to nothing).
    pub site: Option<(leeway::mission::Site, f64)>,
}

impl KinematicPlant {
    /// At `(x, y)` `height` metres up, heading `yaw` rad, in a steady `wind`.
    pub fn new(x: f64, y: f64, height: f64, yaw: f64, wind: [f64; 3]) -> Self {
        KinematicPlant {
            dt: 0.02,
            t: 0.0,
            pos: [x, y, -height],
            yaw,
            surge: 0.0,
            yaw_rate: 0.0,
            wind,
            half_size: 1000.0,
            tau_surge: 2.0,
            tau_yaw_rate: 0.5,
            tau_z: 3.0,
            setpoint_timeout_s: 3.0,
            top_airspeed: 1.0,
            hold_targets: None,
            armed: false,
            mode: Mode::Hold,
            crashed: false,
            outside: false,
            setpoint: None,
            hold_z: -height,
            timed_out: false,
            events: Vec::new(),
            site: None,
        }
    }
}

impl Plant for KinematicPlant {
    fn step(&mut self) {
        let dt = self.dt;
        self.t += dt;
        if self.crashed {
            return;
        }
        let (u_cmd, r_cmd, z_cmd) = match (self.armed, self.mode, self.setpoint) {
            (true, Mode::Guided, Some((sp, at))) => {
                if self.t - at > self.setpoint_timeout_s {
                    if !self.timed_out {
                        self.timed_out = true;
                        self.events.push(SimEvent::SetpointTimeout);
                    }
                    (0.0, 0.0, self.pos[2])
                } else {
                    (sp.surge_mps, sp.yaw_rate_rad_s, sp.z_ned_m)
                }
            }
            (true, Mode::Hold, _) if self.hold_targets.is_some() => {
                let t = self.hold_targets.expect("matched");
                (
                    t.surge_mps.clamp(-self.top_airspeed, self.top_airspeed),
                    t.yaw_rate_rad_s,
                    t.z_ned_m,
                )
            }
            (true, _, _) => (0.0, 0.0, self.hold_z),
            (false, _, _) => (0.0, 0.0, self.pos[2]),
        };
        self.surge += (u_cmd - self.surge) * dt / self.tau_surge;
        self.yaw_rate += (r_cmd - self.yaw_rate) * dt / self.tau_yaw_rate;
        self.yaw += self.yaw_rate * dt;
        self.yaw = (self.yaw + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        let vz = if self.armed {
            (z_cmd - self.pos[2]) / self.tau_z
        } else {
            0.0
        };
        let moving = if self.armed { 1.0 } else { 0.0 };
        self.pos[0] += (self.surge * self.yaw.cos() + moving * self.wind[0]) * dt;
        self.pos[1] += (self.surge * self.yaw.sin() + moving * self.wind[1]) * dt;
        self.pos[2] += vz * dt;
        if self.pos[2] > 0.0 {
            self.crashed = true;
            self.events.push(SimEvent::Crashed {
                x: self.pos[0],
                y: self.pos[1],
                z: self.pos[2],
            });
        }
        let out = self.pos[0].abs() > self.half_size || self.pos[1].abs() > self.half_size;
        if out && !self.outside {
            self.events.push(SimEvent::LeftArea {
                x: self.pos[0],
                y: self.pos[1],
            });
        }
        self.outside = out;
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn time_s(&self) -> f64 {
        self.t
    }

    fn set_setpoint(&mut self, sp: Setpoint, now_s: f64) {
        self.setpoint = Some((sp, now_s));
        self.timed_out = false;
    }

    /// The ground velocity along the heading by cancelling the wind's part along it; the
    /// climb rate by a height target `tau_z` seconds of climb away (sideways: not held).
    fn set_velocity(&mut self, v: VelocityCommand, now_s: f64) {
        let along = self.wind[0] * self.yaw.cos() + self.wind[1] * self.yaw.sin();
        let sp = Setpoint {
            surge_mps: v.forward_mps - along,
            yaw_rate_rad_s: v.yaw_rate_rad_s,
            z_ned_m: self.pos[2] - v.up_mps * self.tau_z,
        };
        self.set_setpoint(sp, now_s);
    }

    fn set_armed(&mut self, armed: bool) -> Result<(), String> {
        if armed && self.crashed {
            return Err("crashed: cannot arm".into());
        }
        if armed && !self.armed {
            self.hold_z = self.pos[2];
        }
        self.armed = armed;
        Ok(())
    }

    fn set_mode(&mut self, mode: Mode) {
        if mode == Mode::Hold {
            self.hold_z = self.pos[2];
        }
        if mode != self.mode {
            self.hold_targets = None;
        }
        self.mode = mode;
    }

    fn set_hold_targets(&mut self, targets: Setpoint) {
        if self.mode == Mode::Hold {
            self.hold_targets = Some(targets);
        }
    }

    /// Disarmed it never moves: on the mast or not, nothing changes.
    fn set_moored(&mut self, _moored: bool) {}

    fn surge_authority(&self) -> SurgeAuthority {
        SurgeAuthority {
            forward_mps: self.top_airspeed,
            reverse_mps: self.top_airspeed,
        }
    }

    fn observe(&self) -> Observation {
        let (s, c) = self.yaw.sin_cos();
        let vel = [
            self.surge * c + self.wind[0],
            self.surge * s + self.wind[1],
            0.0,
        ];
        Observation {
            time_s: self.t,
            position_ned: self.pos,
            velocity_ned: vel,
            attitude_rpy: [0.0, 0.0, self.yaw],
            body_rates: [0.0, 0.0, self.yaw_rate],
            airspeed_body: [self.surge, 0.0, 0.0],
            wind_ned: self.wind,
            height_agl: -self.pos[2],
            terrain_height: 0.0,
            armed: self.armed,
            mode: self.mode,
            crashed: self.crashed,
            outside_area: self.outside,
            actuators: Default::default(),
            actuator_commands: Default::default(),
            setpoint: self.setpoint.map_or(
                Setpoint {
                    surge_mps: 0.0,
                    yaw_rate_rad_s: 0.0,
                    z_ned_m: self.pos[2],
                },
                |(sp, _)| sp,
            ),
        }
    }

    fn take_events(&mut self) -> Vec<SimEvent> {
        std::mem::take(&mut self.events)
    }
    fn site(&self) -> Option<(leeway::mission::Site, f64)> {
        self.site
    }
}
