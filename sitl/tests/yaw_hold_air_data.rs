//! The flight controller holds a yaw rate with biased air data: its yaw loop feeds forward the
//! hull's and fins' moment from the measured sway, so a sway bias makes that feed-forward
//! wrong, and the PI must undo it within the tail's authority. On the realistic preset a bias
//! of 0.08 m/s is more than the tail's whole authority; when only the PI (and not the PI with
//! the feed-forward) was limited to it, these seeds' yaw ran off by 58-102° in a minute.

use leeway_sitl::dynamics::Params;
use leeway_sitl::sim::{Mode, Setpoint, SimConfig, Simulator, StartPose};

/// A 60 s zero-yaw-rate hold at 1 m/s in calm air: (sway bias m/s, heading change deg, mean
/// yaw rate over the last 30 s in deg/s).
fn hold(seed: u64) -> (f64, f64, f64) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let m = leeway::mission::load(&root.join("mission/paper-hills.toml")).unwrap();
    let quiet = [("air_data.noise_mps".to_string(), "0".to_string())];
    let mut cfg = SimConfig::new(m.clone(), StartPose::from(m.start("I").unwrap()));
    cfg.params = Params::vehicle("realistic")
        .unwrap()
        .with_overrides(&quiet)
        .unwrap();
    cfg.seed = seed;
    let mut sim = Simulator::new(cfg).unwrap();
    sim.set_armed(true).unwrap();
    sim.set_mode(Mode::Guided);
    let first = sim.observe();
    let (z, yaw0) = (first.position_ned[2], first.attitude_rpy[2]);
    let (mut rate, mut late) = (0.0, 0);
    for _ in 0..100_000 {
        if sim.time_s() >= 60.0 {
            break;
        }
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
        if o.time_s > 30.0 {
            rate += o.body_rates[2];
            late += 1;
        }
    }
    let pi = std::f64::consts::PI;
    let turned = (sim.observe().attitude_rpy[2] - yaw0 + pi).rem_euclid(2.0 * pi) - pi;
    let bias = sim.air_data_bias()[1];
    (
        bias,
        turned.to_degrees(),
        (rate / late.max(1) as f64).to_degrees(),
    )
}

#[test]
fn a_sway_bias_beyond_the_tails_authority_does_not_run_the_yaw_off() {
    // Seeds whose drawn sway bias is 0.17-0.2 m/s, both signs: twice the tail's authority.
    for seed in [5, 8, 20] {
        let (bias, turned, rate) = hold(seed);
        assert!(bias.abs() > 0.16, "seed {seed}: bias {bias}");
        assert!(turned.abs() < 15.0, "seed {seed}: turned {turned} deg");
        assert!(
            rate.abs() < 0.1,
            "seed {seed}: {rate} deg/s late in the hold"
        );
    }
}
