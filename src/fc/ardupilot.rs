//! PURE: the `ardupilot-blimp` profile's reading of the flight controller's parameters, its
//! refusals, and the mapping of a setpoint onto `RC_CHANNELS_OVERRIDE` sticks.
//!
//! ArduPilot Blimp has no handler for `SET_POSITION_TARGET_*`; what a companion can fly it
//! with is `RC_CHANNELS_OVERRIDE` in VELOCITY mode, from the system id in `MAV_GCS_SYSID`
//! (overrides from any other id are dropped without a word). In VELOCITY with
//! `SIMPLE_MODE = 0` the pitch stick is body-forward GROUND velocity (× `MAX_VEL_XY`), roll
//! body-right, throttle up (× `MAX_VEL_Z`), yaw the yaw rate (× `MAX_VEL_YAW`), each scaled
//! by its channel's calibration ([`super::pwm`]). Every number here was measured against
//! ArduPilot's own Blimp SITL: `results/ardupilot-blimp/firmware-probe.md`.
//!
//! The semantics gap, honestly: leeway's surge is an AIRSPEED (the paper's airship drifts
//! with the wind); VELOCITY holds a GROUND velocity (the FC's thrust absorbs the wind until
//! it saturates). Flown plainly (pitch = surge, roll 0) the plan's displacements are off by
//! T·w per decision. So by default the profile feeds the wind the decisions fly on forward
//! onto the sticks ([`ground_velocity`], `wind_feed_forward`): it commands the ground
//! velocity the paper's airship would have, `v_x0·h + w`, so while the FC has authority the
//! vehicle moves as the plan predicted. With no wind (the interop flight) the two coincide.

use super::height::HeightLoop;
use super::pwm::{self, Channel};
use crate::link::setpoint::BodySetpoint;
use std::collections::BTreeMap;

/// The guided mode: VELOCITY.
pub const VELOCITY: u32 = 2;
/// The hold mode: LOITER (holds position and height).
pub const LOITER: u32 = 3;
/// The surge may use at most this share of `MAX_VEL_XY` (the rest is the FC's margin).
pub const XY_SHARE: f64 = 0.9;
/// Climb margin over what the terrain asks at cruise, m/s (the height loop's own work).
pub const Z_MARGIN_MPS: f64 = 0.02;

/// The older firmware's name of `MAV_GCS_SYSID`: read only when that one is not answered
/// (each unknown name costs the full bounded wait).
pub const OLD_SYSID_NAME: &str = "SYSID_MYGCS";

/// The parameters read first (the RC calibrations of the mapped channels follow, see
/// [`channel_names`]).
pub const NAMES: [&str; 12] = [
    "MAV_GCS_SYSID",
    "RC_OPTIONS",
    "RC_OVERRIDE_TIME",
    "SIMPLE_MODE",
    "RCMAP_ROLL",
    "RCMAP_PITCH",
    "RCMAP_THROTTLE",
    "RCMAP_YAW",
    "FLTMODE_CH",
    "MAX_VEL_XY",
    "MAX_VEL_Z",
    "MAX_VEL_YAW",
];

/// The four sticks, in `RCMAP_*` order.
pub const AXES: [&str; 4] = ["ROLL", "PITCH", "THROTTLE", "YAW"];

/// The parameter names of channel `n`'s calibration.
pub fn channel_names(n: u8) -> [String; 5] {
    ["MIN", "MAX", "TRIM", "DZ", "REVERSED"].map(|k| format!("RC{n}_{k}"))
}

/// Parameters as the flight controller answered them (a name it does not know is absent:
/// ArduPilot sends no reply at all for one).
pub type FcParams = BTreeMap<String, f32>;

/// Why the profile refuses to fly this flight controller: each names the parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error("{0}: no answer from the flight controller (needed by the ardupilot-blimp profile)")]
    Missing(String),
    #[error("MAV_GCS_SYSID: no answer (nor SYSID_MYGCS): RC overrides would be dropped")]
    NoOverrideSysid,
    #[error("{name} = {value}: RC overrides from that system id would be dropped (need 1..=255, not our own {ours})")]
    OverrideSysid { name: String, value: f32, ours: u8 },
    #[error("RC_OPTIONS = {0}: bit 1 (ignore MAVLink overrides) is set, every override would be dropped")]
    OverridesIgnored(f32),
    #[error("RC_OVERRIDE_TIME = {value}: must be > 0 and at least 3 setpoint periods ({need:.2} s): 0 disables overrides, -1 never lets a dead companion's sticks go")]
    OverrideTime { value: f32, need: f64 },
    #[error(
        "SIMPLE_MODE = {0}: must be 0 (simple mode turns the sticks into earth-frame velocities)"
    )]
    SimpleMode(f32),
    #[error("{name} = {value}: must be a channel 1..=8, distinct from the other sticks and from FLTMODE_CH = {mode_ch}")]
    BadMap {
        name: String,
        value: f32,
        mode_ch: f32,
    },
    #[error("RC{0}_MIN/MAX/TRIM/DZ leave no stick range (need MIN < TRIM-DZ <= TRIM+DZ < MAX)")]
    BadCalibration(u8),
    #[error("RC{0}_REVERSED is set: a reversed stick is not supported")]
    Reversed(u8),
    #[error(
        "MAX_VEL_XY = {value}: the surge {surge} m/s plus the wind fed forward {wind} m/s needs at least {need:.3} ((surge + wind) / {XY_SHARE})"
    )]
    Surge {
        value: f32,
        surge: f64,
        wind: f64,
        need: f64,
    },
    #[error("MAX_VEL_YAW = {value}: the plan's yaw rates reach {need:.3} rad/s")]
    YawRate { value: f32, need: f64 },
    #[error("MAX_VEL_Z = {value}: holding the cruise height over this terrain needs {need:.3} m/s ({share} of it)", share = super::height::Z_SHARE)]
    Climb { value: f32, need: f64 },
}

/// What the mission asks of the flight controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demands {
    /// The plan's surge, m/s.
    pub surge_mps: f64,
    /// The largest wind speed fed forward onto the sticks (the policy's designated wind), m/s;
    /// 0 without the feed-forward.
    pub wind_ff_mps: f64,
    /// The largest yaw rate the plan commands, rad/s.
    pub yaw_rate_rad_s: f64,
    /// The climb rate terrain following needs at cruise (steepest slope × surge), m/s.
    pub climb_mps: f64,
    /// The setpoint rate, Hz.
    pub setpoint_hz: f64,
    /// Our own (the vehicle's) system id.
    pub system_id: u8,
}

/// The checked mapping: which channel carries which stick, its calibration, full scales.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickMap {
    /// `(channel number 1..=8, calibration)` for roll, pitch, throttle, yaw.
    pub channels: [(u8, Channel); 4],
    pub max_vel_xy: f64,
    pub max_vel_z: f64,
    pub max_vel_yaw: f64,
    /// The system id our overrides must come from (`MAV_GCS_SYSID`).
    pub override_sysid: u8,
    pub height: HeightLoop,
}

fn get(p: &FcParams, name: &str) -> Result<f32, Refusal> {
    p.get(name)
        .copied()
        .filter(|v| v.is_finite())
        .ok_or_else(|| Refusal::Missing(name.to_string()))
}

/// Whether `need` is at most `have` (a NaN fits nothing).
fn fits(need: f64, have: f64) -> bool {
    need <= have
}

/// The channel numbers `RCMAP_ROLL/PITCH/THROTTLE/YAW` name (checked: 1..=8, distinct, not
/// the mode switch).
pub fn channel_map(p: &FcParams) -> Result<[u8; 4], Refusal> {
    let mode_ch = get(p, "FLTMODE_CH")?;
    let mut chans = [0u8; 4];
    for (i, axis) in AXES.iter().enumerate() {
        let name = format!("RCMAP_{axis}");
        let v = get(p, &name)?;
        let ok = v.fract() == 0.0
            && (1.0..=8.0).contains(&v)
            && v != mode_ch
            && !chans[..i].contains(&(v as u8));
        if !ok {
            return Err(Refusal::BadMap {
                name,
                value: v,
                mode_ch,
            });
        }
        chans[i] = v as u8;
    }
    Ok(chans)
}

/// Check the flight controller's parameters against what the mission asks; the stick map
/// when it can fly it. The checks run in the order a refusal has always been told: who may
/// override, how overrides are taken, the four channels, then the speed limits.
pub fn check(p: &FcParams, d: &Demands) -> Result<StickMap, Refusal> {
    let sysid = override_sysid(p, d)?;
    check_override_handling(p, d)?;
    let channels = calibrated_channels(p)?;
    let [xy, yaw, z] = speed_limits(p, d)?;
    Ok(StickMap {
        channels,
        max_vel_xy: xy as f64,
        max_vel_z: z as f64,
        max_vel_yaw: yaw as f64,
        override_sysid: sysid as u8,
        height: HeightLoop::for_max_vel_z(z as f64),
    })
}

/// The ground station's system id the flight controller takes overrides from (either
/// parameter name): a whole number in 1..=255 and not ours.
fn override_sysid(p: &FcParams, d: &Demands) -> Result<f32, Refusal> {
    let (name, sysid) = match (p.get("MAV_GCS_SYSID"), p.get("SYSID_MYGCS")) {
        (Some(v), _) => ("MAV_GCS_SYSID", *v),
        (None, Some(v)) => ("SYSID_MYGCS", *v),
        (None, None) => return Err(Refusal::NoOverrideSysid),
    };
    if !(sysid.fract() == 0.0 && (1.0..=255.0).contains(&sysid)) || sysid as u8 == d.system_id {
        return Err(Refusal::OverrideSysid {
            name: name.to_string(),
            value: sysid,
            ours: d.system_id,
        });
    }
    Ok(sysid)
}

/// Overrides heeded (RC_OPTIONS bit 1 clear), held for three setpoint periods at least, and
/// not turned by simple mode.
fn check_override_handling(p: &FcParams, d: &Demands) -> Result<(), Refusal> {
    let rc_options = get(p, "RC_OPTIONS")?;
    if (rc_options as u32) & 2 != 0 {
        return Err(Refusal::OverridesIgnored(rc_options));
    }
    let timeout = get(p, "RC_OVERRIDE_TIME")?;
    let need = 3.0 / d.setpoint_hz;
    if !(timeout > 0.0 && timeout as f64 >= need) {
        return Err(Refusal::OverrideTime {
            value: timeout,
            need,
        });
    }
    let simple = get(p, "SIMPLE_MODE")?;
    if simple != 0.0 {
        return Err(Refusal::SimpleMode(simple));
    }
    Ok(())
}

/// The four mapped channels with their calibration, each usable and not reversed.
fn calibrated_channels(p: &FcParams) -> Result<[(u8, Channel); 4], Refusal> {
    let map = channel_map(p)?;
    let mut channels = [(
        0u8,
        Channel {
            min: 0.0,
            max: 0.0,
            trim: 0.0,
            dz: 0.0,
        },
    ); 4];
    for (slot, &n) in channels.iter_mut().zip(map.iter()) {
        let [min, max, trim, dz, rev] = channel_names(n).map(|k| get(p, &k));
        let c = Channel {
            min: min? as f64,
            max: max? as f64,
            trim: trim? as f64,
            dz: dz? as f64,
        };
        if !c.usable() {
            return Err(Refusal::BadCalibration(n));
        }
        if rev? != 0.0 {
            return Err(Refusal::Reversed(n));
        }
        *slot = (n, c);
    }
    Ok(channels)
}

/// MAX_VEL_XY, MAX_VEL_YAW and MAX_VEL_Z, each wide enough for what the mission asks.
fn speed_limits(p: &FcParams, d: &Demands) -> Result<[f32; 3], Refusal> {
    let xy = get(p, "MAX_VEL_XY")?;
    // Forward the surge and the whole wind can add up (a tailwind); sideways the wind alone.
    let ground = d.surge_mps + d.wind_ff_mps;
    if !fits(ground, XY_SHARE * xy as f64) {
        return Err(Refusal::Surge {
            value: xy,
            surge: d.surge_mps,
            wind: d.wind_ff_mps,
            need: ground / XY_SHARE,
        });
    }
    let yaw = get(p, "MAX_VEL_YAW")?;
    if !fits(d.yaw_rate_rad_s, yaw as f64) {
        return Err(Refusal::YawRate {
            value: yaw,
            need: d.yaw_rate_rad_s,
        });
    }
    let z = get(p, "MAX_VEL_Z")?;
    let climb = d.climb_mps + Z_MARGIN_MPS;
    if !fits(climb, super::height::Z_SHARE * z as f64) {
        return Err(Refusal::Climb {
            value: z,
            need: climb,
        });
    }
    Ok([xy, yaw, z])
}

/// What ArduPilot's Blimp SITL (`../shared/ardupilot/`, `blimp.parm`) answered for the
/// parameters this profile reads (probe run 1): the fixture of the tests, and the reference
/// a fake or an imitation of that flight controller serves.
pub fn blimp_sitl_params() -> FcParams {
    let mut p: FcParams = [
        ("MAV_GCS_SYSID", 255.0),
        ("RC_OPTIONS", 32.0),
        ("RC_OVERRIDE_TIME", 3.0),
        ("SIMPLE_MODE", 0.0),
        ("RCMAP_ROLL", 1.0),
        ("RCMAP_PITCH", 2.0),
        ("RCMAP_THROTTLE", 3.0),
        ("RCMAP_YAW", 4.0),
        ("FLTMODE_CH", 5.0),
        ("MAX_VEL_XY", 0.2),
        ("MAX_VEL_Z", 0.2),
        ("MAX_VEL_YAW", 0.4),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v as f32))
    .collect();
    for n in 1..=4u8 {
        let dz = if n == 3 { 30.0 } else { 20.0 };
        for (k, v) in channel_names(n)
            .into_iter()
            .zip([1000.0, 2000.0, 1500.0, dz, 0.0])
        {
            p.insert(k, v);
        }
    }
    p
}

/// Eq. 6 as the GROUND velocity VELOCITY mode holds, in the body frame (forward, right, m/s):
/// the paper's airship flies the airspeed `surge` along its heading `h = (cos ψ, sin ψ)` and
/// drifts with the air, so over the ground it moves at `surge·h + w` (what the MDP's
/// displacement, eqs. 7-10, predicts). Forward that is `surge + w·h`, right `w·h⊥` with
/// `h⊥ = (−sin ψ, cos ψ)`. `wind_ne`: the wind the decisions fly on (north, east, m/s);
/// `None` (no wind known, or the feed-forward off): the plain mapping, `[surge, 0]`.
pub fn ground_velocity(surge_mps: f64, wind_ne: Option<[f64; 2]>, yaw_rad: f64) -> [f64; 2] {
    match wind_ne {
        Some([n, e]) if n.is_finite() && e.is_finite() && yaw_rad.is_finite() => {
            let (s, c) = yaw_rad.sin_cos();
            [surge_mps + n * c + e * s, -n * s + e * c]
        }
        _ => [surge_mps, 0.0],
    }
}

/// "Leave this channel as it is" on channels 1-8 (on 9-18 it is 0, which is what the rest
/// of the 18 slots hold).
pub const LEAVE: u16 = u16::MAX;
/// "Give this channel back to the radio" on channels 1-8.
pub const RELEASE: u16 = 0;

impl StickMap {
    /// The 18 channel values for setpoint `sp` flown as the body-frame ground velocity
    /// `ground_mps` (forward, right; see [`ground_velocity`]), the vehicle at local NED z
    /// `z_ned_m`, the target height rising at `target_rate_up_mps`: our four sticks, every
    /// other channel left alone (ch5 is the pilot's mode switch).
    pub fn frame(
        &self,
        sp: &BodySetpoint,
        ground_mps: [f64; 2],
        z_ned_m: Option<f64>,
        target_rate_up_mps: f64,
    ) -> [u16; 18] {
        let up = match z_ned_m {
            Some(z) => self.height.climb_rate(-sp.z_ned_m, -z, target_rate_up_mps),
            None => 0.0,
        };
        let fractions = [
            ground_mps[1] / self.max_vel_xy,
            ground_mps[0] / self.max_vel_xy,
            up / self.max_vel_z,
            sp.yaw_rate_rad_s / self.max_vel_yaw,
        ];
        let mut out = self.others();
        for ((n, c), f) in self.channels.iter().zip(fractions) {
            out[*n as usize - 1] = pwm::to_pwm(c, f);
        }
        out
    }

    /// `ground` (body forward, right, m/s) held within `XY_SHARE · MAX_VEL_XY` per axis, and
    /// whether it had to be (the FC cannot be asked for more: the rest is its margin).
    pub fn limit(&self, ground: [f64; 2]) -> ([f64; 2], bool) {
        let lim = XY_SHARE * self.max_vel_xy;
        let held = ground.map(|g| g.clamp(-lim, lim));
        (held, held != ground)
    }

    /// The frame that hands our four sticks back to the radio (0), leaving the rest alone.
    pub fn release(&self) -> [u16; 18] {
        let mut out = self.others();
        for (n, _) in &self.channels {
            out[*n as usize - 1] = RELEASE;
        }
        out
    }

    fn others(&self) -> [u16; 18] {
        let mut out = [0u16; 18];
        out[..8].fill(LEAVE);
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub fn sitl_params() -> FcParams {
        blimp_sitl_params()
    }

    pub const INTEROP: Demands = Demands {
        surge_mps: 0.15,
        wind_ff_mps: 0.0,
        yaw_rate_rad_s: 0.0524,
        climb_mps: 0.0,
        setpoint_hz: 10.0,
        system_id: 1,
    };

    #[test]
    fn the_sitl_flies_the_interop_mission_with_the_measured_sticks() {
        let m = check(&sitl_params(), &INTEROP).unwrap();
        assert_eq!(m.override_sysid, 255);
        let sp = BodySetpoint {
            surge_mps: 0.15,
            yaw_rate_rad_s: 3f64.to_radians(),
            z_ned_m: -2.0,
        };
        // At the target height: no climb; 0.15 m/s → 1880, 3 deg/s → 1583 (probe run 7).
        let f = m.frame(&sp, [0.15, 0.0], Some(-2.0), 0.0);
        assert_eq!(
            &f[..8],
            &[1500, 1880, 1500, 1583, LEAVE, LEAVE, LEAVE, LEAVE]
        );
        assert!(f[8..].iter().all(|&c| c == 0));
        // 2 m below: climb at 0.16 m/s (0.8 of MAX_VEL_Z 0.2) through the DZ-30 throttle.
        let f = m.frame(&sp, [0.15, 0.0], Some(0.0), 0.0);
        assert_eq!(f[2], pwm::to_pwm(&m.channels[2].1, 0.8));
        assert_eq!(f[2], 1906);
        // No height yet: hold whatever height the FC has.
        assert_eq!(m.frame(&sp, [0.15, 0.0], None, 0.0)[2], 1500);
        let r = m.release();
        assert_eq!(&r[..8], &[0, 0, 0, 0, LEAVE, LEAVE, LEAVE, LEAVE]);
    }

    #[test]
    fn a_remapped_stick_moves_with_its_channel() {
        let mut p = sitl_params();
        p.insert("RCMAP_YAW".into(), 6.0);
        for (k, v) in channel_names(6)
            .into_iter()
            .zip([1100.0, 1900.0, 1500.0, 10.0, 0.0])
        {
            p.insert(k, v);
        }
        let m = check(&p, &INTEROP).unwrap();
        let sp = BodySetpoint {
            surge_mps: 0.0,
            yaw_rate_rad_s: 0.4,
            z_ned_m: 0.0,
        };
        let f = m.frame(&sp, [0.0, 0.0], Some(0.0), 0.0);
        assert_eq!((f[3], f[5]), (LEAVE, 1900));
        assert_eq!(m.release()[5], RELEASE);
    }

    #[test]
    fn the_ground_velocity_is_the_drifting_airships() {
        let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-12;
        // Heading south (the paper's start) into a 0.4 m/s wind towards north: 0.6 m/s over
        // ground, nothing sideways.
        let south = std::f64::consts::PI;
        assert!(near(
            ground_velocity(1.0, Some([0.4, 0.0]), south),
            [0.6, 0.0]
        ));
        // Heading north, the wind towards east: drift to the right at the wind's speed.
        assert!(near(
            ground_velocity(1.0, Some([0.0, 0.3]), 0.0),
            [1.0, 0.3]
        ));
        // Heading east, the wind towards north: drift to the left.
        let east = std::f64::consts::FRAC_PI_2;
        assert!(near(
            ground_velocity(1.0, Some([0.3, 0.0]), east),
            [1.0, -0.3]
        ));
        // It is the airship's ground velocity turned into the body: |surge·h + w| agrees.
        let (psi, w) = (2.1, [0.25, -0.35]);
        let g = ground_velocity(0.8, Some(w), psi);
        let ned = [0.8 * psi.cos() + w[0], 0.8 * psi.sin() + w[1]];
        assert!((g[0].hypot(g[1]) - ned[0].hypot(ned[1])).abs() < 1e-12);
        // No wind known (or a NaN): the plain mapping.
        assert_eq!(ground_velocity(0.7, None, 1.0), [0.7, 0.0]);
        assert_eq!(ground_velocity(0.7, Some([f64::NAN, 0.0]), 1.0), [0.7, 0.0]);
    }

    #[test]
    fn the_wind_fed_forward_must_fit_the_sticks() {
        let mut p = sitl_params();
        p.insert("MAX_VEL_XY".into(), 1.6);
        let paper = Demands {
            surge_mps: 1.0,
            wind_ff_mps: 0.4,
            ..INTEROP
        };
        // 1.4 m/s fits 0.9 × 1.6 = 1.44; with MAX_VEL_XY 1.2 it does not, and says why.
        let m = check(&p, &paper).unwrap();
        p.insert("MAX_VEL_XY".into(), 1.2);
        let e = check(&p, &paper).unwrap_err().to_string();
        assert!(
            e.contains("MAX_VEL_XY = 1.2") && e.contains("wind fed forward 0.4"),
            "{e}"
        );
        // In flight a stronger wind than planned is held to the share, and said.
        assert_eq!(m.limit([1.2, -0.3]), ([1.2, -0.3], false));
        let (g, held) = m.limit([1.6, -1.5]);
        assert!(
            held && (g[0] - 1.44).abs() < 1e-6 && (g[1] + 1.44).abs() < 1e-6,
            "{g:?}"
        );
        // Forward 0.6 m/s, right 0.2 m/s onto roll (ch1) and pitch (ch2) through the DZ 20
        // sticks: 1520 + 0.375 × 480 = 1700, 1520 + 0.125 × 480 = 1580.
        let sp = BodySetpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: -2.0,
        };
        let f = m.frame(&sp, [0.6, 0.2], Some(-2.0), 0.0);
        assert_eq!(&f[..4], &[1580, 1700, 1500, 1500]);
    }

    #[test]
    fn each_refusal_names_its_parameter() {
        let with = |k: &str, v: f32| {
            let mut p = sitl_params();
            p.insert(k.into(), v);
            p
        };
        let without = |k: &str| {
            let mut p = sitl_params();
            p.remove(k);
            p
        };
        let cases: Vec<(FcParams, Demands, &str)> = vec![
            (with("SIMPLE_MODE", 1.0), INTEROP, "SIMPLE_MODE"),
            (with("MAX_VEL_XY", 0.15), INTEROP, "MAX_VEL_XY"),
            (with("MAX_VEL_YAW", 0.05), INTEROP, "MAX_VEL_YAW"),
            (
                sitl_params(),
                Demands {
                    climb_mps: 0.3,
                    ..INTEROP
                },
                "MAX_VEL_Z",
            ),
            (with("MAV_GCS_SYSID", 1.0), INTEROP, "MAV_GCS_SYSID = 1"),
            (with("MAV_GCS_SYSID", 0.0), INTEROP, "MAV_GCS_SYSID = 0"),
            (
                without("MAV_GCS_SYSID"),
                INTEROP,
                "MAV_GCS_SYSID: no answer",
            ),
            (with("RC_OPTIONS", 34.0), INTEROP, "RC_OPTIONS"),
            (with("RC_OVERRIDE_TIME", 0.0), INTEROP, "RC_OVERRIDE_TIME"),
            (with("RC_OVERRIDE_TIME", -1.0), INTEROP, "RC_OVERRIDE_TIME"),
            (with("RCMAP_YAW", 2.0), INTEROP, "RCMAP_YAW"),
            (with("RCMAP_PITCH", 5.0), INTEROP, "RCMAP_PITCH"),
            (with("RCMAP_ROLL", 9.0), INTEROP, "RCMAP_ROLL"),
            (with("RC2_DZ", 600.0), INTEROP, "RC2_"),
            (with("RC4_REVERSED", 1.0), INTEROP, "RC4_REVERSED"),
            (without("RC3_TRIM"), INTEROP, "RC3_TRIM"),
            (without("MAX_VEL_Z"), INTEROP, "MAX_VEL_Z"),
        ];
        for (p, d, name) in cases {
            let e = check(&p, &d).unwrap_err().to_string();
            assert!(e.contains(name), "{name}: {e}");
        }
        // The older firmware's name serves when the new one is absent.
        let mut p = without("MAV_GCS_SYSID");
        p.insert("SYSID_MYGCS".into(), 254.0);
        assert_eq!(check(&p, &INTEROP).unwrap().override_sysid, 254);
    }
}
