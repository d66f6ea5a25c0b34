//! What bounded the realistic airship with its air data (results/sensitivity/air-data): the
//! flight controller's yaw-rate hold. In calm air at 1 m/s, a zero yaw-rate target held for
//! 60 s, per seed's drawn air-data bias (noise off): the heading change, the yaw rate over the
//! last 30 s, the true surge and how often the tail is at its limit; once with the preset's
//! yaw-rate loop and once with `controller.yaw_accel_max` widened to WIDE.
//!
//! The flight controller feeds forward the hull's and fins' yaw moment from the MEASURED sway
//! (`sitl/src/controller/mod.rs`). While its PI alone was limited to `yaw_accel_max` (what the
//! tail can give), a sway bias of a tenth of a metre per second made the feed-forward wrong by
//! more than that range and the loop could not hold the rate (13 of 30 seeds turned 58-102°).
//! Now feed-forward and PI together are limited to it and the PI's integral can undo the
//! error: both columns agree, the heading change is the transient while the integral learns.
//!
//! It prints the vehicle's surge authority first: the airspeed its thrusters can hold.
//!
//! `cargo run --release -p leeway-sitl --example yaw_hold_air_data -- [VEHICLE] [WIDE] [SEEDS]`
//! (default `realistic 0.03 12`).

use leeway_sitl::dynamics::Params;
use leeway_sitl::sim::{Mode, Setpoint, SimConfig, Simulator, StartPose};

/// One 60 s hold: (drawn bias, heading change deg, mean yaw rate deg/s over 30-60 s, mean true
/// surge m/s over 30-60 s, share of steps with the tail at its limit).
fn hold(
    m: &leeway::mission::Mission,
    params: Params,
    seed: u64,
) -> anyhow::Result<([f64; 2], [f64; 4])> {
    let tail_max = params.tail.force_max_n;
    let start = m
        .start("I")
        .ok_or_else(|| anyhow::anyhow!("the mission has no start I"))?;
    let mut cfg = SimConfig::new(m.clone(), StartPose::from(start));
    cfg.params = params;
    cfg.seed = seed;
    let mut sim = Simulator::new(cfg)?;
    sim.set_armed(true)?;
    sim.set_mode(Mode::Guided);
    let first = sim.observe();
    let (z, yaw0) = (first.position_ned[2], first.attitude_rpy[2]);
    let (mut saturated, mut steps, mut rate, mut surge, mut late) = (0, 0, 0.0, 0.0, 0);
    while sim.time_s() < 60.0 {
        let sp = Setpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: z,
        };
        sim.set_setpoint(sp, sim.time_s());
        for _ in 0..10 {
            sim.step();
        }
        let o = sim.observe();
        steps += 1;
        if o.actuator_commands.tail_n.abs() > 0.999 * tail_max {
            saturated += 1;
        }
        if o.time_s > 30.0 {
            rate += o.body_rates[2];
            surge += o.airspeed_body[0];
            late += 1;
        }
    }
    let turned = (sim.observe().attitude_rpy[2] - yaw0 + std::f64::consts::PI)
        .rem_euclid(2.0 * std::f64::consts::PI)
        - std::f64::consts::PI;
    let late = late.max(1) as f64;
    Ok((
        sim.air_data_bias(),
        [
            turned.to_degrees(),
            (rate / late).to_degrees(),
            surge / late,
            100.0 * saturated as f64 / steps.max(1) as f64,
        ],
    ))
}

fn main() -> anyhow::Result<()> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let m = leeway::mission::load(&root.join("mission/paper-hills.toml"))?;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let vehicle = args.first().map_or("realistic", String::as_str);
    let wide = args.get(1).map_or("0.03", String::as_str);
    let seeds: u64 = args.get(2).map_or(Ok(12), |s| s.parse())?;
    let base = Params::vehicle(vehicle)?;
    let quiet = [("air_data.noise_mps".to_string(), "0".to_string())];
    let widened = [
        quiet[0].clone(),
        ("controller.yaw_accel_max".to_string(), wide.to_string()),
    ];
    let start = m
        .start("I")
        .ok_or_else(|| anyhow::anyhow!("the mission has no start I"))?;
    let mut cfg = SimConfig::new(m.clone(), StartPose::from(start));
    cfg.params = base;
    let authority = Simulator::new(cfg)?.surge_authority();
    println!(
        "`{vehicle}`: the thrusters hold {:.2} m/s of airspeed forward against the axial drag \
         (`surge_authority`); `controller.yaw_accel_max` {} rad/s² as is.\n",
        authority.forward_mps, base.controller.yaw_accel_max
    );
    println!(
        "| seed | surge bias m/s | sway bias m/s | as is: turned deg | rate deg/s | true surge m/s | tail at limit | yaw_accel_max {wide}: turned deg | rate deg/s | tail at limit |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for seed in 1..=seeds {
        let (b, a) = hold(&m, base.with_overrides(&quiet)?, seed)?;
        let (_, w) = hold(&m, base.with_overrides(&widened)?, seed)?;
        println!(
            "| {seed} | {:+.3} | {:+.3} | {:+.1} | {:+.2} | {:.3} | {:.0} % | {:+.1} | {:+.2} | {:.0} % |",
            b[0], b[1], a[0], a[1], a[2], a[3], w[0], w[1], w[3]
        );
    }
    Ok(())
}
