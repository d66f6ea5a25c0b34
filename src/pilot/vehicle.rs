//! PURE: the vehicle as the pilot sees it and what the pilot asks of it, as plain data in SI
//! units: [`VehicleState`] (what the vehicle last told us) and [`BodySetpoint`] (surge, yaw
//! rate, height). They live below the MAVLink layer, which reads telemetry into the one
//! ([`crate::link::telemetry`]) and writes the other onto the wire ([`crate::link::setpoint`]),
//! so the flight logic depends on no transport.

/// What the vehicle last told us, in SI units, local NED, radians.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VehicleState {
    /// The vehicle's clock (`time_boot_ms` of the newest timed message), s.
    pub time_s: Option<f64>,
    pub position_ned: Option<[f64; 3]>,
    pub velocity_ned: Option<[f64; 3]>,
    /// Yaw, rad (from `ATTITUDE`).
    pub yaw_rad: Option<f64>,
    /// Yaw rate, rad/s (`ATTITUDE.yawspeed`).
    pub yaw_rate_rad_s: Option<f64>,
    /// Measured wind (velocity of the air, towards), north and east, m/s.
    pub wind_ne: Option<[f64; 2]>,
    /// Vehicle time of the newest `LOCAL_POSITION_NED`, s (whatever its values).
    pub position_time_s: Option<f64>,
    /// Vehicle time of the newest `ATTITUDE`, s.
    pub attitude_time_s: Option<f64>,
    /// Vehicle time when the newest wind arrived (the clock of the newest timed message then:
    /// `WIND` carries no time of its own), s.
    pub wind_time_s: Option<f64>,
    /// The newest `LOCAL_POSITION_NED` had no finite position (NaN: "unknown"): the position
    /// held is the one before it, and no longer current.
    pub position_unknown: bool,
    pub armed: Option<bool>,
    /// `HEARTBEAT.custom_mode`.
    pub custom_mode: Option<u32>,
    /// `HEARTBEAT.system_status` is `MAV_STATE_EMERGENCY` (or worse).
    pub emergency: Option<bool>,
    /// Whether the last wind came from `WIND_COV` (so a later `WIND` does not override it).
    wind_from_cov: bool,
}

impl VehicleState {
    /// Whether the wind came from `WIND_COV` (a measurement), not from `WIND`.
    pub fn wind_from_cov(&self) -> bool {
        self.wind_from_cov
    }

    /// Mark where the wind came from (the MAVLink reader's: a `WIND_COV` is not overridden
    /// by a later `WIND`).
    pub(crate) fn set_wind_from_cov(&mut self, from_cov: bool) {
        self.wind_from_cov = from_cov;
    }
}

/// One `RC_CHANNELS` report: the pulses the flight controller flies on channels 1-18, µs
/// (RC overrides included: what the radio and every overriding sender left); 0 and
/// `UINT16_MAX` carry no value. Read by the `ardupilot-blimp` profile's stick watch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RcChannels {
    /// `time_boot_ms`: the vehicle's clock.
    pub time_ms: u32,
    pub pulses: [u16; 18],
}

/// A decoded setpoint, in SI units.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BodySetpoint {
    /// Surge airspeed, m/s.
    pub surge_mps: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Local NED z target, m (down positive).
    pub z_ned_m: f64,
}
