//! The scenario matrix of an evaluation: every (start × planning wind × rule × seed), and what
//! a seed means.
//!
//! Seeds (the choice this file fixes):
//! - `--seeds 0` flies each (start, wind, rule) once, seed 0, WITHOUT turbulence and without
//!   jitter: the deterministic nominal flight.
//! - `--seeds N` (N ≥ 1) flies seeds `1..=N`, each WITH Dryden turbulence seeded by the seed
//!   and, with `--jitter M`, the start moved by an offset drawn from the seed, uniformly over
//!   the disc of radius M metres.
//!
//! A seed gives the same turbulence and the same start offset to every planning wind, rule and
//! vehicle variant (common random numbers): the rows of a table differ by the policy or the
//! vehicle, not by luck.
//!
//! Learning (`--learn fixed,learning`): each (start, wind, rule) row is flown once per
//! learning mode, with the same seeds: the policy as planned, and the same policy learning
//! the wind in flight and replanning with it ([`crate::wind::learning`]).
//!
//! Vehicle variants (`--vary`, the sensitivity study): each variant is the base vehicle with a
//! list of parameter overrides, and the whole (start × wind × rule × seed) matrix is flown once
//! per variant.

use crate::pilot::decision::Rule;
use crate::wind::gridded::PlanningWind;

/// One vehicle of a sensitivity study: a label and the `KEY=VALUE` overrides of the base
/// vehicle (none: the base vehicle itself).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Variant {
    pub label: String,
    pub vary: Vec<String>,
}

impl Variant {
    /// The base vehicle, unchanged.
    pub fn base() -> Variant {
        Variant {
            label: "base".into(),
            vary: Vec::new(),
        }
    }
}

impl std::str::FromStr for Variant {
    type Err = String;

    /// `[LABEL:]KEY=VALUE[;KEY=VALUE...]`, or `LABEL:` for the base vehicle. Without a label
    /// the overrides are the label. The overrides' form is checked here (`KEY=VALUE`); the
    /// SITL checks the keys and values.
    fn from_str(text: &str) -> Result<Variant, String> {
        let text = text.trim();
        let colon = text.find(':');
        let eq = text.find('=');
        let (label, rest) = match (colon, eq) {
            (Some(c), Some(e)) if c < e => (text[..c].trim().to_string(), &text[c + 1..]),
            (Some(c), None) => (text[..c].trim().to_string(), &text[c + 1..]),
            _ => (text.to_string(), text),
        };
        if label.is_empty() {
            return Err(format!("`{text}`: the label before `:` is empty"));
        }
        let vary = rest
            .split(';')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(|p| {
                crate::eval::job::split_override(p)?;
                Ok(p.to_string())
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Variant { label, vary })
    }
}

/// What to fly.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    /// Start names (as in the mission).
    pub starts: Vec<String>,
    /// Planning winds (rules or field files), one policy each.
    pub winds: Vec<PlanningWind>,
    pub rules: Vec<Rule>,
    /// Learning modes flown: `false` the policy as planned, `true` learning the wind.
    pub learning: Vec<bool>,
    /// 0: one nominal flight without turbulence; N: seeds 1..=N with turbulence.
    pub seeds: u32,
    /// Largest start offset, m (used only with seeds ≥ 1).
    pub jitter_m: f64,
    /// Vehicle variants (at least one).
    pub variants: Vec<Variant>,
}

/// One flight of the matrix. `start`, `wind` and `rule` index the matrix's lists.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// Position in [`Matrix::cases`] (the job id).
    pub id: u64,
    pub start: usize,
    pub wind: usize,
    pub rule: usize,
    /// Whether this flight learns the wind and replans.
    pub learn: bool,
    /// Index into [`Matrix::variants`].
    pub variant: usize,
    pub seed: u64,
    pub turbulence: bool,
    /// `[north, east]` added to the start point, m.
    pub offset_m: [f64; 2],
}

impl Matrix {
    /// The seeds flown, in order.
    pub fn seed_list(&self) -> Vec<u64> {
        if self.seeds == 0 {
            vec![0]
        } else {
            (1..=u64::from(self.seeds)).collect()
        }
    }

    /// Flights per (start, wind, rule) row.
    pub fn flights_per_row(&self) -> usize {
        self.seed_list().len()
    }

    /// Every flight, seed-major (all rows of seed 1, then seed 2, ...), so a partial run
    /// already covers every row; within a seed, variant by variant.
    pub fn cases(&self) -> Vec<Case> {
        let mut out = Vec::new();
        for seed in self.seed_list() {
            let turbulence = self.seeds > 0;
            let offset_m = if turbulence {
                jitter(seed, self.jitter_m)
            } else {
                [0.0, 0.0]
            };
            for variant in 0..self.variants.len() {
                for start in 0..self.starts.len() {
                    for wind in 0..self.winds.len() {
                        for rule in 0..self.rules.len() {
                            for &learn in &self.learning {
                                out.push(Case {
                                    id: out.len() as u64,
                                    start,
                                    wind,
                                    rule,
                                    learn,
                                    variant,
                                    seed,
                                    turbulence,
                                    offset_m,
                                });
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

/// SplitMix64: a small, well-mixed, portable generator (the same offsets on every machine).
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A number in `[0, 1)` from the top 53 bits.
fn unit(state: &mut u64) -> f64 {
    (splitmix64(state) >> 11) as f64 / (1u64 << 53) as f64
}

/// The start offset of `seed`: uniform over the disc of radius `max_m` (`[north, east]`, m).
/// Zero when `max_m` is zero.
pub fn jitter(seed: u64, max_m: f64) -> [f64; 2] {
    if max_m <= 0.0 {
        return [0.0, 0.0];
    }
    let mut s = seed ^ 0x6A09_E667_F3BC_C908;
    let r = max_m * unit(&mut s).sqrt();
    let a = std::f64::consts::TAU * unit(&mut s);
    [r * a.cos(), r * a.sin()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(seeds: u32, jitter_m: f64) -> Matrix {
        Matrix {
            starts: vec!["I".into(), "II".into()],
            winds: vec![
                "uniform:0".parse().unwrap(),
                "uniform:0.4".parse().unwrap(),
                "terrain:0.4".parse().unwrap(),
            ],
            rules: vec![Rule::Paper, Rule::Expected],
            learning: vec![false],
            seeds,
            jitter_m,
            variants: vec![Variant::base()],
        }
    }

    #[test]
    fn variants_parse_and_multiply_the_matrix() {
        let v: Variant = "yaw weak:tail.force_max_n=0.05; controller.yaw_accel_max=0.005"
            .parse()
            .unwrap();
        assert_eq!(v.label, "yaw weak");
        assert_eq!(
            v.vary,
            ["tail.force_max_n=0.05", "controller.yaw_accel_max=0.005"]
        );
        let v: Variant = "hull.heaviness_n=0.3".parse().unwrap();
        assert_eq!(
            (v.label.as_str(), v.vary.len()),
            ("hull.heaviness_n=0.3", 1)
        );
        let v: Variant = "baseline:".parse().unwrap();
        assert!(v.vary.is_empty());
        let v: Variant = "inertia:hull.inertia_kg_m2=[9, 22, 17]".parse().unwrap();
        assert_eq!(v.vary, ["hull.inertia_kg_m2=[9, 22, 17]"]);
        for bad in [":tail.force_max_n=1", "x:tail.force_max_n", "x:=3"] {
            let e = bad.parse::<Variant>().unwrap_err();
            assert!(e.contains('`'), "{bad}: {e}");
        }
        let mut m = matrix(2, 0.0);
        m.variants
            .push("heavy:hull.heaviness_n=0.3".parse().unwrap());
        let cases = m.cases();
        assert_eq!(cases.len(), 2 * 3 * 2 * 2 * 2);
        // Seed-major, then variant: the same seed's offset and turbulence for every variant.
        assert!(cases[..24].iter().all(|c| c.seed == 1));
        assert!(cases[..12].iter().all(|c| c.variant == 0));
        assert!(cases[12..24].iter().all(|c| c.variant == 1));
    }

    #[test]
    fn every_combination_once_per_seed() {
        let m = matrix(5, 2.0);
        let cases = m.cases();
        assert_eq!(cases.len(), 2 * 3 * 2 * 5);
        assert_eq!(m.flights_per_row(), 5);
        for (i, c) in cases.iter().enumerate() {
            assert_eq!(c.id, i as u64);
            assert!(c.turbulence);
        }
        let mut seen: Vec<_> = cases
            .iter()
            .map(|c| (c.start, c.wind, c.rule, c.seed))
            .collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), cases.len());
        assert_eq!(m.seed_list(), vec![1, 2, 3, 4, 5]);
        // Common random numbers: one offset per seed, whatever the row.
        for c in &cases {
            assert_eq!(c.offset_m, jitter(c.seed, 2.0));
        }
    }

    #[test]
    fn learning_modes_fly_the_same_seeds() {
        let mut m = matrix(3, 2.0);
        m.learning = vec![false, true];
        let cases = m.cases();
        assert_eq!(cases.len(), 2 * 3 * 2 * 2 * 3);
        for pair in cases.chunks(2) {
            assert!(!pair[0].learn && pair[1].learn);
            assert_eq!(
                (
                    pair[0].start,
                    pair[0].wind,
                    pair[0].rule,
                    pair[0].seed,
                    pair[0].offset_m
                ),
                (
                    pair[1].start,
                    pair[1].wind,
                    pair[1].rule,
                    pair[1].seed,
                    pair[1].offset_m
                )
            );
        }
    }

    #[test]
    fn seeds_zero_is_one_nominal_flight_without_turbulence_or_jitter() {
        let cases = matrix(0, 5.0).cases();
        assert_eq!(cases.len(), 12);
        assert!(cases
            .iter()
            .all(|c| c.seed == 0 && !c.turbulence && c.offset_m == [0.0, 0.0]));
    }

    #[test]
    fn jitter_stays_within_the_radius_and_fills_the_disc() {
        let max = 2.0;
        let mut far = 0;
        let mut quadrants = [0; 4];
        for seed in 1..=2000 {
            let [n, e] = jitter(seed, max);
            let r = n.hypot(e);
            assert!(r <= max, "seed {seed}: {r}");
            if r > 0.9 * max {
                far += 1;
            }
            quadrants[usize::from(n >= 0.0) * 2 + usize::from(e >= 0.0)] += 1;
        }
        // Uniform over the disc: 19 % of the area lies beyond 0.9 M.
        assert!((250..510).contains(&far), "{far}");
        assert!(quadrants.iter().all(|&q| q > 400), "{quadrants:?}");
        assert_eq!(jitter(7, max), jitter(7, max));
        assert_ne!(jitter(7, max), jitter(8, max));
        assert_eq!(jitter(7, 0.0), [0.0, 0.0]);
    }
}
