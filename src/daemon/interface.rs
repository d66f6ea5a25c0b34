//! PURE: the daemon's MAVLink interface as one table (message, direction, answer): what
//! `docs/mavlink-and-ground-stations.md` shows, kept equal to it by a unit test, and each
//! row with a sample message routed as the row says ([`super::gcs::route`] and
//! [`super::routing::passes`] towards a flight controller that has shown itself as 1/1, also
//! a test).

use super::gcs::Route;
use crate::link::dialect::*;

/// Where a row's sample goes ([`super::gcs::route`]'s answer, by kind).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Goes {
    /// Answered by the daemon, not forwarded.
    Ours,
    /// Answered by the daemon and forwarded to the flight controller.
    Both,
    /// Forwarded to the flight controller unchanged.
    Forward,
    /// Neither (addressed to us, nothing we handle).
    Dropped,
}

/// One row of the interface.
pub struct Row {
    pub message: &'static str,
    pub direction: &'static str,
    pub answer: &'static str,
    /// A ground station's message the row is about, and where it goes (none for the flight
    /// controller's and the daemon's own rows, and for those whose answer depends on the
    /// flight: the unit tests of [`super::gcs`] and [`super::mission_protocol`] have them).
    pub sample: Option<(fn() -> MavMessage, Goes)>,
}

fn list_to(c: u8) -> MavMessage {
    MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: c,
    })
}

fn read_to(c: u8) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: c,
        param_id: "LW_SP_HZ".into(),
    })
}

fn long_to(c: u8, command: MavCmd, p1: f32) -> MavMessage {
    let mut p = [0.0; 7];
    p[0] = p1;
    crate::link::messages::command_long((1, c), command, p)
}

fn ftp_to(c: u8) -> MavMessage {
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: 1,
        target_component: c,
        payload: [0; 251],
    })
}

/// The table, in the order the docs show it.
pub const INTERFACE: [Row; 28] = [
    Row {
        message: "`PARAM_REQUEST_LIST`",
        direction: "station → 191",
        answer: "the 8 `PARAM_VALUE`s",
        sample: Some((|| list_to(191), Goes::Ours)),
    },
    Row {
        message: "`PARAM_REQUEST_LIST`",
        direction: "station → 0",
        answer: "the 8 `PARAM_VALUE`s, and forwarded",
        sample: Some((|| list_to(0), Goes::Both)),
    },
    Row {
        message: "`PARAM_REQUEST_LIST`, `FILE_TRANSFER_PROTOCOL`",
        direction: "station → 1",
        answer: "forwarded; the daemon's 8 `PARAM_VALUE`s too, once per new station",
        sample: Some((|| ftp_to(1), Goes::Forward)),
    },
    Row {
        message: "`PARAM_REQUEST_READ`",
        direction: "station → 191",
        answer: "`PARAM_VALUE` (by index or name; nothing for a name it does not have)",
        sample: Some((|| read_to(191), Goes::Ours)),
    },
    Row {
        message: "`PARAM_REQUEST_READ`",
        direction: "station → 1",
        answer: "forwarded only: the flight controller's (MAVProxy's `param fetch LW_…` with its defaults)",
        sample: Some((|| read_to(1), Goes::Forward)),
    },
    Row {
        message: "`PARAM_SET`",
        direction: "station → 191 (`LW_*` → 0)",
        answer: "`PARAM_VALUE`: the new value, or the old one and a `STATUSTEXT` saying why",
        sample: None,
    },
    Row {
        message: "`FILE_TRANSFER_PROTOCOL` (MAVFTP)",
        direction: "station → 191",
        answer: "a NAK at once: `FileNotFound` (open, list, CRC, remove, rename), `InvalidSession` (read, write), `FileProtected` (create), `UnknownCommand`; terminate and reset: ACK",
        sample: Some((|| ftp_to(191), Goes::Ours)),
    },
    Row {
        message: "`COMMAND_LONG` / `COMMAND_INT` `MAV_CMD_MISSION_START`",
        direction: "station → 191 or 0",
        answer: "`COMMAND_ACK` `ACCEPTED` (`TEMPORARILY_REJECTED` when it cannot start)",
        sample: Some((
            || long_to(0, MavCmd::MAV_CMD_MISSION_START, 0.0),
            Goes::Ours,
        )),
    },
    Row {
        message: "`COMMAND_LONG` / `COMMAND_INT` `MAV_CMD_DO_PAUSE_CONTINUE`",
        direction: "station → 191 or 0",
        answer: "p1 0 holds, 1 resumes: `ACCEPTED` / `TEMPORARILY_REJECTED`; to 191 any other p1: `DENIED` and a `STATUSTEXT`",
        sample: Some((
            || long_to(191, MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, 2.0),
            Goes::Ours,
        )),
    },
    Row {
        message: "`COMMAND_LONG` / `COMMAND_INT` `MAV_CMD_USER_1`",
        direction: "station → 191",
        answer: "the identification flight: `ACCEPTED` (`TEMPORARILY_REJECTED` when it cannot start or another flight flies; `DENIED` and a `STATUSTEXT` when its box does not fit the mission)",
        sample: Some((|| long_to(191, MavCmd::MAV_CMD_USER_1, 0.0), Goes::Ours)),
    },
    Row {
        message: "`COMMAND_LONG` / `COMMAND_INT` `MAV_CMD_DO_REPOSITION`",
        direction: "station → 191 (→ 0, 1 while it flies)",
        answer: "`COMMAND_ACK`; accepted: the new destination",
        sample: Some((
            || long_to(191, MavCmd::MAV_CMD_DO_REPOSITION, 0.0),
            Goes::Ours,
        )),
    },
    Row {
        message: "`COMMAND_LONG` / `COMMAND_INT`, any other command",
        direction: "station → 191",
        answer: "`COMMAND_ACK` `UNSUPPORTED` (ids the dialect does not list too)",
        sample: Some((
            || long_to(191, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0),
            Goes::Ours,
        )),
    },
    Row {
        message: "any command, `PARAM_SET`, mission upload",
        direction: "read-only station → any",
        answer: "`DENIED`, the old value, `MAV_MISSION_DENIED`",
        sample: None,
    },
    Row {
        message: "`MISSION_COUNT`, `MISSION_ITEM_INT`, `MISSION_ITEM`",
        direction: "station → 191 (→ 0, 1 while it flies)",
        answer: "the upload: `MISSION_REQUEST_INT` per item, `MISSION_ACK`; the last waypoint is the new destination",
        sample: None,
    },
    Row {
        message: "`MISSION_REQUEST_LIST`",
        direction: "station → 191 (→ 0, 1 while it flies)",
        answer: "`MISSION_COUNT` 1 (mission), 0 (fence, rally); type `ALL`: `MISSION_ACK` `INVALID`",
        sample: None,
    },
    Row {
        message: "`MISSION_REQUEST_INT` / `MISSION_REQUEST`",
        direction: "station → 191 (→ 0, 1 while it flies)",
        answer: "`MISSION_ITEM_INT` / `MISSION_ITEM` 0: the destination that will be flown",
        sample: None,
    },
    Row {
        message: "`MISSION_CLEAR_ALL`",
        direction: "station → 191",
        answer: "`MISSION_ACK` `DENIED` and a `STATUSTEXT` (mission, all); `ACCEPTED` (fence, rally: empty)",
        sample: None,
    },
    Row {
        message: "`MISSION_WRITE_PARTIAL_LIST`",
        direction: "station → 191",
        answer: "`MISSION_ACK` `UNSUPPORTED` and a `STATUSTEXT`",
        sample: None,
    },
    Row {
        message: "`MISSION_SET_CURRENT`",
        direction: "station → 191",
        answer: "`MISSION_CURRENT` 0 (and a `STATUSTEXT` for another item)",
        sample: None,
    },
    Row {
        message: "`PING`",
        direction: "station → 0/0 or 191",
        answer: "`PING` from 191 to the station (to everyone: forwarded too)",
        sample: None,
    },
    Row {
        message: "`TIMESYNC` (`tc1` 0)",
        direction: "station → 191 or 0/0 (no target)",
        answer: "`TIMESYNC`: `tc1` the daemon's clock (ns), `ts1` echoed (to everyone: forwarded too)",
        sample: None,
    },
    Row {
        message: "any other message addressed to 191",
        direction: "station → 191",
        answer: "nothing, and not forwarded",
        sample: Some((
            || {
                MavMessage::LOG_REQUEST_LIST(LOG_REQUEST_LIST_DATA {
                    start: 0,
                    end: 0xffff,
                    target_system: 1,
                    target_component: 191,
                })
            },
            Goes::Dropped,
        )),
    },
    Row {
        message: "everything else (`SET_POSITION_TARGET_*`, `RC_CHANNELS_OVERRIDE` end a flight as the pilot's)",
        direction: "station → vehicle",
        answer: "forwarded to the flight controller",
        sample: Some((crate::link::messages::gcs_heartbeat, Goes::Forward)),
    },
    Row {
        message: "anything addressed to a component of the vehicle, or to a system, never seen on the flight controller's link",
        direction: "station → 1/C, S",
        answer: "not forwarded (MAVLink: only to known destinations); to 1/0, 0 and without a target: forwarded",
        sample: Some((|| long_to(77, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0), Goes::Dropped)),
    },
    Row {
        message: "a message id the dialect does not know",
        direction: "station ↔ flight controller",
        answer: "forwarded as it came, as a broadcast (from a read-only station: not); never decoded, never the daemon's",
        sample: None,
    },
    Row {
        message: "anything addressed to a system never seen on the ground link",
        direction: "flight controller → stations",
        answer: "not forwarded",
        sample: None,
    },
    Row {
        message: "anything addressed to 1/191 (acks of the daemon's arm and mode requests)",
        direction: "flight controller → 191",
        answer: "the daemon's; not forwarded to the stations",
        sample: None,
    },
    Row {
        message: "`HEARTBEAT` (1 Hz), `STATUSTEXT`, `NAMED_VALUE_FLOAT`",
        direction: "191 → stations",
        answer: "`system_status` `ACTIVE`, `CRITICAL` in failsafe; a long text in 50-byte chunks sharing a non-zero id; to each station in the MAVLink version of its last frame (1: base fields, ids below 256)",
        sample: None,
    },
];

/// Where [`super::gcs::route`] sends `msg` (for system 1), by kind, and then MAVLink's
/// routing towards a flight controller's link that has shown 1/1 ([`super::routing`]).
pub fn goes(msg: &MavMessage) -> Goes {
    let mut fc = super::routing::Seen::default();
    fc.saw(1, 1);
    let onward = super::routing::passes(super::routing::target_of(msg), 1, &fc);
    match super::gcs::route(msg, 1) {
        Route::Ours(_) => Goes::Ours,
        Route::Both(_) if onward => Goes::Both,
        Route::Both(_) => Goes::Ours,
        Route::Forward if onward => Goes::Forward,
        Route::Forward | Route::Dropped => Goes::Dropped,
    }
}

/// A row as the docs' table shows it.
pub fn markdown(r: &Row) -> String {
    format!("| {} | {} | {} |", r.message, r.direction, r.answer)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_sample_goes_where_its_row_says() {
        for r in &INTERFACE {
            if let Some((sample, want)) = r.sample {
                assert_eq!(goes(&sample()), want, "{}", markdown(r));
            }
        }
    }

    /// The interface table of docs/mavlink-and-ground-stations.md is [`INTERFACE`], row for
    /// row and in order.
    #[test]
    fn docs_table_is_the_interface() {
        const DOC: &str = "docs/mavlink-and-ground-stations.md";
        let doc =
            std::fs::read_to_string(format!("{}/{DOC}", env!("CARGO_MANIFEST_DIR"))).expect(DOC);
        let mut at = 0;
        for r in &INTERFACE {
            let row = markdown(r);
            let Some(i) = doc[at..].find(&row) else {
                panic!("{DOC} lacks (or misorders) the row\n{row}");
            };
            at += i + row.len();
        }
    }
}
