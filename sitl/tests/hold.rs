//! The SITL's MAVLink vehicle holds as a flight controller holds: on its mast until first
//! armed (it does not move at all), then in hold mode it keeps station on the point and the
//! heading where the hold began while the wind is within its authority (the airspeeds its
//! thrust holds along the heading, from the parameter file; it has no side force), and says
//! so when the wind beats it and it drifts. The 6-DOF simulator
//! behind the autopilot, stepped directly (no sockets): flat ground, a uniform wind.

use leeway::grid::{Axis, Grid};
use leeway::link::dialect::*;
use leeway::link::{Content, Frame, MavHeader, MavlinkVersion};
use leeway::mission::{Mission, Rewards, Vehicle};
use leeway::terrain::{AnalyticTerrain, Terrain};
use leeway::wind::WindRule;
use leeway_sitl::sim::{SimConfig, Simulator, StartPose};
use leeway_sitl::vehicle::{Autopilot, AutopilotConfig, Outgoing, Payload};
use leeway_sitl::wind::TruthWind;

fn flat() -> Mission {
    Mission {
        name: "hold".into(),
        site: None,
        grid: Grid {
            x: Axis::new(-1000.0, 1000.0, 20),
            y: Axis::new(-1000.0, 1000.0, 20),
            psi: Axis::new(0.0, 360.0, 20),
            rate: Axis::new(-3.0, 3.0, 7),
        },
        vehicle: Vehicle::PAPER,
        terrain: Terrain::Analytic(AnalyticTerrain {
            base: 0.0,
            slope_x: 0.0,
            slope_y: 0.0,
            x0: 0.0,
            y0: 0.0,
            hills: vec![],
        }),
        wind: WindRule::Uniform {
            speed: 0.0,
            towards_deg: 0.0,
        },
        wind_field: None,
        flow_ground: Default::default(),
        destination: [900.0, 0.0],
        starts: vec![],
        obstacles: vec![],
        rewards: Rewards::default(),
    }
}

/// The vehicle at (0, 0) heading east, in a uniform `speed` m/s wind towards north.
fn vehicle(speed: f64) -> Autopilot<Simulator> {
    vehicle_in(speed, 0.0)
}

/// The vehicle at (0, 0) heading east, in a uniform `speed` m/s wind towards `towards_deg`.
fn vehicle_in(speed: f64, towards_deg: f64) -> Autopilot<Simulator> {
    let mut cfg = SimConfig::new(
        flat(),
        StartPose {
            x: 0.0,
            y: 0.0,
            heading_deg: 90.0,
        },
    );
    cfg.wind = TruthWind::Uniform {
        speed,
        towards_deg,
        up_mps: 0.0,
    };
    Autopilot::new(Simulator::new(cfg).unwrap(), AutopilotConfig::default())
}

fn arm(ap: &mut Autopilot<Simulator>) -> Vec<String> {
    let mut out = Vec::new();
    let frame = Frame {
        header: MavHeader {
            system_id: 1,
            component_id: 191,
            sequence: 0,
        },
        version: MavlinkVersion::V2,
        signed: false,
        content: Content::Message(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            param1: 1.0,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })),
        raw: Vec::new(),
    };
    ap.handle("127.0.0.1:14550".parse().unwrap(), &frame, &mut out);
    texts(&out)
}

fn texts(out: &[Outgoing]) -> Vec<String> {
    out.iter()
        .filter_map(|o| match o {
            Outgoing::All(Payload::Msg(MavMessage::STATUSTEXT(s))) => {
                Some(s.text.to_str().unwrap_or("").to_string())
            }
            _ => None,
        })
        .collect()
}

#[test]
fn on_its_mast_until_armed_the_vehicle_does_not_move() {
    let mut ap = vehicle(0.4);
    let before = ap.plant().observe();
    let (said, worst, turned) = run(&mut ap, 60.0, before.position_ned, before.attitude_rpy[2]);
    let after = ap.plant().observe();
    assert_eq!(after.position_ned, before.position_ned);
    assert_eq!(after.attitude_rpy, before.attitude_rpy);
    assert_eq!(after.velocity_ned, [0.0; 3]);
    assert_eq!((worst, turned), (0.0, 0.0));
    assert!(said.is_empty(), "{said:?}");
    // The vane on the mast reads the wind.
    assert!((after.wind_ned[0] - 0.4).abs() < 1e-9, "{after:?}");
    assert!(after.time_s > 59.9);
}

/// Step `seconds`: the texts said, the farthest the vehicle was from `point`, m, and from
/// the heading `yaw0`, degrees.
fn run(
    ap: &mut Autopilot<Simulator>,
    seconds: f64,
    point: [f64; 3],
    yaw0: f64,
) -> (Vec<String>, f64, f64) {
    let n = (seconds / ap.plant().dt()).round() as u64;
    let (mut said, mut worst, mut turned) = (Vec::new(), 0.0f64, 0.0f64);
    let mut out = Vec::new();
    for _ in 0..n {
        ap.step(&mut out);
        said.extend(texts(&out));
        out.clear();
        let o = ap.plant().observe();
        worst = worst.max((o.position_ned[0] - point[0]).hypot(o.position_ned[1] - point[1]));
        let d = (o.attitude_rpy[2] - yaw0 + std::f64::consts::PI)
            .rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        turned = turned.max(d.abs().to_degrees());
    }
    (said, worst, turned)
}

#[test]
fn a_hold_in_a_wind_below_the_airspeed_stays_within_a_few_metres_on_its_heading() {
    // Heading east into a 0.6 m/s wind towards west (a head wind), and with it from behind:
    // both within the authority (forward and reversed thrust).
    for towards in [270.0, 90.0] {
        let mut ap = vehicle_in(0.6, towards);
        let a = ap.plant().surge_authority();
        assert!(a.forward_mps > 0.6 && a.reverse_mps > 0.6, "{a:?}");
        let o0 = ap.plant().observe();
        let (point, yaw0) = (o0.position_ned, o0.attitude_rpy[2]);
        // Armed in hold (the mode it boots in): off the mast moving with the air, it is
        // carried off a little before its thrust stops it, then comes back and stays.
        assert!(arm(&mut ap).contains(&"armed".to_string()));
        let (said, first, turned_first) = run(&mut ap, 200.0, point, yaw0);
        let (said_later, worst, turned) = run(&mut ap, 400.0, point, yaw0);
        let o = ap.plant().observe();
        eprintln!(
            "0.6 m/s towards {towards}: authority {:.2} / {:.2} m/s; farthest {first:.1} m at first, {worst:.2} m over the next 400 s; heading within {:.2} deg, then {turned:.2}; height {:.2} m",
            a.forward_mps,
            a.reverse_mps,
            turned_first,
            -o.position_ned[2]
        );
        assert!(first < 15.0, "{first}");
        assert!(worst < 3.0, "{worst} m from the point after settling");
        assert!(
            turned_first.max(turned) < 2.0,
            "turned {turned_first} {turned} deg"
        );
        assert!((o.position_ned[2] - point[2]).abs() < 0.5, "{o:?}");
        assert!(
            said.iter().chain(&said_later).all(|t| !t.contains("beats")),
            "{said:?} {said_later:?}"
        );
    }
}

#[test]
fn a_hold_in_a_wind_above_the_airspeed_drifts_and_says_so() {
    let a = vehicle(0.0).plant().surge_authority();
    let wind = a.forward_mps + 0.5;
    // A head wind stronger than the thrust can fly against.
    let mut ap = vehicle_in(wind, 270.0);
    let o0 = ap.plant().observe();
    let (point, yaw0) = (o0.position_ned, o0.attitude_rpy[2]);
    arm(&mut ap);
    let (said, _, turned) = run(&mut ap, 300.0, point, yaw0);
    let o = ap.plant().observe();
    let drift = point[1] - o.position_ned[1];
    eprintln!(
        "{wind:.2} m/s against {:.2} m/s: drifted {drift:.0} m west in 300 s, heading within {turned:.2} deg; said {said:?}",
        a.forward_mps
    );
    let beaten: Vec<&String> = said.iter().filter(|t| t.contains("beats")).collect();
    assert_eq!(beaten.len(), 1, "{said:?}");
    assert!(beaten[0].starts_with("hold: wind beats it"), "{beaten:?}");
    // Downwind, but less than the wind alone would take it: flying against it, on its heading.
    assert!(drift > 0.5 * 300.0 * 0.5, "{drift}");
    assert!(drift < wind * 300.0 * 0.8, "{drift}");
    assert!(turned < 2.0, "{turned}");
}

#[test]
fn a_cross_wind_drifts_a_hold_that_keeps_its_heading_and_says_so() {
    // Heading east, 0.4 m/s towards north: no side force to push against it.
    let mut ap = vehicle(0.4);
    let o0 = ap.plant().observe();
    let (point, yaw0) = (o0.position_ned, o0.attitude_rpy[2]);
    arm(&mut ap);
    let (said, _, turned) = run(&mut ap, 300.0, point, yaw0);
    let o = ap.plant().observe();
    let drift = o.position_ned[0] - point[0];
    eprintln!("0.4 m/s across: drifted {drift:.0} m north in 300 s, heading within {turned:.2} deg; said {said:?}");
    assert_eq!(
        said.iter().filter(|t| t.contains("beats")).count(),
        1,
        "{said:?}"
    );
    assert!(drift > 0.4 * 300.0 * 0.5, "{drift}");
    assert!(turned < 5.0, "{turned}");
}
