//! Airship parameters as read from `sitl/params/*.toml` (default `blimp-5m.toml`), and the
//! quantities derived from them once (mass, added mass, drag areas, mass matrix).
//!
//! Every table rejects unknown keys, so a typo is an error naming the key.

use super::added_mass::LambFactors;
use leeway::table_only::table;
use nalgebra::{Matrix6, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The default parameter file, compiled in so the SITL runs without a path.
pub const DEFAULT_PARAMS_TOML: &str = include_str!("../../params/blimp-5m.toml");
/// The realistic preset (`--vehicle realistic`): the same hull with the yaw authority, air
/// data, inertias and drag a real 5 m blimp would have; every number says where it comes from.
pub const REALISTIC_PARAMS_TOML: &str = include_str!("../../params/blimp-5m-realistic.toml");

/// The named vehicles: `default` (`blimp-5m.toml`) and `realistic`
/// (`blimp-5m-realistic.toml`).
pub const PRESETS: [(&str, &str); 2] = [
    ("default", DEFAULT_PARAMS_TOML),
    ("realistic", REALISTIC_PARAMS_TOML),
];

/// Errors reading a parameter file.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("cannot read parameter file {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("parameter file {path}: {message}")]
    Parse { path: String, message: String },
    #[error("parameter file {path}: `{key}` {expected}")]
    Invalid {
        path: String,
        key: &'static str,
        expected: &'static str,
    },
    #[error("parameter override `{key}`: {message}")]
    Override { key: String, message: String },
}

/// The atmosphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Air {
    /// Air density where the vehicle is weighed off (its start point), kg/m³: `hull.heaviness_n`
    /// is the imbalance there. With `lapse = "constant"` it is the density everywhere.
    pub density_kg_m3: f64,
    pub gravity_m_s2: f64,
    /// How the density changes with height (default `constant`, the SITL's original model).
    #[serde(default)]
    pub lapse: Lapse,
}

/// How air density changes with height.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lapse {
    /// The same density at every height.
    #[default]
    Constant,
    /// The ICAO standard atmosphere's troposphere (ICAO Doc 7488): `T = T0 − L h`, `ρ ∝
    /// (T/T0)^(g/(R L) − 1)`, about −0.0096 % per metre near sea level. A fixed-volume envelope
    /// (ballonets keep its volume; the gas mass stays) then loses `ΔB = B Δρ/ρ` of lift as it
    /// climbs: about 0.45 N over the paper mission's 40 m of relief.
    Isa,
}

/// ISA sea-level temperature, K, and tropospheric lapse rate, K/m (ICAO Doc 7488).
const ISA_T0_K: f64 = 288.15;
const ISA_LAPSE_K_M: f64 = 0.0065;
/// Specific gas constant of dry air, J/(kg K).
const R_AIR: f64 = 287.053;

impl Air {
    /// `ρ(h) / ρ(h_ref)` for heights above the terrain datum (taken as sea level: the ratio
    /// over tens of metres hardly depends on where the datum lies).
    pub fn density_ratio(&self, h_m: f64, h_ref_m: f64) -> f64 {
        match self.lapse {
            Lapse::Constant => 1.0,
            Lapse::Isa => {
                let exponent = self.gravity_m_s2 / (R_AIR * ISA_LAPSE_K_M) - 1.0;
                let t = |h: f64| ISA_T0_K - ISA_LAPSE_K_M * h;
                (t(h_m) / t(h_ref_m)).powf(exponent)
            }
        }
    }
}

/// The hull: a prolate spheroid with the centre of gravity under the centre of buoyancy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hull {
    pub length_m: f64,
    pub diameter_m: f64,
    /// Weight minus buoyancy, N (0 = neutrally buoyant).
    pub heaviness_n: f64,
    pub cg_below_cb_m: f64,
    /// `[Ixx, Iyy, Izz]` about the centre of buoyancy, kg m².
    pub inertia_kg_m2: [f64; 3],
}

/// Drag coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drag {
    pub axial_cd: f64,
    pub crossflow_cd: f64,
    /// Linear damping `[X_u, Y_v, Z_w, K_p, M_q, N_r]` (positive numbers).
    pub linear: [f64; 6],
}

/// Tail fins (one value per plane: the horizontal pair and the vertical pair are alike).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fins {
    pub area_m2: f64,
    pub lift_slope_per_rad: f64,
    pub x_m: f64,
    /// How far a fin reaches out from the hull surface, m (the crash geometry's fin tips;
    /// default 0.8, the default file's 0.8 m x 0.8 m fins).
    #[serde(default = "default_fin_span")]
    pub span_m: f64,
    /// Stall angle of the fins, degrees (see [`super::fins`]); 90 (the default, the original
    /// vehicle): the flow stays attached at every angle and the fins are linear.
    #[serde(default = "default_stall_deg")]
    pub stall_deg: f64,
    /// Normal-force coefficient of a fin broadside to the air, used past the stall (default
    /// 1.17: a square flat plate, Hoerner, Fluid-Dynamic Drag, ch. 3).
    #[serde(default = "default_normal_cd_90")]
    pub normal_cd_90: f64,
}

fn default_fin_span() -> f64 {
    0.8
}

fn default_stall_deg() -> f64 {
    90.0
}

fn default_normal_cd_90() -> f64 {
    1.17
}

/// The gondola under the hull (it carries the main thrusters): only its outline matters, for
/// the crash check. Defaults: 1.0 m long, 0.5 m wide, its bottom 1.35 m below the CB (the
/// thrust line at 1.2 m plus the motors' radius), thruster pods 0.15 m outboard.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gondola {
    pub length_m: f64,
    pub width_m: f64,
    pub bottom_below_cb_m: f64,
    /// The thruster pods' distance outboard of the gondola's sides, m.
    pub pod_outboard_m: f64,
}

impl Default for Gondola {
    fn default() -> Gondola {
        Gondola {
            length_m: 1.0,
            width_m: 0.5,
            bottom_below_cb_m: 1.35,
            pod_outboard_m: 0.15,
        }
    }
}

/// What the simulated flight controller's air data (pitot and vane, or an estimator) gets
/// wrong. The surge and sway it measures are the true air-relative ones plus a bias drawn once
/// per flight from `N(0, bias_mps²)` (seeded) and a first-order Gauss-Markov noise of standard
/// deviation `noise_mps` and correlation time `noise_time_s`. The controller tracks and feeds
/// forward on these, and the wind it reports (`WIND_COV`) is ground velocity minus the
/// measured air velocity, so it carries the same error. Default: perfect (all zero).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AirData {
    pub noise_mps: f64,
    pub noise_time_s: f64,
    pub bias_mps: f64,
}

impl Default for AirData {
    fn default() -> AirData {
        AirData {
            noise_mps: 0.0,
            noise_time_s: 1.0,
            bias_mps: 0.0,
        }
    }
}

/// What sets the Dryden gusts' intensity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurbulenceIntensity {
    /// `W20` is the local mean wind at 20 ft above the ground under the vehicle (the SITL's
    /// original model): the separated lee, calm on average, is then also the calmest place.
    #[default]
    LocalMean,
    /// `W20` is the free stream's: the mean wind at 20 ft above ground along the area's upwind
    /// edge, and the gust axes follow the free stream's direction. The gusts are then as
    /// strong in the lee as upstream; a separated lee is really more turbulent than that, so
    /// this is still lenient there, but it no longer hides the lee's gusts.
    FreeStream,
}

/// Turbulence settings (used when the simulation has turbulence on).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Turbulence {
    #[serde(default)]
    pub intensity: TurbulenceIntensity,
}

/// The vectoring main thrusters, summed (the paper's `M_th` and `δ`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thrusters {
    pub x_m: f64,
    pub z_m: f64,
    pub thrust_max_n: f64,
    pub thrust_min_n: f64,
    pub vector_max_deg: f64,
    pub thrust_time_constant_s: f64,
    pub vector_time_constant_s: f64,
}

/// The tail rotors (the paper's `T_th`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tail {
    pub x_m: f64,
    pub force_max_n: f64,
    pub time_constant_s: f64,
}

/// Gains and limits of the simulated flight controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    pub setpoint_timeout_s: f64,
    pub surge_kp: f64,
    pub surge_ki: f64,
    pub surge_accel_max: f64,
    pub yaw_rate_kp: f64,
    pub yaw_rate_ki: f64,
    pub yaw_accel_max: f64,
    pub height_kp: f64,
    pub climb_max_mps: f64,
    pub heave_kp: f64,
    pub heave_ki: f64,
    pub heave_accel_max: f64,
}

/// A whole parameter file. The tables added after the first version (`gondola`, `air_data`,
/// `turbulence`) and the keys `air.lapse` and `fins.span_m` are optional, with defaults that
/// keep the original vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    #[serde(deserialize_with = "table")]
    pub air: Air,
    #[serde(deserialize_with = "table")]
    pub hull: Hull,
    #[serde(deserialize_with = "table")]
    pub drag: Drag,
    #[serde(deserialize_with = "table")]
    pub fins: Fins,
    #[serde(default, deserialize_with = "table")]
    pub gondola: Gondola,
    #[serde(deserialize_with = "table")]
    pub thrusters: Thrusters,
    #[serde(deserialize_with = "table")]
    pub tail: Tail,
    #[serde(deserialize_with = "table")]
    pub controller: ControllerParams,
    #[serde(default, deserialize_with = "table")]
    pub air_data: AirData,
    #[serde(default, deserialize_with = "table")]
    pub turbulence: Turbulence,
}

// What an error says was expected where a table of the file is not a table
// ([`leeway::table_only`]: never an array of the table's values in source order).
leeway::impl_table! {
    Air => "the [air] table",
    Hull => "the [hull] table",
    Drag => "the [drag] table",
    Fins => "the [fins] table",
    Gondola => "the [gondola] table",
    Thrusters => "the [thrusters] table",
    Tail => "the [tail] table",
    ControllerParams => "the [controller] table",
    AirData => "the [air_data] table",
    Turbulence => "the [turbulence] table",
}

impl Default for Params {
    /// The compiled-in `blimp-5m.toml`.
    fn default() -> Self {
        Params::from_toml_str(DEFAULT_PARAMS_TOML, "blimp-5m.toml")
            .expect("the compiled-in default parameter file is valid (tested)")
    }
}

impl Params {
    /// A named preset ([`PRESETS`]) or, for anything else, a parameter file's path.
    pub fn vehicle(spec: &str) -> Result<Params, ParamsError> {
        match PRESETS.iter().find(|(name, _)| *name == spec) {
            Some((name, text)) => Params::from_toml_str(text, &format!("preset `{name}`")),
            None => Params::load(Path::new(spec)),
        }
    }

    /// These parameters with `key=value` overrides applied in order, e.g.
    /// `tail.force_max_n=0.05`, `air.lapse=isa`, `hull.inertia_kg_m2=[9, 23, 17]`. A key is a
    /// dotted path to an existing parameter (optional tables included, with their defaults);
    /// the value is a TOML value of the parameter's type (numbers may be written as integers,
    /// names without quotes). The result is checked like a file; an error names the key.
    pub fn with_overrides(&self, overrides: &[(String, String)]) -> Result<Params, ParamsError> {
        let bad = |key: &str, message: String| ParamsError::Override {
            key: key.to_string(),
            message,
        };
        let mut root = toml::Value::try_from(self)
            .map_err(|e| bad("", format!("cannot represent the parameters: {e}")))?;
        for (key, text) in overrides {
            let mut slot = &mut root;
            for part in key.split('.') {
                let table = slot
                    .as_table_mut()
                    .ok_or_else(|| bad(key, format!("`{part}` is not inside a table")))?;
                let known: Vec<String> = table.keys().cloned().collect();
                slot = table.get_mut(part).ok_or_else(|| {
                    bad(
                        key,
                        format!("no parameter `{part}` here (known: {})", known.join(", ")),
                    )
                })?;
            }
            if slot.is_table() {
                return Err(bad(key, "is a table, not a parameter".into()));
            }
            let parsed = toml::from_str::<toml::Table>(&format!("v = {text}"))
                .ok()
                .and_then(|mut t| t.remove("v"));
            let value = match (&*slot, parsed) {
                (toml::Value::Float(_), Some(toml::Value::Integer(i))) => {
                    toml::Value::Float(i as f64)
                }
                (toml::Value::Array(_), Some(toml::Value::Array(a))) => toml::Value::Array(
                    a.into_iter()
                        .map(|v| match v {
                            toml::Value::Integer(i) => toml::Value::Float(i as f64),
                            other => other,
                        })
                        .collect(),
                ),
                (toml::Value::String(_), None) => toml::Value::String(text.trim().to_string()),
                (_, Some(v)) => v,
                (old, None) => {
                    return Err(bad(
                        key,
                        format!("`{text}` is not a value (expected a {})", old.type_str()),
                    ))
                }
            };
            if value.type_str() != slot.type_str() {
                return Err(bad(
                    key,
                    format!(
                        "expected a {}, got `{text}` (a {})",
                        slot.type_str(),
                        value.type_str()
                    ),
                ));
            }
            *slot = value;
        }
        let p: Params = root
            .try_into()
            .map_err(|e: toml::de::Error| bad("", e.to_string().trim_end().to_string()))?;
        p.check("the overridden parameters")?;
        Ok(p)
    }

    /// Read and check a parameter file: a regular file of at most
    /// [`leeway::bounded_file::MAX_TEXT_BYTES`] (a FIFO, a device or a directory is refused by
    /// name before a byte is read).
    pub fn load(path: &Path) -> Result<Params, ParamsError> {
        let name = path.display().to_string();
        let text = leeway::bounded_file::read_text(path, leeway::bounded_file::MAX_TEXT_BYTES)
            .map_err(|e| ParamsError::Io {
                path: name.clone(),
                source: e.into(),
            })?;
        Params::from_toml_str(&text, &name)
    }

    /// Parse and check parameters from TOML text; `name` is used in messages.
    pub fn from_toml_str(text: &str, name: &str) -> Result<Params, ParamsError> {
        let p: Params = toml::from_str(text).map_err(|e| ParamsError::Parse {
            path: name.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        p.check(name)?;
        Ok(p)
    }

    /// Every table checked, in the order the checks have always run (so a file with several
    /// faults is told the same first one): the fins' lift before the thrusters, their shape
    /// (added later) after the controller.
    fn check(&self, name: &str) -> Result<(), ParamsError> {
        self.check_air_and_hull()
            .and_then(|()| self.check_drag_and_fin_lift())
            .and_then(|()| self.check_thrusters_and_tail())
            .and_then(|()| self.controller.check())
            .and_then(|()| self.fins.check_shape())
            .and_then(|()| self.check_gondola_and_air_data())
            .map_err(|(key, expected)| ParamsError::Invalid {
                path: name.to_string(),
                key,
                expected,
            })
    }

    /// `[air]` and `[hull]` (the heaviness against the buoyancy both give).
    fn check_air_and_hull(&self) -> Result<(), Invalid> {
        if !pos(self.air.density_kg_m3) {
            return bad("air.density_kg_m3", "must be a positive number");
        }
        if !pos(self.air.gravity_m_s2) {
            return bad("air.gravity_m_s2", "must be a positive number");
        }
        let h = &self.hull;
        if !pos(h.length_m) || !pos(h.diameter_m) || h.diameter_m >= h.length_m {
            return bad(
                "hull.length_m/diameter_m",
                "must be positive with length > diameter (a prolate hull)",
            );
        }
        if !h.heaviness_n.is_finite() || h.heaviness_n.abs() > self.buoyancy_n() {
            return bad(
                "hull.heaviness_n",
                "must be a number smaller than the buoyancy",
            );
        }
        if !pos(h.cg_below_cb_m) {
            return bad(
                "hull.cg_below_cb_m",
                "must be positive (the gondola hangs below the hull)",
            );
        }
        if !h.inertia_kg_m2.iter().all(|&v| pos(v)) {
            return bad("hull.inertia_kg_m2", "must be three positive numbers");
        }
        Ok(())
    }

    /// `[drag]` and the fins' lift and place (on the hull's length).
    fn check_drag_and_fin_lift(&self) -> Result<(), Invalid> {
        if !nonneg(self.drag.axial_cd) || !nonneg(self.drag.crossflow_cd) {
            return bad("drag.axial_cd/crossflow_cd", "must be non-negative numbers");
        }
        if !self.drag.linear.iter().all(|&v| nonneg(v)) {
            return bad("drag.linear", "must be six non-negative numbers");
        }
        if !nonneg(self.fins.area_m2) || !nonneg(self.fins.lift_slope_per_rad) {
            return bad(
                "fins.area_m2/lift_slope_per_rad",
                "must be non-negative numbers",
            );
        }
        if !self.fins.x_m.is_finite() || self.fins.x_m.abs() > self.hull.length_m / 2.0 {
            return bad("fins.x_m", "must lie on the hull (|x| <= length / 2)");
        }
        Ok(())
    }

    /// `[thrusters]` and `[tail]`.
    fn check_thrusters_and_tail(&self) -> Result<(), Invalid> {
        let t = &self.thrusters;
        if !t.x_m.is_finite() || !t.z_m.is_finite() {
            return bad("thrusters.x_m/z_m", "must be numbers");
        }
        if !(pos(t.thrust_max_n) && t.thrust_min_n.is_finite() && t.thrust_min_n <= 0.0) {
            return bad(
                "thrusters.thrust_max_n/thrust_min_n",
                "must be max > 0 and min <= 0",
            );
        }
        if !(pos(t.vector_max_deg) && t.vector_max_deg <= 90.0) {
            return bad("thrusters.vector_max_deg", "must be in (0, 90]");
        }
        if !pos(t.thrust_time_constant_s) || !pos(t.vector_time_constant_s) {
            return bad("thrusters.*_time_constant_s", "must be positive");
        }
        if !(self.tail.x_m.is_finite() && self.tail.x_m < 0.0) {
            return bad(
                "tail.x_m",
                "must be negative (behind the centre of buoyancy)",
            );
        }
        if !pos(self.tail.force_max_n) || !pos(self.tail.time_constant_s) {
            return bad("tail.force_max_n/time_constant_s", "must be positive");
        }
        Ok(())
    }

    /// `[gondola]` (below the hull's radius) and `[air_data]`.
    fn check_gondola_and_air_data(&self) -> Result<(), Invalid> {
        let g = &self.gondola;
        if !(pos(g.length_m) && pos(g.width_m) && nonneg(g.pod_outboard_m)) {
            return bad(
                "gondola.length_m/width_m/pod_outboard_m",
                "must be positive (pod_outboard_m non-negative)",
            );
        }
        if !(g.bottom_below_cb_m.is_finite() && g.bottom_below_cb_m > self.hull.diameter_m / 2.0) {
            return bad(
                "gondola.bottom_below_cb_m",
                "must lie below the hull (more than its radius)",
            );
        }
        let a = &self.air_data;
        if !(nonneg(a.noise_mps) && nonneg(a.bias_mps) && pos(a.noise_time_s)) {
            return bad(
                "air_data.*",
                "noise and bias must be non-negative, the noise time positive",
            );
        }
        Ok(())
    }

    /// Semi-axes `(a, b)` of the hull.
    pub fn semi_axes(&self) -> (f64, f64) {
        (self.hull.length_m / 2.0, self.hull.diameter_m / 2.0)
    }

    /// Hull volume `4/3 π a b²`.
    pub fn volume_m3(&self) -> f64 {
        let (a, b) = self.semi_axes();
        4.0 / 3.0 * std::f64::consts::PI * a * b * b
    }

    /// Buoyancy `B = ρ g V`.
    pub fn buoyancy_n(&self) -> f64 {
        self.air.density_kg_m3 * self.air.gravity_m_s2 * self.volume_m3()
    }
}

/// A parameter that fails its check: the key and what it must be.
type Invalid = (&'static str, &'static str);

fn bad(key: &'static str, expected: &'static str) -> Result<(), Invalid> {
    Err((key, expected))
}

fn pos(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

fn nonneg(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

impl ControllerParams {
    /// Timeouts, limits and proportional gains positive, integral gains non-negative.
    fn check(&self) -> Result<(), Invalid> {
        let all = [
            self.setpoint_timeout_s,
            self.surge_accel_max,
            self.yaw_accel_max,
            self.climb_max_mps,
            self.heave_accel_max,
            self.surge_kp,
            self.yaw_rate_kp,
            self.height_kp,
            self.heave_kp,
        ];
        if !all.iter().all(|&v| pos(v)) {
            return bad(
                "controller.*",
                "timeouts, limits and proportional gains must be positive",
            );
        }
        if !nonneg(self.surge_ki) || !nonneg(self.yaw_rate_ki) || !nonneg(self.heave_ki) {
            return bad("controller.*_ki", "must be non-negative");
        }
        Ok(())
    }
}

impl Fins {
    /// The fins' span, stall angle and normal drag.
    fn check_shape(&self) -> Result<(), Invalid> {
        if !nonneg(self.span_m) {
            return bad("fins.span_m", "must be a non-negative number");
        }
        if !(self.stall_deg >= 5.0 && self.stall_deg <= 90.0) {
            return bad(
                "fins.stall_deg",
                "must be in [5, 90] degrees (90: no stall)",
            );
        }
        if !(self.normal_cd_90 > 0.0 && self.normal_cd_90 <= 2.5) {
            return bad("fins.normal_cd_90", "must be in (0, 2.5]");
        }
        Ok(())
    }
}

/// Quantities derived once from [`Params`] and used by both the nonlinear and the linear model.
#[derive(Debug, Clone)]
pub struct Derived {
    pub params: Params,
    /// Total mass including the lifting gas, `(B + heaviness) / g`.
    pub mass: f64,
    pub weight: f64,
    pub buoyancy: f64,
    /// Mass of the air the hull displaces, `ρV` (at the weigh-off density), kg.
    pub displaced_mass: f64,
    /// `ρV + M_A` per body axis: the force of air accelerating at `a` on the hull is
    /// `wind_inertia ∘ a` (Froude-Krylov plus added mass).
    pub wind_inertia: Vector3<f64>,
    /// Centre of gravity in body axes, `(0, 0, z_g)`.
    pub r_g: Vector3<f64>,
    /// Inertia about the CB (diagonal).
    pub inertia: Vector3<f64>,
    pub lamb: LambFactors,
    /// Added masses `[a11, a22, a33]` (= `-X_u̇, -Y_v̇, -Z_ẇ`) and inertias `[a44, a55, a66]`.
    pub added_linear: Vector3<f64>,
    pub added_angular: Vector3<f64>,
    /// `½ ρ V^(2/3) C_D`: axial drag is `-axial_k u|u|`.
    pub axial_k: f64,
    /// `½ ρ C_Dc π a b`: cross-flow drag is `-crossflow_k v|v|`.
    pub crossflow_k: f64,
    /// Strip-theory cross-flow damping of pitch/yaw rate, `½ ρ C_Dc (8/15) b a⁴`:
    /// `M = -rate_k q|q|`.
    pub rate_k: f64,
    /// `½ ρ S_f C_Lα`: the attached-flow fin side force is `-fin_k |u_r| (v + x_f r)` (the
    /// linear model's and the controller's; the nonlinear model uses [`Derived::fin_plane`]).
    pub fin_k: f64,
    /// One fin plane's coefficients, stall included ([`super::fins::fin_normal_force`]).
    pub fin_plane: super::fins::FinPlane,
    /// Rigid-body plus added mass matrix `M_RB + M_A` about the CB, and its inverse.
    pub mass_matrix: Matrix6<f64>,
    pub mass_matrix_inv: Matrix6<f64>,
}

impl Derived {
    pub fn new(params: Params) -> Derived {
        let rho = params.air.density_kg_m3;
        let g = params.air.gravity_m_s2;
        let (a, b) = params.semi_axes();
        let vol = params.volume_m3();
        let buoyancy = rho * g * vol;
        let weight = buoyancy + params.hull.heaviness_n;
        let mass = weight / g;
        let zg = params.hull.cg_below_cb_m;
        let lamb = LambFactors::for_fineness(a / b);
        let rho_v = rho * vol;
        let added_linear = Vector3::new(lamb.k1 * rho_v, lamb.k2 * rho_v, lamb.k2 * rho_v);
        let a_rot = lamb.k_prime * rho_v * (a * a + b * b) / 5.0;
        // A body of revolution displaces no air when it rolls: no added roll inertia.
        let added_angular = Vector3::new(0.0, a_rot, a_rot);
        let inertia = Vector3::from(params.hull.inertia_kg_m2);
        let mut m = Matrix6::zeros();
        for i in 0..3 {
            m[(i, i)] = mass + added_linear[i];
            m[(i + 3, i + 3)] = inertia[i] + added_angular[i];
        }
        // M_RB = [[m I, -m S(r_g)], [m S(r_g), I_o]] with r_g = (0, 0, z_g).
        m[(0, 4)] = mass * zg;
        m[(4, 0)] = mass * zg;
        m[(1, 3)] = -mass * zg;
        m[(3, 1)] = -mass * zg;
        let mass_matrix_inv = m
            .try_inverse()
            .expect("the mass matrix is symmetric positive definite for checked parameters");
        Derived {
            params,
            mass,
            weight,
            buoyancy,
            displaced_mass: rho_v,
            wind_inertia: added_linear.add_scalar(rho_v),
            r_g: Vector3::new(0.0, 0.0, zg),
            inertia,
            lamb,
            added_linear,
            added_angular,
            axial_k: 0.5 * rho * vol.powf(2.0 / 3.0) * params.drag.axial_cd,
            crossflow_k: 0.5 * rho * params.drag.crossflow_cd * std::f64::consts::PI * a * b,
            rate_k: 0.5 * rho * params.drag.crossflow_cd * (8.0 / 15.0) * b * a.powi(4),
            fin_k: 0.5 * rho * params.fins.area_m2 * params.fins.lift_slope_per_rad,
            fin_plane: super::fins::FinPlane {
                lift_k: 0.5 * rho * params.fins.area_m2 * params.fins.lift_slope_per_rad,
                plate_k: 0.5 * rho * params.fins.area_m2 * params.fins.normal_cd_90,
                stall_rad: (params.fins.stall_deg < 90.0)
                    .then(|| params.fins.stall_deg.to_radians()),
            },
            mass_matrix: m,
            mass_matrix_inv,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_file_parses_and_matches_the_notes() {
        let p = Params::default();
        let d = Derived::new(p);
        assert!((p.volume_m3() - 10.47).abs() < 0.01);
        // Neutrally buoyant: m = rho V.
        assert!((d.mass - 1.225 * p.volume_m3()).abs() < 1e-9);
        // Notes: X_u̇ ≈ -2.0 kg at rho V 12.6 kg; Y_v̇ = Z_ẇ ≈ -9.6 kg (scaled to rho = 1.225).
        assert!(
            (d.added_linear[0] - 2.0).abs() < 0.3,
            "{}",
            d.added_linear[0]
        );
        assert!(
            (d.added_linear[1] - 9.6).abs() < 0.6,
            "{}",
            d.added_linear[1]
        );
        // Yaw inertia with added inertia ≈ 22 kg m² (notes).
        let izz = d.inertia[2] + d.added_angular[2];
        assert!((izz - 22.0).abs() < 2.0, "{izz}");
        // Tail rotor gives ≈ 0.02-0.03 rad/s² of yaw acceleration.
        let alpha = p.tail.force_max_n * -p.tail.x_m / izz;
        assert!((0.02..=0.03).contains(&alpha), "{alpha}");
    }

    #[test]
    fn unknown_key_is_an_error_naming_it() {
        let text = DEFAULT_PARAMS_TOML.replace("axial_cd = 0.04", "axial_cd = 0.04\nsurge_cd = 1");
        let e = Params::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("surge_cd"), "{e}");
        assert!(e.contains("x.toml"), "{e}");
    }

    /// A table written as an array of its values (serde's positional form) is refused.
    #[test]
    fn a_table_written_as_an_array_is_refused() {
        let i = DEFAULT_PARAMS_TOML.find("[tail]").unwrap();
        let (head, tail) = DEFAULT_PARAMS_TOML.split_at(i);
        // `[tail]`'s keys, in order, as an array on the line above the section it was.
        let values: Vec<&str> = tail
            .lines()
            .skip(1)
            .take_while(|l| !l.trim_start().starts_with('['))
            .filter_map(|l| l.split('#').next()?.split_once('=').map(|(_, v)| v.trim()))
            .collect();
        assert!(values.len() >= 3, "{values:?}");
        let rest = &tail[tail[1..].find("\n[").unwrap() + 1..];
        let text = format!("tail = [{}]\n{head}{rest}", values.join(", "));
        let e = Params::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("invalid type: sequence, expected the [tail] table"),
            "{e}"
        );
        assert!(e.contains("x.toml"), "{e}");
    }

    #[test]
    fn invalid_value_names_the_key() {
        let text = DEFAULT_PARAMS_TOML.replace("cg_below_cb_m = 0.3", "cg_below_cb_m = -1.0");
        let e = Params::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("hull.cg_below_cb_m"), "{e}");
    }

    #[test]
    fn overrides_are_typed_checked_and_name_the_key() {
        let p = Params::default();
        let set = |pairs: &[(&str, &str)]| {
            let o: Vec<(String, String)> = pairs
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            p.with_overrides(&o)
        };
        let q = set(&[
            ("tail.force_max_n", "0.05"),
            ("hull.heaviness_n", "-0.3"),
            ("drag.crossflow_cd", "1"),
            ("hull.inertia_kg_m2", "[9, 22, 17]"),
            ("air.lapse", "isa"),
            ("turbulence.intensity", "\"free_stream\""),
            ("air_data.bias_mps", "0.1"),
        ])
        .unwrap();
        assert_eq!(q.tail.force_max_n, 0.05);
        assert_eq!(q.hull.heaviness_n, -0.3);
        assert_eq!(q.drag.crossflow_cd, 1.0);
        assert_eq!(q.hull.inertia_kg_m2, [9.0, 22.0, 17.0]);
        assert_eq!(q.air.lapse, Lapse::Isa);
        assert_eq!(q.turbulence.intensity, TurbulenceIntensity::FreeStream);
        assert_eq!(q.air_data.bias_mps, 0.1);
        assert_eq!(set(&[]).unwrap(), p, "no overrides: the same parameters");
        for (pairs, needle) in [
            (
                vec![("tail.force", "1")],
                "no parameter `force` here (known: force_max_n",
            ),
            (vec![("rotor.x_m", "1")], "no parameter `rotor`"),
            (vec![("tail", "1")], "is a table"),
            (vec![("tail.force_max_n", "strong")], "expected a float"),
            (vec![("air.lapse", "steep")], "unknown variant `steep`"),
            (
                vec![("tail.force_max_n", "-1")],
                "tail.force_max_n/time_constant_s",
            ),
            (vec![("hull.inertia_kg_m2", "[1, 2]")], "inertia_kg_m2"),
        ] {
            let e = set(&pairs).unwrap_err().to_string();
            assert!(e.contains(needle), "{pairs:?}: {e}");
        }
    }

    #[test]
    fn presets_parse_and_differ_where_they_say() {
        let d = Params::vehicle("default").unwrap();
        assert_eq!(d, Params::default());
        let r = Params::vehicle("realistic").unwrap();
        assert_eq!(r.air.lapse, Lapse::Isa);
        assert_eq!(r.turbulence.intensity, TurbulenceIntensity::FreeStream);
        assert!(r.air_data.bias_mps > 0.0 && r.air_data.noise_mps > 0.0);
        assert!((0.7..=1.2).contains(&r.drag.crossflow_cd));
        assert!(
            r.hull.inertia_kg_m2[0] > 4.6,
            "roll inertia at least the gondola's"
        );
        // Yaw authority a few times the paper's alpha = 0.05 deg/s^2, not 25 times.
        let dr = Derived::new(r);
        let izz = dr.inertia[2] + dr.added_angular[2];
        let alpha = (r.tail.force_max_n * -r.tail.x_m / izz).to_degrees();
        assert!((0.1..=0.6).contains(&alpha), "{alpha} deg/s^2");
        assert!((r.controller.yaw_accel_max - alpha.to_radians()).abs() < 2e-4);
        let dd = Derived::new(d);
        let default_alpha =
            (d.tail.force_max_n * -d.tail.x_m / (dd.inertia[2] + dd.added_angular[2])).to_degrees();
        assert!(default_alpha > 20.0 * 0.05, "{default_alpha}");
        let e = Params::vehicle("/nonexistent/v.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/v.toml"), "{e}");
    }

    #[test]
    fn missing_file_is_an_io_error_naming_it() {
        let e = Params::load(Path::new("/nonexistent/p.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/p.toml"));
    }

    #[test]
    fn a_fifo_or_a_device_as_parameter_file_is_refused_without_blocking() {
        use leeway::bounded_file::testing::{fifo, within_deadline};
        let dir = tempfile::tempdir().unwrap();
        let f = fifo(dir.path(), "p.toml");
        let e = within_deadline(move || Params::load(&f).unwrap_err().to_string())
            .expect("reading a FIFO parameter file blocked");
        assert!(
            e.contains("p.toml: is a FIFO, expected a regular file"),
            "{e}"
        );
        let e = within_deadline(|| {
            Params::load(Path::new("/dev/zero"))
                .unwrap_err()
                .to_string()
        })
        .expect("reading /dev/zero did not stop");
        assert!(
            e.contains("/dev/zero: is a device, expected a regular file"),
            "{e}"
        );
    }
}
