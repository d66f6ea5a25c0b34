//! PURE: the mission protocol's requests beyond upload and download, as the daemon answers
//! them (<https://mavlink.io/en/services/mission.html>): every one gets an answer, a refusal
//! with its reason in a `STATUSTEXT` where the daemon cannot do what is asked.
//!
//! - `MISSION_CLEAR_ALL`: the daemon always flies to one destination (there is nothing to
//!   clear it to), so a clear of the mission (or of all types, `MAV_MISSION_TYPE_ALL`) is
//!   refused `MAV_MISSION_DENIED` saying what to do instead; its fence and rally lists are
//!   empty already, so clearing one of those is `MAV_MISSION_ACCEPTED`.
//! - `MISSION_WRITE_PARTIAL_LIST`: a one-item mission has no part to rewrite:
//!   `MAV_MISSION_UNSUPPORTED`, upload the whole mission.
//! - `MISSION_SET_CURRENT`: item 0 is the only item and always current; the answer is
//!   `MISSION_CURRENT` (seq 0, as the protocol answers), with a `STATUSTEXT` when another
//!   item was asked for.
//! - `MISSION_REQUEST_LIST` of `MAV_MISSION_TYPE_ALL`: MAVLink defines that type for
//!   `MISSION_CLEAR_ALL` only, so a download of it is refused `MAV_MISSION_INVALID`; the
//!   mission is one item, fence and rally lists none.
//! - the legacy `MISSION_REQUEST` is answered with the legacy float `MISSION_ITEM` (as
//!   ArduPilot and PX4 answer it), `MISSION_REQUEST_INT` with `MISSION_ITEM_INT`.

#![allow(deprecated)] // MISSION_ITEM, MISSION_SET_CURRENT: stations still send them

use super::messages::{ack, is_global, Effect, Peer};
use crate::link::dialect::*;
use MavMissionType::{MAV_MISSION_TYPE_ALL as ALL, MAV_MISSION_TYPE_MISSION as MISSION};

/// A `MISSION_ACK` of `result` for the list `kind` to `to`.
fn ack_of(to: Peer, kind: MavMissionType, result: MavMissionResult) -> MavMessage {
    let mut a = ack(to, result);
    if let MavMessage::MISSION_ACK(d) = &mut a {
        d.mission_type = kind;
    }
    a
}

/// `MISSION_CLEAR_ALL` from `from` (module doc).
pub fn clear_all(from: Peer, c: &MISSION_CLEAR_ALL_DATA) -> Vec<Effect> {
    if c.mission_type == MISSION || c.mission_type == ALL {
        return vec![
            Effect::Send(ack_of(
                from,
                c.mission_type,
                MavMissionResult::MAV_MISSION_DENIED,
            )),
            Effect::Warn(
                "mission clear refused: leeway always flies to one destination; upload a new \
                 one, or hold with DO_PAUSE_CONTINUE 0"
                    .into(),
            ),
        ];
    }
    vec![Effect::Send(ack_of(
        from,
        c.mission_type,
        MavMissionResult::MAV_MISSION_ACCEPTED,
    ))]
}

/// `MISSION_WRITE_PARTIAL_LIST` from `from` (module doc).
pub fn write_partial(from: Peer, w: &MISSION_WRITE_PARTIAL_LIST_DATA) -> Vec<Effect> {
    vec![
        Effect::Send(ack_of(
            from,
            w.mission_type,
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
        )),
        Effect::Warn(format!(
            "partial mission write {}..{} refused: upload the whole mission (MISSION_COUNT)",
            w.start_index, w.end_index
        )),
    ]
}

/// `MISSION_CURRENT` of the one-item mission: item 0 of 1, active.
pub fn current() -> MavMessage {
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: 0,
        total: 1,
        mission_state: MissionState::MISSION_STATE_ACTIVE,
        ..Default::default()
    })
}

/// `MISSION_SET_CURRENT` (module doc).
pub fn set_current(s: &MISSION_SET_CURRENT_DATA) -> Vec<Effect> {
    let mut e = vec![Effect::Send(current())];
    if s.seq != 0 {
        e.push(Effect::Warn(format!(
            "mission set current {} refused: the destination is item 0, the only one",
            s.seq
        )));
    }
    e
}

/// `MISSION_REQUEST_LIST` from `from` (module doc).
pub fn request_list(from: Peer, r: &MISSION_REQUEST_LIST_DATA) -> Vec<Effect> {
    if r.mission_type == ALL {
        return vec![Effect::Send(ack_of(
            from,
            ALL,
            MavMissionResult::MAV_MISSION_INVALID,
        ))];
    }
    vec![Effect::Send(MavMessage::MISSION_COUNT(
        MISSION_COUNT_DATA {
            count: u16::from(r.mission_type == MISSION),
            target_system: from.0,
            target_component: from.1,
            mission_type: r.mission_type,
            opaque_id: 0,
        },
    ))]
}

/// The legacy float form of a downloaded `MISSION_ITEM_INT`: x, y in degrees in a global
/// frame (·10⁻⁷), in m in a local one (·10⁻⁴), and the frame without its `_INT`.
pub fn legacy_item(item: &MISSION_ITEM_INT_DATA) -> MavMessage {
    let scale = if is_global(item.frame) { 1e-7 } else { 1e-4 };
    MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
        param1: item.param1,
        param2: item.param2,
        param3: item.param3,
        param4: item.param4,
        x: (f64::from(item.x) * scale) as f32,
        y: (f64::from(item.y) * scale) as f32,
        z: item.z,
        seq: item.seq,
        command: item.command,
        target_system: item.target_system,
        target_component: item.target_component,
        frame: item.frame,
        current: item.current,
        autocontinue: item.autocontinue,
        mission_type: item.mission_type,
    })
}
