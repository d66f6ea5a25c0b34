//! PURE: the flight controller's answers to the daemon's own requests. A `COMMAND_ACK`
//! addressed to us for `MAV_CMD_COMPONENT_ARM_DISARM` or `MAV_CMD_DO_SET_MODE` becomes an
//! [`AckVerdict`] for [`crate::pilot::guidance::Guidance::on_ack`]; a refusal carries the result's
//! name and the vehicle's latest warning text (ArduPilot, like the SITL, says why in a
//! `STATUSTEXT` such as "PreArm: ..." sent just before the ack).

use crate::link::dialect::*;
use crate::pilot::phase::{AckVerdict, FcRequest};

/// The verdict in `ack` if it answers one of our requests (`us` = our system, component),
/// with `warning` (the vehicle's latest warning text, if recent) as the reason of a refusal.
pub fn verdict(
    ack: &COMMAND_ACK_DATA,
    us: (u8, u8),
    warning: Option<&str>,
) -> Option<(FcRequest, AckVerdict)> {
    if (ack.target_system, ack.target_component) != us {
        return None;
    }
    let req = match ack.command {
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => FcRequest::Arm,
        MavCmd::MAV_CMD_DO_SET_MODE => FcRequest::Mode,
        _ => return None,
    };
    let v = match ack.result {
        MavResult::MAV_RESULT_ACCEPTED => AckVerdict::Accepted,
        MavResult::MAV_RESULT_IN_PROGRESS | MavResult::MAV_RESULT_TEMPORARILY_REJECTED => {
            AckVerdict::Later
        }
        other => {
            let name = format!("{other:?}");
            let name = name.trim_start_matches("MAV_RESULT_");
            AckVerdict::Refused(match warning {
                Some(w) if !w.is_empty() => format!("{name} ({w})"),
                _ => name.to_string(),
            })
        }
    };
    Some((req, v))
}

/// Whether a `STATUSTEXT` of `severity` from the vehicle may explain a refusal (a warning or
/// worse).
pub fn is_warning(severity: MavSeverity) -> bool {
    (severity as u8) <= MavSeverity::MAV_SEVERITY_WARNING as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ack(command: MavCmd, result: MavResult, to: (u8, u8)) -> COMMAND_ACK_DATA {
        COMMAND_ACK_DATA {
            command,
            result,
            progress: 0,
            result_param2: 0,
            target_system: to.0,
            target_component: to.1,
        }
    }

    #[test]
    fn reads_our_arm_and_mode_answers_only() {
        let us = (1, 191);
        let arm = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;
        assert_eq!(
            verdict(&ack(arm, MavResult::MAV_RESULT_ACCEPTED, us), us, None),
            Some((FcRequest::Arm, AckVerdict::Accepted))
        );
        assert_eq!(
            verdict(
                &ack(arm, MavResult::MAV_RESULT_FAILED, us),
                us,
                Some("PreArm: Compass not calibrated")
            ),
            Some((
                FcRequest::Arm,
                AckVerdict::Refused("FAILED (PreArm: Compass not calibrated)".into())
            ))
        );
        let mode = MavCmd::MAV_CMD_DO_SET_MODE;
        assert_eq!(
            verdict(&ack(mode, MavResult::MAV_RESULT_DENIED, us), us, None),
            Some((FcRequest::Mode, AckVerdict::Refused("DENIED".into())))
        );
        assert_eq!(
            verdict(
                &ack(mode, MavResult::MAV_RESULT_TEMPORARILY_REJECTED, us),
                us,
                None
            ),
            Some((FcRequest::Mode, AckVerdict::Later))
        );
        // A ground station's ack, or another command's, is not ours.
        assert_eq!(
            verdict(
                &ack(arm, MavResult::MAV_RESULT_DENIED, (255, 190)),
                us,
                None
            ),
            None
        );
        let other = MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL;
        assert_eq!(
            verdict(&ack(other, MavResult::MAV_RESULT_DENIED, us), us, None),
            None
        );
        assert!(is_warning(MavSeverity::MAV_SEVERITY_CRITICAL));
        assert!(!is_warning(MavSeverity::MAV_SEVERITY_INFO));
    }
}
