//! PURE: one RC channel's calibration and the stick scaling ArduPilot applies to it.
//!
//! ArduPilot Blimp scales a channel to a stick fraction with a dead zone around the trim
//! (measured against its SITL, `results/ardupilot-blimp/firmware-probe.md` section 1.5):
//! `f = (pwm − (TRIM+DZ)) / (MAX − (TRIM+DZ))` above `TRIM+DZ`,
//! `f = (pwm − (TRIM−DZ)) / ((TRIM−DZ) − MIN)` below `TRIM−DZ`, 0 in between. [`to_pwm`] is
//! its inverse (so a fraction we want is the fraction the FC reads), [`fraction`] the forward
//! map (what the FC makes of a pulse).

/// `RCn_MIN`, `RCn_MAX`, `RCn_TRIM`, `RCn_DZ` of one channel, µs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    pub min: f64,
    pub max: f64,
    pub trim: f64,
    pub dz: f64,
}

impl Channel {
    /// Whether the calibration leaves a stick range on both sides of the dead zone
    /// (`MIN < TRIM−DZ ≤ TRIM+DZ < MAX`, all finite, DZ ≥ 0).
    pub fn usable(&self) -> bool {
        let all = [self.min, self.max, self.trim, self.dz];
        all.iter().all(|v| v.is_finite())
            && self.dz >= 0.0
            && self.min < self.trim - self.dz
            && self.trim + self.dz < self.max
    }
}

/// The pulse (µs) that the FC reads as stick fraction `f` (clamped to [−1, 1]; NaN is 0).
/// A fraction within half a microsecond of the dead zone's edge, which the FC reads as 0
/// anyway, goes out as the trim itself: a neutral stick looks neutral on the wire (a heading
/// of f32 π/2 has a cosine of −4·10⁻⁸, not 0).
pub fn to_pwm(c: &Channel, f: f64) -> u16 {
    let f = if f.is_nan() { 0.0 } else { f.clamp(-1.0, 1.0) };
    let up = c.max - c.trim - c.dz;
    let down = c.trim - c.dz - c.min;
    let us = if f * up >= 0.5 {
        c.trim + c.dz + f * up
    } else if f * down <= -0.5 {
        c.trim - c.dz + f * down
    } else {
        c.trim
    };
    us.round().clamp(1.0, 65534.0) as u16
}

/// The stick fraction the FC reads from pulse `pwm` (µs).
pub fn fraction(c: &Channel, pwm: f64) -> f64 {
    let hi = c.trim + c.dz;
    let lo = c.trim - c.dz;
    let f = if pwm > hi {
        (pwm - hi) / (c.max - hi)
    } else if pwm < lo {
        (pwm - lo) / (lo - c.min)
    } else {
        0.0
    };
    f.clamp(-1.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const PITCH: Channel = Channel {
        min: 1000.0,
        max: 2000.0,
        trim: 1500.0,
        dz: 20.0,
    };

    #[test]
    fn matches_the_firmware_scaling_measured_on_its_sitl() {
        // Steady forward speeds at MAX_VEL_XY 0.2 (probe run 1): 1600 → 0.0332, 1800 → 0.1166,
        // 2000 → 0.2003, 1000 → −0.1989, 1520 → 0.0001.
        for (pwm, measured) in [
            (1600.0, 0.0332),
            (1800.0, 0.1166),
            (2000.0, 0.2003),
            (1000.0, -0.1989),
            (1520.0, 0.0001),
        ] {
            let v = 0.2 * fraction(&PITCH, pwm);
            assert!((v - measured).abs() < 0.0015, "{pwm}: {v} vs {measured}");
        }
    }

    #[test]
    fn to_pwm_inverts_the_scaling_and_saturates() {
        // The design's examples: 0.15 of 0.2 m/s → 1880; ±3 deg/s of 0.4 rad/s → 1583 / 1417.
        assert_eq!(to_pwm(&PITCH, 0.75), 1880);
        let yaw = 3f64.to_radians() / 0.4;
        assert_eq!(to_pwm(&PITCH, yaw), 1583);
        assert_eq!(to_pwm(&PITCH, -yaw), 1417);
        assert_eq!(to_pwm(&PITCH, 0.0), 1500);
        assert_eq!(to_pwm(&PITCH, 5.0), 2000);
        assert_eq!(to_pwm(&PITCH, -5.0), 1000);
        assert_eq!(to_pwm(&PITCH, f64::NAN), 1500);
        // Less than half a microsecond beyond the dead zone reads 0 anyway: the trim.
        assert_eq!(to_pwm(&PITCH, -4e-8), 1500);
        assert_eq!(to_pwm(&PITCH, 0.4 / 480.0), 1500);
        assert_eq!(to_pwm(&PITCH, 1.0 / 480.0), 1521);
        assert_eq!(to_pwm(&PITCH, -1.0 / 480.0), 1479);
        for k in -100..=100 {
            let f = k as f64 / 100.0;
            let back = fraction(&PITCH, to_pwm(&PITCH, f) as f64);
            assert!((back - f).abs() <= 0.5 / 480.0 + 1e-12, "{f} → {back}");
        }
    }

    #[test]
    fn a_calibration_without_a_stick_range_is_not_usable() {
        assert!(PITCH.usable());
        for bad in [
            Channel { dz: 600.0, ..PITCH },
            Channel {
                min: 1500.0,
                ..PITCH
            },
            Channel {
                max: 1400.0,
                ..PITCH
            },
            Channel { dz: -1.0, ..PITCH },
            Channel {
                trim: f64::NAN,
                ..PITCH
            },
        ] {
            assert!(!bad.usable(), "{bad:?}");
        }
    }
}
