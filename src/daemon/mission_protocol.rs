//! PURE: the MAVLink mission protocol on the daemon's side (the receiving "drone" side of
//! <https://mavlink.io/en/services/mission.html>), for one thing: a new destination.
//!
//! Upload (a ground station sends a mission):
//! ```text
//! GCS MISSION_COUNT(n)  →  daemon MISSION_REQUEST_INT(0)  →  GCS MISSION_ITEM_INT(0)  →  …
//!   → daemon MISSION_REQUEST_INT(n-1) → GCS MISSION_ITEM_INT(n-1) → daemon MISSION_ACK
//! ```
//! The destination is the LAST `MAV_CMD_NAV_WAYPOINT` of the upload (QGroundControl and
//! MAVProxy's `wp` put a home item first for ArduPilot; a one-item mission is just the
//! point). Up to [`MAX_ITEMS`] items; an item of another command is refused
//! `MAV_MISSION_UNSUPPORTED`, a frame we cannot place `MAV_MISSION_UNSUPPORTED_FRAME`, a
//! point the plan cannot fly to (the daemon's check: outside, in an obstacle, a replan
//! already running) `MAV_MISSION_INVALID_PARAM5_X` / `MAV_MISSION_DENIED` with the reason
//! for a `STATUSTEXT`. The altitude is not used: the plan flies at its cruise height above
//! the terrain. Frames: the global frames (`GLOBAL`, `GLOBAL_RELATIVE_ALT`,
//! `GLOBAL_TERRAIN_ALT` and their `_INT` forms: latitude, longitude in degrees·10⁷), placed
//! through the mission's `[site]` (refused without one), and `MAV_FRAME_LOCAL_NED` (x north,
//! y east in m·10⁴). The legacy float `MISSION_ITEM` is read the same way.
//!
//! **Whose local frame.** MAVLink's `MAV_FRAME_LOCAL_NED` is the vehicle's local frame: a
//! ground station that draws the vehicle from its `LOCAL_POSITION_NED` and sends a point in
//! that frame means a point about the flight controller's EKF origin, and so the daemon takes
//! it ([`Current::fc_frame`], [`crate::pilot::frames::FrameMap::to_mission`]):
//! - a mission without a `[site]`: the FC's local frame IS the mission's (as it always was);
//! - a mission with a site: the point goes from the FC's local frame through its EKF origin
//!   (ArduPilot's flat-earth arithmetic) and the site's tangent plane into the mission's
//!   frame, the same way as the vehicle's own position; while the FC's frame does not check
//!   out (origin unknown, global and local positions disagreeing) a local point is refused
//!   (`MAV_MISSION_UNSUPPORTED_FRAME`, "FC frame unknown: send lat/lon"), never guessed.
//!
//! The same holds for `MAV_CMD_DO_REPOSITION` in a `COMMAND_INT` of `MAV_FRAME_LOCAL_NED`.
//!
//! **Local items at 10⁷.** MAVProxy and QGroundControl scale a `MISSION_ITEM_INT`'s x, y by
//! 10⁷ in every frame ([`MAVPROXY_LOCAL_SCALE`]): a local item that is no destination at
//! MAVLink's 10⁴ but would be one at 10⁷ is refused with both readings and what to send
//! ([`scale_mixup`]), never flown as either.
//!
//! **Guided items.** ArduPilot's guided-mode item (`current` = 2, outside an upload: MAVProxy's
//! `guided` without `guided_use_reposition`, QGroundControl's fallback) is a destination,
//! answered with one `MISSION_ACK`.
//!
//! Timeouts and retries as QGroundControl and ArduPilot expect of a vehicle: an item that
//! does not come within [`ITEM_TIMEOUT_S`] is asked for again, at most [`MAX_RETRIES`]
//! times, then the upload is cancelled (`MISSION_ACK MAV_MISSION_OPERATION_CANCELLED`). A
//! repeated item (the station retrying) is answered by asking for the one we need; a new
//! `MISSION_COUNT` from the same station restarts; one from another station while an upload
//! runs is refused `MAV_MISSION_DENIED`. Only the upload's own station's items count.
//!
//! Download (`MISSION_REQUEST_LIST`): `MISSION_COUNT(1)`, then `MISSION_ITEM_INT(0)` on a
//! `MISSION_REQUEST_INT(0)` (the legacy `MISSION_REQUEST`: a legacy `MISSION_ITEM`): the current destination. With a
//! site it is `MAV_FRAME_GLOBAL_TERRAIN_ALT` (latitude, longitude; z the cruise height above
//! the terrain, which is what the plan flies), so it does not depend on the FC's origin;
//! without one `MAV_FRAME_LOCAL_NED`, the mission's frame and the FC's alike (z the cruise
//! height above ground, as the upload's z is not read). Fence and rally lists are empty
//! (count 0). Clearing, partial writes, setting the current item and a download of all
//! types: [`edges`].

// Ground stations still send the legacy float `MISSION_ITEM` / `MISSION_REQUEST` and the
// `_INT` frames that MAVLink has deprecated; the protocol reads them all.
#![allow(deprecated)]

use crate::link::dialect::*;
use crate::mission::Site;
use crate::pilot::frames::FrameMap;
pub use messages::{ack, is_global, request, Effect, Peer};

/// How long the daemon waits for an item before asking again, s.
pub const ITEM_TIMEOUT_S: f64 = 1.0;
/// How many times an item is asked for again before the upload is cancelled.
pub const MAX_RETRIES: u32 = 5;
/// The most items an upload may have.
pub const MAX_ITEMS: u16 = 16;

/// What the daemon knows of the plan, for the protocol.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Current {
    /// The destination flown to now, local `[x, y]` m.
    pub destination: [f64; 2],
    pub site: Option<Site>,
    /// The cruise height above ground, m (the `z` of a downloaded item).
    pub cruise_agl: f64,
    /// The flight controller's local frame against the mission's, when it checks out
    /// (`MAV_FRAME_LOCAL_NED` points are in it); `None` on a mission with a site whose FC
    /// frame does not check out yet (a mission without a site needs none: the frames are one).
    pub fc_frame: Option<FrameMap>,
}

/// Why the daemon's check refused a point.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    pub result: MavMissionResult,
    pub reason: String,
}

#[derive(Debug, Clone, PartialEq)]
struct Upload {
    peer: Peer,
    count: u16,
    /// The item we wait for.
    next: u16,
    /// The last NAV_WAYPOINT so far, local.
    point: Option<[f64; 2]>,
    /// That waypoint as sent, when it was a local `MISSION_ITEM_INT` (for the scale check).
    sent: Option<Item>,
    asked_s: f64,
    retries: u32,
}

/// The protocol's state: at most one upload in progress.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MissionProtocol {
    upload: Option<Upload>,
}

/// A mission item, from `MISSION_ITEM_INT` or the legacy float `MISSION_ITEM`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Item {
    pub seq: u16,
    pub command: MavCmd,
    pub frame: MavFrame,
    /// Local m, or latitude in degrees.
    pub x: f64,
    /// Local m, or longitude in degrees.
    pub y: f64,
    pub mission_type: MavMissionType,
    /// 2: ArduPilot's guided-mode item, sent outside an upload ([`MissionProtocol`]).
    pub current: u8,
    /// A `MISSION_ITEM_INT` in a local frame read at 10⁻⁷ instead of MAVLink's 10⁻⁴: where
    /// MAVProxy and QGroundControl mean it ([`MAVPROXY_LOCAL_SCALE`]).
    pub at_1e7: Option<[f64; 2]>,
    /// The integers as sent (a `MISSION_ITEM_INT`'s x, y), for the operator's word.
    pub raw: Option<[i32; 2]>,
}

/// How MAVProxy and QGroundControl encode a `MISSION_ITEM_INT`'s x, y in EVERY frame:
/// value · 10⁷ (MAVProxy `wp_to_mission_item_int` in `MAVProxy/modules/lib/
/// mission_item_protocol.py`: `int(wp.x*1.0e7)` for any command with a location;
/// QGroundControl `PlanManager::_handleMissionRequest` in `src/MissionManager/
/// PlanManager.cc`: `param5 * 1e7` unless the frame is `MAV_FRAME_MISSION`). MAVLink's
/// local frames say m · 10⁴, so such a local point reads 1000 times too far out.
pub const MAVPROXY_LOCAL_SCALE: f64 = 1e-7;

impl Item {
    pub fn from_int(m: &MISSION_ITEM_INT_DATA) -> Item {
        let global = is_global(m.frame);
        let s = if global { 1e-7 } else { 1e-4 };
        Item {
            seq: m.seq,
            command: m.command,
            frame: m.frame,
            x: f64::from(m.x) * s,
            y: f64::from(m.y) * s,
            mission_type: m.mission_type,
            current: m.current,
            at_1e7: (!global).then(|| {
                [
                    f64::from(m.x) * MAVPROXY_LOCAL_SCALE,
                    f64::from(m.y) * MAVPROXY_LOCAL_SCALE,
                ]
            }),
            raw: Some([m.x, m.y]),
        }
    }

    pub fn from_float(m: &MISSION_ITEM_DATA) -> Item {
        Item {
            seq: m.seq,
            command: m.command,
            frame: m.frame,
            x: f64::from(m.x),
            y: f64::from(m.y),
            mission_type: m.mission_type,
            current: m.current,
            at_1e7: None,
            raw: None,
        }
    }
}

/// Why a `MAV_FRAME_LOCAL_NED` point is refused on a mission with a site whose flight
/// controller frame does not check out.
pub const LOCAL_UNCHECKED: &str = "FC frame unknown: send lat/lon";

/// PURE: a point in `frame` (`x`, `y` in metres or degrees, as [`Item`] holds them) as the
/// mission's local `[x, y]`; the reason when it cannot be placed. A `MAV_FRAME_LOCAL_NED`
/// point is in the flight controller's local frame (module doc): through `fc_frame` on a
/// mission with a `site`.
pub fn to_local(
    frame: MavFrame,
    x: f64,
    y: f64,
    site: Option<&Site>,
    fc_frame: Option<&FrameMap>,
) -> Result<[f64; 2], String> {
    if frame == MavFrame::MAV_FRAME_LOCAL_NED {
        return match (fc_frame, site) {
            (Some(m), _) => {
                let [mx, my, _] = m.to_mission([x, y, 0.0]);
                Ok([mx, my])
            }
            (None, None) => Ok([x, y]),
            (None, Some(_)) => Err(LOCAL_UNCHECKED.into()),
        };
    }
    if !is_global(frame) {
        return Err(format!(
            "frame {frame:?} unsupported: use MAV_FRAME_LOCAL_NED or a global frame"
        ));
    }
    let Some(site) = site else {
        return Err("the mission has no [site]: send MAV_FRAME_LOCAL_NED".into());
    };
    if !(x.is_finite() && y.is_finite() && x.abs() <= 90.0 && y.abs() <= 180.0) {
        return Err(format!("({x}, {y}) is not a latitude, longitude"));
    }
    Ok(site.to_local(x, y))
}

impl MissionProtocol {
    /// Whether an upload is in progress.
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }

    /// One message from the ground station `from` (its header's system, component), at
    /// companion time `now_s`. `check` is the daemon's verdict on a finished upload's point
    /// (validation, and whether it can replan now). Messages that are not the mission
    /// protocol's give nothing.
    pub fn on_message(
        &mut self,
        now_s: f64,
        from: Peer,
        msg: &MavMessage,
        current: &Current,
        check: impl Fn([f64; 2]) -> Result<(), Refusal>,
    ) -> Vec<Effect> {
        match msg {
            MavMessage::MISSION_COUNT(c) => self.on_count(now_s, from, c),
            MavMessage::MISSION_ITEM_INT(m) => {
                self.on_item(now_s, from, Item::from_int(m), current, check)
            }
            MavMessage::MISSION_ITEM(m) => {
                self.on_item(now_s, from, Item::from_float(m), current, check)
            }
            MavMessage::MISSION_REQUEST_LIST(r) => edges::request_list(from, r),
            MavMessage::MISSION_REQUEST_INT(r) => {
                download_item(from, r.seq, r.mission_type, current)
            }
            MavMessage::MISSION_REQUEST(r) => {
                let mut e = download_item(from, r.seq, r.mission_type, current);
                for effect in &mut e {
                    if let Effect::Send(MavMessage::MISSION_ITEM_INT(item)) = effect {
                        *effect = Effect::Send(edges::legacy_item(item));
                    }
                }
                e
            }
            MavMessage::MISSION_CLEAR_ALL(c) => edges::clear_all(from, c),
            MavMessage::MISSION_WRITE_PARTIAL_LIST(w) => edges::write_partial(from, w),
            MavMessage::MISSION_SET_CURRENT(s) => edges::set_current(s),
            // The station's ack of our download: nothing to do.
            MavMessage::MISSION_ACK(_) => vec![],
            _ => vec![],
        }
    }

    /// The companion clock moved on: ask again for an overdue item, or cancel.
    pub fn tick(&mut self, now_s: f64) -> Vec<Effect> {
        let Some(u) = &mut self.upload else {
            return vec![];
        };
        if now_s - u.asked_s < ITEM_TIMEOUT_S {
            return vec![];
        }
        if u.retries >= MAX_RETRIES {
            let peer = u.peer;
            self.upload = None;
            return vec![
                Effect::Send(ack(peer, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)),
                Effect::Warn(format!(
                    "mission upload from {}/{} timed out",
                    peer.0, peer.1
                )),
            ];
        }
        u.retries += 1;
        u.asked_s = now_s;
        vec![Effect::Send(request(u.peer, u.next))]
    }

    fn on_count(&mut self, now_s: f64, from: Peer, c: &MISSION_COUNT_DATA) -> Vec<Effect> {
        if c.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            return refuse(
                from,
                c.mission_type,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                "leeway takes missions only, no fence or rally".into(),
            );
        }
        if let Some(u) = &self.upload {
            if u.peer != from {
                return refuse(
                    from,
                    c.mission_type,
                    MavMissionResult::MAV_MISSION_DENIED,
                    format!("mission upload from {}/{} in progress", u.peer.0, u.peer.1),
                );
            }
        }
        if c.count == 0 {
            self.upload = None;
            return refuse(
                from,
                c.mission_type,
                MavMissionResult::MAV_MISSION_DENIED,
                "an empty mission: leeway keeps its destination".into(),
            );
        }
        if c.count > MAX_ITEMS {
            self.upload = None;
            return refuse(
                from,
                c.mission_type,
                MavMissionResult::MAV_MISSION_NO_SPACE,
                format!("mission of {} items: at most {MAX_ITEMS}", c.count),
            );
        }
        self.upload = Some(Upload {
            peer: from,
            count: c.count,
            next: 0,
            point: None,
            sent: None,
            asked_s: now_s,
            retries: 0,
        });
        vec![Effect::Send(request(from, 0))]
    }

    fn on_item(
        &mut self,
        now_s: f64,
        from: Peer,
        item: Item,
        current: &Current,
        check: impl Fn([f64; 2]) -> Result<(), Refusal>,
    ) -> Vec<Effect> {
        if self.upload.is_none() && item.current == 2 {
            return guided_item(from, item, current, check);
        }
        let Some(u) = &mut self.upload else {
            return vec![];
        };
        if u.peer != from || item.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
            return vec![];
        }
        if item.seq != u.next {
            // A repeat (the station retrying) or one ahead of its turn: ask for ours.
            u.asked_s = now_s;
            return vec![Effect::Send(request(from, u.next))];
        }
        if item.command != MavCmd::MAV_CMD_NAV_WAYPOINT {
            self.upload = None;
            return refuse(
                from,
                item.mission_type,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                format!(
                    "mission item {}: {} unsupported",
                    item.seq,
                    format!("{:?}", item.command).trim_start_matches("MAV_CMD_")
                ),
            );
        }
        match to_local(
            item.frame,
            item.x,
            item.y,
            current.site.as_ref(),
            current.fc_frame.as_ref(),
        ) {
            Ok(p) => {
                u.point = Some(p);
                u.sent = item.at_1e7.is_some().then_some(item);
            }
            Err(reason) => {
                self.upload = None;
                return refuse(
                    from,
                    item.mission_type,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                    format!("mission item {}: {reason}", item.seq),
                );
            }
        }
        u.next += 1;
        u.asked_s = now_s;
        u.retries = 0;
        if u.next < u.count {
            return vec![Effect::Send(request(from, u.next))];
        }
        let point = u.point.expect("every item so far was a waypoint");
        let sent = u.sent;
        self.upload = None;
        match check(point) {
            Ok(()) => vec![
                Effect::Send(ack(from, MavMissionResult::MAV_MISSION_ACCEPTED)),
                Effect::Destination { point, from },
            ],
            Err(r) => {
                let reason = sent
                    .and_then(|i| scale_mixup(&i, current, &check, &r.reason))
                    .unwrap_or(r.reason);
                refuse(from, item.mission_type, r.result, reason)
            }
        }
    }
}

/// PURE: the reason for refusing a local `MISSION_ITEM_INT` that is no destination at
/// MAVLink's m · 10⁴ (`refused`, the daemon's own reason, which names the point read so) but
/// would be one at the 10⁷ that MAVProxy and QGroundControl send ([`MAVPROXY_LOCAL_SCALE`]):
/// the values as sent, what they would be at the other scale, and what to send for that. Never taken as that other point: a MAVLink-conformant
/// sender meaning a point 1000 times further out is as likely, and both are one integer.
pub fn scale_mixup(
    item: &Item,
    current: &Current,
    check: &impl Fn([f64; 2]) -> Result<(), Refusal>,
    refused: &str,
) -> Option<String> {
    let ([rx, ry], at) = (item.raw?, item.at_1e7?);
    let p = to_local(
        item.frame,
        at[0],
        at[1],
        current.site.as_ref(),
        current.fc_frame.as_ref(),
    )
    .ok()?;
    check(p).ok()?;
    Some(format!(
        "mission item {}: {refused}; local x {rx} y {ry} at MAVProxy's 1e7 (not MAVLink's \
         m*1e4) would be ({:.1}, {:.1}) m: for that send x {} y {}, or lat/lon",
        item.seq,
        at[0],
        at[1],
        (at[0] * 1e4).round() as i64,
        (at[1] * 1e4).round() as i64,
    ))
}

/// ArduPilot's guided-mode item (`current` = 2, outside an upload: MAVProxy's `guided`
/// without `guided_use_reposition`, `MAVProxy/modules/mavproxy_mode.py`; QGroundControl's
/// fallback `writeArduPilotGuidedMissionItem`): a destination, answered with one
/// `MISSION_ACK` as ArduPilot answers it.
fn guided_item(
    from: Peer,
    item: Item,
    current: &Current,
    check: impl Fn([f64; 2]) -> Result<(), Refusal>,
) -> Vec<Effect> {
    if item.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
        return vec![];
    }
    if item.command != MavCmd::MAV_CMD_NAV_WAYPOINT {
        return refuse(
            from,
            item.mission_type,
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            format!(
                "guided item: {} unsupported",
                format!("{:?}", item.command).trim_start_matches("MAV_CMD_")
            ),
        );
    }
    let point = match to_local(
        item.frame,
        item.x,
        item.y,
        current.site.as_ref(),
        current.fc_frame.as_ref(),
    ) {
        Ok(p) => p,
        Err(reason) => {
            return refuse(
                from,
                item.mission_type,
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                format!("guided item: {reason}"),
            )
        }
    };
    match check(point) {
        Ok(()) => vec![
            Effect::Send(ack(from, MavMissionResult::MAV_MISSION_ACCEPTED)),
            Effect::Destination { point, from },
        ],
        Err(r) => {
            let reason = scale_mixup(&item, current, &check, &r.reason).unwrap_or(r.reason);
            refuse(from, item.mission_type, r.result, reason)
        }
    }
}

fn refuse(
    to: Peer,
    mission_type: MavMissionType,
    result: MavMissionResult,
    reason: String,
) -> Vec<Effect> {
    let mut a = ack(to, result);
    if let MavMessage::MISSION_ACK(d) = &mut a {
        d.mission_type = mission_type;
    }
    vec![Effect::Send(a), Effect::Warn(reason)]
}

/// The one downloaded item: the current destination.
fn download_item(from: Peer, seq: u16, kind: MavMissionType, current: &Current) -> Vec<Effect> {
    if seq != 0 || kind != MavMissionType::MAV_MISSION_TYPE_MISSION {
        let mut a = ack(from, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
        if let MavMessage::MISSION_ACK(d) = &mut a {
            d.mission_type = kind;
        }
        return vec![Effect::Send(a)];
    }
    vec![Effect::Send(destination_item(from, current))]
}

/// `MISSION_ITEM_INT` 0 of the current destination (global, above the terrain, when the
/// mission has a site; module doc).
pub fn destination_item(to: Peer, current: &Current) -> MavMessage {
    let [x, y] = current.destination;
    let (frame, x, y) = match current.site {
        Some(s) => {
            let (lat, lon) = s.to_geodetic([x, y]);
            (
                MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT,
                (lat * 1e7).round() as i32,
                (lon * 1e7).round() as i32,
            )
        }
        None => (
            MavFrame::MAV_FRAME_LOCAL_NED,
            (x * 1e4).round() as i32,
            (y * 1e4).round() as i32,
        ),
    };
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: f32::NAN,
        x,
        y,
        z: current.cruise_agl as f32,
        seq: 0,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: to.0,
        target_component: to.1,
        frame,
        current: 1,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

/// PURE: the destination of a `MAV_CMD_DO_REPOSITION`: `COMMAND_LONG` params 5, 6 are a
/// latitude and longitude in degrees (global, needs a site); `COMMAND_INT` x, y are in its
/// frame (global ·10⁷, or `MAV_FRAME_LOCAL_NED` m·10⁴ in the FC's local frame, `fc_frame`).
pub fn reposition_point(
    msg: &MavMessage,
    site: Option<&Site>,
    fc_frame: Option<&FrameMap>,
) -> Option<Result<[f64; 2], String>> {
    match msg {
        MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_REPOSITION => {
            Some(to_local(
                MavFrame::MAV_FRAME_GLOBAL,
                f64::from(c.param5),
                f64::from(c.param6),
                site,
                fc_frame,
            ))
        }
        MavMessage::COMMAND_INT(c) if c.command == MavCmd::MAV_CMD_DO_REPOSITION => {
            let s = if is_global(c.frame) { 1e-7 } else { 1e-4 };
            Some(to_local(
                c.frame,
                f64::from(c.x) * s,
                f64::from(c.y) * s,
                site,
                fc_frame,
            ))
        }
        _ => None,
    }
}

mod edges;
mod messages;

#[cfg(test)]
mod tests;
