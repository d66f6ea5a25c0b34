//! The SITL vehicle over real UDP sockets on 127.0.0.1 (port 0), driven by a Rust client built
//! on `leeway::link`, with the kinematic test plant.

mod plant {
    pub use leeway_sitl::vehicle::plant::*;
}
#[path = "support/client.rs"]
mod client;
#[path = "support/kinematic_plant.rs"]
mod kinematic_plant;

use client::{client, command, command_ack, gcs_heartbeat, wait_for};

use kinematic_plant::KinematicPlant;
use leeway::link::dialect::*;
use leeway::link::messages;
use leeway::link::setpoint::{self, BodySetpoint};
use leeway::link::{LinkConfig, UdpLink};
use leeway_sitl::vehicle::{run, Autopilot, AutopilotConfig, Pacing, Plant, RunConfig, RunSummary};
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

type Running =
    JoinHandle<Result<(RunSummary, Autopilot<KinematicPlant>), leeway_sitl::vehicle::RunError>>;

async fn start(pacing: Pacing) -> (SocketAddr, oneshot::Sender<()>, Running) {
    let link = UdpLink::open(&"udpin:127.0.0.1:0".parse().unwrap(), LinkConfig::new(1, 1))
        .await
        .unwrap();
    let addr = link.local_addr().unwrap();
    let plant = KinematicPlant::new(0.0, 0.0, 5.0, 0.0, [0.2, 0.0, 0.0]);
    let ap = Autopilot::new(plant, AutopilotConfig::default());
    let (stop_tx, stop_rx) = oneshot::channel::<()>();
    let cfg = RunConfig {
        pacing,
        ..Default::default()
    };
    let task = tokio::spawn(run(cfg, ap, Arc::new(link), async {
        let _ = stop_rx.await;
    }));
    (addr, stop_tx, task)
}

fn unwrap_angle(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn heartbeat_arm_guided_setpoint_turns_at_commanded_rate() {
    let (server, stop, task) = start(Pacing::Realtime { speedup: 10.0 }).await;
    let gcs = client(server, 255).await;
    let companion = client(server, 254).await;
    gcs.send_to(server, &gcs_heartbeat()).await.unwrap();
    companion.send_to(server, &gcs_heartbeat()).await.unwrap();

    // Both peers hear the airship.
    for l in [&gcs, &companion] {
        let hb = wait_for(l, 1000, |m| match m {
            MavMessage::HEARTBEAT(h) => Some(h.clone()),
            _ => None,
        })
        .await
        .expect("a heartbeat");
        assert_eq!(hb.mavtype, MavType::MAV_TYPE_AIRSHIP);
        assert_eq!(hb.custom_mode, 3, "boots in LOITER (hold)");
    }

    // Garbage is survived.
    gcs.send_frame_to(server, b"\xfd\xff\x00garbage that is not mavlink")
        .await
        .unwrap();

    let r = command_ack(&companion, server, messages::arm((1, 1), true)).await;
    assert_eq!(r, MavResult::MAV_RESULT_ACCEPTED);
    let r = command_ack(&companion, server, messages::set_custom_mode((1, 1), 2)).await;
    assert_eq!(r, MavResult::MAV_RESULT_ACCEPTED);
    let r = command_ack(
        &companion,
        server,
        command(MavCmd::MAV_CMD_NAV_TAKEOFF, 0.0, 0.0),
    )
    .await;
    assert_eq!(r, MavResult::MAV_RESULT_UNSUPPORTED);

    // A wrong-frame setpoint is refused with a STATUSTEXT to everyone.
    let sp = BodySetpoint {
        surge_mps: 1.0,
        yaw_rate_rad_s: 0.1,
        z_ned_m: -5.0,
    };
    let mut wrong = setpoint::encode(&sp, 0, 1, 1);
    wrong.coordinate_frame = MavFrame::MAV_FRAME_LOCAL_NED;
    companion
        .send_to(server, &MavMessage::SET_POSITION_TARGET_LOCAL_NED(wrong))
        .await
        .unwrap();
    let text = wait_for(&gcs, 2000, |m| match m {
        MavMessage::STATUSTEXT(s) => {
            let t = s.text.to_str().unwrap_or("").to_string();
            t.contains("refused").then_some(t)
        }
        _ => None,
    })
    .await
    .expect("a STATUSTEXT about the refused setpoint");
    assert!(text.contains("frame 1"), "{text}");

    // Now the right setpoint, repeated (the plant times out after 3 s of silence), and
    // watch the yaw: after the lag it must turn at 0.1 rad/s.
    let good = MavMessage::SET_POSITION_TARGET_LOCAL_NED(setpoint::encode(&sp, 0, 1, 1));
    let mut samples: Vec<(f64, f64, f64)> = Vec::new(); // (t, yaw, yawspeed)
    for _ in 0..400 {
        companion.send_to(server, &good).await.unwrap();
        let att = wait_for(&companion, 200, |m| match m {
            MavMessage::ATTITUDE(a) => Some(a.clone()),
            _ => None,
        })
        .await
        .expect("attitude");
        samples.push((
            att.time_boot_ms as f64 / 1000.0,
            att.yaw as f64,
            att.yawspeed as f64,
        ));
        if samples.len() > 2 && samples.last().unwrap().0 - samples[0].0 > 8.0 {
            break;
        }
    }
    let t0 = samples[0].0;
    let late: Vec<_> = samples.iter().filter(|s| s.0 - t0 > 4.0).collect();
    assert!(late.len() >= 2, "{samples:?}");
    let (ta, ya, _) = *late[0];
    let (tb, yb, rb) = **late.last().unwrap();
    let rate = unwrap_angle(yb - ya) / (tb - ta);
    assert!(
        (rate - 0.1).abs() < 0.01,
        "yaw rate {rate} from {samples:?}"
    );
    assert!((rb - 0.1).abs() < 0.01, "reported yawspeed {rb}");

    stop.send(()).unwrap();
    let (summary, ap) = tokio::time::timeout(Duration::from_secs(10), task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    assert!(summary.link.rx_bad >= 1, "{summary:?}");
    assert_eq!(summary.autopilot.setpoints_refused, 1);
    assert!(summary.autopilot.setpoints >= 2);
    assert!(summary.sim_time_s > 8.0);
    assert!(ap.plant().observe().armed);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lockstep_waits_for_the_companion() {
    let (server, stop, task) = start(Pacing::Lockstep {
        period_s: 0.1,
        timeout: Duration::from_secs(60),
    })
    .await;
    let companion = client(server, 254).await;
    // Nothing runs before the companion speaks; then each message buys exactly one period
    // (0.1 s). Collect every ATTITUDE until the one at the end of the k-th period.
    let mut times = Vec::new();
    for k in 1..=5u32 {
        companion.send_to(server, &gcs_heartbeat()).await.unwrap();
        loop {
            let t = wait_for(&companion, 50, |m| match m {
                MavMessage::ATTITUDE(a) => Some(a.time_boot_ms),
                _ => None,
            })
            .await
            .expect("attitude after an advance");
            times.push(t);
            assert!(t <= k * 100, "ran ahead: {times:?}");
            if t == k * 100 {
                break;
            }
        }
    }
    // One step of 0.02 s streams everything once, then at 0.1, 0.2, ...
    assert_eq!(times, vec![20, 100, 200, 300, 400, 500]);
    stop.send(()).unwrap();
    let (summary, _) = tokio::time::timeout(Duration::from_secs(10), task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    assert!((summary.sim_time_s - 0.5).abs() < 1e-6, "{summary:?}");
}

/// A SITL that is not scheduled for a while (here: its runtime thread blocked for 300 ms of
/// wall time, 3 s of vehicle time at 10×) must not catch the lag up in a burst, which made
/// the vehicle clock jump ahead of any companion (the 0.7–1.6 s setpoint gaps once measured): it
/// catches up at most `max_lag_s` and reports the dropped rest.
#[tokio::test(flavor = "current_thread")]
async fn a_stalled_simulation_drops_its_lag_instead_of_jumping_ahead() {
    let speedup = 10.0;
    let stall = Duration::from_millis(300);
    let (_server, stop, task) = start(Pacing::Realtime { speedup }).await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    // Blocks the only runtime thread: the simulation task cannot run meanwhile.
    std::thread::sleep(stall);
    tokio::time::sleep(Duration::from_millis(200)).await;
    stop.send(()).unwrap();
    let (summary, _) = tokio::time::timeout(Duration::from_secs(30), task)
        .await
        .expect("the run stops")
        .unwrap()
        .unwrap();
    let cap = leeway_sitl::vehicle::DEFAULT_MAX_LAG_S;
    assert!(summary.slips >= 1, "{summary:?}");
    // At resumption the lag was at least the stall × speed-up; all but the cap is dropped.
    assert!(
        summary.max_slip_s >= stall.as_secs_f64() * speedup - cap - 0.05,
        "{summary:?}"
    );
    // The stall is never caught up: the vehicle clock stays behind speed-up × (wall − stall).
    assert!(
        summary.sim_time_s <= (summary.wall_s - stall.as_secs_f64()) * speedup + cap + 0.02,
        "{summary:?}"
    );
}
