//! Speed of the MAVLink frame layer: what one telemetry datagram costs to encode and parse,
//! with and without MAVLink 2 signing. Target: well under 10 µs per frame, so a 10 Hz
//! telemetry set for two peers is negligible next to the simulation and planning.

use criterion::{criterion_group, criterion_main, Criterion};
use leeway::link::dialect::*;
use leeway::link::frame::{encode, parse_datagram};
use leeway::link::{MavHeader, Signing};
use std::hint::black_box;

fn messages() -> Vec<MavMessage> {
    vec![
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 2,
            mavtype: MavType::MAV_TYPE_AIRSHIP,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }),
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 12345,
            roll: 0.01,
            pitch: -0.02,
            yaw: 1.5,
            rollspeed: 0.0,
            pitchspeed: 0.0,
            yawspeed: 0.05,
        }),
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 12345,
            x: 120.5,
            y: -40.25,
            z: -5.0,
            vx: 1.0,
            vy: 0.4,
            vz: 0.0,
        }),
    ]
}

fn header() -> MavHeader {
    MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 7,
    }
}

fn bench(c: &mut Criterion) {
    let msgs = messages();
    c.bench_function("encode 3 frames", |b| {
        b.iter(|| {
            for m in &msgs {
                black_box(encode(header(), black_box(m), None));
            }
        })
    });
    let tx = Signing::new([9u8; 32], 0);
    c.bench_function("encode 3 frames signed", |b| {
        b.iter(|| {
            for m in &msgs {
                black_box(encode(header(), black_box(m), Some(&tx)));
            }
        })
    });
    let datagram: Vec<u8> = msgs
        .iter()
        .flat_map(|m| encode(header(), m, None))
        .collect();
    c.bench_function("parse datagram of 3 frames", |b| {
        b.iter(|| black_box(parse_datagram(black_box(&datagram), None)))
    });
    let junk: Vec<u8> = (0..280u32).map(|i| (i * 37 % 251) as u8).collect();
    c.bench_function("parse 280 bytes of junk", |b| {
        b.iter(|| black_box(parse_datagram(black_box(&junk), None)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
