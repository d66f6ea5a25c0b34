//! The daemon's in-flight wind learning: the flown plan's [`WindLearning`] fed with the
//! measured wind while flying, the learned free stream it asks a replan with
//! ([`super::replanning::Replanning::submit_wind`]), and its `NAMED_VALUE_FLOAT`s.
//!
//! Only a real measurement is learned from: a `WIND_COV` or a `WIND` the profile trusts
//! ([`WindSource::WindCov`], [`WindSource::Wind`]). With `ardupilot-blimp` and no `WIND_COV`
//! the decisions fly on the designated wind ([`WindSource::Designated`]); learning that back
//! would only confirm the plan, so nothing is sampled. A replan changes the plan only, never
//! the vehicle's mode: the pilot stays in charge whatever is learned.

use super::profile::WindSource;
use crate::link::dialect::*;
use crate::link::telemetry::VehicleState;
use crate::mission::Mission;
use crate::pilot::wind_learning::{LearnSettings, Learned, WindEstimate, WindLearning};
use crate::policy::Policy;
use crate::replan::FreeStream;

/// Names of the learned free stream's values, in publishing order (each at most 10
/// characters): speed (m/s), direction towards (deg, from north, clockwise) and the standard
/// error of the mean vector (m/s). Sent once a second once an estimate exists.
pub const LEARNED_NAMES: [&str; 3] = ["lw_lw_spd", "lw_lw_dir", "lw_lw_se"];

/// A replan the learning asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Due {
    pub free: FreeStream,
    pub se_mps: f64,
}

/// Learning over the plan being flown.
pub struct Learning {
    inner: WindLearning,
}

impl Learning {
    /// Learning over `policy`'s plan (its wind rule, else the mission's) over `mission`'s grid
    /// and terrain; `enabled` false keeps the estimate (and its values) but asks no replan.
    pub fn new(mission: &Mission, policy: &Policy, enabled: bool) -> Self {
        let rule = policy.meta.wind_rule.unwrap_or(mission.wind);
        let mut inner = WindLearning::new(
            LearnSettings::default(),
            rule,
            &mission.grid,
            &mission.terrain,
        );
        inner.enabled = enabled;
        Learning { inner }
    }

    pub fn set_enabled(&mut self, enabled: bool) {
        self.inner.enabled = enabled;
    }

    pub fn estimate(&self) -> Option<WindEstimate> {
        self.inner.estimate()
    }

    /// The vehicle's state `st` (in the mission's frame, as measured: before any designated
    /// wind is put in), its wind's `source`, while `flying`: a replan when one is due.
    pub fn observe(
        &mut self,
        st: &VehicleState,
        source: Option<WindSource>,
        flying: bool,
    ) -> Option<Due> {
        if !flying || !matches!(source, Some(WindSource::WindCov | WindSource::Wind)) {
            return None;
        }
        let (Some(now), Some([x, y, _]), Some(wind), Some(_)) =
            (st.time_s, st.position_ned, st.wind_ne, st.wind_time_s)
        else {
            return None;
        };
        match self.inner.observe(now, x, y, wind) {
            Learned::Replan(e, _) => Some(Due {
                free: FreeStream {
                    speed: e.speed(),
                    towards_deg: e.towards_deg(),
                },
                se_mps: e.se_mps,
            }),
            _ => None,
        }
    }

    /// A replan switched in: the plan is now `mission` + `policy`.
    pub fn replanned(&mut self, mission: &Mission, policy: &Policy) {
        let rule = policy.meta.wind_rule.unwrap_or(mission.wind);
        self.inner.replanned(rule, &mission.terrain);
    }

    /// The learned values ([`LEARNED_NAMES`]) stamped `time_boot_ms`; none before an estimate.
    pub fn values(&self, time_boot_ms: u32) -> Vec<MavMessage> {
        let Some(e) = self.estimate() else {
            return vec![];
        };
        LEARNED_NAMES
            .iter()
            .zip([e.speed(), e.towards_deg(), e.se_mps])
            .map(|(n, v)| {
                MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                    time_boot_ms,
                    value: v as f32,
                    name: (*n).into(),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::replanning::tests::paper_with;
    use crate::wind::WindRule;

    fn at(t: f64, wind: [f64; 2]) -> VehicleState {
        let mut s = VehicleState::default();
        s.time_s = Some(t);
        s.position_ned = Some([0.0, 0.0, -10.0]);
        s.wind_ne = Some(wind);
        s.wind_time_s = Some(t);
        s
    }

    #[test]
    fn only_a_measured_wind_in_flight_is_learned_and_a_turned_one_asks_a_replan() {
        let (m, p) = paper_with(WindRule::Uniform {
            speed: 0.2,
            towards_deg: 0.0,
        });
        // A 0.6 m/s wind towards 90 deg against the plan's 0.2 towards 0.
        let wind = [0.0, 0.6];
        let mut skipped = Learning::new(&m, &p, true);
        for i in 0..2000 {
            let st = at(f64::from(i) * 0.5, wind);
            assert_eq!(
                skipped.observe(&st, Some(WindSource::Designated), true),
                None
            );
            assert_eq!(skipped.observe(&st, None, true), None);
            assert_eq!(skipped.observe(&st, Some(WindSource::WindCov), false), None);
        }
        assert_eq!(skipped.estimate(), None);
        assert!(skipped.values(1).is_empty());

        let mut l = Learning::new(&m, &p, true);
        let due = (0..2000)
            .find_map(|i| l.observe(&at(f64::from(i) * 0.5, wind), Some(WindSource::Wind), true))
            .expect("a replan is due within 1000 s");
        assert!((due.free.speed - 0.6).abs() < 0.05, "{due:?}");
        assert!((due.free.towards_deg - 90.0).abs() < 3.0, "{due:?}");
        let v = l.values(5);
        assert_eq!(v.len(), 3);
        let MavMessage::NAMED_VALUE_FLOAT(d) = &v[1] else {
            panic!("{v:?}")
        };
        assert_eq!(d.name.to_str().unwrap(), "lw_lw_dir");
        assert!((f64::from(d.value) - 90.0).abs() < 3.0);

        // Off: the estimate is kept, no replan is asked.
        let mut off = Learning::new(&m, &p, false);
        for i in 0..2000 {
            let st = at(f64::from(i) * 0.5, wind);
            assert_eq!(off.observe(&st, Some(WindSource::WindCov), true), None);
        }
        assert!(off.estimate().is_some());
    }
}
