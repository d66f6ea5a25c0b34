//! The identification evidence of results/identification/: the bundled SITL flown through a
//! scripted identification sequence (yaw-rate steps and doublets, surge steps, a climb step)
//! for each vehicle variant, in process, its setpoints and telemetry written as a tlog with
//! the project's writer exactly as `leeway fly --tlog` records them (the companion's
//! SET_POSITION_TARGET_LOCAL_NED from component 191, the flight controller's HEARTBEAT,
//! ATTITUDE, LOCAL_POSITION_NED and WIND_COV from component 1), then identified by the same
//! code as `leeway identify`, beside the truth taken from the SITL's parameters:
//!
//! - α: `min(controller.yaw_accel_max, tail.force_max_n |tail.x_m| / (I_zz + added I_zz))`
//!   (the controller's acceleration limit, or what the tail rotor can give if less), deg/s²;
//! - held yaw rates: the command, where the tail rotor's command stays below its limit over
//!   the hold's last 10 s (a PI loop then holds what is asked); where it saturates, the true
//!   yaw rate (the simulator's state, not the telemetry) over those 10 s;
//! - v_x0: the surge asked less the air-data bias (`Simulator::air_data_bias`);
//! - climb: `leeway_sitl::dynamics::climb::steady_climb_mps` at that airspeed;
//! - a_h: `controller.heave_accel_max`.
//!
//! Run from the repository root:
//! `cargo run --example identify_sitl -- results/identification` (writes VARIANT.tlog,
//! VARIANT.vehicle.toml and table.md there).

use leeway::identify::climb::{climb_steps, held_climb};
use leeway::identify::from_tlog::ClimbSample;
use leeway::link::dialect::MavMessage;
use leeway::link::tlog::TlogWriter;
use leeway::link::MavHeader;
use leeway::mission::vehicle_file::VehicleFile;
use leeway_sitl::dynamics::climb::steady_climb_mps;
use leeway_sitl::dynamics::{Derived, Params};
use leeway_sitl::sim::{Mode, Observation, Setpoint, SimConfig, Simulator, StartPose};
use leeway_sitl::vehicle::telemetry;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[path = "common/calm_square.rs"]
mod calm_square;
use calm_square::MISSION;

/// The variants flown: a name and the parameter overrides (as `--vary` of results/sensitivity).
/// A variant: its name, the preset it starts from, its parameter overrides.
type Variant = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

const VARIANTS: [Variant; 5] = [
    ("default", "default", &[]),
    ("realistic", "realistic", &[]),
    (
        "tail-0.1N",
        "default",
        &[
            ("tail.force_max_n", "0.1"),
            ("controller.yaw_accel_max", "0.01097"),
        ],
    ),
    (
        "tail-0.05N",
        "default",
        &[
            ("tail.force_max_n", "0.05"),
            ("controller.yaw_accel_max", "0.005485"),
        ],
    ),
    ("heavy-0.3N", "default", &[("hull.heaviness_n", "0.3")]),
];

/// One leg of the script: surge m/s, yaw rate deg/s, height above the start m, seconds.
type Leg = (f64, f64, f64, f64);

/// The identification sequence: cruise, yaw-rate steps held 40 s each way and doublets,
/// surge steps, a 25 m climb step.
const SCRIPT: [Leg; 16] = [
    (1.0, 0.0, 0.0, 40.0),
    (1.0, 3.0, 0.0, 40.0),
    (1.0, -3.0, 0.0, 40.0),
    (1.0, 0.0, 0.0, 30.0),
    (1.0, 3.0, 0.0, 40.0),
    (1.0, 0.0, 0.0, 30.0),
    (1.0, -3.0, 0.0, 40.0),
    (1.0, 3.0, 0.0, 25.0),
    (1.0, -3.0, 0.0, 25.0),
    (1.0, 0.0, 0.0, 30.0),
    (0.6, 0.0, 0.0, 40.0),
    (1.0, 0.0, 0.0, 40.0),
    (0.6, 0.0, 0.0, 40.0),
    (1.0, 0.0, 0.0, 40.0),
    (1.0, 0.0, 25.0, 160.0),
    (1.0, 0.0, 25.0, 10.0),
];

struct Truth {
    alpha: f64,
    /// The acceleration the SITL's true yaw rate (its state, not the telemetry) shows over
    /// the same part of the same steps.
    alpha_achieved: Option<f64>,
    /// The climb held and a_h the SITL's true vertical velocity shows at the same step.
    climb_achieved: Option<(f64, f64)>,
    held_pos: (f64, &'static str),
    held_neg: (f64, &'static str),
    v_x0: f64,
    climb: f64,
    a_h: f64,
}

fn frame(msg: &MavMessage, component_id: u8, seq: &mut u8) -> Vec<u8> {
    *seq = seq.wrapping_add(1);
    let header = MavHeader {
        system_id: 1,
        component_id,
        sequence: *seq,
    };
    leeway::link::frame::encode(header, msg, None)
}

/// Flies the script on `params`, writing `tlog`; returns the truth.
fn fly(params: Params, tlog: &Path) -> Truth {
    let mission = leeway::mission::parse(MISSION, Path::new("identification.toml")).unwrap();
    let mut cfg = SimConfig::new(
        mission,
        StartPose {
            x: 0.0,
            y: 0.0,
            heading_deg: 0.0,
        },
    );
    cfg.params = params;
    let mut sim = Simulator::new(cfg).unwrap();
    sim.set_armed(true).unwrap();
    sim.set_mode(Mode::Guided);
    let derived = Derived::new(params);
    let mut log = TlogWriter::create(tlog).unwrap();
    let (mut seq_fc, mut seq_cc) = (0u8, 0u8);
    let z0 = sim.observe().position_ned[2];
    let tail_max = params.tail.force_max_n;
    let mut held: Vec<(f64, f64, bool)> = Vec::new(); // (command, true mean r, saturated)
    let mut k = 0u64;
    let (mut true_u, mut true_r, mut true_climb) = (Vec::new(), Vec::new(), Vec::new());
    for (i, &(surge, rate_deg, up, secs)) in SCRIPT.iter().enumerate() {
        let steps = (secs * 10.0).round() as u64;
        let (mut r_sum, mut n, mut saturated) = (0.0, 0, false);
        for j in 0..steps {
            let now = sim.time_s();
            let epoch_us = 1_700_000_000_000_000 + (now * 1e6).round() as u64;
            let sp = Setpoint {
                surge_mps: surge,
                yaw_rate_rad_s: rate_deg.to_radians(),
                z_ned_m: z0 - up,
            };
            sim.set_setpoint(sp, now);
            log_setpoint(&mut log, &sp, now, epoch_us, &mut seq_cc);
            sim.step_for(0.1);
            let o = sim.observe();
            true_u.push(rate_deg);
            true_r.push(sim.state().nu[5].to_degrees());
            true_climb.push(ClimbSample {
                t: o.time_s,
                target_m: up - z0,
                height_m: -o.position_ned[2],
                climb_mps: -o.velocity_ned[2],
            });
            log_telemetry(&mut log, &o, k.is_multiple_of(10), &mut seq_fc);
            if j + 100 >= steps {
                r_sum += o.body_rates[2].to_degrees();
                n += 1;
                saturated |= o.actuator_commands.tail_n.abs() >= 0.99 * tail_max;
            }
            k += 1;
        }
        if rate_deg != 0.0 && secs >= 40.0 && i < 8 {
            held.push((rate_deg, r_sum / n as f64, saturated));
        }
    }
    log.finish().unwrap();
    let true_rates = (true_u, true_r);
    truth_of(&params, &derived, &sim, &held, true_rates, &true_climb)
}

/// The flight controller's setpoint, as the companion sends it, into the tlog at `epoch_us`.
fn log_setpoint(log: &mut TlogWriter, sp: &Setpoint, now: f64, epoch_us: u64, seq: &mut u8) {
    let msg = MavMessage::SET_POSITION_TARGET_LOCAL_NED(leeway::link::setpoint::encode(
        sp,
        telemetry_ms(now),
        1,
        1,
    ));
    log.write_frame(epoch_us, &frame(&msg, 191, seq)).unwrap();
}

/// The flight controller's telemetry of `o` into the tlog: attitude and local position each
/// step, the heartbeat and the wind estimate too when `slow` (every tenth step, 1 Hz).
fn log_telemetry(log: &mut TlogWriter, o: &Observation, slow: bool, seq: &mut u8) {
    let at = 1_700_000_000_000_000 + (o.time_s * 1e6).round() as u64;
    if slow {
        log.write_frame(at, &frame(&telemetry::heartbeat(o), 1, seq))
            .unwrap();
        let wind = telemetry::wind_cov(o, -o.position_ned[2]);
        log.write_frame(at, &frame(&wind, 1, seq)).unwrap();
    }
    log.write_frame(at, &frame(&telemetry::attitude(o), 1, seq))
        .unwrap();
    let lpn = telemetry::local_position_ned(o, o.position_ned);
    log.write_frame(at, &frame(&lpn, 1, seq)).unwrap();
}

/// The truth of a flown script: what the parameters say and what the SITL's state achieved
/// (`held`: each held rate's command, true mean and whether the tail saturated; `true_rates`:
/// the commanded and the true yaw rate per step).
fn truth_of(
    params: &Params,
    derived: &Derived,
    sim: &Simulator,
    held: &[(f64, f64, bool)],
    true_rates: (Vec<f64>, Vec<f64>),
    true_climb: &[ClimbSample],
) -> Truth {
    let (true_u, true_r) = true_rates;
    let tail_max = params.tail.force_max_n;
    let c = &params.controller;
    let tail_accel =
        tail_max * params.tail.x_m.abs() / (derived.inertia[2] + derived.added_angular[2]);
    let pick = |positive: bool| -> (f64, &'static str) {
        let h: Vec<_> = held.iter().filter(|h| (h.0 > 0.0) == positive).collect();
        if h.iter().any(|h| h.2) {
            let mean = h.iter().map(|h| h.1).sum::<f64>() / h.len() as f64;
            (mean, "tail saturated: true rate")
        } else {
            (h[0].0, "the command (tail below its limit)")
        }
    };
    let v_x0 = 1.0 - sim.air_data_bias()[0];
    let rises = leeway::identify::rise::rises_of(&true_u, &true_r, 0.1, 0.5, 0.01);
    let alpha_achieved = leeway::identify::rise::pooled_slope("true", "-", &rises, 4.5, 2)
        .ok()
        .map(|f| f.slope.value);
    let climb_achieved = climb_steps(true_climb).ok().and_then(|steps| {
        let rises: Vec<_> = steps.iter().map(|s| s.rise.clone()).collect();
        let a_h = leeway::identify::rise::pooled_slope("true", "-", &rises, 0.0, 1).ok()?;
        Some((held_climb(&steps).value, a_h.slope.value))
    });
    Truth {
        alpha: c.yaw_accel_max.min(tail_accel).to_degrees(),
        alpha_achieved,
        climb_achieved,
        held_pos: pick(true),
        held_neg: pick(false),
        v_x0,
        climb: steady_climb_mps(derived, v_x0),
        a_h: c.heave_accel_max,
    }
}

fn telemetry_ms(t: f64) -> u32 {
    (t * 1000.0).round() as u32
}

fn row(table: &mut String, variant: &str, key: &str, truth: f64, how: &str, file: &VehicleFile) {
    let cell = match file.identified.get(key) {
        Some(i) => {
            let err = 100.0 * (i.value - truth) / truth;
            format!(
                "{:.4} | {:.4} .. {:.4} | {:+.1} % | {}",
                i.value,
                i.lo,
                i.hi,
                err,
                if (i.lo..=i.hi).contains(&truth) {
                    "yes"
                } else {
                    "no"
                }
            )
        }
        None => format!(
            "not identified | | | ({})",
            file.not_identified.get(key).map_or("", String::as_str)
        ),
    };
    let _ = writeln!(table, "| {variant} | {key} | {truth:.4} | {how} | {cell} |");
}

/// The rows of the keys with a truth to hold the identified value to, in the table's order
/// (an achieved truth the flight did not give is left out).
fn truth_rows(table: &mut String, name: &str, truth: &Truth, file: &VehicleFile) {
    let rows: [(&str, Option<f64>, &str); 9] = [
        (
            "alpha_deg_s2",
            Some(truth.alpha),
            "min(yaw_accel_max, tail torque / yaw inertia)",
        ),
        (
            "alpha_deg_s2",
            truth.alpha_achieved,
            "achieved: the SITL state's yaw rate, same window",
        ),
        ("rate_max_deg_s", Some(truth.held_pos.0), truth.held_pos.1),
        ("rate_min_deg_s", Some(truth.held_neg.0), truth.held_neg.1),
        (
            "v_x0",
            Some(truth.v_x0),
            "1 m/s asked less the air-data bias",
        ),
        (
            "climb_mps",
            Some(truth.climb),
            "steady_climb_mps at that airspeed",
        ),
        (
            "climb_mps",
            truth.climb_achieved.map(|c| c.0),
            "achieved: the SITL state's climb, same plateau",
        ),
        ("a_h", Some(truth.a_h), "controller.heave_accel_max"),
        (
            "a_h",
            truth.climb_achieved.map(|c| c.1),
            "achieved: the SITL state's climb, same ramp",
        ),
    ];
    for (key, value, how) in rows {
        if let Some(v) = value {
            row(table, name, key, v, how, file);
        }
    }
}

/// The rows of the keys without a parameter truth: the identified value and why there is none.
fn untruthed_rows(table: &mut String, name: &str, file: &VehicleFile) {
    for (key, p, why) in [
        ("yaw_lag_s", 3, "no first-order truth: rate-limited loops"),
        ("surge_lag_s", 3, "no first-order truth: rate-limited loops"),
        (
            "sway_per_yaw_rate",
            4,
            "no parameter truth; displacement.md fits the SITL state over the plan's ramps",
        ),
    ] {
        let cell = match file.identified.get(key) {
            Some(i) => format!("{:.p$} | {:.p$} .. {:.p$} | | ({why})", i.value, i.lo, i.hi),
            None => format!(
                "not identified | | | ({})",
                file.not_identified.get(key).map_or("", String::as_str)
            ),
        };
        let _ = writeln!(table, "| {name} | {key} | - | - | {cell} |");
    }
}

fn main() {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or("results/identification".into()),
    );
    std::fs::create_dir_all(&out).unwrap();
    let mut table = String::from(
        "| variant | key | truth | truth from | identified | 95 % interval | error | covers |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for (name, preset, overrides) in VARIANTS {
        let o: Vec<(String, String)> = overrides
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let params = Params::vehicle(preset).unwrap().with_overrides(&o).unwrap();
        let tlog = out.join(format!("{name}.tlog"));
        let truth = fly(params, &tlog);
        let id = leeway::cli::identify::identify(std::slice::from_ref(&tlog), &Default::default())
            .unwrap();
        println!("== {name}\n{id}");
        let file = id.vehicle_file();
        leeway::cli::identify::write(&out.join(format!("{name}.vehicle.toml")), &file, &[tlog])
            .unwrap();
        truth_rows(&mut table, name, &truth, &file);
        untruthed_rows(&mut table, name, &file);
    }
    std::fs::write(out.join("table.md"), &table).unwrap();
    print!("{table}");
}
