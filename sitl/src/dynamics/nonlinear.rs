//! The nonlinear 6-DOF airship about the centre of buoyancy (CB):
//!
//! `M_RB ν̇ + C_RB(ν) ν + M_A ν̇_r + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ`
//!
//! with `ν = [u v w p q r]` the ground-relative body velocity and `ν_r = ν − [Rᵀ v_wind; 0]`
//! the air-relative one: the wind enters through `ν_r` (drag, fins, added-mass forces) and
//! through the air's own acceleration.
//!
//! Air that accelerates (`Dv_w/Dt`, following the air: a steady field speeding up over a crest)
//! pushes on the hull with `(ρV + M_A) Dv_w/Dt`: the pressure gradient that accelerates the air
//! also acts on the volume the hull displaces (Froude-Krylov, `ρV`), and the added mass is
//! carried along (Auton, Hunt & Prud'homme, J. Fluid Mech. 197, 1988; for vehicles, Thomasson,
//! J. Ship Res. 44, 2000). A neutrally buoyant hull is therefore carried along with the air
//! exactly, as a balloon is; without this term it lags every change of the wind. The simulator
//! supplies `Dv_w/Dt` ([`BodyAir::accel`]); frozen (Taylor) turbulence has none, so gusts do not
//! contribute. `ν̇_c` otherwise keeps its steady-frame part `−ω × v_c` (`v_c = Rᵀ v_wind`).

use super::fins::fin_normal_force;
use super::kinematics::Trig;
use super::params::Derived;
use nalgebra::{Vector3, Vector6};

/// The air at the hull, in body axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyAir {
    /// Air velocity (towards), m/s.
    pub wind: Vector3<f64>,
    /// The air's acceleration `Dv_w/Dt`, m/s².
    pub accel: Vector3<f64>,
    /// Buoyancy at the hull's height, N.
    pub buoyancy_n: f64,
}

/// `ν̇` of the nonlinear model for body velocity `nu`, attitude `euler = (φ, θ, ψ)`, a steady
/// uniform wind in body axes `wind_body` (buoyancy at the weigh-off density) and actuator force
/// `tau`.
pub fn acceleration(
    d: &Derived,
    nu: &Vector6<f64>,
    euler: &Vector3<f64>,
    wind_body: &Vector3<f64>,
    tau: &Vector6<f64>,
) -> Vector6<f64> {
    let air = BodyAir {
        wind: *wind_body,
        accel: Vector3::zeros(),
        buoyancy_n: d.buoyancy,
    };
    acceleration_trig(d, nu, &Trig::new(euler), &air, tau)
}

/// [`acceleration`] in any air, with the attitude's sines and cosines precomputed.
pub fn acceleration_trig(
    d: &Derived,
    nu: &Vector6<f64>,
    trig: &Trig,
    air: &BodyAir,
    tau: &Vector6<f64>,
) -> Vector6<f64> {
    let wind_body = &air.wind;
    let v = Vector3::new(nu[0], nu[1], nu[2]);
    let w = Vector3::new(nu[3], nu[4], nu[5]);
    let vr = v - wind_body;
    let m = d.mass;
    let rg = d.r_g;
    let a11 = d.added_linear;
    let a22 = d.added_angular;

    // Rigid body Coriolis/centripetal C_RB(ν)ν (Fossen's velocity-independent form).
    let wxv = w.cross(&v);
    let f_rb = m * (wxv + w.cross(&w.cross(&rg)));
    let i_w = d.inertia.component_mul(&w);
    let m_rb = w.cross(&i_w) + m * rg.cross(&wxv);

    // Added-mass Coriolis C_A(ν_r)ν_r for a diagonal M_A: [ω × A11 v_r; v_r × A11 v_r + ω × A22 ω].
    let a_vr = a11.component_mul(&vr);
    let f_a = w.cross(&a_vr);
    let m_a = vr.cross(&a_vr) + w.cross(&a22.component_mul(&w));

    // M_A ν̇_c with ν̇_c = −ω × v_c (wind steady in the local frame) moves to the right side.
    let f_c = a11.component_mul(&(-w.cross(wind_body)));
    // The accelerating air's push, (ρV + M_A) Dv_w/Dt.
    let f_wi = d.wind_inertia.component_mul(&air.accel);

    // Damping on the air-relative velocity.
    let lin = &d.params.drag.linear;
    let xf = d.params.fins.x_m;
    // Fins: the normal force of each plane on its local cross flow, v + x_f r and w − x_f q.
    let fin_y = fin_normal_force(&d.fin_plane, vr[0], vr[1] + xf * w[2]);
    let fin_z = fin_normal_force(&d.fin_plane, vr[0], vr[2] - xf * w[1]);
    let damp_f = Vector3::new(
        -d.axial_k * vr[0] * vr[0].abs() - lin[0] * vr[0],
        -d.crossflow_k * vr[1] * vr[1].abs() - lin[1] * vr[1] + fin_y,
        -d.crossflow_k * vr[2] * vr[2].abs() - lin[2] * vr[2] + fin_z,
    );
    let damp_m = Vector3::new(
        -lin[3] * w[0],
        -d.rate_k * w[1] * w[1].abs() - lin[4] * w[1] - xf * fin_z,
        -d.rate_k * w[2] * w[2].abs() - lin[5] * w[2] + xf * fin_y,
    );

    // Restoring forces: weight at the CG, buoyancy at the CB (g(η) moved to the right side).
    let Trig { sf, cf, st, ct, .. } = *trig;
    let wb = d.weight - air.buoyancy_n;
    let zgw = rg[2] * d.weight;
    let g_f = Vector3::new(-wb * st, wb * ct * sf, wb * ct * cf);
    let g_m = Vector3::new(-zgw * ct * sf, -zgw * st, 0.0);

    let f = damp_f + g_f + f_c + f_wi - f_rb - f_a;
    let mm = damp_m + g_m - m_rb - m_a;
    let rhs = Vector6::new(
        tau[0] + f[0],
        tau[1] + f[1],
        tau[2] + f[2],
        tau[3] + mm[0],
        tau[4] + mm[1],
        tau[5] + mm[2],
    );
    d.mass_matrix_inv * rhs
}

/// Mechanical energy in calm air: kinetic `½ νᵀ (M_RB + M_A) ν` plus the pendulum potential
/// `z_g W (1 − cos φ cos θ)`. The Coriolis terms do no work, so without thrust only damping
/// changes it: it must never rise.
pub fn energy(d: &Derived, nu: &Vector6<f64>, euler: &Vector3<f64>) -> f64 {
    0.5 * nu.dot(&(d.mass_matrix * nu))
        + d.r_g[2] * d.weight * (1.0 - euler[0].cos() * euler[1].cos())
}
