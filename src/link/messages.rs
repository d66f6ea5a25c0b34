//! PURE: builders for the messages a companion and a vehicle exchange besides telemetry and
//! setpoints: commands (arm, mode, message interval) and their acks, the sticks (an
//! override, and the channels a flight controller reports), status texts, a companion
//! heartbeat.
//! One place, so the daemon and the SITL's tests build them the same way.

use super::dialect::*;

/// A `COMMAND_LONG` to `target_system`/`target_component` with up to seven parameters.
pub fn command_long(target: (u8, u8), command: MavCmd, params: [f32; 7]) -> MavMessage {
    let [param1, param2, param3, param4, param5, param6, param7] = params;
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1,
        param2,
        param3,
        param4,
        param5,
        param6,
        param7,
        command,
        target_system: target.0,
        target_component: target.1,
        confirmation: 0,
    })
}

/// The `COMMAND_ACK` of `command` to the one that sent it (`to`): the vehicle's answer to the
/// companion, and the companion's to a ground station.
pub fn command_ack(command: MavCmd, result: MavResult, to: &super::MavHeader) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        progress: 0,
        result_param2: 0,
        target_system: to.system_id as u8,
        target_component: to.component_id,
    })
}

/// An `RC_CHANNELS_OVERRIDE` to `fc` with channels `ch` (1-18).
pub fn rc_override(fc: (u8, u8), ch: [u16; 18]) -> MavMessage {
    MavMessage::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA {
        chan1_raw: ch[0],
        chan2_raw: ch[1],
        chan3_raw: ch[2],
        chan4_raw: ch[3],
        chan5_raw: ch[4],
        chan6_raw: ch[5],
        chan7_raw: ch[6],
        chan8_raw: ch[7],
        target_system: fc.0,
        target_component: fc.1,
        chan9_raw: ch[8],
        chan10_raw: ch[9],
        chan11_raw: ch[10],
        chan12_raw: ch[11],
        chan13_raw: ch[12],
        chan14_raw: ch[13],
        chan15_raw: ch[14],
        chan16_raw: ch[15],
        chan17_raw: ch[16],
        chan18_raw: ch[17],
    })
}

/// `RC_CHANNELS`: the pulses the flight controller flies on channels 1-8 (overrides
/// included, as ArduPilot reports them); 9-18 unused (`UINT16_MAX`), RSSI unknown (255).
pub fn rc_channels(time_boot_ms: u32, ch: &[u16; 8]) -> MavMessage {
    let u = u16::MAX;
    MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
        time_boot_ms,
        chan1_raw: ch[0],
        chan2_raw: ch[1],
        chan3_raw: ch[2],
        chan4_raw: ch[3],
        chan5_raw: ch[4],
        chan6_raw: ch[5],
        chan7_raw: ch[6],
        chan8_raw: ch[7],
        chan9_raw: u,
        chan10_raw: u,
        chan11_raw: u,
        chan12_raw: u,
        chan13_raw: u,
        chan14_raw: u,
        chan15_raw: u,
        chan16_raw: u,
        chan17_raw: u,
        chan18_raw: u,
        chancount: 8,
        rssi: 255,
    })
}

/// `MAV_CMD_COMPONENT_ARM_DISARM`.
pub fn arm(target: (u8, u8), armed: bool) -> MavMessage {
    let p1 = if armed { 1.0 } else { 0.0 };
    command_long(
        target,
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [p1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// `MAV_CMD_DO_SET_MODE` with `MAV_MODE_FLAG_CUSTOM_MODE_ENABLED` and `custom_mode`.
pub fn set_custom_mode(target: (u8, u8), custom_mode: u32) -> MavMessage {
    command_long(
        target,
        MavCmd::MAV_CMD_DO_SET_MODE,
        [1.0, custom_mode as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// `MAV_CMD_SET_MESSAGE_INTERVAL`: −1 stops, 0 restores the default, > 0 sets µs.
pub fn set_message_interval(target: (u8, u8), message_id: u32, interval_us: f32) -> MavMessage {
    command_long(
        target,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [message_id as f32, interval_us, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// `MAV_CMD_REQUEST_MESSAGE` for `message_id`.
pub fn request_message(target: (u8, u8), message_id: u32) -> MavMessage {
    command_long(
        target,
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        [message_id as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// A `STATUSTEXT`, cut to the 50 bytes the field holds (at a character boundary).
pub fn statustext(severity: MavSeverity, text: &str) -> MavMessage {
    let mut end = text.len().min(50);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: text[..end].into(),
        id: 0,
        chunk_seq: 0,
    })
}

/// Is this heartbeat from a flight controller (not a ground station or another companion)?
pub fn is_autopilot(h: &HEARTBEAT_DATA) -> bool {
    !matches!(
        h.mavtype,
        MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER
    ) && h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
}

/// The heartbeat of a companion computer (`MAV_TYPE_ONBOARD_CONTROLLER`, no autopilot).
pub fn companion_heartbeat() -> MavMessage {
    companion_heartbeat_in(MavState::MAV_STATE_ACTIVE)
}

/// [`companion_heartbeat`] with `system_status` `state` (the daemon's is `CRITICAL` in
/// failsafe).
pub fn companion_heartbeat_in(state: MavState) -> MavMessage {
    let mut hb = heartbeat_of(MavType::MAV_TYPE_ONBOARD_CONTROLLER);
    if let MavMessage::HEARTBEAT(h) = &mut hb {
        h.system_status = state;
    }
    hb
}

/// The heartbeat of a ground station (`MAV_TYPE_GCS`, no autopilot): what the demo's and
/// eval's watching station, and the tests' stations, send to stay in a router's peer table.
pub fn gcs_heartbeat() -> MavMessage {
    heartbeat_of(MavType::MAV_TYPE_GCS)
}

/// A heartbeat of a non-autopilot component of type `mavtype`, active.
fn heartbeat_of(mavtype: MavType) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builders_fill_the_documented_params() {
        let MavMessage::COMMAND_LONG(c) = arm((1, 1), true) else {
            panic!()
        };
        assert_eq!(
            (c.command, c.param1, c.target_system),
            (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 1)
        );
        let MavMessage::COMMAND_LONG(c) = set_custom_mode((1, 1), 2) else {
            panic!()
        };
        assert_eq!((c.param1, c.param2), (1.0, 2.0));
        let MavMessage::COMMAND_LONG(c) = set_message_interval((1, 0), 168, -1.0) else {
            panic!()
        };
        assert_eq!((c.param1, c.param2, c.target_component), (168.0, -1.0, 0));
        let MavMessage::COMMAND_LONG(c) = request_message((1, 1), 2) else {
            panic!()
        };
        assert_eq!(c.command, MavCmd::MAV_CMD_REQUEST_MESSAGE);
    }

    #[test]
    fn statustext_is_cut_at_fifty_bytes() {
        let long = "é".repeat(40); // 80 bytes
        let MavMessage::STATUSTEXT(s) = statustext(MavSeverity::MAV_SEVERITY_INFO, &long) else {
            panic!()
        };
        assert_eq!(s.text.to_str().unwrap().len(), 50);
        let MavMessage::STATUSTEXT(s) = statustext(MavSeverity::MAV_SEVERITY_INFO, "short") else {
            panic!()
        };
        assert_eq!(s.text.to_str().unwrap(), "short");
    }
}
