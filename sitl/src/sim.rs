//! The stepping simulator: the airship ([`crate::dynamics`]), its flight controller
//! ([`crate::controller`]), the wind ([`crate::wind`]) and the mission's terrain and area, on a
//! fixed step (RK4, 100 Hz by default) of simulation time. No clocks, sockets or threads: the
//! MAVLink vehicle drives it.
//!
//! Behaviour a user of a real autopilot expects, and which this file fixes:
//! - The vehicle starts disarmed in [`Mode::Hold`], at the start point at cruise height above
//!   ground, at rest relative to the air (so it drifts with the wind from the first step).
//! - Disarmed: no thrust and no tail force (the vector servo stays where it was); the hull
//!   drifts with the wind. Arming resets the controller's integrals.
//! - Hold (or guided with no setpoint for `controller.setpoint_timeout_s` of simulation time):
//!   zero air-relative surge, zero yaw rate, keep the height at which hold began; or, in hold
//!   mode, the targets the autopilot gives each step ([`Simulator::set_hold_targets`]: the
//!   MAVLink vehicle's station keeping), forgotten at a mode change.
//! - Moored ([`Simulator::set_moored`], the MAVLink vehicle until it is first armed): held on
//!   its mast, the vehicle does not move at all; the clock runs and the wind at it is measured
//!   as a vane on the mast would. Off by default (the in-process flights arm at once).
//!   The timeout raises [`SimEvent::SetpointTimeout`] once; a new setpoint resumes guided.
//!   Entering guided with no setpoint younger than the timeout holds until one arrives.
//! - The vehicle's outline touching the terrain is a crash: 17 points on the hull (its lower
//!   half, nose and tail), the gondola's bottom corners, the thruster pods and the fin tips
//!   (the lower fin and the gondola reach 0.3 m below the hull). The vehicle stops, [`SimEvent::Crashed`] says where, and nothing moves any more;
//!   `step` only runs the clock on, so the flight controller keeps reporting the wreck (in
//!   `MAV_STATE_EMERGENCY`) as a real one does.
//! - Leaving the mission's x-y area raises [`SimEvent::LeftArea`]; coming back, a
//!   [`SimEvent::Text`].
//! - The wind is evaluated once per step at the centre of buoyancy (mean model plus optional
//!   Dryden gusts), with the mean field's acceleration following the air,
//!   `Dv_w/Dt = (v_w·∇) v_w` (one more look-up half a metre downwind), which pushes on the hull
//!   ([`crate::dynamics::nonlinear`]). Buoyancy follows the air density at the hull's height
//!   (`air.lapse`), the vehicle weighed off at its start point.
//! - The flight controller measures the air-relative surge and sway with the parameter file's
//!   air-data errors (`[air_data]`: a per-flight bias and Gauss-Markov noise, seeded); the wind
//!   it reports is ground velocity minus that measured air velocity, plus optional Gaussian
//!   noise per axis (`wind_noise_mps`).

use crate::controller::{FlightController, Measured, VelocityCommand, VelocityHold};
use crate::dynamics::kinematics::{self, Trig};
use crate::dynamics::params::TurbulenceIntensity;
use crate::dynamics::{Actuators, AirAt, Airship, ModelKind, Params, ParamsError, State};
use crate::wind::{
    vtk, AnalyticConfig, AnalyticWind, Dryden, MeanWind, TruthWind, UniformWind, WindError,
};
use leeway::mission::Mission;
use leeway::terrain::{HeightMap, Terrain};
use nalgebra::{Vector3, Vector6};
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::sync::Arc;

/// What the flight controller tracks in guided mode: the setpoint contract's own type (surge
/// airspeed m/s, yaw rate rad/s positive turning right, local NED z m), as the companion
/// streams it, the MAVLink vehicle decodes it and the controller tracks it.
pub use leeway::link::setpoint::BodySetpoint as Setpoint;

/// Flight mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Zero surge, zero yaw rate, keep height.
    #[default]
    Hold,
    /// Track the last setpoint.
    Guided,
}

/// Everything the vehicle reports at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    pub time_s: f64,
    /// Centre of buoyancy, local NED, m.
    pub position_ned: [f64; 3],
    /// Ground-relative velocity, local NED, m/s.
    pub velocity_ned: [f64; 3],
    /// Roll, pitch, yaw, rad (yaw in `(-π, π]`).
    pub attitude_rpy: [f64; 3],
    /// `p, q, r`, rad/s.
    pub body_rates: [f64; 3],
    /// Air-relative body velocity `u, v, w`, m/s (true wind, gusts included).
    pub airspeed_body: [f64; 3],
    /// The MEASURED wind at the vehicle (with the configured noise): air velocity towards, NED.
    pub wind_ned: [f64; 3],
    /// Height of the CB above the terrain below it, and that terrain's height, m.
    pub height_agl: f64,
    pub terrain_height: f64,
    pub armed: bool,
    pub mode: Mode,
    pub crashed: bool,
    pub outside_area: bool,
    /// Actual (lagged) actuator values: thrust N, vector angle rad, tail N.
    pub actuators: Actuators,
    /// The commands the flight controller sent this step.
    pub actuator_commands: Actuators,
    /// The targets being tracked (the hold targets in hold or after a timeout).
    pub setpoint: Setpoint,
}

/// Something worth telling the ground station (STATUSTEXT).
#[derive(Debug, Clone, PartialEq)]
pub enum SimEvent {
    SetpointTimeout,
    /// Where the hull touched the ground (the contact point), local NED.
    Crashed {
        x: f64,
        y: f64,
        z: f64,
    },
    LeftArea {
        x: f64,
        y: f64,
    },
    Text(String),
}

/// The texts the vehicle says in STATUSTEXT (at most 50 characters for positions within
/// ±99 km). Ground stations and the companion read them: a crash's says `CRASH`.
impl std::fmt::Display for SimEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimEvent::SetpointTimeout => write!(f, "setpoint timeout: holding"),
            SimEvent::Crashed { x, y, z } => write!(f, "CRASH at x={x:.1} y={y:.1} z={z:.1}"),
            SimEvent::LeftArea { x, y } => write!(f, "left mission area at x={x:.1} y={y:.1}"),
            SimEvent::Text(t) => write!(f, "{t}"),
        }
    }
}

/// Start pose: x, y (local, m) and heading (degrees from north towards east).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartPose {
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
}

impl From<&leeway::mission::Start> for StartPose {
    fn from(s: &leeway::mission::Start) -> StartPose {
        StartPose {
            x: s.x,
            y: s.y,
            heading_deg: s.heading_deg,
        }
    }
}

/// Everything a simulation needs.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Terrain, area (the grid's x-y extent) and cruise height come from here.
    pub mission: Mission,
    pub params: Params,
    pub wind: TruthWind,
    /// Add Dryden turbulence (low-altitude form) to the mean wind.
    pub turbulence: bool,
    pub start: StartPose,
    /// Seed of the turbulence and of the wind-measurement noise.
    pub seed: u64,
    /// Fixed step, s.
    pub dt_s: f64,
    pub model: ModelKind,
    /// Standard deviation of the measured-wind noise per axis, m/s.
    pub wind_noise_mps: f64,
}

impl SimConfig {
    /// Defaults: `blimp-5m.toml`, calm air, no turbulence, 100 Hz, nonlinear model, no noise,
    /// seed 0.
    pub fn new(mission: Mission, start: StartPose) -> SimConfig {
        SimConfig {
            mission,
            params: Params::default(),
            wind: TruthWind::Uniform {
                speed: 0.0,
                towards_deg: 0.0,
                up_mps: 0.0,
            },
            turbulence: false,
            start,
            seed: 0,
            dt_s: 0.01,
            model: ModelKind::Nonlinear,
            wind_noise_mps: 0.0,
        }
    }
}

/// Errors building or commanding a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Params(#[from] ParamsError),
    #[error(transparent)]
    Wind(#[from] WindError),
    #[error("simulation config: `{field}` {expected}")]
    Config {
        field: &'static str,
        expected: &'static str,
    },
    #[error("cannot arm: the vehicle has crashed")]
    Crashed,
}

/// Body-frame points of the vehicle's outline checked against the terrain: the hull
/// ([`hull_points`]), then the gondola's four bottom corners, the two thruster pods (on the
/// thrust line, outboard of the gondola) and the fin tips (lower fin and both side fins, at the
/// leading and trailing ends of a tip chord as long as the span).
pub fn outline_points(p: &Params) -> Vec<Vector3<f64>> {
    let (a, b) = p.semi_axes();
    let mut pts = hull_points(a, b);
    let g = &p.gondola;
    let x0 = p.thrusters.x_m;
    for sx in [-0.5, 0.5] {
        for sy in [-0.5, 0.5] {
            pts.push(Vector3::new(
                x0 + sx * g.length_m,
                sy * g.width_m,
                g.bottom_below_cb_m,
            ));
        }
    }
    for sy in [-1.0, 1.0] {
        pts.push(Vector3::new(
            x0,
            sy * (g.width_m / 2.0 + g.pod_outboard_m),
            p.thrusters.z_m,
        ));
    }
    let xf = p.fins.x_m;
    let span = p.fins.span_m;
    let rho = b * (1.0 - (xf / a).powi(2)).max(0.0).sqrt();
    for dx in [-0.5 * span, 0.5 * span] {
        let x = (xf + dx).clamp(-a, a);
        pts.push(Vector3::new(x, 0.0, rho + span));
        pts.push(Vector3::new(x, rho + span, 0.0));
        pts.push(Vector3::new(x, -(rho + span), 0.0));
    }
    pts
}

/// Body-frame points on the hull checked against the terrain: the bottom centre first (it
/// touches first in level flight), the nose and the tail, then rings of three points on the
/// lower half (straight down and 60° to either side) at five stations along the hull.
fn hull_points(a: f64, b: f64) -> Vec<Vector3<f64>> {
    let mut pts = vec![
        Vector3::new(0.0, 0.0, b),
        Vector3::new(a, 0.0, 0.0),
        Vector3::new(-a, 0.0, 0.0),
    ];
    for fx in [-0.95, -0.6, 0.0, 0.6, 0.95] {
        let x = fx * a;
        let rho = b * (1.0f64 - fx * fx).sqrt();
        for beta in [90.0f64, 30.0, 150.0] {
            if fx == 0.0 && beta == 90.0 {
                continue; // the bottom centre, already first
            }
            let (s, c) = beta.to_radians().sin_cos();
            pts.push(Vector3::new(x, rho * c, rho * s));
        }
    }
    pts
}

/// The simulator.
pub struct Simulator {
    ship: Airship,
    controller: FlightController,
    state: State,
    /// The sines and cosines of `state.euler`, computed once each time the attitude changes
    /// (after every step) and shared by every rotation of that state: the controller's
    /// measurements, the gusts, the reported wind, the terrain check, the observation and the
    /// first RK4 stage. Carried from step to step by angle sums, anchored to the library's
    /// `sin_cos` every [`TRIG_ANCHOR_STEPS`] steps: within a few rounding errors of
    /// `Trig::new(&state.euler)`.
    trig: Trig,
    time: f64,
    steps: u64,
    dt: f64,
    mode: Mode,
    armed: bool,
    setpoint: Setpoint,
    /// A ground-velocity command instead of the setpoint (the `ardupilot-blimp` profile's
    /// VELOCITY and LOITER), and its hold ([`crate::controller::velocity_hold`]).
    velocity: Option<VelocityCommand>,
    velocity_hold: VelocityHold,
    /// What hold mode flies this step instead of zero airspeed (station keeping).
    hold_targets: Option<Setpoint>,
    /// Held on its mast: nothing moves.
    moored: bool,
    last_setpoint_s: f64,
    timed_out: bool,
    hold_z: f64,
    targets: Setpoint,
    commands: Actuators,
    crashed: bool,
    outside: bool,
    events: Vec<SimEvent>,
    terrain: Arc<Terrain>,
    area: [f64; 4],
    wind: Arc<dyn MeanWind>,
    field_range: Option<[[f64; 2]; 3]>,
    outside_field: bool,
    turbulence: Option<Dryden>,
    wind_true: Vector3<f64>,
    /// The mean field's acceleration following the air at the vehicle this step.
    wind_accel: Vector3<f64>,
    /// The free stream's wind at 20 ft and its direction, when the gusts scale with it.
    free_stream: Option<Vector3<f64>>,
    /// Height where the vehicle was weighed off (its start), m.
    trim_height: f64,
    buoyancy: f64,
    air_data: AirDataError,
    wind_measured: Vector3<f64>,
    noise: Option<(StdRng, Normal<f64>)>,
    hull: Vec<Vector3<f64>>,
    /// Step index at which the hull is next checked against the terrain.
    next_contact_check: u64,
    timeout_s: f64,
    /// The mission's site (its frame's anchor on the Earth), if it has one.
    site: Option<leeway::mission::Site>,
}

/// How many steps the attitude's sines and cosines are carried from step to step by angle
/// sums ([`Trig::near`]) before they are taken afresh from the library: each carry adds at most
/// about one rounding error, so they are never more than a few units in the last place from
/// the library's, and 15 steps in 16 cost no `sin_cos`.
const TRIG_ANCHOR_STEPS: u64 = 16;

/// Fastest the hull's clearance above the terrain can shrink, m/s: a blimp at up to 3 m/s over
/// slopes up to ~2.3. Between terrain checks the clearance is assumed to shrink no faster.
const MAX_CLOSING_SPEED: f64 = 10.0;

impl std::fmt::Debug for Simulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulator")
            .field("time", &self.time)
            .field("state", &self.state)
            .field("mode", &self.mode)
            .field("armed", &self.armed)
            .finish_non_exhaustive()
    }
}

/// Distance downwind of the vehicle of the second look-up that gives the mean field's
/// acceleration `(v_w·∇) v_w`, m: a quarter of the CFD grid's 2 m spacing would resolve more
/// than the field holds; half a metre averages the piecewise-linear field's kinks a little.
const ADVECTION_STEP_M: f64 = 0.5;

/// The air-data errors of one flight: a fixed bias and a Gauss-Markov noise on the measured
/// air-relative surge and sway ([`crate::dynamics::params::AirData`]).
#[derive(Debug, Clone)]
struct AirDataError {
    bias: [f64; 2],
    noise: [f64; 2],
    sigma: f64,
    time_s: f64,
    rng: Option<StdRng>,
}

impl AirDataError {
    fn new(p: &crate::dynamics::params::AirData, seed: u64) -> AirDataError {
        let mut rng = StdRng::seed_from_u64(seed ^ 0xA1DA_7A00_5EED_0001);
        let std = rand_distr::StandardNormal;
        let mut draw = |s: f64| -> f64 {
            let n: f64 = std.sample(&mut rng);
            s * n
        };
        let bias = [draw(p.bias_mps), draw(p.bias_mps)];
        // The noise starts in its stationary distribution.
        let noise = [draw(p.noise_mps), draw(p.noise_mps)];
        AirDataError {
            bias,
            noise,
            sigma: p.noise_mps,
            time_s: p.noise_time_s,
            rng: (p.noise_mps > 0.0).then_some(rng),
        }
    }

    /// Advance the noise by `dt` (exact discretisation of the first-order process).
    fn step(&mut self, dt: f64) {
        let Some(rng) = self.rng.as_mut() else {
            return;
        };
        let a = (-dt / self.time_s).exp();
        let k = self.sigma * (1.0 - a * a).sqrt();
        for n in &mut self.noise {
            let w: f64 = rand_distr::StandardNormal.sample(rng);
            *n = a * *n + k * w;
        }
    }

    /// The error on `[surge, sway]` now, m/s.
    fn error(&self) -> [f64; 2] {
        [self.bias[0] + self.noise[0], self.bias[1] + self.noise[1]]
    }
}

/// A mean wind built once and shared by many simulations of one mission: a worker flying
/// hundreds of flights parses a 10 MB CFD field once, not once per flight.
#[derive(Clone)]
pub struct LoadedWind {
    wind: Arc<dyn MeanWind>,
    /// The data range of a gridded field, `[north, east, height]`.
    field_range: Option<[[f64; 2]; 3]>,
    /// The free stream: the mean wind at 20 ft above ground along the area's upwind edge.
    free_stream: Vector3<f64>,
}

impl std::fmt::Debug for LoadedWind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoadedWind")
            .field("field_range", &self.field_range)
            .finish_non_exhaustive()
    }
}

impl LoadedWind {
    /// Build the mean wind of `spec` over `mission`'s terrain and area; a field file is read
    /// and checked to cover the flight volume (the area, from the ground to twice the cruise
    /// height).
    pub fn load(spec: &TruthWind, mission: &Mission) -> Result<LoadedWind, WindError> {
        let m = mission;
        let area = [m.grid.x.lo, m.grid.x.hi, m.grid.y.lo, m.grid.y.hi];
        let mut field_range = None;
        let wind: Arc<dyn MeanWind> = match spec {
            TruthWind::Uniform {
                speed,
                towards_deg,
                up_mps,
            } => {
                let mut w = UniformWind::new(*speed, *towards_deg);
                w.velocity_ned.z = -up_mps;
                Arc::new(w)
            }
            TruthWind::Analytic { speed, towards_deg } => Arc::new(AnalyticWind::new(
                Arc::new(m.terrain.clone()) as Arc<dyn HeightMap>,
                *speed,
                *towards_deg,
                area,
                AnalyticConfig::default(),
            )),
            TruthWind::Field { path } | TruthWind::ScaledField { path, .. } => {
                let mut g = vtk::read(path)?;
                if let TruthWind::ScaledField { scale, .. } = spec {
                    for v in &mut g.data {
                        *v = v.map(|c| c * scale);
                    }
                }
                g.check_covers(
                    &path.display().to_string(),
                    &m.terrain,
                    area,
                    [0.0, 2.0 * m.vehicle.cruise_agl],
                )?;
                g.follow_terrain(&m.terrain);
                field_range = Some([g.range(0), g.range(1), g.range(2)]);
                Arc::new(g)
            }
        };
        let free_stream = free_stream(wind.as_ref(), &m.terrain, area);
        Ok(LoadedWind {
            wind,
            field_range,
            free_stream,
        })
    }

    /// The free stream (see [`free_stream`]).
    pub fn free_stream(&self) -> Vector3<f64> {
        self.free_stream
    }

    /// The mean air velocity (towards, local NED) at `(x, y, z_ned)`.
    pub fn wind_ned(&self, x: f64, y: f64, z_ned: f64) -> Vector3<f64> {
        self.wind.wind_ned(x, y, z_ned)
    }
}

/// The free stream of `wind` over `area`: the mean of the wind at 20 ft above the ground along
/// the area's upwind edge, i.e. at the boundary points (every 5 m) whose outward normal faces
/// into the area-mean wind (`n·ŵ < −0.5`). The area mean is taken over a 5 m grid at 20 ft.
pub fn free_stream(wind: &dyn MeanWind, terrain: &Terrain, area: [f64; 4]) -> Vector3<f64> {
    const W20_AGL_M: f64 = 20.0 * 0.3048;
    let at = |x: f64, y: f64| wind.wind_ned(x, y, -(terrain.height(x, y) + W20_AGL_M));
    let steps = |lo: f64, hi: f64| {
        let n = ((hi - lo) / 5.0).ceil().max(1.0) as usize;
        (0..=n).map(move |k| lo + (hi - lo) * k as f64 / n as f64)
    };
    let mut mean = Vector3::zeros();
    let mut n = 0.0;
    for x in steps(area[0], area[1]) {
        for y in steps(area[2], area[3]) {
            mean += at(x, y);
            n += 1.0;
        }
    }
    let dir = mean.xy() / n;
    if dir.norm() < 1e-9 {
        return Vector3::zeros();
    }
    let dir = dir / dir.norm();
    let mut sum = Vector3::zeros();
    let mut count = 0.0;
    let edges = [
        ([-1.0, 0.0], area[0], true),
        ([1.0, 0.0], area[1], true),
        ([0.0, -1.0], area[2], false),
        ([0.0, 1.0], area[3], false),
    ];
    for (normal, at_v, is_x) in edges {
        if normal[0] * dir[0] + normal[1] * dir[1] >= -0.5 {
            continue;
        }
        let along = if is_x {
            steps(area[2], area[3])
                .map(|y| (at_v, y))
                .collect::<Vec<_>>()
        } else {
            steps(area[0], area[1]).map(|x| (x, at_v)).collect()
        };
        for (x, y) in along {
            sum += at(x, y);
            count += 1.0;
        }
    }
    sum / count
}

/// Refuse a configuration the simulator cannot fly, naming the field: a step outside
/// (0, 0.1] s, a negative or non-finite noise, a start that is not finite, or a cruise height
/// that would start the vehicle's `outline` in the ground.
fn check_config(cfg: &SimConfig, outline: &[Vector3<f64>]) -> Result<(), SimError> {
    let bad = |field, expected| Err(SimError::Config { field, expected });
    if !(cfg.dt_s.is_finite() && cfg.dt_s > 0.0 && cfg.dt_s <= 0.1) {
        return bad("dt_s", "must be in (0, 0.1] seconds");
    }
    if !(cfg.wind_noise_mps.is_finite() && cfg.wind_noise_mps >= 0.0) {
        return bad("wind_noise_mps", "must be a non-negative number");
    }
    let s = cfg.start;
    if !(s.x.is_finite() && s.y.is_finite() && s.heading_deg.is_finite()) {
        return bad("start", "must be finite x, y and heading");
    }
    let cruise = cfg.mission.vehicle.cruise_agl;
    let lowest = outline.iter().map(|p| p[2]).fold(0.0, f64::max);
    if !(cruise.is_finite() && cruise > lowest) {
        return bad(
            "mission.vehicle.cruise_agl",
            "must exceed the depth of the vehicle's lowest point below its centre of buoyancy (it would start in the ground)",
        );
    }
    Ok(())
}

/// The state a flight starts in: at `cfg.start`, level, at cruise height above the ground
/// there, at rest relative to the air (so it drifts with the wind from the first step).
fn initial_state(cfg: &SimConfig, terrain: &Terrain, wind: &dyn MeanWind) -> State {
    let (start, cruise) = (cfg.start, cfg.mission.vehicle.cruise_agl);
    let ground = terrain.height(start.x, start.y);
    let position = Vector3::new(start.x, start.y, -(ground + cruise));
    let euler = Vector3::new(
        0.0,
        0.0,
        kinematics::wrap_pi(start.heading_deg.to_radians()),
    );
    let wind0 = wind.wind_ned(position[0], position[1], position[2]);
    let wb = kinematics::body_to_ned(&euler).transpose() * wind0;
    State {
        position_ned: position,
        euler,
        nu: Vector6::new(wb[0], wb[1], wb[2], 0.0, 0.0, 0.0),
        actuators: Actuators::default(),
    }
}

/// The measured wind's noise source (seeded from the flight's seed), none without noise.
fn wind_noise(cfg: &SimConfig) -> Result<Option<(StdRng, Normal<f64>)>, SimError> {
    if cfg.wind_noise_mps <= 0.0 {
        return Ok(None);
    }
    let n = Normal::new(0.0, cfg.wind_noise_mps).map_err(|_| SimError::Config {
        field: "wind_noise_mps",
        expected: "must be a non-negative number",
    })?;
    Ok(Some((
        StdRng::seed_from_u64(cfg.seed.wrapping_add(0x9E37_79B9_7F4A_7C15)),
        n,
    )))
}

impl Simulator {
    /// Build a simulation; the wind of `cfg.wind` is loaded (a field file read) here.
    pub fn new(cfg: SimConfig) -> Result<Simulator, SimError> {
        Simulator::build(cfg, None)
    }

    /// Build a simulation flying in `wind`, loaded before from `cfg.wind` over the same
    /// mission ([`LoadedWind::load`]); `cfg.wind` itself is not read again.
    pub fn with_wind(cfg: SimConfig, wind: &LoadedWind) -> Result<Simulator, SimError> {
        Simulator::build(cfg, Some(wind))
    }

    /// The simulator of `cfg`, checked first, flying in `shared` (or in `cfg.wind`, loaded
    /// here).
    fn build(cfg: SimConfig, shared: Option<&LoadedWind>) -> Result<Simulator, SimError> {
        let outline = outline_points(&cfg.params);
        check_config(&cfg, &outline)?;
        let m = &cfg.mission;
        let area = [m.grid.x.lo, m.grid.x.hi, m.grid.y.lo, m.grid.y.hi];
        let terrain = Arc::new(m.terrain.clone());
        let loaded = match shared {
            Some(w) => w.clone(),
            None => LoadedWind::load(&cfg.wind, m)?,
        };
        let (wind, field_range, free_stream) =
            (loaded.wind, loaded.field_range, loaded.free_stream);
        let ship = Airship::new(cfg.params, cfg.model, m.vehicle.v_x0);
        let controller = FlightController::new(&ship.derived);
        let state = initial_state(&cfg, terrain.as_ref(), wind.as_ref());
        let position = state.position_ned;
        let wind0 = wind.wind_ned(position[0], position[1], position[2]);
        let hold = Setpoint {
            surge_mps: 0.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: position[2],
        };
        let free_stream = (cfg.params.turbulence.intensity == TurbulenceIntensity::FreeStream)
            .then_some(free_stream);
        let air_data = AirDataError::new(&cfg.params.air_data, cfg.seed);
        let buoyancy = ship.derived.buoyancy;
        let mut sim = Simulator {
            site: m.site,
            timeout_s: ship.params().controller.setpoint_timeout_s,
            ship,
            controller,
            trig: Trig::new(&state.euler),
            state,
            time: 0.0,
            steps: 0,
            dt: cfg.dt_s,
            mode: Mode::Hold,
            armed: false,
            setpoint: hold,
            velocity: None,
            velocity_hold: VelocityHold::default(),
            hold_targets: None,
            moored: false,
            last_setpoint_s: 0.0,
            timed_out: false,
            hold_z: position[2],
            targets: hold,
            commands: Actuators::default(),
            crashed: false,
            outside: false,
            events: Vec::new(),
            terrain,
            area,
            wind,
            field_range,
            outside_field: false,
            turbulence: cfg.turbulence.then(|| Dryden::new(cfg.seed)),
            wind_true: wind0,
            wind_accel: Vector3::zeros(),
            free_stream,
            trim_height: -position[2],
            buoyancy,
            air_data,
            wind_measured: wind0,
            noise: wind_noise(&cfg)?,
            hull: outline,
            next_contact_check: 0,
        };
        sim.outside = !sim.inside_area();
        if sim.outside {
            sim.events.push(SimEvent::LeftArea {
                x: cfg.start.x,
                y: cfg.start.y,
            });
        }
        Ok(sim)
    }

    /// The mission's site and the terrain's height (AMSL) at its anchor, if it has one.
    pub fn site(&self) -> Option<(leeway::mission::Site, f64)> {
        self.site.map(|s| (s, self.terrain.height(0.0, 0.0)))
    }

    pub fn time_s(&self) -> f64 {
        self.time
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Guided mode falls back to hold after this long without a setpoint (simulation time,
    /// `controller.setpoint_timeout_s` of the parameter file, 1.5 s by default).
    pub fn setpoint_timeout_s(&self) -> f64 {
        self.timeout_s
    }

    /// The full dynamic state (for tests and tools).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// A new setpoint, received at simulation time `now_s`. Non-finite values are refused
    /// with a [`SimEvent::Text`].
    pub fn set_setpoint(&mut self, sp: Setpoint, now_s: f64) {
        if !(sp.surge_mps.is_finite() && sp.yaw_rate_rad_s.is_finite() && sp.z_ned_m.is_finite()) {
            self.events
                .push(SimEvent::Text("setpoint ignored: not finite".into()));
            return;
        }
        self.setpoint = sp;
        self.velocity = None;
        self.last_setpoint_s = if now_s.is_finite() { now_s } else { self.time };
        self.timed_out = false;
    }

    /// A body-frame ground-velocity command (ArduPilot Blimp's VELOCITY), received at
    /// simulation time `now_s`: guided mode then holds it
    /// ([`crate::controller::velocity_hold`]) instead of a setpoint, until the next setpoint;
    /// the setpoint timeout applies alike. Non-finite values are refused with a
    /// [`SimEvent::Text`].
    pub fn set_velocity(&mut self, cmd: VelocityCommand, now_s: f64) {
        let v = [
            cmd.forward_mps,
            cmd.right_mps,
            cmd.up_mps,
            cmd.yaw_rate_rad_s,
        ];
        if !v.iter().all(|x| x.is_finite()) {
            self.events
                .push(SimEvent::Text("velocity ignored: not finite".into()));
            return;
        }
        if self.velocity.is_none() {
            self.velocity_hold.reset();
        }
        self.velocity = Some(cmd);
        self.last_setpoint_s = if now_s.is_finite() { now_s } else { self.time };
        self.timed_out = false;
    }

    /// Arm or disarm. Arming a crashed vehicle is refused.
    pub fn set_armed(&mut self, armed: bool) -> Result<(), SimError> {
        if armed && self.crashed {
            return Err(SimError::Crashed);
        }
        if armed && !self.armed {
            self.controller.reset();
            self.hold_z = self.state.position_ned[2];
        }
        self.armed = armed;
        Ok(())
    }

    /// Change mode. Entering guided tracks the last setpoint only if it is fresh (younger than
    /// the timeout); otherwise the vehicle holds until a setpoint arrives (no timeout event:
    /// nothing timed out in guided mode).
    pub fn set_mode(&mut self, mode: Mode) {
        if mode != self.mode {
            self.hold_z = self.state.position_ned[2];
            self.timed_out = self.time - self.last_setpoint_s > self.timeout_s;
            self.controller.reset();
            self.hold_targets = None;
        }
        self.mode = mode;
    }

    /// The targets hold mode flies from the next step on, instead of zero airspeed at the
    /// hold height (the autopilot's station keeping gives them every step). Non-finite
    /// targets are refused with a [`SimEvent::Text`]; ignored outside hold mode.
    pub fn set_hold_targets(&mut self, t: Setpoint) {
        if !(t.surge_mps.is_finite() && t.yaw_rate_rad_s.is_finite() && t.z_ned_m.is_finite()) {
            self.events
                .push(SimEvent::Text("hold targets ignored: not finite".into()));
            return;
        }
        if self.mode == Mode::Hold {
            self.hold_targets = Some(t);
        }
    }

    /// Hold the vehicle on its mast (`true`: it stops dead where it is and moves no more) or
    /// let it go (`false`: it starts moving with the air there, airspeed zero, as every
    /// in-process flight starts: so a flight over MAVLink, released at its start, flies the
    /// same flight as the in-process one, which the eval's two ways are checked to agree on).
    pub fn set_moored(&mut self, moored: bool) {
        if moored && !self.moored {
            self.state.nu = Vector6::zeros();
            self.controller.reset();
        }
        if !moored && self.moored {
            let p = self.state.position_ned;
            let air = self.wind.wind_ned(p[0], p[1], p[2]);
            let wb = kinematics::rotation(&self.trig).transpose() * air;
            self.state.nu = Vector6::new(wb[0], wb[1], wb[2], 0.0, 0.0, 0.0);
        }
        self.moored = moored;
    }

    /// The steady airspeeds the thrusters hold against the hull's drag along its heading
    /// (the hold's authority: a wind along the heading stronger than this drifts the vehicle
    /// whatever it does; across the heading it has none, having no side force).
    pub fn surge_authority(&self) -> crate::controller::SurgeAuthority {
        self.controller.surge_authority()
    }

    /// Drain the events raised since the last call.
    pub fn take_events(&mut self) -> Vec<SimEvent> {
        std::mem::take(&mut self.events)
    }

    fn inside_area(&self) -> bool {
        let p = self.state.position_ned;
        p[0] >= self.area[0] && p[0] < self.area[1] && p[1] >= self.area[2] && p[1] < self.area[3]
    }

    /// The air-data errors of this flight on `[surge, sway]` now, m/s (zero with perfect air
    /// data).
    pub fn air_data_error(&self) -> [f64; 2] {
        self.air_data.error()
    }

    /// The air-data bias drawn for this flight on `[surge, sway]`, m/s, without the
    /// correlated noise: the truth an in-flight calibration is judged against.
    pub fn air_data_bias(&self) -> [f64; 2] {
        self.air_data.bias
    }

    /// The wind at the vehicle this step: mean model plus gusts. Also sets the mean field's
    /// acceleration following the air, `(v_w·∇) v_w`, from a second look-up
    /// [`ADVECTION_STEP_M`] downwind (steady field; frozen gusts add none).
    fn wind_here(&mut self) -> Vector3<f64> {
        let p = self.state.position_ned;
        let mean = self.wind.wind_ned(p[0], p[1], p[2]);
        let speed = mean.norm();
        self.wind_accel = if speed > 1e-6 {
            let q = p + mean * (ADVECTION_STEP_M / speed);
            (self.wind.wind_ned(q[0], q[1], q[2]) - mean) * (speed / ADVECTION_STEP_M)
        } else {
            Vector3::zeros()
        };
        if let Some(r) = self.field_range {
            let h = -p[2];
            let inside = |v: f64, a: [f64; 2]| v >= a[0] && v <= a[1];
            let out = !(inside(p[0], r[0]) && inside(p[1], r[1]) && inside(h, r[2]));
            if out && !self.outside_field {
                self.events.push(SimEvent::Text(
                    "outside the wind grid: using its edge value".into(),
                ));
            }
            self.outside_field = out;
        }
        let Some(turb) = self.turbulence.as_mut() else {
            return mean;
        };
        let ground = self.terrain.height(p[0], p[1]);
        let agl = -p[2] - ground;
        let (w20, h) = match self.free_stream {
            Some(f) => (f.xy().norm(), f.xy()),
            None => (
                self.wind
                    .wind_ned(p[0], p[1], -(ground + 20.0 * 0.3048))
                    .xy()
                    .norm(),
                mean.xy(),
            ),
        };
        let v = self.state.nu.fixed_rows::<3>(0)
            - kinematics::rotation(&self.trig).transpose() * self.wind_true;
        let g = turb.step(self.dt, v.norm(), agl, w20);
        let along = if h.norm() > 1e-6 {
            h / h.norm()
        } else {
            nalgebra::Vector2::new(1.0, 0.0)
        };
        let cross = nalgebra::Vector2::new(-along[1], along[0]);
        let horiz = along * g[0] + cross * g[1];
        mean + Vector3::new(horiz[0], horiz[1], -g[2])
    }

    /// One fixed step; once crashed, only the clock advances. The order is the flight
    /// controller's loop: the targets, the wind at the vehicle, the controller's commands
    /// from what it measures, the step of the dynamics, then what the new state reports and
    /// touches.
    pub fn step(&mut self) {
        if self.crashed {
            self.tick_clock();
            return;
        }
        if self.moored {
            self.step_moored();
            return;
        }
        self.check_setpoint_timeout();
        self.targets = self.current_targets();
        let wind = self.wind_here();
        self.wind_true = wind;
        self.commands = self.controller_commands(&wind);
        let air = AirAt {
            wind_ned: wind,
            wind_accel_ned: self.wind_accel,
            buoyancy_n: self.buoyancy_here(),
        };
        let next = self
            .ship
            .step_in_trig(&self.state, &self.trig, &air, &self.commands, self.dt);
        self.tick_clock();
        if !next.is_finite() {
            self.stop_on_numerical_failure();
            return;
        }
        self.move_to(next);
        self.wind_measured = self.measured_wind(&wind);
        if self.steps >= self.next_contact_check {
            self.check_ground();
        }
        self.check_area();
    }

    /// Time as a step count times dt: no drift from summing dt.
    fn tick_clock(&mut self) {
        self.steps += 1;
        self.time = self.steps as f64 * self.dt;
    }

    /// A step on the mast: the air flows past a vehicle that does not move; its vane reads
    /// the wind (ground velocity zero), and the controller stays reset for the release.
    fn step_moored(&mut self) {
        let wind = self.wind_here();
        self.wind_true = wind;
        self.wind_measured = wind;
        self.controller.reset();
        self.tick_clock();
    }

    /// Guided mode with no setpoint for `timeout_s` falls back to holding the height it is
    /// at, once (a new setpoint resumes guided). Checked first: it changes the targets.
    fn check_setpoint_timeout(&mut self) {
        if self.armed
            && self.mode == Mode::Guided
            && !self.timed_out
            && self.time - self.last_setpoint_s > self.timeout_s
        {
            self.timed_out = true;
            self.hold_z = self.state.position_ned[2];
            self.events.push(SimEvent::SetpointTimeout);
        }
    }

    /// What the controller tracks this step: in guided mode the setpoint, or the
    /// ground-velocity hold's targets for a velocity command; otherwise the autopilot's hold
    /// targets in hold mode, or zero airspeed and yaw rate at the hold height.
    fn current_targets(&mut self) -> Setpoint {
        if self.mode == Mode::Guided && !self.timed_out {
            return match self.velocity {
                Some(cmd) => {
                    let (fc, p) = (&self.controller, &self.state);
                    self.velocity_hold.targets(
                        &cmd,
                        self.wind_measured.into(),
                        p.euler[2],
                        p.position_ned[2],
                        self.dt,
                        |v| fc.height_error_for(v),
                    )
                }
                None => self.setpoint,
            };
        }
        match self.hold_targets {
            Some(t) if self.mode == Mode::Hold => t,
            _ => Setpoint {
                surge_mps: 0.0,
                yaw_rate_rad_s: 0.0,
                z_ned_m: self.hold_z,
            },
        }
    }

    /// The flight controller's commands this step from what it measures of the state in
    /// `wind` (the air data with this step's errors, advanced first); disarmed, no thrust and
    /// no tail force, the vector servo left where it is.
    fn controller_commands(&mut self, wind: &Vector3<f64>) -> Actuators {
        let r = kinematics::rotation(&self.trig);
        let nu = self.state.nu;
        let vr = Vector3::new(nu[0], nu[1], nu[2]) - r.transpose() * wind;
        let vel_ned = r * Vector3::new(nu[0], nu[1], nu[2]);
        self.air_data.step(self.dt);
        let err = self.air_data.error();
        if !self.armed {
            self.controller.reset();
            return Actuators {
                thrust_n: 0.0,
                vector_rad: self.state.actuators.vector_rad,
                tail_n: 0.0,
            };
        }
        let m = Measured {
            surge_air: vr[0] + err[0],
            sway_air: vr[1] + err[1],
            heave_air: vr[2],
            pitch_rate: nu[4],
            yaw_rate: nu[5],
            z_ned: self.state.position_ned[2],
            vz_ned: vel_ned[2],
        };
        self.controller.update(&m, &self.targets, self.dt)
    }

    /// A step that gave a state that is not finite (cannot happen with checked parameters):
    /// the simulation stops as a crash where it was, so no NaN ever gets out.
    fn stop_on_numerical_failure(&mut self) {
        self.crashed = true;
        self.state.nu = Vector6::zeros();
        let p = self.state.position_ned;
        self.events.push(SimEvent::Text(
            "numerical failure: the simulation stopped".into(),
        ));
        self.events.push(SimEvent::Crashed {
            x: p[0],
            y: p[1],
            z: p[2],
        });
    }

    /// Take the step's new state. Its attitude's sines and cosines come from the last's (it
    /// turned by a few thousandths of a radian at most), and afresh from the library every
    /// [`TRIG_ANCHOR_STEPS`] steps, so the rounding errors of the angle sums never add up
    /// over more than that many steps.
    fn move_to(&mut self, next: State) {
        self.trig = if self.steps.is_multiple_of(TRIG_ANCHOR_STEPS) {
            Trig::new(&next.euler)
        } else {
            Trig::near(&next.euler, &self.state.euler, &self.trig)
        };
        self.state = next;
    }

    /// The wind the flight controller reports from the new state: ground velocity − measured
    /// air velocity, so the air-data error enters with the opposite sign, rotated to the
    /// local frame; plus the configured noise per axis.
    fn measured_wind(&mut self, wind: &Vector3<f64>) -> Vector3<f64> {
        let r = kinematics::rotation(&self.trig);
        let err = self.air_data.error();
        let measured = wind - r * Vector3::new(err[0], err[1], 0.0);
        match self.noise.as_mut() {
            Some((rng, n)) => measured + Vector3::new(n.sample(rng), n.sample(rng), n.sample(rng)),
            None => measured,
        }
    }

    /// Leaving the mission's x-y area raises [`SimEvent::LeftArea`]; coming back, a text.
    fn check_area(&mut self) {
        let inside = self.inside_area();
        let p = self.state.position_ned;
        if !inside && !self.outside {
            self.events.push(SimEvent::LeftArea { x: p[0], y: p[1] });
        } else if inside && self.outside {
            self.events.push(SimEvent::Text(format!(
                "back in the mission area at x {:.1} y {:.1}",
                p[0], p[1]
            )));
        }
        self.outside = !inside;
    }

    /// Buoyancy at the hull's height: the weigh-off buoyancy times the density ratio to the
    /// start height (`air.lapse`).
    fn buoyancy_here(&self) -> f64 {
        let air = &self.ship.params().air;
        self.buoyancy * air.density_ratio(-self.state.position_ned[2], self.trim_height)
    }

    /// Check the hull points against the terrain: a point at or below it is a crash. With
    /// clearance `c` left, the next check is `c / (MAX_CLOSING_SPEED dt)` steps later (at most
    /// 50, i.e. 0.5 s at 100 Hz), which keeps the per-step cost low far from the ground.
    fn check_ground(&mut self) {
        let r = kinematics::rotation(&self.trig);
        let mut clearance = f64::INFINITY;
        for b in &self.hull {
            let p = self.state.position_ned + r * b;
            let c = -p[2] - self.terrain.height(p[0], p[1]);
            if c <= 0.0 {
                self.crashed = true;
                self.state.nu = Vector6::zeros();
                self.state.actuators = Actuators::default();
                self.commands = Actuators::default();
                self.events.push(SimEvent::Crashed {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                });
                return;
            }
            clearance = clearance.min(c);
        }
        let skip = ((clearance - 0.02) / (MAX_CLOSING_SPEED * self.dt)).floor();
        self.next_contact_check = self.steps + skip.clamp(1.0, 50.0) as u64;
    }

    /// `round(seconds / dt)` steps, stopping early at a crash.
    pub fn step_for(&mut self, seconds: f64) {
        if !(seconds.is_finite() && seconds > 0.0) {
            return;
        }
        let n = (seconds / self.dt).round() as u64;
        for _ in 0..n {
            if self.crashed {
                break;
            }
            self.step();
        }
    }

    pub fn observe(&self) -> Observation {
        let s = &self.state;
        let r = kinematics::rotation(&self.trig);
        let v = Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
        let vel = r * v;
        let air = v - r.transpose() * self.wind_true;
        let p = s.position_ned;
        let ground = self.terrain.height(p[0], p[1]);
        Observation {
            time_s: self.time,
            position_ned: p.into(),
            velocity_ned: vel.into(),
            attitude_rpy: s.euler.into(),
            body_rates: [s.nu[3], s.nu[4], s.nu[5]],
            airspeed_body: air.into(),
            wind_ned: self.wind_measured.into(),
            height_agl: -p[2] - ground,
            terrain_height: ground,
            armed: self.armed,
            mode: self.mode,
            crashed: self.crashed,
            outside_area: self.outside,
            actuators: s.actuators,
            actuator_commands: self.commands,
            setpoint: self.targets,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The MAVLink vehicle runs the simulator in its own task: it must be `Send`.
    #[test]
    fn simulator_is_send() {
        fn is_send<T: Send>() {}
        is_send::<Simulator>();
        is_send::<SimConfig>();
    }

    #[test]
    fn event_texts_fit_a_statustext() {
        for e in [
            SimEvent::SetpointTimeout,
            SimEvent::Crashed {
                x: -12345.6,
                y: 98765.4,
                z: -1234.5,
            },
            SimEvent::LeftArea {
                x: -99999.9,
                y: -99999.9,
            },
        ] {
            let t = e.to_string();
            assert!(t.len() <= 50, "{t} is {} characters", t.len());
        }
        assert_eq!(
            SimEvent::Crashed {
                x: 1.0,
                y: -2.0,
                z: -3.25
            }
            .to_string(),
            "CRASH at x=1.0 y=-2.0 z=-3.2"
        );
    }

    /// The attitude's sines and cosines carried by angle sums from step to step stay within
    /// a few rounding errors of the library's through a turning, gusty flight (which they
    /// could not if the errors added up), and are the library's at each anchor.
    #[test]
    fn the_carried_trigonometry_stays_within_rounding_of_the_librarys() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../mission/paper-hills.toml");
        let mission = leeway::mission::load(std::path::Path::new(path)).expect("mission");
        let start = StartPose {
            x: 95.0,
            y: -60.0,
            heading_deg: 180.0,
        };
        let mut cfg = SimConfig::new(mission, start);
        cfg.turbulence = true;
        cfg.wind = TruthWind::Analytic {
            speed: 0.4,
            towards_deg: 30.0,
        };
        let mut s = Simulator::new(cfg).expect("config");
        s.set_armed(true).expect("arms");
        s.set_mode(Mode::Guided);
        let (mut worst, mut carried) = (0.0f64, 0);
        for i in 0..6000u64 {
            if i % 100 == 0 {
                let o = s.observe();
                let turn = if i % 2000 < 1000 { 6.0 } else { -4.0 };
                let sp = Setpoint {
                    surge_mps: 1.0,
                    yaw_rate_rad_s: f64::to_radians(turn),
                    z_ned_m: -(o.terrain_height + 6.0),
                };
                s.set_setpoint(sp, s.time_s());
            }
            s.step();
            let exact = Trig::new(&s.state.euler);
            let t = s.trig;
            for (a, b) in [
                (t.sf, exact.sf),
                (t.cf, exact.cf),
                (t.st, exact.st),
                (t.ct, exact.ct),
                (t.sp, exact.sp),
                (t.cp, exact.cp),
            ] {
                worst = worst.max((a - b).abs());
            }
            if s.steps.is_multiple_of(TRIG_ANCHOR_STEPS) {
                assert_eq!(t, exact, "step {}: not anchored", s.steps);
            }
            carried += usize::from(t != exact);
        }
        assert!(!s.crashed, "the test flight crashed");
        assert!(worst <= 1e-15, "{worst:e} from the library's");
        assert!(carried > 0, "the angle sums were never exercised");
    }

    #[test]
    fn hull_points_lie_on_the_lower_half_of_the_hull() {
        let (a, b) = (2.5, 1.0);
        let pts = hull_points(a, b);
        assert_eq!(pts.len(), 17);
        assert_eq!(pts[0], Vector3::new(0.0, 0.0, b));
        for p in &pts {
            let on = (p[0] / a).powi(2) + (p[1] / b).powi(2) + (p[2] / b).powi(2);
            assert!((on - 1.0).abs() < 1e-12, "{p:?}");
            assert!(p[2] >= 0.0);
        }
    }
}
