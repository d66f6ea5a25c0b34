//! Simulator speed: simulated seconds per wall second, no client attached.
//!
//! Each iteration advances 10 s of simulation time (1000 steps at 100 Hz) in guided flight at
//! 1 m/s, circling at 3°/s over the paper's terrain in a 0.4 m/s wind. The throughput is reported in steps per
//! second; the real-time factor is that divided by 100 (target: over 10 000x for the 6-DOF
//! model, i.e. over 1 M steps/s on one core).
//!
//! `cargo bench -p leeway-sitl --bench sim`
//!
//! On the shared 2-core build machine the time per step moves with the load (three to four
//! times the quiet figures at load average 13), so the figure to compare is the count of
//! instructions. A step of a realistic eval flight (the CFD truth field, turbulent, the pilot
//! flying: one `leeway-sitl batch` job of `leeway eval mission/paper-hills.toml --winds
//! terrain:0.4 --truth field:mission/paper-hills-cfd.vtk --jitter 2`, 360.2 s, 36 020 steps,
//! under `valgrind --tool=callgrind`) costs 8 520 instructions: the RK4 4 190, the wind
//! (three field look-ups and the gusts) 2 490, the flight controller 1 170 (before and after
//! `Simulator::step` was split into named steps: 306.7 M and 307.0 M instructions in all, load
//! average 14). Where the rest goes and why the threefold step needs a floating-point budget:
//! docs/performance.md, "Where a flight's instructions go now".

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use leeway::mission::Mission;
use leeway_sitl::dynamics::ModelKind;
use leeway_sitl::sim::{Mode, Setpoint, SimConfig, Simulator, StartPose};
use leeway_sitl::wind::TruthWind;
use std::hint::black_box;
use std::time::Duration;

/// The bundled paper scenario (`mission/paper-hills.toml`).
fn paper_mission() -> Mission {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../mission/paper-hills.toml");
    leeway::mission::load(std::path::Path::new(path)).expect("the bundled paper mission")
}

fn cruising(model: ModelKind, wind: TruthWind, turbulence: bool) -> Simulator {
    let mut cfg = SimConfig::new(
        paper_mission(),
        StartPose {
            x: 95.0,
            y: -60.0,
            heading_deg: 180.0,
        },
    );
    cfg.model = model;
    cfg.wind = wind;
    cfg.turbulence = turbulence;
    let mut s = Simulator::new(cfg).expect("valid config");
    s.set_armed(true).expect("arms");
    s.set_mode(Mode::Guided);
    s
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim_10s");
    g.throughput(Throughput::Elements(1000));
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(4));
    let analytic = TruthWind::Analytic {
        speed: 0.4,
        towards_deg: 0.0,
    };
    let uniform = TruthWind::Uniform {
        speed: 0.4,
        towards_deg: 0.0,
        up_mps: 0.0,
    };
    let cases = [
        (
            "nonlinear_uniform",
            ModelKind::Nonlinear,
            uniform.clone(),
            false,
        ),
        (
            "nonlinear_analytic",
            ModelKind::Nonlinear,
            analytic.clone(),
            false,
        ),
        (
            "nonlinear_analytic_dryden",
            ModelKind::Nonlinear,
            analytic,
            true,
        ),
        ("linear_uniform", ModelKind::Linear, uniform, false),
    ];
    for (name, model, wind, turb) in cases {
        // One flight per case, continued from iteration to iteration: circling at 3°/s (a
        // 19 m circle) and drifting downwind, 5 m above the ground.
        let mut s = cruising(model, wind, turb);
        g.bench_function(name, |b| {
            b.iter(|| {
                // A fresh setpoint every second, as the daemon sends them (the setpoint
                // timeout is 1.5 s).
                for _ in 0..10 {
                    let o = s.observe();
                    assert!(!o.crashed, "the benchmark flight crashed: {o:?}");
                    s.set_setpoint(
                        Setpoint {
                            surge_mps: 1.0,
                            yaw_rate_rad_s: 3f64.to_radians(),
                            z_ned_m: -(o.terrain_height + 5.0),
                        },
                        s.time_s(),
                    );
                    s.step_for(1.0);
                }
                black_box(s.observe())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
