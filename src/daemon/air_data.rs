//! The air-data calibration's `NAMED_VALUE_FLOAT`s ([`crate::pilot::air_data`]): what the
//! ground station is told, once a second, about the bias the calibration has found and how
//! well it knows it, so an operator can see whether the wind the decisions fly on is the
//! sensor's or the air's.

use crate::link::dialect::*;
use crate::pilot::air_data::{AirDataEstimate, CalibrationSettings};

/// Names of the calibration's values, in publishing order (each at most 10 characters): the
/// surge and sway bias (m/s), the larger of their 1-σ (m/s), the calibrated wind north and
/// east (m/s), its 1-σ radius (m/s), and whether the bias is identified (1) or not yet told
/// from the wind by the headings flown (0).
pub const AIR_DATA_NAMES: [&str; 7] = [
    "lw_ad_bx",
    "lw_ad_by",
    "lw_ad_bsd",
    "lw_ad_wn",
    "lw_ad_we",
    "lw_ad_wsd",
    "lw_ad_id",
];

/// The values of `estimate` stamped `time_boot_ms`, in [`AIR_DATA_NAMES`] order; none
/// without an estimate (the calibration is off, or has had no report).
pub fn values(
    estimate: Option<AirDataEstimate>,
    settings: &CalibrationSettings,
    time_boot_ms: u32,
) -> Vec<MavMessage> {
    let Some(e) = estimate else {
        return vec![];
    };
    let identified = if e.identified(settings) { 1.0 } else { 0.0 };
    named_floats(
        time_boot_ms,
        &AIR_DATA_NAMES,
        [
            e.bias[0],
            e.bias[1],
            e.bias_sd_mps[0].max(e.bias_sd_mps[1]),
            e.wind_ne[0],
            e.wind_ne[1],
            e.wind_sd_mps,
            identified,
        ],
    )
}

/// One `NAMED_VALUE_FLOAT` per name with its value, all stamped `time_boot_ms` (a group of
/// values published together: the learned wind's, the calibration's).
pub(crate) fn named_floats(
    time_boot_ms: u32,
    names: &[&str],
    values: impl IntoIterator<Item = f64>,
) -> Vec<MavMessage> {
    names
        .iter()
        .zip(values)
        .map(|(n, v)| {
            MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                time_boot_ms,
                value: v as f32,
                name: (*n).into(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_follow_the_names_and_say_when_the_bias_is_identified() {
        let s = CalibrationSettings::default();
        assert!(values(None, &s, 1).is_empty());
        let e = AirDataEstimate {
            wind_ne: [0.4, -0.1],
            wind_sd_mps: 0.03,
            bias: [0.08, -0.05],
            bias_sd_mps: [0.02, 0.04],
            samples: 100,
        };
        let v = values(Some(e), &s, 7);
        assert_eq!(v.len(), AIR_DATA_NAMES.len());
        let got: Vec<(String, f32)> = v
            .iter()
            .map(|m| match m {
                MavMessage::NAMED_VALUE_FLOAT(d) => {
                    assert_eq!(d.time_boot_ms, 7);
                    (d.name.to_str().unwrap().to_string(), d.value)
                }
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(got[0], ("lw_ad_bx".to_string(), 0.08));
        assert_eq!(got[2], ("lw_ad_bsd".to_string(), 0.04));
        assert_eq!(got[6], ("lw_ad_id".to_string(), 1.0));
        let unknown = AirDataEstimate {
            bias_sd_mps: [0.19, 0.2],
            ..e
        };
        let v = values(Some(unknown), &s, 7);
        let MavMessage::NAMED_VALUE_FLOAT(d) = &v[6] else {
            panic!()
        };
        assert_eq!(d.value, 0.0);
    }
}
