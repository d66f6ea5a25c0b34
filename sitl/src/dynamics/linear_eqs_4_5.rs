//! Paper eqs. 4 and 5: the airship linearised about straight, level flight at air-relative
//! surge `u0`, split into a longitudinal and a lateral subsystem, each in the form
//!
//! `M ẋ = A x + A_f x_f + Q`
//!
//! - eq. 4 (longitudinal): `x_LG = [Δu, w, q, θ]`, `x_LG,f = [f_xb, f_zb]`,
//!   `Q_LG = [F_x, F_z, M_y, 0]`;
//! - eq. 5 (lateral): `x_LT = [v, p, r, φ, ψ]`, `x_LT,f = [f_yb]`, `Q_LT = [F_y, M_x, M_z, 0, 0]`.
//!
//! The paper's state lists are garbled (`θ, θ̇` swapped, `v_zb` and `ψ̇` repeated in the lateral
//! list); this file reads them as above, force rows first then kinematic rows, matching the
//! order of `Q`. `x` are ground-relative body velocities (deviation `Δu = u − u0` in surge), `x_f`
//! the wind in body axes, and `A_f` is minus the velocity columns of `A`, so only the
//! air-relative velocity matters. `Q` is the actuator force minus the trim force
//! `[X0, 0, −(W−B), 0, 0, 0]` (thrust that balances the axial drag at `u0`, lift that balances
//! the heaviness).
//!
//! Every entry is the analytic derivative of a term of [`super::nonlinear`] at the trim point,
//! named in the comments, so the two models share all their parameters.

use super::params::Derived;
use nalgebra::{SMatrix, SVector, Vector3, Vector6};

/// Longitudinal (eq. 4) and lateral (eq. 5) matrices for one trim speed.
#[derive(Debug, Clone)]
pub struct LinearModel {
    pub u0: f64,
    pub m_lg: SMatrix<f64, 4, 4>,
    pub a_lg: SMatrix<f64, 4, 4>,
    pub af_lg: SMatrix<f64, 4, 2>,
    pub m_lt: SMatrix<f64, 5, 5>,
    pub a_lt: SMatrix<f64, 5, 5>,
    pub af_lt: SMatrix<f64, 5, 1>,
    /// Trim force `[X0, 0, −(W−B), 0, 0, 0]`.
    pub tau_trim: Vector6<f64>,
    m_lg_inv: SMatrix<f64, 4, 4>,
    m_lt_inv: SMatrix<f64, 5, 5>,
}

impl LinearModel {
    /// Linearise about air-relative surge `u0` (m/s), level, no sideslip, no rates.
    pub fn new(d: &Derived, u0: f64) -> LinearModel {
        let m = d.mass;
        let zg = d.r_g[2];
        let [a11, a22, a33] = [d.added_linear[0], d.added_linear[1], d.added_linear[2]];
        let [a44, a55, a66] = [d.added_angular[0], d.added_angular[1], d.added_angular[2]];
        let [ixx, iyy, izz] = [d.inertia[0], d.inertia[1], d.inertia[2]];
        let lin = d.params.drag.linear;
        let xf = d.params.fins.x_m;
        let wb = d.weight - d.buoyancy;
        let zgw = zg * d.weight;
        // Fin lift per unit cross-flow at u0: ½ ρ S_f C_Lα u0.
        let c = d.fin_k * u0.abs();

        #[rustfmt::skip]
        let m_lg = SMatrix::<f64, 4, 4>::new(
            m + a11, 0.0,     m * zg,    0.0,
            0.0,     m + a33, 0.0,       0.0,
            m * zg,  0.0,     iyy + a55, 0.0,
            0.0,     0.0,     0.0,       1.0,
        );
        #[rustfmt::skip]
        let a_lg = SMatrix::<f64, 4, 4>::new(
            // X: axial drag −k u|u| → −2 k u0; linear skin friction; heaviness −(W−B) sin θ.
            -(2.0 * d.axial_k * u0.abs() + lin[0]), 0.0, 0.0, -wb,
            // Z: fin lift −c (w − x_f q); rigid-body and added-mass Coriolis (m + a11) u0 q.
            0.0, -(c + lin[2]), (m + a11) * u0 + c * xf, 0.0,
            // M: Munk moment (a33 − a11) u0 w; fin moment; pitch damping; pendulum −z_g W θ.
            0.0, (a33 - a11) * u0 + c * xf, -(lin[4] + c * xf * xf), -zgw,
            // θ̇ = q.
            0.0, 0.0, 1.0, 0.0,
        );
        let af_lg = -SMatrix::<f64, 4, 2>::from_columns(&[a_lg.column(0), a_lg.column(1)]);

        #[rustfmt::skip]
        let m_lt = SMatrix::<f64, 5, 5>::new(
            m + a22,  -m * zg,   0.0,       0.0, 0.0,
            -m * zg,  ixx + a44, 0.0,       0.0, 0.0,
            0.0,      0.0,       izz + a66, 0.0, 0.0,
            0.0,      0.0,       0.0,       1.0, 0.0,
            0.0,      0.0,       0.0,       0.0, 1.0,
        );
        #[rustfmt::skip]
        let a_lt = SMatrix::<f64, 5, 5>::new(
            // Y: fin lift −c (v + x_f r); Coriolis −(m + a11) u0 r; heaviness (W−B) φ.
            -(c + lin[1]), 0.0, -(m + a11) * u0 - c * xf, wb, 0.0,
            // K: roll damping; rigid-body Coriolis m z_g u0 r; pendulum −z_g W φ.
            0.0, -lin[3], m * zg * u0, -zgw, 0.0,
            // N: Munk moment (a11 − a22) u0 v; fin moment; yaw damping.
            (a11 - a22) * u0 - c * xf, 0.0, -(lin[5] + c * xf * xf), 0.0, 0.0,
            // φ̇ = p, ψ̇ = r.
            0.0, 1.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 1.0, 0.0, 0.0,
        );
        let af_lt = -SMatrix::<f64, 5, 1>::from_columns(&[a_lt.column(0)]);

        let tau_trim = Vector6::new(
            d.axial_k * u0 * u0.abs() + lin[0] * u0,
            0.0,
            -wb,
            0.0,
            0.0,
            0.0,
        );
        LinearModel {
            u0,
            m_lg_inv: m_lg.try_inverse().expect("M_LG is positive definite"),
            m_lt_inv: m_lt.try_inverse().expect("M_LT is positive definite"),
            m_lg,
            a_lg,
            af_lg,
            m_lt,
            a_lt,
            af_lt,
            tau_trim,
        }
    }

    /// Eq. 4: `ẋ_LG = M_LG⁻¹ (A_LG x_LG + A_LG,f x_LG,f + Q_LG)`.
    pub fn longitudinal_rate(
        &self,
        x: &SVector<f64, 4>,
        xf: &SVector<f64, 2>,
        q: &SVector<f64, 4>,
    ) -> SVector<f64, 4> {
        self.m_lg_inv * (self.a_lg * x + self.af_lg * xf + q)
    }

    /// Eq. 5: `ẋ_LT = M_LT⁻¹ (A_LT x_LT + A_LT,f x_LT,f + Q_LT)`.
    pub fn lateral_rate(
        &self,
        x: &SVector<f64, 5>,
        xf: &SVector<f64, 1>,
        q: &SVector<f64, 5>,
    ) -> SVector<f64, 5> {
        self.m_lt_inv * (self.a_lt * x + self.af_lt * xf + q)
    }

    /// The full-state view used by the simulator: `(ν̇, [φ̇, θ̇, ψ̇])` from eqs. 4 and 5 for body
    /// velocity `nu`, attitude `euler`, body-axis wind `wind_body` and actuator force `tau`.
    pub fn rates(
        &self,
        nu: &Vector6<f64>,
        euler: &Vector3<f64>,
        wind_body: &Vector3<f64>,
        tau: &Vector6<f64>,
    ) -> (Vector6<f64>, Vector3<f64>) {
        let q = tau - self.tau_trim;
        let lg = self.longitudinal_rate(
            &SVector::<f64, 4>::new(nu[0] - self.u0, nu[2], nu[4], euler[1]),
            &SVector::<f64, 2>::new(wind_body[0], wind_body[2]),
            &SVector::<f64, 4>::new(q[0], q[2], q[4], 0.0),
        );
        let lt = self.lateral_rate(
            &SVector::<f64, 5>::new(nu[1], nu[3], nu[5], euler[0], euler[2]),
            &SVector::<f64, 1>::new(wind_body[1]),
            &SVector::<f64, 5>::new(q[1], q[3], q[5], 0.0, 0.0),
        );
        (
            Vector6::new(lg[0], lt[0], lg[1], lt[1], lg[2], lt[2]),
            Vector3::new(lt[3], lg[3], lt[4]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{nonlinear, Params};

    /// Every entry of eqs. 4-5 is the derivative of the nonlinear model at trim: compare
    /// `M⁻¹ A` with central differences of the nonlinear acceleration, state by state.
    #[test]
    fn matrices_are_the_jacobian_of_the_nonlinear_model() {
        let d = Derived::new(Params::default());
        let u0 = 1.0;
        let l = LinearModel::new(&d, u0);
        let tau = l.tau_trim;
        let trim_nu = Vector6::new(u0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let f = |nu: &Vector6<f64>, eu: &Vector3<f64>, wind: &Vector3<f64>| {
            nonlinear::acceleration(&d, nu, eu, wind, &tau)
        };
        // Trim is an equilibrium of both.
        assert!(f(&trim_nu, &Vector3::zeros(), &Vector3::zeros()).norm() < 1e-12);
        let h = 1e-6;
        // (ν index, or 6 + euler index) → (row in ν̇) for each linear-model column.
        let lg_cols = [0usize, 2, 4, 7];
        let lt_cols = [1usize, 3, 5, 6];
        let lg = l.m_lg_inv * l.a_lg;
        let lt = l.m_lt_inv * l.a_lt;
        let deriv = |col: usize| {
            let (mut np, mut nm) = (trim_nu, trim_nu);
            let (mut ep, mut em) = (Vector3::zeros(), Vector3::zeros());
            if col < 6 {
                np[col] += h;
                nm[col] -= h;
            } else {
                ep[col - 6] += h;
                em[col - 6] -= h;
            }
            (f(&np, &ep, &Vector3::zeros()) - f(&nm, &em, &Vector3::zeros())) / (2.0 * h)
        };
        for (j, &col) in lg_cols.iter().enumerate() {
            let num = deriv(col);
            for (i, &row) in [0usize, 2, 4].iter().enumerate() {
                assert!(
                    (lg[(i, j)] - num[row]).abs() < 1e-6,
                    "LG ({i},{j}): {} vs {}",
                    lg[(i, j)],
                    num[row]
                );
            }
        }
        for (j, &col) in lt_cols.iter().enumerate() {
            let num = deriv(col);
            for (i, &row) in [1usize, 3, 5].iter().enumerate() {
                assert!(
                    (lt[(i, j)] - num[row]).abs() < 1e-6,
                    "LT ({i},{j}): {} vs {}",
                    lt[(i, j)],
                    num[row]
                );
            }
        }
        // The wind columns: A_f is minus the velocity columns, and matches the nonlinear model's
        // response to a body-axis wind.
        for (k, row_set) in [(0usize, 0usize), (2, 1)] {
            let mut wp = Vector3::zeros();
            wp[k] = h;
            let num = (f(&trim_nu, &Vector3::zeros(), &wp)
                - f(&trim_nu, &Vector3::zeros(), &(-wp)))
                / (2.0 * h);
            let af = l.m_lg_inv * l.af_lg;
            for (i, &row) in [0usize, 2, 4].iter().enumerate() {
                assert!((af[(i, row_set)] - num[row]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn longitudinal_motion_is_stable() {
        let d = Derived::new(Params::default());
        let l = LinearModel::new(&d, 1.0);
        let eig = (l.m_lg_inv * l.a_lg).complex_eigenvalues();
        assert!(eig.iter().all(|e| e.re < 0.0), "{eig:?}");
    }
}
