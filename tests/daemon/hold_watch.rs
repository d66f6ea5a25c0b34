//! After its own hold the daemon commands nothing, but keeps watching the position it
//! receives: a held vehicle reported out of the area, then low over the terrain, is said once
//! each (`held vehicle: …`), and nothing is sent to the vehicle for it.

use crate::support::*;
use leeway::link::dialect::*;
use leeway::terrain::HeightMap;
use std::sync::atomic::Ordering;
use std::time::Duration;

fn position(time_boot_ms: u32, x: f32, y: f32, z: f32) -> Vec<u8> {
    let msg = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms,
        x,
        y,
        z,
        ..Default::default()
    });
    let header = leeway::link::MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    leeway::link::frame::encode(header, &msg, None)
}

fn hold_cmd() -> MavMessage {
    leeway::link::messages::command_long((1, 191), MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, [0.0; 7])
}

fn is_command_or_setpoint(m: &MavMessage) -> bool {
    matches!(
        m,
        MavMessage::COMMAND_LONG(_)
            | MavMessage::COMMAND_INT(_)
            | MavMessage::SET_POSITION_TARGET_LOCAL_NED(_)
    )
}

/// Inject `at` positions (stamped on from `from_ms`, 40 ms apart) with the vehicle's own
/// reports cut, until the daemon says `text` (bounded 10 s); whether it did.
async fn report_until(
    relay: &Relay,
    gcs: &mut Gcs,
    from_ms: u32,
    at: (f32, f32, f32),
    text: &str,
) -> bool {
    let told = std::sync::atomic::AtomicBool::new(false);
    relay.cut.store(true, Ordering::Relaxed);
    let inject = async {
        for k in 0..250u32 {
            if told.load(Ordering::Relaxed) {
                break;
            }
            relay
                .inject(&position(from_ms + 40 * k, at.0, at.1, at.2))
                .await;
            tokio::time::sleep(Duration::from_millis(40)).await;
        }
    };
    let listen = gcs.until(10.0, |m| {
        let hit = is_text(m, text);
        if hit {
            told.store(true, Ordering::Relaxed);
        }
        hit
    });
    let ((), said) = tokio::join!(inject, listen);
    relay.cut.store(false, Ordering::Relaxed);
    said
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_held_vehicle_leaving_the_area_or_sinking_to_the_ground_is_said_once_and_left_alone() {
    // The reports injected below are a fake FC's, in its local frame: the mission without
    // its site.
    let sitl = start_local_sitl("II", 20.0).await;
    let relay = Relay::start(sitl.addr).await;
    let daemon = start_daemon(local_fly_config(relay.front)).await;
    let mut gcs = Gcs::open_with_vehicle(daemon.gcs_addr).await;
    assert!(command(&mut gcs, &start_cmd(), MavCmd::MAV_CMD_MISSION_START).await);
    assert!(
        gcs.until(30.0, |m| is_text(m, "flying")).await,
        "{:?}",
        gcs.statustexts()
    );
    assert!(command(&mut gcs, &hold_cmd(), MavCmd::MAV_CMD_DO_PAUSE_CONTINUE).await);
    assert!(
        gcs.until(10.0, |m| is_text(m, "hold: ground station abort"))
            .await,
        "{:?}",
        gcs.statustexts()
    );
    // Held in the SITL's hold (station keeping) for a moment: nothing said.
    gcs.until(2.0, |_| false).await;
    assert!(
        !gcs.statustexts()
            .iter()
            .any(|t| t.starts_with("held vehicle")),
        "{:?}",
        gcs.statustexts()
    );
    let last_ms = gcs
        .seen
        .iter()
        .rev()
        .find_map(|(_, m)| match m {
            MavMessage::LOCAL_POSITION_NED(p) => Some(p.time_boot_ms),
            _ => None,
        })
        .unwrap();
    let m = mission();
    let injected = std::time::Instant::now();
    // Blown out past the north edge, at the same height.
    let out_x = (m.grid.x.hi + 5.0) as f32;
    assert!(
        report_until(
            &relay,
            &mut gcs,
            last_ms + 100,
            (out_x, 5.0, -40.0),
            "held vehicle: out of the area at ("
        )
        .await,
        "{:?}",
        gcs.statustexts()
    );
    // Back inside, half a metre over the ground.
    let (x, y) = (m.grid.x.hi - 5.0, 5.0);
    let z = -(m.terrain.height(x, y) + 0.5) as f32;
    assert!(
        report_until(
            &relay,
            &mut gcs,
            last_ms + 20_000,
            (x as f32, y as f32, z),
            "held vehicle: "
        )
        .await
    );
    gcs.until(1.5, |_| false).await;
    let said: Vec<String> = gcs
        .statustexts()
        .into_iter()
        .filter(|t| t.starts_with("held vehicle: "))
        .collect();
    assert_eq!(said.len(), 2, "{said:?}");
    assert!(said[1].contains("m over ground, min "), "{said:?}");
    // Words only: nothing to the vehicle since.
    assert_eq!(
        relay.daemon_sent(injected, None, is_command_or_setpoint),
        0,
        "the daemon commanded the held vehicle"
    );
    let summary = daemon.stop().await;
    sitl.stop().await;
    assert!(
        matches!(
            summary.phase,
            leeway::pilot::phase::Phase::Hold(leeway::pilot::phase::HoldReason::Abort)
        ),
        "{:?}",
        summary.phase
    );
}
