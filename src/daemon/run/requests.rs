//! The control loop's answers to the ground stations: the mission protocol and repositions
//! (the replanning's), commands (start, resume, abort…) and the parameter protocol.
//!
//! A destination addressed to the vehicle ([`Request::Vehicle`]) is ours while the daemon
//! has the vehicle ([`ControlLoop::claims_destinations`]) and goes on to the flight
//! controller unchanged otherwise.

use super::control_loop::ControlLoop;
use super::queues::Out;
use super::texts::frame_in_use_text;
use crate::daemon::gcs::{self, Request};
use crate::daemon::params::{ParamError, Tunables, NAMES};
use crate::daemon::replanning::Replanning;
use crate::link::dialect::*;
use crate::link::MavHeader;
use crate::pilot::guidance::{Accepted, Command, Output};
use crate::pilot::phase::Phase;

/// Whether a flight is under way (the parameters that must not change in flight are refused).
fn in_flight(phase: Phase) -> bool {
    matches!(phase, Phase::Engaging | Phase::Flying | Phase::Failsafe)
}

impl ControlLoop<'_> {
    /// A request from the ground station `from`.
    pub(in crate::daemon::run) fn on_request(&mut self, from: MavHeader, req: Request) {
        let (tel, _) = self.seen();
        let mut outs = Vec::new();
        // With `--identify` a start flies the identification script.
        let req = match req {
            Request::Command(Command::Start, id) => Request::Command(self.start_command(), id),
            r => r,
        };
        match (&req, &self.frame) {
            (Request::Vehicle(m), _) if self.claims_destinations() => {
                tracing::info!(
                    system = from.system_id,
                    component = from.component_id,
                    "a destination addressed to the vehicle: the daemon's while it flies"
                );
                return self.on_request(from, gcs::claimed(m));
            }
            (Request::Vehicle(m), _) => self.to_fc.send(Out::Forward(from, m.clone())),
            (Request::Mission(m), _) => {
                let now_s = self.epoch.elapsed().as_secs_f64();
                let says = self.plan.on_mission(now_s, &from, m, &tel);
                self.say(says);
            }
            (Request::MissionDenied, _) => self.say(Replanning::denied(&from)),
            (Request::Reposition(m), _) => {
                let says = self.plan.on_reposition(&from, m, &tel);
                self.say(says);
            }
            // A start on a frame that does not check out: refused, saying why; the pilot's
            // vehicle is not asked for anything.
            (
                Request::Command(Command::Start | Command::Resume | Command::Identify, id),
                Err(why),
            ) => {
                tracing::warn!(%why, "start refused: the flight controller's frame");
                outs.push(Output::Warn(format!("no flight: {why}")));
                let r = MavResult::MAV_RESULT_TEMPORARILY_REJECTED;
                self.to_gcs.own(gcs::ack(*id, r, &from));
            }
            // An identification the mission cannot hold the box of: refused, naming the key.
            (Request::Command(Command::Identify, id), Ok(_))
                if self.identification_fits().is_err() =>
            {
                let why = self.identification_fits().err().unwrap_or_default();
                outs.push(Output::Warn(format!("no identification: {why}")));
                self.to_gcs
                    .own(gcs::ack(*id, MavResult::MAV_RESULT_DENIED, &from));
            }
            (Request::Command(Command::Start | Command::Resume | Command::Identify, _), Ok(m)) => {
                if let Some(text) = frame_in_use_text(m, self.site_known()) {
                    self.status(MavSeverity::MAV_SEVERITY_INFO, &text);
                }
                if let Some(text) = &self.resumed {
                    self.status(MavSeverity::MAV_SEVERITY_NOTICE, text);
                }
                self.command_or_parameter(&tel, &from, req, &mut outs);
            }
            _ => self.command_or_parameter(&tel, &from, req, &mut outs),
        }
        self.emit(outs, None);
    }

    /// Whether destinations addressed to the vehicle are ours: while the daemon has the
    /// vehicle (engaging or flying), and while an upload it answered is still in progress
    /// (its items follow its count even if the flight ended meanwhile).
    pub(in crate::daemon::run) fn claims_destinations(&self) -> bool {
        self.guidance.streaming() || self.plan.uploading()
    }

    /// A command or a parameter request (the rest of [`Request`]).
    #[allow(deprecated)] // PING
    fn command_or_parameter(
        &mut self,
        tel: &crate::link::telemetry::VehicleState,
        from: &MavHeader,
        req: Request,
        outs: &mut Vec<Output>,
    ) {
        let flying = in_flight(self.guidance.phase());
        match req {
            Request::Command(cmd, id) => self.ground_command(tel, cmd, id, from, outs),
            // The replanning's (or the flight controller's), handled in `on_request`.
            Request::Mission(_)
            | Request::MissionDenied
            | Request::Reposition(_)
            | Request::Vehicle(_) => {}
            Request::Unsupported(id) => {
                let r = MavResult::MAV_RESULT_UNSUPPORTED;
                self.to_gcs.own(gcs::ack(id, r, from));
            }
            Request::UnknownCommand(command) => self.unknown_command(command, from),
            Request::Invalid(id) => {
                outs.push(Output::Warn(format!(
                    "{id:?} refused: param1 must be 0 (hold) or 1 (resume)"
                )));
                let r = MavResult::MAV_RESULT_DENIED;
                self.to_gcs.own(gcs::ack(id, r, from));
            }
            Request::Ftp(req) => {
                let to = (from.system_id as u8, from.component_id);
                if let Some(m) = crate::daemon::ftp::answer(&req, to) {
                    self.to_gcs.own(m);
                }
            }
            Request::Ping(p) => self.to_gcs.own(gcs::ping_reply(&p, from)),
            Request::Timesync(t) => {
                let now_ns = i64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(i64::MAX);
                self.to_gcs.own(gcs::timesync_reply(&t, now_ns, from));
            }
            Request::Denied(id) => {
                tracing::warn!(
                    ?id,
                    system = from.system_id,
                    "command from a read-only peer denied"
                );
                let r = MavResult::MAV_RESULT_DENIED;
                self.to_gcs.own(gcs::ack(id, r, from));
            }
            Request::ParamSetDenied(name) => {
                let e = ParamError::ReadOnly { name: name.clone() };
                outs.push(Output::Warn(e.to_string()));
                self.echo_param(Tunables::index(&name));
            }
            Request::ParamList => {
                for i in 0..NAMES.len() {
                    self.echo_param(Some(i));
                }
            }
            Request::ParamRead(which) => {
                let i = match which {
                    Ok(i) => Some(i),
                    Err(name) => Tunables::index(&name),
                };
                self.echo_param(i);
            }
            Request::ParamSet(name, value) => self.set_param(&name, value, flying, outs),
        }
    }

    /// A ground station's start, hold, resume or identify: the guidance takes it or
    /// refuses it for now, and the station hears which.
    fn ground_command(
        &mut self,
        tel: &crate::link::telemetry::VehicleState,
        cmd: Command,
        id: MavCmd,
        from: &MavHeader,
        outs: &mut Vec<Output>,
    ) {
        let (a, o) = self.guidance.command(cmd, tel);
        outs.extend(o);
        let result = match a {
            Accepted::Yes => MavResult::MAV_RESULT_ACCEPTED,
            Accepted::Denied => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        };
        tracing::info!(?cmd, ?result, "ground-station command");
        self.to_gcs.own(gcs::ack(id, result, from));
    }

    /// A command id the dialect does not list: `MAV_RESULT_UNSUPPORTED`, acked raw (there is
    /// no `MavCmd` to ack it with).
    fn unknown_command(&self, command: u16, from: &MavHeader) {
        tracing::info!(
            command,
            "a command id the dialect does not list: unsupported"
        );
        self.to_gcs.send(Out::OwnRawAck(crate::link::RawCommandAck {
            command,
            result: MavResult::MAV_RESULT_UNSUPPORTED as u8,
            target_system: from.system_id as u8,
            target_component: from.component_id,
        }));
    }

    /// `PARAM_SET`: the new value echoed, or the current one with the reason it was refused.
    fn set_param(&mut self, name: &str, value: f32, flying: bool, outs: &mut Vec<Output>) {
        match self.tun.set(name, value, flying) {
            Ok(i) => {
                tracing::info!(param = %name, value, "parameter set");
                self.echo_param(Some(i));
            }
            Err(e) => {
                // Refused: the current value is echoed (as ArduPilot does) and the reason
                // goes out as a STATUSTEXT (Output::Warn logs it too).
                outs.push(Output::Warn(e.to_string()));
                self.echo_param(Tunables::index(name));
            }
        }
    }

    /// The `PARAM_VALUE` of parameter `i` (nothing for an unknown one).
    fn echo_param(&self, i: Option<usize>) {
        if let Some(m) = i.and_then(|i| gcs::param_value(&self.tun, i)) {
            self.to_gcs.own(m);
        }
    }
}
