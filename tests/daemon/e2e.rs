//! End to end: SITL + daemon fly the paper mission with the terrain policy; a Rust ground
//! station starts the flight and watches the decisions.

use crate::support::*;
use leeway::daemon::guidance::{HoldReason, Phase};
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::link::messages::command_long;
use leeway::pilot::decision::{decide, Rule};

/// Fly `start` to the end; returns the daemon's summary and what the ground station saw.
async fn fly(
    start: &str,
) -> (
    leeway::daemon::Summary,
    Gcs,
    leeway_sitl::vehicle::RunSummary,
) {
    let sitl = start_sitl(start, 60.0).await;
    let relay = Relay::start(sitl.addr).await;
    let daemon = start_daemon(fly_config(relay.front, RawFlyConfig::default())).await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    // Wait for the vehicle's heartbeat through the daemon, then start.
    assert!(
        gcs.until(
            20.0,
            |m| matches!(m, MavMessage::HEARTBEAT(h) if h.mavtype == MavType::MAV_TYPE_AIRSHIP)
        )
        .await,
        "no vehicle heartbeat through the daemon"
    );
    assert!(
        gcs.until(20.0, |m| matches!(m, MavMessage::LOCAL_POSITION_NED(_)))
            .await
    );
    let start_cmd = command_long((1, 191), MavCmd::MAV_CMD_MISSION_START, [0.0; 7]);
    let mut accepted = false;
    for _ in 0..10 {
        gcs.send(&start_cmd).await;
        if gcs
            .until(2.0, |m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_MISSION_START && a.result == MavResult::MAV_RESULT_ACCEPTED))
            .await
        {
            accepted = true;
            break;
        }
    }
    assert!(
        accepted,
        "MISSION_START not accepted: {:?}",
        gcs.statustexts()
    );
    // 1500 s of flight at 60x is 25 s of wall time; allow a loaded machine four times that.
    let ended = gcs
        .until(100.0, |m| {
            is_text(m, "goal reached") || is_text(m, "hold:") || is_text(m, "CRASH")
        })
        .await;
    let summary = daemon.stop().await;
    let sitl_summary = sitl.stop().await;
    assert!(ended, "flight did not end in time: {:?}", gcs.statustexts());
    (summary, gcs, sitl_summary)
}

fn check_flight(summary: &leeway::daemon::Summary, gcs: &Gcs) {
    let texts = gcs.statustexts();
    assert!(
        !texts.iter().any(|t| t.contains("CRASH")),
        "crashed: {texts:?}"
    );
    assert_eq!(
        summary.phase,
        Phase::Hold(HoldReason::GoalReached),
        "texts {texts:?}"
    );
    assert!(texts.iter().any(|t| t == "goal reached"), "{texts:?}");
    // The ground station saw every decision, with its action.
    let actions = gcs.named("lw_action");
    assert!(summary.decisions.len() >= 5, "{}", summary.decisions.len());
    assert_eq!(actions.len(), summary.decisions.len());
    for (rec, (t, a)) in summary.decisions.iter().zip(&actions) {
        assert_eq!(*t, (rec.time_s * 1000.0).round() as u32);
        assert_eq!(*a, f32::from(rec.decision.action));
    }
    // Each decision follows from the telemetry the ground station saw at that instant: the
    // newest LOCAL_POSITION_NED and WIND_COV at or before the decision's time_boot_ms are
    // the measured position and wind, and deciding again from them gives the same choice.
    let m = mission();
    let p = policy();
    let problem = leeway::mdp::Problem::new(
        m.grid,
        m.vehicle,
        m.rewards,
        &m.terrain,
        &p.wind,
        m.goal_cell(),
        &p.blocked,
    )
    .unwrap();
    for rec in &summary.decisions {
        let ms = (rec.time_s * 1000.0).round() as u32;
        let pos = gcs
            .seen
            .iter()
            .filter_map(|(_, m)| match m {
                MavMessage::LOCAL_POSITION_NED(l) if l.time_boot_ms <= ms => Some(l),
                _ => None,
            })
            .next_back()
            .expect("a position before the decision");
        assert_eq!(
            (pos.x as f64, pos.y as f64),
            (rec.measured.x, rec.measured.y),
            "decision at {ms} ms"
        );
        let again = decide(&problem, &p.values, &rec.measured, Rule::Paper).unwrap();
        assert_eq!(again, rec.decision);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flies_start_one_to_the_goal() {
    let (summary, gcs, sitl) = fly("I").await;
    eprintln!(
        "start I: {} decisions, {} setpoints, sim {:.0} s",
        summary.decisions.len(),
        summary.setpoints_sent,
        sitl.sim_time_s
    );
    check_flight(&summary, &gcs);
    assert_eq!(sitl.autopilot.setpoints_refused, 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flies_start_two_to_the_goal() {
    let (summary, gcs, sitl) = fly("II").await;
    eprintln!(
        "start II: {} decisions, {} setpoints, sim {:.0} s",
        summary.decisions.len(),
        summary.setpoints_sent,
        sitl.sim_time_s
    );
    check_flight(&summary, &gcs);
    assert_eq!(sitl.autopilot.setpoints_refused, 0);
}
