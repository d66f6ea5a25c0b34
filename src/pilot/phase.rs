//! PURE: where a flight is ([`Phase`]) and why it stopped: the hold reasons, the takeovers
//! by other hands, the flight controller's refusals. The texts are what ground stations see
//! (each fits one 50-byte `STATUSTEXT`); [`Phase::code`] is the `lw_phase` number.

use super::decision::NoDecision;
use super::frames::FrameFault;

/// Why the flight holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoldReason {
    /// The measured point is in the goal cell.
    GoalReached,
    /// No decision is possible from the measurement (outside the area or heading range, in an
    /// obstacle cell, …).
    NoDecision(NoDecision),
    /// The ground station asked.
    Abort,
    /// The vehicle misbehaved ([`super::vehicle_checks`]): we stood down without a command.
    Vehicle(super::vehicle_checks::VehicleFault),
    /// The flight controller's frame can no longer be checked against the mission's site
    /// (origin unknown, `GLOBAL_POSITION_INT` missing or disagreeing with the local position).
    Frame(FrameFault),
    /// The clearance guard ([`super::terrain_guard`]): the hull's centre was this many
    /// centimetres above the ground under it, below the hard floor, climbing as it could.
    Terrain { agl_cm: i32 },
    /// The identification flight ended ([`super::identification`]): done, or stopped by its
    /// box or its time limit.
    Identification(super::identification::IdentEnd),
}

/// How the terrain hold's text begins (what a ground station or the UDP evaluation matches).
pub const TERRAIN_HOLD_TEXT: &str = "hold: terrain";

/// A measurement that allows no decision ends the flight: in the goal cell that is the
/// mission done, anything else a hold that says why.
impl From<NoDecision> for HoldReason {
    fn from(e: NoDecision) -> Self {
        match e {
            NoDecision::InGoal => HoldReason::GoalReached,
            e => HoldReason::NoDecision(e),
        }
    }
}

impl std::fmt::Display for HoldReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HoldReason::GoalReached => f.write_str("goal reached"),
            HoldReason::NoDecision(n) => write!(f, "hold: {n}"),
            HoldReason::Abort => f.write_str("hold: ground station abort"),
            HoldReason::Vehicle(v) => write!(f, "hold: {v}"),
            HoldReason::Frame(why) => write!(f, "hold: {why}"),
            HoldReason::Identification(e) => write!(f, "{e}"),
            HoldReason::Terrain { agl_cm } => write!(
                f,
                "{TERRAIN_HOLD_TEXT} {:.1} m above ground",
                f64::from(*agl_cm) / 100.0
            ),
        }
    }
}

/// What someone other than the daemon did to the vehicle: each ends the flight at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Takeover {
    /// The vehicle is in a custom mode the daemon did not ask for.
    ModeChanged(u32),
    /// The vehicle was disarmed.
    Disarmed,
    /// The vehicle reports an emergency (a crash, flight termination): the flight
    /// controller is in charge.
    VehicleEmergency,
    /// A ground station (system, component) sent `RC_CHANNELS_OVERRIDE` with live channels.
    RcOverride(u8, u8),
    /// A ground station (system, component) sent its own `SET_POSITION_TARGET_*`.
    OtherSetpoints(u8, u8),
    /// The flight controller flies sticks that are not ours (`RC_CHANNELS`, the
    /// `ardupilot-blimp` stick watch): another sender's overrides on a link we do not hear,
    /// or the radio after our overrides lapsed. `channel` flies `pulse_us`.
    Sticks { channel: u8, pulse_us: u16 },
}

impl std::fmt::Display for Takeover {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Takeover::ModeChanged(m) => write!(f, "mode changed to {m}"),
            Takeover::Disarmed => f.write_str("disarmed"),
            Takeover::VehicleEmergency => f.write_str("vehicle emergency"),
            Takeover::RcOverride(s, c) => write!(f, "RC override by {s}/{c}"),
            Takeover::OtherSetpoints(s, c) => write!(f, "setpoints from {s}/{c}"),
            Takeover::Sticks { channel, pulse_us } => {
                write!(f, "channel {channel} flies {pulse_us} us, not ours")
            }
        }
    }
}

/// Which of our requests a flight controller's `COMMAND_ACK` answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FcRequest {
    /// `MAV_CMD_COMPONENT_ARM_DISARM`.
    Arm,
    /// `MAV_CMD_DO_SET_MODE` (guided when engaging, hold otherwise).
    Mode,
}

impl std::fmt::Display for FcRequest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FcRequest::Arm => "arming",
            FcRequest::Mode => "mode change",
        })
    }
}

/// A flight controller's answer to one of our requests.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AckVerdict {
    Accepted,
    /// Not now (`IN_PROGRESS`, `TEMPORARILY_REJECTED`): the bounded retry goes on.
    Later,
    /// No (`DENIED`, `FAILED`, `UNSUPPORTED`, …), with the reason as the I/O layer found it
    /// (the result's name and the vehicle's last warning text).
    Refused(String),
}

/// Why a flight never engaged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// The vehicle answered no.
    Denied(FcRequest, String),
    /// This many requests went out and the vehicle was still not armed and guided.
    NoResponse(u32),
}

/// Where the daemon is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Phase {
    Idle,
    /// Started: asking for (or waiting for) armed and guided, streaming meanwhile.
    Engaging,
    Flying,
    Hold(HoldReason),
    Failsafe,
    /// Someone else has the vehicle: no setpoints, no commands.
    PilotOverride(Takeover),
    /// The vehicle would not arm or switch to guided: no setpoints, no more requests.
    Refused(Refusal),
}

impl Phase {
    /// The phase's number in the `lw_phase` `NAMED_VALUE_FLOAT` (README, ground stations).
    pub fn code(&self) -> u8 {
        match self {
            Phase::Idle => 0,
            Phase::Engaging => 1,
            Phase::Flying => 2,
            Phase::Hold(_) => 3,
            Phase::Failsafe => 4,
            Phase::PilotOverride(_) => 5,
            Phase::Refused(_) => 6,
        }
    }
}

/// Phase texts are sent as one `STATUSTEXT` (50 bytes at most): each fits.
impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Idle => f.write_str("waiting for start"),
            Phase::Engaging => f.write_str("engaging: waiting for armed and guided"),
            Phase::Flying => f.write_str("flying"),
            Phase::Hold(r) => write!(f, "{r}"),
            Phase::Failsafe => f.write_str("failsafe: telemetry lost, holding"),
            Phase::PilotOverride(t) => write!(f, "pilot override: {t}"),
            Phase::Refused(Refusal::Denied(what, _)) => write!(f, "refused: vehicle denied {what}"),
            Phase::Refused(Refusal::NoResponse(n)) => {
                write!(f, "refused: not armed+guided after {n} tries")
            }
        }
    }
}
