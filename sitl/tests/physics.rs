//! The SITL airship as a whole: the stepping simulator with its controller, wind and terrain.

use leeway::grid::Grid;
use leeway::mission::{Mission, Rewards, Vehicle};
use leeway::terrain::{AnalyticTerrain, HeightMap, Hill, Terrain};
use leeway::wind::WindRule;
use leeway_sitl::dynamics::{ModelKind, Params};
use leeway_sitl::log::{CsvLog, HEADER};
use leeway_sitl::sim::{Mode, Setpoint, SimConfig, SimError, SimEvent, Simulator, StartPose};
use leeway_sitl::wind::{vtk, TruthWind, WindError, WindGrid};

fn mission(hills: Vec<Hill>, slope_x: f64) -> Mission {
    Mission {
        name: "test".into(),
        site: None,
        grid: Grid::PAPER,
        vehicle: Vehicle::PAPER,
        terrain: Terrain::Analytic(AnalyticTerrain {
            base: 0.0,
            slope_x,
            slope_y: 0.0,
            x0: -100.0,
            y0: 0.0,
            hills,
        }),
        wind: WindRule::Uniform {
            speed: 0.0,
            towards_deg: 0.0,
        },
        wind_field: None,
        flow_ground: Default::default(),
        destination: [-95.0, -5.0],
        starts: vec![],
        obstacles: vec![],
        rewards: Rewards::default(),
    }
}

fn paper_hills() -> Vec<Hill> {
    vec![
        Hill {
            name: "A".into(),
            x: 0.0,
            y: 0.0,
            radius: 50.0,
            height: 30.0,
        },
        Hill {
            name: "B".into(),
            x: -20.0,
            y: 20.0,
            radius: 15.0,
            height: 40.0,
        },
    ]
}

fn flat() -> Mission {
    mission(vec![], 0.0)
}

fn start(x: f64, y: f64, heading_deg: f64) -> StartPose {
    StartPose { x, y, heading_deg }
}

fn sim(cfg: SimConfig) -> Simulator {
    Simulator::new(cfg).expect("valid config")
}

fn guided(s: &mut Simulator) {
    s.set_armed(true).unwrap();
    s.set_mode(Mode::Guided);
}

/// Run `seconds`, refreshing the setpoint every 0.5 s from `f(observation)` (like the daemon);
/// returns the observations once a second.
fn fly(
    s: &mut Simulator,
    seconds: f64,
    mut f: impl FnMut(&leeway_sitl::sim::Observation) -> Setpoint,
) -> Vec<leeway_sitl::sim::Observation> {
    let mut out = Vec::new();
    let n = (seconds / 0.5).round() as usize;
    for k in 0..n {
        let o = s.observe();
        if k % 2 == 0 {
            out.push(o);
        }
        let sp = f(&o);
        s.set_setpoint(sp, s.time_s());
        s.step_for(0.5);
    }
    out.push(s.observe());
    out
}

#[test]
fn hover_stays_put_in_calm_air() {
    let mut s = sim(SimConfig::new(flat(), start(10.0, 20.0, 45.0)));
    s.set_armed(true).unwrap();
    let o0 = s.observe();
    assert_eq!(o0.mode, Mode::Hold);
    assert!((o0.height_agl - 5.0).abs() < 1e-12);
    s.step_for(300.0);
    let o = s.observe();
    for k in 0..3 {
        assert!(
            (o.position_ned[k] - o0.position_ned[k]).abs() < 0.05,
            "{o:?}"
        );
    }
    assert!((o.attitude_rpy[2] - o0.attitude_rpy[2]).abs() < 1e-3);
    assert!(!o.crashed && o.position_ned.iter().all(|v| v.is_finite()));
    assert!(s.take_events().is_empty());
}

#[test]
fn surge_step_settles_within_the_acceleration_limit() {
    let mut s = sim(SimConfig::new(flat(), start(-90.0, 0.0, 0.0)));
    guided(&mut s);
    let z = s.observe().position_ned[2];
    let obs = fly(&mut s, 90.0, |_| Setpoint {
        surge_mps: 1.0,
        yaw_rate_rad_s: 0.0,
        z_ned_m: z,
    });
    let u: Vec<f64> = obs.iter().map(|o| o.airspeed_body[0]).collect();
    // Acceleration limit 0.05 m/s²: at most 0.05 m/s gained per second, with 20 % slack for
    // the pitch coupling of the surge mass (the gondola thrust pitches the hull).
    for w in u.windows(2) {
        assert!(w[1] - w[0] < 0.06, "surge rose by {} in 1 s", w[1] - w[0]);
    }
    assert!(u[10] < 0.6, "too fast for the limit: {}", u[10]);
    let peak = u.iter().cloned().fold(0.0, f64::max);
    assert!(peak < 1.05, "overshoot: {peak}");
    for (t, v) in u.iter().enumerate().skip(50) {
        assert!((v - 1.0).abs() < 0.02, "t = {t}: surge {v}");
    }
    let o = obs.last().unwrap();
    assert!(
        o.attitude_rpy[2].abs() < 0.02 && (o.height_agl - 5.0).abs() < 0.1,
        "{o:?}"
    );
}

#[test]
fn yaw_rate_step_settles_and_respects_the_yaw_acceleration() {
    let mut s = sim(SimConfig::new(flat(), start(0.0, 0.0, 0.0)));
    guided(&mut s);
    let z = s.observe().position_ned[2];
    // Cruise first, then ask for 3°/s.
    fly(&mut s, 40.0, |_| Setpoint {
        surge_mps: 1.0,
        yaw_rate_rad_s: 0.0,
        z_ned_m: z,
    });
    let target = 3f64.to_radians();
    let obs = fly(&mut s, 60.0, |_| Setpoint {
        surge_mps: 1.0,
        yaw_rate_rad_s: target,
        z_ned_m: z,
    });
    let r: Vec<f64> = obs.iter().map(|o| o.body_rates[2]).collect();
    // The tail gives 0.023 rad/s²; the aerodynamic moments in the turn entry add a little.
    for w in r.windows(2) {
        assert!(
            (w[1] - w[0]).abs() < 0.03,
            "yaw acceleration {} rad/s²",
            w[1] - w[0]
        );
    }
    assert!(r[1] < 0.6 * target, "yaw rate rose too fast: {}", r[1]);
    for (t, v) in r.iter().enumerate().skip(20) {
        assert!(
            (v - target).abs() < 0.1 * target,
            "t = {t}: yaw rate {v} vs {target}"
        );
    }
    let o = obs.last().unwrap();
    assert!((o.height_agl - 5.0).abs() < 0.3, "{o:?}");
    assert!(o.attitude_rpy[0].abs() < 0.05);
}

#[test]
fn without_thrust_the_hull_drifts_with_the_wind() {
    let mut cfg = SimConfig::new(flat(), start(-50.0, 0.0, 90.0));
    cfg.wind = TruthWind::Uniform {
        speed: 0.4,
        towards_deg: 0.0,
        up_mps: 0.0,
    };
    let mut s = sim(cfg);
    // Starts at rest relative to the air, so it already moves with it, and keeps doing so.
    assert!((s.observe().velocity_ned[0] - 0.4).abs() < 1e-9);
    s.step_for(200.0);
    let o = s.observe();
    assert!(!o.armed && o.actuators.thrust_n == 0.0);
    assert!((o.velocity_ned[0] - 0.4).abs() < 0.01, "{o:?}");
    assert!(o.position_ned[0] > -50.0 + 0.39 * 200.0);
    // In calm air nothing moves.
    let mut cfg = SimConfig::new(flat(), start(-50.0, 0.0, 90.0));
    cfg.wind = TruthWind::Uniform {
        speed: 0.0,
        towards_deg: 0.0,
        up_mps: 0.0,
    };
    let mut calm = sim(cfg);
    calm.step_for(1.0);
    assert!(calm.observe().velocity_ned[0].abs() < 1e-12);
}

#[test]
fn drifting_into_stronger_wind_it_picks_up_the_wind_speed() {
    // A gridded field: 0.4 m/s towards north beyond x = -60, calm before x = -80, ramped.
    let dir = tempfile::tempdir().unwrap();
    let ramp = |x: f64| {
        let t = ((x + 80.0) / 20.0).clamp(0.0, 1.0);
        0.4 * t * t * (3.0 - 2.0 * t)
    };
    let g = WindGrid::from_fn(
        [-110.0, -110.0, -5.0],
        [2.0, 10.0, 5.0],
        [111, 23, 6],
        |x, _, _| [ramp(x), 0.0, 0.0],
    );
    let p = dir.path().join("ramp.vtk");
    vtk::write(&g, &p, vtk::Encoding::Binary).unwrap();
    // Broadside to the wind, disarmed, at rest relative to the air where the wind is 0.2 m/s.
    let mut cfg = SimConfig::new(flat(), start(-70.0, 0.0, 90.0));
    cfg.wind = TruthWind::Field { path: p };
    let mut s = sim(cfg);
    let v0 = s.observe().velocity_ned[0];
    assert!((v0 - 0.2).abs() < 0.01, "{v0}");
    let mut last = v0;
    for _ in 0..60 {
        s.step_for(5.0);
        let o = s.observe();
        let v = o.velocity_ned[0];
        assert!(v >= last - 1e-3 && v < 0.401, "{v} after {last}");
        assert!(o.actuators.thrust_n == 0.0 && o.actuators.tail_n == 0.0);
        last = v;
    }
    // The drag on the air-relative velocity has brought it close to the wind's speed.
    assert!(last > 0.37, "ground speed {last} after 300 s");
}

#[test]
fn height_hold_follows_the_gentle_slope() {
    // The paper's 3 % slope, flown uphill (+x) at 1 m/s, target 5 m above the ground below.
    let m = mission(vec![], 0.03);
    let t = m.terrain.clone();
    let mut s = sim(SimConfig::new(m, start(-95.0, 0.0, 0.0)));
    guided(&mut s);
    let obs = fly(&mut s, 150.0, |o| Setpoint {
        surge_mps: 1.0,
        yaw_rate_rad_s: 0.0,
        z_ned_m: -(t.height(o.position_ned[0], o.position_ned[1]) + 5.0),
    });
    for o in obs.iter().skip(30) {
        assert!(
            (o.height_agl - 5.0).abs() < 0.5,
            "t = {}: AGL {}",
            o.time_s,
            o.height_agl
        );
    }
    let o = obs.last().unwrap();
    assert!(!o.crashed && o.position_ned[0] > 10.0, "{o:?}");
}

#[test]
fn steep_hill_b_cannot_be_followed_at_1_mps() {
    // Heading 180° (towards -x) straight at hill B (x = -20, y = 20, R = 15, H = 40).
    let m = mission(paper_hills(), 0.03);
    let t = m.terrain.clone();
    let mut s = sim(SimConfig::new(m, start(15.0, 20.0, 180.0)));
    guided(&mut s);
    let obs = fly(&mut s, 120.0, |o| Setpoint {
        surge_mps: 1.0,
        yaw_rate_rad_s: 0.0,
        z_ned_m: -(t.height(o.position_ned[0], o.position_ned[1]) + 5.0),
    });
    let crashed = obs.last().unwrap().crashed;
    let max_agl = obs.iter().map(|o| o.height_agl).fold(f64::MIN, f64::max);
    assert!(
        crashed || max_agl > 10.0,
        "followed hill B: crashed {crashed}, max AGL {max_agl}"
    );
    if crashed {
        let ev = s.take_events();
        let c = ev
            .iter()
            .find_map(|e| match e {
                SimEvent::Crashed { x, y, z } => Some((*x, *y, *z)),
                _ => None,
            })
            .expect("a crash event");
        // On hill B's face, at the ground.
        let d = ((c.0 + 20.0).powi(2) + (c.1 - 20.0).powi(2)).sqrt();
        assert!(d < 16.0, "crash at {c:?}");
        assert!(
            (-c.2 - t.height(c.0, c.1)).abs() < 0.2,
            "crash point not at the ground: {c:?}"
        );
    }
}

#[test]
fn crash_stops_the_vehicle_and_refuses_arming() {
    let m = flat();
    let mut s = sim(SimConfig::new(m, start(0.0, 0.0, 0.0)));
    guided(&mut s);
    // Descend to 0.5 m above ground: below the hull's radius.
    let obs = fly(&mut s, 200.0, |_| Setpoint {
        surge_mps: 0.0,
        yaw_rate_rad_s: 0.0,
        z_ned_m: -0.5,
    });
    let o = obs.last().unwrap();
    assert!(o.crashed, "{o:?}");
    // The gondola hangs 1.35 m below the centre of buoyancy, 0.35 m under the hull: it is what
    // touches first (the hull alone would let the centre come down to 1.0 m).
    assert!(
        (o.height_agl - 1.35).abs() < 0.05,
        "gondola bottom at the ground: {o:?}"
    );
    let ev = s.take_events();
    assert!(
        ev.iter()
            .any(|e| matches!(e, SimEvent::Crashed { z, .. } if z.abs() < 0.05)),
        "{ev:?}"
    );
    let t = s.time_s();
    s.step_for(10.0);
    assert_eq!(s.time_s(), t);
    assert_eq!(s.observe().position_ned, o.position_ned);
    assert!(matches!(s.set_armed(true), Err(SimError::Crashed)));
}

#[test]
fn setpoint_timeout_holds_and_is_reported_once() {
    let mut s = sim(SimConfig::new(flat(), start(0.0, 0.0, 0.0)));
    guided(&mut s);
    let z = s.observe().position_ned[2];
    s.set_setpoint(
        Setpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.02,
            z_ned_m: z - 3.0,
        },
        s.time_s(),
    );
    s.step_for(1.0);
    assert_eq!(s.observe().setpoint.surge_mps, 1.0);
    assert!(s.take_events().is_empty());
    s.step_for(5.0);
    let ev = s.take_events();
    assert_eq!(ev, vec![SimEvent::SetpointTimeout]);
    let o = s.observe();
    assert_eq!(o.setpoint.surge_mps, 0.0);
    assert_eq!(o.setpoint.yaw_rate_rad_s, 0.0);
    // It keeps the height it had when the hold began.
    assert!((o.setpoint.z_ned_m - z).abs() < 0.5);
    // A new setpoint resumes guided.
    s.set_setpoint(
        Setpoint {
            surge_mps: 0.5,
            yaw_rate_rad_s: 0.0,
            z_ned_m: z,
        },
        s.time_s(),
    );
    s.step();
    assert_eq!(s.observe().setpoint.surge_mps, 0.5);
    // Non-finite setpoints are refused.
    s.set_setpoint(
        Setpoint {
            surge_mps: f64::NAN,
            yaw_rate_rad_s: 0.0,
            z_ned_m: z,
        },
        s.time_s(),
    );
    assert!(matches!(&s.take_events()[..], [SimEvent::Text(t)] if t.contains("finite")));
}

#[test]
fn leaving_the_area_is_an_event() {
    let mut cfg = SimConfig::new(flat(), start(95.0, 0.0, 0.0));
    cfg.wind = TruthWind::Uniform {
        speed: 0.4,
        towards_deg: 0.0,
        up_mps: 0.0,
    };
    let mut s = sim(cfg);
    s.step_for(20.0);
    let ev = s.take_events();
    assert!(
        matches!(&ev[..], [SimEvent::LeftArea { x, .. }] if (*x - 100.0).abs() < 0.1),
        "{ev:?}"
    );
    assert!(s.observe().outside_area);
}

#[test]
fn linear_mode_flies_like_the_nonlinear_one_in_cruise() {
    let run = |model| {
        let mut cfg = SimConfig::new(flat(), start(-80.0, 0.0, 0.0));
        cfg.model = model;
        cfg.wind = TruthWind::Uniform {
            speed: 0.2,
            towards_deg: 30.0,
            up_mps: 0.0,
        };
        let mut s = sim(cfg);
        guided(&mut s);
        let z = s.observe().position_ned[2];
        fly(&mut s, 120.0, |o| Setpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: if o.time_s < 60.0 { 0.01 } else { -0.01 },
            z_ned_m: z,
        })
    };
    let a = run(ModelKind::Nonlinear);
    let b = run(ModelKind::Linear);
    for (oa, ob) in a.iter().zip(&b) {
        let d = ((oa.position_ned[0] - ob.position_ned[0]).powi(2)
            + (oa.position_ned[1] - ob.position_ned[1]).powi(2))
        .sqrt();
        assert!(d < 2.0, "t = {}: {d} m apart", oa.time_s);
        assert!((oa.attitude_rpy[2] - ob.attitude_rpy[2]).abs() < 0.05);
    }
    assert!(a.last().unwrap().position_ned[0] > 20.0);
}

#[test]
fn gridded_field_from_a_vtk_file_and_out_of_grid_error() {
    let dir = tempfile::tempdir().unwrap();
    // Covers the area and 0-20 m: 0.3 m/s towards east, a little updraft.
    let g = WindGrid::from_fn(
        [-110.0, -110.0, -5.0],
        [10.0, 10.0, 5.0],
        [23, 23, 6],
        |_, _, _| [0.0, 0.3, 0.01],
    );
    let p = dir.path().join("field.vtk");
    vtk::write(&g, &p, vtk::Encoding::Binary).unwrap();
    let mut cfg = SimConfig::new(flat(), start(0.0, 0.0, 0.0));
    cfg.wind = TruthWind::Field { path: p.clone() };
    let mut s = sim(cfg.clone());
    s.step_for(1.0);
    let w = s.observe().wind_ned;
    assert!(
        (w[1] - 0.3).abs() < 1e-9 && (w[2] + 0.01).abs() < 1e-9,
        "{w:?}"
    );
    // A grid that stops at 8 m: the flight volume (to 10 m above ground) is not covered.
    let low = WindGrid::from_fn(
        [-110.0, -110.0, -5.0],
        [10.0, 10.0, 13.0],
        [23, 23, 2],
        |_, _, _| [0.0, 0.3, 0.0],
    );
    let p2 = dir.path().join("low.vtk");
    vtk::write(&low, &p2, vtk::Encoding::Ascii).unwrap();
    cfg.wind = TruthWind::Field { path: p2 };
    let e = Simulator::new(cfg).unwrap_err();
    assert!(
        matches!(e, SimError::Wind(WindError::NotCovered { .. })),
        "{e}"
    );
    assert!(
        e.to_string().contains("low.vtk") && e.to_string().contains("height 10.0"),
        "{e}"
    );
}

#[test]
fn analytic_wind_is_calm_in_the_lee_for_the_vehicle() {
    let mut cfg = SimConfig::new(mission(paper_hills(), 0.03), start(60.0, 0.0, 180.0));
    cfg.wind = TruthWind::Analytic {
        speed: 0.4,
        towards_deg: 0.0,
    };
    let s = sim(cfg.clone());
    let w = s.observe().wind_ned;
    assert!(w[0].abs() < 0.1, "lee of hill A: {w:?}");
    cfg.start = start(-95.0, -60.0, 0.0);
    let s = sim(cfg);
    let w = s.observe().wind_ned;
    assert!(w[0] > 0.3, "upwind: {w:?}");
}

#[test]
fn measured_wind_noise_and_turbulence_are_seeded() {
    let mk = |seed| {
        let mut cfg = SimConfig::new(flat(), start(0.0, 0.0, 0.0));
        cfg.wind = TruthWind::Uniform {
            speed: 0.4,
            towards_deg: 0.0,
            up_mps: 0.0,
        };
        cfg.turbulence = true;
        cfg.wind_noise_mps = 0.05;
        cfg.seed = seed;
        sim(cfg)
    };
    let (mut a, mut b, mut c) = (mk(1), mk(1), mk(2));
    let mut dev = 0.0;
    for _ in 0..200 {
        a.step_for(0.5);
        b.step_for(0.5);
        c.step_for(0.5);
        let (wa, wb, wc) = (
            a.observe().wind_ned,
            b.observe().wind_ned,
            c.observe().wind_ned,
        );
        assert_eq!(wa, wb);
        dev += (wa[0] - wc[0]).abs();
        assert!(wa.iter().all(|v| v.is_finite()));
    }
    assert!(dev / 200.0 > 0.01, "different seeds should differ: {dev}");
    assert!(a.observe().position_ned.iter().all(|v| v.is_finite()));
}

#[test]
fn csv_log_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.csv");
    let mut s = sim(SimConfig::new(flat(), start(0.0, 0.0, 0.0)));
    guided(&mut s);
    let mut log = CsvLog::create(&path).unwrap();
    for _ in 0..50 {
        s.set_setpoint(
            Setpoint {
                surge_mps: 1.0,
                yaw_rate_rad_s: 0.01,
                z_ned_m: -5.0,
            },
            s.time_s(),
        );
        s.step_for(0.1);
        log.write(&s.observe()).unwrap();
    }
    assert!(!path.exists(), "the log appears only when finished");
    assert_eq!(log.finish().unwrap(), path);
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], HEADER);
    assert_eq!(lines.len(), 51);
    let ncol = HEADER.split(',').count();
    for l in &lines[1..] {
        assert_eq!(l.split(',').count(), ncol, "{l}");
    }
    let last: Vec<&str> = lines[50].split(',').collect();
    assert!((last[0].parse::<f64>().unwrap() - 5.0).abs() < 1e-6);
    assert_eq!(last[ncol - 3], "guided");
    // Dropping an unfinished log still leaves the rows written so far.
    let p2 = dir.path().join("dropped.csv");
    {
        let mut l2 = CsvLog::create(&p2).unwrap();
        l2.write(&s.observe()).unwrap();
    }
    assert_eq!(std::fs::read_to_string(&p2).unwrap().lines().count(), 2);
}

#[test]
fn height_step_respects_the_heave_acceleration_limit() {
    let mut s = sim(SimConfig::new(flat(), start(0.0, 0.0, 0.0)));
    guided(&mut s);
    assert_eq!(s.setpoint_timeout_s(), 1.5);
    // 20 m up, hovering.
    let obs = fly(&mut s, 200.0, |_| Setpoint {
        surge_mps: 0.0,
        yaw_rate_rad_s: 0.0,
        z_ned_m: -25.0,
    });
    let vz: Vec<f64> = obs.iter().map(|o| o.velocity_ned[2]).collect();
    for w in vz.windows(2) {
        // a_h = 0.02 m/s²: at most 0.02 m/s of climb rate gained or lost per second (+ slack
        // for the thrust lag).
        assert!(
            (w[1] - w[0]).abs() < 0.024,
            "heave acceleration {}",
            w[1] - w[0]
        );
    }
    let climb = vz.iter().cloned().fold(0.0, f64::min);
    assert!(climb < -0.3 && climb > -0.51, "peak climb rate {climb}");
    let o = obs.last().unwrap();
    assert!((o.height_agl - 25.0).abs() < 0.3, "{o:?}");
    let peak = obs.iter().map(|o| o.height_agl).fold(0.0, f64::max);
    assert!(peak < 26.0, "overshoot to {peak}");
}

#[test]
fn entering_guided_with_a_stale_setpoint_holds_until_a_fresh_one() {
    let mut s = sim(SimConfig::new(flat(), start(0.0, 0.0, 0.0)));
    s.set_armed(true).unwrap();
    let z = s.observe().position_ned[2];
    s.set_setpoint(
        Setpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: z,
        },
        s.time_s(),
    );
    s.step_for(10.0);
    s.set_mode(Mode::Guided);
    s.step_for(1.0);
    assert_eq!(
        s.observe().setpoint.surge_mps,
        0.0,
        "stale setpoint tracked"
    );
    assert!(s.take_events().is_empty());
    s.set_setpoint(
        Setpoint {
            surge_mps: 0.8,
            yaw_rate_rad_s: 0.0,
            z_ned_m: z,
        },
        s.time_s(),
    );
    s.step();
    assert_eq!(s.observe().setpoint.surge_mps, 0.8);
}

/// A flat mission with the given cruise height.
fn flat_at(cruise_agl: f64) -> Mission {
    let mut m = flat();
    m.vehicle.cruise_agl = cruise_agl;
    m
}

fn params_with(overrides: &[(&str, &str)]) -> Params {
    let o: Vec<(String, String)> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Params::default()
        .with_overrides(&o)
        .expect("valid overrides")
}

#[test]
fn accelerating_air_carries_a_neutral_hull_along() {
    // A real field file: air speeding up towards the north, u = 0.1 + 0.004 x m/s (a steady
    // flow accelerating at u du/dx, as over a crest). A neutrally buoyant hull released at rest
    // in the air must stay at rest in the air, as a balloon does: the air's acceleration pushes
    // it with (rho V + M_A) Du/Dt. Without that force only drag drags it along, and it lags.
    let dir = tempfile::tempdir().unwrap();
    let g = WindGrid::from_fn(
        [-110.0, -110.0, -5.0],
        [5.0, 5.0, 5.0],
        [45, 45, 6],
        |x, _, _| [0.1 + 0.004 * (x + 110.0), 0.0, 0.0],
    );
    let p = dir.path().join("accelerating.vtk");
    vtk::write(&g, &p, vtk::Encoding::Binary).unwrap();
    let mut cfg = SimConfig::new(flat(), start(-90.0, 0.0, 0.0));
    cfg.wind = TruthWind::Field { path: p };
    let mut s = sim(cfg);
    let mut worst: f64 = 0.0;
    for _ in 0..120 {
        s.step_for(0.5);
        let o = s.observe();
        let a = o.airspeed_body;
        worst = worst.max((a[0] * a[0] + a[1] * a[1]).sqrt());
    }
    let o = s.observe();
    assert!(o.position_ned[0] > -80.0, "it drifted north: {o:?}");
    assert!(
        worst < 0.003,
        "the hull lags the accelerating air by {worst} m/s"
    );
}

#[test]
fn the_gondola_is_part_of_the_crash_geometry() {
    // Hull bottom 1.0 m, gondola bottom 1.35 m below the centre of buoyancy.
    let e = Simulator::new(SimConfig::new(flat_at(1.2), start(0.0, 0.0, 0.0))).unwrap_err();
    assert!(e.to_string().contains("cruise_agl"), "{e}");
    // A heavy vehicle sinking, disarmed, from 2 m: the gondola touches while the hull is still
    // 0.35 m clear.
    let mut cfg = SimConfig::new(flat_at(2.0), start(0.0, 0.0, 0.0));
    cfg.params = params_with(&[("hull.heaviness_n", "1.0")]);
    let mut s = sim(cfg);
    for _ in 0..400 {
        if s.observe().crashed {
            break;
        }
        s.step_for(0.5);
    }
    let o = s.observe();
    assert!(o.crashed, "{o:?}");
    assert!((o.height_agl - 1.35).abs() < 0.03, "{o:?}");
    // The fins' tips too: the lower fin reaches 1.28 m below the axis at x = -2.2 m.
    let pts = leeway_sitl::sim::outline_points(&Params::default());
    let fin = pts
        .iter()
        .filter(|p| p[0] < -1.5)
        .map(|p| p[2])
        .fold(0.0, f64::max);
    assert!((fin - (0.475 + 0.8)).abs() < 0.01, "{fin}");
}

#[test]
fn buoyancy_falls_with_height_in_the_isa_atmosphere() {
    let air = Params::default().air;
    assert_eq!(air.density_ratio(45.0, 5.0), 1.0, "constant by default");
    let isa = params_with(&[("air.lapse", "isa")]);
    let ratio = isa.air.density_ratio(45.0, 5.0);
    assert!((1.0 - ratio - 0.00382).abs() < 0.0002, "{ratio}");
    // Held 20 m above the weigh-off height, the vehicle needs ~0.27 N more lift from its
    // vectored thrust; with constant density, none. (At 35 m, the ~0.45 N the lapse costs
    // over the paper mission's relief, the heave budget is nearly spent: the climb crawls.)
    let held_lift = |params: Params| {
        let mut cfg = SimConfig::new(flat(), start(0.0, 0.0, 0.0));
        cfg.params = params;
        let mut s = sim(cfg);
        guided(&mut s);
        let obs = fly(&mut s, 600.0, |_| Setpoint {
            surge_mps: 0.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: -25.0,
        });
        let o = obs.last().unwrap();
        assert!((o.height_agl - 25.0).abs() < 0.2, "{o:?}");
        // The thrust's upward component in the local frame, averaged over the last 300 s (the
        // hover rocks in pitch as the allocation trades forward and reverse thrust).
        let late: Vec<f64> = obs
            .iter()
            .filter(|o| o.time_s >= 300.0)
            .map(|o| o.actuators.thrust_n * (o.actuators.vector_rad + o.attitude_rpy[1]).sin())
            .collect();
        late.iter().sum::<f64>() / late.len() as f64
    };
    let constant = held_lift(Params::default());
    let lapse = held_lift(isa);
    let expected = Params::default().buoyancy_n() * (1.0 - isa.air.density_ratio(25.0, 5.0));
    assert!(constant.abs() < 0.03, "{constant}");
    assert!((lapse - expected).abs() < 0.04, "{lapse} vs {expected}");
    assert!((0.2..0.3).contains(&expected), "{expected}");
    let relief = Params::default().buoyancy_n() * (1.0 - isa.air.density_ratio(47.0, 11.0));
    assert!((0.4..0.5).contains(&relief), "{relief}");
}

#[test]
fn free_stream_turbulence_does_not_calm_the_lee() {
    // Gust strength (sd of the horizontal wind over 300 s) held at 5 m in the analytic wind's
    // calm lee of hill A and upwind of the hills.
    let gustiness = |params: Params, x: f64, y: f64| {
        let mut cfg = SimConfig::new(mission(paper_hills(), 0.03), start(x, y, 180.0));
        cfg.wind = TruthWind::Analytic {
            speed: 0.4,
            towards_deg: 0.0,
        };
        cfg.turbulence = true;
        cfg.seed = 5;
        cfg.params = params;
        let mut s = sim(cfg);
        s.set_armed(true).unwrap();
        let mut w = Vec::new();
        for _ in 0..600 {
            s.step_for(0.5);
            let o = s.observe();
            w.push([o.wind_ned[0], o.wind_ned[1]]);
        }
        let n = w.len() as f64;
        let mut var = 0.0;
        for c in 0..2 {
            let m = w.iter().map(|v| v[c]).sum::<f64>() / n;
            var += w.iter().map(|v| (v[c] - m).powi(2)).sum::<f64>() / n;
        }
        var.sqrt()
    };
    let local = Params::default();
    let free = params_with(&[("turbulence.intensity", "free_stream")]);
    let (lee, up) = ((60.0, 0.0), (-95.0, -60.0));
    let local_ratio = gustiness(local, lee.0, lee.1) / gustiness(local, up.0, up.1);
    let free_ratio = gustiness(free, lee.0, lee.1) / gustiness(free, up.0, up.1);
    assert!(
        local_ratio < 0.4,
        "local-mean scaling: lee/upwind {local_ratio}"
    );
    assert!(
        free_ratio > 0.7,
        "free-stream scaling: lee/upwind {free_ratio}"
    );
}

#[test]
fn air_data_errors_reach_the_controller_and_the_reported_wind() {
    // Calm air, guided at 1 m/s: with a biased airspeed the vehicle flies the bias off the
    // setpoint, and reports a wind it does not have.
    let fly_straight = |params: Params| {
        let mut cfg = SimConfig::new(flat(), start(-50.0, 0.0, 0.0));
        cfg.params = params;
        cfg.seed = 11;
        let mut s = sim(cfg);
        guided(&mut s);
        let z = s.observe().position_ned[2];
        let obs = fly(&mut s, 120.0, |_| Setpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: z,
        });
        (*obs.last().unwrap(), s.air_data_error())
    };
    let (o, err) = fly_straight(Params::default());
    assert_eq!(err, [0.0, 0.0]);
    assert!((o.airspeed_body[0] - 1.0).abs() < 0.01, "{o:?}");
    assert!(o.wind_ned.iter().all(|v| v.abs() < 1e-9), "{o:?}");
    let biased = params_with(&[("air_data.bias_mps", "0.1")]);
    let (o, err) = fly_straight(biased);
    assert!(err[0].abs() > 0.02, "seed 11 draws a surge bias: {err:?}");
    assert!(
        (o.airspeed_body[0] - (1.0 - err[0])).abs() < 0.01,
        "flies 1 m/s as measured: {o:?} {err:?}"
    );
    let reported = (o.wind_ned[0].powi(2) + o.wind_ned[1].powi(2)).sqrt();
    let e = (err[0].powi(2) + err[1].powi(2)).sqrt();
    // (Rotated through the small pitch of level flight.)
    assert!((reported - e).abs() < 1e-3, "{reported} vs {e}");
    // Noise moves the measurement around its bias.
    let noisy = params_with(&[("air_data.noise_mps", "0.05"), ("air_data.bias_mps", "0")]);
    let mut cfg = SimConfig::new(flat(), start(-50.0, 0.0, 0.0));
    cfg.params = noisy;
    let mut s = sim(cfg);
    let mut seen = Vec::new();
    for _ in 0..200 {
        s.step_for(0.5);
        seen.push(s.air_data_error()[0]);
    }
    let sd = (seen.iter().map(|v| v * v).sum::<f64>() / seen.len() as f64).sqrt();
    assert!((0.02..0.09).contains(&sd), "{sd}");
}
