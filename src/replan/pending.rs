//! PURE: the plan solved but not yet flown, and when it is switched in. A new destination's
//! plan is switched in the moment it is ready (the operator asked to go there); a wind
//! replan's waits for the next decision (at once when not flying), so an action under way is
//! never flown on two plans. A replan asked for while one waits is built on the waiting plan,
//! so a destination asked for after a wind replan keeps its wind, and supersedes it.

use super::{ReplanRequest, Replanned};
use crate::mission::Mission;
use crate::policy::Policy;

/// The plan waiting to be switched in, with what it was asked for.
#[derive(Debug, Default)]
pub struct Pending(Option<(Box<Replanned>, ReplanRequest)>);

impl Pending {
    /// Whether a plan waits.
    pub fn is_some(&self) -> bool {
        self.0.is_some()
    }

    /// Keep `plan`, asked for with `request`, in place of any plan waiting; what the
    /// superseded one was asked for.
    pub fn keep(&mut self, plan: Box<Replanned>, request: ReplanRequest) -> Option<ReplanRequest> {
        self.0.replace((plan, request)).map(|(_, was)| was)
    }

    /// What a new replan is built on when a plan waits: its mission and policy.
    pub fn base(&self) -> Option<(&Mission, &Policy)> {
        self.0.as_ref().map(|(r, _)| (&r.mission, &r.policy))
    }

    /// The waiting plan, taken when it is to be switched in now: a new destination's
    /// always, a wind replan's when `decision_due` (the next tick decides, or not flying).
    pub fn take_due(&mut self, decision_due: bool) -> Option<(Replanned, ReplanRequest)> {
        let due = self
            .0
            .as_ref()
            .is_some_and(|(_, q)| decision_due || q.destination.is_some());
        if !due {
            return None;
        }
        self.0.take().map(|(r, q)| (*r, q))
    }
}
