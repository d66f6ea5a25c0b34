//! What the MAVLink vehicle adds to each simulation step: one second of simulation (50 steps
//! of the kinematic test plant, whose own cost is negligible) with the default streams
//! (8 messages at 10 Hz, heartbeat at 1 Hz), including encoding every outgoing frame. At
//! `--speedup N` the vehicle costs N times this per wall second.

mod plant {
    pub use leeway_sitl::vehicle::plant::*;
}
#[path = "../tests/support/kinematic_plant.rs"]
mod kinematic_plant;

use criterion::{criterion_group, criterion_main, Criterion};
use kinematic_plant::KinematicPlant;
use leeway::link::frame::encode;
use leeway::link::MavHeader;
use leeway_sitl::vehicle::{Autopilot, AutopilotConfig, Outgoing, Payload};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut ap = Autopilot::new(
        KinematicPlant::new(0.0, 0.0, 5.0, 0.0, [0.4, 0.0, 0.0]),
        AutopilotConfig::default(),
    );
    let header = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    let mut out = Vec::new();
    c.bench_function("one simulated second of vehicle telemetry", |b| {
        b.iter(|| {
            for _ in 0..50 {
                ap.step(&mut out);
            }
            for o in out.drain(..) {
                if let Outgoing::All(Payload::Msg(m)) | Outgoing::To(_, Payload::Msg(m)) = o {
                    black_box(encode(header, &m, None));
                }
            }
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
