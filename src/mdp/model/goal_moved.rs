//! PURE: the model of a problem that differs from an already built one only in its goal
//! cell, made from that one's moves (the replan worker's case: a new destination over the
//! same grid, vehicle, terrain, wind and obstacles).
//!
//! The goal enters the model only through the kind of two x-y cells (the old goal becomes
//! free, the new one absorbing), and a cell's moves read the kinds of the cells they land in
//! only for their expected rewards (goal, obstacle, steepness). The x-y shapes of a free
//! cell do not read kinds at all. So the moves of every cell are those of the previous model
//! except in the two goal cells and in the cells with a move whose 2 × 2 target cells include
//! one of them: those are computed again ([`super::cell_moves`]), the rest copied. A copied
//! cell's moves are bitwise what a fresh build computes, so the sweeps, the values and the
//! policy are bitwise a fresh build's (tested against one for goals all over the grid).
//!
//! Whether only the goal differs is decided on the tables (cheap to make: per-cell climb
//! angles and limits, yaw moves, shared walks), compared bit for bit: any other difference,
//! even a `-0.0` for a `0.0`, and the model is built from scratch instead.

use super::{
    cell_moves, move_reach, CellKind, CellMoves, ConstantWalk, Model, Tables, YawMass, YawMove,
};
use crate::mdp::move_table::hash_block;
use crate::mdp::problem::Problem;
use std::fmt::Debug;
use std::time::Instant;

/// How [`Model::build_reusing`] made its model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rebuilt {
    /// Only the goal differed: the moves of `cells` x-y cells (of the grid's `of`) were
    /// computed again, the rest copied from the previous model.
    GoalMoved { cells: usize, of: usize },
    /// Something else differed: built from scratch.
    Fresh,
}

impl Model {
    /// The model of `p`, bitwise [`Model::build`]'s, made from `previous`'s moves when `p`
    /// differs from the problem of `previous` only in its goal cell (see the module
    /// documentation), else built from scratch. Uses all cores (on rayon's pool).
    pub fn build_reusing(p: &Problem, previous: &Model) -> (Model, Rebuilt) {
        crate::mdp::team::on_pool(|| {
            let t0 = Instant::now();
            let tables = Tables::new(p);
            let Some(goals) = previous.tables.goals_if_only_they_differ(&tables) else {
                let model = Model::from_tables(tables, t0, cell_moves);
                return (model, Rebuilt::Fresh);
            };
            let dirty = previous.cells_landing_in(goals);
            let cells = dirty.iter().filter(|&&d| d).count();
            let of = dirty.len();
            let model = Model::from_tables(tables, t0, |t, xy| {
                if dirty[xy] {
                    cell_moves(t, xy)
                } else {
                    previous.copied_cell(xy)
                }
            });
            (model, Rebuilt::GoalMoved { cells, of })
        })
    }

    /// Per x-y cell: whether it is one of `goals` or has a move whose 2 × 2 target cells
    /// (lower target and the next cell on each axis, whatever their weights) include one.
    fn cells_landing_in(&self, goals: [usize; 2]) -> Vec<bool> {
        let l = self.layout;
        let ny = l.ny as i64;
        let goal_cells = goals.map(|xy| ((xy as i64) / ny, (xy as i64) % ny));
        let hits = |(bx, by): (i64, i64)| {
            goal_cells
                .iter()
                .any(|&(gx, gy)| (bx..=bx + 1).contains(&gx) && (by..=by + 1).contains(&gy))
        };
        (0..l.nx * l.ny)
            .map(|xy| {
                let own = l.cell_start((xy / l.ny) as i64, (xy % l.ny) as i64) as i64;
                goals.contains(&xy)
                    || self.moves.cell(xy).0.iter().any(|m| {
                        let base = (own + i64::from(m.rel)) as usize;
                        hits(l.cell_of_start(base))
                    })
            })
            .collect()
    }

    /// [`CellMoves`] of x-y cell `xy` as this model holds them.
    fn copied_cell(&self, xy: usize) -> CellMoves {
        let l = self.layout;
        let ix = xy / l.ny;
        let own = l.cell_start(ix as i64, (xy % l.ny) as i64) as i64;
        let (shapes, rewards) = self.moves.cell(xy);
        let reach = shapes
            .iter()
            .map(|m| {
                let (bx, _) = l.cell_of_start((own + i64::from(m.rel)) as usize);
                move_reach(ix, bx, m.fx, l.nx as i64)
            })
            .max()
            .unwrap_or(0);
        let hashes = [hash_block(shapes), hash_block(rewards)];
        (shapes.to_vec(), rewards.to_vec(), hashes, reach)
    }
}

impl Tables {
    /// `Some([old goal, new goal])` (x-y indices) when `new` is these tables with only the
    /// goal cell moved (everything else bitwise equal), else `None`.
    fn goals_if_only_they_differ(&self, new: &Tables) -> Option<[usize; 2]> {
        let goal = |t: &Tables| t.kind.iter().position(|&k| k == CellKind::Goal);
        let goals = [goal(self)?, goal(new)?];
        let kinds_agree = self.kind.len() == new.kind.len()
            && self
                .kind
                .iter()
                .zip(&new.kind)
                .enumerate()
                .all(|(xy, (a, b))| {
                    a == b
                        || (goals.contains(&xy)
                            && a != &CellKind::Obstacle
                            && b != &CellKind::Obstacle)
                });
        let states_per_cell = self.grid.psi.n * self.grid.rate.n;
        let climb_agrees = self.climb.len() == new.climb.len()
            && self
                .climb
                .iter()
                .zip(&new.climb)
                .enumerate()
                .all(|(s, (a, b))| {
                    goals.contains(&(s / states_per_cell)) || a.bit_words().eq(b.bit_words())
                });
        let same = kinds_agree
            && climb_agrees
            && same_debug(&self.grid, &new.grid)
            && same_debug(&self.vehicle, &new.vehicle)
            && same_debug(&self.rewards, &new.rewards)
            && same_debug(&self.steps, &new.steps)
            && same_debug(&(self.ix, self.iy), &(new.ix, new.iy))
            && self.layout == new.layout
            && same_bits(&self.wind, &new.wind)
            && self.steady == new.steady
            && self.walk_of == new.walk_of
            && self.walks.len() == new.walks.len()
            && self
                .walks
                .iter()
                .zip(&new.walks)
                .all(|(a, b)| same_bits(a, b))
            && self.other_winds == new.other_winds
            && same_bits(&self.same_wind, &new.same_wind)
            && same_bits(&self.theta, &new.theta)
            && same_bits(&self.max_change, &new.max_change)
            && same_bits(&self.yaw, &new.yaw)
            && same_bits(&self.yaw_mass, &new.yaw_mass)
            && same_bits(&self.air, &new.air);
        same.then_some(goals)
    }
}

/// Debug text is exact for floats (the shortest text that reads back to the same bits, `-0.0`
/// included): equal text, equal bits. For the few small values only (formatting a float takes
/// hundreds of nanoseconds: the per-lane tables use [`Bits`]).
fn same_debug<T: Debug>(a: &T, b: &T) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

/// Every field of a value as 64-bit words (floats by their bits), to compare tables bit for
/// bit.
trait Bits {
    fn bit_words(&self) -> impl Iterator<Item = u64> + '_;
}

/// `None` as a word no index has, else the index.
fn index_word(i: Option<usize>) -> u64 {
    i.map_or(u64::MAX, |i| i as u64)
}

impl Bits for ConstantWalk {
    fn bit_words(&self) -> impl Iterator<Item = u64> + '_ {
        let floats = [self.d, self.lo, self.hi, self.split.map(|s| s.f)];
        let ints = self.split.map(|s| s.k).into_iter().chain(self.cells);
        floats
            .into_iter()
            .flatten()
            .map(f64::to_bits)
            .chain(ints.map(|k| k as u64))
    }
}

impl<const N: usize> Bits for [ConstantWalk; N] {
    fn bit_words(&self) -> impl Iterator<Item = u64> + '_ {
        self.iter().flat_map(ConstantWalk::bit_words)
    }
}

impl Bits for YawMove {
    fn bit_words(&self) -> impl Iterator<Item = u64> + '_ {
        let pieces = self
            .pieces
            .iter()
            .flat_map(|&(p, r, w)| [index_word(p), r as u64, w.to_bits()]);
        self.d.iter().map(|x| x.to_bits()).chain(pieces)
    }
}

impl Bits for YawMass {
    fn bit_words(&self) -> impl Iterator<Item = u64> + '_ {
        let psi = self.psi.iter().flat_map(|&(q, m)| [q as u64, m.to_bits()]);
        psi.chain([self.out.to_bits(), self.inside.to_bits()])
    }
}

impl Bits for f64 {
    fn bit_words(&self) -> impl Iterator<Item = u64> + '_ {
        std::iter::once(self.to_bits())
    }
}

impl<const N: usize> Bits for [f64; N] {
    fn bit_words(&self) -> impl Iterator<Item = u64> + '_ {
        self.iter().map(|x| x.to_bits())
    }
}

impl Bits for Option<f64> {
    fn bit_words(&self) -> impl Iterator<Item = u64> + '_ {
        // `None` as a word no finite or infinite float has (a NaN payload), then the bits.
        std::iter::once(self.map_or(u64::MAX, f64::to_bits))
    }
}

fn same_bits<T: Bits>(a: &[T], b: &[T]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.bit_words().eq(y.bit_words()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mdp::MissionTables;

    fn paper() -> crate::mission::Mission {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mission/paper-hills.toml");
        crate::mission::load(std::path::Path::new(path)).unwrap()
    }

    /// Everything a sweep reads, bitwise (the build's timings aside).
    fn assert_same_model(a: &Model, b: &Model, what: &str) {
        assert_eq!(a.reach_rows, b.reach_rows, "{what}: reach");
        assert_eq!(a.layout, b.layout, "{what}: layout");
        assert!(same_debug(&a.stencils, &b.stencils), "{what}: stencils");
        assert!(same_debug(&a.tables, &b.tables), "{what}: tables");
        assert_eq!(a.moves.cells(), b.moves.cells(), "{what}: cells");
        for xy in 0..a.moves.cells() {
            let (sa, ra) = a.moves.cell(xy);
            let (sb, rb) = b.moves.cell(xy);
            assert!(same_debug(&(sa, ra), &(sb, rb)), "{what}: cell {xy}");
        }
    }

    #[test]
    fn a_moved_goal_gives_the_fresh_build_bitwise_from_a_few_cells() {
        let m = paper();
        let t = MissionTables::new(&m, Some(&"terrain:0.4".parse().unwrap())).unwrap();
        let p = Problem::from_mission(&m, &t).unwrap();
        let (nx, ny) = (m.grid.x.n, m.grid.y.n);
        let mut previous = Model::build(&p);
        // Corners, edges, the old goal's neighbours, the same goal again, the middle (the
        // hills), each made from the model of the goal before it.
        let (gx, gy) = p.goal_xy;
        let goals = [
            (gx + 1, gy),
            (gx, gy),
            (0, 0),
            (nx - 1, ny - 1),
            (0, ny - 1),
            (nx - 1, 0),
            (nx / 2, ny / 2),
            (nx / 2 + 1, ny / 2),
            (3, ny - 2),
            (nx - 2, 7),
        ];
        for goal_xy in goals {
            let moved = Problem { goal_xy, ..p };
            let (reused, how) = Model::build_reusing(&moved, &previous);
            let fresh = Model::build(&moved);
            assert_same_model(&reused, &fresh, &format!("goal {goal_xy:?}"));
            let Rebuilt::GoalMoved { cells, of } = how else {
                panic!("goal {goal_xy:?}: built from scratch");
            };
            assert!(
                cells >= 1 && cells < of / 4,
                "goal {goal_xy:?}: {cells} of {of}"
            );
            previous = reused;
        }
    }

    #[test]
    fn any_other_change_builds_from_scratch() {
        let m = paper();
        let t = MissionTables::new(&m, Some(&"terrain:0.4".parse().unwrap())).unwrap();
        let p = Problem::from_mission(&m, &t).unwrap();
        let previous = Model::build(&p);
        let mut wind = t.wind.clone();
        wind[5][0] += 0.01;
        let mut blocked = p.blocked_xy.to_vec();
        blocked[7] = true;
        let mut rewards = p.rewards;
        rewards.steep = -0.5;
        let changed = [
            ("wind", Problem { wind: &wind, ..p }),
            (
                "obstacles",
                Problem {
                    blocked_xy: &blocked,
                    ..p
                },
            ),
            ("rewards", Problem { rewards, ..p }),
        ];
        for (what, q) in changed {
            let (model, how) = Model::build_reusing(&q, &previous);
            assert_eq!(how, Rebuilt::Fresh, "{what}");
            assert_same_model(&model, &Model::build(&q), what);
        }
    }
}
