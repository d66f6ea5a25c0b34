//! PURE: what the `ardupilot-blimp` profile's `RC_CHANNELS_OVERRIDE` sticks command, read back
//! from the flight controller's own parameters.
//!
//! ArduPilot Blimp has no setpoint handler; the profile flies it with RC overrides in VELOCITY
//! mode ([`crate::fc::ardupilot`]): the yaw stick is a yaw rate (× `MAX_VEL_YAW`, rad/s), the
//! pitch stick a body-forward ground velocity (× `MAX_VEL_XY`), the throttle a climb rate
//! (× `MAX_VEL_Z`), each through its channel's dead-zone scaling ([`crate::fc::pwm`]). So a
//! tlog of that flight carries sticks, and the rates they asked for follow from the
//! parameters: `RCMAP_*` and `FLTMODE_CH` (which channel is which stick), `RCn_MIN/MAX/TRIM/DZ/
//! REVERSED` (the channel's calibration) and the three `MAX_VEL_*`. The profile reads them at
//! start, so the flight controller's `PARAM_VALUE` answers are in the log; a log without them
//! (a ground station that did not ask) takes them as stated (`leeway identify --fc-param
//! NAME=VALUE`), and when neither gives one the error names every parameter missing.

use crate::fc::ardupilot::{channel_map, channel_names, FcParams, Refusal};
use crate::fc::pwm::{self, Channel};

/// One stick: its channel, the channel's calibration and the command at full stick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickAxis {
    /// The RC channel, 1..=8.
    pub channel: u8,
    pub calibration: Channel,
    /// The command at full stick (`MAX_VEL_*`: rad/s for yaw, m/s for pitch and throttle).
    pub full_scale: f64,
}

impl StickAxis {
    /// The command an override frame's 18 channel values ask on this stick, or `None` when the
    /// frame does not fly it (0: given back to the radio; `u16::MAX`: left as it is, so the
    /// command is whatever else is flying it, not ours).
    pub fn command(&self, raw: &[u16; 18]) -> Option<f64> {
        let v = raw[self.channel as usize - 1];
        (v != 0 && v != u16::MAX)
            .then(|| self.full_scale * pwm::fraction(&self.calibration, v as f64))
    }
}

/// The sticks of the profile's overrides, each scaled, or why it cannot be (the parameters
/// missing or unusable, named).
#[derive(Debug, Clone, PartialEq)]
pub struct StickScaling {
    /// The yaw stick, in rad/s at full stick.
    pub yaw: StickAxis,
    /// The pitch stick (body-forward ground velocity), m/s.
    pub pitch: Result<StickAxis, String>,
    /// The throttle (climb rate), m/s.
    pub throttle: Result<StickAxis, String>,
}

/// `RCMAP_*` order: roll, pitch, throttle, yaw.
const PITCH: usize = 1;
const THROTTLE: usize = 2;
const YAW: usize = 3;

/// How the sticks scale, from `params` (the log's `PARAM_VALUE`s with the stated ones filling
/// in what the log lacks). The yaw stick must scale (it is what every yaw key is fitted to);
/// the error names each parameter missing and how to state it.
pub fn scaling(params: &FcParams) -> Result<StickScaling, String> {
    let map = channel_map(params).map_err(|e| explain(params, e, &map_names()))?;
    let axis = |slot: usize, full: &str| -> Result<StickAxis, String> {
        let n = map[slot];
        let mut needed: Vec<String> = channel_names(n).into();
        needed.push(full.to_string());
        let missing: Vec<&str> = needed
            .iter()
            .filter(|k| !params.contains_key(*k))
            .map(String::as_str)
            .collect();
        if !missing.is_empty() {
            return Err(missing_message(&missing));
        }
        let [min, max, trim, dz, reversed] = channel_names(n).map(|k| params[&k] as f64);
        let calibration = Channel { min, max, trim, dz };
        if !calibration.usable() {
            return Err(Refusal::BadCalibration(n).to_string());
        }
        if reversed != 0.0 {
            return Err(Refusal::Reversed(n).to_string());
        }
        let full_scale = params[full] as f64;
        if !(full_scale.is_finite() && full_scale > 0.0) {
            return Err(format!(
                "{full} = {full_scale}: a stick's full scale must be > 0"
            ));
        }
        Ok(StickAxis {
            channel: n,
            calibration,
            full_scale,
        })
    };
    Ok(StickScaling {
        yaw: axis(YAW, "MAX_VEL_YAW").map_err(|e| format!("the yaw stick: {e}"))?,
        pitch: axis(PITCH, "MAX_VEL_XY").map_err(|e| format!("the pitch stick: {e}")),
        throttle: axis(THROTTLE, "MAX_VEL_Z").map_err(|e| format!("the throttle: {e}")),
    })
}

fn map_names() -> Vec<String> {
    let mut v: Vec<String> = crate::fc::ardupilot::AXES
        .iter()
        .map(|a| format!("RCMAP_{a}"))
        .collect();
    v.push("FLTMODE_CH".into());
    v
}

/// A channel map's refusal, with every missing parameter of the map named at once.
fn explain(params: &FcParams, e: Refusal, names: &[String]) -> String {
    let missing: Vec<&str> = names
        .iter()
        .filter(|k| !params.contains_key(*k))
        .map(String::as_str)
        .collect();
    if missing.is_empty() {
        e.to_string()
    } else {
        missing_message(&missing)
    }
}

fn missing_message(missing: &[&str]) -> String {
    format!(
        "the log has no PARAM_VALUE for {} and none was stated (give each as --fc-param \
         NAME=VALUE, the flight controller's own values)",
        missing.join(", ")
    )
}

/// One stated parameter, `NAME=VALUE` (the firmware's name, upper case, and a finite number).
pub fn parse_param(s: &str) -> Result<(String, f32), String> {
    let (name, value) = s.split_once('=').ok_or_else(|| {
        format!("--fc-param {s:?}: expected NAME=VALUE (for example MAX_VEL_YAW=0.4)")
    })?;
    let name = name.trim();
    let ok_name = !name.is_empty()
        && name.len() <= 16
        && name
            .chars()
            .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_');
    if !ok_name {
        return Err(format!(
            "--fc-param {s:?}: {name:?} is not a parameter name (upper case, digits, _; at most 16)"
        ));
    }
    let v: f32 = value
        .trim()
        .parse()
        .map_err(|_| format!("--fc-param {s:?}: {:?} is not a number", value.trim()))?;
    if !v.is_finite() {
        return Err(format!("--fc-param {s:?}: the value is not finite"));
    }
    Ok((name.to_string(), v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fc::ardupilot::blimp_sitl_params;

    fn frame(ch: &[(usize, u16)]) -> [u16; 18] {
        let mut f = [0u16; 18];
        f[..8].fill(u16::MAX);
        for &(n, v) in ch {
            f[n - 1] = v;
        }
        f
    }

    #[test]
    fn the_sitl_sticks_scale_to_the_rates_the_profile_asked() {
        let s = scaling(&blimp_sitl_params()).unwrap();
        // The profile's ±3 deg/s of MAX_VEL_YAW 0.4 rad/s are 1583 / 1417 µs on ch4.
        let f = frame(&[(2, 1880), (3, 1500), (4, 1583)]);
        let yaw = s.yaw.command(&f).unwrap().to_degrees();
        assert!((yaw - 3.0).abs() < 0.05, "{yaw}");
        let back = s.yaw.command(&frame(&[(4, 1417)])).unwrap().to_degrees();
        assert!((back + 3.0).abs() < 0.05, "{back}");
        // 1880 µs on ch2 is 0.15 of 0.2 m/s forward; the throttle at trim asks no climb.
        let pitch = s.pitch.as_ref().unwrap().command(&f).unwrap();
        assert!((pitch - 0.15).abs() < 1e-3, "{pitch}");
        assert_eq!(s.throttle.as_ref().unwrap().command(&f), Some(0.0));
        // A released (0) or untouched (u16::MAX) channel is no command of ours.
        assert_eq!(s.yaw.command(&frame(&[(4, 0)])), None);
        assert_eq!(s.yaw.command(&frame(&[])), None);
    }

    #[test]
    fn a_remapped_yaw_stick_is_read_on_its_channel() {
        let mut p = blimp_sitl_params();
        p.insert("RCMAP_YAW".into(), 6.0);
        for (k, v) in channel_names(6)
            .into_iter()
            .zip([1100.0, 1900.0, 1500.0, 10.0, 0.0])
        {
            p.insert(k, v);
        }
        let s = scaling(&p).unwrap();
        assert_eq!(s.yaw.channel, 6);
        let r = s.yaw.command(&frame(&[(4, 1900), (6, 1900)])).unwrap();
        assert!((r - 0.4).abs() < 1e-6, "{r}");
    }

    #[test]
    fn missing_parameters_are_each_named_with_the_flag_that_states_them() {
        let mut p = blimp_sitl_params();
        p.remove("MAX_VEL_YAW");
        p.remove("RC4_DZ");
        let e = scaling(&p).unwrap_err();
        assert!(
            e.contains("yaw stick")
                && e.contains("RC4_DZ, MAX_VEL_YAW")
                && e.contains("--fc-param"),
            "{e}"
        );
        let mut p = blimp_sitl_params();
        p.remove("RCMAP_YAW");
        p.remove("FLTMODE_CH");
        let e = scaling(&p).unwrap_err();
        assert!(e.contains("RCMAP_YAW, FLTMODE_CH"), "{e}");
        // Without the pitch stick's scale the yaw is still read; the surge says why not.
        let mut p = blimp_sitl_params();
        p.remove("MAX_VEL_XY");
        let s = scaling(&p).unwrap();
        assert!(s.pitch.unwrap_err().contains("MAX_VEL_XY"));
        let mut p = blimp_sitl_params();
        p.insert("RC4_REVERSED".into(), 1.0);
        assert!(scaling(&p).unwrap_err().contains("RC4_REVERSED"));
        p.insert("RC4_REVERSED".into(), 0.0);
        p.insert("MAX_VEL_YAW".into(), 0.0);
        assert!(scaling(&p).unwrap_err().contains("MAX_VEL_YAW = 0"));
    }

    #[test]
    fn a_stated_parameter_is_name_equals_number() {
        assert_eq!(
            parse_param("MAX_VEL_YAW=0.4"),
            Ok(("MAX_VEL_YAW".into(), 0.4))
        );
        assert_eq!(parse_param(" RC4_DZ = 20 "), Ok(("RC4_DZ".into(), 20.0)));
        for bad in [
            "MAX_VEL_YAW",
            "max_vel_yaw=1",
            "=1",
            "RC4_DZ=x",
            "RC4_DZ=inf",
        ] {
            assert!(parse_param(bad).is_err(), "{bad}");
        }
        assert!(parse_param("RC4_DZ=x")
            .unwrap_err()
            .contains("not a number"));
    }
}
