//! The nonlinear 6-DOF airship about the centre of buoyancy (CB):
//!
//! `M_RB ν̇ + C_RB(ν) ν + M_A ν̇_r + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ`
//!
//! with `ν = [u v w p q r]` the ground-relative body velocity and `ν_r = ν − [Rᵀ v_wind; 0]`
//! the air-relative one: the wind enters only through `ν_r` (drag, fins, added-mass forces).
//! For a wind steady in the local frame, `ν̇_r = ν̇ + ω × v_c` (`v_c = Rᵀ v_wind`); the
//! air-mass acceleration along the path (Froude-Krylov force of a gusting or spatially varying
//! wind) is neglected: the wind changes over tens of metres while the vehicle moves at 1 m/s.

use super::kinematics::Trig;
use super::params::Derived;
use nalgebra::{Vector3, Vector6};

/// `ν̇` of the nonlinear model for body velocity `nu`, attitude `euler = (φ, θ, ψ)`, wind in
/// body axes `wind_body` and actuator force `tau`.
pub fn acceleration(
    d: &Derived,
    nu: &Vector6<f64>,
    euler: &Vector3<f64>,
    wind_body: &Vector3<f64>,
    tau: &Vector6<f64>,
) -> Vector6<f64> {
    acceleration_trig(d, nu, &Trig::new(euler), wind_body, tau)
}

/// [`acceleration`] with the attitude's sines and cosines precomputed.
pub fn acceleration_trig(
    d: &Derived,
    nu: &Vector6<f64>,
    trig: &Trig,
    wind_body: &Vector3<f64>,
    tau: &Vector6<f64>,
) -> Vector6<f64> {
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

    // Damping on the air-relative velocity.
    let lin = &d.params.drag.linear;
    let xf = d.params.fins.x_m;
    let ur_abs = vr[0].abs();
    // Fins: lift on the local cross flow at the fins, v + x_f r and w − x_f q.
    let fin_y = -d.fin_k * ur_abs * (vr[1] + xf * w[2]);
    let fin_z = -d.fin_k * ur_abs * (vr[2] - xf * w[1]);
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
    let wb = d.weight - d.buoyancy;
    let zgw = rg[2] * d.weight;
    let g_f = Vector3::new(-wb * st, wb * ct * sf, wb * ct * cf);
    let g_m = Vector3::new(-zgw * ct * sf, -zgw * st, 0.0);

    let f = damp_f + g_f + f_c - f_rb - f_a;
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
