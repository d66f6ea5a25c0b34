//! The daemon's wiring of replanning ([`crate::replan`], where the solve, the checks, the
//! judgement and the switching rule are): the plan it flies (mission and policy, swapped
//! whole), the mission protocol and `MAV_CMD_DO_REPOSITION` that ask for a new destination,
//! the worker that solves it ([`crate::replan::worker`]), the switch
//! ([`crate::replan::pending`]) and what is said about each.
//!
//! A request is checked at once ([`crate::replan::validate_destination`]: inside the area,
//! clear of obstacles; and no solve already running) and answered (`MISSION_ACK` /
//! `COMMAND_ACK`, a refusal with its reason in a `STATUSTEXT`); the solve then runs on the
//! worker's thread, which judges the new plan from the vehicle's state
//! ([`crate::replan::reach`]: refused when its value there is not positive, warnings for a
//! nominal path that fails or needs the ends of the heading range) and writes the new
//! policy and its resume record ([`super::resume`]) so the control loop never waits on a
//! disk. Until the new policy is ready the daemon flies the old one. A new destination's
//! plan is switched in the moment it is ready and decided with at the next telemetry
//! ([`crate::pilot::guidance::Guidance::decide_now`]); a wind replan's waits for the next
//! decision (at once when not flying). A destination asked for while a wind replan waits
//! supersedes it, built on it (its wind is kept). The switch is reported: a `STATUSTEXT`
//! `replanned: …` and the `NAMED_VALUE_FLOAT`s of [`super::gcs::REPLAN_NAMES`]. A replan
//! that fails (a goal no state can reach, no convergence, the judgement) keeps the old plan
//! and says why (`replan refused: …`). While a destination is solved, a download returns it
//! (what will be flown).
//!
//! A new destination does not restart a finished flight: after the goal (or any hold) the
//! ground station's start or resume flies to the new one, as for any other flight.

use super::gcs;
use super::mission_protocol::{self, Current, Effect, MissionProtocol, Refusal};
use crate::link::dialect::*;
use crate::link::telemetry::VehicleState;
use crate::link::MavHeader;
use crate::mission::Mission;
use crate::pilot::decision::Rule;
use crate::pilot::frames::FrameMap;
use crate::policy::Policy;
use crate::replan::pending::Pending;
use crate::replan::worker::{Done, Job, Worker, DAEMON_THREADS};
use crate::replan::{
    reach, validate_destination, value_at, FreeStream, ReplanError, ReplanRequest, StatePoint,
};
use std::path::PathBuf;
use std::sync::Arc;

/// What the control loop must send or say.
// A few per request; boxing the message buys nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Say {
    /// A message for the ground stations.
    Gcs(MavMessage),
    /// A `STATUSTEXT` at `INFO` (and the log).
    Info(String),
    /// A `STATUSTEXT` at `WARNING` (and the log).
    Warn(String),
}

/// A new plan switched in.
#[derive(Debug, Clone, PartialEq)]
pub struct Switched {
    pub destination: [f64; 2],
    pub took_ms: f64,
    pub sweeps: u32,
    /// The new policy's value at the vehicle's state at the switch.
    pub value: Option<f64>,
    /// A wind replan's free stream (`None`: a new destination).
    pub wind: Option<FreeStream>,
}

/// The plan flown and its replanning.
pub struct Replanning {
    mission: Arc<Mission>,
    policy: Arc<Policy>,
    worker: Worker,
    protocol: MissionProtocol,
    /// Ready, waiting to be switched in, with what it was asked for.
    pending: Pending,
    /// The destination being solved (accepted, answered): what a download returns.
    solving: Option<[f64; 2]>,
    /// The decision rule a new destination's plan is judged with (the flight's).
    rule: Rule,
    /// The operator's policy path (the resume record lives beside it) and the digest of the
    /// mission file the plan started from.
    save: Option<(PathBuf, super::resume::Base)>,
    tag: u64,
    /// The flight controller's frame, when it checks out: `MAV_FRAME_LOCAL_NED` destinations
    /// are in it ([`mission_protocol`]'s module doc).
    fc_frame: Option<FrameMap>,
}

impl Replanning {
    /// The plan `mission` + `policy`; with `save`, each new policy is kept beside the
    /// operator's policy path ([`super::resume`]). Starts the worker thread.
    pub fn new(
        mission: Mission,
        policy: Policy,
        save: Option<(PathBuf, super::resume::Base)>,
    ) -> std::io::Result<Self> {
        Ok(Replanning {
            policy: Arc::new(policy),
            worker: Worker::spawn(DAEMON_THREADS)?,
            protocol: MissionProtocol::default(),
            pending: Pending::default(),
            solving: None,
            rule: Rule::default(),
            save,
            tag: 0,
            fc_frame: mission.site.is_none().then_some(FrameMap::Same),
            mission: Arc::new(mission),
        })
    }

    /// The flight controller's frame as last checked (`None`: it does not check out).
    pub fn set_fc_frame(&mut self, frame: Option<FrameMap>) {
        self.fc_frame = frame;
    }

    /// The decision rule the flight decides with (new destinations are judged with it).
    pub fn set_rule(&mut self, rule: Rule) {
        self.rule = rule;
    }

    /// Whether a mission upload is in progress.
    pub fn uploading(&self) -> bool {
        self.protocol.uploading()
    }

    /// The destination that will be flown: the one being solved, else the plan's.
    pub fn destination(&self) -> [f64; 2] {
        self.solving.unwrap_or(self.mission.destination)
    }

    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    pub fn policy(&self) -> &Policy {
        &self.policy
    }

    /// Whether a replan is running or waiting to be switched in.
    pub fn busy(&self) -> bool {
        self.worker.busy() || self.pending.is_some()
    }

    fn current(&self) -> Current {
        Current {
            destination: self.destination(),
            site: self.mission.site,
            cruise_agl: self.mission.vehicle.cruise_agl,
            fc_frame: self.fc_frame,
        }
    }

    /// The checks of a new destination before any planning. Only a solve running stops it
    /// (for the few tens of milliseconds it takes on the paper grid): a plan solved but not
    /// yet switched in is superseded.
    fn check(&self, p: [f64; 2]) -> Result<(), Refusal> {
        if self.worker.busy() {
            return Err(Refusal {
                result: MavMissionResult::MAV_MISSION_DENIED,
                reason: "replan refused: one is already running".into(),
            });
        }
        validate_destination(&self.mission, &self.policy, p).map_err(|e| Refusal {
            result: match e {
                ReplanError::Outside { .. } | ReplanError::NotFinite { .. } => {
                    MavMissionResult::MAV_MISSION_INVALID_PARAM5_X
                }
                _ => MavMissionResult::MAV_MISSION_DENIED,
            },
            reason: format!("replan refused: {e}"),
        })
    }

    /// A mission-protocol message from `from` at companion time `now_s`.
    pub fn on_mission(
        &mut self,
        now_s: f64,
        from: &MavHeader,
        msg: &MavMessage,
        st: &VehicleState,
    ) -> Vec<Say> {
        let peer = (from.system_id as u8, from.component_id);
        let current = self.current();
        // (The check borrows self; the protocol is taken out for the call.)
        let mut protocol = std::mem::take(&mut self.protocol);
        let effects = protocol.on_message(now_s, peer, msg, &current, |p| self.check(p));
        self.protocol = protocol;
        self.apply(effects, st)
    }

    /// A mission upload from a read-only peer.
    pub fn denied(from: &MavHeader) -> Vec<Say> {
        vec![
            Say::Gcs(mission_protocol::ack(
                (from.system_id as u8, from.component_id),
                MavMissionResult::MAV_MISSION_DENIED,
            )),
            Say::Warn("mission upload from a read-only peer denied".into()),
        ]
    }

    /// `MAV_CMD_DO_REPOSITION` from `from`: checked, answered, replanned.
    pub fn on_reposition(
        &mut self,
        from: &MavHeader,
        msg: &MavMessage,
        st: &VehicleState,
    ) -> Vec<Say> {
        let (command, point) = match mission_protocol::reposition_point(
            msg,
            self.mission.site.as_ref(),
            self.fc_frame.as_ref(),
        ) {
            Some(p) => (MavCmd::MAV_CMD_DO_REPOSITION, p),
            None => return vec![],
        };
        let (result, mut says) = match point
            .map_err(|reason| Refusal {
                result: MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                reason: format!("reposition refused: {reason}"),
            })
            .and_then(|p| self.check(p).map(|()| p))
        {
            Ok(p) => (MavResult::MAV_RESULT_ACCEPTED, self.submit(p, st)),
            Err(r) => {
                let result = if r.reason.contains("already running") {
                    MavResult::MAV_RESULT_TEMPORARILY_REJECTED
                } else {
                    MavResult::MAV_RESULT_DENIED
                };
                (result, vec![Say::Warn(r.reason)])
            }
        };
        says.insert(0, Say::Gcs(gcs::ack(command, result, from)));
        says
    }

    /// The companion clock moved on (the protocol's timeouts).
    pub fn tick(&mut self, now_s: f64, st: &VehicleState) -> Vec<Say> {
        let effects = self.protocol.tick(now_s);
        self.apply(effects, st)
    }

    fn apply(&mut self, effects: Vec<Effect>, st: &VehicleState) -> Vec<Say> {
        let mut says = Vec::new();
        for e in effects {
            match e {
                Effect::Send(m) => says.push(Say::Gcs(m)),
                Effect::Warn(w) => says.push(Say::Warn(w)),
                Effect::Destination { point, .. } => says.extend(self.submit(point, st)),
            }
        }
        says
    }

    pub(crate) fn submit(&mut self, point: [f64; 2], st: &VehicleState) -> Vec<Say> {
        let at = StatePoint::of(st);
        let request = ReplanRequest {
            destination: Some(point),
            wind: None,
            value_at: at,
        };
        let text = format!("replanning to ({:.0}, {:.0})", point[0], point[1]);
        let says = self.start(request, text, Some(reach::check(at, self.rule)));
        if self.worker.busy() {
            self.solving = Some(point);
        }
        says
    }

    /// A replan with the learned free stream `free` (its standard error `se_mps`), the
    /// destination kept ([`crate::wind::learning`] says when). Refused while one runs.
    pub fn submit_wind(&mut self, free: FreeStream, se_mps: f64, st: &VehicleState) -> Vec<Say> {
        self.submit_free(free, wind_text(free, se_mps), st)
    }

    /// A replan with the operator's pinned free stream `free` (`LW_WPIN`), the destination
    /// kept; reported as a wind replan. Refused while one runs.
    pub fn submit_pinned(&mut self, free: FreeStream, st: &VehicleState) -> Vec<Say> {
        self.submit_free(free, pinned_text(free), st)
    }

    fn submit_free(&mut self, free: FreeStream, text: String, st: &VehicleState) -> Vec<Say> {
        if self.busy() {
            return vec![Say::Warn("replan refused: one is already running".into())];
        }
        let request = ReplanRequest {
            destination: None,
            wind: Some(free),
            value_at: StatePoint::of(st),
        };
        self.start(request, text, None)
    }

    /// Hand a job to the worker, built on the plan waiting to be switched in if there is one
    /// (a destination then supersedes it and keeps its wind), else on the plan flown.
    fn start(
        &mut self,
        request: ReplanRequest,
        text: String,
        check: Option<crate::replan::worker::Check>,
    ) -> Vec<Say> {
        self.tag += 1;
        let persist = self.save.clone().map(|(path, base)| {
            Box::new(move |r: &crate::replan::Replanned| {
                super::resume::save(&path, &base, r).map(|p| p.display().to_string())
            }) as crate::replan::worker::Persist
        });
        let (mission, policy) = match self.pending.base() {
            Some((m, p)) => (Arc::new(m.clone()), Arc::new(p.clone())),
            None => (self.mission.clone(), self.policy.clone()),
        };
        let job = Job {
            tag: self.tag,
            mission,
            policy,
            request,
            check,
            persist,
        };
        match self.worker.submit(job) {
            Ok(()) => vec![Say::Info(text)],
            Err(e) => vec![Say::Warn(format!("replan refused: {e}"))],
        }
    }

    /// Wait for the running replan (pending forever when none runs). Cancel-safe.
    pub async fn finished(&mut self) -> Done {
        self.worker.finished().await
    }

    /// A replan finished: keep it for the switch (a destination's supersedes a wind replan
    /// waiting), or say why not.
    pub fn on_done(&mut self, d: Done) -> Vec<Say> {
        let mut says = Vec::new();
        if d.request.destination.is_some() {
            self.solving = None;
        }
        match d.persisted {
            Some(Ok(path)) => tracing::info!(path, "replanned policy saved"),
            Some(Err(e)) => says.push(Say::Warn(format!("replanned policy not saved: {e}"))),
            None => {}
        }
        match d.result {
            Ok(r) => {
                says.extend(
                    d.warnings
                        .into_iter()
                        .map(|w| Say::Warn(format!("replan warning: {w}"))),
                );
                if let Some(was) = self.pending.keep(r, d.request) {
                    tracing::info!(superseded = ?was, "a plan not yet flown superseded");
                }
            }
            Err(e) => says.push(Say::Warn(format!("replan refused: {e}"))),
        }
        says
    }

    /// Switch the ready plan in: a new destination's at once, a wind replan's when
    /// `decision_due` (the next tick decides, or the daemon is not flying); returns what was
    /// switched.
    pub fn switch(&mut self, decision_due: bool, st: &VehicleState) -> Option<Switched> {
        let (r, request) = self.pending.take_due(decision_due)?;
        self.mission = Arc::new(r.mission);
        self.policy = Arc::new(r.policy);
        Some(Switched {
            destination: self.mission.destination,
            took_ms: r.elapsed.as_secs_f64() * 1e3,
            sweeps: r.sweeps,
            value: StatePoint::of(st).and_then(|s| value_at(&self.policy, s)),
            wind: request.wind,
        })
    }
}

impl Switched {
    /// The `STATUSTEXT` and `NAMED_VALUE_FLOAT`s of the switch, stamped `time_boot_ms`.
    pub fn report(&self, time_boot_ms: u32) -> Vec<Say> {
        let v = self
            .value
            .map_or_else(|| "n/a".to_string(), |v| format!("{v:.2}"));
        // A wind replan keeps the destination: its text names the wind instead (one
        // STATUSTEXT; the time and sweeps are in the values).
        let text = match self.wind {
            Some(f) => format!(
                "replanned: wind {:.2} m/s towards {:.0} deg, V {v}",
                f.speed, f.towards_deg
            ),
            None => format!(
                "replanned: ({:.0}, {:.0}) {:.0} ms, {} sweeps, V {v}",
                self.destination[0], self.destination[1], self.took_ms, self.sweeps
            ),
        };
        let mut says = vec![Say::Info(text)];
        says.extend(
            gcs::replan_values(
                time_boot_ms,
                self.took_ms,
                self.sweeps,
                self.value,
                self.destination,
            )
            .into_iter()
            .map(Say::Gcs),
        );
        says
    }
}

/// The `STATUSTEXT` of a wind replan asked for: the learned free stream and its 1-σ radius
/// (one STATUSTEXT long).
pub fn wind_text(free: FreeStream, se_mps: f64) -> String {
    format!(
        "replanning: wind {:.2} m/s towards {:.0} deg ±{:.2}",
        free.speed, free.towards_deg, se_mps
    )
}

/// The `STATUSTEXT` of a replan with the operator's pinned free stream.
pub fn pinned_text(free: FreeStream) -> String {
    format!(
        "replanning: pinned wind {:.2} m/s towards {:.0} deg",
        free.speed, free.towards_deg
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::mdp::solve::SolverSettings;
    use crate::planning::{plan_mission, Progress};
    use crate::wind::WindRule;
    use std::path::Path;
    use std::time::Duration;

    /// The paper mission planned offline with `rule`.
    pub(crate) fn paper_with(rule: WindRule) -> (Mission, Policy) {
        let m = crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("p.policy");
        let settings = SolverSettings::new(m.rewards.epsilon);
        let p = plan_mission(&m, Some(&rule), settings, &out, Progress::Log)
            .unwrap()
            .0;
        (m, p)
    }

    #[test]
    fn a_wind_replan_is_announced_solved_switched_and_reported_as_one() {
        let (m, p) = paper_with(WindRule::Terrain {
            speed: 0.4,
            towards_deg: 0.0,
        });
        let mut r = Replanning::new(m.clone(), p, None).unwrap();
        let free = FreeStream {
            speed: 0.6,
            towards_deg: 30.0,
        };
        let st = VehicleState::default();
        let says = r.submit_wind(free, 0.05, &st);
        assert_eq!(
            says,
            vec![Say::Info(
                "replanning: wind 0.60 m/s towards 30 deg ±0.05".into()
            )]
        );
        assert!(r.busy());
        // A second while the first runs is refused, and the first is kept.
        let again = r.submit_wind(free, 0.05, &st);
        assert!(matches!(&again[..], [Say::Warn(w)] if w.contains("already running")));
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        let done = rt
            .block_on(async { tokio::time::timeout(Duration::from_secs(300), r.finished()).await })
            .expect("the wind replan finishes within 300 s");
        assert!(r.on_done(done).is_empty());
        assert!(
            r.switch(false, &st).is_none(),
            "no switch before a decision"
        );
        let sw = r.switch(true, &st).expect("switched at the decision");
        assert_eq!(sw.wind, Some(free));
        assert_eq!(sw.destination, m.destination);
        assert_eq!(
            r.policy().meta.wind_rule,
            Some(WindRule::Terrain {
                speed: 0.6,
                towards_deg: 30.0
            })
        );
        assert_eq!(r.mission().destination, m.destination);
        let report = sw.report(7);
        assert!(
            matches!(&report[0], Say::Info(t) if t.starts_with("replanned: wind 0.60 m/s towards 30 deg, V ")),
            "{report:?}"
        );
        assert!(!r.busy());
        // A destination replan after it is not reported as a wind one.
        let says = r.submit(m.destination, &st);
        assert!(matches!(&says[..], [Say::Info(t)] if t.starts_with("replanning to (")));
        let done = rt
            .block_on(async { tokio::time::timeout(Duration::from_secs(300), r.finished()).await })
            .expect("the destination replan finishes within 300 s");
        r.on_done(done);
        assert_eq!(r.switch(true, &st).unwrap().wind, None);
    }

    /// A new destination: a download returns it while it is solved, a second waits for the
    /// solve, and it is switched in without waiting for a decision; one the new plan judges
    /// unreachable from the vehicle is refused after the solve and the plan flown kept.
    #[test]
    fn a_destination_is_switched_in_at_once_and_judged_from_the_vehicle() {
        let (m, p) = paper_with(WindRule::Terrain {
            speed: 0.4,
            towards_deg: 0.0,
        });
        let mut r = Replanning::new(m.clone(), p, None).unwrap();
        let st = VehicleState::default();
        let says = r.submit([-95.0, 45.0], &st);
        assert!(matches!(&says[..], [Say::Info(t)] if t == "replanning to (-95, 45)"));
        assert_eq!(r.destination(), [-95.0, 45.0], "what will be flown");
        assert_eq!(r.current().destination, [-95.0, 45.0]);
        let busy = r.check([-50.0, 0.0]).unwrap_err();
        assert!(busy.reason.contains("already running"), "{busy:?}");
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        let finish = |r: &mut Replanning| {
            rt.block_on(async {
                tokio::time::timeout(Duration::from_secs(300), r.finished()).await
            })
            .expect("the replan finishes within 300 s")
        };
        let done = finish(&mut r);
        assert!(r.on_done(done).is_empty());
        let sw = r
            .switch(false, &st)
            .expect("a destination does not wait for a decision");
        assert_eq!((sw.destination, sw.wind), ([-95.0, 45.0], None));
        assert!(r.check([-50.0, 0.0]).is_ok(), "free again");
        // From the south, the north edge cannot be reached: refused, the plan kept.
        let mut south = VehicleState::default();
        south.position_ned = Some([-80.0, 0.0, -5.0]);
        south.yaw_rad = Some(std::f64::consts::PI);
        south.yaw_rate_rad_s = Some(0.0);
        r.submit([95.0, 0.0], &south);
        let done = finish(&mut r);
        let says = r.on_done(done);
        assert!(
            matches!(&says[..], [Say::Warn(w)] if w.starts_with("replan refused: V -0.7")),
            "{says:?}"
        );
        assert!(r.switch(true, &south).is_none());
        assert_eq!(r.destination(), [-95.0, 45.0]);
        assert_eq!(r.mission().destination, [-95.0, 45.0]);
    }
}
