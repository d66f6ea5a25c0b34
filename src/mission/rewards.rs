//! The rewards of the decision problem and the rule that makes a transition steep: plain
//! data that the planner ([`crate::mdp`]) and the onboard decision read and the mission's
//! checks fill. Its own file, below everything else of the mission, as [`super::vehicle`].

use serde::{Deserialize, Serialize};

/// Which test makes a transition steep (`[rewards] steep_rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SteepRule {
    /// The paper's eqs. 12-13 (spec "Rewards"): the climb angle changes by more than the heave
    /// acceleration allows over one period.
    #[default]
    Paper,
    /// The climb the ground ahead asks along the action's path is more than the vehicle's
    /// `climb_mps` ([`crate::mdp::climb_demand`]).
    Climb,
    /// Either of the two.
    Both,
}

impl SteepRule {
    /// Whether the climb check ([`crate::mdp::climb_demand`]) takes part.
    pub fn uses_climb(self) -> bool {
        self != SteepRule::Paper
    }

    /// The verdict of this rule from the verdicts of the two tests. The one place the rule
    /// combines them: value iteration and the onboard decision both ask here.
    pub fn judge(self, paper_steep: bool, climb_steep: bool) -> bool {
        match self {
            SteepRule::Paper => paper_steep,
            SteepRule::Climb => climb_steep,
            SteepRule::Both => paper_steep || climb_steep,
        }
    }
}

impl std::fmt::Display for SteepRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SteepRule::Paper => "paper",
            SteepRule::Climb => "climb",
            SteepRule::Both => "both",
        })
    }
}

impl std::str::FromStr for SteepRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(SteepRule::Paper),
            "climb" => Ok(SteepRule::Climb),
            "both" => Ok(SteepRule::Both),
            _ => Err(format!(
                "unknown steep rule {s:?}: expected \"paper\", \"climb\" or \"both\""
            )),
        }
    }
}

serde_by_name!(SteepRule);

/// Reward values, discount and stop threshold (spec "Rewards" and "Value iteration").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rewards {
    pub goal: f64,
    pub out: f64,
    pub obstacle: f64,
    pub steep: f64,
    pub gamma: f64,
    pub epsilon: f64,
    /// Which test makes a transition steep (and so earns `steep`).
    pub steep_rule: SteepRule,
}

impl Default for Rewards {
    fn default() -> Self {
        Rewards {
            goal: 1.0,
            out: -1.0,
            obstacle: -1.0,
            steep: -1.0,
            gamma: 0.95,
            epsilon: 1e-6,
            steep_rule: SteepRule::Paper,
        }
    }
}
