//! PURE: the SITL's `ardupilot-blimp` flight-controller profile (`leeway-sitl --fc-profile
//! ardupilot-blimp`): what ArduPilot Blimp does with a companion's MAVLink, as measured
//! against ArduPilot's own Blimp SITL (`results/ardupilot-blimp/firmware-probe.md`) and read
//! from its source, imitated on our airship.
//!
//! - Modes LAND 0, MANUAL 1, VELOCITY 2, LOITER 3, RTL 4 ([`modes`]); any other number is
//!   refused ("No such mode N", FAILED). It boots in LOITER (the simulated receiver's mode
//!   switch sits in slot 4, as the real SITL's does 2 s after boot).
//! - `RC_CHANNELS_OVERRIDE` is taken only from the system id in `MAV_GCS_SYSID` (any
//!   component); from any other id it is dropped without a word. Per channel 1-8: 0 hands
//!   the channel back to the radio, `UINT16_MAX` leaves it as it is, a value overrides it
//!   (last writer wins). An override lapses `RC_OVERRIDE_TIME` s after it was last set (−1:
//!   never; 0 disables overrides), and `RC_OPTIONS` bit 1 ignores them all. The simulated
//!   radio has its sticks centred (every channel at its trim), so a lapse centres the sticks.
//! - VELOCITY: the sticks (`RCMAP_*`, each scaled by `RCn_MIN/MAX/TRIM/DZ/REVERSED` as the
//!   firmware's dead-zone scaling, [`stick_fraction`]) × `MAX_VEL_XY` (forward, right),
//!   `MAX_VEL_Z` (up), `MAX_VEL_YAW` (yaw rate), body frame (SIMPLE_MODE 0), held as a GROUND
//!   velocity ([`crate::controller::velocity_hold`]). LOITER: the same hold at zero. MANUAL,
//!   LAND and RTL fly as our hold mode (zero airspeed, keep the height): they are not
//!   imitated further (the daemon never commands them; to it they are the pilot's).
//! - No wind measurement: `WIND` always says direction −180, speed 0 (what the firmware sends
//!   without an airspeed sensor), and there is no `WIND_COV`.
//! - The parameters above are served over the parameter protocol; a name it does not know
//!   gets no reply at all, as the firmware's.
//!
//! Not imitated: the radio failsafe without a receiver (the simulated radio is always there),
//! the EKF's 42 s wait for a position, MANUAL's stick-to-thrust passthrough.

use super::plant::{Mode, VelocityCommand};
use std::collections::BTreeMap;

/// ArduPilot Blimp's mode numbers (HEARTBEAT.custom_mode, DO_SET_MODE param2).
pub mod modes {
    pub const LAND: u32 = 0;
    pub const MANUAL: u32 = 1;
    pub const VELOCITY: u32 = 2;
    pub const LOITER: u32 = 3;
    pub const RTL: u32 = 4;
}

/// The mode number's name (`None`: the firmware has no such mode).
pub fn mode_name(mode: u32) -> Option<&'static str> {
    Some(match mode {
        modes::LAND => "LAND",
        modes::MANUAL => "MANUAL",
        modes::VELOCITY => "VELOCITY",
        modes::LOITER => "LOITER",
        modes::RTL => "RTL",
        _ => return None,
    })
}

/// How the plant flies a mode: VELOCITY and LOITER hold a ground velocity (guided), the
/// others fly as our hold.
pub fn plant_mode(mode: u32) -> Mode {
    match mode {
        modes::VELOCITY | modes::LOITER => Mode::Guided,
        _ => Mode::Hold,
    }
}

/// The parameters served by default: what ArduPilot's Blimp SITL answered (the daemon's
/// record of it, [`leeway::fc::ardupilot::blimp_sitl_params`]), with the full
/// scales sized for OUR airship (`blimp-5m`: cruise 1 m/s; the firmware SITL's 0.2 m/s would
/// not carry the paper's surge): `MAX_VEL_XY` 1.6 m/s, `MAX_VEL_Z` 8 m/s. The former carries
/// the surge 1 m/s plus the paper's strongest designated wind 0.4 m/s within 0.9 of the full
/// scale (what the daemon asks when it feeds the wind forward onto the sticks), and 1 m/s is
/// a whole 300 µs of the pitch stick (1820), so the plain surge is not quantised. The latter is far
/// beyond the airship's own 0.5 m/s climb limit (a full scale beyond what the vehicle can do
/// simply saturates, in the firmware as here), because the daemon refuses a `MAX_VEL_Z` below
/// what terrain following over the steepest ground of the whole grid would ask at cruise
/// (hill B's flank: 4.96 m/s, over 0.8 of the full scale), whether or not the plan flies there.
/// `--fc-param NAME=VALUE` changes any of them.
pub fn default_params() -> BTreeMap<String, f32> {
    let mut p = leeway::fc::ardupilot::blimp_sitl_params();
    p.insert("MAX_VEL_XY".into(), 1.6);
    p.insert("MAX_VEL_Z".into(), 8.0);
    p
}

/// The firmware's dead-zone stick scaling of one channel to [−1, 1] (its
/// `pwm_to_angle_dz_trim` over the stick range): the pulse is first held within
/// `[min, max]`; above `trim + dz` it scales to `(pwm − (trim+dz)) / (max − (trim+dz))`,
/// below `trim − dz` to `(pwm − (trim−dz)) / ((trim−dz) − min)`, 0 between.
pub fn stick_fraction(pwm: u16, min: f64, max: f64, trim: f64, dz: f64, reversed: bool) -> f64 {
    let r = (pwm as f64).clamp(min.min(max), max.max(min));
    let hi = trim + dz;
    let lo = trim - dz;
    let f = if r > hi && max != hi {
        (r - hi) / (max - hi)
    } else if r < lo && lo != min {
        (r - lo) / (lo - min)
    } else {
        0.0
    };
    let f = if f.is_finite() {
        f.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    if reversed {
        -f
    } else {
        f
    }
}

/// `RC_CHANNELS_OVERRIDE`'s "leave this channel as it is".
pub const LEAVE: u16 = u16::MAX;
/// `RC_CHANNELS_OVERRIDE`'s "hand this channel back to the radio".
pub const RELEASE: u16 = 0;

/// Channels 1-8 of an override (9-18 are not flown by the Blimp's sticks or mode switch).
pub fn override_channels(r: &leeway::link::dialect::RC_CHANNELS_OVERRIDE_DATA) -> [u16; 8] {
    [
        r.chan1_raw,
        r.chan2_raw,
        r.chan3_raw,
        r.chan4_raw,
        r.chan5_raw,
        r.chan6_raw,
        r.chan7_raw,
        r.chan8_raw,
    ]
}

/// The parameters VELOCITY mode reads every loop, taken from the table once (and again
/// after each `PARAM_SET`): looked up by name every step, formatted and compared as strings,
/// they cost an in-process `ardupilot-blimp` flight more than its simulator's steps. Each
/// holds the table's raw value (`None`: absent), so a use reads what [`BlimpFc::get`] would.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LoopParams {
    override_time: Option<f32>,
    /// `RCMAP_*` of [`AXES`].
    map: [Option<f32>; 4],
    /// `MAX_VEL_XY`, `MAX_VEL_Z`, `MAX_VEL_YAW`.
    max_vel: [Option<f32>; 3],
    /// Channels 1-8: `RCn_*` of [`RC_KEYS`].
    rc: [[Option<f32>; 5]; 8],
}

/// The stick axes VELOCITY mode reads, in [`LoopParams::map`]'s order.
const AXES: [&str; 4] = ["PITCH", "ROLL", "THROTTLE", "YAW"];
/// A channel's parameters, in [`LoopParams::rc`]'s order.
const RC_KEYS: [&str; 5] = ["MIN", "MAX", "TRIM", "DZ", "REVERSED"];

impl LoopParams {
    fn of(p: &BTreeMap<String, f32>) -> LoopParams {
        let get = |name: &str| p.get(name).copied();
        LoopParams {
            override_time: get("RC_OVERRIDE_TIME"),
            map: AXES.map(|a| get(&format!("RCMAP_{a}"))),
            max_vel: ["MAX_VEL_XY", "MAX_VEL_Z", "MAX_VEL_YAW"].map(get),
            rc: std::array::from_fn(|i| RC_KEYS.map(|k| get(&format!("RC{}_{k}", i + 1)))),
        }
    }
}

/// A raw parameter as a number: NaN when absent (as [`BlimpFc::get`]).
fn value(v: Option<f32>) -> f64 {
    v.map_or(f64::NAN, f64::from)
}

/// The imitated flight controller's RC and parameter state.
#[derive(Debug, Clone, PartialEq)]
pub struct BlimpFc {
    params: BTreeMap<String, f32>,
    /// What the loop reads of `params`, kept equal to it.
    looped: LoopParams,
    /// Channels 1-8: the override's value and when it was last set (simulation s).
    overrides: [Option<(u16, f64)>; 8],
    /// Overrides taken and dropped (wrong system id, or overrides off).
    pub taken: u64,
    pub dropped: u64,
}

impl BlimpFc {
    pub fn new(params: BTreeMap<String, f32>) -> BlimpFc {
        BlimpFc {
            looped: LoopParams::of(&params),
            params,
            overrides: [None; 8],
            taken: 0,
            dropped: 0,
        }
    }

    pub fn params(&self) -> &BTreeMap<String, f32> {
        &self.params
    }

    /// `PARAM_SET`: only names it has (as the firmware: an unknown name changes nothing).
    pub fn set_param(&mut self, name: &str, value: f32) -> bool {
        match self.params.get_mut(name) {
            Some(v) if value.is_finite() => {
                *v = value;
                self.looped = LoopParams::of(&self.params);
                true
            }
            _ => false,
        }
    }

    fn get(&self, name: &str) -> f64 {
        self.params.get(name).map_or(f64::NAN, |v| *v as f64)
    }

    /// The system id overrides must come from (`MAV_GCS_SYSID`; none if unusable).
    pub fn override_sysid(&self) -> Option<u8> {
        let v = self.get("MAV_GCS_SYSID");
        (v.fract() == 0.0 && (1.0..=255.0).contains(&v)).then_some(v as u8)
    }

    /// An `RC_CHANNELS_OVERRIDE` of channels 1-8 from system `sysid` at `now_s`: whether it
    /// was taken.
    pub fn take_override(&mut self, sysid: u8, ch: [u16; 8], now_s: f64) -> bool {
        let ignored = (self.get("RC_OPTIONS") as u32) & 2 != 0;
        let off = self.get("RC_OVERRIDE_TIME") == 0.0;
        if self.override_sysid() != Some(sysid) || ignored || off {
            self.dropped += 1;
            return false;
        }
        for (slot, &v) in self.overrides.iter_mut().zip(ch.iter()) {
            match v {
                LEAVE => {}
                RELEASE => *slot = None,
                v => *slot = Some((v, now_s)),
            }
        }
        self.taken += 1;
        true
    }

    /// The radio's pulse on channel `n` (1-8): its trim (sticks centred, the mode switch
    /// where the trim puts it).
    fn radio(&self, n: usize) -> u16 {
        let t = value(self.looped.rc[n - 1][2]);
        if t.is_finite() && (800.0..=2200.0).contains(&t) {
            t as u16
        } else {
            1500
        }
    }

    /// The pulses the flight controller flies on channels 1-8 at `now_s`: a live override,
    /// else the radio's.
    pub fn channels(&self, now_s: f64) -> [u16; 8] {
        let timeout = value(self.looped.override_time);
        let mut out = [0u16; 8];
        for (i, o) in self.overrides.iter().enumerate() {
            out[i] = match o {
                Some((v, at)) if timeout < 0.0 || now_s - at < timeout => *v,
                _ => self.radio(i + 1),
            };
        }
        out
    }

    /// The stick fraction of axis `AXES[axis]` on channels `ch` (0 if its `RCMAP_*` channel
    /// is unusable).
    fn stick(&self, axis: usize, ch: &[u16; 8]) -> f64 {
        let n = value(self.looped.map[axis]);
        if !(n.fract() == 0.0 && (1.0..=8.0).contains(&n)) {
            return 0.0;
        }
        let n = n as usize;
        let c = |k: usize| value(self.looped.rc[n - 1][k]);
        stick_fraction(ch[n - 1], c(0), c(1), c(2), c(3), c(4) != 0.0)
    }

    /// What VELOCITY mode commands at `now_s` (body frame; SIMPLE_MODE is not imitated).
    pub fn command(&self, now_s: f64) -> VelocityCommand {
        let ch = self.channels(now_s);
        let scale = |i: usize| {
            let v = value(self.looped.max_vel[i]);
            if v.is_finite() {
                v
            } else {
                0.0
            }
        };
        let (xy, z, yaw) = (scale(0), scale(1), scale(2));
        VelocityCommand {
            forward_mps: self.stick(0, &ch) * xy,
            right_mps: self.stick(1, &ch) * xy,
            up_mps: self.stick(2, &ch) * z,
            yaw_rate_rad_s: self.stick(3, &ch) * yaw,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fc() -> BlimpFc {
        let mut p = default_params();
        p.insert("MAX_VEL_XY".into(), 0.2);
        p.insert("MAX_VEL_Z".into(), 0.2);
        BlimpFc::new(p)
    }

    /// VELOCITY mode flies the parameters as they are now: a `PARAM_SET` of a speed limit, a
    /// channel's direction or a stick map changes the very next command (the loop reads
    /// them from its own copy, which must follow the table).
    #[test]
    fn a_param_set_changes_the_next_command() {
        let mut f = fc();
        let ch = [LEAVE, 1800, LEAVE, LEAVE, LEAVE, LEAVE, LEAVE, LEAVE];
        assert!(f.take_override(255, ch, 0.0));
        let before = f.command(0.0).forward_mps;
        assert!(before > 0.05, "{before}");
        assert!(f.set_param("MAX_VEL_XY", 0.4));
        assert_eq!(f.command(0.0).forward_mps, 2.0 * before);
        assert!(f.set_param("RC2_REVERSED", 1.0));
        assert_eq!(f.command(0.0).forward_mps, -2.0 * before);
        assert!(f.set_param("RCMAP_PITCH", 3.0));
        assert_eq!(
            f.command(0.0).forward_mps,
            0.0,
            "channel 3 sits at its trim"
        );
        assert!(f.set_param("RC_OVERRIDE_TIME", 0.5));
        assert_eq!(f.channels(1.0)[1], 1500, "the override timed out");
    }

    #[test]
    fn the_scaling_matches_the_firmware_measured_on_its_sitl() {
        // Steady forward speeds at MAX_VEL_XY 0.2 (probe run 1): 1520 → 0.0001 (dead zone),
        // 1550 → 0.0136, 1600 → 0.0332, 1800 → 0.1166, 2000 → 0.2003, 1000 → −0.1989.
        let mut f = fc();
        for (pwm, measured) in [
            (1520, 0.0001),
            (1550, 0.0136),
            (1600, 0.0332),
            (1800, 0.1166),
            (2000, 0.2003),
            (1000, -0.1989),
        ] {
            f.take_override(
                255,
                [LEAVE, pwm, LEAVE, LEAVE, LEAVE, LEAVE, LEAVE, LEAVE],
                0.0,
            );
            let v = f.command(0.0).forward_mps;
            assert!((v - measured).abs() < 0.0015, "{pwm}: {v} vs {measured}");
        }
        // Yaw 1700 → 0.15 rad/s at MAX_VEL_YAW 0.4 (measured on the firmware), throttle's
        // dead zone is 30: 1800 → up 0.2 × 270/470 = 0.1149 (measured 0.1072 after 20 s).
        f.take_override(
            255,
            [1500, 1500, 1800, 1700, LEAVE, LEAVE, LEAVE, LEAVE],
            0.0,
        );
        let c = f.command(0.0);
        assert!((c.yaw_rate_rad_s - 0.15).abs() < 1e-6, "{c:?}");
        assert!((c.up_mps - 0.2 * 270.0 / 470.0).abs() < 1e-6, "{c:?}");
        assert_eq!(c.right_mps, 0.0);
        // Out of range pulses are held within MIN..MAX; a reversed channel flips.
        assert_eq!(
            stick_fraction(2300, 1000.0, 2000.0, 1500.0, 20.0, false),
            1.0
        );
        assert_eq!(stick_fraction(900, 1000.0, 2000.0, 1500.0, 20.0, true), 1.0);
        // A remapped pitch stick (RCMAP_PITCH 4, RCMAP_YAW 2) reads channel 4.
        f.set_param("RCMAP_PITCH", 4.0);
        f.set_param("RCMAP_YAW", 2.0);
        f.take_override(
            255,
            [1500, 1500, 1500, 2000, LEAVE, LEAVE, LEAVE, LEAVE],
            0.0,
        );
        assert!((f.command(0.0).forward_mps - 0.2).abs() < 1e-6);
    }

    #[test]
    fn overrides_come_only_from_the_gcs_sysid_and_lapse_after_the_override_time() {
        let mut f = fc();
        let frame = [1500, 2000, 1500, 1500, LEAVE, LEAVE, LEAVE, LEAVE];
        assert!(!f.take_override(200, frame, 0.0), "not MAV_GCS_SYSID");
        assert_eq!(f.command(0.0).forward_mps, 0.0);
        assert!(f.take_override(255, frame, 10.0));
        assert_eq!(f.channels(10.0)[..5], [1500, 2000, 1500, 1500, 1500]);
        // RC_OVERRIDE_TIME 3: live at 12.99 s, the sticks centred at 13 s.
        assert!((f.command(12.99).forward_mps - 0.2).abs() < 1e-6);
        assert_eq!(f.command(13.0).forward_mps, 0.0);
        assert_eq!(f.channels(13.0)[1], 1500);
        // 0 releases a channel at once; UINT16_MAX leaves it.
        f.take_override(255, frame, 20.0);
        f.take_override(255, [LEAVE, LEAVE, LEAVE, 1600, 0, 0, 0, 0], 20.5);
        assert_eq!(f.channels(20.5)[1], 2000);
        assert_eq!(f.channels(20.5)[3], 1600);
        f.take_override(255, [0, 0, 0, 0, LEAVE, LEAVE, LEAVE, LEAVE], 21.0);
        assert_eq!(f.channels(21.0)[..4], [1500; 4]);
        // Another MAV_GCS_SYSID; RC_OPTIONS bit 1 and RC_OVERRIDE_TIME 0 drop every one;
        // RC_OVERRIDE_TIME −1 never lets go.
        f.set_param("MAV_GCS_SYSID", 200.0);
        assert!(f.take_override(200, frame, 30.0));
        assert!(!f.take_override(255, frame, 30.0));
        f.set_param("RC_OPTIONS", 34.0);
        assert!(!f.take_override(200, frame, 31.0));
        f.set_param("RC_OPTIONS", 32.0);
        f.set_param("RC_OVERRIDE_TIME", 0.0);
        assert!(!f.take_override(200, frame, 31.0));
        f.set_param("RC_OVERRIDE_TIME", -1.0);
        assert!(f.take_override(200, frame, 32.0));
        assert!((f.command(1e6).forward_mps - 0.2).abs() < 1e-6);
        assert_eq!((f.taken, f.dropped), (6, 4));
        assert!(!f.set_param("NO_SUCH_PARAM", 1.0));
        assert!(f.params().get("NO_SUCH_PARAM").is_none());
    }

    #[test]
    fn modes_are_the_firmwares() {
        assert_eq!(
            (0..=5).map(mode_name).collect::<Vec<_>>(),
            [
                Some("LAND"),
                Some("MANUAL"),
                Some("VELOCITY"),
                Some("LOITER"),
                Some("RTL"),
                None
            ]
        );
        assert_eq!(plant_mode(modes::VELOCITY), Mode::Guided);
        assert_eq!(plant_mode(modes::LOITER), Mode::Guided);
        assert_eq!(plant_mode(modes::MANUAL), Mode::Hold);
    }
}
