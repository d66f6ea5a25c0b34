//! PURE: wind learning. From the winds the vehicle measures in the x-y
//! cells the plan designates as EXPOSED (the designation rule's non-calm cells: in the lee the
//! plan expects no wind, so what is measured there says nothing about the free stream), keep
//! an estimate of the free-stream wind with its uncertainty, and say when it differs from the
//! plan's free stream for long enough that a replan with the learned wind is due.
//!
//! # The estimate ([`WindEstimator`])
//! An exponentially weighted mean of the measured wind VECTORS (north, east): a sample of age
//! `a` weighs `exp(-a / time_constant_s)`, so the estimate follows a wind that changes over a
//! few minutes and forgets a gust. Samples are taken at most once per `sample_interval_s` of
//! vehicle time, and only in exposed cells. Turbulence makes successive samples correlated
//! (the SITL's Dryden gusts at 5 m above ground have a scale of about 36 m, i.e. 36 s at a
//! blimp's 1 m/s), so the standard error treats the samples as an AR(1) series with
//! correlation `ρ = exp(-sample_interval_s / correlation_time_s)`:
//! `SE² = (s_n² + s_e²) / n_eff · (1 + ρ) / (1 − ρ)`, with `s²` the weighted sample variance
//! per axis and `n_eff = (Σw)² / Σw²` the effective number of samples. `SE` (m/s) is the 1-σ
//! radius of the mean vector; the direction's uncertainty is `atan(SE / speed)`.
//!
//! # The trigger ([`Trigger`])
//! With `d = |learned − plan free stream|` (vector difference): the estimate DIFFERS when
//! `d > margin_mps` and it resolves the margin (`SE < margin_mps`); it stops differing only
//! when `d < margin_mps / 2` (hysteresis: a difference that hovers at the margin does not
//! restart the clock on every sample). A replan is due once it has differed for `hold_s`
//! without a break, at least `min_interval_s` after the flight's previous replan, and while
//! fewer than `max_replans` have been made in this flight.
//!
//! [`WindLearning`] joins the two with the exposure mask of the current plan: the daemon and
//! the in-process evaluation flight both feed it every measured wind and ask it at decision
//! instants.

use super::{designate_paper, WindRule};
use crate::grid::Grid;
use crate::terrain::HeightMap;
use serde::{Deserialize, Serialize};

/// How the wind is learned and when a replan is due. The defaults are the ones the daemon
/// and `leeway eval --learn` use; why each: see the field docs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnSettings {
    /// Time constant of the exponential weights, s of vehicle time. 120 s: six decisions of
    /// the paper's T = 20 s, about a third of a crossing of the paper's area.
    pub time_constant_s: f64,
    /// At most one sample per this many seconds. 5 s: the daemon's telemetry at 10 Hz would
    /// otherwise add 50 samples of the same gust.
    pub sample_interval_s: f64,
    /// Correlation time of the measured wind's fluctuations, s (for the standard error). 36 s:
    /// the Dryden along-wind scale at 5 m above ground (about 36 m) at 1 m/s airspeed.
    pub correlation_time_s: f64,
    /// No estimate before the accepted samples span this long, s. 30 s: seven samples.
    pub min_span_s: f64,
    /// The learned free stream must differ from the plan's by more than this (vector
    /// difference), m/s. 0.1 m/s: a tenth of the vehicle's airspeed, 2 m of drift per 20 s
    /// decision, a fifth of a planning cell.
    pub margin_mps: f64,
    /// ... for this long without a break, s. 20 s: one decision period.
    pub hold_s: f64,
    /// At least this long between two replans of one flight, s.
    pub min_interval_s: f64,
    /// At most this many replans per flight.
    pub max_replans: u32,
}

impl Default for LearnSettings {
    fn default() -> Self {
        LearnSettings {
            time_constant_s: 120.0,
            sample_interval_s: 5.0,
            correlation_time_s: 36.0,
            min_span_s: 30.0,
            margin_mps: 0.1,
            hold_s: 20.0,
            min_interval_s: 60.0,
            max_replans: 3,
        }
    }
}

impl LearnSettings {
    /// Every value in its range, or the field and what was expected.
    pub fn check(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name}: expected a positive number, got {v}"))
            }
        };
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("{name}: expected a number >= 0, got {v}"))
            }
        };
        pos("time_constant_s", self.time_constant_s)?;
        pos("sample_interval_s", self.sample_interval_s)?;
        pos("correlation_time_s", self.correlation_time_s)?;
        nonneg("min_span_s", self.min_span_s)?;
        pos("margin_mps", self.margin_mps)?;
        nonneg("hold_s", self.hold_s)?;
        nonneg("min_interval_s", self.min_interval_s)
    }
}

/// The learned free stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindEstimate {
    /// Mean wind (towards), north and east, m/s.
    pub mean: [f64; 2],
    /// 1-σ radius of the mean vector, m/s (see the module doc).
    pub se_mps: f64,
    /// Samples taken (in exposed cells).
    pub samples: u32,
    /// Effective number of samples of the weighted mean.
    pub n_eff: f64,
}

impl WindEstimate {
    pub fn speed(&self) -> f64 {
        self.mean[0].hypot(self.mean[1])
    }

    /// Where the air goes, degrees from north towards east, in `[0, 360)`.
    pub fn towards_deg(&self) -> f64 {
        self.mean[1]
            .atan2(self.mean[0])
            .to_degrees()
            .rem_euclid(360.0)
    }

    /// 1-σ uncertainty of the direction, degrees (180 when the speed is within its error).
    pub fn direction_se_deg(&self) -> f64 {
        let s = self.speed();
        if s <= self.se_mps {
            180.0
        } else {
            (self.se_mps / s).atan().to_degrees()
        }
    }

    /// The plan's rule with this free stream: the same kind (the same designation rule),
    /// the learned speed and direction.
    pub fn rule_like(&self, plan: &WindRule) -> WindRule {
        with_free_stream(plan, self.speed(), self.towards_deg())
    }
}

/// `plan`'s kind with another free stream, as the replan designates it
/// ([`crate::replan::with_free_stream`]).
fn with_free_stream(plan: &WindRule, speed: f64, towards_deg: f64) -> WindRule {
    plan.with_free_stream(speed, towards_deg)
}

/// The free-stream vector of a rule, north and east, m/s.
pub fn free_stream(rule: &WindRule) -> [f64; 2] {
    let w = rule.direction();
    [rule.speed() * w[0], rule.speed() * w[1]]
}

/// The exponentially weighted mean of wind vectors (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct WindEstimator {
    settings: LearnSettings,
    /// Σw, Σw·v, Σw·v² (per axis), Σw², all decayed to the time of the last sample.
    w: f64,
    wv: [f64; 2],
    wv2: [f64; 2],
    w2: f64,
    first_s: Option<f64>,
    last_s: Option<f64>,
    samples: u32,
}

impl WindEstimator {
    pub fn new(settings: LearnSettings) -> Self {
        WindEstimator {
            settings,
            w: 0.0,
            wv: [0.0; 2],
            wv2: [0.0; 2],
            w2: 0.0,
            first_s: None,
            last_s: None,
            samples: 0,
        }
    }

    pub fn settings(&self) -> &LearnSettings {
        &self.settings
    }

    /// Offer the wind measured at vehicle time `now_s`; taken when finite, at least
    /// `sample_interval_s` after the last sample taken (a clock that went back starts
    /// afresh). Returns whether it was taken.
    pub fn offer(&mut self, now_s: f64, wind: [f64; 2]) -> bool {
        if !(now_s.is_finite() && wind.iter().all(|v| v.is_finite())) {
            return false;
        }
        if let Some(last) = self.last_s {
            if now_s < last {
                *self = WindEstimator::new(self.settings);
            } else if now_s - last < self.settings.sample_interval_s - 1e-9 {
                return false;
            }
        }
        let decay = match self.last_s {
            Some(last) => (-(now_s - last) / self.settings.time_constant_s).exp(),
            None => 1.0,
        };
        self.w = self.w * decay + 1.0;
        self.w2 = self.w2 * decay * decay + 1.0;
        for ((wv, wv2), v) in self.wv.iter_mut().zip(&mut self.wv2).zip(wind) {
            *wv = *wv * decay + v;
            *wv2 = *wv2 * decay + v * v;
        }
        self.first_s.get_or_insert(now_s);
        self.last_s = Some(now_s);
        self.samples += 1;
        true
    }

    /// The estimate, once the samples span `min_span_s` (and there are at least two).
    pub fn estimate(&self) -> Option<WindEstimate> {
        let (first, last) = (self.first_s?, self.last_s?);
        if self.samples < 2 || last - first < self.settings.min_span_s - 1e-9 {
            return None;
        }
        let mean = [self.wv[0] / self.w, self.wv[1] / self.w];
        let n_eff = self.w * self.w / self.w2;
        // Weighted variance per axis, with the reliability-weights correction n/(n-1).
        let correction = if n_eff > 1.0 + 1e-9 {
            n_eff / (n_eff - 1.0)
        } else {
            1.0
        };
        let var: f64 = (0..2)
            .map(|a| ((self.wv2[a] / self.w - mean[a] * mean[a]).max(0.0)) * correction)
            .sum();
        let rho = (-self.settings.sample_interval_s / self.settings.correlation_time_s).exp();
        let inflation = (1.0 + rho) / (1.0 - rho).max(1e-12);
        Some(WindEstimate {
            mean,
            se_mps: (var / n_eff * inflation).sqrt(),
            samples: self.samples,
            n_eff,
        })
    }
}

/// When a replan with the learned wind is due (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Trigger {
    settings: LearnSettings,
    /// Since when the estimate has differed (hysteresis state).
    differs_since_s: Option<f64>,
    last_replan_s: Option<f64>,
    replans: u32,
}

impl Trigger {
    pub fn new(settings: LearnSettings) -> Self {
        Trigger {
            settings,
            differs_since_s: None,
            last_replan_s: None,
            replans: 0,
        }
    }

    /// Replans this flight.
    pub fn replans(&self) -> u32 {
        self.replans
    }

    /// Whether the estimate currently differs from the plan (the hysteresis state).
    pub fn differs(&self) -> bool {
        self.differs_since_s.is_some()
    }

    /// Judge `estimate` against the plan's free stream `plan_mps` at vehicle time `now_s`;
    /// true when a replan is due. A due replan is counted: the caller replans.
    pub fn check(&mut self, now_s: f64, estimate: &WindEstimate, plan_mps: [f64; 2]) -> bool {
        self.check_if(now_s, estimate, plan_mps, true)
    }

    /// [`Trigger::check`] when the caller can replan now (`may_replan`); when it cannot (the
    /// daemon's worker is busy with another replan) a due replan is neither made nor counted:
    /// the difference keeps its clock, and the first check after the worker is free is due.
    pub fn check_if(
        &mut self,
        now_s: f64,
        estimate: &WindEstimate,
        plan_mps: [f64; 2],
        may_replan: bool,
    ) -> bool {
        let s = &self.settings;
        let d = (estimate.mean[0] - plan_mps[0]).hypot(estimate.mean[1] - plan_mps[1]);
        if let Some(since) = self.differs_since_s {
            if d < s.margin_mps / 2.0 || now_s < since {
                self.differs_since_s = None;
            }
        }
        if self.differs_since_s.is_none() && d > s.margin_mps && estimate.se_mps < s.margin_mps {
            self.differs_since_s = Some(now_s);
        }
        let Some(since) = self.differs_since_s else {
            return false;
        };
        let spaced = self
            .last_replan_s
            .is_none_or(|t| now_s - t >= s.min_interval_s - 1e-9 || now_s < t);
        if may_replan && now_s - since >= s.hold_s - 1e-9 && spaced && self.take(Some(now_s)) {
            self.differs_since_s = None;
            return true;
        }
        false
    }

    /// Count a replan made at vehicle time `now_s` (a due one, or one the operator asked
    /// for: a pinned wind); false, and nothing counted, once `max_replans` are made.
    pub fn take(&mut self, now_s: Option<f64>) -> bool {
        if self.replans >= self.settings.max_replans {
            return false;
        }
        self.replans += 1;
        if now_s.is_some() {
            self.last_replan_s = now_s;
        }
        true
    }
}

/// Per x-y cell (layout `grid.xy_index`), whether `rule` designates it exposed: the
/// designation of the same rule with a 1 m/s free stream is not calm there. (The plan's own
/// wind cannot say so when its speed is 0.) A uniform rule exposes every cell, and so does
/// the flow rule (no cell of a mass-consistent flow is calm: it has no lee bubble).
pub fn exposed_cells(rule: &WindRule, grid: &Grid, terrain: &dyn HeightMap) -> Vec<bool> {
    let unit = with_free_stream(rule, 1.0, rule.towards_deg());
    designate_paper(&unit, grid, terrain)
        .cells()
        .iter()
        .map(|f| *f != [0.0, 0.0])
        .collect()
}

/// What learning did at one call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Learned {
    /// Nothing new (no sample taken, or a sample and no estimate yet).
    Nothing,
    /// A sample was taken; the estimate now.
    Estimate(WindEstimate),
    /// A sample was taken and a replan with this rule is due.
    Replan(WindEstimate, WindRule),
}

/// Learning over one plan: the estimator, the trigger and the plan's exposure mask.
#[derive(Debug, Clone)]
pub struct WindLearning {
    estimator: WindEstimator,
    trigger: Trigger,
    grid: Grid,
    /// The rule the flown plan was designated with.
    plan: WindRule,
    exposed: Vec<bool>,
    /// Whether a due replan is asked for (off: the estimate is still kept and published).
    pub enabled: bool,
}

impl WindLearning {
    /// Learning over a plan designated with `plan` over `grid` and `terrain`.
    pub fn new(
        settings: LearnSettings,
        plan: WindRule,
        grid: &Grid,
        terrain: &dyn HeightMap,
    ) -> Self {
        WindLearning {
            estimator: WindEstimator::new(settings),
            trigger: Trigger::new(settings),
            grid: *grid,
            plan,
            exposed: exposed_cells(&plan, grid, terrain),
            enabled: true,
        }
    }

    /// The rule of the plan being flown.
    pub fn plan(&self) -> &WindRule {
        &self.plan
    }

    pub fn replans(&self) -> u32 {
        self.trigger.replans()
    }

    pub fn estimate(&self) -> Option<WindEstimate> {
        self.estimator.estimate()
    }

    /// Whether the point `(x, y)` lies in a cell the plan designates exposed (false outside
    /// the area).
    pub fn is_exposed(&self, x: f64, y: f64) -> bool {
        match (self.grid.x.index_of(x), self.grid.y.index_of(y)) {
            (Some(ix), Some(iy)) => self.exposed[self.grid.xy_index(ix, iy)],
            _ => false,
        }
    }

    /// The wind measured at `(x, y)` at vehicle time `now_s`: a sample when the cell is
    /// exposed and the sample interval has passed; then the trigger is asked.
    pub fn observe(&mut self, now_s: f64, x: f64, y: f64, wind: [f64; 2]) -> Learned {
        self.observe_if(now_s, x, y, wind, true)
    }

    /// [`WindLearning::observe`] when the caller can replan now (`may_replan`, see
    /// [`Trigger::check_if`]): a replan that falls due while it cannot is asked at the first
    /// sample after it can, and is not counted before.
    pub fn observe_if(
        &mut self,
        now_s: f64,
        x: f64,
        y: f64,
        wind: [f64; 2],
        may_replan: bool,
    ) -> Learned {
        if !self.is_exposed(x, y) || !self.estimator.offer(now_s, wind) {
            return Learned::Nothing;
        }
        let Some(e) = self.estimator.estimate() else {
            return Learned::Nothing;
        };
        if self.enabled
            && self
                .trigger
                .check_if(now_s, &e, free_stream(&self.plan), may_replan)
        {
            return Learned::Replan(e, e.rule_like(&self.plan));
        }
        Learned::Estimate(e)
    }

    /// Count a replan the operator asked for (a pinned wind) against `max_replans`; false
    /// once they are all made.
    pub fn take_replan(&mut self, now_s: Option<f64>) -> bool {
        self.trigger.take(now_s)
    }

    /// The most replans a flight may make.
    pub fn max_replans(&self) -> u32 {
        self.estimator.settings().max_replans
    }

    /// The plan is now one designated with `rule` (a replan landed, learned or pinned): the
    /// exposure mask follows it; the samples and the replan count stay.
    pub fn replanned(&mut self, rule: WindRule, terrain: &dyn HeightMap) {
        self.exposed = exposed_cells(&rule, &self.grid, terrain);
        self.plan = rule;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn est(mean: [f64; 2], se: f64) -> WindEstimate {
        WindEstimate {
            mean,
            se_mps: se,
            samples: 10,
            n_eff: 10.0,
        }
    }

    #[test]
    fn a_steady_wind_is_learned_exactly_with_no_error() {
        let mut e = WindEstimator::new(LearnSettings::default());
        for k in 0..20 {
            assert!(e.offer(k as f64 * 5.0, [0.3, -0.2]));
        }
        let w = e.estimate().unwrap();
        assert!((w.mean[0] - 0.3).abs() < 1e-12 && (w.mean[1] + 0.2).abs() < 1e-12);
        assert!(w.se_mps < 1e-6, "{w:?}");
        assert!(
            (w.towards_deg() - (-0.2f64).atan2(0.3).to_degrees().rem_euclid(360.0)).abs() < 1e-9
        );
    }

    #[test]
    fn samples_are_spaced_and_the_estimate_waits_for_its_span() {
        let mut e = WindEstimator::new(LearnSettings::default());
        assert!(e.offer(100.0, [0.4, 0.0]));
        assert!(!e.offer(102.0, [9.0, 9.0]), "within the sample interval");
        assert!(!e.offer(106.0, [f64::NAN, 0.0]), "not finite");
        for t in [105.0, 110.0, 115.0, 120.0, 125.0] {
            assert!(e.offer(t, [0.4, 0.0]));
            assert!(e.estimate().is_none(), "span {} s < 30 s", t - 100.0);
        }
        assert!(e.offer(130.0, [0.4, 0.0]));
        assert_eq!(e.estimate().unwrap().samples, 7);
        // The clock went back (a new flight, a restarted vehicle): start afresh.
        assert!(e.offer(1.0, [0.1, 0.0]));
        assert!(e.estimate().is_none());
    }

    #[test]
    fn older_samples_weigh_less() {
        let s = LearnSettings {
            time_constant_s: 10.0,
            sample_interval_s: 10.0,
            min_span_s: 0.0,
            ..LearnSettings::default()
        };
        let mut e = WindEstimator::new(s);
        e.offer(0.0, [1.0, 0.0]);
        e.offer(10.0, [0.0, 0.0]);
        // Weights e^-1 and 1.
        let w = e.estimate().unwrap();
        let expect = (-1f64).exp() / (1.0 + (-1f64).exp());
        assert!((w.mean[0] - expect).abs() < 1e-12, "{w:?}");
        assert!(w.n_eff > 1.0 && w.n_eff < 2.0);
    }

    #[test]
    fn the_standard_error_counts_the_correlation() {
        // Alternating samples ±0.1 about 0.4: s² = 0.01 (times n/(n-1)).
        let mk = |corr: f64| {
            let mut e = WindEstimator::new(LearnSettings {
                time_constant_s: 1e9,
                correlation_time_s: corr,
                ..LearnSettings::default()
            });
            for k in 0..100 {
                e.offer(
                    k as f64 * 5.0,
                    [0.4 + if k % 2 == 0 { 0.1 } else { -0.1 }, 0.0],
                );
            }
            e.estimate().unwrap()
        };
        let white = mk(1e-6);
        let n = 100.0f64;
        let expect = (0.01 * n / (n - 1.0) / n).sqrt();
        assert!(
            (white.se_mps - expect).abs() < 1e-6,
            "{white:?} vs {expect}"
        );
        let red = mk(36.0);
        let rho = (-5.0f64 / 36.0).exp();
        assert!((red.se_mps / white.se_mps - ((1.0 + rho) / (1.0 - rho)).sqrt()).abs() < 1e-6);
    }

    fn fast() -> LearnSettings {
        LearnSettings {
            margin_mps: 0.1,
            hold_s: 20.0,
            min_interval_s: 60.0,
            max_replans: 2,
            ..LearnSettings::default()
        }
    }

    #[test]
    fn the_trigger_waits_for_a_lasting_difference_with_hysteresis() {
        let plan = [0.4, 0.0];
        let mut t = Trigger::new(fast());
        // Differs (0.15 > 0.1) but not for 20 s yet.
        assert!(!t.check(0.0, &est([0.55, 0.0], 0.02), plan));
        assert!(t.differs());
        assert!(!t.check(10.0, &est([0.55, 0.0], 0.02), plan));
        // Dips below the margin but not below half of it: the clock runs on.
        assert!(!t.check(15.0, &est([0.47, 0.0], 0.02), plan));
        assert!(t.differs());
        assert!(
            t.check(20.0, &est([0.55, 0.0], 0.02), plan),
            "20 s of difference"
        );
        assert_eq!(t.replans(), 1);
        // A dip below half the margin resets the clock.
        let mut t = Trigger::new(fast());
        t.check(0.0, &est([0.55, 0.0], 0.02), plan);
        assert!(!t.check(10.0, &est([0.44, 0.0], 0.02), plan));
        assert!(!t.differs());
        assert!(!t.check(20.0, &est([0.55, 0.0], 0.02), plan));
        assert!(!t.check(39.0, &est([0.55, 0.0], 0.02), plan));
        assert!(t.check(40.0, &est([0.55, 0.0], 0.02), plan));
    }

    #[test]
    fn a_replan_due_while_another_runs_is_not_counted_and_comes_after_it() {
        let plan = [0.4, 0.0];
        let far = est([0.8, 0.0], 0.01);
        let mut t = Trigger::new(fast());
        // Due from 20 s, but the worker is busy (a destination replan) until 45 s.
        let fired: Vec<f64> = (0..20)
            .map(|k| k as f64 * 5.0)
            .filter(|&now| t.check_if(now, &far, plan, now >= 45.0))
            .collect();
        // Asked at the first check the worker is free, then 60 s later; none counted while
        // it was busy, so the flight still gets both of its max_replans = 2.
        assert_eq!(fired, vec![45.0]);
        assert_eq!(t.replans(), 1);
        let more: Vec<f64> = (20..40)
            .map(|k| k as f64 * 5.0)
            .filter(|&now| t.check_if(now, &far, plan, true))
            .collect();
        assert_eq!(more, vec![105.0]);
        assert_eq!(t.replans(), 2);
        // Busy for ever: nothing is ever counted.
        let mut busy = Trigger::new(fast());
        assert!((0..100).all(|k| !busy.check_if(k as f64 * 5.0, &far, plan, false)));
        assert_eq!(busy.replans(), 0);
        assert!(busy.differs(), "the difference keeps its clock");
        // An operator's replan (the wind pin) is counted and bounded the same way.
        assert!(busy.take(Some(500.0)) && busy.take(None));
        assert!(!busy.take(Some(600.0)), "max_replans = 2 made");
        assert_eq!(busy.replans(), 2);
    }

    #[test]
    fn an_uncertain_estimate_does_not_start_the_clock() {
        let mut t = Trigger::new(fast());
        for k in 0..20 {
            assert!(!t.check(k as f64 * 5.0, &est([0.8, 0.0], 0.12), [0.4, 0.0]));
        }
        assert!(!t.differs());
        // A direction change alone counts: 0.4 m/s turned by 30° is 0.21 m/s away.
        let turned = [
            0.4 * 30f64.to_radians().cos(),
            0.4 * 30f64.to_radians().sin(),
        ];
        t.check(100.0, &est(turned, 0.02), [0.4, 0.0]);
        assert!(t.check(120.0, &est(turned, 0.02), [0.4, 0.0]));
    }

    #[test]
    fn replans_are_spaced_and_bounded_per_flight() {
        let mut t = Trigger::new(fast());
        let far = est([0.8, 0.0], 0.01);
        let fired: Vec<f64> = (0..100)
            .map(|k| k as f64 * 5.0)
            .filter(|&now| t.check(now, &far, [0.4, 0.0]))
            .collect();
        // 20 s of hold, then 60 s apart, two at most.
        assert_eq!(fired, vec![20.0, 80.0]);
        assert_eq!(t.replans(), 2);
    }

    #[test]
    fn exposure_follows_the_designation_rule() {
        let m = crate::mission::load(std::path::Path::new("mission/paper-hills.toml")).unwrap();
        let terrain: WindRule = "terrain:0.4".parse().unwrap();
        let mask = exposed_cells(&terrain, &m.grid, &m.terrain);
        let calm = designate_paper(&terrain, &m.grid, &m.terrain).calm_cells();
        assert_eq!(mask.iter().filter(|e| !**e).count(), calm);
        assert_eq!(calm, 88);
        // A zero-speed plan still knows where its lee is.
        let still = exposed_cells(&"terrain:0".parse().unwrap(), &m.grid, &m.terrain);
        assert_eq!(still, mask);
        assert!(
            exposed_cells(&"uniform:0".parse().unwrap(), &m.grid, &m.terrain)
                .iter()
                .all(|e| *e)
        );
        // Learning takes no sample in the lee.
        let mut l = WindLearning::new(LearnSettings::default(), terrain, &m.grid, &m.terrain);
        let lee = (0..m.grid.xy_len()).find(|&i| !mask[i]).unwrap();
        let (ix, iy) = (lee / m.grid.y.n, lee % m.grid.y.n);
        let (x, y) = (m.grid.x.centre(ix), m.grid.y.centre(iy));
        assert!(!l.is_exposed(x, y));
        for k in 0..20 {
            assert_eq!(
                l.observe(k as f64 * 5.0, x, y, [0.0, 0.0]),
                Learned::Nothing
            );
        }
        assert!(l.estimate().is_none());
        assert!(!l.is_exposed(1e6, 0.0));
    }

    #[test]
    fn learning_asks_for_the_learned_free_stream_and_can_be_off() {
        let m = crate::mission::load(std::path::Path::new("mission/paper-hills.toml")).unwrap();
        let plan: WindRule = "terrain:0.4".parse().unwrap();
        let truth = [
            0.6 * 30f64.to_radians().cos(),
            0.6 * 30f64.to_radians().sin(),
        ];
        let run = |enabled: bool| {
            let mut l = WindLearning::new(LearnSettings::default(), plan, &m.grid, &m.terrain);
            l.enabled = enabled;
            // The upwind (south) edge is exposed (start I, at the north edge, is in hill A's lee).
            (0..60)
                .find_map(|k| match l.observe(k as f64 * 5.0, -95.0, 60.0, truth) {
                    Learned::Replan(e, rule) => Some((k as f64 * 5.0, e, rule)),
                    _ => None,
                })
                .map(|r| (r, l.clone()))
        };
        let ((at, e, rule), mut l) = run(true).expect("a replan");
        // 30 s to an estimate, then 20 s of difference.
        assert_eq!(at, 50.0);
        assert!((e.speed() - 0.6).abs() < 1e-9);
        match rule {
            WindRule::Terrain { speed, towards_deg } => {
                assert!((speed - 0.6).abs() < 1e-9 && (towards_deg - 30.0).abs() < 1e-9)
            }
            r => panic!("{r:?}"),
        }
        l.replanned(rule, &m.terrain);
        assert_eq!(l.plan(), &rule);
        assert!(run(false).is_none(), "learning off never asks");
    }

    proptest! {
        #[test]
        fn the_mean_lies_within_the_samples_and_rotates_with_them(
            winds in prop::collection::vec((-3.0f64..3.0, -3.0f64..3.0), 2..60),
            turn in -180.0f64..180.0,
        ) {
            let s = LearnSettings { min_span_s: 0.0, ..LearnSettings::default() };
            let (c, sn) = (turn.to_radians().cos(), turn.to_radians().sin());
            let mut a = WindEstimator::new(s);
            let mut b = WindEstimator::new(s);
            for (k, (n, e)) in winds.iter().enumerate() {
                let t = k as f64 * 7.0;
                a.offer(t, [*n, *e]);
                b.offer(t, [c * n - sn * e, sn * n + c * e]);
            }
            let (ea, eb) = (a.estimate().unwrap(), b.estimate().unwrap());
            let lo = |i: usize| winds.iter().map(|w| if i == 0 { w.0 } else { w.1 }).fold(f64::INFINITY, f64::min);
            let hi = |i: usize| winds.iter().map(|w| if i == 0 { w.0 } else { w.1 }).fold(f64::NEG_INFINITY, f64::max);
            for i in 0..2 {
                prop_assert!(ea.mean[i] >= lo(i) - 1e-9 && ea.mean[i] <= hi(i) + 1e-9);
            }
            let rotated = [c * ea.mean[0] - sn * ea.mean[1], sn * ea.mean[0] + c * ea.mean[1]];
            prop_assert!((rotated[0] - eb.mean[0]).abs() < 1e-9);
            prop_assert!((rotated[1] - eb.mean[1]).abs() < 1e-9);
            prop_assert!((ea.se_mps - eb.se_mps).abs() < 1e-6);
            prop_assert!(ea.se_mps >= 0.0 && ea.n_eff >= 1.0 - 1e-9 && ea.n_eff <= winds.len() as f64 + 1e-9);
        }

        #[test]
        fn replans_never_exceed_the_bound_nor_come_too_close(
            steps in prop::collection::vec((0.5f64..15.0, 0.0f64..1.0, -1.0f64..1.0, 0.0f64..0.2), 1..200),
            max_replans in 0u32..5,
            min_interval in 0.0f64..120.0,
        ) {
            let s = LearnSettings { max_replans, min_interval_s: min_interval, ..LearnSettings::default() };
            let mut t = Trigger::new(s);
            let mut now = 0.0;
            let mut fired = Vec::new();
            for (dt, n, e, se) in steps {
                now += dt;
                if t.check(now, &est([n, e], se), [0.4, 0.0]) {
                    fired.push(now);
                }
            }
            prop_assert!(fired.len() as u32 <= max_replans);
            prop_assert_eq!(fired.len() as u32, t.replans());
            for w in fired.windows(2) {
                prop_assert!(w[1] - w[0] >= min_interval - 1e-9);
            }
        }
    }
}
