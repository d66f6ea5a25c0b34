//! The airship's dynamics: parameters, added mass, actuators, the nonlinear 6-DOF model, the
//! linearised model of paper eqs. 4-5, the fixed-step RK4 integrator that advances either, and
//! the steady climb the airframe can make ([`climb`]).
//!
//! Everything here is pure: plain data in, plain data out; the simulator (`crate::sim`) owns
//! time, wind look-ups and events.

pub mod actuators;
pub mod added_mass;
pub mod climb;
pub mod fins;
pub mod kinematics;
pub mod linear_eqs_4_5;
pub mod nonlinear;
pub mod params;

pub use actuators::Actuators;
pub use linear_eqs_4_5::LinearModel;
pub use params::{Derived, Params, ParamsError};

use nalgebra::{SVector, Vector3, Vector6};

/// Which equations of motion advance the body velocities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModelKind {
    /// The nonlinear 6-DOF model ([`nonlinear`]).
    #[default]
    Nonlinear,
    /// Paper eqs. 4-5 ([`linear_eqs_4_5`]) for the body velocities and attitude; positions
    /// still follow the full kinematics so the vehicle can fly any heading.
    Linear,
}

impl std::str::FromStr for ModelKind {
    type Err = String;

    /// `nonlinear` or `linear` (for a command-line option).
    fn from_str(s: &str) -> Result<ModelKind, String> {
        match s {
            "nonlinear" => Ok(ModelKind::Nonlinear),
            "linear" => Ok(ModelKind::Linear),
            other => Err(format!(
                "unknown model `{other}`; expected `nonlinear` or `linear`"
            )),
        }
    }
}

/// The full state of the airship.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Position of the CB in the local NED frame, m.
    pub position_ned: Vector3<f64>,
    /// `(φ, θ, ψ)`, rad.
    pub euler: Vector3<f64>,
    /// Ground-relative body velocity `[u v w p q r]`.
    pub nu: Vector6<f64>,
    /// Actual (lagged) actuator values.
    pub actuators: Actuators,
}

type Packed = SVector<f64, 15>;

impl State {
    fn pack(&self) -> Packed {
        let mut x = Packed::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.position_ned);
        x.fixed_rows_mut::<3>(3).copy_from(&self.euler);
        x.fixed_rows_mut::<6>(6).copy_from(&self.nu);
        x[12] = self.actuators.thrust_n;
        x[13] = self.actuators.vector_rad;
        x[14] = self.actuators.tail_n;
        x
    }

    fn unpack(x: &Packed) -> State {
        State {
            position_ned: x.fixed_rows::<3>(0).into_owned(),
            euler: x.fixed_rows::<3>(3).into_owned(),
            nu: x.fixed_rows::<6>(6).into_owned(),
            actuators: Actuators {
                thrust_n: x[12],
                vector_rad: x[13],
                tail_n: x[14],
            },
        }
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.pack().iter().all(|v| v.is_finite())
    }
}

/// The air over one step, as the simulator evaluates it at the centre of buoyancy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirAt {
    /// Air velocity (towards), local NED, m/s.
    pub wind_ned: Vector3<f64>,
    /// The air's acceleration `Dv_w/Dt` following the air, local NED, m/s².
    pub wind_accel_ned: Vector3<f64>,
    /// Buoyancy at the hull's height, N.
    pub buoyancy_n: f64,
}

/// The airship model: derived parameters, the linearisation, and which one runs.
#[derive(Debug, Clone)]
pub struct Airship {
    pub derived: Derived,
    pub linear: LinearModel,
    pub kind: ModelKind,
}

impl Airship {
    /// A model from parameters; the linear model is linearised about air-relative surge `u0`.
    pub fn new(params: Params, kind: ModelKind, u0: f64) -> Airship {
        let derived = Derived::new(params);
        let linear = LinearModel::new(&derived, u0);
        Airship {
            derived,
            linear,
            kind,
        }
    }

    pub fn params(&self) -> &Params {
        &self.derived.params
    }

    /// Steady air moving at `wind_ned`, at the weigh-off density.
    pub fn steady_air(&self, wind_ned: &Vector3<f64>) -> AirAt {
        AirAt {
            wind_ned: *wind_ned,
            wind_accel_ned: Vector3::zeros(),
            buoyancy_n: self.derived.buoyancy,
        }
    }

    /// Time derivative of the state in `air` for an actuator command already clamped to the
    /// limits ([`Actuators::clamped`], once per step). The linear model (the paper's eqs. 4-5) sees only the wind velocity. `trig` holds
    /// the sines and cosines of `x`'s attitude and `vector_sc` those of its vector angle
    /// ([`SubstepTrig`]): computed by the caller, once per value.
    fn derivative(
        &self,
        x: &Packed,
        trig: &kinematics::Trig,
        vector_sc: (f64, f64),
        air: &AirAt,
        clamped: &Actuators,
    ) -> Packed {
        let s = State::unpack(x);
        let p = &self.derived.params;
        let r = kinematics::rotation(trig);
        let rt = r.transpose();
        let wind_body = rt * air.wind_ned;
        let tau = s.actuators.body_force_sc(p, vector_sc);
        let (nu_dot, euler_dot) = match self.kind {
            ModelKind::Nonlinear => {
                let w = Vector3::new(s.nu[3], s.nu[4], s.nu[5]);
                let body_air = nonlinear::BodyAir {
                    wind: wind_body,
                    accel: rt * air.wind_accel_ned,
                    buoyancy_n: air.buoyancy_n,
                };
                (
                    nonlinear::acceleration_trig(&self.derived, &s.nu, trig, &body_air, &tau),
                    kinematics::euler_rates_trig(trig, &w),
                )
            }
            ModelKind::Linear => self.linear.rates(&s.nu, &s.euler, &wind_body, &tau),
        };
        let v = Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
        let pos_dot = r * v;
        let lag = s.actuators.lag_rates(clamped, p);
        let mut d = Packed::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&pos_dot);
        d.fixed_rows_mut::<3>(3).copy_from(&euler_dot);
        d.fixed_rows_mut::<6>(6).copy_from(&nu_dot);
        d[12] = lag[0];
        d[13] = lag[1];
        d[14] = lag[2];
        d
    }

    /// [`Airship::step_in`] in steady air moving at `wind_ned` at the weigh-off density.
    pub fn step_rk4(
        &self,
        state: &State,
        wind_ned: &Vector3<f64>,
        command: &Actuators,
        dt: f64,
    ) -> State {
        self.step_in(state, &self.steady_air(wind_ned), command, dt)
    }

    /// One classical fourth-order Runge-Kutta step of `dt` seconds, the air and the command
    /// held over the step. The yaw angle is wrapped to `(-π, π]` afterwards.
    pub fn step_in(&self, state: &State, air: &AirAt, command: &Actuators, dt: f64) -> State {
        self.step_in_trig(
            state,
            &kinematics::Trig::new(&state.euler),
            air,
            command,
            dt,
        )
    }

    /// [`Airship::step_in`] with the sines and cosines of `state.euler` already known (the
    /// simulator keeps them for its own rotations): the same step, bit for bit, three `sin_cos`
    /// fewer.
    pub fn step_in_trig(
        &self,
        state: &State,
        trig: &kinematics::Trig,
        air: &AirAt,
        command: &Actuators,
        dt: f64,
    ) -> State {
        let x = state.pack();
        let command = &command.clamped(self.params());
        let at = SubstepTrig::new(&state.euler, *trig, state.actuators.vector_rad);
        let k1 = self.derivative(&x, trig, at.vector_sc, air, command);
        let x2 = x + k1 * (dt / 2.0);
        let (t2, v2) = at.of(&x2);
        let k2 = self.derivative(&x2, &t2, v2, air, command);
        let x3 = x + k2 * (dt / 2.0);
        let (t3, v3) = at.of(&x3);
        let k3 = self.derivative(&x3, &t3, v3, air, command);
        let x4 = x + k3 * dt;
        let (t4, v4) = at.of(&x4);
        let k4 = self.derivative(&x4, &t4, v4, air, command);
        let mut next = State::unpack(&(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)));
        next.euler[2] = kinematics::wrap_pi(next.euler[2]);
        next
    }
}

/// The sines and cosines an RK4 stage needs (its attitude's and its vector angle's), from the
/// first stage's: an angle whose bits did not change (the vector servo at rest holds one angle
/// through all four stages, a level hull its roll and pitch) reuses them exactly; one that did
/// moved by at most a few thousandths of a radian, and the angle sums of
/// [`kinematics::sin_cos_near`] give its sine and cosine to a rounding error, without the
/// library call. Always from the first stage's values, so no error carries from stage to
/// stage.
#[derive(Debug, Clone, Copy)]
struct SubstepTrig {
    euler: [f64; 3],
    trig: kinematics::Trig,
    vector_rad: f64,
    vector_sc: (f64, f64),
}

impl SubstepTrig {
    /// The first stage's: `trig` is of `euler`.
    fn new(euler: &Vector3<f64>, trig: kinematics::Trig, vector_rad: f64) -> SubstepTrig {
        SubstepTrig {
            euler: [euler[0], euler[1], euler[2]],
            trig,
            vector_rad,
            vector_sc: vector_rad.sin_cos(),
        }
    }

    /// The sines and cosines at stage state `x`.
    fn of(&self, x: &Packed) -> (kinematics::Trig, (f64, f64)) {
        let euler = Vector3::new(x[3], x[4], x[5]);
        let from = Vector3::from(self.euler);
        let vector_sc = if x[13].to_bits() == self.vector_rad.to_bits() {
            self.vector_sc
        } else {
            kinematics::sin_cos_near(x[13], self.vector_rad, self.vector_sc)
        };
        (kinematics::Trig::near(&euler, &from, &self.trig), vector_sc)
    }
}

#[cfg(test)]
mod tests;
