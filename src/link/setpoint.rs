//! The setpoint contract between the leeway daemon and the flight controller (or the SITL):
//!
//! `SET_POSITION_TARGET_LOCAL_NED` with `coordinate_frame = MAV_FRAME_BODY_NED` (8) and
//! `type_mask = 1523`, i.e. only three fields are used and every other one is ignored:
//! - `vx`: surge speed along the body x axis, m/s, **held as airspeed** (the vehicle's speed
//!   through the air, not over the ground);
//! - `yaw_rate`: rad/s, positive turning from north towards east;
//! - `z`: the target **local-frame NED z**, metres, down positive (so `z = -height above the
//!   local origin`). It is not a body-frame offset, although the frame field says BODY_NED:
//!   ArduPilot and PX4 use BODY_NED for heading-relative velocities and keep `z` local.
//!
//! Any other frame or mask is refused with a reason (the vehicle reports it in a `STATUSTEXT`).

use super::dialect::{MavFrame, PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA};

/// The `type_mask` of the contract: ignore x, y, vy, vz, ax, ay, az and yaw (set bits mean
/// "ignore"); use vx, z and yaw_rate (1 + 2 + 16 + 32 + 64 + 128 + 256 + 1024 = 1523).
pub const TYPE_MASK: u16 = 1523;

/// The `coordinate_frame` of the contract (`MAV_FRAME_BODY_NED`).
pub const FRAME: u8 = 8;

pub use crate::pilot::vehicle::BodySetpoint;

/// Why a `SET_POSITION_TARGET_LOCAL_NED` does not follow the contract.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetpointError {
    #[error("setpoint frame {0} refused: only MAV_FRAME_BODY_NED (8) is accepted")]
    Frame(u8),
    #[error("setpoint type_mask {0} refused: only 1523 (vx, z, yaw_rate) is accepted")]
    Mask(u16),
    #[error("setpoint field {0} is not a finite number")]
    NotFinite(&'static str),
}

/// Build the message for `sp`, stamped with the sender's `time_boot_ms`.
#[allow(deprecated)] // MAV_FRAME_BODY_NED is deprecated upstream but is what autopilots accept.
pub fn encode(
    sp: &BodySetpoint,
    time_boot_ms: u32,
    target_system: u8,
    target_component: u8,
) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
    SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms,
        x: 0.0,
        y: 0.0,
        z: sp.z_ned_m as f32,
        vx: sp.surge_mps as f32,
        vy: 0.0,
        vz: 0.0,
        afx: 0.0,
        afy: 0.0,
        afz: 0.0,
        yaw: 0.0,
        yaw_rate: sp.yaw_rate_rad_s as f32,
        type_mask: PositionTargetTypemask::from_bits_retain(TYPE_MASK),
        target_system,
        target_component,
        coordinate_frame: MavFrame::MAV_FRAME_BODY_NED,
    }
}

/// Check `msg` against the contract and read the three fields.
pub fn decode(msg: &SET_POSITION_TARGET_LOCAL_NED_DATA) -> Result<BodySetpoint, SetpointError> {
    let frame = msg.coordinate_frame as u8;
    if frame != FRAME {
        return Err(SetpointError::Frame(frame));
    }
    let mask = msg.type_mask.bits();
    if mask != TYPE_MASK {
        return Err(SetpointError::Mask(mask));
    }
    for (name, v) in [("vx", msg.vx), ("yaw_rate", msg.yaw_rate), ("z", msg.z)] {
        if !v.is_finite() {
            return Err(SetpointError::NotFinite(name));
        }
    }
    Ok(BodySetpoint {
        surge_mps: msg.vx as f64,
        yaw_rate_rad_s: msg.yaw_rate as f64,
        z_ned_m: msg.z as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_is_the_documented_bits() {
        use PositionTargetTypemask as M;
        let m = M::POSITION_TARGET_TYPEMASK_X_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | M::POSITION_TARGET_TYPEMASK_YAW_IGNORE;
        assert_eq!(m.bits(), TYPE_MASK);
    }

    #[test]
    fn round_trip() {
        let sp = BodySetpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: -0.05,
            z_ned_m: -5.0,
        };
        let msg = encode(&sp, 1234, 1, 1);
        assert_eq!(msg.type_mask.bits(), 1523);
        assert_eq!(msg.coordinate_frame as u8, 8);
        let back = decode(&msg).unwrap();
        assert!((back.surge_mps - 1.0).abs() < 1e-6);
        assert!((back.yaw_rate_rad_s + 0.05).abs() < 1e-6);
        assert!((back.z_ned_m + 5.0).abs() < 1e-6);
    }

    #[test]
    fn refuses_other_frames_masks_and_nan() {
        let sp = BodySetpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: -5.0,
        };
        let mut m = encode(&sp, 0, 1, 1);
        m.coordinate_frame = MavFrame::MAV_FRAME_LOCAL_NED;
        assert_eq!(decode(&m), Err(SetpointError::Frame(1)));
        let mut m = encode(&sp, 0, 1, 1);
        m.type_mask = PositionTargetTypemask::from_bits_retain(0b0000_1111_1111_1000);
        assert_eq!(decode(&m), Err(SetpointError::Mask(0b0000_1111_1111_1000)));
        let mut m = encode(&sp, 0, 1, 1);
        m.yaw_rate = f32::NAN;
        assert_eq!(decode(&m), Err(SetpointError::NotFinite("yaw_rate")));
        assert!(SetpointError::Frame(1)
            .to_string()
            .contains("MAV_FRAME_BODY_NED"));
    }
}
