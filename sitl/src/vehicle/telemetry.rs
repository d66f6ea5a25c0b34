//! PURE: an [`Observation`] → the MAVLink telemetry messages the vehicle streams. Frames and
//! units follow the spec: local NED, wind as the velocity of the air in `WIND_COV`, and as the
//! direction it comes FROM in ArduPilot's `WIND`.

use super::plant::{Mode, Observation};
use leeway::link::dialect::*;
use leeway::pilot::frames::{fc_local_to_geodetic, Geodetic};

/// Where the local NED origin (the EKF origin, `--origin`) is on the globe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Home {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Altitude of the origin above mean sea level, m.
    pub alt_msl_m: f64,
}

impl Default for Home {
    /// An arbitrary open spot (Lake Biwa shore, Japan, where blimps have been flown), 85 m MSL.
    fn default() -> Self {
        Home {
            lat_deg: 35.0,
            lon_deg: 136.0,
            alt_msl_m: 85.0,
        }
    }
}

/// Custom mode numbers in `HEARTBEAT.custom_mode` and `MAV_CMD_DO_SET_MODE` param2. They are
/// ArduPilot Blimp's, so pymavlink and MAVProxy show sensible names: [`Mode::Hold`] is Blimp's
/// LOITER (3) and [`Mode::Guided`] is Blimp's VELOCITY (2), the mode whose target is a
/// velocity, here the companion's setpoints. Blimp's MANUAL (1) is a safety pilot's mode: the
/// SITL has no sticks, so a vehicle in MANUAL is flown as in hold (centred sticks, the
/// station kept) but reports MANUAL, which is what a companion must notice and respect.
/// Blimp's LAND (0) and RTL (4) are not simulated and are refused.
pub mod custom_mode {
    pub const MANUAL: u32 = 1;
    pub const GUIDED_VELOCITY: u32 = 2;
    pub const HOLD_LOITER: u32 = 3;
}

/// The custom mode number of `mode`.
pub fn custom_mode_of(mode: Mode) -> u32 {
    match mode {
        Mode::Hold => custom_mode::HOLD_LOITER,
        Mode::Guided => custom_mode::GUIDED_VELOCITY,
    }
}

/// The mode with custom mode number `n`, if simulated (MANUAL flies as hold).
pub fn mode_of_custom(n: u32) -> Option<Mode> {
    match n {
        custom_mode::HOLD_LOITER | custom_mode::MANUAL => Some(Mode::Hold),
        custom_mode::GUIDED_VELOCITY => Some(Mode::Guided),
        _ => None,
    }
}

impl Home {
    /// The origin as the frames module takes it.
    pub fn geodetic(&self) -> Geodetic {
        Geodetic {
            lat_deg: self.lat_deg,
            lon_deg: self.lon_deg,
            alt_m: self.alt_msl_m,
        }
    }
}

fn ms(time_s: f64) -> u32 {
    (time_s * 1000.0).round().clamp(0.0, u32::MAX as f64) as u32
}

fn clamp_i16(v: f64) -> i16 {
    v.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
}

fn clamp_i32(v: f64) -> i32 {
    v.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
}

/// `HEARTBEAT`: an airship with ArduPilot mode numbers; `MAV_STATE_EMERGENCY` once crashed.
pub fn heartbeat(obs: &Observation) -> MavMessage {
    heartbeat_in(obs, custom_mode_of(obs.mode))
}

/// [`heartbeat`] reporting custom mode `custom_mode` (one that flies as `obs.mode`, e.g.
/// MANUAL for hold).
pub fn heartbeat_in(obs: &Observation, custom_mode: u32) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    if obs.mode == Mode::Guided {
        base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED;
    }
    if obs.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    let status = if obs.crashed {
        MavState::MAV_STATE_EMERGENCY
    } else if obs.armed {
        MavState::MAV_STATE_ACTIVE
    } else {
        MavState::MAV_STATE_STANDBY
    };
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode,
        mavtype: MavType::MAV_TYPE_AIRSHIP,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: base,
        system_status: status,
        mavlink_version: 3,
    })
}

pub fn attitude(obs: &Observation) -> MavMessage {
    let [roll, pitch, yaw] = obs.attitude_rpy;
    let [p, q, r] = obs.body_rates;
    MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: ms(obs.time_s),
        roll: roll as f32,
        pitch: pitch as f32,
        yaw: yaw as f32,
        rollspeed: p as f32,
        pitchspeed: q as f32,
        yawspeed: r as f32,
    })
}

/// `LOCAL_POSITION_NED` with the position `fc_ned` in the FC's local frame (about its EKF
/// origin, as ArduPilot's).
pub fn local_position_ned(obs: &Observation, fc_ned: [f64; 3]) -> MavMessage {
    let [x, y, z] = fc_ned;
    let [vx, vy, vz] = obs.velocity_ned;
    MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: ms(obs.time_s),
        x: x as f32,
        y: y as f32,
        z: z as f32,
        vx: vx as f32,
        vy: vy as f32,
        vz: vz as f32,
    })
}

/// `GLOBAL_POSITION_INT` as ArduPilot makes it: the EKF `origin` offset by the local
/// position `fc_ned` (its flat earth, [`fc_local_to_geodetic`]); `relative_alt` above home
/// (`home_z`, the local z of home).
pub fn global_position_int(
    obs: &Observation,
    fc_ned: [f64; 3],
    origin: &Geodetic,
    home_z: f64,
) -> MavMessage {
    let [vx, vy, vz] = obs.velocity_ned;
    let (lat, lon, alt) = fc_local_to_geodetic(origin, fc_ned).to_mavlink();
    let hdg = obs.attitude_rpy[2].to_degrees().rem_euclid(360.0);
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: ms(obs.time_s),
        lat,
        lon,
        alt,
        relative_alt: clamp_i32((home_z - fc_ned[2]) * 1000.0),
        vx: clamp_i16(vx * 100.0),
        vy: clamp_i16(vy * 100.0),
        vz: clamp_i16(vz * 100.0),
        hdg: ((hdg * 100.0).round() as u16) % 36000,
    })
}

/// `GPS_GLOBAL_ORIGIN`: the EKF origin.
pub fn gps_global_origin(obs: &Observation, origin: &Geodetic) -> MavMessage {
    let (latitude, longitude, altitude) = origin.to_mavlink();
    MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
        latitude,
        longitude,
        altitude,
        time_usec: (obs.time_s.max(0.0) * 1e6).round() as u64,
    })
}

/// `HOME_POSITION`: home (where the vehicle booted) as the EKF `origin` offset by its local
/// position `home_ned`, which the message carries too (as MAVLink defines it; ArduPilot sends
/// zeros there).
pub fn home_position(obs: &Observation, origin: &Geodetic, home_ned: [f64; 3]) -> MavMessage {
    let (latitude, longitude, altitude) = fc_local_to_geodetic(origin, home_ned).to_mavlink();
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude,
        longitude,
        altitude,
        x: home_ned[0] as f32,
        y: home_ned[1] as f32,
        z: home_ned[2] as f32,
        q: [1.0, 0.0, 0.0, 0.0],
        approach_x: 0.0,
        approach_y: 0.0,
        approach_z: 0.0,
        time_usec: (obs.time_s.max(0.0) * 1e6).round() as u64,
    })
}

/// `WIND_COV`: the velocity of the air (towards), NED. Variances are unknown (NaN);
/// `time_usec` is simulation time since boot; `wind_alt` the vehicle's altitude AMSL.
pub fn wind_cov(obs: &Observation, alt_msl_m: f64) -> MavMessage {
    let [wx, wy, wz] = obs.wind_ned;
    MavMessage::WIND_COV(WIND_COV_DATA {
        time_usec: (obs.time_s.max(0.0) * 1e6).round() as u64,
        wind_x: wx as f32,
        wind_y: wy as f32,
        wind_z: wz as f32,
        var_horiz: f32::NAN,
        var_vert: f32::NAN,
        wind_alt: alt_msl_m as f32,
        horiz_accuracy: 0.0,
        vert_accuracy: 0.0,
    })
}

/// ArduPilot's `WIND`: the direction the wind comes FROM, degrees in [0, 360), horizontal
/// speed, and the vertical wind (NED z, down positive, as ArduPilot sends it). Inverse of the
/// spec's `fx = -speed*cos(dir)`, `fy = -speed*sin(dir)`.
pub fn wind(obs: &Observation) -> MavMessage {
    let [wx, wy, wz] = obs.wind_ned;
    let speed = wx.hypot(wy);
    let from_deg = if speed > 0.0 {
        (-wy).atan2(-wx).to_degrees().rem_euclid(360.0)
    } else {
        0.0
    };
    MavMessage::WIND(WIND_DATA {
        direction: from_deg as f32,
        speed: speed as f32,
        speed_z: wz as f32,
    })
}

/// ArduPilot Blimp's `WIND` without an airspeed sensor (the `ardupilot-blimp` profile): always
/// direction −180, speed 0, whatever the air does (measured on its SITL).
pub fn wind_unmeasured(_obs: &Observation) -> MavMessage {
    MavMessage::WIND(WIND_DATA {
        direction: -180.0,
        speed: 0.0,
        speed_z: 0.0,
    })
}

/// `RC_CHANNELS`: the pulses the flight controller flies on channels 1-8 (overrides
/// included, as ArduPilot reports them), at the observation's time.
pub fn rc_channels(obs: &Observation, ch: &[u16; 8]) -> MavMessage {
    leeway::link::messages::rc_channels(ms(obs.time_s), ch)
}

/// A parameter id as text (the wire's 16 bytes, NUL-padded).
pub fn param_name<const N: usize>(id: &mavlink::types::CharArray<N>) -> String {
    id.to_str().unwrap_or("").trim_end_matches('\0').to_string()
}

/// `PARAM_VALUE` for parameter `name` = `value`, the `index`-th of `count` (REAL32, as
/// ArduPilot reports floats).
pub fn param_value(name: &str, value: f32, index: usize, count: usize) -> MavMessage {
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: value,
        param_count: count as u16,
        param_index: index as u16,
        param_id: name.into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}

/// `SYS_STATUS`: gyro, accelerometer, GPS and position control present and healthy; no
/// battery model (voltage and current "not sent"); `errors_comm` = bad frames received.
pub fn sys_status(obs: &Observation, comm_errors: u64) -> MavMessage {
    let sensors = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL;
    let health = if obs.crashed {
        MavSysStatusSensor::empty()
    } else {
        sensors
    };
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: sensors,
        onboard_control_sensors_enabled: sensors,
        onboard_control_sensors_health: health,
        load: 0,
        voltage_battery: u16::MAX,
        current_battery: -1,
        drop_rate_comm: 0,
        errors_comm: comm_errors.min(u16::MAX as u64) as u16,
        errors_count1: 0,
        errors_count2: 0,
        errors_count3: 0,
        errors_count4: 0,
        battery_remaining: -1,
        ..Default::default()
    })
}

/// `SYSTEM_TIME`: `time_boot_ms` is simulation time; the Unix time is the wall clock at boot
/// plus simulation time, so both advance together at any speed-up.
pub fn system_time(obs: &Observation, boot_epoch_us: u64) -> MavMessage {
    MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
        time_unix_usec: boot_epoch_us + (obs.time_s.max(0.0) * 1e6).round() as u64,
        time_boot_ms: ms(obs.time_s),
    })
}

pub use leeway::link::messages::statustext;

#[cfg(test)]
mod tests {
    use super::*;

    fn obs() -> Observation {
        Observation {
            time_s: 12.345,
            position_ned: [100.0, -50.0, -5.0],
            velocity_ned: [1.0, 0.4, 0.0],
            attitude_rpy: [0.0, 0.0, -std::f64::consts::FRAC_PI_2],
            body_rates: [0.0, 0.0, 0.05],
            airspeed_body: [1.0, 0.0, 0.0],
            wind_ned: [0.4, 0.0, 0.0],
            height_agl: 5.0,
            terrain_height: 0.0,
            armed: true,
            mode: Mode::Guided,
            crashed: false,
            outside_area: false,
            actuators: Default::default(),
            actuator_commands: Default::default(),
            setpoint: crate::sim::Setpoint {
                surge_mps: 0.0,
                yaw_rate_rad_s: 0.0,
                z_ned_m: -5.0,
            },
        }
    }

    #[test]
    fn wind_from_is_opposite_of_towards() {
        // Air moving towards +x (north) comes from the south: 180 degrees.
        let MavMessage::WIND(w) = wind(&obs()) else {
            panic!()
        };
        assert!((w.direction - 180.0).abs() < 1e-4);
        assert!((w.speed - 0.4).abs() < 1e-6);
        // And the daemon's inverse (the spec's formula) gives back the vector.
        let [fx, fy] =
            leeway::link::telemetry::wind_from_to_vector(w.direction as f64, w.speed as f64);
        assert!((fx - 0.4).abs() < 1e-6 && fy.abs() < 1e-6);
        let mut o = obs();
        o.wind_ned = [0.0, -0.3, 0.0]; // towards west: from the east, 90 degrees
        let MavMessage::WIND(w) = wind(&o) else {
            panic!()
        };
        assert!((w.direction - 90.0).abs() < 1e-4);
    }

    #[test]
    fn global_position_is_ardupilots_flat_earth_from_the_origin() {
        let o = Home::default().geodetic();
        let o_msg = gps_global_origin(&obs(), &o);
        let MavMessage::GPS_GLOBAL_ORIGIN(gg) = o_msg else {
            panic!()
        };
        assert_eq!(
            (gg.latitude, gg.longitude, gg.altitude),
            (350_000_000, 1_360_000_000, 85_000)
        );
        let MavMessage::GLOBAL_POSITION_INT(g) =
            global_position_int(&obs(), [100.0, -50.0, -5.0], &o, 0.0)
        else {
            panic!()
        };
        // ArduPilot's 111 318.845 m per degree, the longitude scaled at the mean latitude.
        let m = leeway::pilot::frames::FC_METRES_PER_DEG;
        let dlat = (g.lat as f64 * 1e-7 - o.lat_deg) * m;
        let mean = (o.lat_deg + g.lat as f64 * 1e-7) / 2.0;
        let dlon = (g.lon as f64 * 1e-7 - o.lon_deg) * m * mean.to_radians().cos();
        assert!((dlat - 100.0).abs() < 0.02, "{dlat}");
        assert!((dlon + 50.0).abs() < 0.02, "{dlon}");
        assert_eq!(g.relative_alt, 5000);
        assert_eq!(g.alt, 90_000);
        assert_eq!(g.hdg, 27000);
        assert_eq!(g.time_boot_ms, 12345);
        let MavMessage::HOME_POSITION(h) = home_position(&obs(), &o, [10.0, 0.0, 0.0]) else {
            panic!()
        };
        assert_eq!((h.x, h.altitude), (10.0, 85_000));
        assert!(((h.latitude - 350_000_000) as f64 * 1e-7 * m - 10.0).abs() < 0.02);
    }

    #[test]
    fn heartbeat_says_airship_mode_and_emergency() {
        let MavMessage::HEARTBEAT(h) = heartbeat(&obs()) else {
            panic!()
        };
        assert_eq!(h.mavtype, MavType::MAV_TYPE_AIRSHIP);
        assert_eq!(h.custom_mode, 2);
        assert!(h
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
        assert_eq!(h.system_status, MavState::MAV_STATE_ACTIVE);
        let mut o = obs();
        o.crashed = true;
        let MavMessage::HEARTBEAT(h) = heartbeat(&o) else {
            panic!()
        };
        assert_eq!(h.system_status, MavState::MAV_STATE_EMERGENCY);
        assert_eq!(mode_of_custom(3), Some(Mode::Hold));
        assert_eq!(mode_of_custom(0), None);
    }
}
