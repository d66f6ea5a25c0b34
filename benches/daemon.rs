//! The companion's per-message cost: [`Guidance::tick`] at a decision instant (both rules)
//! and between decisions (setpoint only), on the paper mission. The decision's cost does not
//! depend on the values, so zeros stand in for a planned policy. Target: far below the
//! 100 ms setpoint period (the whole telemetry-in → setpoint-out path is measured by
//! `examples/fly_measure.rs` over a whole flight, with the real binaries as processes).

use criterion::{criterion_group, criterion_main, Criterion};
use leeway::link::telemetry::VehicleState;
use leeway::mdp::{MissionTables, Problem};
use leeway::pilot::decision::Rule;
use leeway::pilot::guidance::{Command, Guidance, Modes};
use leeway::pilot::settings::{RateSource, Settings};
use std::hint::black_box;
use std::path::Path;

fn state(t: f64) -> VehicleState {
    let mut s = VehicleState::default();
    s.time_s = Some(t);
    s.position_ned = Some([60.0, 5.0, -20.0]);
    s.yaw_rad = Some(3.0);
    s.yaw_rate_rad_s = Some(0.01);
    s.wind_ne = Some([0.35, 0.05]);
    s.position_time_s = s.time_s;
    s.attitude_time_s = s.time_s;
    s.wind_time_s = s.time_s;
    s.armed = Some(true);
    s.custom_mode = Some(2);
    s.emergency = Some(false);
    s
}

fn bench(c: &mut Criterion) {
    let m = leeway::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
    let tables = MissionTables::new(&m, None).unwrap();
    let p = Problem::from_mission(&m, &tables).unwrap();
    let values = vec![0.0; p.grid.len()];
    for rule in [Rule::Paper, Rule::Expected] {
        let tun = Settings {
            rule,
            rate_source: RateSource::Target,
            setpoint_hz: 10.0,
            guard: leeway::pilot::settings::GuardSettings::default(),
            air_data: leeway::wind::weight::AirDataUse::Off,
            correct_surge: true,
        };
        c.bench_function(&format!("tick_decision_{rule}"), |b| {
            b.iter(|| {
                let mut g = Guidance::new(true, Modes { guided: 2, hold: 3 });
                g.watchdog(true);
                g.command(Command::Start, &state(10.0));
                black_box(g.tick(&p, &values, &tun, black_box(&state(10.0))))
            })
        });
        let mut g = Guidance::new(true, Modes { guided: 2, hold: 3 });
        g.watchdog(true);
        g.command(Command::Start, &state(10.0));
        g.tick(&p, &values, &tun, &state(10.0));
        let mut t = 10.0;
        c.bench_function(&format!("tick_setpoint_{rule}"), |b| {
            b.iter(|| {
                // Stay inside the first action's period: setpoints only.
                t = if t > 29.0 { 10.1 } else { t + 0.1 };
                black_box(g.tick(&p, &values, &tun, black_box(&state(t))))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
