//! The simulated airship climbs as fast as its airframe can: the flight controller's heave
//! loop and thrust allocation leave no authority unused, so the steady climb flown in the SITL
//! is the one the parameter file gives ([`leeway_sitl::dynamics::climb`]).

#[path = "support/mission.rs"]
mod support;

use leeway::mission::Mission;
use leeway::terrain::{AnalyticTerrain, Terrain};
use leeway_sitl::dynamics::climb::{steady_climb_mps, steady_climb_with_heaviness};
use leeway_sitl::dynamics::{Derived, Params};
use leeway_sitl::sim::{Mode, Observation, Setpoint, SimConfig, Simulator, StartPose};

/// Flat ground at 0 m, calm air, a 1 km square so a long climb stays inside.
fn flat_mission() -> Mission {
    let flat = Terrain::Analytic(AnalyticTerrain::flat(0.0));
    support::mission(flat, [-500.0, 500.0], [-500.0, 500.0])
}

/// The `vehicle` preset armed and guided over flat ground, heading north, with the setpoint of
/// a 1 m/s cruise at its start height: the model, the simulator, that height (NED z) and setpoint.
fn cruising(vehicle: &str) -> (Derived, Simulator, f64, Setpoint) {
    let params = Params::vehicle(vehicle).unwrap();
    let start = StartPose {
        x: -400.0,
        y: 0.0,
        heading_deg: 0.0,
    };
    let mut cfg = SimConfig::new(flat_mission(), start);
    cfg.params = params;
    let mut s = Simulator::new(cfg).unwrap();
    s.set_armed(true).unwrap();
    s.set_mode(Mode::Guided);
    let z0 = s.observe().position_ned[2];
    let cruise = Setpoint {
        surge_mps: 1.0,
        yaw_rate_rad_s: 0.0,
        z_ned_m: z0,
    };
    (Derived::new(params), s, z0, cruise)
}

/// Fly `seconds` at the setpoint, observing every half second.
fn fly(s: &mut Simulator, seconds: f64, sp: Setpoint, out: &mut Vec<Observation>) {
    for _ in 0..(seconds / 0.5).round() as usize {
        s.set_setpoint(sp, s.time_s());
        s.step_for(0.5);
        out.push(s.observe());
    }
}

/// The climb flown between `lo` and `hi` metres above the start height: the height gained over
/// the time it took (m/s), the mean true airspeed and the mean height there.
struct Window {
    climb_mps: f64,
    airspeed_mps: f64,
    height_m: f64,
}

fn window(obs: &[Observation], z0: f64, lo: f64, hi: f64) -> Window {
    let gain = |o: &Observation| z0 - o.position_ned[2];
    let a = obs
        .iter()
        .position(|o| gain(o) >= lo)
        .expect("climbed to lo");
    let b = obs
        .iter()
        .position(|o| gain(o) >= hi)
        .expect("climbed to hi");
    let part = &obs[a..=b];
    let n = part.len() as f64;
    Window {
        climb_mps: (gain(&obs[b]) - gain(&obs[a])) / (obs[b].time_s - obs[a].time_s),
        airspeed_mps: part.iter().map(|o| o.airspeed_body[0]).sum::<f64>() / n,
        height_m: part.iter().map(|o| -o.position_ned[2]).sum::<f64>() / n,
    }
}

/// The flight came within 0.5 m of the height target `z_ned`, never rose more than 1 m past it
/// nor touched the ground, and held it at the end: the realistic vehicle, weighed off at the
/// start, is 0.33 N heavy 30 m up, most of the 0.45 N that `a_h` x heave mass allows; its
/// heave trim carries that outside the acceleration limit.
fn reached_without_overshoot(vehicle: &str, obs: &[Observation], z_ned: f64) {
    let closest = obs
        .iter()
        .map(|o| (o.position_ned[2] - z_ned).abs())
        .fold(f64::MAX, f64::min);
    let highest = obs
        .iter()
        .map(|o| z_ned - o.position_ned[2])
        .fold(f64::MIN, f64::max);
    let last = obs.last().unwrap().position_ned[2] - z_ned;
    println!(
        "{vehicle}: closest {closest:.2} m, above by {highest:.2} m, at the end {last:.2} m low"
    );
    assert!(
        closest < 0.5 && highest < 1.0 && last.abs() < 0.5,
        "{vehicle}: closest {closest} m, above by {highest}, at the end {last} m low"
    );
    assert!(obs.iter().all(|o| !o.crashed), "{vehicle} crashed");
}

/// The vehicle's heaviness at height `h` for a start (weigh-off) height `h0`: the envelope
/// loses lift as the air thins (`air.lapse`).
fn heaviness_at(d: &Derived, h: f64, h0: f64) -> f64 {
    d.weight - d.buoyancy * d.params.air.density_ratio(h, h0)
}

/// Cruise at 1 m/s, then command a height 30 m above: the climb rate over the middle of the
/// climb (8 m to 22 m up) is the airframe's steady climb at the airspeed flown, within 10 %.
fn cruise_climb_reaches_the_airframe_climb(vehicle: &str) {
    let (d, mut s, z0, cruise) = cruising(vehicle);
    let mut obs = Vec::new();
    fly(&mut s, 60.0, cruise, &mut obs);
    obs.clear();
    let climb = Setpoint {
        z_ned_m: z0 - 30.0,
        ..cruise
    };
    fly(&mut s, 300.0, climb, &mut obs);
    let w = window(&obs, z0, 8.0, 22.0);
    let want = steady_climb_with_heaviness(&d, w.airspeed_mps, heaviness_at(&d, w.height_m, -z0));
    println!(
        "{vehicle}: climbed {:.3} m/s at {:.3} m/s airspeed; the airframe's steady climb {:.3} \
         (at 1 m/s, weighed off: {:.3})",
        w.climb_mps,
        w.airspeed_mps,
        want,
        steady_climb_mps(&d, 1.0)
    );
    assert!(
        (w.climb_mps - want).abs() <= 0.1 * want,
        "{vehicle}: climbed {} m/s, the airframe can {want}",
        w.climb_mps
    );
    // It held its airspeed while climbing (the climb took what the surge left), and came to
    // the height asked without overshooting it.
    assert!((w.airspeed_mps - 1.0).abs() < 0.15, "{}", w.airspeed_mps);
    reached_without_overshoot(vehicle, &obs, z0 - 30.0);
}

#[test]
fn the_default_vehicle_climbs_at_cruise_as_fast_as_its_airframe_can() {
    cruise_climb_reaches_the_airframe_climb("default");
}

#[test]
fn the_realistic_vehicle_climbs_at_cruise_as_fast_as_its_airframe_can() {
    cruise_climb_reaches_the_airframe_climb("realistic");
}

/// "Slow down and climb": from cruise, surge target 0 (the brake reverses the thrusters), then
/// a height 30 m above. Hovering in the air, everything the thrusters have can climb: the
/// airframe's steady climb at no airspeed (for the default vehicle the controller's
/// `climb_max_mps` of 0.5 m/s binds; the thrust would give 0.63).
fn hover_climb_reaches_the_airframe_climb(vehicle: &str) {
    {
        let (d, mut s, z0, cruise) = cruising(vehicle);
        let mut obs = Vec::new();
        fly(&mut s, 60.0, cruise, &mut obs);
        let brake = Setpoint {
            surge_mps: 0.0,
            ..cruise
        };
        obs.clear();
        fly(&mut s, 60.0, brake, &mut obs);
        let reverse = obs.iter().map(|o| o.actuators.thrust_n).fold(0.0, f64::min);
        assert!(
            reverse < -0.1,
            "{vehicle}: the brake never reversed: {reverse} N"
        );
        obs.clear();
        let climb = Setpoint {
            z_ned_m: z0 - 30.0,
            ..brake
        };
        fly(&mut s, 200.0, climb, &mut obs);
        let w = window(&obs, z0, 8.0, 22.0);
        let want = steady_climb_with_heaviness(&d, 0.0, heaviness_at(&d, w.height_m, -z0));
        println!(
            "{vehicle}: hover climb {:.3} m/s (airspeed {:.3}); available {want:.3}",
            w.climb_mps, w.airspeed_mps
        );
        assert!(
            w.climb_mps >= 0.9 * want && w.climb_mps <= want * 1.02,
            "{vehicle}: hover climb {} m/s of the {want} available",
            w.climb_mps
        );
        reached_without_overshoot(vehicle, &obs, z0 - 30.0);
    }
}

#[test]
fn the_default_vehicle_hovering_climbs_with_all_of_its_thrust() {
    hover_climb_reaches_the_airframe_climb("default");
}

#[test]
fn the_realistic_vehicle_hovering_climbs_with_all_of_its_thrust() {
    hover_climb_reaches_the_airframe_climb("realistic");
}
