//! End to end: SITL + daemon fly the paper mission with the terrain policy; a Rust ground
//! station starts the flight and watches the decisions.

use crate::support::*;
use leeway::daemon::RawFlyConfig;
use leeway::link::dialect::*;
use leeway::link::messages::command_long;
use leeway::pilot::decision::{decide, Rule};
use leeway::pilot::phase::{HoldReason, Phase};

/// Fly `start` to the end; returns the daemon's summary and what the ground station saw.
/// With `crowd`, a second ground station watches the same flight and a third peer floods
/// the ground link with heartbeats all along.
async fn fly(
    start: &str,
    crowd: bool,
) -> (
    leeway::daemon::Summary,
    Gcs,
    leeway_sitl::vehicle::RunSummary,
) {
    // The crowded flight runs at half speed: its ground link is flooded while the other
    // flights of this binary load the same two cores, and the freshness checks below are in
    // vehicle time (2 s of it is 67 ms of wall time at 30x).
    let sitl = start_sitl(start, if crowd { 15.0 } else { 30.0 }).await;
    let relay = Relay::start(sitl.addr).await;
    let tlog = std::env::temp_dir().join(format!("leeway-e2e-{start}-{}.tlog", std::process::id()));
    let daemon = start_daemon(fly_config(
        relay.front,
        RawFlyConfig {
            tlog: Some(tlog.clone()),
            ..Default::default()
        },
    ))
    .await;
    let mut gcs = Gcs::open(daemon.gcs_addr).await;
    let flood_stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let second = crowd.then(|| {
        let (addr, stop) = (daemon.gcs_addr, flood_stop.clone());
        tokio::spawn(async move {
            let mut g = Gcs::open(addr).await;
            g.until(100.0, |m| {
                is_text(m, "goal reached") || stop.load(std::sync::atomic::Ordering::Relaxed)
            })
            .await;
            g
        })
    });
    let flood = crowd.then(|| {
        let (addr, stop) = (daemon.gcs_addr, flood_stop.clone());
        tokio::spawn(async move {
            let sock = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
            let link = leeway::link::UdpLink::from_socket(
                tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap(),
                None,
                leeway::link::LinkConfig::new(254, 190),
            );
            let frame = link.encode(&gcs_heartbeat());
            let mut sent = 0u64;
            // At most 200 000 datagrams, in bursts of 100 every millisecond.
            while !stop.load(std::sync::atomic::Ordering::Relaxed) && sent < 200_000 {
                for _ in 0..100 {
                    let _ = sock.send_to(&frame, addr).await;
                }
                sent += 100;
                tokio::time::sleep(std::time::Duration::from_millis(1)).await;
            }
            sent
        })
    });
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
    // The flights take about 360 s of vehicle time: 12 s of wall time at 30x, 24 s at 15x.
    let ended = gcs
        .until(100.0, |m| {
            is_text(m, "goal reached") || is_text(m, "hold:") || is_text(m, "CRASH")
        })
        .await;
    flood_stop.store(true, std::sync::atomic::Ordering::Relaxed);
    if let Some(f) = flood {
        let sent = f.await.unwrap();
        eprintln!("flooded the ground link with {sent} heartbeats");
        assert!(sent > 1000);
    }
    if let Some(s) = second {
        let g2 = tokio::time::timeout(std::time::Duration::from_secs(110), s)
            .await
            .unwrap()
            .unwrap();
        // (A single datagram may be lost under load: the second station must see the
        // flight, not necessarily its last message.)
        assert!(
            g2.statustexts()
                .iter()
                .any(|t| t == "flying" || t == "goal reached"),
            "the second ground station saw the flight: {:?}",
            g2.statustexts()
        );
        assert!(!g2.named("lw_action").is_empty());
        assert!(g2
            .seen
            .iter()
            .any(|(_, m)| matches!(m, MavMessage::LOCAL_POSITION_NED(_))));
    }
    let summary = daemon.stop().await;
    let sitl_summary = sitl.stop().await;
    let bytes = std::fs::read(&tlog).expect("the daemon wrote its tlog");
    let _ = std::fs::remove_file(&tlog);
    let logged: Vec<MavMessage> = leeway::link::tlog::read_tlog(&bytes)
        .unwrap()
        .into_iter()
        .flat_map(|(_, frame)| leeway::link::frame::parse_datagram(&frame, None).0)
        .filter_map(|f| match f.content {
            leeway::link::Content::Message(m) => Some(m),
            _ => None,
        })
        .collect();
    gcs.logged = logged;
    assert!(ended, "flight did not end in time: {:?}", gcs.statustexts());
    // Setpoints all along, flood or not: no decision period without one. (The daemon acts
    // on the newest telemetry, so on a loaded machine at 30x it may skip a 100 ms instant;
    // the cadence itself is measured by `examples/fly_measure.rs`, not asserted here.)
    let stamps = &summary.setpoint_stamps_ms;
    assert!(
        stamps.windows(2).all(|w| w[1] > w[0]),
        "vehicle time only moves on"
    );
    let period_ms = (mission().vehicle.period_s * 1000.0) as u32;
    let worst = stamps.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    assert!(worst < period_ms, "a {worst} ms gap between setpoints");
    let on_time = stamps.windows(2).filter(|w| w[1] - w[0] == 100).count();
    eprintln!(
        "{start}: {} setpoints, {on_time} exactly 100 ms after the previous, worst gap {worst} ms",
        stamps.len()
    );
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
    let problem = p.problem(&m).unwrap();
    // The mission has a site: the daemon places the SITL's local positions in it through
    // the EKF origin the SITL reports, with the same arithmetic as here.
    let frame = sitl_frame(&m);
    // The measured position and wind of each decision are exactly (f32 for f32, through
    // the frame) those of a
    // LOCAL_POSITION_NED and a WIND_COV in the daemon's tlog stamped at or before the
    // decision's instant, and fresh: the position within the 2 s telemetry timeout of vehicle
    // time, the wind within 5 s (at 30x, 2 s of vehicle time is 67 ms of wall time: on a
    // loaded 2-core machine running other flights the newest WIND_COV can be a few reports
    // old when the position report that triggers the decision arrives; and when the vehicle's
    // reports arrive in one batch, the newest WIND_COV can be stamped up to one telemetry
    // period, 100 ms, after that position report: the daemon rightly decides on the newest
    // wind it holds). A failure lists the WIND_COV reports around the decision.
    for rec in &summary.decisions {
        let ms = (rec.time_s * 1000.0).round() as u32;
        let recent = |t: u32| t <= ms && t + 2000 >= ms;
        let recent_wind = |t: u32| t <= ms + 100 && t + 5000 >= ms;
        let pos_ok = gcs.logged.iter().any(|m| {
            matches!(m, MavMessage::LOCAL_POSITION_NED(l)
            if recent(l.time_boot_ms) && {
                let [x, y, _] = frame.to_mission([l.x as f64, l.y as f64, l.z as f64]);
                (x, y) == (rec.measured.x, rec.measured.y)
            })
        });
        assert!(pos_ok, "decision at {ms} ms: position {:?}", rec.measured);
        let wind_ok = gcs.logged.iter().any(|m| {
            matches!(m, MavMessage::WIND_COV(w)
                if recent_wind((w.time_usec / 1000) as u32) && [w.wind_x as f64, w.wind_y as f64] == rec.measured.wind)
        });
        if !wind_ok {
            let winds: Vec<(u32, [f32; 2])> = gcs
                .logged
                .iter()
                .filter_map(|m| match m {
                    MavMessage::WIND_COV(w) => {
                        Some(((w.time_usec / 1000) as u32, [w.wind_x, w.wind_y]))
                    }
                    _ => None,
                })
                .filter(|(t, _)| *t + 8000 >= ms && *t <= ms + 2000)
                .collect();
            let total = gcs
                .logged
                .iter()
                .filter(|m| matches!(m, MavMessage::WIND_COV(_)))
                .count();
            let hb = gcs
                .logged
                .iter()
                .filter(|m| matches!(m, MavMessage::HEARTBEAT(_)))
                .count();
            panic!("decision at {ms} ms: wind {:?}; {total} WIND_COV and {hb} HEARTBEAT in the tlog; near: {winds:?}", rec.measured.wind);
        }
        let again = decide(&problem, &p.values, &rec.measured, Rule::Paper).unwrap();
        assert_eq!(again, rec.decision);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flies_start_one_to_the_goal() {
    let (summary, gcs, sitl) = fly("I", false).await;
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
    let (summary, gcs, sitl) = fly("II", true).await;
    eprintln!(
        "start II: {} decisions, {} setpoints, sim {:.0} s",
        summary.decisions.len(),
        summary.setpoints_sent,
        sitl.sim_time_s
    );
    check_flight(&summary, &gcs);
    assert_eq!(sitl.autopilot.setpoints_refused, 0);
}
