//! PURE: an [`Observation`] → the MAVLink telemetry messages the vehicle streams. Frames and
//! units follow the spec: local NED, wind as the velocity of the air in `WIND_COV`, and as the
//! direction it comes FROM in ArduPilot's `WIND`.

use super::plant::{Mode, Observation};
use leeway::link::dialect::*;

/// Mean equatorial radius of WGS84, m: the flat-earth conversion's scale.
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// Where the local NED origin is on the globe.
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

/// Local NED (x north, y east) → latitude, longitude in degrees (flat earth about `home`;
/// good to centimetres over the few hundred metres of a mission).
pub fn ned_to_lat_lon(home: &Home, x: f64, y: f64) -> (f64, f64) {
    let lat0 = home.lat_deg.to_radians();
    let lat = home.lat_deg + (x / EARTH_RADIUS_M).to_degrees();
    let lon = home.lon_deg + (y / (EARTH_RADIUS_M * lat0.cos())).to_degrees();
    (lat, lon)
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

pub fn local_position_ned(obs: &Observation) -> MavMessage {
    let [x, y, z] = obs.position_ned;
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

pub fn global_position_int(obs: &Observation, home: &Home) -> MavMessage {
    let [x, y, z] = obs.position_ned;
    let [vx, vy, vz] = obs.velocity_ned;
    let (lat, lon) = ned_to_lat_lon(home, x, y);
    let hdg = obs.attitude_rpy[2].to_degrees().rem_euclid(360.0);
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: ms(obs.time_s),
        lat: clamp_i32(lat * 1e7),
        lon: clamp_i32(lon * 1e7),
        alt: clamp_i32((home.alt_msl_m - z) * 1000.0),
        relative_alt: clamp_i32(-z * 1000.0),
        vx: clamp_i16(vx * 100.0),
        vy: clamp_i16(vy * 100.0),
        vz: clamp_i16(vz * 100.0),
        hdg: ((hdg * 100.0).round() as u16) % 36000,
    })
}

/// `WIND_COV`: the velocity of the air (towards), NED. Variances are unknown (NaN);
/// `time_usec` is simulation time since boot.
pub fn wind_cov(obs: &Observation, home: &Home) -> MavMessage {
    let [wx, wy, wz] = obs.wind_ned;
    MavMessage::WIND_COV(WIND_COV_DATA {
        time_usec: (obs.time_s.max(0.0) * 1e6).round() as u64,
        wind_x: wx as f32,
        wind_y: wy as f32,
        wind_z: wz as f32,
        var_horiz: f32::NAN,
        var_vert: f32::NAN,
        wind_alt: (home.alt_msl_m - obs.position_ned[2]) as f32,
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
    fn global_position_is_flat_earth_from_home() {
        let home = Home::default();
        let MavMessage::GLOBAL_POSITION_INT(g) = global_position_int(&obs(), &home) else {
            panic!()
        };
        let dlat = (g.lat as f64 * 1e-7 - home.lat_deg).to_radians() * EARTH_RADIUS_M;
        let dlon = (g.lon as f64 * 1e-7 - home.lon_deg).to_radians()
            * EARTH_RADIUS_M
            * home.lat_deg.to_radians().cos();
        assert!((dlat - 100.0).abs() < 0.02, "{dlat}");
        assert!((dlon + 50.0).abs() < 0.02, "{dlon}");
        assert_eq!(g.relative_alt, 5000);
        assert_eq!(g.alt, 90_000);
        assert_eq!(g.hdg, 27000);
        assert_eq!(g.time_boot_ms, 12345);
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
