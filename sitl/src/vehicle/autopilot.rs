//! The simulated autopilot's MAVLink side, without I/O: it owns the [`Plant`], answers frames
//! from ground peers (commands, setpoints) and, stepped by the run loop, produces telemetry
//! and event messages. Everything it wants sent goes into an `out` vector as [`Outgoing`].

use super::blimp::{self, BlimpFc};
use super::plant::{Mode, Plant, SimEvent};
use super::station_keeping::{Seen, StationKeeping};
use super::streams::{ids, Streams};
use super::telemetry::{self, Home};
use leeway::link::dialect::*;
use leeway::link::frame::command_long_id;
use leeway::link::{setpoint, Content, Frame, MavHeader, RawCommandAck};
use leeway::pilot::frames::{fc_local_to_geodetic, FrameMap, Geodetic};
use std::net::SocketAddr;

/// A message to send.
// Nearly every payload is a `Msg`; boxing it would allocate per message for nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    Msg(MavMessage),
    /// A `COMMAND_ACK` for a command id the dialect does not list.
    RawAck(RawCommandAck),
}

/// Where to send it.
#[derive(Debug, Clone, PartialEq)]
pub enum Outgoing {
    /// To the peer that asked (command replies).
    To(SocketAddr, Payload),
    /// To every live peer (telemetry, status texts).
    All(Payload),
}

/// Arming refused as by failing pre-arm checks: every arm request (or the first `times`) is
/// answered `MAV_RESULT_FAILED`, as ArduPilot answers a failed arming check, after a
/// `STATUSTEXT` (severity CRITICAL, like ArduPilot's "PreArm: ...") with `text`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArmRefusal {
    pub text: String,
    /// Refuse this many arm requests, then arm; `None`: always refuse.
    pub times: Option<u32>,
}

/// Identity, EKF origin and stream rates.
#[derive(Debug, Clone, PartialEq)]
pub struct AutopilotConfig {
    pub system_id: u8,
    pub component_id: u8,
    /// The EKF origin: its local frame's (0, 0, 0) on the Earth (`--origin`). `None`: the
    /// mission's site anchor at the terrain's height there, or without a site
    /// [`Home::default`] at the mission's (0, 0, 0).
    pub origin: Option<Home>,
    /// Whether the vehicle has GPS. Without (`--no-gps`) it knows no origin, sends no
    /// `GLOBAL_POSITION_INT`, `GPS_GLOBAL_ORIGIN` or `HOME_POSITION` until a
    /// `SET_GPS_GLOBAL_ORIGIN` gives it one (its local frame stays where `origin` says).
    pub gps: bool,
    /// `GPS_GLOBAL_ORIGIN` reported this many metres north of the true origin (a fault
    /// fixture, `--origin-misreport`; 0 for a sound vehicle).
    pub origin_misreport_m: f64,
    pub heartbeat_hz: f64,
    /// Rate of every other streamed message.
    pub telemetry_hz: f64,
    /// Wall-clock Unix time at boot, µs (for `SYSTEM_TIME`).
    pub boot_epoch_us: u64,
    /// Refuse arming (`--refuse-arm`), as a vehicle failing its pre-arm checks.
    pub refuse_arm: Option<ArmRefusal>,
    /// Speak as ArduPilot Blimp with these parameters (`--fc-profile ardupilot-blimp`,
    /// [`super::blimp`]); `None`: leeway's own setpoint contract.
    pub blimp: Option<std::collections::BTreeMap<String, f32>>,
    /// Send no `WIND` and no `WIND_COV` at all (`--no-wind-report`): a flight controller
    /// without a wind estimate.
    pub no_wind_report: bool,
}

impl Default for AutopilotConfig {
    /// System 1, component 1 (the autopilot), default home, 1 Hz heartbeat, 10 Hz telemetry.
    fn default() -> Self {
        AutopilotConfig {
            system_id: 1,
            component_id: 1,
            origin: None,
            gps: true,
            origin_misreport_m: 0.0,
            heartbeat_hz: 1.0,
            telemetry_hz: 10.0,
            boot_epoch_us: 0,
            refuse_arm: None,
            blimp: None,
            no_wind_report: false,
        }
    }
}

/// Counters for the run summary and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AutopilotStats {
    pub setpoints: u64,
    pub setpoints_refused: u64,
    pub commands: u64,
    pub commands_unsupported: u64,
    pub steps: u64,
    /// `ardupilot-blimp`: RC overrides taken and dropped (wrong system id, overrides off),
    /// and position targets dropped (the firmware has no handler for them).
    pub overrides: u64,
    pub overrides_dropped: u64,
    pub setpoints_dropped: u64,
}

/// The autopilot.
pub struct Autopilot<P: Plant> {
    plant: P,
    cfg: AutopilotConfig,
    streams: Streams,
    comm_errors: u64,
    stats: AutopilotStats,
    /// The last setpoint refusal reported, and when (sim s): the same reason is reported at
    /// most once a second, so a companion stuck on a wrong mask cannot flood the link.
    last_refusal: Option<(String, f64)>,
    /// The custom mode number the heartbeat reports (several may fly as one plant mode).
    custom_mode: u32,
    /// Arm requests refused so far under [`AutopilotConfig::refuse_arm`].
    arms_refused: u32,
    /// Where the local frame truly is against the plant's (mission) frame.
    frame: FrameMap,
    /// The EKF origin the vehicle reports (none without GPS until set).
    origin: Option<Geodetic>,
    /// Home: the local position where the vehicle booted.
    home_ned: [f64; 3],
    /// The `ardupilot-blimp` profile's state (none: leeway's contract).
    blimp: Option<BlimpFc>,
    /// The hold on the point where it began, while holding armed (hold mode; LOITER with
    /// `ardupilot-blimp`).
    hold: Option<StationKeeping>,
    /// Still on the mast: never armed yet.
    moored: bool,
}

/// Message id of `MESSAGE_INTERVAL`.
const MESSAGE_INTERVAL_ID: u32 = 244;

/// The `COMMAND_ACK` of `command` to its sender, as a payload to send.
fn ack(command: MavCmd, result: MavResult, to: &MavHeader) -> Payload {
    Payload::Msg(leeway::link::messages::command_ack(command, result, to))
}

impl<P: Plant> Autopilot<P> {
    pub fn new(mut plant: P, cfg: AutopilotConfig) -> Self {
        let streams = Streams::new(cfg.heartbeat_hz, cfg.telemetry_hz);
        let blimp = cfg.blimp.clone().map(BlimpFc::new);
        let custom_mode = match &blimp {
            // Where the firmware's receiver switch puts it 2 s after boot.
            Some(_) => {
                plant.set_mode(blimp::plant_mode(blimp::modes::LOITER));
                blimp::modes::LOITER
            }
            None => telemetry::custom_mode_of(plant.observe().mode),
        };
        let (frame, truth) = frame_of(plant.site(), cfg.origin);
        let home_ned = frame.to_fc(plant.observe().position_ned);
        // Before launch the vehicle is on its mast: it does not move until first armed.
        plant.set_moored(true);
        Autopilot {
            hold: None,
            moored: true,
            frame,
            origin: cfg.gps.then_some(truth),
            home_ned,
            custom_mode,
            arms_refused: 0,
            plant,
            cfg,
            streams,
            comm_errors: 0,
            stats: AutopilotStats::default(),
            last_refusal: None,
            blimp,
        }
    }

    /// The `ardupilot-blimp` profile's RC and parameter state (none for `leeway`).
    pub fn blimp(&self) -> Option<&BlimpFc> {
        self.blimp.as_ref()
    }

    pub fn plant(&self) -> &P {
        &self.plant
    }

    pub fn plant_mut(&mut self) -> &mut P {
        &mut self.plant
    }

    pub fn into_plant(self) -> P {
        self.plant
    }

    pub fn stats(&self) -> AutopilotStats {
        let mut s = self.stats;
        if let Some(b) = &self.blimp {
            (s.overrides, s.overrides_dropped) = (b.taken, b.dropped);
        }
        s
    }

    pub fn config(&self) -> &AutopilotConfig {
        &self.cfg
    }

    /// Bad frames seen by the link, reported in `SYS_STATUS.errors_comm`.
    pub fn set_comm_errors(&mut self, n: u64) {
        self.comm_errors = n;
    }

    /// Advance the plant one step; queue its events as `STATUSTEXT` and the telemetry now due.
    pub fn step(&mut self, out: &mut Vec<Outgoing>) {
        let holding = self.keep_station(out);
        if let Some(b) = &self.blimp {
            // VELOCITY flies the sticks as a ground velocity; given every step, as the
            // firmware's loop reads its RC input every loop. LOITER holds its point
            // (keep_station), or zero velocity while disarmed.
            let now = self.plant.time_s();
            let cmd = match self.custom_mode {
                blimp::modes::VELOCITY => Some(b.command(now)),
                blimp::modes::LOITER if !holding => Some(Default::default()),
                _ => None,
            };
            if let Some(cmd) = cmd {
                self.plant.set_velocity(cmd, now);
            }
        }
        self.plant.step();
        self.stats.steps += 1;
        for ev in self.plant.take_events() {
            let sev = match ev {
                SimEvent::SetpointTimeout | SimEvent::LeftArea { .. } => {
                    MavSeverity::MAV_SEVERITY_WARNING
                }
                SimEvent::Crashed { .. } => MavSeverity::MAV_SEVERITY_CRITICAL,
                SimEvent::Text(_) => MavSeverity::MAV_SEVERITY_INFO,
            };
            out.push(Outgoing::All(Payload::Msg(telemetry::statustext(
                sev,
                &ev.to_string(),
            ))));
        }
        let due = self.streams.due(self.plant.time_s());
        if due.is_empty() {
            return;
        }
        for id in due {
            if let Some(m) = self.telemetry(id) {
                out.push(Outgoing::All(Payload::Msg(m)));
            }
        }
    }

    /// The hold, as a flight controller's LOITER holds: armed in hold mode (LOITER with
    /// `ardupilot-blimp`), station kept on the point and the heading where the hold began
    /// ([`super::station_keeping`]), and a `STATUSTEXT` when the wind beats it or no longer
    /// does. Whether it is holding this step.
    fn keep_station(&mut self, out: &mut Vec<Outgoing>) -> bool {
        let obs = self.plant.observe();
        let in_hold = match self.blimp {
            Some(_) => self.custom_mode == blimp::modes::LOITER,
            None => obs.mode == Mode::Hold,
        };
        if !(in_hold && obs.armed && !obs.crashed) {
            self.hold = None;
            return false;
        }
        let authority = self.plant.surge_authority();
        let hold = self.hold.get_or_insert_with(|| {
            StationKeeping::new(obs.position_ned, obs.attitude_rpy[2], authority)
        });
        let seen = Seen {
            position_ned: obs.position_ned,
            yaw: obs.attitude_rpy[2],
            wind_ne: [obs.wind_ned[0], obs.wind_ned[1]],
        };
        let (targets, news) = hold.targets(&seen, self.plant.dt());
        if let Some(n) = news {
            let sev = match n {
                super::station_keeping::HoldNews::Beaten { .. } => {
                    MavSeverity::MAV_SEVERITY_WARNING
                }
                super::station_keeping::HoldNews::Holding => MavSeverity::MAV_SEVERITY_INFO,
            };
            self.report(sev, n.text(), out);
        }
        match self.blimp {
            // LOITER flies as guided on the plant: the hold's targets are its setpoint.
            Some(_) => self.plant.set_setpoint(targets, obs.time_s),
            None => self.plant.set_hold_targets(targets),
        }
        true
    }

    /// The EKF origin the vehicle reports now.
    pub fn origin(&self) -> Option<Geodetic> {
        self.origin
    }

    /// The message `id` describing the vehicle now, if it is one we produce.
    pub fn telemetry(&self, id: u32) -> Option<MavMessage> {
        let obs = self.plant.observe();
        let local = self.frame.to_fc(obs.position_ned);
        Some(match id {
            ids::WIND | ids::WIND_COV if self.cfg.no_wind_report => return None,
            ids::HEARTBEAT if self.blimp.is_some() => {
                telemetry::heartbeat_in(&obs, self.custom_mode)
            }
            // No airspeed sensor: the firmware's WIND is always this, and it has no WIND_COV.
            ids::WIND if self.blimp.is_some() => telemetry::wind_unmeasured(&obs),
            ids::WIND_COV if self.blimp.is_some() => return None,
            ids::RC_CHANNELS => {
                let b = self.blimp.as_ref()?;
                telemetry::rc_channels(&obs, &b.channels(obs.time_s))
            }
            ids::HEARTBEAT => {
                let reported = match telemetry::mode_of_custom(self.custom_mode) {
                    Some(m) if m == obs.mode => self.custom_mode,
                    _ => telemetry::custom_mode_of(obs.mode),
                };
                telemetry::heartbeat_in(&obs, reported)
            }
            ids::SYS_STATUS => telemetry::sys_status(&obs, self.comm_errors),
            ids::SYSTEM_TIME => telemetry::system_time(&obs, self.cfg.boot_epoch_us),
            ids::ATTITUDE => telemetry::attitude(&obs),
            ids::LOCAL_POSITION_NED => telemetry::local_position_ned(&obs, local),
            ids::GLOBAL_POSITION_INT => {
                let o = self.origin.as_ref()?;
                telemetry::global_position_int(&obs, local, o, self.home_ned[2])
            }
            ids::GPS_GLOBAL_ORIGIN => {
                let o = self.origin.as_ref()?;
                let said = fc_local_to_geodetic(o, [self.cfg.origin_misreport_m, 0.0, 0.0]);
                telemetry::gps_global_origin(&obs, &said)
            }
            ids::HOME_POSITION => {
                telemetry::home_position(&obs, self.origin.as_ref()?, self.home_ned)
            }
            ids::WIND => telemetry::wind(&obs),
            ids::WIND_COV => {
                let alt = match self.frame {
                    FrameMap::Same => self.frame_origin_alt() - local[2],
                    FrameMap::Site { .. } => -obs.position_ned[2],
                };
                telemetry::wind_cov(&obs, alt)
            }
            _ => return None,
        })
    }

    fn for_us(&self, target_system: u8, target_component: u8) -> bool {
        (target_system == 0 || target_system == self.cfg.system_id)
            && (target_component == 0 || target_component == self.cfg.component_id)
    }

    fn report(&mut self, severity: MavSeverity, text: String, out: &mut Vec<Outgoing>) {
        out.push(Outgoing::All(Payload::Msg(telemetry::statustext(
            severity, &text,
        ))));
    }

    /// Answer one frame from `from`.
    pub fn handle(&mut self, from: SocketAddr, frame: &Frame, out: &mut Vec<Outgoing>) {
        match &frame.content {
            Content::Message(MavMessage::COMMAND_LONG(c))
                if self.for_us(c.target_system, c.target_component) =>
            {
                self.command_long(from, &frame.header, c, out);
            }
            Content::Message(MavMessage::COMMAND_INT(c))
                if self.for_us(c.target_system, c.target_component) =>
            {
                self.stats.commands += 1;
                self.stats.commands_unsupported += 1;
                out.push(Outgoing::To(
                    from,
                    ack(c.command, MavResult::MAV_RESULT_UNSUPPORTED, &frame.header),
                ));
            }
            // COMMAND_LONG (76) and COMMAND_INT (75) both hold the command id at payload
            // offset 28 and the targets at 30 and 31.
            Content::Undecodable {
                msg_id: 75 | 76,
                payload,
                ..
            } => {
                let ts = payload.get(30).copied().unwrap_or(0);
                let tc = payload.get(31).copied().unwrap_or(0);
                if self.for_us(ts, tc) {
                    self.stats.commands += 1;
                    self.stats.commands_unsupported += 1;
                    out.push(Outgoing::To(
                        from,
                        Payload::RawAck(RawCommandAck {
                            command: command_long_id(payload),
                            result: MavResult::MAV_RESULT_UNSUPPORTED as u8,
                            target_system: frame.header.system_id as u8,
                            target_component: frame.header.component_id,
                        }),
                    ));
                }
            }
            Content::Message(m)
                if self.blimp.is_some()
                    && self.blimp_message(from, frame.header.system_id as u8, m, out) => {}
            Content::Message(MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp))
                if self.for_us(sp.target_system, sp.target_component) =>
            {
                self.setpoint(sp, out);
            }
            #[allow(deprecated)]
            Content::Message(MavMessage::SET_GPS_GLOBAL_ORIGIN(o))
                if self.for_us(o.target_system, self.cfg.component_id) =>
            {
                self.set_origin(
                    from,
                    Geodetic::from_mavlink(o.latitude, o.longitude, o.altitude),
                    out,
                );
            }
            _ => {}
        }
    }

    /// A message only the `ardupilot-blimp` profile treats its own way: whether it was one.
    fn blimp_message(
        &mut self,
        from: SocketAddr,
        sysid: u8,
        m: &MavMessage,
        out: &mut Vec<Outgoing>,
    ) -> bool {
        let now = self.plant.time_s();
        let Some(b) = self.blimp.as_mut() else {
            return false;
        };
        let (id, comp) = (self.cfg.system_id, self.cfg.component_id);
        let mine = |s: u8, c: u8| (s == 0 || s == id) && (c == 0 || c == comp);
        match m {
            // No handler in the firmware: dropped without a word.
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(_)
            | MavMessage::SET_POSITION_TARGET_GLOBAL_INT(_)
            | MavMessage::SET_ATTITUDE_TARGET(_) => {
                self.stats.setpoints_dropped += 1;
            }
            MavMessage::RC_CHANNELS_OVERRIDE(r) if mine(r.target_system, r.target_component) => {
                b.take_override(sysid, blimp::override_channels(r), now);
            }
            MavMessage::PARAM_REQUEST_READ(p) if mine(p.target_system, p.target_component) => {
                let name = telemetry::param_name(&p.param_id);
                let found = if p.param_index >= 0 {
                    b.params().iter().enumerate().nth(p.param_index as usize)
                } else {
                    b.params()
                        .iter()
                        .enumerate()
                        .find(|(_, (k, _))| **k == name)
                };
                // An unknown name gets no reply at all, as the firmware's.
                if let Some((i, (k, v))) = found {
                    let n = b.params().len();
                    out.push(Outgoing::To(
                        from,
                        Payload::Msg(telemetry::param_value(k, *v, i, n)),
                    ));
                }
            }
            MavMessage::PARAM_REQUEST_LIST(p) if mine(p.target_system, p.target_component) => {
                let n = b.params().len();
                for (i, (k, v)) in b.params().iter().enumerate() {
                    out.push(Outgoing::To(
                        from,
                        Payload::Msg(telemetry::param_value(k, *v, i, n)),
                    ));
                }
            }
            MavMessage::PARAM_SET(p) if mine(p.target_system, p.target_component) => {
                let name = telemetry::param_name(&p.param_id);
                if b.set_param(&name, p.param_value) {
                    let n = b.params().len();
                    if let Some((i, (k, v))) = b
                        .params()
                        .iter()
                        .enumerate()
                        .find(|(_, (k, _))| **k == name)
                    {
                        out.push(Outgoing::All(Payload::Msg(telemetry::param_value(
                            k, *v, i, n,
                        ))));
                    }
                }
            }
            _ => return false,
        }
        true
    }

    /// The altitude of the true origin of the local frame (without a site: the configured
    /// or default origin's).
    fn frame_origin_alt(&self) -> f64 {
        match self.frame {
            FrameMap::Site { origin, .. } => origin.alt_m,
            FrameMap::Same => self.cfg.origin.unwrap_or_default().alt_msl_m,
        }
    }

    /// `SET_GPS_GLOBAL_ORIGIN`: taken only by a vehicle that has no origin (as ArduPilot's
    /// EKF, which keeps the origin its GPS set), then sent back as `GPS_GLOBAL_ORIGIN`.
    fn set_origin(&mut self, from: SocketAddr, o: Geodetic, out: &mut Vec<Outgoing>) {
        if self.origin.is_some() || !o.is_valid() {
            let why = if o.is_valid() {
                "origin already set"
            } else {
                "invalid origin"
            };
            self.report(
                MavSeverity::MAV_SEVERITY_WARNING,
                format!("SET_GPS_GLOBAL_ORIGIN ignored: {why}"),
                out,
            );
            return;
        }
        self.origin = Some(o);
        self.report(MavSeverity::MAV_SEVERITY_INFO, "EKF origin set".into(), out);
        if let Some(m) = self.telemetry(ids::GPS_GLOBAL_ORIGIN) {
            out.push(Outgoing::To(from, Payload::Msg(m)));
        }
    }

    fn setpoint(&mut self, msg: &SET_POSITION_TARGET_LOCAL_NED_DATA, out: &mut Vec<Outgoing>) {
        let now = self.plant.time_s();
        match setpoint::decode(msg) {
            Ok(mut sp) => {
                // The z target is in the FC's local frame; the plant flies the mission's.
                sp.z_ned_m = self.frame.z_to_mission(sp.z_ned_m);
                self.stats.setpoints += 1;
                self.plant.set_setpoint(sp, now);
            }
            Err(e) => {
                self.stats.setpoints_refused += 1;
                let text = e.to_string();
                let repeat = matches!(&self.last_refusal,
                    Some((t, at)) if *t == text && now - at < 1.0);
                if !repeat {
                    self.last_refusal = Some((text.clone(), now));
                    self.report(MavSeverity::MAV_SEVERITY_WARNING, text, out);
                }
            }
        }
    }

    /// A COMMAND_LONG answered by the handler of its command, then acknowledged; the
    /// message request alone answers twice (the ACK, then the message, as ArduPilot does).
    fn command_long(
        &mut self,
        from: SocketAddr,
        sender: &MavHeader,
        c: &COMMAND_LONG_DATA,
        out: &mut Vec<Outgoing>,
    ) {
        self.stats.commands += 1;
        let result = match c.command {
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => self.arm_disarm(c.param1, out),
            MavCmd::MAV_CMD_DO_SET_MODE if self.blimp.is_some() => {
                self.set_blimp_mode(c.param2, out)
            }
            MavCmd::MAV_CMD_DO_SET_MODE => self.set_custom_mode(c.param1, c.param2, out),
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => self.set_message_interval(c.param1, c.param2),
            MavCmd::MAV_CMD_REQUEST_MESSAGE => match self.requested_message(c.param1, c.param2) {
                Some(m) => {
                    out.push(Outgoing::To(
                        from,
                        ack(c.command, MavResult::MAV_RESULT_ACCEPTED, sender),
                    ));
                    out.push(Outgoing::To(from, Payload::Msg(m)));
                    return;
                }
                None => MavResult::MAV_RESULT_DENIED,
            },
            _ => {
                self.stats.commands_unsupported += 1;
                MavResult::MAV_RESULT_UNSUPPORTED
            }
        };
        out.push(Outgoing::To(from, ack(c.command, result, sender)));
    }

    /// MAV_CMD_COMPONENT_ARM_DISARM: param1 1 arms (unless the configured refusal still
    /// holds), 0 disarms, anything else is denied; the first arming leaves the mast.
    fn arm_disarm(&mut self, param1: f32, out: &mut Vec<Outgoing>) -> MavResult {
        let arm = if param1 == 1.0 {
            Some(true)
        } else if param1 == 0.0 {
            Some(false)
        } else {
            None
        };
        let refusal = self
            .cfg
            .refuse_arm
            .as_ref()
            .filter(|r| arm == Some(true) && r.times.is_none_or(|n| self.arms_refused < n));
        match (arm, refusal) {
            (Some(true), Some(r)) => {
                let text = r.text.clone();
                self.arms_refused += 1;
                self.report(MavSeverity::MAV_SEVERITY_CRITICAL, text, out);
                MavResult::MAV_RESULT_FAILED
            }
            (None, _) => MavResult::MAV_RESULT_DENIED,
            (Some(arm), _) => match self.plant.set_armed(arm) {
                Ok(()) => {
                    if arm && self.moored {
                        // Off the mast at the first arming, for good.
                        self.moored = false;
                        self.plant.set_moored(false);
                    }
                    let text = if arm { "armed" } else { "disarmed" };
                    self.report(MavSeverity::MAV_SEVERITY_INFO, text.into(), out);
                    MavResult::MAV_RESULT_ACCEPTED
                }
                Err(why) => {
                    self.report(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!("arming refused: {why}"),
                        out,
                    );
                    MavResult::MAV_RESULT_FAILED
                }
            },
        }
    }

    /// MAV_CMD_DO_SET_MODE on the Blimp firmware: param2 one of its mode numbers.
    fn set_blimp_mode(&mut self, param2: f32, out: &mut Vec<Outgoing>) -> MavResult {
        let n = param2 as u32;
        match blimp::mode_name(n).filter(|_| param2.fract() == 0.0 && param2 >= 0.0) {
            Some(name) => {
                self.plant.set_mode(blimp::plant_mode(n));
                self.custom_mode = n;
                self.report(MavSeverity::MAV_SEVERITY_INFO, format!("mode {name}"), out);
                MavResult::MAV_RESULT_ACCEPTED
            }
            None => {
                self.report(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    format!("No such mode {param2}"),
                    out,
                );
                MavResult::MAV_RESULT_FAILED
            }
        }
    }

    /// MAV_CMD_DO_SET_MODE on our own firmware: the custom-mode flag in param1 and one of
    /// the custom modes 1, 2 or 3 in param2.
    fn set_custom_mode(&mut self, param1: f32, param2: f32, out: &mut Vec<Outgoing>) -> MavResult {
        let custom = (param1 as u32) & 1 != 0; // MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        match telemetry::mode_of_custom(param2 as u32) {
            Some(mode) if custom && param2.fract() == 0.0 => {
                self.plant.set_mode(mode);
                self.custom_mode = param2 as u32;
                let name = match (mode, self.custom_mode) {
                    (Mode::Hold, telemetry::custom_mode::MANUAL) => "mode MANUAL",
                    (Mode::Hold, _) => "mode LOITER (hold)",
                    (Mode::Guided, _) => "mode VELOCITY (guided)",
                };
                self.report(MavSeverity::MAV_SEVERITY_INFO, name.into(), out);
                MavResult::MAV_RESULT_ACCEPTED
            }
            _ => {
                self.report(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    format!("mode {param2} refused: use custom mode 1, 2 or 3"),
                    out,
                );
                MavResult::MAV_RESULT_DENIED
            }
        }
    }

    /// MAV_CMD_SET_MESSAGE_INTERVAL: the stream of message id param1 every param2 µs.
    fn set_message_interval(&mut self, param1: f32, param2: f32) -> MavResult {
        let now = self.plant.time_s();
        if param1 >= 0.0
            && param1.fract() == 0.0
            && self
                .streams
                .set_interval_us(param1 as u32, param2 as f64, now)
        {
            MavResult::MAV_RESULT_ACCEPTED
        } else {
            MavResult::MAV_RESULT_DENIED
        }
    }

    /// MAV_CMD_REQUEST_MESSAGE: the message of id param1 (`None`: one we do not send).
    fn requested_message(&self, param1: f32, param2: f32) -> Option<MavMessage> {
        let whole = |v: f32| v >= 0.0 && v.fract() == 0.0;
        if param1 == MESSAGE_INTERVAL_ID as f32 {
            // MESSAGE_INTERVAL for the message id in param2 (the replacement of
            // the deprecated MAV_CMD_GET_MESSAGE_INTERVAL).
            let of = param2 as u32;
            (whole(param2) && self.streams.knows(of)).then(|| {
                MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                    interval_us: self.streams.interval_us(of),
                    message_id: of as u16,
                })
            })
        } else if whole(param1) {
            self.telemetry(param1 as u32)
        } else {
            None
        }
    }
}

/// The local frame of a vehicle whose plant flies in the frame of `site` (and the ground's
/// height at its anchor), its EKF origin `origin` (`None`: the anchor at that ground; without
/// a site the default origin at the plant's (0, 0, 0)), and the origin as a point.
pub fn frame_of(
    site: Option<(leeway::mission::Site, f64)>,
    origin: Option<Home>,
) -> (FrameMap, Geodetic) {
    match site {
        None => (FrameMap::Same, origin.unwrap_or_default().geodetic()),
        Some((site, ground)) => {
            let o = origin.map(|h| h.geodetic()).unwrap_or(Geodetic {
                lat_deg: site.lat_deg,
                lon_deg: site.lon_deg,
                alt_m: ground,
            });
            (FrameMap::Site { site, origin: o }, o)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::kinematic_plant::KinematicPlant;
    use super::*;
    use leeway::link::MavlinkVersion;

    fn peer() -> SocketAddr {
        "127.0.0.1:14551".parse().unwrap()
    }

    fn gcs() -> MavHeader {
        MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        }
    }

    fn frame(msg: MavMessage) -> Frame {
        Frame {
            header: gcs(),
            version: MavlinkVersion::V2,
            signed: false,
            content: Content::Message(msg),
            raw: Vec::new(),
        }
    }

    fn cmd(command: MavCmd, p1: f32, p2: f32) -> Frame {
        frame(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p1,
            param2: p2,
            command,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }))
    }

    fn acks(out: &[Outgoing]) -> Vec<(MavCmd, MavResult)> {
        out.iter()
            .filter_map(|o| match o {
                Outgoing::To(_, Payload::Msg(MavMessage::COMMAND_ACK(a))) => {
                    Some((a.command, a.result))
                }
                _ => None,
            })
            .collect()
    }

    fn texts(out: &[Outgoing]) -> Vec<String> {
        out.iter()
            .filter_map(|o| match o {
                Outgoing::All(Payload::Msg(MavMessage::STATUSTEXT(s))) => {
                    Some(s.text.to_str().unwrap_or("").to_string())
                }
                _ => None,
            })
            .collect()
    }

    fn autopilot() -> Autopilot<KinematicPlant> {
        Autopilot::new(
            KinematicPlant::new(0.0, 0.0, 5.0, 0.0, [0.0; 3]),
            AutopilotConfig::default(),
        )
    }

    #[test]
    fn arm_mode_and_setpoint_turn_the_vehicle() {
        let mut ap = autopilot();
        let mut out = Vec::new();
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
            &mut out,
        );
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 2.0),
            &mut out,
        );
        assert_eq!(
            acks(&out),
            vec![
                (
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                    MavResult::MAV_RESULT_ACCEPTED
                ),
                (MavCmd::MAV_CMD_DO_SET_MODE, MavResult::MAV_RESULT_ACCEPTED),
            ]
        );
        let sp = setpoint::encode(
            &setpoint::BodySetpoint {
                surge_mps: 1.0,
                yaw_rate_rad_s: 0.1,
                z_ned_m: -5.0,
            },
            0,
            1,
            1,
        );
        for _ in 0..250 {
            ap.handle(
                peer(),
                &frame(MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp.clone())),
                &mut out,
            );
            ap.step(&mut out);
        }
        let obs = ap.plant().observe();
        assert!((obs.body_rates[2] - 0.1).abs() < 0.01, "{obs:?}");
        assert_eq!(ap.stats().setpoints, 250);
        let MavMessage::HEARTBEAT(hb) = ap.telemetry(ids::HEARTBEAT).unwrap() else {
            panic!()
        };
        assert_eq!(hb.custom_mode, 2);
        assert_eq!(hb.system_status, MavState::MAV_STATE_ACTIVE);
    }

    #[test]
    fn refuses_arming_as_failing_pre_arm_checks_then_arms_when_they_pass() {
        let cfg = AutopilotConfig {
            refuse_arm: Some(ArmRefusal {
                text: "PreArm: Compass not calibrated".into(),
                times: Some(2),
            }),
            ..AutopilotConfig::default()
        };
        let mut ap = Autopilot::new(KinematicPlant::new(0.0, 0.0, 5.0, 0.0, [0.0; 3]), cfg);
        let arm = cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0);
        let disarm = cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0);
        let mut out = Vec::new();
        for _ in 0..2 {
            ap.handle(peer(), &arm, &mut out);
        }
        // Disarming is never refused.
        ap.handle(peer(), &disarm, &mut out);
        ap.handle(peer(), &arm, &mut out);
        let results: Vec<MavResult> = acks(&out).into_iter().map(|a| a.1).collect();
        assert_eq!(
            results,
            vec![
                MavResult::MAV_RESULT_FAILED,
                MavResult::MAV_RESULT_FAILED,
                MavResult::MAV_RESULT_ACCEPTED,
                MavResult::MAV_RESULT_ACCEPTED
            ]
        );
        let t = texts(&out);
        assert_eq!(&t[..2], ["PreArm: Compass not calibrated"; 2]);
        // The text comes before its ack, as ArduPilot sends them.
        let first_text = out
            .iter()
            .position(|o| matches!(o, Outgoing::All(Payload::Msg(MavMessage::STATUSTEXT(_)))));
        let first_ack = out
            .iter()
            .position(|o| matches!(o, Outgoing::To(_, Payload::Msg(MavMessage::COMMAND_ACK(_)))));
        assert!(first_text < first_ack);
        assert!(ap.plant().observe().armed);
    }

    #[test]
    fn manual_is_reported_as_manual_and_flown_as_hold() {
        let mut ap = autopilot();
        let mut out = Vec::new();
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 1.0),
            &mut out,
        );
        assert_eq!(
            acks(&out),
            vec![(MavCmd::MAV_CMD_DO_SET_MODE, MavResult::MAV_RESULT_ACCEPTED)]
        );
        assert_eq!(ap.plant().observe().mode, Mode::Hold);
        let MavMessage::HEARTBEAT(hb) = ap.telemetry(ids::HEARTBEAT).unwrap() else {
            panic!()
        };
        assert_eq!(hb.custom_mode, 1);
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 3.0),
            &mut out,
        );
        let MavMessage::HEARTBEAT(hb) = ap.telemetry(ids::HEARTBEAT).unwrap() else {
            panic!()
        };
        assert_eq!(hb.custom_mode, 3);
    }

    #[test]
    fn refuses_bad_modes_and_unknown_commands_loudly() {
        let mut ap = autopilot();
        let mut out = Vec::new();
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 4.0),
            &mut out,
        );
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_NAV_TAKEOFF, 0.0, 0.0),
            &mut out,
        );
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 2.0, 0.0),
            &mut out,
        );
        assert_eq!(
            acks(&out),
            vec![
                (MavCmd::MAV_CMD_DO_SET_MODE, MavResult::MAV_RESULT_DENIED),
                (
                    MavCmd::MAV_CMD_NAV_TAKEOFF,
                    MavResult::MAV_RESULT_UNSUPPORTED
                ),
                (
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                    MavResult::MAV_RESULT_DENIED
                ),
            ]
        );
        assert!(texts(&out)[0].contains("refused"));
        // A command addressed to another system is not ours to answer.
        let mut other = cmd(MavCmd::MAV_CMD_NAV_TAKEOFF, 0.0, 0.0);
        if let Content::Message(MavMessage::COMMAND_LONG(c)) = &mut other.content {
            c.target_system = 7;
        }
        out.clear();
        ap.handle(peer(), &other, &mut out);
        assert!(out.is_empty());
        // An id the dialect does not know gets a raw UNSUPPORTED ack.
        let mut payload = vec![0u8; 33];
        payload[28..30].copy_from_slice(&65000u16.to_le_bytes());
        payload[30] = 1;
        let f = Frame {
            content: Content::Undecodable {
                msg_id: 76,
                payload,
                reason: "invalid enum".into(),
            },
            ..frame(MavMessage::HEARTBEAT(Default::default()))
        };
        ap.handle(peer(), &f, &mut out);
        assert_eq!(
            out,
            vec![Outgoing::To(
                peer(),
                Payload::RawAck(RawCommandAck {
                    command: 65000,
                    result: 3,
                    target_system: 255,
                    target_component: 190
                })
            )]
        );
    }

    #[test]
    fn wrong_setpoints_are_reported_once_a_second() {
        let mut ap = autopilot();
        let mut out = Vec::new();
        let mut sp = setpoint::encode(
            &setpoint::BodySetpoint {
                surge_mps: 1.0,
                yaw_rate_rad_s: 0.1,
                z_ned_m: -5.0,
            },
            0,
            1,
            1,
        );
        sp.coordinate_frame = MavFrame::MAV_FRAME_LOCAL_NED;
        for _ in 0..100 {
            // 2 s of sim time at 50 Hz
            ap.handle(
                peer(),
                &frame(MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp.clone())),
                &mut out,
            );
            ap.plant_mut().step();
        }
        let t = texts(&out);
        assert_eq!(t.len(), 2, "{t:?}");
        assert!(t[0].contains("frame 1 refused"), "{t:?}");
        assert_eq!(ap.stats().setpoints_refused, 100);
        assert_eq!(ap.stats().setpoints, 0);
    }

    /// A plant on a site (ground 0 m AMSL there) at mission (10, 20), 5 m up; the EKF origin
    /// 300 m north, 200 m east of the anchor and 30 m lower.
    fn on_a_site(gps: bool) -> (Autopilot<KinematicPlant>, Geodetic) {
        let site = leeway::mission::Site {
            lat_deg: -35.363261,
            lon_deg: 149.165230,
        };
        let (lat_deg, lon_deg) = site.to_geodetic([300.0, 200.0]);
        let origin = Home {
            lat_deg,
            lon_deg,
            alt_msl_m: -30.0,
        };
        let mut plant = KinematicPlant::new(10.0, 20.0, 5.0, 0.0, [0.0; 3]);
        plant.site = Some((site, 0.0));
        let cfg = AutopilotConfig {
            origin: Some(origin),
            gps,
            ..AutopilotConfig::default()
        };
        (Autopilot::new(plant, cfg), origin.geodetic())
    }

    #[test]
    fn an_offset_origin_moves_the_local_frame_and_the_global_messages_agree() {
        use leeway::pilot::frames::{fc_local_to_geodetic, geodetic_to_fc_local};
        let (mut ap, origin) = on_a_site(true);
        let Some(MavMessage::LOCAL_POSITION_NED(l)) = ap.telemetry(ids::LOCAL_POSITION_NED) else {
            panic!()
        };
        // Relative to the origin (ArduPilot's flat earth: within 0.4 % of the plane's).
        assert!(
            (l.x as f64 + 290.0).abs() < 1.2 && (l.y as f64 + 180.0).abs() < 0.8,
            "{l:?}"
        );
        assert!(
            (l.z as f64 + 35.0).abs() < 1e-4,
            "5 m AMSL is 35 m above the origin"
        );
        let Some(MavMessage::GLOBAL_POSITION_INT(g)) = ap.telemetry(ids::GLOBAL_POSITION_INT)
        else {
            panic!()
        };
        let fc = geodetic_to_fc_local(&origin, &Geodetic::from_mavlink(g.lat, g.lon, g.alt));
        assert!((fc[0] - l.x as f64).abs() < 0.02 && (fc[1] - l.y as f64).abs() < 0.02);
        assert_eq!(g.alt, 5_000, "mm AMSL");
        let mut out = Vec::new();
        for id in [ids::GPS_GLOBAL_ORIGIN, ids::HOME_POSITION] {
            ap.handle(
                peer(),
                &cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, id as f32, 0.0),
                &mut out,
            );
        }
        assert!(acks(&out)
            .iter()
            .all(|a| a.1 == MavResult::MAV_RESULT_ACCEPTED));
        let got: Vec<&MavMessage> = out
            .iter()
            .filter_map(|o| match o {
                Outgoing::To(_, Payload::Msg(m)) if !matches!(m, MavMessage::COMMAND_ACK(_)) => {
                    Some(m)
                }
                _ => None,
            })
            .collect();
        let [MavMessage::GPS_GLOBAL_ORIGIN(o), MavMessage::HOME_POSITION(h)] = got[..] else {
            panic!("{got:?}")
        };
        assert_eq!((o.latitude, o.longitude, o.altitude), origin.to_mavlink());
        // Home: where it booted, its local position carried along, its point the origin's
        // offset by it.
        assert_eq!((h.x, h.y, h.z), (l.x, l.y, l.z));
        let home = fc_local_to_geodetic(&origin, [h.x as f64, h.y as f64, h.z as f64]);
        assert_eq!(
            (h.latitude, h.longitude),
            (home.to_mavlink().0, home.to_mavlink().1)
        );
        // A setpoint's z is in the FC's frame: 40 m above the origin is 10 m AMSL.
        let sp = leeway::link::setpoint::encode(
            &leeway::link::setpoint::BodySetpoint {
                surge_mps: 0.0,
                yaw_rate_rad_s: 0.0,
                z_ned_m: -40.0,
            },
            0,
            1,
            1,
        );
        ap.handle(
            peer(),
            &frame(MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp)),
            &mut out,
        );
        assert!((ap.plant().observe().setpoint.z_ned_m + 10.0).abs() < 1e-4);
        // An origin is not overwritten.
        out.clear();
        #[allow(deprecated)]
        let set = MavMessage::SET_GPS_GLOBAL_ORIGIN(SET_GPS_GLOBAL_ORIGIN_DATA {
            latitude: 1,
            longitude: 1,
            altitude: 0,
            target_system: 1,
            time_usec: 0,
        });
        ap.handle(peer(), &frame(set), &mut out);
        assert_eq!(ap.origin(), Some(origin));
        assert!(texts(&out)[0].contains("ignored: origin already set"));
    }

    #[test]
    fn without_gps_there_is_no_origin_until_one_is_set() {
        let (mut ap, origin) = on_a_site(false);
        assert!(ap.telemetry(ids::LOCAL_POSITION_NED).is_some());
        for id in [
            ids::GLOBAL_POSITION_INT,
            ids::GPS_GLOBAL_ORIGIN,
            ids::HOME_POSITION,
        ] {
            assert!(ap.telemetry(id).is_none(), "{id}");
        }
        let mut out = Vec::new();
        ap.handle(
            peer(),
            &cmd(
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                ids::GPS_GLOBAL_ORIGIN as f32,
                0.0,
            ),
            &mut out,
        );
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
        let (latitude, longitude, altitude) = origin.to_mavlink();
        #[allow(deprecated)]
        let set = MavMessage::SET_GPS_GLOBAL_ORIGIN(SET_GPS_GLOBAL_ORIGIN_DATA {
            latitude,
            longitude,
            altitude,
            target_system: 1,
            time_usec: 0,
        });
        out.clear();
        ap.handle(peer(), &frame(set), &mut out);
        assert_eq!(texts(&out), vec!["EKF origin set".to_string()]);
        assert!(matches!(
            out.last(),
            Some(Outgoing::To(
                _,
                Payload::Msg(MavMessage::GPS_GLOBAL_ORIGIN(_))
            ))
        ));
        assert!(ap.telemetry(ids::GLOBAL_POSITION_INT).is_some());
    }

    #[test]
    fn message_interval_and_request_message() {
        let mut ap = autopilot();
        let mut out = Vec::new();
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, ids::WIND as f32, -1.0),
            &mut out,
        );
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, 9999.0, 1000.0),
            &mut out,
        );
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, ids::WIND as f32, 0.0),
            &mut out,
        );
        let a = acks(&out);
        assert_eq!(a[0].1, MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(a[1].1, MavResult::MAV_RESULT_DENIED);
        assert_eq!(a[2].1, MavResult::MAV_RESULT_ACCEPTED);
        assert!(matches!(
            out.last(),
            Some(Outgoing::To(_, Payload::Msg(MavMessage::WIND(_))))
        ));
        out.clear();
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, 244.0, ids::ATTITUDE as f32),
            &mut out,
        );
        assert_eq!(
            out.last(),
            Some(&Outgoing::To(
                peer(),
                Payload::Msg(MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                    interval_us: 100_000,
                    message_id: ids::ATTITUDE as u16
                }))
            ))
        );
        out.clear();
        for _ in 0..100 {
            ap.step(&mut out);
        }
        let winds = out
            .iter()
            .filter(|o| matches!(o, Outgoing::All(Payload::Msg(MavMessage::WIND(_)))))
            .count();
        let atts = out
            .iter()
            .filter(|o| matches!(o, Outgoing::All(Payload::Msg(MavMessage::ATTITUDE(_)))))
            .count();
        assert_eq!(winds, 0);
        assert_eq!(atts, 21); // at the first step, then at 0.1, 0.2, ..., 2.0 s
    }

    #[test]
    fn crash_is_announced_and_heartbeat_says_emergency() {
        let mut ap = autopilot();
        let mut out = Vec::new();
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
            &mut out,
        );
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 2.0),
            &mut out,
        );
        let sp = setpoint::encode(
            &setpoint::BodySetpoint {
                surge_mps: 0.0,
                yaw_rate_rad_s: 0.0,
                z_ned_m: 5.0, // below ground
            },
            0,
            1,
            1,
        );
        out.clear();
        for _ in 0..1000 {
            ap.handle(
                peer(),
                &frame(MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp.clone())),
                &mut out,
            );
            ap.step(&mut out);
        }
        assert!(texts(&out).iter().any(|t| t.starts_with("CRASH")));
        let MavMessage::HEARTBEAT(hb) = ap.telemetry(ids::HEARTBEAT).unwrap() else {
            panic!()
        };
        assert_eq!(hb.system_status, MavState::MAV_STATE_EMERGENCY);
        out.clear();
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
            &mut out,
        );
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_FAILED);
    }

    #[test]
    fn leaving_the_area_and_setpoint_timeout_are_announced() {
        let mut plant = KinematicPlant::new(0.0, 0.0, 5.0, 0.0, [0.0; 3]);
        plant.half_size = 2.0;
        let mut ap = Autopilot::new(plant, AutopilotConfig::default());
        let mut out = Vec::new();
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
            &mut out,
        );
        ap.handle(
            peer(),
            &cmd(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 2.0),
            &mut out,
        );
        let sp = setpoint::encode(
            &setpoint::BodySetpoint {
                surge_mps: 1.0,
                yaw_rate_rad_s: 0.0,
                z_ned_m: -5.0,
            },
            0,
            1,
            1,
        );
        ap.handle(
            peer(),
            &frame(MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp)),
            &mut out,
        );
        out.clear();
        // One setpoint, then silence: 10 s of sim time at 50 Hz.
        for _ in 0..500 {
            ap.step(&mut out);
        }
        let t = texts(&out);
        assert!(t.iter().any(|s| s == "setpoint timeout: holding"), "{t:?}");
        assert!(
            t.iter().any(|s| s.starts_with("left mission area at x=2.")),
            "{t:?}"
        );
    }
}
