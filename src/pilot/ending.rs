//! PURE: how a flight ended, the one word for it that the in-process flight, the SITL's batch
//! workers, the UDP harness and the evaluation's tables all use. The guidance's phase at the
//! end ([`Phase`]) names most endings ([`Ending::of_phase`]); a crash and the time limit are
//! the simulator's to say. The names ([`Ending::name`], and the serde words) are part of the
//! evaluation's file format: `flights.csv`, `table.csv` and the job replies.

use super::decision::NoDecision;
use super::phase::{HoldReason, Phase, Takeover};
use serde::{Deserialize, Serialize};

/// How a flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// Entered the goal cell.
    Goal,
    /// The hull touched the terrain.
    Crash,
    /// Left the mission area (or the heading range of a non-wrapping ψ axis at a decision, or
    /// entered an obstacle cell): the flight left the planned state space.
    LeftArea,
    /// Still flying at the time limit.
    TimeLimit,
    /// The clearance guard held the flight above the ground (`hold: terrain …`): it could not
    /// climb fast enough to go on, and stopped before contact.
    TerrainHold,
}

impl Ending {
    /// Every ending, in table order.
    pub const ALL: [Ending; 5] = [
        Ending::Goal,
        Ending::Crash,
        Ending::LeftArea,
        Ending::TimeLimit,
        Ending::TerrainHold,
    ];

    /// The word used in tables and files.
    pub fn name(self) -> &'static str {
        match self {
            Ending::Goal => "goal",
            Ending::Crash => "crash",
            Ending::LeftArea => "left area",
            Ending::TimeLimit => "time limit",
            Ending::TerrainHold => "terrain hold",
        }
    }

    /// The ending a guidance stopped in `phase` names: the goal, leaving the planned state
    /// space (outside the area or the heading range, in an obstacle cell), the terrain hold,
    /// or the vehicle's emergency (its crash). `None`: the phase is no ending of a flight (still
    /// flying, a failsafe, a measurement that is not finite, an abort, a takeover, a refusal);
    /// the phase itself says why.
    pub fn of_phase(phase: &Phase) -> Option<Ending> {
        Some(match phase {
            Phase::Hold(HoldReason::GoalReached) => Ending::Goal,
            Phase::Hold(HoldReason::NoDecision(
                NoDecision::OutsideArea | NoDecision::HeadingOutside | NoDecision::InObstacle,
            )) => Ending::LeftArea,
            Phase::Hold(HoldReason::Terrain { .. }) => Ending::TerrainHold,
            Phase::PilotOverride(Takeover::VehicleEmergency) => Ending::Crash,
            _ => return None,
        })
    }
}

/// The word of the tables ("time limit", "left area", …).
impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pilot::phase::Refusal;

    #[test]
    fn the_phase_names_the_ending_and_only_the_planned_ones() {
        let hold = |r| Phase::Hold(r);
        assert_eq!(
            Ending::of_phase(&hold(HoldReason::GoalReached)),
            Some(Ending::Goal)
        );
        for n in [
            NoDecision::OutsideArea,
            NoDecision::HeadingOutside,
            NoDecision::InObstacle,
        ] {
            assert_eq!(
                Ending::of_phase(&hold(HoldReason::NoDecision(n))),
                Some(Ending::LeftArea),
                "{n:?}"
            );
        }
        assert_eq!(
            Ending::of_phase(&hold(HoldReason::Terrain { agl_cm: 120 })),
            Some(Ending::TerrainHold)
        );
        assert_eq!(
            Ending::of_phase(&Phase::PilotOverride(Takeover::VehicleEmergency)),
            Some(Ending::Crash)
        );
        for p in [
            Phase::Idle,
            Phase::Engaging,
            Phase::Flying,
            Phase::Failsafe,
            hold(HoldReason::NoDecision(NoDecision::NotFinite)),
            hold(HoldReason::Abort),
            Phase::PilotOverride(Takeover::Disarmed),
            Phase::Refused(Refusal::NoResponse(3)),
        ] {
            assert_eq!(Ending::of_phase(&p), None, "{p:?}");
        }
    }

    #[test]
    fn the_names_are_the_file_format() {
        let names: Vec<&str> = Ending::ALL.iter().map(|e| e.name()).collect();
        assert_eq!(
            names,
            ["goal", "crash", "left area", "time limit", "terrain hold"]
        );
        assert_eq!(Ending::TimeLimit.to_string(), "time limit");
        let e = serde_json::to_string(&Ending::LeftArea).unwrap();
        assert_eq!(e, r#""left_area""#);
    }
}
