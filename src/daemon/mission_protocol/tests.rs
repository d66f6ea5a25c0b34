#![allow(deprecated)]
use super::*;

const GCS: Peer = (255, 190);

fn current(site: Option<Site>) -> Current {
    Current {
        destination: [-95.0, -5.0],
        site,
        cruise_agl: 5.0,
        fc_frame: None,
    }
}

fn count(n: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 191,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    })
}

fn item(seq: u16, frame: MavFrame, x: i32, y: i32) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame,
        x,
        y,
        z: 5.0,
        target_system: 1,
        target_component: 191,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    })
}

fn local(seq: u16, x: f64, y: f64) -> MavMessage {
    item(
        seq,
        MavFrame::MAV_FRAME_LOCAL_NED,
        (x * 1e4) as i32,
        (y * 1e4) as i32,
    )
}

fn ok(_: [f64; 2]) -> Result<(), Refusal> {
    Ok(())
}

fn sent(e: &[Effect]) -> Vec<&MavMessage> {
    e.iter()
        .filter_map(|e| match e {
            Effect::Send(m) => Some(m),
            _ => None,
        })
        .collect()
}

fn requested(e: &[Effect]) -> Option<u16> {
    sent(e).iter().find_map(|m| match m {
        MavMessage::MISSION_REQUEST_INT(r) => {
            assert_eq!((r.target_system, r.target_component), GCS);
            Some(r.seq)
        }
        _ => None,
    })
}

fn acked(e: &[Effect]) -> Option<MavMissionResult> {
    sent(e).iter().find_map(|m| match m {
        MavMessage::MISSION_ACK(a) => Some(a.mavtype),
        _ => None,
    })
}

#[test]
fn a_one_item_local_upload_is_requested_acked_and_gives_the_destination() {
    let mut p = MissionProtocol::default();
    let c = current(None);
    let e = p.on_message(0.0, GCS, &count(1), &c, ok);
    assert_eq!(requested(&e), Some(0));
    assert!(p.uploading());
    let e = p.on_message(0.1, GCS, &local(0, -45.0, 75.5), &c, ok);
    assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_ACCEPTED));
    assert!(e.contains(&Effect::Destination {
        point: [-45.0, 75.5],
        from: GCS
    }));
    assert!(!p.uploading());
}

#[test]
fn the_last_waypoint_of_a_longer_upload_wins_and_repeats_are_answered() {
    let mut p = MissionProtocol::default();
    let c = current(None);
    p.on_message(0.0, GCS, &count(3), &c, ok);
    let e = p.on_message(0.1, GCS, &local(0, 0.0, 0.0), &c, ok);
    assert_eq!(requested(&e), Some(1));
    // The station repeats item 0 (our request crossed its retry): we ask for 1 again.
    let e = p.on_message(0.2, GCS, &local(0, 0.0, 0.0), &c, ok);
    assert_eq!(requested(&e), Some(1));
    // Another station's item does not count.
    assert!(p
        .on_message(0.2, (9, 1), &local(1, 5.0, 5.0), &c, ok)
        .is_empty());
    let e = p.on_message(0.3, GCS, &local(1, 10.0, 20.0), &c, ok);
    assert_eq!(requested(&e), Some(2));
    let e = p.on_message(0.4, GCS, &local(2, 30.0, -40.0), &c, ok);
    assert!(e.contains(&Effect::Destination {
        point: [30.0, -40.0],
        from: GCS
    }));
}

#[test]
fn a_silent_station_is_asked_again_then_the_upload_is_cancelled() {
    let mut p = MissionProtocol::default();
    let c = current(None);
    p.on_message(10.0, GCS, &count(1), &c, ok);
    assert!(p.tick(10.5).is_empty());
    for k in 1..=MAX_RETRIES {
        let e = p.tick(10.0 + f64::from(k) * ITEM_TIMEOUT_S + 0.01);
        assert_eq!(requested(&e), Some(0), "retry {k}");
    }
    let e = p.tick(10.0 + f64::from(MAX_RETRIES + 1) * ITEM_TIMEOUT_S + 0.02);
    assert_eq!(
        acked(&e),
        Some(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)
    );
    assert!(!p.uploading());
    assert!(p.tick(100.0).is_empty());
}

#[test]
fn refusals_carry_the_mission_result_and_the_reason() {
    let c = current(None);
    let refuse_all = |_| {
        Err(Refusal {
            result: MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            reason: "destination (150.0, 0.0) is outside the area".into(),
        })
    };
    let mut p = MissionProtocol::default();
    p.on_message(0.0, GCS, &count(1), &c, ok);
    let e = p.on_message(0.1, GCS, &local(0, 150.0, 0.0), &c, refuse_all);
    assert_eq!(
        acked(&e),
        Some(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
    );
    assert!(e.contains(&Effect::Warn(
        "destination (150.0, 0.0) is outside the area".into()
    )));
    assert!(!e.iter().any(|e| matches!(e, Effect::Destination { .. })));
    // A global frame without a site.
    p.on_message(0.0, GCS, &count(1), &c, ok);
    let g = item(0, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 1, 1);
    let e = p.on_message(0.1, GCS, &g, &c, ok);
    assert_eq!(
        acked(&e),
        Some(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
    );
    // Another command.
    p.on_message(0.0, GCS, &count(1), &c, ok);
    let mut t = local(0, 1.0, 1.0);
    if let MavMessage::MISSION_ITEM_INT(d) = &mut t {
        d.command = MavCmd::MAV_CMD_NAV_LAND;
    }
    let e = p.on_message(0.1, GCS, &t, &c, ok);
    assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_UNSUPPORTED));
    // Empty, too long, and a second station while one uploads.
    let e = p.on_message(0.0, GCS, &count(0), &c, ok);
    assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_DENIED));
    let e = p.on_message(0.0, GCS, &count(MAX_ITEMS + 1), &c, ok);
    assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_NO_SPACE));
    p.on_message(0.0, GCS, &count(1), &c, ok);
    let e = p.on_message(0.0, (7, 1), &count(1), &c, ok);
    assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_DENIED));
    assert!(p.uploading());
}

#[test]
fn global_points_are_placed_through_the_site_and_downloads_give_the_destination() {
    let site = Site {
        lat_deg: -35.363261,
        lon_deg: 149.165230,
    };
    let c = current(Some(site));
    let (lat, lon) = site.to_geodetic([40.0, -30.0]);
    let mut p = MissionProtocol::default();
    p.on_message(0.0, GCS, &count(1), &c, ok);
    let g = item(
        0,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        (lat * 1e7).round() as i32,
        (lon * 1e7).round() as i32,
    );
    let e = p.on_message(0.1, GCS, &g, &c, ok);
    let Some(Effect::Destination { point, .. }) =
        e.iter().find(|e| matches!(e, Effect::Destination { .. }))
    else {
        panic!("no destination in {e:?}");
    };
    // 1e-7 degree is about 1 cm.
    assert!(
        (point[0] - 40.0).abs() < 0.02 && (point[1] + 30.0).abs() < 0.02,
        "{point:?}"
    );

    let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 191,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    });
    let e = p.on_message(1.0, GCS, &list, &c, ok);
    assert!(matches!(
        sent(&e)[..],
        [MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 1,
            ..
        })]
    ));
    let e = p.on_message(1.1, GCS, &request(GCS, 0), &c, ok);
    let [MavMessage::MISSION_ITEM_INT(d)] = sent(&e)[..] else {
        panic!("{e:?}");
    };
    assert_eq!(d.frame, MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT);
    assert_eq!(d.z, 5.0, "the cruise height above the terrain");
    let back = site.to_local(f64::from(d.x) * 1e-7, f64::from(d.y) * 1e-7);
    assert!((back[0] + 95.0).abs() < 0.02 && (back[1] + 5.0).abs() < 0.02);
    // Without a site: the local frame.
    let e = p.on_message(1.1, GCS, &request(GCS, 0), &current(None), ok);
    let [MavMessage::MISSION_ITEM_INT(d)] = sent(&e)[..] else {
        panic!("{e:?}");
    };
    assert_eq!(
        (d.frame, d.x, d.y),
        (MavFrame::MAV_FRAME_LOCAL_NED, -950_000, -50_000)
    );
    let e = p.on_message(1.1, GCS, &request(GCS, 1), &c, ok);
    assert_eq!(
        acked(&e),
        Some(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
    );
}

#[test]
fn reposition_reads_command_long_degrees_and_command_int_frames() {
    let site = Site {
        lat_deg: 47.0,
        lon_deg: 8.0,
    };
    let (lat, lon) = site.to_geodetic([12.0, 34.0]);
    let long = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        param5: lat as f32,
        param6: lon as f32,
        ..Default::default()
    });
    let p = reposition_point(&long, Some(&site), None).unwrap().unwrap();
    // An f32 degree is good to about a metre at these magnitudes.
    assert!(
        (p[0] - 12.0).abs() < 1.5 && (p[1] - 34.0).abs() < 1.5,
        "{p:?}"
    );
    assert!(reposition_point(&long, None, None).unwrap().is_err());
    let int = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: -450_000,
        y: 755_000,
        ..Default::default()
    });
    assert_eq!(reposition_point(&int, None, None), Some(Ok([-45.0, 75.5])));
    let other = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        frame: MavFrame::MAV_FRAME_BODY_FRD,
        ..Default::default()
    });
    assert!(reposition_point(&other, None, None).unwrap().is_err());
    assert_eq!(
        reposition_point(&MavMessage::HEARTBEAT(Default::default()), None, None),
        None
    );
}

/// `MAV_FRAME_LOCAL_NED` is the flight controller's local frame: on a mission with a site it
/// goes through the FC's EKF origin into the mission's frame, and is refused while that frame
/// does not check out; without a site the two frames are one.
#[test]
fn local_points_are_in_the_flight_controllers_frame_through_its_origin() {
    use crate::pilot::frames::{fc_local_to_geodetic, Geodetic};
    let site = Site {
        lat_deg: -35.363261,
        lon_deg: 149.165230,
    };
    // The EKF origin 300 m north, 200 m east of the site's anchor, 30 m below its ground.
    let (lat, lon) = site.to_geodetic([300.0, 200.0]);
    let origin = Geodetic {
        lat_deg: lat,
        lon_deg: lon,
        alt_m: 370.0,
    };
    let map = FrameMap::Site { site, origin };
    // The mission's point (40, -30) as the FC's local frame has it: about (-260, -230).
    let fc = map.to_fc([40.0, -30.0, -400.0]);
    assert!(
        (fc[0] + 260.0).abs() < 2.0 && (fc[1] + 230.0).abs() < 2.0,
        "{fc:?}"
    );
    let g = fc_local_to_geodetic(&origin, fc);
    assert!(
        (site.to_local(g.lat_deg, g.lon_deg)[0] - 40.0).abs() < 1e-6,
        "the FC's own arithmetic round-trips"
    );
    let with = Current {
        fc_frame: Some(map),
        ..current(Some(site))
    };
    let mut p = MissionProtocol::default();
    p.on_message(0.0, GCS, &count(1), &with, ok);
    let e = p.on_message(0.1, GCS, &local(0, fc[0], fc[1]), &with, ok);
    let Some(Effect::Destination { point, .. }) =
        e.iter().find(|e| matches!(e, Effect::Destination { .. }))
    else {
        panic!("no destination in {e:?}");
    };
    // 1e-4 m on the wire.
    assert!(
        (point[0] - 40.0).abs() < 1e-3 && (point[1] + 30.0).abs() < 1e-3,
        "{point:?}"
    );
    // Not checked: refused, naming what to send instead.
    let unchecked = current(Some(site));
    p.on_message(1.0, GCS, &count(1), &unchecked, ok);
    let e = p.on_message(1.1, GCS, &local(0, fc[0], fc[1]), &unchecked, ok);
    assert_eq!(
        acked(&e),
        Some(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
    );
    assert!(
        e.contains(&Effect::Warn(format!("mission item 0: {LOCAL_UNCHECKED}"))),
        "{e:?}"
    );
    assert!(!e.iter().any(|e| matches!(e, Effect::Destination { .. })));
    // DO_REPOSITION in COMMAND_INT, LOCAL_NED: the same.
    let int = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: (fc[0] * 1e4).round() as i32,
        y: (fc[1] * 1e4).round() as i32,
        ..Default::default()
    });
    let q = reposition_point(&int, Some(&site), Some(&map))
        .unwrap()
        .unwrap();
    assert!(
        (q[0] - 40.0).abs() < 1e-3 && (q[1] + 30.0).abs() < 1e-3,
        "{q:?}"
    );
    assert_eq!(
        reposition_point(&int, Some(&site), None),
        Some(Err(LOCAL_UNCHECKED.into()))
    );
    // No site: the FC's frame is the mission's.
    let same = Current {
        fc_frame: Some(FrameMap::Same),
        ..current(None)
    };
    p.on_message(2.0, GCS, &count(1), &same, ok);
    let e = p.on_message(2.1, GCS, &local(0, 12.5, -7.25), &same, ok);
    assert!(e.contains(&Effect::Destination {
        point: [12.5, -7.25],
        from: GCS
    }));
    // The download does not depend on the origin: global, above the terrain.
    let e = p.on_message(3.0, GCS, &request(GCS, 0), &with, ok);
    let [MavMessage::MISSION_ITEM_INT(d)] = sent(&e)[..] else {
        panic!("{e:?}");
    };
    assert_eq!(d.frame, MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT);
}

/// The daemon's check for the paper square (±100 m).
fn in_square(p: [f64; 2]) -> Result<(), Refusal> {
    if p.iter().all(|v| v.abs() <= 100.0) {
        Ok(())
    } else {
        Err(Refusal {
            result: MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            reason: format!(
                "replan refused: ({:.1}, {:.1}) is outside the area",
                p[0], p[1]
            ),
        })
    }
}

/// MAVProxy's `wp load` of a local-frame file: its `wp_to_mission_item_int` scales x, y by
/// 1e7 whatever the frame (`MAVProxy/modules/lib/mission_item_protocol.py`). Read at
/// MAVLink's 1e4 the point is 1000 times too far: refused, naming the value, the scale
/// assumed, the point at 1e7 and what to send; never flown as either.
#[test]
fn a_local_item_at_mavproxys_scale_is_refused_with_what_to_send() {
    let mut p = MissionProtocol::default();
    let c = current(None);
    p.on_message(0.0, GCS, &count(1), &c, in_square);
    let mavproxy = item(0, MavFrame::MAV_FRAME_LOCAL_NED, -950_000_000, 450_000_000);
    let e = p.on_message(0.1, GCS, &mavproxy, &c, in_square);
    assert_eq!(
        acks(&e),
        vec![MavMissionResult::MAV_MISSION_INVALID_PARAM5_X]
    );
    let w = warns(&e).join(" ");
    assert!(
        w.contains("(-95000.0, 45000.0) is outside the area")
            && w.contains("x -950000000 y 450000000 at MAVProxy's 1e7")
            && w.contains("would be (-95.0, 45.0) m")
            && w.contains("send x -950000 y 450000"),
        "{w}"
    );
    assert!(!e.iter().any(|e| matches!(e, Effect::Destination { .. })));
    // Outside at both scales: the daemon's own reason stands.
    p.on_message(1.0, GCS, &count(1), &c, in_square);
    let far = item(0, MavFrame::MAV_FRAME_LOCAL_NED, 2_000_000_000, 0);
    let e = p.on_message(1.1, GCS, &far, &c, in_square);
    assert!(warns(&e).join(" ").contains("outside the area"), "{e:?}");
    // The same point at MAVLink's scale is taken as sent.
    p.on_message(2.0, GCS, &count(1), &c, in_square);
    let e = p.on_message(2.1, GCS, &local(0, -95.0, 45.0), &c, in_square);
    assert!(e.contains(&Effect::Destination {
        point: [-95.0, 45.0],
        from: GCS
    }));
}

/// ArduPilot's guided-mode item (current = 2, outside an upload), as MAVProxy's `guided`
/// sends it without `guided_use_reposition` (`MAVProxy/modules/mavproxy_mode.py`): one
/// MISSION_ACK and a destination.
#[test]
fn a_guided_item_outside_an_upload_is_a_destination() {
    let site = Site {
        lat_deg: 35.0,
        lon_deg: 136.0,
    };
    let c = current(Some(site));
    let (lat, lon) = site.to_geodetic([-50.0, 20.0]);
    let mut m = item(
        0,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        (lat * 1e7).round() as i32,
        (lon * 1e7).round() as i32,
    );
    if let MavMessage::MISSION_ITEM_INT(i) = &mut m {
        i.current = 2;
        i.target_component = 1;
    }
    let mut p = MissionProtocol::default();
    let e = p.on_message(0.0, GCS, &m, &c, in_square);
    assert_eq!(acks(&e), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
    let Some(Effect::Destination { point, .. }) = e.last() else {
        panic!("{e:?}")
    };
    assert!(
        (point[0] + 50.0).abs() < 0.02 && (point[1] - 20.0).abs() < 0.02,
        "{point:?}"
    );
    assert!(!p.uploading());
    // Any other item outside an upload is still nobody's.
    if let MavMessage::MISSION_ITEM_INT(i) = &mut m {
        i.current = 0;
    }
    assert!(p.on_message(1.0, GCS, &m, &c, in_square).is_empty());
}

fn acks(e: &[Effect]) -> Vec<MavMissionResult> {
    acked(e).into_iter().collect()
}

fn warns(e: &[Effect]) -> Vec<&str> {
    e.iter()
        .filter_map(|e| match e {
            Effect::Warn(w) => Some(w.as_str()),
            _ => None,
        })
        .collect()
}

/// The mission edges (module `edges`): every request answered, a refusal saying why.
#[test]
#[allow(deprecated)]
fn clear_partial_write_set_current_and_all_types_are_answered() {
    use MavMissionType::*;
    let mut p = MissionProtocol::default();
    let c = current(None);
    let clear = |t| {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 191,
            mission_type: t,
        })
    };
    for t in [MAV_MISSION_TYPE_MISSION, MAV_MISSION_TYPE_ALL] {
        let e = p.on_message(0.0, GCS, &clear(t), &c, ok);
        assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_DENIED));
        assert!(e
            .iter()
            .any(|e| matches!(e, Effect::Warn(w) if w.contains("upload a new one"))));
    }
    let e = p.on_message(0.0, GCS, &clear(MAV_MISSION_TYPE_FENCE), &c, ok);
    assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_ACCEPTED));

    let partial = MavMessage::MISSION_WRITE_PARTIAL_LIST(MISSION_WRITE_PARTIAL_LIST_DATA {
        start_index: 0,
        end_index: 0,
        target_system: 1,
        target_component: 191,
        mission_type: MAV_MISSION_TYPE_MISSION,
    });
    let e = p.on_message(0.0, GCS, &partial, &c, ok);
    assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_UNSUPPORTED));

    let set = |seq| {
        MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq,
            target_system: 1,
            target_component: 191,
        })
    };
    let e = p.on_message(0.0, GCS, &set(0), &c, ok);
    assert!(matches!(
        sent(&e)[..],
        [MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: 0,
            total: 1,
            ..
        })]
    ));
    assert_eq!(e.len(), 1);
    let e = p.on_message(0.0, GCS, &set(3), &c, ok);
    assert!(e
        .iter()
        .any(|e| matches!(e, Effect::Warn(w) if w.contains("set current 3 refused"))));

    let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 191,
        mission_type: MAV_MISSION_TYPE_ALL,
    });
    let e = p.on_message(0.0, GCS, &list, &c, ok);
    assert_eq!(acked(&e), Some(MavMissionResult::MAV_MISSION_INVALID));

    // The legacy request gets the legacy item, in m in the local frame.
    let legacy = MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
        seq: 0,
        target_system: 1,
        target_component: 191,
        mission_type: MAV_MISSION_TYPE_MISSION,
    });
    let e = p.on_message(0.0, GCS, &legacy, &c, ok);
    let [MavMessage::MISSION_ITEM(d)] = sent(&e)[..] else {
        panic!("{e:?}");
    };
    assert_eq!(
        (d.frame, d.x, d.y, d.seq),
        (MavFrame::MAV_FRAME_LOCAL_NED, -95.0, -5.0, 0)
    );
}
