//! Tests of the integrated dynamics: rest, energy, drift, and linear/nonlinear agreement.

use super::*;

fn at_rest() -> State {
    State {
        position_ned: Vector3::new(10.0, -5.0, -20.0),
        euler: Vector3::new(0.0, 0.0, 1.0),
        nu: Vector6::zeros(),
        actuators: Actuators::default(),
    }
}

fn run(
    ship: &Airship,
    mut s: State,
    wind: Vector3<f64>,
    cmd: Actuators,
    seconds: f64,
    mut each_second: impl FnMut(f64, &State),
) -> State {
    let dt = 0.01;
    let n = (seconds / dt).round() as usize;
    for i in 1..=n {
        s = ship.step_rk4(&s, &wind, &cmd, dt);
        if i % 100 == 0 {
            each_second(i as f64 * dt, &s);
        }
    }
    s
}

#[test]
fn neutrally_buoyant_vehicle_at_rest_in_calm_air_stays_put() {
    // (The linear model is linearised about cruise at u0, not about rest: not tested here.)
    let ship = Airship::new(Params::default(), ModelKind::Nonlinear, 1.0);
    let s0 = at_rest();
    let s = run(
        &ship,
        s0,
        Vector3::zeros(),
        Actuators::default(),
        600.0,
        |_, _| {},
    );
    assert!(s.is_finite());
    assert!(
        (s.position_ned - s0.position_ned).norm() < 1e-9,
        "{:?}",
        s.position_ned
    );
    assert!((s.euler - s0.euler).norm() < 1e-9);
    assert!(s.nu.norm() < 1e-9);
}

#[test]
fn energy_decays_without_thrust() {
    let ship = Airship::new(Params::default(), ModelKind::Nonlinear, 1.0);
    let mut s = at_rest();
    s.nu = Vector6::new(1.5, -0.4, 0.3, 0.05, -0.04, 0.08);
    s.euler = Vector3::new(0.2, -0.15, 0.0);
    let d = &ship.derived;
    let mut last = nonlinear::energy(d, &s.nu, &s.euler);
    let e0 = last;
    let s = run(
        &ship,
        s,
        Vector3::zeros(),
        Actuators::default(),
        300.0,
        |t, s| {
            let e = nonlinear::energy(d, &s.nu, &s.euler);
            assert!(e.is_finite());
            assert!(e <= last + 1e-9, "energy rose at t = {t}: {last} -> {e}");
            last = e;
        },
    );
    assert!(last < 0.05 * e0, "energy {last} of {e0} after 300 s");
    assert!(s.euler[0].abs() < 0.05 && s.euler[1].abs() < 0.05);
}

#[test]
fn without_thrust_the_hull_drifts_with_the_wind() {
    let ship = Airship::new(Params::default(), ModelKind::Nonlinear, 1.0);
    // Wind 0.4 m/s towards the north, hull heading east (broadside), starting at rest.
    let wind = Vector3::new(0.4, 0.0, 0.0);
    let mut s = at_rest();
    s.euler[2] = std::f64::consts::FRAC_PI_2;
    let mut prev_gap = f64::INFINITY;
    let s = run(&ship, s, wind, Actuators::default(), 400.0, |t, s| {
        let v = kinematics::body_to_ned(&s.euler) * Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
        let gap = (v - wind).norm();
        if t >= 5.0 {
            assert!(
                gap <= prev_gap + 1e-6,
                "t = {t}: gap {gap} after {prev_gap}"
            );
        }
        prev_gap = gap;
    });
    let v = kinematics::body_to_ned(&s.euler) * Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
    assert!(v[0] > 0.85 * 0.4, "ground speed north {} after 400 s", v[0]);
    assert!(v[1].abs() < 0.05 && v[2].abs() < 0.01, "{v:?}");
    // It has moved downwind by a good fraction of 400 s × 0.4 m/s.
    assert!(s.position_ned[0] - 10.0 > 100.0);
}

/// Both models from the same small perturbation of the trim at 1 m/s (scaled by `eps`), trim
/// thrust held, in a light wind: returns (largest velocity gap, largest velocity deviation,
/// largest attitude gap, largest attitude change, final position gap).
fn linear_vs_nonlinear(eps: f64) -> (f64, f64, f64, f64, f64) {
    let p = Params::default();
    let non = Airship::new(p, ModelKind::Nonlinear, 1.0);
    let lin = Airship::new(p, ModelKind::Linear, 1.0);
    let trim = Actuators {
        thrust_n: lin.linear.tau_trim[0],
        vector_rad: 0.0,
        tail_n: 0.0,
    };
    let mut s0 = at_rest();
    s0.euler = Vector3::new(2.0 * eps, eps, 0.3);
    s0.nu = Vector6::new(
        1.0 + 4.0 * eps,
        2.0 * eps,
        -2.0 * eps,
        0.4 * eps,
        -0.2 * eps,
        0.6 * eps,
    );
    s0.actuators = trim;
    let wind = Vector3::new(6.0 * eps, -8.0 * eps, 0.0);
    let (mut a, mut b) = (s0, s0);
    let (mut gap, mut dev, mut agap, mut turn) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for _ in 0..20 {
        a = run(&non, a, wind, trim, 1.0, |_, _| {});
        b = run(&lin, b, wind, trim, 1.0, |_, _| {});
        dev = dev.max((a.nu - Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)).norm());
        gap = gap.max((a.nu - b.nu).norm());
        turn = turn.max((a.euler - s0.euler).norm());
        agap = agap.max((a.euler - b.euler).norm());
    }
    (
        gap,
        dev,
        agap,
        turn,
        (a.position_ned - b.position_ned).norm(),
    )
}

#[test]
fn linear_and_nonlinear_agree_for_small_motions() {
    let (gap, dev, agap, turn, pgap) = linear_vs_nonlinear(1e-3);
    assert!(
        dev > 0.002 && turn > 0.002,
        "the motion was not excited: {dev} {turn}"
    );
    assert!(
        gap < 0.12 * dev,
        "velocities differ by {gap} for motions of {dev}"
    );
    assert!(
        agap < 0.12 * turn,
        "attitudes differ by {agap} for turns of {turn}"
    );
    assert!(pgap < 0.05, "positions differ by {pgap} m");
    // The gap is of second order: halving the motion halves the relative gap.
    let (gap2, dev2, ..) = linear_vs_nonlinear(0.5e-3);
    let (r1, r2) = (gap / dev, gap2 / dev2);
    assert!(r2 < 0.6 * r1, "relative gap {r2} at half amplitude vs {r1}");
}

#[test]
fn model_kind_parses() {
    assert_eq!("linear".parse::<ModelKind>(), Ok(ModelKind::Linear));
    assert_eq!("nonlinear".parse::<ModelKind>(), Ok(ModelKind::Nonlinear));
    let e = "6dof".parse::<ModelKind>().unwrap_err();
    assert!(e.contains("`6dof`") && e.contains("expected"), "{e}");
}

#[test]
fn trim_thrust_holds_cruise_speed() {
    let ship = Airship::new(Params::default(), ModelKind::Nonlinear, 1.0);
    let trim = Actuators {
        thrust_n: ship.linear.tau_trim[0],
        vector_rad: 0.0,
        tail_n: 0.0,
    };
    let mut s = at_rest();
    s.nu[0] = 1.0;
    s.actuators = trim;
    let s = run(&ship, s, Vector3::zeros(), trim, 120.0, |_, _| {});
    assert!((s.nu[0] - 1.0).abs() < 1e-3, "{}", s.nu[0]);
    assert!(s.euler[1].abs() < 0.01 && s.nu.fixed_rows::<5>(1).norm() < 1e-3);
}

mod finite {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Any state a flight can reach, any command (even NaN or huge), any wind up to a gale
        /// for a blimp: 20 s later everything is still finite.
        #[test]
        fn no_nan_from_any_state_or_command(
            nu in proptest::array::uniform6(-2.0f64..2.0),
            roll in -0.5f64..0.5, pitch in -0.5f64..0.5, yaw in -4.0f64..4.0,
            thrust in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), -10.0f64..10.0],
            vector in -4.0f64..4.0,
            tail in prop_oneof![Just(f64::NEG_INFINITY), -1.0f64..1.0],
            wind in proptest::array::uniform3(-3.0f64..3.0),
            linear in any::<bool>(),
        ) {
            let kind = if linear { ModelKind::Linear } else { ModelKind::Nonlinear };
            let ship = Airship::new(Params::default(), kind, 1.0);
            let mut s = at_rest();
            s.nu = Vector6::from(nu);
            s.nu.fixed_rows_mut::<3>(3).scale_mut(0.1);
            s.euler = Vector3::new(roll, pitch, yaw);
            let cmd = Actuators { thrust_n: thrust, vector_rad: vector, tail_n: tail };
            let s = run(&ship, s, Vector3::from(wind), cmd, 20.0, |_, _| {});
            prop_assert!(s.is_finite(), "{:?}", s);
            prop_assert!(s.euler[2].abs() <= std::f64::consts::PI + 1e-12);
        }
    }
}

#[test]
fn stalled_fins_weathervane_a_hull_hanging_in_a_cross_wind() {
    // At rest in a 1 m/s wind from the side, the linear fins give no force (no surge, no lift);
    // stalled fins are a flat plate broadside to the air: a side force at x_f, hence a yaw
    // moment that turns the nose.
    let linear = Params::default();
    let stall = linear
        .with_overrides(&[("fins.stall_deg".into(), "25".into())])
        .expect("a valid stall angle");
    for bad in ["4", "91", "nan"] {
        let e = linear
            .with_overrides(&[("fins.stall_deg".into(), bad.into())])
            .unwrap_err()
            .to_string();
        assert!(e.contains("fins.stall_deg"), "{bad}: {e}");
    }
    let (dl, ds) = (Derived::new(linear), Derived::new(stall));
    let nu = Vector6::zeros();
    let euler = Vector3::zeros();
    let wind_body = Vector3::new(0.0, 1.0, 0.0);
    let tau = Vector6::zeros();
    let al = nonlinear::acceleration(&dl, &nu, &euler, &wind_body, &tau);
    let as_ = nonlinear::acceleration(&ds, &nu, &euler, &wind_body, &tau);
    // Air-relative cross flow −1 m/s at the fins: the plate pushes +½ρ S C_N90 · 1 · 1 along y.
    let push = ds.fin_plane.plate_k;
    let xf = stall.fins.x_m;
    let want = ds.mass_matrix_inv * Vector6::new(0.0, push, 0.0, 0.0, 0.0, xf * push);
    let got = as_ - al;
    assert!(
        (got - want).norm() < 1e-9 * want.norm(),
        "{got:?} vs {want:?}"
    );
    assert!(want[5].abs() > 1e-3, "a yaw acceleration worth the name");
    // The default vehicle's fins are untouched by the new keys.
    assert!(dl.fin_plane.stall_rad.is_none());
}

/// RK4 as written out before the stages shared their sines and cosines: every stage computes
/// its attitude's and its vector angle's afresh, and clamps the command itself.
fn step_afresh(ship: &Airship, state: &State, air: &AirAt, command: &Actuators, dt: f64) -> State {
    let d = |x: &Packed| {
        let s = State::unpack(x);
        let trig = kinematics::Trig::new(&s.euler);
        let clamped = command.clamped(ship.params());
        ship.derivative(x, &trig, s.actuators.vector_rad.sin_cos(), air, &clamped)
    };
    let x = state.pack();
    let k1 = d(&x);
    let k2 = d(&(x + k1 * (dt / 2.0)));
    let k3 = d(&(x + k2 * (dt / 2.0)));
    let k4 = d(&(x + k3 * dt));
    let mut next = State::unpack(&(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)));
    next.euler[2] = kinematics::wrap_pi(next.euler[2]);
    next
}

/// The shared sines and cosines move a step by no more than rounding: through a flight whose
/// vector servo moves, then rests (commanded to stay where it is), then flies the zero command,
/// for both models, each step from the same state agrees with RK4 written out with the
/// library's `sin_cos` at every stage to a few units in the last place, and the two flights
/// flown apart for 30 s stay within 1e-12 of each other.
#[test]
fn shared_trigonometry_moves_a_step_by_rounding_only() {
    for kind in [ModelKind::Nonlinear, ModelKind::Linear] {
        let ship = Airship::new(Params::default(), kind, 1.0);
        let air = AirAt {
            wind_ned: Vector3::new(0.3, -0.2, 0.05),
            wind_accel_ned: Vector3::new(0.01, 0.0, -0.002),
            buoyancy_n: ship.derived.buoyancy,
        };
        let mut a = at_rest();
        a.euler = Vector3::new(0.05, -0.03, 3.1);
        let mut b = a;
        let (mut rested, mut differ) = (0, 0);
        let (mut worst_step, mut worst_flight) = (0.0f64, 0.0f64);
        for i in 0..3000 {
            let cmd = match i {
                0..=999 => Actuators {
                    thrust_n: 0.6,
                    vector_rad: 0.4 * (i as f64 * 0.01).sin(),
                    tail_n: 0.05,
                },
                // The servo held where it is (as the simulator holds it disarmed).
                1000..=1999 => Actuators {
                    thrust_n: 0.3,
                    vector_rad: a.actuators.vector_rad,
                    tail_n: -0.02,
                },
                _ => Actuators::default(),
            };
            let clamped = cmd.clamped(ship.params());
            if a.actuators.vector_rad.to_bits() == clamped.vector_rad.to_bits() {
                rested += 1;
            }
            let trig = kinematics::Trig::new(&a.euler);
            let shared = ship.step_in_trig(&a, &trig, &air, &cmd, 0.01);
            let afresh = step_afresh(&ship, &a, &air, &cmd, 0.01);
            for (s, f) in shared.pack().iter().zip(afresh.pack().iter()) {
                differ += usize::from(s != f);
                worst_step = worst_step.max((s - f).abs() / (1.0 + f.abs()));
            }
            a = shared;
            b = step_afresh(&ship, &b, &air, &cmd, 0.01);
            worst_flight = worst_flight.max((a.pack() - b.pack()).abs().max());
        }
        assert!(worst_step < 1e-15, "{kind:?}: a step moved {worst_step:e}");
        assert!(
            worst_flight < 1e-12,
            "{kind:?}: the flights {worst_flight:e} apart"
        );
        assert!(differ > 0, "{kind:?}: the angle sums were never exercised");
        assert!(
            rested > 0,
            "the servo never rested: the reuse was not exercised"
        );
    }
}
