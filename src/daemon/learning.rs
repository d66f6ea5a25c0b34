//! The daemon's wiring of the wind learning ([`crate::wind::learning`], where the estimate
//! and the trigger are): the flown plan's [`WindLearning`] fed with the measured wind while
//! flying, the learned free stream it asks a replan with
//! ([`super::replanning::Replanning::submit_wind`]), the operator's pin, and its
//! `NAMED_VALUE_FLOAT`s.
//!
//! Only a real measurement is learned from: a `WIND_COV` or a `WIND` the profile trusts
//! ([`WindSource::WindCov`], [`WindSource::Wind`]). With `ardupilot-blimp` and no `WIND_COV`
//! the decisions fly on the designated wind ([`WindSource::Designated`]); learning that back
//! would only confirm the plan, so nothing is sampled. A replan changes the plan only, never
//! the vehicle's mode: the pilot stays in charge whatever is learned.
//!
//! A replan that falls due while another runs (a new destination) is not made and not
//! counted against `max_replans`: it is asked at the first sample after the worker is free
//! ([`WindLearning::observe_if`]).
//!
//! **The wind pin** (`LW_WPIN`, `LW_WPIN_SPD`, `LW_WPIN_DIR`, [`super::params`]): when the
//! pin goes on, the plan is replanned once with the pinned free stream (the plan's own
//! designation rule, the destination kept; after a running replan lands), counted against
//! `max_replans` like a learned one; `replanning: pinned wind …`, then the usual
//! `replanned: wind …`. While pinned nothing learned asks a replan; the estimate and its
//! values go on, so the ground station can compare the two. When the pin goes off, learning
//! resumes (if `LW_LEARN` is 1) from the pinned plan, said in a `STATUSTEXT`.

use super::params::{Tunables, WindPin};
use super::replanning::{Replanning, Say};
use crate::fc::WindSource;
use crate::link::dialect::*;
use crate::link::telemetry::VehicleState;
use crate::mission::Mission;
use crate::policy::Policy;
use crate::replan::FreeStream;
use crate::wind::learning::{LearnSettings, Learned, WindEstimate, WindLearning};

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

/// Said when the pin goes off and learning may replan again.
pub const PIN_OFF_LEARNING: &str = "wind pin off: learning resumes";
/// Said when the pin goes off while `LW_LEARN` is 0.
pub const PIN_OFF_NOT_LEARNING: &str = "wind pin off: learning stays off (LW_LEARN 0)";
/// Said when the pin goes on after the flight's `max_replans` are made: pinned (nothing
/// learned replans), but the plan flown keeps its wind.
pub const PIN_NO_REPLAN: &str = "wind pin: no replan, max_replans made";

/// Learning over the plan being flown.
pub struct Learning {
    inner: WindLearning,
    /// Whether a learned free stream may replan: not over a policy of a given field (a CFD
    /// run, no rule recorded), which a replan keeps as it is (`crate::replan`); its estimate
    /// is still made and reported.
    replans: bool,
    /// The pin in force (its replan asked for); `None`: not pinned.
    pinned: Option<FreeStream>,
}

/// The pin's start values: off, and the free stream `policy` was planned with (else the
/// mission's), so `LW_WPIN 1` alone goes back to the planned wind.
pub fn plan_pin(mission: &Mission, policy: &Policy) -> WindPin {
    let rule = policy.meta.wind_rule.unwrap_or(mission.wind);
    WindPin {
        on: false,
        speed_mps: rule.speed(),
        towards_deg: rule.towards_deg().rem_euclid(360.0),
    }
}

impl Learning {
    /// Learning over `policy`'s plan (its wind rule, else the mission's) over `mission`'s grid
    /// and terrain; `enabled` false keeps the estimate (and its values) but asks no replan,
    /// and so does a policy of a given field (no rule).
    pub fn new(mission: &Mission, policy: &Policy, enabled: bool) -> Self {
        let rule = policy.meta.wind_rule.unwrap_or(mission.wind);
        let mut inner = WindLearning::new(
            LearnSettings::default(),
            rule,
            &mission.grid,
            &mission.terrain,
        );
        let replans = policy.meta.wind_rule.is_some();
        inner.enabled = enabled && replans;
        Learning {
            inner,
            replans,
            pinned: None,
        }
    }

    pub fn set_enabled(&mut self, enabled: bool) {
        self.inner.enabled = enabled && self.replans;
    }

    pub fn estimate(&self) -> Option<WindEstimate> {
        self.inner.estimate()
    }

    /// A new vehicle state `st` (in the mission's frame, as measured: before any designated
    /// wind is put in), its wind's `source`, while `flying` or not, with the parameters `tun`:
    /// the wind pin first (a replan when it goes on, module doc), then learning (a replan
    /// when one is due and `plan` is free). What to say.
    pub fn on_state(
        &mut self,
        plan: &mut Replanning,
        tun: &Tunables,
        st: &VehicleState,
        source: Option<WindSource>,
        flying: bool,
    ) -> Vec<Say> {
        let mut says = Vec::new();
        match (tun.pin.free(), self.pinned) {
            // Pinned (or pinned anew between two states): one replan with it, once the
            // worker is free.
            (Some(pin), was) if was != Some(pin) && !plan.busy() => {
                self.pinned = Some(pin);
                if self.inner.take_replan(st.time_s) {
                    says.extend(plan.submit_pinned(pin, st));
                } else {
                    says.push(Say::Warn(PIN_NO_REPLAN.into()));
                }
            }
            (None, Some(_)) => {
                self.pinned = None;
                let text = if tun.learn {
                    PIN_OFF_LEARNING
                } else {
                    PIN_OFF_NOT_LEARNING
                };
                says.push(Say::Info(text.into()));
            }
            _ => {}
        }
        self.set_enabled(tun.learn && !tun.pin.on && self.pinned.is_none());
        if let Some(due) = self.observe(st, source, flying, !plan.busy()) {
            says.extend(plan.submit_wind(due.free, due.se_mps, st));
        }
        says
    }

    /// The pin in force, if any.
    pub fn pinned(&self) -> Option<FreeStream> {
        self.pinned
    }

    /// The vehicle's state `st` (in the mission's frame, as measured: before any designated
    /// wind is put in), its wind's `source`, while `flying`: a replan when one is due and
    /// the caller `may_replan` (a replan due while it may not is not counted; it comes at
    /// the first sample after).
    pub fn observe(
        &mut self,
        st: &VehicleState,
        source: Option<WindSource>,
        flying: bool,
        may_replan: bool,
    ) -> Option<Due> {
        if !flying || !matches!(source, Some(WindSource::WindCov | WindSource::Wind)) {
            return None;
        }
        let (Some(now), Some([x, y, _]), Some(wind), Some(_)) =
            (st.time_s, st.position_ned, st.wind_ne, st.wind_time_s)
        else {
            return None;
        };
        match self.inner.observe_if(now, x, y, wind, may_replan) {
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
        super::air_data::named_floats(
            time_boot_ms,
            &LEARNED_NAMES,
            [e.speed(), e.towards_deg(), e.se_mps],
        )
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
                skipped.observe(&st, Some(WindSource::Designated), true, true),
                None
            );
            assert_eq!(skipped.observe(&st, None, true, true), None);
            assert_eq!(
                skipped.observe(&st, Some(WindSource::WindCov), false, true),
                None
            );
        }
        assert_eq!(skipped.estimate(), None);
        assert!(skipped.values(1).is_empty());

        let mut l = Learning::new(&m, &p, true);
        let due = (0..2000)
            .find_map(|i| {
                l.observe(
                    &at(f64::from(i) * 0.5, wind),
                    Some(WindSource::Wind),
                    true,
                    true,
                )
            })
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
            assert_eq!(
                off.observe(&st, Some(WindSource::WindCov), true, true),
                None
            );
        }
        assert!(off.estimate().is_some());
    }

    fn tunables(m: &Mission, p: &Policy) -> Tunables {
        crate::daemon::params::tests::tunables(plan_pin(m, p))
    }

    /// Wait for the running replan, keep it and switch it in (not flying); what it was.
    fn land(plan: &mut Replanning, l: &mut Learning) -> crate::daemon::replanning::Switched {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        let done = rt
            .block_on(async {
                tokio::time::timeout(std::time::Duration::from_secs(300), plan.finished()).await
            })
            .expect("the replan finishes within 300 s");
        assert!(plan.on_done(done).is_empty());
        let sw = plan
            .switch(true, &VehicleState::default())
            .expect("switched");
        l.replanned(plan.mission(), plan.policy());
        sw
    }

    fn texts(says: &[Say]) -> Vec<String> {
        says.iter()
            .filter_map(|s| match s {
                Say::Info(t) | Say::Warn(t) => Some(t.clone()),
                Say::Gcs(_) => None,
            })
            .collect()
    }

    /// Samples of `wind` every 0.5 s from `t0` until something is said (at most `n`); the
    /// time and the texts.
    fn feed(
        l: &mut Learning,
        plan: &mut Replanning,
        tun: &Tunables,
        t0: f64,
        n: u32,
        wind: [f64; 2],
    ) -> Option<(f64, Vec<String>)> {
        (0..n).find_map(|i| {
            let t = t0 + f64::from(i) * 0.5;
            let mut st = at(t, wind);
            // The upwind south-west corner: exposed under every plan of these tests.
            st.position_ned = Some([-95.0, 60.0, -10.0]);
            let says = l.on_state(plan, tun, &st, Some(WindSource::WindCov), true);
            (!says.is_empty()).then(|| (t, texts(&says)))
        })
    }

    /// A policy of a given field (no rule: `field:FILE`) keeps its field: the learned wind is
    /// estimated and reported, but no replan is asked, even with learning switched on.
    #[test]
    fn a_field_policy_learns_the_wind_but_asks_no_replan() {
        let (m, mut p) = paper_with(WindRule::Uniform {
            speed: 0.2,
            towards_deg: 0.0,
        });
        p.meta.wind_rule = None;
        let mut l = Learning::new(&m, &p, true);
        l.set_enabled(true);
        for i in 0..2000 {
            let mut st = at(f64::from(i) * 0.5, [0.0, 0.6]);
            // The upwind south-west corner: exposed under the mission's rule too.
            st.position_ned = Some([-95.0, 60.0, -10.0]);
            assert_eq!(l.observe(&st, Some(WindSource::Wind), true, true), None);
        }
        let e = l.estimate().expect("the wind is still learned");
        assert!((e.speed() - 0.6).abs() < 0.05, "{e:?}");
        assert_eq!(l.values(1).len(), 3);
    }

    #[test]
    fn a_wind_replan_due_while_a_destination_replans_is_not_counted_and_follows_it() {
        let (m, p) = paper_with(WindRule::Uniform {
            speed: 0.2,
            towards_deg: 0.0,
        });
        let tun = tunables(&m, &p);
        let mut plan = Replanning::new(m.clone(), p.clone(), None).unwrap();
        let mut l = Learning::new(&m, &p, true);
        let says = plan.submit(m.destination, &VehicleState::default());
        assert!(texts(&says)[0].starts_with("replanning to ("), "{says:?}");
        // 1000 s of a turned wind while the destination replan is in hand: a replan would
        // have been due after 50 s, but none is asked and none counted.
        assert_eq!(feed(&mut l, &mut plan, &tun, 0.0, 2000, [0.0, 0.6]), None);
        assert_eq!(l.inner.replans(), 0);
        land(&mut plan, &mut l);
        // The first sample after it landed asks the wind replan.
        let (t, said) = feed(&mut l, &mut plan, &tun, 1000.0, 100, [0.0, 0.6]).unwrap();
        assert!(t <= 1005.0, "asked at {t} s");
        assert!(said[0].starts_with("replanning: wind 0.6"), "{said:?}");
        assert_eq!(l.inner.replans(), 1);
        assert_eq!(
            land(&mut plan, &mut l).wind.map(|w| w.towards_deg.round()),
            Some(90.0)
        );
    }

    #[test]
    fn a_pinned_wind_replans_once_suspends_learning_and_unpinning_resumes_it() {
        let (m, p) = paper_with(WindRule::Terrain {
            speed: 0.4,
            towards_deg: 0.0,
        });
        let mut tun = tunables(&m, &p);
        assert_eq!(
            (tun.pin.on, tun.pin.speed_mps, tun.pin.towards_deg),
            (false, 0.4, 0.0)
        );
        let mut plan = Replanning::new(m.clone(), p.clone(), None).unwrap();
        let mut l = Learning::new(&m, &p, true);
        // Pinned while a destination replan runs: the pin waits for it.
        plan.submit(m.destination, &VehicleState::default());
        tun.set("LW_WPIN_SPD", 0.6, true).unwrap();
        tun.set("LW_WPIN_DIR", 30.0, true).unwrap();
        tun.set("LW_WPIN", 1.0, true).unwrap();
        assert_eq!(feed(&mut l, &mut plan, &tun, 0.0, 10, [0.0, 0.6]), None);
        assert_eq!(l.pinned(), None);
        land(&mut plan, &mut l);
        let (_, said) = feed(&mut l, &mut plan, &tun, 5.0, 1, [0.0, 0.6]).unwrap();
        assert_eq!(
            said,
            vec!["replanning: pinned wind 0.60 m/s towards 30 deg"]
        );
        assert!(l.pinned().is_some() && plan.busy());
        let sw = land(&mut plan, &mut l);
        let f = sw.wind.expect("reported as a wind replan");
        assert!((f.speed - 0.6).abs() < 1e-6 && (f.towards_deg - 30.0).abs() < 1e-6);
        assert!(matches!(
            plan.policy().meta.wind_rule,
            Some(WindRule::Terrain { speed, towards_deg })
                if (speed - 0.6).abs() < 1e-6 && (towards_deg - 30.0).abs() < 1e-6
        ));
        assert_eq!(
            plan.mission().destination,
            m.destination,
            "destination kept"
        );
        // Pinned: 1000 s of a wind 0.6 towards 90, learned but never replanned, once only.
        assert_eq!(feed(&mut l, &mut plan, &tun, 10.0, 2000, [0.0, 0.6]), None);
        let e = l.estimate().expect("the estimate goes on while pinned");
        assert!((e.towards_deg() - 90.0).abs() < 1.0, "{e:?}");
        // Unpinned: said, and learning asks its replan.
        tun.set("LW_WPIN", 0.0, true).unwrap();
        let (t, said) = feed(&mut l, &mut plan, &tun, 1010.0, 10, [0.0, 0.6]).unwrap();
        assert_eq!((t, said), (1010.0, vec![PIN_OFF_LEARNING.to_string()]));
        let (_, said) = feed(&mut l, &mut plan, &tun, 1010.5, 400, [0.0, 0.6]).unwrap();
        assert!(
            said[0].starts_with("replanning: wind 0.60 m/s towards 90"),
            "{said:?}"
        );
        land(&mut plan, &mut l);
        assert_eq!(l.inner.replans(), 2, "the pin and the learned one");
        // A third pin is the flight's last replan (max_replans = 3); a fourth is said, not made.
        tun.set("LW_WPIN", 1.0, true).unwrap();
        let (_, said) = feed(&mut l, &mut plan, &tun, 1300.0, 1, [0.0, 0.6]).unwrap();
        assert!(said[0].starts_with("replanning: pinned wind 0.60 m/s towards 30"));
        land(&mut plan, &mut l);
        tun.set("LW_WPIN", 0.0, true).unwrap();
        tun.learn = false;
        let (_, said) = feed(&mut l, &mut plan, &tun, 1310.0, 1, [0.0, 0.6]).unwrap();
        assert_eq!(said, vec![PIN_OFF_NOT_LEARNING.to_string()]);
        tun.set("LW_WPIN_DIR", 45.0, true).unwrap();
        tun.set("LW_WPIN", 1.0, true).unwrap();
        let (_, said) = feed(&mut l, &mut plan, &tun, 1320.0, 1, [0.0, 0.6]).unwrap();
        assert_eq!(said, vec![PIN_NO_REPLAN.to_string()]);
        assert!(!plan.busy());
        assert_eq!(l.inner.replans(), 3);
        assert!(PIN_NO_REPLAN.len() <= 50 && PIN_OFF_NOT_LEARNING.len() <= 50);
    }
}
