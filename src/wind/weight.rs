//! PURE: the wind the onboard decision is given, weighed by what the measurement is worth.
//!
//! Eqs. 15-16 move every action's predicted point by `df T`, `df = f_m − f_designated`: the
//! paper trusts the measured difference whole. A difference that is within the measurement's
//! own uncertainty (an air-data bias not yet separated from the wind, correlated sensor noise)
//! is as likely the sensor as the air, and trusting it whole lets a biased or noisy sensor
//! move the airship off the plan into a worse cell. So here the difference counts only by what
//! exceeds its 1-σ radius (a soft threshold on its length, the direction kept):
//!
//! `df_w = df · max(0, |df| − σ) / |df|`
//!
//! Within σ the decision is the plan's own (the designated wind, `df = 0`); far beyond it the
//! paper's rule is recovered, less σ. The decision itself ([`crate::pilot::decision::decide`]) is
//! unchanged: it is handed `f_designated + df_w` as the measured wind.

/// How the wind reaches the decisions (`air_data`: the daemon's setting, `leeway eval
/// --air-data`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AirDataUse {
    /// The paper's: the reported wind, trusted whole.
    #[default]
    Off,
    /// The calibrated wind ([`crate::pilot::air_data`]: bias and correlated noise taken out),
    /// trusted whole; the surge setpoints corrected by the bias where the flight controller
    /// holds an airspeed.
    Calibrate,
    /// As `Calibrate`, with the difference to the designated wind weighed by its uncertainty
    /// ([`weighed_wind`]).
    Weigh,
}

impl AirDataUse {
    /// Whether the calibration runs.
    pub fn calibrates(self) -> bool {
        self != AirDataUse::Off
    }
}

impl std::fmt::Display for AirDataUse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            AirDataUse::Off => "off",
            AirDataUse::Calibrate => "calibrate",
            AirDataUse::Weigh => "weigh",
        })
    }
}

impl std::str::FromStr for AirDataUse {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "off" => Ok(AirDataUse::Off),
            "calibrate" => Ok(AirDataUse::Calibrate),
            "weigh" => Ok(AirDataUse::Weigh),
            _ => Err(format!(
                "unknown air-data use {s:?}: expected \"off\", \"calibrate\" or \"weigh\""
            )),
        }
    }
}

serde_by_name!(AirDataUse);

/// The wind to decide with: `designated + df_w` for the measured `wind` of 1-σ radius `sd_mps`
/// (module doc). A σ that is NaN counts as infinite (nothing beyond the plan is trusted); zero
/// or negative trusts the measurement whole.
pub fn weighed_wind(wind: [f64; 2], designated: [f64; 2], sd_mps: f64) -> [f64; 2] {
    let df = [wind[0] - designated[0], wind[1] - designated[1]];
    let len = df[0].hypot(df[1]);
    let sd = if sd_mps.is_nan() {
        f64::INFINITY
    } else {
        sd_mps
    };
    if sd <= 0.0 {
        return wind;
    }
    if len <= sd {
        return designated;
    }
    let k = (len - sd) / len;
    [designated[0] + df[0] * k, designated[1] + df[1] * k]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_its_uncertainty_the_difference_is_not_trusted() {
        let d = [0.4, 0.0];
        assert_eq!(weighed_wind([0.45, 0.05], d, 0.1), d);
        assert_eq!(weighed_wind([0.0, 0.0], d, f64::NAN), d);
        assert_eq!(weighed_wind([0.0, 0.0], d, f64::INFINITY), d);
    }

    #[test]
    fn beyond_it_only_the_excess_counts_and_a_sure_measurement_counts_whole() {
        let d = [0.4, 0.0];
        // df = (-0.3, 0.4): length 0.5; less σ 0.1: 0.4 of it, the direction kept.
        let w = weighed_wind([0.1, 0.4], d, 0.1);
        assert!(
            (w[0] - (0.4 - 0.24)).abs() < 1e-12 && (w[1] - 0.32).abs() < 1e-12,
            "{w:?}"
        );
        assert_eq!(weighed_wind([0.1, 0.4], d, 0.0), [0.1, 0.4]);
    }

    #[test]
    fn names_round_trip() {
        for u in [AirDataUse::Off, AirDataUse::Calibrate, AirDataUse::Weigh] {
            assert_eq!(u.to_string().parse::<AirDataUse>(), Ok(u));
        }
        assert!("on".parse::<AirDataUse>().unwrap_err().contains("weigh"));
        assert!(!AirDataUse::Off.calibrates() && AirDataUse::Weigh.calibrates());
    }
}
