//! PURE: the series the fits need, read from a tlog's bytes.
//!
//! A tlog (the daemon's `--tlog`, a ground station's, MAVProxy's) records the companion's
//! setpoints and the flight controller's telemetry in the order they crossed the link. The
//! fits need each response beside the command in force when it was measured, on the
//! vehicle's clock — not the tlog's wall-clock stamps, which run 20 times slower than the
//! vehicle in an accelerated SITL. So every `ATTITUDE` and every `LOCAL_POSITION_NED` (stamped
//! `time_boot_ms` by the flight controller) becomes a [`Sample`] with the newest setpoint
//! logged before it as its command, while that setpoint is fresh: a setpoint older than
//! [`STALE_S`] of vehicle time (the companion stopped commanding: a hold, a pilot's takeover,
//! a lost link) ends the segment rather than being taken as still asked for.
//!
//! The commands are the `leeway` profile's `SET_POSITION_TARGET_LOCAL_NED`
//! ([`crate::link::setpoint`]): body-frame surge `vx` (air-relative), `yaw_rate`, and the
//! local NED height target `z`. A log without one is read as the `ardupilot-blimp` profile's
//! `RC_CHANNELS_OVERRIDE` sticks ([`super::sticks`]), scaled by the flight controller's
//! parameters (its `PARAM_VALUE`s in the log, or stated): the yaw stick a yaw rate, the pitch
//! stick a body-forward ground velocity (less the logged wind on the heading, an airspeed),
//! and only while the flight controller reports VELOCITY mode (in any other mode the sticks
//! mean something else). The throttle is a climb rate the daemon's height loop chose, not a
//! height target, so an override log gives no climb series ([`Series::height_targets`]).
//!
//! Three series come out ([`Series`]):
//! - yaw rate: the setpoint's `yaw_rate` against `ATTITUDE.yawspeed`, deg/s;
//! - surge through the air: the setpoint's `vx` against the ground velocity of
//!   `LOCAL_POSITION_NED` minus the newest wind the log gives (`WIND_COV`'s velocity of the
//!   air, or ArduPilot's `WIND` direction-from and speed), projected on the heading of the
//!   newest `ATTITUDE`, m/s. Without a logged wind there is no air-relative surge: the series
//!   stays empty and the fit says why ([`Series::wind_messages`]);
//! - climb: the setpoint's height target (`-z`) against the climb rate (`-vz`, minus the
//!   logged vertical wind where one is given) and the height (`-z`), m and m/s.

use super::series::Sample;
use super::sticks::{scaling, StickScaling};
use crate::fc::ardupilot::{FcParams, VELOCITY};
use crate::link::dialect::{MavMessage, MavType};
use crate::link::frame::{parse_datagram, Content};
use crate::link::tlog::read_tlog;
use crate::link::MavHeader;

/// Vehicle seconds after which a setpoint no longer counts as the command in force: a few
/// periods of the slowest setpoint stream the daemon sends (`setpoint_hz` ≥ 2).
pub const STALE_S: f64 = 1.5;

/// How far the flight controller's clock may step back between two kinds of message (an
/// `ATTITUDE` and a `LOCAL_POSITION_NED` sampled a few milliseconds apart) before it counts as a
/// restart, seconds.
const RESTART_S: f64 = 1.0;

/// One climb instant: the height asked, the height and the climb rate measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClimbSample {
    /// Flight-controller seconds since boot.
    pub t: f64,
    /// The height target in force, metres up from the local origin.
    pub target_m: f64,
    /// The height, metres up.
    pub height_m: f64,
    /// The climb rate through the air (ground climb where no vertical wind is logged), m/s up.
    pub climb_mps: f64,
}

/// What a tlog holds for the fits.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Yaw-rate command and response, deg/s.
    pub yaw: Vec<Sample>,
    /// Surge command and air-relative surge, m/s (empty without a logged wind).
    pub surge: Vec<Sample>,
    /// The yaw-rate command in force against the air-relative sway (m/s to starboard) and,
    /// at the same instants, against the newest yaw rate measured (deg/s): the two series
    /// [`super::sway`] pairs hold by hold (empty without a logged wind).
    pub sway: Vec<Sample>,
    pub sway_rate: Vec<Sample>,
    pub climb: Vec<ClimbSample>,
    /// Records read, setpoints among them, and wind messages (`WIND`, `WIND_COV`).
    pub records: usize,
    pub setpoints: usize,
    pub wind_messages: usize,
    /// Whether the climb is through the air (a vertical wind was logged) or over the ground.
    pub vertical_wind_logged: bool,
    /// Whether the commands carry a height target (setpoints do; the RC overrides' throttle
    /// is a climb rate, and the climb series is then empty).
    pub height_targets: bool,
    /// The RC overrides read as commands (0 when the log has setpoints).
    pub overrides: usize,
    /// Why an override log has no surge command (its pitch stick cannot be scaled).
    pub surge_unscaled: Option<String>,
}

/// The newest setpoint and when (in vehicle time) it was refreshed.
#[derive(Debug, Clone, Copy)]
struct InForce {
    yaw_rate_deg_s: f64,
    surge_mps: f64,
    target_m: f64,
    refreshed_at: Option<f64>,
}

/// Where the commands come from.
enum Source {
    Setpoints,
    /// The `ardupilot-blimp` profile's RC overrides, scaled.
    Overrides(StickScaling),
}

/// Reads every series of a tlog, or says why the log is not one the fits can use: neither
/// setpoints nor RC overrides (or overrides whose scaling neither the log's `PARAM_VALUE`s
/// nor `stated` give, naming the parameters missing), a vehicle that is not an airship, no
/// telemetry beside the commands. `stated`: flight-controller parameters given by the user,
/// used only where the log has no `PARAM_VALUE` of that name.
pub fn read_series(bytes: &[u8], stated: &FcParams) -> Result<Series, String> {
    let records = read_tlog(bytes)?;
    let mut s = Series {
        records: records.len(),
        height_targets: true,
        ..Series::default()
    };
    let messages: Vec<(MavHeader, MavMessage)> = records
        .iter()
        .flat_map(|(_, frame)| parse_datagram(frame, None).0)
        .filter_map(|f| match f.content {
            Content::Message(m) => Some((f.header, m)),
            _ => None,
        })
        .collect();
    let source = command_source(&messages, stated, s.records)?;
    if let Source::Overrides(sticks) = &source {
        s.height_targets = false;
        s.surge_unscaled = sticks.pitch.as_ref().err().cloned();
    }
    let mut r = TlogReader {
        s,
        source,
        command: None,
        last_t: None,
        yaw_rad: None,
        yaw_rate_deg_s: None,
        wind: None,
        fc_mode: None,
    };
    for (header, msg) in messages {
        r.message(header, msg)?;
    }
    r.finish()
}

/// A tlog's series as its messages are read in order: what was read so far, where the
/// commands come from, and what is in force at each message.
struct TlogReader {
    s: Series,
    source: Source,
    command: Option<InForce>,
    last_t: Option<f64>,
    yaw_rad: Option<f64>,
    /// The newest yaw rate measured, deg/s (paired with the sway).
    yaw_rate_deg_s: Option<f64>,
    /// The velocity of the air (towards), NED, m/s.
    wind: Option<[f64; 3]>,
    /// The flight controller's mode as its newest HEARTBEAT gives it.
    fc_mode: Option<u32>,
}

impl TlogReader {
    /// One message: the vehicle's type and mode, a command (an RC override or a setpoint),
    /// the wind, or a sample of the yaw rate, the surge and the climb.
    fn message(&mut self, header: MavHeader, msg: MavMessage) -> Result<(), String> {
        let s = &mut self.s;
        match msg {
            MavMessage::HEARTBEAT(h)
                if header.component_id == 1
                    && !matches!(h.mavtype, MavType::MAV_TYPE_AIRSHIP | MavType::MAV_TYPE_GCS) =>
            {
                return Err(format!(
                    "the flight controller (system {}) reports vehicle type {:?}, not an \
                         airship (MAV_TYPE_AIRSHIP): this is not a log of the airship",
                    header.system_id, h.mavtype
                ));
            }
            MavMessage::HEARTBEAT(h) if header.component_id == 1 => {
                self.fc_mode = Some(h.custom_mode);
            }
            MavMessage::RC_CHANNELS_OVERRIDE(o) => self.on_override(&o),
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp)
                if matches!(self.source, Source::Setpoints)
                    && sp.yaw_rate.is_finite()
                    && sp.vx.is_finite()
                    && sp.z.is_finite() =>
            {
                self.command = Some(InForce {
                    yaw_rate_deg_s: (sp.yaw_rate as f64).to_degrees(),
                    surge_mps: sp.vx as f64,
                    target_m: -(sp.z as f64),
                    refreshed_at: self.last_t,
                });
                s.setpoints += 1;
            }
            MavMessage::WIND_COV(w) if w.wind_x.is_finite() && w.wind_y.is_finite() => {
                let up = if w.wind_z.is_finite() {
                    w.wind_z as f64
                } else {
                    0.0
                };
                s.vertical_wind_logged |= w.wind_z.is_finite();
                self.wind = Some([w.wind_x as f64, w.wind_y as f64, up]);
                s.wind_messages += 1;
            }
            MavMessage::WIND(w) if w.direction.is_finite() && w.speed.is_finite() => {
                // ArduPilot's WIND: where the wind comes from, so the air moves towards
                // the opposite direction; speed_z is NED (down positive).
                let from = (w.direction as f64).to_radians();
                let speed = w.speed as f64;
                let down = if w.speed_z.is_finite() {
                    w.speed_z as f64
                } else {
                    0.0
                };
                s.vertical_wind_logged |= w.speed_z.is_finite();
                self.wind = Some([-speed * from.cos(), -speed * from.sin(), down]);
                s.wind_messages += 1;
            }
            MavMessage::ATTITUDE(a) if a.yawspeed.is_finite() && a.yaw.is_finite() => {
                self.on_attitude(&a);
            }
            MavMessage::LOCAL_POSITION_NED(p)
                if [p.vx, p.vy, p.vz, p.z].iter().all(|v| v.is_finite()) =>
            {
                self.on_position(&p);
            }
            _ => {}
        }
        Ok(())
    }

    /// An `RC_CHANNELS_OVERRIDE` of a log flown on the sticks: the command it puts in force.
    fn on_override(&mut self, o: &crate::link::dialect::RC_CHANNELS_OVERRIDE_DATA) {
        let Source::Overrides(sticks) = &self.source else {
            return;
        };
        let raw = override_channels(o);
        self.command = sticks.yaw.command(&raw).map(|yaw| InForce {
            yaw_rate_deg_s: yaw.to_degrees(),
            surge_mps: sticks
                .pitch
                .as_ref()
                .ok()
                .and_then(|p| p.command(&raw))
                .unwrap_or(f64::NAN),
            target_m: f64::NAN,
            refreshed_at: self.last_t,
        });
        self.s.overrides += 1;
    }

    /// An `ATTITUDE`: the heading, and a yaw-rate sample while a command flown is in force.
    fn on_attitude(&mut self, a: &crate::link::dialect::ATTITUDE_DATA) {
        let t = a.time_boot_ms as f64 / 1000.0;
        let Some(c) = in_force(&mut self.command, &mut self.last_t, t)
            .filter(|_| flies_the_sticks(&self.source, self.fc_mode))
        else {
            self.yaw_rad = Some(a.yaw as f64);
            self.yaw_rate_deg_s = Some((a.yawspeed as f64).to_degrees());
            return;
        };
        self.yaw_rad = Some(a.yaw as f64);
        self.yaw_rate_deg_s = Some((a.yawspeed as f64).to_degrees());
        self.s.yaw.push(Sample {
            t,
            command: c.yaw_rate_deg_s,
            response: (a.yawspeed as f64).to_degrees(),
        });
    }

    /// A `LOCAL_POSITION_NED` while a command flown is in force: a surge sample through the
    /// air (with a wind logged and a heading known) and a climb sample (with a height target).
    fn on_position(&mut self, p: &crate::link::dialect::LOCAL_POSITION_NED_DATA) {
        let t = p.time_boot_ms as f64 / 1000.0;
        let Some(c) = in_force(&mut self.command, &mut self.last_t, t)
            .filter(|_| flies_the_sticks(&self.source, self.fc_mode))
        else {
            return;
        };
        let s = &mut self.s;
        let wind = self.wind;
        let [wx, wy, wz] = wind.unwrap_or([0.0; 3]);
        if let (Some(psi), true) = (self.yaw_rad, wind.is_some()) {
            let (gx, gy) = (p.vx as f64 - wx, p.vy as f64 - wy);
            // The pitch stick asks a ground velocity: through the air that is
            // the stick less the wind on the heading.
            let command = match self.source {
                Source::Setpoints => c.surge_mps,
                Source::Overrides(_) => c.surge_mps - (wx * psi.cos() + wy * psi.sin()),
            };
            if command.is_finite() {
                s.surge.push(Sample {
                    t,
                    command,
                    response: gx * psi.cos() + gy * psi.sin(),
                });
            }
            if let Some(r) = self.yaw_rate_deg_s {
                let command = c.yaw_rate_deg_s;
                s.sway.push(Sample {
                    t,
                    command,
                    response: -gx * psi.sin() + gy * psi.cos(),
                });
                s.sway_rate.push(Sample {
                    t,
                    command,
                    response: r,
                });
            }
        }
        if !c.target_m.is_finite() {
            return;
        }
        s.climb.push(ClimbSample {
            t,
            target_m: c.target_m,
            height_m: -(p.z as f64),
            // Up through the air: the ground's climb less the air's own rise
            // (NED z of the air's velocity is down positive).
            climb_mps: -(p.vz as f64) + wz,
        });
    }

    /// The series, or why the log has none the fits can use: no yaw-rate sample while a
    /// command was in force.
    fn finish(self) -> Result<Series, String> {
        let s = self.s;
        if s.yaw.is_empty() {
            let (n, what, mode) = match self.source {
                Source::Setpoints => (s.setpoints, "yaw-rate setpoints", ""),
                Source::Overrides(_) => (
                    s.overrides,
                    "RC_CHANNELS_OVERRIDE sticks",
                    " in VELOCITY mode",
                ),
            };
            return Err(format!(
                "no yaw-rate samples in {} records ({n} {what}): no flight controller ATTITUDE \
                 was logged while a command was in force{mode}",
                s.records
            ));
        }
        Ok(s)
    }
}

/// Which commands the log holds: setpoints when it has any, else the RC overrides scaled by
/// the log's parameters (`stated` filling in), else why neither.
fn command_source(
    messages: &[(MavHeader, MavMessage)],
    stated: &FcParams,
    records: usize,
) -> Result<Source, String> {
    let mut params = FcParams::new();
    let (mut setpoints, mut overrides) = (0usize, 0usize);
    for (h, m) in messages {
        match m {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(_) => setpoints += 1,
            MavMessage::RC_CHANNELS_OVERRIDE(_) => overrides += 1,
            MavMessage::PARAM_VALUE(p) if h.component_id == 1 && p.param_value.is_finite() => {
                let id = p.param_id.to_str().unwrap_or("").trim_end_matches('\0');
                params.insert(id.to_string(), p.param_value);
            }
            _ => {}
        }
    }
    if setpoints > 0 {
        return Ok(Source::Setpoints);
    }
    if overrides == 0 {
        return Err(format!(
            "no yaw-rate samples in {records} records (0 yaw-rate setpoints, 0 \
             RC_CHANNELS_OVERRIDE): expected SET_POSITION_TARGET_LOCAL_NED setpoints (the \
             leeway profile) or RC_CHANNELS_OVERRIDE sticks (the ardupilot-blimp profile) \
             followed by the flight controller's ATTITUDE"
        ));
    }
    for (k, v) in stated {
        params.entry(k.clone()).or_insert(*v);
    }
    scaling(&params).map(Source::Overrides).map_err(|e| {
        format!(
            "{overrides} RC_CHANNELS_OVERRIDE (the ardupilot-blimp profile's sticks) and no \
             setpoints: the sticks cannot be read as rates: {e}"
        )
    })
}

/// Whether the flight controller flies the commands as the rates they are read as: always
/// for setpoints; for RC overrides only in VELOCITY mode (in LOITER or MANUAL a stick means
/// something else, and the daemon's hold is not a command).
fn flies_the_sticks(source: &Source, fc_mode: Option<u32>) -> bool {
    match source {
        Source::Setpoints => true,
        Source::Overrides(_) => fc_mode == Some(VELOCITY),
    }
}

/// The 18 channel values of an override frame.
fn override_channels(o: &crate::link::dialect::RC_CHANNELS_OVERRIDE_DATA) -> [u16; 18] {
    [
        o.chan1_raw,
        o.chan2_raw,
        o.chan3_raw,
        o.chan4_raw,
        o.chan5_raw,
        o.chan6_raw,
        o.chan7_raw,
        o.chan8_raw,
        o.chan9_raw,
        o.chan10_raw,
        o.chan11_raw,
        o.chan12_raw,
        o.chan13_raw,
        o.chan14_raw,
        o.chan15_raw,
        o.chan16_raw,
        o.chan17_raw,
        o.chan18_raw,
    ]
}

/// The setpoint in force at vehicle time `t`, or `None` (and forgotten) when it is stale or
/// the flight controller restarted (its clock went back: what came before is another flight).
fn in_force(command: &mut Option<InForce>, last_t: &mut Option<f64>, t: f64) -> Option<InForce> {
    if last_t.is_some_and(|l| t < l - RESTART_S) {
        *command = None;
        *last_t = None;
    }
    *last_t = Some(last_t.map_or(t, |l| l.max(t)));
    let c = (*command)?;
    if c.refreshed_at.is_some_and(|r| t - r > STALE_S) {
        *command = None;
        return None;
    }
    Some(c)
}

/// The yaw-rate samples of a tlog (command and response in degrees per second, time in the
/// flight controller's seconds since boot), or why the log has none.
pub fn yaw_rate_samples(bytes: &[u8]) -> Result<Vec<Sample>, String> {
    read_series(bytes, &FcParams::new()).map(|s| s.yaw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::{
        ATTITUDE_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, RC_CHANNELS_OVERRIDE_DATA,
        SET_POSITION_TARGET_LOCAL_NED_DATA, WIND_COV_DATA, WIND_DATA,
    };
    use crate::link::MavHeader;

    fn record(us: u64, msg: &MavMessage) -> Vec<u8> {
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let mut bytes = us.to_be_bytes().to_vec();
        bytes.extend(crate::link::frame::encode(header, msg, None));
        bytes
    }

    fn attitude(ms: u32, yawspeed_deg: f64) -> MavMessage {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            yawspeed: yawspeed_deg.to_radians() as f32,
            ..Default::default()
        })
    }

    fn setpoint(yaw_rate_deg: f64) -> MavMessage {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            yaw_rate: yaw_rate_deg.to_radians() as f32,
            ..Default::default()
        })
    }

    #[test]
    fn each_attitude_takes_the_setpoint_in_force_until_it_goes_stale() {
        let mut log = Vec::new();
        // Wall-clock stamps run slower than the vehicle's: only time_boot_ms counts.
        log.extend(record(0, &attitude(1000, 0.0)));
        log.extend(record(10, &setpoint(2.0)));
        log.extend(record(20, &attitude(1100, 0.5)));
        log.extend(record(30, &attitude(1200, 1.0)));
        log.extend(record(40, &setpoint(-1.0)));
        log.extend(record(50, &attitude(1300, 0.8)));
        // No setpoint for 2 s of vehicle time: the command is stale, the segment ends.
        log.extend(record(60, &attitude(3300, 0.0)));
        log.extend(record(70, &attitude(3400, 0.0)));
        let s = yaw_rate_samples(&log).unwrap();
        let got: Vec<(f64, f64, f64)> = s
            .iter()
            .map(|s| {
                (
                    s.t,
                    (s.command * 1e3).round() / 1e3,
                    (s.response * 1e3).round() / 1e3,
                )
            })
            .collect();
        assert_eq!(got, [(1.1, 2.0, 0.5), (1.2, 2.0, 1.0), (1.3, -1.0, 0.8)]);
    }

    #[test]
    fn a_log_without_setpoints_is_refused_naming_what_it_lacks() {
        let mut log = Vec::new();
        for k in 0..5u32 {
            log.extend(record(k as u64, &attitude(1000 + 100 * k, 0.0)));
        }
        let e = yaw_rate_samples(&log).unwrap_err();
        assert!(e.contains("0 yaw-rate setpoints"), "{e}");
        assert!(e.contains("5 records"), "{e}");
    }

    fn full_setpoint(surge: f64, yaw_rate_deg: f64, height: f64) -> MavMessage {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            vx: surge as f32,
            yaw_rate: yaw_rate_deg.to_radians() as f32,
            z: -height as f32,
            ..Default::default()
        })
    }

    fn attitude_yaw(ms: u32, yaw_deg: f64) -> MavMessage {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            yaw: yaw_deg.to_radians() as f32,
            ..Default::default()
        })
    }

    fn position(ms: u32, v: [f32; 3], height: f32) -> MavMessage {
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: ms,
            vx: v[0],
            vy: v[1],
            vz: v[2],
            z: -height,
            ..Default::default()
        })
    }

    #[test]
    fn the_surge_is_the_ground_velocity_less_the_logged_wind_on_the_heading() {
        let mut log = Vec::new();
        log.extend(record(0, &full_setpoint(1.0, 0.0, 30.0)));
        // Heading east; over the ground 1.4 m/s east and 0.3 north, climbing 0.2 m/s.
        log.extend(record(1, &attitude_yaw(1000, 90.0)));
        // No wind yet: no surge sample, but the climb is read (over the ground).
        log.extend(record(2, &position(1000, [0.3, 1.4, -0.2], 10.0)));
        // The air moves 0.4 m/s east (WIND_COV: the velocity of the air, towards).
        log.extend(record(
            3,
            &MavMessage::WIND_COV(WIND_COV_DATA {
                wind_y: 0.4,
                wind_z: f32::NAN,
                ..Default::default()
            }),
        ));
        log.extend(record(4, &position(1100, [0.3, 1.4, -0.2], 10.02)));
        // ArduPilot's WIND: from the west (270°) at 0.4 m/s is the same air, rising 0.05 m/s.
        log.extend(record(
            5,
            &MavMessage::WIND(WIND_DATA {
                direction: 270.0,
                speed: 0.4,
                speed_z: -0.05,
            }),
        ));
        log.extend(record(6, &position(1200, [0.3, 1.4, -0.2], 10.04)));
        let s = read_series(&log, &FcParams::new()).unwrap();
        assert_eq!(s.wind_messages, 2);
        let surge: Vec<f64> = s.surge.iter().map(|x| x.response).collect();
        assert_eq!(surge.len(), 2);
        for u in &surge {
            assert!((u - 1.0).abs() < 1e-5, "{surge:?}");
        }
        assert!(s.surge.iter().all(|x| x.command == 1.0));
        let climb: Vec<f64> = s.climb.iter().map(|c| c.climb_mps).collect();
        // Over the ground, then with no vertical wind (NaN), then 0.05 m/s less through the air.
        assert!(
            (climb[0] - 0.2).abs() < 1e-6 && (climb[1] - 0.2).abs() < 1e-6,
            "{climb:?}"
        );
        assert!((climb[2] - 0.15).abs() < 1e-6, "{climb:?}");
        assert!(s.vertical_wind_logged);
        assert!((s.climb[0].target_m - 30.0).abs() < 1e-6);
    }

    #[test]
    fn another_vehicle_or_the_blimp_profiles_overrides_are_refused_by_name() {
        let quad = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            ..Default::default()
        });
        let mut log = record(0, &quad);
        log.extend(record(1, &setpoint(1.0)));
        log.extend(record(2, &attitude(1000, 0.0)));
        let e = read_series(&log, &FcParams::new()).unwrap_err();
        assert!(
            e.contains("MAV_TYPE_QUADROTOR") && e.contains("not an airship"),
            "{e}"
        );

        let rc = MavMessage::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA::default());
        let mut log = record(0, &rc);
        log.extend(record(1, &attitude(1000, 0.0)));
        let e = read_series(&log, &FcParams::new()).unwrap_err();
        assert!(
            e.contains("1 RC_CHANNELS_OVERRIDE") && e.contains("ardupilot-blimp"),
            "{e}"
        );
    }

    fn param(name: &str, value: f32) -> MavMessage {
        MavMessage::PARAM_VALUE(crate::link::dialect::PARAM_VALUE_DATA {
            param_id: name.into(),
            param_value: value,
            ..Default::default()
        })
    }

    fn heartbeat(custom_mode: u32) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_AIRSHIP,
            custom_mode,
            ..Default::default()
        })
    }

    fn sticks(yaw_us: u16, pitch_us: u16) -> MavMessage {
        MavMessage::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA {
            chan1_raw: 1500,
            chan2_raw: pitch_us,
            chan3_raw: 1500,
            chan4_raw: yaw_us,
            chan5_raw: u16::MAX,
            chan6_raw: u16::MAX,
            chan7_raw: u16::MAX,
            chan8_raw: u16::MAX,
            ..Default::default()
        })
    }

    /// An ardupilot-blimp flight: the FC's parameters (all but `leave_out`), VELOCITY mode,
    /// then the yaw stick at +3 deg/s, a LOITER hold (not read), VELOCITY again, a release.
    fn override_log(leave_out: &[&str]) -> Vec<u8> {
        let mut log = Vec::new();
        for (k, v) in crate::fc::ardupilot::blimp_sitl_params() {
            if !leave_out.contains(&k.as_str()) {
                log.extend(record(0, &param(&k, v)));
            }
        }
        log.extend(record(1, &heartbeat(VELOCITY)));
        log.extend(record(2, &sticks(1583, 1880)));
        log.extend(record(3, &attitude(1000, 2.5)));
        log.extend(record(4, &heartbeat(crate::fc::ardupilot::LOITER)));
        log.extend(record(5, &sticks(1583, 1880)));
        log.extend(record(6, &attitude(1100, 2.6)));
        log.extend(record(7, &heartbeat(VELOCITY)));
        log.extend(record(8, &sticks(1417, 1880)));
        log.extend(record(9, &attitude(1200, 1.0)));
        // The release: every stick back to the radio, no command of ours.
        log.extend(record(10, &sticks(0, 0)));
        log.extend(record(11, &attitude(1300, 0.0)));
        log
    }

    #[test]
    fn the_blimp_profiles_sticks_are_read_as_the_rates_they_ask_in_velocity_mode() {
        let s = read_series(&override_log(&[]), &FcParams::new()).unwrap();
        let got: Vec<(f64, f64)> = s
            .yaw
            .iter()
            .map(|s| (s.t, (s.command * 100.0).round() / 100.0))
            .collect();
        // 1583 µs is +3.01 deg/s of MAX_VEL_YAW 0.4 rad/s; the LOITER sample and the one
        // after the release are no command.
        assert_eq!(got, [(1.0, 3.01), (1.2, -3.01)]);
        assert_eq!(s.overrides, 4);
        assert!(!s.height_targets && s.climb.is_empty());
        assert_eq!(s.surge_unscaled, None);
    }

    #[test]
    fn sticks_without_their_scaling_name_the_parameters_or_take_them_as_stated() {
        let log = override_log(&["MAX_VEL_YAW", "RC4_TRIM"]);
        let e = read_series(&log, &FcParams::new()).unwrap_err();
        assert!(
            e.contains("RC_CHANNELS_OVERRIDE") && e.contains("RC4_TRIM, MAX_VEL_YAW"),
            "{e}"
        );
        let stated: FcParams = [
            ("MAX_VEL_YAW".to_string(), 0.2),
            ("RC4_TRIM".into(), 1500.0),
        ]
        .into_iter()
        .collect();
        let s = read_series(&log, &stated).unwrap();
        assert!((s.yaw[0].command - 1.50).abs() < 0.01, "{:?}", s.yaw);
        // The log's own value wins over a stated one.
        let stated: FcParams = [
            ("MAX_VEL_YAW".to_string(), 0.2),
            ("RC4_TRIM".into(), 1500.0),
        ]
        .into_iter()
        .collect();
        let s = read_series(&override_log(&[]), &stated).unwrap();
        assert!((s.yaw[0].command - 3.01).abs() < 0.01, "{:?}", s.yaw);
        // Without the pitch stick's scale the yaw is read and the surge says why not.
        let s = read_series(&override_log(&["MAX_VEL_XY"]), &FcParams::new()).unwrap();
        assert!(s.surge_unscaled.unwrap().contains("MAX_VEL_XY"));
    }
}
