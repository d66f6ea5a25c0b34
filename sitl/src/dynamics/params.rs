//! Airship parameters as read from `sitl/params/*.toml` (default `blimp-5m.toml`), and the
//! quantities derived from them once (mass, added mass, drag areas, mass matrix).
//!
//! Every table rejects unknown keys, so a typo is an error naming the key.

use super::added_mass::LambFactors;
use nalgebra::{Matrix6, Vector3};
use serde::Deserialize;
use std::path::Path;

/// The default parameter file, compiled in so the SITL runs without a path.
pub const DEFAULT_PARAMS_TOML: &str = include_str!("../../params/blimp-5m.toml");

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
}

/// The atmosphere.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Air {
    pub density_kg_m3: f64,
    pub gravity_m_s2: f64,
}

/// The hull: a prolate spheroid with the centre of gravity under the centre of buoyancy.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drag {
    pub axial_cd: f64,
    pub crossflow_cd: f64,
    /// Linear damping `[X_u, Y_v, Z_w, K_p, M_q, N_r]` (positive numbers).
    pub linear: [f64; 6],
}

/// Tail fins (one value per plane: the horizontal pair and the vertical pair are alike).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fins {
    pub area_m2: f64,
    pub lift_slope_per_rad: f64,
    pub x_m: f64,
}

/// The vectoring main thrusters, summed (the paper's `M_th` and `δ`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tail {
    pub x_m: f64,
    pub force_max_n: f64,
    pub time_constant_s: f64,
}

/// Gains and limits of the simulated flight controller.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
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

/// A whole parameter file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    pub air: Air,
    pub hull: Hull,
    pub drag: Drag,
    pub fins: Fins,
    pub thrusters: Thrusters,
    pub tail: Tail,
    pub controller: ControllerParams,
}

impl Default for Params {
    /// The compiled-in `blimp-5m.toml`.
    fn default() -> Self {
        Params::from_toml_str(DEFAULT_PARAMS_TOML, "blimp-5m.toml")
            .expect("the compiled-in default parameter file is valid (tested)")
    }
}

impl Params {
    /// Read and check a parameter file.
    pub fn load(path: &Path) -> Result<Params, ParamsError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Io {
            path: name.clone(),
            source,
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

    fn check(&self, name: &str) -> Result<(), ParamsError> {
        let bad = |key, expected| {
            Err(ParamsError::Invalid {
                path: name.to_string(),
                key,
                expected,
            })
        };
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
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
        if !self.fins.x_m.is_finite() || self.fins.x_m.abs() > h.length_m / 2.0 {
            return bad("fins.x_m", "must lie on the hull (|x| <= length / 2)");
        }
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
        let c = &self.controller;
        let all = [
            c.setpoint_timeout_s,
            c.surge_accel_max,
            c.yaw_accel_max,
            c.climb_max_mps,
            c.heave_accel_max,
            c.surge_kp,
            c.yaw_rate_kp,
            c.height_kp,
            c.heave_kp,
        ];
        if !all.iter().all(|&v| pos(v)) {
            return bad(
                "controller.*",
                "timeouts, limits and proportional gains must be positive",
            );
        }
        if !nonneg(c.surge_ki) || !nonneg(c.yaw_rate_ki) || !nonneg(c.heave_ki) {
            return bad("controller.*_ki", "must be non-negative");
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

/// Quantities derived once from [`Params`] and used by both the nonlinear and the linear model.
#[derive(Debug, Clone)]
pub struct Derived {
    pub params: Params,
    /// Total mass including the lifting gas, `(B + heaviness) / g`.
    pub mass: f64,
    pub weight: f64,
    pub buoyancy: f64,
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
    /// `½ ρ S_f C_Lα`: the fin side force is `-fin_k |u_r| (v + x_f r)`.
    pub fin_k: f64,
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
            r_g: Vector3::new(0.0, 0.0, zg),
            inertia,
            lamb,
            added_linear,
            added_angular,
            axial_k: 0.5 * rho * vol.powf(2.0 / 3.0) * params.drag.axial_cd,
            crossflow_k: 0.5 * rho * params.drag.crossflow_cd * std::f64::consts::PI * a * b,
            rate_k: 0.5 * rho * params.drag.crossflow_cd * (8.0 / 15.0) * b * a.powi(4),
            fin_k: 0.5 * rho * params.fins.area_m2 * params.fins.lift_slope_per_rad,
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

    #[test]
    fn invalid_value_names_the_key() {
        let text = DEFAULT_PARAMS_TOML.replace("cg_below_cb_m = 0.3", "cg_below_cb_m = -1.0");
        let e = Params::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("hull.cg_below_cb_m"), "{e}");
    }

    #[test]
    fn missing_file_is_an_io_error_naming_it() {
        let e = Params::load(Path::new("/nonexistent/p.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/p.toml"));
    }
}
