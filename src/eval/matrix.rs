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
//! A seed gives the same turbulence and the same start offset to every planning wind and rule
//! (common random numbers): the rows of a table differ by the policy, not by luck.

use crate::pilot::decision::Rule;
use crate::wind::WindRule;

/// What to fly.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    /// Start names (as in the mission).
    pub starts: Vec<String>,
    /// Planning winds, one policy each.
    pub winds: Vec<WindRule>,
    pub rules: Vec<Rule>,
    /// 0: one nominal flight without turbulence; N: seeds 1..=N with turbulence.
    pub seeds: u32,
    /// Largest start offset, m (used only with seeds ≥ 1).
    pub jitter_m: f64,
}

/// One flight of the matrix. `start`, `wind` and `rule` index the matrix's lists.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// Position in [`Matrix::cases`] (the job id).
    pub id: u64,
    pub start: usize,
    pub wind: usize,
    pub rule: usize,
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
    /// already covers every row.
    pub fn cases(&self) -> Vec<Case> {
        let mut out = Vec::new();
        for seed in self.seed_list() {
            let turbulence = self.seeds > 0;
            let offset_m = if turbulence {
                jitter(seed, self.jitter_m)
            } else {
                [0.0, 0.0]
            };
            for start in 0..self.starts.len() {
                for wind in 0..self.winds.len() {
                    for rule in 0..self.rules.len() {
                        out.push(Case {
                            id: out.len() as u64,
                            start,
                            wind,
                            rule,
                            seed,
                            turbulence,
                            offset_m,
                        });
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
            seeds,
            jitter_m,
        }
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
