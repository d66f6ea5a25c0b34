//! PURE: the ground-station side of the daemon: which frames from a ground station are for us
//! (component 191) and which go on to the flight controller, and the messages we publish
//! (decisions as `NAMED_VALUE_FLOAT`, `COMMAND_ACK`, `PARAM_VALUE`).
//!
//! Commands (`COMMAND_LONG` and `COMMAND_INT` alike): `MAV_CMD_MISSION_START` starts,
//! `MAV_CMD_DO_PAUSE_CONTINUE` param1 = 0 holds (abort) and param1 = 1 resumes (any other
//! param1 to us is `MAV_RESULT_DENIED`); every other command addressed to component 191 is
//! answered `MAV_RESULT_UNSUPPORTED`, ids the dialect does not list too
//! ([`raw_command_for_us`]). A command to component 0 (broadcast) is ours if it is one of
//! those two, else it goes on to the flight controller, as does everything addressed to
//! another component. What is addressed to us and not handled is not re-sent to the flight
//! controller; MAVFTP, `PING` and `TIMESYNC` to us are answered (the whole table:
//! [`super::interface`]).
//!
//! Destinations addressed to the vehicle ([`vehicle_destination`]): ground stations address
//! their mission upload, download and "go to" to the flight controller, not to us —
//! QGroundControl to `MAV_COMP_ID_AUTOPILOT1` (1; `src/MissionManager/PlanManager.cc`,
//! `src/FirmwarePlugin/APM/APMFirmwarePlugin.cc`), MAVProxy to its `target_component`, 0
//! until the autopilot's heartbeat sets it to that heartbeat's component
//! (`MAVProxy/modules/lib/mission_item_protocol.py`, `MAVProxy/modules/mavproxy_link.py`).
//! The mission protocol of mission type `MISSION` and `MAV_CMD_DO_REPOSITION` addressed to
//! component 0 or 1 of our system are routed [`Request::Vehicle`]: the control loop answers
//! them as ours while the daemon flies (the operator's new destination) and forwards them
//! unchanged otherwise (the pilot's vehicle, or the flight controller's own mission in AUTO).
//! Fence and rally lists are always the flight controller's.
//!
//! Other hands ([`takeover`]): a ground station's own `SET_POSITION_TARGET_LOCAL_NED` /
//! `SET_POSITION_TARGET_GLOBAL_INT`, or an `RC_CHANNELS_OVERRIDE` with a live channel, for our
//! system is still forwarded to the flight controller, and while the daemon flies it ends the
//! flight as a pilot override: a person at the sticks (or another planner) wins.
//!
//! Who may change things ([`may_change`]): with `gcs_allow` in the config, only the peers it
//! names (addresses, `IP` or `IP:PORT`, and MAVLink system ids, `sysid:N`) may command or
//! set parameters; every other peer is read-only: its commands (ours or the flight
//! controller's) are answered `MAV_RESULT_DENIED`, its `PARAM_SET`s refused (the current
//! value echoed), and of the rest only requests that read ([`is_read_only`]) reach the flight
//! controller. Without `gcs_allow` every peer may (the open link the daemon warns about when
//! it is also unsigned). A system id is what the frame claims: only with signing is it
//! more than a label; an address is what the socket reports.

use super::params::{Tunables, NAMES};
use crate::link::dialect::*;
use crate::link::MavHeader;
use crate::pilot::decision::Outcome;
use crate::pilot::guidance::{Command, DecisionRecord};
use crate::pilot::phase::{Phase, Takeover};

/// Our component id (`MAV_COMP_ID_ONBOARD_COMPUTER`).
pub const COMPONENT_ID: u8 = 191;
/// `MAV_COMP_ID_AUTOPILOT1`: the flight controller, as ground stations address it.
pub const AUTOPILOT_COMPONENT: u8 = 1;

/// What a ground-station message asks of us.
// `PING` is deprecated in favour of `TIMESYNC`; MAVProxy's `ping` and others still send it.
#[allow(deprecated)]
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// A command we act on.
    Command(Command, MavCmd),
    /// A command for us that we do not support.
    Unsupported(MavCmd),
    /// A command for us whose id the dialect does not list (a `COMMAND_LONG` or `COMMAND_INT`
    /// frame the parser could not decode): `MAV_RESULT_UNSUPPORTED` as a raw ack.
    UnknownCommand(u16),
    /// A command we support with a parameter out of its range (`DO_PAUSE_CONTINUE` p1 other
    /// than 0 or 1): `MAV_RESULT_DENIED`, as MAVLink defines it ("supported but has invalid
    /// parameters").
    Invalid(MavCmd),
    /// A MAVFTP request for us: the daemon has no file system, so every request is answered
    /// with a NAK at once ([`super::ftp`]) and the tool falls back to the parameter protocol.
    Ftp(FILE_TRANSFER_PROTOCOL_DATA),
    /// A `PING` request for us (or for everyone): answered with our own `PING`.
    Ping(PING_DATA),
    /// A `TIMESYNC` request (`tc1 = 0`) addressed to us: answered with our clock.
    Timesync(TIMESYNC_DATA),
    /// A command (ours or the flight controller's) from a read-only peer: `MAV_RESULT_DENIED`.
    Denied(MavCmd),
    ParamList,
    /// `PARAM_REQUEST_READ` by index (`>= 0`) or by name.
    ParamRead(Result<usize, String>),
    ParamSet(String, f32),
    /// A `PARAM_SET` (ours or the flight controller's) from a read-only peer: refused.
    ParamSetDenied(String),
    /// A mission-protocol message for us ([`super::mission_protocol`]).
    Mission(MavMessage),
    /// A mission upload (`MISSION_COUNT`, an item) for us from a read-only peer:
    /// `MAV_MISSION_DENIED`.
    MissionDenied,
    /// `MAV_CMD_DO_REPOSITION` for us (`COMMAND_LONG` or `COMMAND_INT`): a new destination.
    Reposition(MavMessage),
    /// A destination addressed to the vehicle (component 0 or 1, see the module doc): ours
    /// ([`claimed`]) while the daemon flies, else forwarded to the flight controller as it
    /// came.
    Vehicle(MavMessage),
}

/// Where a ground-station message goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Route {
    /// Ours only.
    Ours(Request),
    /// The flight controller's.
    Forward,
    /// Both (a broadcast parameter list request: both of us answer).
    Both(Request),
    /// Nowhere: a read-only peer's message that would change the vehicle's state.
    Dropped,
}

/// A peer `gcs_allow` lets command and set parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grant {
    /// Any port of this address.
    Ip(std::net::IpAddr),
    /// This address and port.
    Addr(std::net::SocketAddr),
    /// Frames claiming this MAVLink system id.
    System(u8),
}

impl std::str::FromStr for Grant {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if let Some(id) = s.strip_prefix("sysid:") {
            return id
                .parse::<u8>()
                .map(Grant::System)
                .map_err(|_| format!("{s:?}: expected sysid:N with N in 0..=255"));
        }
        s.parse()
            .map(Grant::Addr)
            .or_else(|_| s.parse().map(Grant::Ip))
            .map_err(|_| {
                format!("{s:?}: expected an address (\"127.0.0.1\", \"127.0.0.1:14560\") or \"sysid:N\"")
            })
    }
}

impl std::fmt::Display for Grant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Grant::Ip(ip) => write!(f, "{ip}"),
            Grant::Addr(a) => write!(f, "{a}"),
            Grant::System(id) => write!(f, "sysid:{id}"),
        }
    }
}

/// May the peer at `from` (none on a serial link), whose frame claims `system_id`, command
/// and set parameters? Everyone may when `allow` is empty.
pub fn may_change(allow: &[Grant], from: Option<std::net::SocketAddr>, system_id: u8) -> bool {
    allow.is_empty()
        || allow.iter().any(|g| match g {
            Grant::Ip(ip) => from.is_some_and(|a| a.ip() == *ip),
            Grant::Addr(a) => from == Some(*a),
            Grant::System(id) => *id == system_id,
        })
}

/// Messages a read-only peer may still send on to the flight controller: they read state and
/// change none (heartbeats, parameter and mission reads, time sync).
pub fn is_read_only(msg: &MavMessage) -> bool {
    matches!(
        msg,
        MavMessage::HEARTBEAT(_)
            | MavMessage::PARAM_REQUEST_LIST(_)
            | MavMessage::PARAM_REQUEST_READ(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::TIMESYNC(_)
    )
}

/// [`route`] for a peer that may ([`may_change`]) or may not change things.
pub fn route_from(msg: &MavMessage, system_id: u8, may_change: bool) -> Route {
    if may_change {
        return route(msg, system_id);
    }
    match msg {
        MavMessage::COMMAND_LONG(c) => Route::Ours(Request::Denied(c.command)),
        MavMessage::COMMAND_INT(c) => Route::Ours(Request::Denied(c.command)),
        MavMessage::PARAM_SET(p) => Route::Ours(Request::ParamSetDenied(id_str(&p.param_id))),
        // An upload changes the destination; the rest of the protocol (a download, its
        // acks) only reads.
        #[allow(deprecated)]
        MavMessage::MISSION_COUNT(_)
        | MavMessage::MISSION_ITEM_INT(_)
        | MavMessage::MISSION_ITEM(_)
            if mission_for_us(msg, system_id) =>
        {
            Route::Ours(Request::MissionDenied)
        }
        // An upload to the vehicle changes its destination or the FC's mission: neither is a
        // read-only peer's to change.
        #[allow(deprecated)]
        MavMessage::MISSION_COUNT(_)
        | MavMessage::MISSION_ITEM_INT(_)
        | MavMessage::MISSION_ITEM(_)
            if vehicle_destination(msg, system_id) =>
        {
            Route::Ours(Request::MissionDenied)
        }
        m if mission_for_us(m, system_id) || vehicle_destination(m, system_id) => {
            route(m, system_id)
        }
        m if is_read_only(m) => route(m, system_id),
        // Addressed to us and not a change (those are caught above): a MAVFTP request, a
        // ping, the mission edges (answered as refusals), or nothing we handle.
        m if addressed_to_us(m, system_id) => route(m, system_id),
        _ => Route::Dropped,
    }
}

/// Whether `msg` names our component of `system_id` (or system 0) as its target.
pub fn addressed_to_us(msg: &MavMessage, system_id: u8) -> bool {
    use mavlink::Message;
    matches!(
        (msg.target_system_id(), msg.target_component_id()),
        (Some(s), Some(COMPONENT_ID)) if s == system_id || s == 0
    )
}

/// Whether a flight controller's message is ours alone: addressed to our component of our
/// system (the acks of our own arm and mode requests, its answers to our parameter reads).
/// MAVLink's routing rules send a message only towards its target, so these do not go on to
/// the ground stations (QGroundControl matches a `COMMAND_ACK` by command and component only:
/// ours would satisfy its own pending `ARM`).
pub fn fc_message_for_us_only(msg: &MavMessage, system_id: u8) -> bool {
    use mavlink::Message;
    msg.target_system_id() == Some(system_id) && msg.target_component_id() == Some(COMPONENT_ID)
}

/// The command id of an undecodable `COMMAND_LONG` (76) or `COMMAND_INT` (75) frame addressed
/// to our component of `system_id` (or system 0): both carry the command at payload bytes
/// 28-29 and the target at 30-31 (MAVLink 2 may have dropped trailing zero bytes). `None`
/// for any other frame, which goes on as it came.
pub fn raw_command_for_us(msg_id: u32, payload: &[u8], system_id: u8) -> Option<u16> {
    if msg_id != 75 && msg_id != 76 {
        return None;
    }
    let byte = |i: usize| payload.get(i).copied().unwrap_or(0);
    let (sys, comp) = (byte(30), byte(31));
    ((sys == system_id || sys == 0) && comp == COMPONENT_ID)
        .then(|| crate::link::frame::command_long_id(payload))
}

fn id_str(c: &mavlink::types::CharArray<16>) -> String {
    c.to_str().unwrap_or("").trim_end_matches('\0').to_string()
}

/// Whether `msg` is a mission-protocol message addressed to our component of `system_id`
/// (a mission for the flight controller goes on to it).
// The legacy float MISSION_ITEM and MISSION_REQUEST are deprecated; stations still send them.
#[allow(deprecated)]
fn mission_for_us(msg: &MavMessage, system_id: u8) -> bool {
    let to = match msg {
        MavMessage::MISSION_COUNT(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_ITEM_INT(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_ITEM(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_REQUEST_LIST(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_REQUEST_INT(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_REQUEST(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_ACK(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_CLEAR_ALL(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_WRITE_PARTIAL_LIST(m) => (m.target_system, m.target_component),
        MavMessage::MISSION_SET_CURRENT(m) => (m.target_system, m.target_component),
        _ => return false,
    };
    (to.0 == system_id || to.0 == 0) && to.1 == COMPONENT_ID
}

/// Whether `msg` is a destination addressed to the vehicle `system_id` itself, not to us:
/// the mission protocol of mission type `MISSION`, or `MAV_CMD_DO_REPOSITION` (in a
/// `COMMAND_LONG` or a `COMMAND_INT`), to component 0 (broadcast) or 1 (the autopilot).
#[allow(deprecated)]
pub fn vehicle_destination(msg: &MavMessage, system_id: u8) -> bool {
    use MavMissionType::MAV_MISSION_TYPE_MISSION as MISSION;
    let (to, mission) = match msg {
        MavMessage::MISSION_COUNT(m) => ((m.target_system, m.target_component), m.mission_type),
        MavMessage::MISSION_ITEM_INT(m) => ((m.target_system, m.target_component), m.mission_type),
        MavMessage::MISSION_ITEM(m) => ((m.target_system, m.target_component), m.mission_type),
        MavMessage::MISSION_REQUEST_LIST(m) => {
            ((m.target_system, m.target_component), m.mission_type)
        }
        MavMessage::MISSION_REQUEST_INT(m) => {
            ((m.target_system, m.target_component), m.mission_type)
        }
        MavMessage::MISSION_REQUEST(m) => ((m.target_system, m.target_component), m.mission_type),
        MavMessage::MISSION_ACK(m) => ((m.target_system, m.target_component), m.mission_type),
        MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_REPOSITION => {
            ((c.target_system, c.target_component), MISSION)
        }
        MavMessage::COMMAND_INT(c) if c.command == MavCmd::MAV_CMD_DO_REPOSITION => {
            ((c.target_system, c.target_component), MISSION)
        }
        _ => return false,
    };
    (to.0 == system_id || to.0 == 0)
        && (to.1 == 0 || to.1 == AUTOPILOT_COMPONENT)
        && mission == MISSION
}

/// What a [`Request::Vehicle`] message is when the daemon takes it as its own: the mission
/// protocol's, or a reposition.
pub fn claimed(msg: &MavMessage) -> Request {
    match msg {
        MavMessage::COMMAND_LONG(_) | MavMessage::COMMAND_INT(_) => {
            Request::Reposition(msg.clone())
        }
        _ => Request::Mission(msg.clone()),
    }
}

/// Route one message from a ground station to the vehicle system `system_id`: the mission
/// protocol and destinations first (they are claimed by content), then each kind of message
/// by its target; what none claims is dropped when it is addressed to us, else forwarded.
pub fn route(msg: &MavMessage, system_id: u8) -> Route {
    if mission_for_us(msg, system_id) {
        return Route::Ours(Request::Mission(msg.clone()));
    }
    if vehicle_destination(msg, system_id) {
        return Route::Ours(Request::Vehicle(msg.clone()));
    }
    let for_system = |s: u8| s == 0 || s == system_id;
    command_or_ftp_route(msg, &for_system)
        .or_else(|| ping_or_timesync_route(msg, &for_system))
        .or_else(|| param_route(msg, &for_system))
        .unwrap_or_else(|| {
            // Addressed to us, and nothing we handle: MAVLink's routing sends a message
            // towards its target only, and the target is here.
            if addressed_to_us(msg, system_id) {
                Route::Dropped
            } else {
                Route::Forward
            }
        })
}

/// A command or a file transfer of our system (`None`: another message, or another system's).
fn command_or_ftp_route(msg: &MavMessage, for_system: &dyn Fn(u8) -> bool) -> Option<Route> {
    Some(match msg {
        MavMessage::COMMAND_LONG(c)
            if for_system(c.target_system)
                && c.target_component == COMPONENT_ID
                && c.command == MavCmd::MAV_CMD_DO_REPOSITION =>
        {
            Route::Ours(Request::Reposition(msg.clone()))
        }
        MavMessage::COMMAND_INT(c)
            if for_system(c.target_system)
                && c.target_component == COMPONENT_ID
                && c.command == MavCmd::MAV_CMD_DO_REPOSITION =>
        {
            Route::Ours(Request::Reposition(msg.clone()))
        }
        MavMessage::COMMAND_INT(c) if for_system(c.target_system) => {
            command_route(c.command, c.param1, c.target_component)
        }
        MavMessage::COMMAND_LONG(c) if for_system(c.target_system) => {
            command_route(c.command, c.param1, c.target_component)
        }
        MavMessage::FILE_TRANSFER_PROTOCOL(f)
            if for_system(f.target_system) && f.target_component == COMPONENT_ID =>
        {
            Route::Ours(Request::Ftp(f.clone()))
        }
        _ => return None,
    })
}

/// A ping or a time-sync request to everyone or to us (`None`: any other message, or one
/// to someone else).
#[allow(deprecated)] // PING
fn ping_or_timesync_route(msg: &MavMessage, for_system: &dyn Fn(u8) -> bool) -> Option<Route> {
    Some(match msg {
        // A ping request to everyone (target 0/0) is answered by every component, the flight
        // controller too; one to us by us; a response (another target) goes its way.
        MavMessage::PING(p) if p.target_system == 0 && p.target_component == 0 => {
            Route::Both(Request::Ping(p.clone()))
        }
        MavMessage::PING(p)
            if for_system(p.target_system) && p.target_component == COMPONENT_ID =>
        {
            Route::Ours(Request::Ping(p.clone()))
        }
        // A request without a target (the fields are MAVLink 2 extensions; pymavlink 2.4.50
        // has none) is to everyone, as a ping is.
        MavMessage::TIMESYNC(t)
            if t.tc1 == 0 && t.target_system == 0 && t.target_component == 0 =>
        {
            Route::Both(Request::Timesync(t.clone()))
        }
        MavMessage::TIMESYNC(t)
            if t.tc1 == 0 && for_system(t.target_system) && t.target_component == COMPONENT_ID =>
        {
            Route::Ours(Request::Timesync(t.clone()))
        }
        _ => return None,
    })
}

/// A parameter request of our system: ours by component, the whole list to component 0
/// from both, a set to component 0 ours when it names one of our parameters (`None`: any
/// other message, or another system's).
fn param_route(msg: &MavMessage, for_system: &dyn Fn(u8) -> bool) -> Option<Route> {
    Some(match msg {
        MavMessage::PARAM_REQUEST_LIST(p) if for_system(p.target_system) => {
            match p.target_component {
                COMPONENT_ID => Route::Ours(Request::ParamList),
                0 => Route::Both(Request::ParamList),
                _ => Route::Forward,
            }
        }
        MavMessage::PARAM_REQUEST_READ(p) if for_system(p.target_system) => {
            let req = if p.param_index >= 0 {
                Ok(p.param_index as usize)
            } else {
                Err(id_str(&p.param_id))
            };
            match p.target_component {
                COMPONENT_ID => Route::Ours(Request::ParamRead(req)),
                _ => Route::Forward,
            }
        }
        MavMessage::PARAM_SET(p) if for_system(p.target_system) => {
            let name = id_str(&p.param_id);
            match p.target_component {
                COMPONENT_ID => Route::Ours(Request::ParamSet(name, p.param_value)),
                0 if Tunables::index(&name).is_some() => {
                    Route::Ours(Request::ParamSet(name, p.param_value))
                }
                _ => Route::Forward,
            }
        }
        _ => return None,
    })
}

/// What a command (`COMMAND_LONG` or `COMMAND_INT`, the same for both) of our system is:
/// `MAV_CMD_MISSION_START` starts, `MAV_CMD_DO_PAUSE_CONTINUE` p1 0 holds and 1 resumes (any
/// other p1 to us is invalid), `MAV_CMD_USER_1` to us flies the identification script, `MAV_CMD_DO_REPOSITION` to us is a destination; to component 0
/// only our two commands are ours; the rest to us is unsupported, and to anyone else the flight
/// controller's.
fn command_route(command: MavCmd, param1: f32, component: u8) -> Route {
    let ours = match command {
        MavCmd::MAV_CMD_MISSION_START => Some(Command::Start),
        // Ours only when addressed to us: component 0's `USER_1` may be anyone's.
        MavCmd::MAV_CMD_USER_1 if component == COMPONENT_ID => Some(Command::Identify),
        MavCmd::MAV_CMD_DO_PAUSE_CONTINUE if param1 == 0.0 => Some(Command::Hold),
        MavCmd::MAV_CMD_DO_PAUSE_CONTINUE if param1 == 1.0 => Some(Command::Resume),
        _ => None,
    };
    match (component, ours) {
        (COMPONENT_ID | 0, Some(cmd)) => Route::Ours(Request::Command(cmd, command)),
        (COMPONENT_ID, None) => Route::Ours(match command {
            MavCmd::MAV_CMD_DO_PAUSE_CONTINUE => Request::Invalid(command),
            _ => Request::Unsupported(command),
        }),
        _ => Route::Forward,
    }
}

/// Is this ground-station message another hand on the vehicle `system_id` (see the module
/// doc)? `from` is its sender. An `RC_CHANNELS_OVERRIDE` counts when any channel carries a
/// value: 0 and `UINT16_MAX` mean "ignore" (and 0 / `UINT16_MAX - 1` "release"), so a station
/// that only releases the sticks takes nothing over.
pub fn takeover(msg: &MavMessage, from: &MavHeader, system_id: u8) -> Option<Takeover> {
    let for_system = |s: u8| s == 0 || s == system_id;
    let who = (from.system_id as u8, from.component_id);
    match msg {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) if for_system(m.target_system) => {
            Some(Takeover::OtherSetpoints(who.0, who.1))
        }
        MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) if for_system(m.target_system) => {
            Some(Takeover::OtherSetpoints(who.0, who.1))
        }
        MavMessage::RC_CHANNELS_OVERRIDE(r) if for_system(r.target_system) => {
            let chans = crate::link::telemetry::channels_18!(r);
            chans
                .iter()
                .any(|&c| c != 0 && c < u16::MAX - 1)
                .then_some(Takeover::RcOverride(who.0, who.1))
        }
        _ => None,
    }
}

/// Name of the phase `NAMED_VALUE_FLOAT`.
pub const PHASE_NAME: &str = "lw_phase";

/// The `lw_phase` `NAMED_VALUE_FLOAT`: [`Phase::code`] at vehicle time `time_boot_ms`.
pub fn phase_value(time_boot_ms: u32, phase: &Phase) -> MavMessage {
    nvf(time_boot_ms, PHASE_NAME, f64::from(phase.code()))
}

/// Name of the terrain guard's `NAMED_VALUE_FLOAT`.
pub const GUARD_NAME: &str = "lw_guard";

/// The `lw_guard` `NAMED_VALUE_FLOAT` at vehicle time `time_boot_ms`: 0 the plan flies, 1 the
/// clearance guard has slowed the vehicle and climbs ([`crate::pilot::terrain_guard`]).
pub fn guard_value(
    time_boot_ms: u32,
    guard: crate::pilot::terrain_guard::GuardState,
) -> MavMessage {
    use crate::pilot::terrain_guard::GuardState;
    let code = match guard {
        GuardState::Clear => 0.0,
        GuardState::Climbing => 1.0,
    };
    nvf(time_boot_ms, GUARD_NAME, code)
}

/// The `COMMAND_ACK` for a command from `to`.
pub use crate::link::messages::command_ack as ack;

/// The `PING` answer to a request from `to`: its time and sequence echoed, addressed back
/// (MAVLink's `PING`: a response names the requester as its target).
#[allow(deprecated)]
pub fn ping_reply(req: &PING_DATA, to: &MavHeader) -> MavMessage {
    MavMessage::PING(PING_DATA {
        time_usec: req.time_usec,
        seq: req.seq,
        target_system: to.system_id as u8,
        target_component: to.component_id,
    })
}

/// The `TIMESYNC` answer to a request (`tc1 = 0`) from `to`: `tc1` our clock now (ns), `ts1`
/// the request's, echoed, so the requester can tell the round trip and our offset.
pub fn timesync_reply(req: &TIMESYNC_DATA, now_ns: i64, to: &MavHeader) -> MavMessage {
    MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: now_ns,
        ts1: req.ts1,
        target_system: to.system_id as u8,
        target_component: to.component_id,
    })
}

/// `HEARTBEAT.system_status` for the phase: `MAV_STATE_CRITICAL` in failsafe (MAVLink: "a
/// non-normal flight mode (failsafe); it can however still navigate": the daemon holds and
/// says why), `MAV_STATE_ACTIVE` otherwise, as before.
pub fn system_status(phase: &Phase) -> MavState {
    match phase {
        Phase::Failsafe => MavState::MAV_STATE_CRITICAL,
        _ => MavState::MAV_STATE_ACTIVE,
    }
}

/// `PARAM_VALUE` of parameter `index`.
pub fn param_value(t: &Tunables, index: usize) -> Option<MavMessage> {
    Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: t.get(index)?,
        param_count: NAMES.len() as u16,
        param_index: index as u16,
        param_id: NAMES[index].into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }))
}

fn nvf(time_boot_ms: u32, name: &str, value: f64) -> MavMessage {
    MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
        time_boot_ms,
        value: value as f32,
        name: name.into(),
    })
}

/// Names of a replan's values, in publishing order (each at most 10 characters): the time it
/// took (ms, request to policy in memory), its sweeps, the new policy's value at the
/// vehicle's state when it was switched in (NaN outside the grid), and the new destination
/// (local x, y m).
pub const REPLAN_NAMES: [&str; 5] = [
    "lw_rp_ms",
    "lw_rp_swp",
    "lw_rp_val",
    "lw_goal_x",
    "lw_goal_y",
];

/// The `NAMED_VALUE_FLOAT`s of a replan switched in (see [`REPLAN_NAMES`]).
pub fn replan_values(
    time_boot_ms: u32,
    took_ms: f64,
    sweeps: u32,
    value: Option<f64>,
    goal: [f64; 2],
) -> Vec<MavMessage> {
    let v = [
        took_ms,
        f64::from(sweeps),
        value.unwrap_or(f64::NAN),
        goal[0],
        goal[1],
    ];
    REPLAN_NAMES
        .iter()
        .zip(v)
        .map(|(n, x)| nvf(time_boot_ms, n, x))
        .collect()
}

/// Names of the destination's values (local x, y m; the last two of [`REPLAN_NAMES`]).
pub const GOAL_NAMES: [&str; 2] = ["lw_goal_x", "lw_goal_y"];

/// The `NAMED_VALUE_FLOAT`s of the destination that will be flown, local `[x, y]` m (the
/// daemon publishes them every second, and with every replan).
pub fn goal_values(time_boot_ms: u32, goal: [f64; 2]) -> Vec<MavMessage> {
    GOAL_NAMES
        .iter()
        .zip(goal)
        .map(|(n, x)| nvf(time_boot_ms, n, x))
        .collect()
}

/// Names of the decision values, in publishing order (each at most 10 characters).
pub const DECISION_NAMES: [&str; 13] = [
    "lw_action",
    "lw_value",
    "lw_df_x",
    "lw_df_y",
    "lw_ix",
    "lw_iy",
    "lw_ipsi",
    "lw_irate",
    "lw_pcls",
    "lw_pix",
    "lw_piy",
    "lw_pipsi",
    "lw_pirate",
];

/// `lw_pcls`: the class of the chosen action's predicted outcome `s'_e`.
pub const PREDICTED_CELL: f64 = 0.0;
pub const PREDICTED_GOAL: f64 = 1.0;
pub const PREDICTED_OUT: f64 = 2.0;
pub const PREDICTED_OBSTACLE: f64 = 3.0;

/// The chosen action's predicted outcome as `[class, ix, iy, ipsi, irate]`; the indices are
/// −1 unless the outcome is a cell (the goal's cell is in the mission, an obstacle's or an
/// exit's is not a state).
pub fn predicted_values(d: &crate::pilot::decision::Decision) -> [f64; 5] {
    match chosen_outcome(d) {
        Some(Outcome::Cell(c)) => [
            PREDICTED_CELL,
            c[0] as f64,
            c[1] as f64,
            c[2] as f64,
            c[3] as f64,
        ],
        Some(Outcome::Goal) => [PREDICTED_GOAL, -1.0, -1.0, -1.0, -1.0],
        Some(Outcome::Obstacle) => [PREDICTED_OBSTACLE, -1.0, -1.0, -1.0, -1.0],
        Some(Outcome::Out) | None => [PREDICTED_OUT, -1.0, -1.0, -1.0, -1.0],
    }
}

/// The `NAMED_VALUE_FLOAT`s of one decision: action, its score, `df`, the measured cell, and
/// the chosen action's predicted outcome `s'_e` (so a ground station shows the daemon's own
/// prediction instead of reckoning one).
pub fn decision_values(r: &DecisionRecord) -> Vec<MavMessage> {
    let t = (r.time_s * 1000.0).round() as u32;
    let d = &r.decision;
    let p = predicted_values(d);
    let vals = [
        f64::from(d.action),
        d.score,
        d.df[0],
        d.df[1],
        d.cell[0] as f64,
        d.cell[1] as f64,
        d.cell[2] as f64,
        d.cell[3] as f64,
        p[0],
        p[1],
        p[2],
        p[3],
        p[4],
    ];
    DECISION_NAMES
        .iter()
        .zip(vals)
        .map(|(n, v)| nvf(t, n, v))
        .collect()
}

/// The predicted outcome `s'_e` of the action the decision chose.
fn chosen_outcome(d: &crate::pilot::decision::Decision) -> Option<Outcome> {
    crate::mdp::displacement::ACTIONS
        .iter()
        .position(|a| *a == d.action)
        .map(|i| d.predicted[i])
}

/// A one-line description of a decision for the log.
pub fn describe(r: &DecisionRecord) -> String {
    let d = &r.decision;
    let to = match chosen_outcome(d) {
        Some(Outcome::Cell(c)) => format!("cell {c:?}"),
        Some(Outcome::Goal) => "goal".into(),
        Some(Outcome::Out) => "out".into(),
        Some(Outcome::Obstacle) => "obstacle".into(),
        None => "?".into(),
    };
    format!(
        "t={:.1}s at ({:.1}, {:.1}) psi={:.1} r0={:.2}: action {:+} (score {:.4}), df=({:.2}, {:.2}), predicted {to}",
        r.time_s, r.measured.x, r.measured.y, r.measured.psi_deg, r.measured.r0_deg_s,
        d.action, d.score, d.df[0], d.df[1]
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::messages::command_long;

    #[test]
    fn routes_commands_by_component() {
        let start = command_long((1, 191), MavCmd::MAV_CMD_MISSION_START, [0.0; 7]);
        assert_eq!(
            route(&start, 1),
            Route::Ours(Request::Command(
                Command::Start,
                MavCmd::MAV_CMD_MISSION_START
            ))
        );
        let start0 = command_long((1, 0), MavCmd::MAV_CMD_MISSION_START, [0.0; 7]);
        assert!(matches!(route(&start0, 1), Route::Ours(_)));
        let hold = command_long((1, 191), MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, [0.0; 7]);
        assert!(matches!(
            route(&hold, 1),
            Route::Ours(Request::Command(Command::Hold, _))
        ));
        let mut p = [0.0; 7];
        p[0] = 1.0;
        let resume = command_long((1, 191), MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, p);
        assert!(matches!(
            route(&resume, 1),
            Route::Ours(Request::Command(Command::Resume, _))
        ));
        let arm = crate::link::messages::arm((1, 191), true);
        assert_eq!(
            route(&arm, 1),
            Route::Ours(Request::Unsupported(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM))
        );
        assert_eq!(
            route(&crate::link::messages::arm((1, 1), true), 1),
            Route::Forward
        );
        assert_eq!(
            route(&crate::link::messages::arm((1, 0), true), 1),
            Route::Forward
        );
        // Another system's command is not ours.
        assert_eq!(route(&start, 2), Route::Forward);
    }

    /// Destinations addressed to the vehicle as QGroundControl (component 1) and MAVProxy
    /// (its `target_component`, 0 by default) send them are the control loop's to claim or
    /// forward; fence and rally lists, other commands and other systems are the FC's.
    #[test]
    fn destinations_addressed_to_the_vehicle_are_claimed_or_forwarded_by_the_control_loop() {
        use MavMissionType::*;
        let count = |c: u8, t| {
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: 2,
                target_system: 1,
                target_component: c,
                mission_type: t,
                opaque_id: 0,
            })
        };
        for c in [0, AUTOPILOT_COMPONENT] {
            let m = count(c, MAV_MISSION_TYPE_MISSION);
            assert_eq!(route(&m, 1), Route::Ours(Request::Vehicle(m.clone())));
            assert_eq!(claimed(&m), Request::Mission(m.clone()));
            assert_eq!(
                route_from(&m, 1, false),
                Route::Ours(Request::MissionDenied)
            );
        }
        assert_eq!(
            route(&count(1, MAV_MISSION_TYPE_FENCE), 1),
            Route::Forward,
            "the FC's fence"
        );
        assert_eq!(
            route(&count(2, MAV_MISSION_TYPE_MISSION), 1),
            Route::Forward
        );
        assert_eq!(
            route(&count(1, MAV_MISSION_TYPE_MISSION), 2),
            Route::Forward
        );
        let ours = count(COMPONENT_ID, MAV_MISSION_TYPE_MISSION);
        assert_eq!(route(&ours, 1), Route::Ours(Request::Mission(ours.clone())));
        // A download by a read-only peer reads: it is routed as anyone's.
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MAV_MISSION_TYPE_MISSION,
        });
        assert_eq!(
            route_from(&list, 1, false),
            Route::Ours(Request::Vehicle(list.clone()))
        );
        // QGroundControl's "Go to location" (APMFirmwarePlugin::guidedModeGotoLocation).
        let goto = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL,
            command: MavCmd::MAV_CMD_DO_REPOSITION,
            param1: -1.0,
            param2: 1.0,
            param4: f32::NAN,
            x: 350_001_000,
            y: 1_360_002_000,
            z: 40.0,
            ..Default::default()
        });
        let MavMessage::COMMAND_INT(g) = &goto else {
            unreachable!()
        };
        assert!(matches!(route(&goto, 1), Route::Ours(Request::Vehicle(_))));
        assert!(matches!(claimed(&goto), Request::Reposition(_)));
        assert_eq!(
            route_from(&goto, 1, false),
            Route::Ours(Request::Denied(MavCmd::MAV_CMD_DO_REPOSITION))
        );
        let mut other = g.clone();
        other.command = MavCmd::MAV_CMD_DO_SET_ROI_LOCATION;
        assert_eq!(route(&MavMessage::COMMAND_INT(other), 1), Route::Forward);
        let long0 = command_long((1, 0), MavCmd::MAV_CMD_DO_REPOSITION, [0.0; 7]);
        assert!(matches!(route(&long0, 1), Route::Ours(Request::Vehicle(_))));
        let arm0 = crate::link::messages::arm((1, 0), true);
        assert_eq!(route(&arm0, 1), Route::Forward);
        let values = goal_values(5, [-95.0, 45.0]);
        assert!(matches!(&values[1], MavMessage::NAMED_VALUE_FLOAT(v)
            if v.name.to_str().unwrap() == "lw_goal_y" && v.value == 45.0 && v.time_boot_ms == 5));
    }

    #[test]
    fn routes_parameters() {
        let list = |c| {
            MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: c,
            })
        };
        assert_eq!(route(&list(191), 1), Route::Ours(Request::ParamList));
        assert_eq!(route(&list(0), 1), Route::Both(Request::ParamList));
        assert_eq!(route(&list(1), 1), Route::Forward);
        let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 1.0,
            target_system: 1,
            target_component: 191,
            param_id: "LW_RULE".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        });
        assert_eq!(
            route(&set, 1),
            Route::Ours(Request::ParamSet("LW_RULE".into(), 1.0))
        );
        let read = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 191,
            param_id: "LW_SP_HZ".into(),
        });
        assert_eq!(
            route(&read, 1),
            Route::Ours(Request::ParamRead(Err("LW_SP_HZ".into())))
        );
    }

    #[test]
    fn other_hands_are_setpoints_and_live_rc_overrides_for_our_system() {
        let from = MavHeader {
            system_id: 250,
            component_id: 190,
            sequence: 0,
        };
        let sp = crate::link::setpoint::encode(
            &crate::link::setpoint::BodySetpoint {
                surge_mps: 1.0,
                yaw_rate_rad_s: 0.0,
                z_ned_m: -20.0,
            },
            0,
            1,
            1,
        );
        let local = MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp.clone());
        assert_eq!(
            takeover(&local, &from, 1),
            Some(Takeover::OtherSetpoints(250, 190))
        );
        assert_eq!(takeover(&local, &from, 2), None, "another system's");
        let global =
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
                target_system: 0,
                ..Default::default()
            });
        assert!(takeover(&global, &from, 1).is_some());
        let rc = |c1: u16, c9: u16| {
            MavMessage::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA {
                chan1_raw: c1,
                chan2_raw: u16::MAX,
                chan9_raw: c9,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            })
        };
        assert_eq!(
            takeover(&rc(1500, 0), &from, 1),
            Some(Takeover::RcOverride(250, 190))
        );
        assert_eq!(
            takeover(&rc(0, 1100), &from, 1),
            Some(Takeover::RcOverride(250, 190))
        );
        assert_eq!(takeover(&rc(0, 0), &from, 1), None, "all released");
        assert_eq!(takeover(&rc(0, u16::MAX - 1), &from, 1), None);
        assert_eq!(takeover(&start_heartbeat(), &from, 1), None);
        let MavMessage::NAMED_VALUE_FLOAT(n) = phase_value(7, &Phase::Failsafe) else {
            panic!()
        };
        assert_eq!((n.time_boot_ms, n.value), (7, 4.0));
        assert!(PHASE_NAME.len() <= 10);
    }

    fn start_heartbeat() -> MavMessage {
        crate::link::messages::gcs_heartbeat()
    }

    #[test]
    fn read_only_peers_are_denied_commands_and_parameter_sets() {
        let allow: Vec<Grant> = ["127.0.0.1:14560", "sysid:250", "::1"]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        let a = |s: &str| Some(s.parse().unwrap());
        assert!(may_change(&allow, a("127.0.0.1:14560"), 255));
        assert!(!may_change(&allow, a("127.0.0.1:14561"), 255));
        assert!(may_change(&allow, a("127.0.0.1:14561"), 250));
        assert!(may_change(&allow, a("[::1]:9"), 1));
        assert!(!may_change(&allow, None, 255));
        assert!(may_change(&[], None, 255));
        for bad in ["sysid:256", "localhost", "sysid:", "1.2.3.4:99999"] {
            let e = bad.parse::<Grant>().unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
        assert_eq!(allow[1].to_string(), "sysid:250");

        let start = command_long((1, 191), MavCmd::MAV_CMD_MISSION_START, [0.0; 7]);
        assert_eq!(
            route_from(&start, 1, false),
            Route::Ours(Request::Denied(MavCmd::MAV_CMD_MISSION_START))
        );
        assert!(matches!(
            route_from(&start, 1, true),
            Route::Ours(Request::Command(..))
        ));
        let arm = crate::link::messages::arm((1, 1), true);
        assert_eq!(
            route_from(&arm, 1, false),
            Route::Ours(Request::Denied(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM))
        );
        let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 3.4e38,
            target_system: 1,
            target_component: 191,
            param_id: "LW_TLM_TMO".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        });
        assert_eq!(
            route_from(&set, 1, false),
            Route::Ours(Request::ParamSetDenied("LW_TLM_TMO".into()))
        );
        let list = MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 0,
        });
        assert_eq!(route_from(&list, 1, false), Route::Both(Request::ParamList));
        assert_eq!(
            route_from(&crate::link::messages::gcs_heartbeat(), 1, false),
            Route::Forward
        );
        let rc = MavMessage::MANUAL_CONTROL(MANUAL_CONTROL_DATA::default());
        assert_eq!(route_from(&rc, 1, false), Route::Dropped);
        assert_eq!(route_from(&rc, 1, true), Route::Forward);
    }

    /// Every request to component 191 is answered, or not re-sent to the flight controller:
    /// `COMMAND_INT` as `COMMAND_LONG`, an out-of-range pause invalid, MAVFTP, ping and
    /// timesync ours, the mission edges ours, the rest addressed to us dropped.
    #[test]
    #[allow(deprecated)]
    fn requests_to_us_are_ours_and_are_not_resent_to_the_flight_controller() {
        let int = |c: u8, command, param1| {
            MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                target_system: 1,
                target_component: c,
                command,
                param1,
                ..Default::default()
            })
        };
        assert_eq!(
            route(&int(191, MavCmd::MAV_CMD_MISSION_START, 0.0), 1),
            Route::Ours(Request::Command(
                Command::Start,
                MavCmd::MAV_CMD_MISSION_START
            ))
        );
        assert!(matches!(
            route(&int(191, MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, 1.0), 1),
            Route::Ours(Request::Command(Command::Resume, _))
        ));
        assert!(matches!(
            route(&int(0, MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, 0.0), 1),
            Route::Ours(Request::Command(Command::Hold, _))
        ));
        assert_eq!(
            route(&int(191, MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, 2.0), 1),
            Route::Ours(Request::Invalid(MavCmd::MAV_CMD_DO_PAUSE_CONTINUE))
        );
        let mut p = [0.0; 7];
        p[0] = 2.0;
        let pause2 = command_long((1, 191), MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, p);
        assert_eq!(
            route(&pause2, 1),
            Route::Ours(Request::Invalid(MavCmd::MAV_CMD_DO_PAUSE_CONTINUE))
        );
        assert_eq!(
            route(&int(1, MavCmd::MAV_CMD_DO_PAUSE_CONTINUE, 2.0), 1),
            Route::Forward,
            "the autopilot's to judge"
        );
        let ftp = |c: u8| {
            MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
                target_network: 0,
                target_system: 1,
                target_component: c,
                payload: [0; 251],
            })
        };
        assert!(matches!(route(&ftp(191), 1), Route::Ours(Request::Ftp(_))));
        assert!(matches!(
            route_from(&ftp(191), 1, false),
            Route::Ours(Request::Ftp(_))
        ));
        assert_eq!(route(&ftp(1), 1), Route::Forward, "the autopilot's MAVFTP");
        let ping = |s: u8, c: u8| {
            MavMessage::PING(PING_DATA {
                time_usec: 5,
                seq: 9,
                target_system: s,
                target_component: c,
            })
        };
        assert!(matches!(
            route(&ping(0, 0), 1),
            Route::Both(Request::Ping(_))
        ));
        assert!(matches!(
            route(&ping(1, 191), 1),
            Route::Ours(Request::Ping(_))
        ));
        assert_eq!(
            route(&ping(255, 190), 1),
            Route::Forward,
            "a response to a station"
        );
        let sync = |tc1, c| {
            MavMessage::TIMESYNC(TIMESYNC_DATA {
                tc1,
                ts1: 77,
                target_system: 1,
                target_component: c,
            })
        };
        assert!(matches!(
            route(&sync(0, 191), 1),
            Route::Ours(Request::Timesync(_))
        ));
        assert_eq!(route(&sync(0, 1), 1), Route::Forward);
        let mut untargeted = sync(0, 0);
        if let MavMessage::TIMESYNC(t) = &mut untargeted {
            t.target_system = 0;
        }
        assert!(matches!(
            route(&untargeted, 1),
            Route::Both(Request::Timesync(_))
        ));
        assert_eq!(route(&sync(5, 191), 1), Route::Dropped, "a response to us");
        let clear = MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 191,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        assert!(matches!(route(&clear, 1), Route::Ours(Request::Mission(_))));
        let set = MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq: 0,
            target_system: 1,
            target_component: 191,
        });
        assert!(matches!(route(&set, 1), Route::Ours(Request::Mission(_))));
        // Addressed to us and nothing we handle: not re-sent to the flight controller.
        let stream = MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
            target_system: 1,
            target_component: 191,
            ..Default::default()
        });
        assert_eq!(route(&stream, 1), Route::Dropped);
        assert_eq!(route_from(&stream, 1, false), Route::Dropped);
        let to_fc = MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        assert_eq!(route(&to_fc, 1), Route::Forward);

        // The replies.
        let from = MavHeader {
            system_id: 255,
            component_id: 230,
            sequence: 0,
        };
        let MavMessage::PING(ping_echo) = ping_reply(
            &PING_DATA {
                time_usec: 5,
                seq: 9,
                target_system: 0,
                target_component: 0,
            },
            &from,
        ) else {
            panic!()
        };
        assert_eq!(
            (
                ping_echo.time_usec,
                ping_echo.seq,
                ping_echo.target_system,
                ping_echo.target_component
            ),
            (5, 9, 255, 230)
        );
        let MavMessage::TIMESYNC(t) = timesync_reply(
            &TIMESYNC_DATA {
                tc1: 0,
                ts1: 77,
                target_system: 1,
                target_component: 191,
            },
            123,
            &from,
        ) else {
            panic!()
        };
        assert_eq!(
            (t.tc1, t.ts1, t.target_system, t.target_component),
            (123, 77, 255, 230)
        );
        assert_eq!(
            system_status(&Phase::Failsafe),
            MavState::MAV_STATE_CRITICAL
        );
        assert_eq!(system_status(&Phase::Flying), MavState::MAV_STATE_ACTIVE);
    }

    /// The flight controller's answers to our own requests stay ours; an undecodable command
    /// frame to us is answered, anyone else's goes on.
    #[test]
    fn the_flight_controllers_messages_to_us_stay_here_and_unknown_commands_are_ours() {
        let ack_to = |c: u8| {
            MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                result: MavResult::MAV_RESULT_ACCEPTED,
                target_system: 1,
                target_component: c,
                ..Default::default()
            })
        };
        assert!(fc_message_for_us_only(&ack_to(191), 1));
        assert!(!fc_message_for_us_only(&ack_to(190), 1), "a station's");
        assert!(
            !fc_message_for_us_only(&ack_to(191), 2),
            "another system's companion"
        );
        assert!(!fc_message_for_us_only(
            &crate::link::messages::gcs_heartbeat(),
            1
        ));
        let mut payload = vec![0u8; 33];
        payload[28..30].copy_from_slice(&31337u16.to_le_bytes());
        payload[30] = 1;
        payload[31] = 191;
        assert_eq!(raw_command_for_us(76, &payload, 1), Some(31337));
        assert_eq!(raw_command_for_us(75, &payload, 1), Some(31337));
        assert_eq!(raw_command_for_us(77, &payload, 1), None);
        payload[31] = 1;
        assert_eq!(raw_command_for_us(76, &payload, 1), None, "the autopilot's");
        // MAVLink 2 drops trailing zeros: a short payload to system 0 component 0 is not ours.
        assert_eq!(raw_command_for_us(76, &payload[..30], 1), None);
    }

    #[test]
    fn decision_names_fit_the_field() {
        assert!(DECISION_NAMES.iter().all(|n| n.len() <= 10));
        assert!(NAMES.iter().all(|n| n.len() <= 16));
    }

    /// The published prediction is the chosen action's `s'_e` (actions are in `ACTIONS`
    /// order 0, -1, +1), with indices only for a cell.
    #[test]
    fn the_chosen_actions_predicted_outcome_is_published() {
        use crate::pilot::decision::Decision;
        let d = Decision {
            action: -1,
            score: 0.5,
            scores: [0.1, 0.5, 0.2],
            predicted: [Outcome::Goal, Outcome::Cell([4, 7, 2, 1]), Outcome::Out],
            df: [0.1, -0.2],
            cell: [5, 7, 2, 2],
        };
        assert_eq!(predicted_values(&d), [PREDICTED_CELL, 4.0, 7.0, 2.0, 1.0]);
        let r = DecisionRecord {
            time_s: 12.5,
            measured: crate::pilot::decision::Measured {
                x: 0.0,
                y: 0.0,
                psi_deg: 180.0,
                r0_deg_s: 0.0,
                wind: [0.4, 0.0],
            },
            decision: Decision { action: 0, ..d },
        };
        let msgs = decision_values(&r);
        assert_eq!(msgs.len(), DECISION_NAMES.len());
        let value = |name: &str| {
            msgs.iter()
                .find_map(|m| match m {
                    MavMessage::NAMED_VALUE_FLOAT(v) if v.name.to_str().unwrap() == name => {
                        Some((v.value, v.time_boot_ms))
                    }
                    _ => None,
                })
                .unwrap()
        };
        assert_eq!(value("lw_pcls"), (PREDICTED_GOAL as f32, 12_500));
        assert_eq!(value("lw_pix"), (-1.0, 12_500));
        let out = Decision { action: 1, ..d };
        assert_eq!(predicted_values(&out)[0], PREDICTED_OUT);
        let blocked = Decision {
            predicted: [Outcome::Obstacle; 3],
            ..d
        };
        assert_eq!(predicted_values(&blocked)[0], PREDICTED_OBSTACLE);
    }
}
