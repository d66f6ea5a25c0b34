//! PURE: the mission protocol's words, shared by the upload and download
//! (`mission_protocol`) and the other requests ([`edges`](super::edges)): a station, what the
//! protocol wants done, the `MISSION_ACK` and `MISSION_REQUEST_INT` it sends, and which
//! frames carry latitude and longitude. Their own file so that neither half reaches into
//! the other for them.

use crate::link::dialect::*;

/// A station: `(system, component)`.
pub type Peer = (u8, u8);

/// What the protocol wants done.
// A few per message from a station; boxing the message buys nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Send this to the ground stations.
    Send(MavMessage),
    /// An upload passed the check and was accepted: replan to this point (local, m).
    Destination { point: [f64; 2], from: Peer },
    /// Tell the operator (a `STATUSTEXT`).
    Warn(String),
}

/// Whether a frame is one of the global (latitude, longitude) frames we read.
pub fn is_global(f: MavFrame) -> bool {
    use MavFrame::*;
    matches!(
        f,
        MAV_FRAME_GLOBAL
            | MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MAV_FRAME_GLOBAL_INT
            | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | MAV_FRAME_GLOBAL_TERRAIN_ALT
            | MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
    )
}

/// `MISSION_ACK` of a mission (type `MISSION`) to `to`.
pub fn ack(to: Peer, result: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.0,
        target_component: to.1,
        mavtype: result,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    })
}

/// `MISSION_REQUEST_INT` for item `seq` of a mission.
pub fn request(to: Peer, seq: u16) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: to.0,
        target_component: to.1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}
