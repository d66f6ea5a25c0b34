//! The planning problem as plain data: everything the MDP needs, nothing it has to load.
//!
//! A [`Problem`] borrows the terrain, the designated wind per x-y cell and the obstacle mask,
//! so the same data can come from a mission file (the `from_mission` glue lives with the
//! mission module) or be built by hand in tests and benchmarks.

use crate::grid::Grid;
use crate::mission::{Rewards, Vehicle};
use crate::terrain::HeightMap;
use thiserror::Error;

/// The largest number of cells along x or y (offsets are stored as `i16` in the model).
pub const MAX_XY_CELLS: usize = 30_000;

/// The planning problem: grid, vehicle, rewards, terrain, designated wind, goal, obstacles.
#[derive(Clone, Copy)]
pub struct Problem<'a> {
    pub grid: Grid,
    pub vehicle: Vehicle,
    pub rewards: Rewards,
    pub terrain: &'a dyn HeightMap,
    /// Designated wind `[fx, fy]` (m/s) per x-y cell, layout `grid.xy_index(ix, iy)`.
    pub wind: &'a [[f64; 2]],
    /// The x-y cell holding the destination (absorbing for every ψ, ψ̇).
    pub goal_xy: (usize, usize),
    /// Obstacle x-y cells (absorbing), layout `grid.xy_index(ix, iy)`.
    pub blocked_xy: &'a [bool],
    /// The designated wind's vertical part `w` (m/s, up) per x-y cell, same layout; `None`
    /// for a horizontal wind (the paper's rules). Set with [`Problem::with_vertical_wind`].
    pub vertical: Option<&'a [f64]>,
}

/// Why a [`Problem`] cannot be planned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProblemError {
    #[error("wind table has {found} cells, expected nx*ny = {expected}")]
    WindLength { expected: usize, found: usize },
    #[error("obstacle mask has {found} cells, expected nx*ny = {expected}")]
    BlockedLength { expected: usize, found: usize },
    #[error("wind at x-y cell ({ix}, {iy}) is not finite")]
    NonFiniteWind { ix: usize, iy: usize },
    #[error("vertical wind table has {found} cells, expected nx*ny = {expected}")]
    VerticalLength { expected: usize, found: usize },
    #[error("vertical wind at x-y cell ({ix}, {iy}) is not finite")]
    NonFiniteVertical { ix: usize, iy: usize },
    #[error("goal cell ({ix}, {iy}) is outside the {nx} x {ny} x-y grid")]
    GoalOutside {
        ix: usize,
        iy: usize,
        nx: usize,
        ny: usize,
    },
    #[error(
        "grid axis {axis}: expected finite lo < hi and n > 0, found lo = {lo}, hi = {hi}, n = {n}"
    )]
    BadAxis {
        axis: &'static str,
        lo: f64,
        hi: f64,
        n: usize,
    },
    #[error("grid axis {axis} has {n} cells, at most {MAX_XY_CELLS} are supported")]
    TooManyCells { axis: &'static str, n: usize },
    #[error(
        "grid has {0} states: too many, the solver indexes them (with a border x-y cell on \
         each side) with 32 bits, at most 2^32 - 1 values"
    )]
    TooManyStates(usize),
    #[error("{name} must be {expected}, found {found}")]
    BadParameter {
        name: &'static str,
        expected: &'static str,
        found: f64,
    },
}

impl<'a> Problem<'a> {
    /// A checked problem. The mission module validates user input with friendlier messages;
    /// this guards the invariants the model relies on (table sizes, ranges, finiteness).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        grid: Grid,
        vehicle: Vehicle,
        rewards: Rewards,
        terrain: &'a dyn HeightMap,
        wind: &'a [[f64; 2]],
        goal_xy: (usize, usize),
        blocked_xy: &'a [bool],
    ) -> Result<Self, ProblemError> {
        for (axis, a) in [
            ("x", grid.x),
            ("y", grid.y),
            ("psi", grid.psi),
            ("rate", grid.rate),
        ] {
            if !(a.lo.is_finite() && a.hi.is_finite() && a.lo < a.hi && a.n > 0) {
                return Err(ProblemError::BadAxis {
                    axis,
                    lo: a.lo,
                    hi: a.hi,
                    n: a.n,
                });
            }
        }
        for (axis, n) in [("x", grid.x.n), ("y", grid.y.n)] {
            if n > MAX_XY_CELLS {
                return Err(ProblemError::TooManyCells { axis, n });
            }
        }
        let count = |nx: usize, ny: usize| {
            nx.checked_mul(ny)
                .and_then(|v| v.checked_mul(grid.psi.n))
                .and_then(|v| v.checked_mul(grid.rate.n))
                .unwrap_or(usize::MAX)
        };
        let states = count(grid.x.n, grid.y.n);
        // The solver's padded array (`super::layout::Layout::len`) has 32-bit indices.
        if count(grid.x.n + 2, grid.y.n + 2) > u32::MAX as usize {
            return Err(ProblemError::TooManyStates(states));
        }
        let xy = grid.xy_len();
        if wind.len() != xy {
            return Err(ProblemError::WindLength {
                expected: xy,
                found: wind.len(),
            });
        }
        if blocked_xy.len() != xy {
            return Err(ProblemError::BlockedLength {
                expected: xy,
                found: blocked_xy.len(),
            });
        }
        if let Some(i) = wind
            .iter()
            .position(|f| !(f[0].is_finite() && f[1].is_finite()))
        {
            return Err(ProblemError::NonFiniteWind {
                ix: i / grid.y.n,
                iy: i % grid.y.n,
            });
        }
        if goal_xy.0 >= grid.x.n || goal_xy.1 >= grid.y.n {
            return Err(ProblemError::GoalOutside {
                ix: goal_xy.0,
                iy: goal_xy.1,
                nx: grid.x.n,
                ny: grid.y.n,
            });
        }
        let checks: [(&'static str, f64, &'static str, bool); 11] = [
            (
                "vehicle.period_s",
                vehicle.period_s,
                "finite and > 0",
                vehicle.period_s > 0.0,
            ),
            ("vehicle.v_x0", vehicle.v_x0, "finite", true),
            (
                "vehicle.alpha_deg_s2",
                vehicle.alpha_deg_s2,
                "finite and >= 0",
                vehicle.alpha_deg_s2 >= 0.0,
            ),
            (
                "vehicle.a_h",
                vehicle.a_h,
                "finite and >= 0",
                vehicle.a_h >= 0.0,
            ),
            (
                "rewards.gamma",
                rewards.gamma,
                "in [0, 1)",
                (0.0..1.0).contains(&rewards.gamma),
            ),
            (
                "rewards.epsilon",
                rewards.epsilon,
                "finite and > 0",
                rewards.epsilon > 0.0,
            ),
            (
                "vehicle.climb_mps",
                vehicle.climb_mps,
                "finite and > 0",
                vehicle.climb_mps > 0.0,
            ),
            ("rewards.goal", rewards.goal, "finite", true),
            ("rewards.out", rewards.out, "finite", true),
            ("rewards.obstacle", rewards.obstacle, "finite", true),
            ("rewards.steep", rewards.steep, "finite", true),
        ];
        for (name, found, expected, ok) in checks {
            if !(ok && found.is_finite()) {
                return Err(ProblemError::BadParameter {
                    name,
                    expected,
                    found,
                });
            }
        }
        Ok(Problem {
            grid,
            vehicle,
            rewards,
            terrain,
            wind,
            goal_xy,
            blocked_xy,
            vertical: None,
        })
    }

    /// The same problem with a vertical wind `w` (m/s, up) per x-y cell, checked like the
    /// horizontal one (one finite value per cell).
    pub fn with_vertical_wind(self, w: &'a [f64]) -> Result<Self, ProblemError> {
        let xy = self.grid.xy_len();
        if w.len() != xy {
            return Err(ProblemError::VerticalLength {
                expected: xy,
                found: w.len(),
            });
        }
        if let Some(i) = w.iter().position(|v| !v.is_finite()) {
            return Err(ProblemError::NonFiniteVertical {
                ix: i / self.grid.y.n,
                iy: i % self.grid.y.n,
            });
        }
        Ok(Problem {
            vertical: Some(w),
            ..self
        })
    }

    /// The designated wind at a point: its x-y cell's value; outside the area, the nearest
    /// cell's (spec "Designated wind").
    pub fn wind_at(&self, x: f64, y: f64) -> [f64; 2] {
        wind_at(&self.grid, self.wind, x, y)
    }

    /// The vertical part `w` (m/s, up) of the designated wind at a point: its x-y cell's
    /// value, the nearest cell's outside the area (as [`Problem::wind_at`]). 0 for a
    /// horizontal wind: the paper's rules (spec "Designated wind": uniform, terrain) and a
    /// per-cell field given as `[fx, fy]`. The `flow` rule's sampled `w` is read here, and the
    /// climb check ([`super::climb_demand`]) counts its sinking air.
    pub fn vertical_wind_at(&self, x: f64, y: f64) -> f64 {
        match self.vertical {
            None => 0.0,
            Some(w) => {
                w[self
                    .grid
                    .xy_index(self.grid.x.clamped_index(x), self.grid.y.clamped_index(y))]
            }
        }
    }
}

/// The per-cell wind field `cells` at `(x, y)`, nearest cell outside the area.
#[inline]
pub fn wind_at(grid: &Grid, cells: &[[f64; 2]], x: f64, y: f64) -> [f64; 2] {
    cells[grid.xy_index(grid.x.clamped_index(x), grid.y.clamped_index(y))]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;
    use crate::terrain::AnalyticTerrain;

    fn parts() -> (Grid, Vehicle, AnalyticTerrain) {
        let grid = Grid {
            x: Axis::new(0.0, 30.0, 3),
            y: Axis::new(0.0, 20.0, 2),
            psi: Axis::new(0.0, 360.0, 4),
            rate: Axis::new(-1.0, 1.0, 1),
        };
        let vehicle = Vehicle {
            period_s: 10.0,
            ..Vehicle::PAPER
        };
        let terrain = AnalyticTerrain::flat(0.0);
        (grid, vehicle, terrain)
    }

    #[test]
    fn checks_sizes_goal_and_parameters() {
        let (g, v, t) = parts();
        let wind = vec![[0.0, 0.0]; 6];
        let blocked = vec![false; 6];
        let r = Rewards::default();
        assert!(Problem::new(g, v, r, &t, &wind, (2, 1), &blocked).is_ok());
        let e = Problem::new(g, v, r, &t, &wind[..5], (2, 1), &blocked).err();
        assert_eq!(
            e,
            Some(ProblemError::WindLength {
                expected: 6,
                found: 5
            })
        );
        let e = Problem::new(g, v, r, &t, &wind, (3, 0), &blocked).err();
        assert!(matches!(e, Some(ProblemError::GoalOutside { ix: 3, .. })));
        let mut bad = wind.clone();
        bad[3] = [f64::NAN, 0.0];
        let e = Problem::new(g, v, r, &t, &bad, (0, 0), &blocked).err();
        assert_eq!(e, Some(ProblemError::NonFiniteWind { ix: 1, iy: 1 }));
        let r2 = Rewards { gamma: 1.0, ..r };
        let e = Problem::new(g, v, r2, &t, &wind, (0, 0), &blocked)
            .err()
            .unwrap();
        assert_eq!(e.to_string(), "rewards.gamma must be in [0, 1), found 1");
    }

    #[test]
    fn wind_outside_the_area_uses_the_nearest_cell() {
        let (g, v, t) = parts();
        let wind: Vec<[f64; 2]> = (0..6).map(|i| [i as f64, 0.0]).collect();
        let blocked = vec![false; 6];
        let p = Problem::new(g, v, Rewards::default(), &t, &wind, (0, 0), &blocked).unwrap();
        assert_eq!(p.wind_at(15.0, 15.0), [3.0, 0.0]);
        assert_eq!(p.wind_at(-50.0, 15.0), [1.0, 0.0]);
        assert_eq!(p.wind_at(99.0, -3.0), [4.0, 0.0]);
    }

    #[test]
    fn vertical_wind_is_its_cells_and_zero_without_one() {
        let (g, v, t) = parts();
        let wind = vec![[0.0, 0.0]; 6];
        let blocked = vec![false; 6];
        let p = Problem::new(g, v, Rewards::default(), &t, &wind, (0, 0), &blocked).unwrap();
        assert_eq!(p.vertical_wind_at(15.0, 15.0), 0.0);
        let w: Vec<f64> = (0..6).map(|i| -0.1 * i as f64).collect();
        let pw = p.with_vertical_wind(&w).unwrap();
        assert_eq!(pw.vertical_wind_at(15.0, 15.0), w[3]);
        assert_eq!(pw.vertical_wind_at(-50.0, 15.0), w[1]);
        assert_eq!(
            p.with_vertical_wind(&w[..5]).err(),
            Some(ProblemError::VerticalLength {
                expected: 6,
                found: 5
            })
        );
        let mut bad = w.clone();
        bad[5] = f64::INFINITY;
        assert_eq!(
            p.with_vertical_wind(&bad).err(),
            Some(ProblemError::NonFiniteVertical { ix: 2, iy: 1 })
        );
    }
}
