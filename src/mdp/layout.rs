//! Where the solver keeps a state's value: the padded, lane-ordered array that value
//! iteration sweeps (its own order, not the state index of [`crate::grid::Grid::index`]).
//!
//! - One border x-y cell on each side of the grid: mass leaving x or y lands there, whose
//!   value stays 0 as OUT's does, so a backup needs no branch.
//! - Inside an x-y cell, the `nψ · nψ̇` states are in *lane* order, yaw rate major:
//!   `lane = irate · nψ + ipsi`. The ψ part of a yaw move (eq. 9) depends on the yaw-rate cell
//!   and the action only, so for one rate cell the ψ-ψ̇ mixing of a cell is the same stencil
//!   shifted along ψ ([`super::stencil`]): contiguous in this order, which the compiler
//!   vectorises.
//!
//! The policy file, the CSV export and [`super::solve::Solution`] stay in state-index order;
//! only the sweep uses this one.

use crate::grid::Grid;

/// The solver's padded values (in this layout), `U_a` arrays and actions, lent to a sweep;
/// values stored as `T` ([`super::values`]).
pub(super) type Arrays<'a, T> = (&'a mut Vec<T>, &'a mut [Vec<T>; 3], &'a mut Vec<i8>);

/// The shape of the solver's padded value array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    pub nx: usize,
    pub ny: usize,
    pub npsi: usize,
    pub nrate: usize,
}

impl Layout {
    pub fn new(g: &Grid) -> Self {
        Layout {
            nx: g.x.n,
            ny: g.y.n,
            npsi: g.psi.n,
            nrate: g.rate.n,
        }
    }

    /// States per x-y cell, `nψ · nψ̇`.
    pub fn block(&self) -> usize {
        self.npsi * self.nrate
    }

    /// Values in one padded x row, `(ny + 2) · block`.
    pub fn row(&self) -> usize {
        (self.ny + 2) * self.block()
    }

    /// Values in the whole padded array, `(nx + 2) · row`.
    pub fn len(&self) -> usize {
        (self.nx + 2) * self.row()
    }

    /// Never true for a validated grid; present for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The lane of `(ipsi, irate)` inside an x-y cell.
    pub fn lane(&self, ipsi: usize, irate: usize) -> usize {
        irate * self.npsi + ipsi
    }

    /// `(ipsi, irate)` of a lane.
    pub fn lane_cell(&self, lane: usize) -> (usize, usize) {
        (lane % self.npsi, lane / self.npsi)
    }

    /// Index of the first value of x-y cell `(ix, iy)`; either may be -1 or `n` (border).
    pub fn cell_start(&self, ix: i64, iy: i64) -> usize {
        ((ix + 1) as usize * (self.ny + 2) + (iy + 1) as usize) * self.block()
    }

    /// Index of a state's value; `ix`, `iy` may be -1 or `n` (border).
    pub fn index(&self, ix: i64, iy: i64, ipsi: usize, irate: usize) -> usize {
        self.cell_start(ix, iy) + self.lane(ipsi, irate)
    }

    /// The padded x and y cells (`-1..=n`) whose block starts at `start`
    /// (inverse of [`Layout::cell_start`]).
    pub fn cell_of_start(&self, start: usize) -> (i64, i64) {
        let c = start / self.block();
        (
            (c / (self.ny + 2)) as i64 - 1,
            (c % (self.ny + 2)) as i64 - 1,
        )
    }

    /// Values in state-index order (unpadded) from a padded array in lane order.
    pub fn to_state_order<T: Copy>(&self, padded: &[T]) -> Vec<T> {
        self.to_state_order_as(padded, |x| x)
    }

    /// [`Layout::to_state_order`], each value passed through `f` (e.g. widened to `f64`).
    pub fn to_state_order_as<T: Copy, U>(&self, padded: &[T], f: impl Fn(T) -> U) -> Vec<U> {
        self.reorder(padded, |ix, iy| self.cell_start(ix as i64, iy as i64), f)
    }

    /// Values in state-index order from an unpadded array in lane order (x-y cells in
    /// x-y index order, `block` lanes each).
    pub fn lanes_to_state_order<T: Copy>(&self, lanes: &[T]) -> Vec<T> {
        self.reorder(lanes, |ix, iy| (ix * self.ny + iy) * self.block(), |x| x)
    }

    fn reorder<T: Copy, U>(
        &self,
        from: &[T],
        start: impl Fn(usize, usize) -> usize,
        f: impl Fn(T) -> U,
    ) -> Vec<U> {
        let mut out = Vec::with_capacity(self.nx * self.ny * self.block());
        for ix in 0..self.nx {
            for iy in 0..self.ny {
                let cell = &from[start(ix, iy)..][..self.block()];
                for ipsi in 0..self.npsi {
                    out.extend((0..self.nrate).map(|irate| f(cell[self.lane(ipsi, irate)])));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;

    fn grid() -> Grid {
        Grid {
            x: Axis::new(0.0, 3.0, 3),
            y: Axis::new(0.0, 2.0, 2),
            psi: Axis::new(0.0, 90.0, 4),
            rate: Axis::new(-1.0, 1.0, 3),
        }
    }

    #[test]
    fn lanes_are_rate_major_and_cells_padded() {
        let l = Layout::new(&grid());
        assert_eq!(l.block(), 12);
        assert_eq!(l.row(), 4 * 12);
        assert_eq!(l.len(), 5 * 4 * 12);
        assert_eq!(l.lane(3, 0), 3);
        assert_eq!(l.lane(0, 1), 4);
        assert_eq!(l.lane_cell(7), (3, 1));
        assert_eq!(l.cell_start(-1, -1), 0);
        assert_eq!(l.cell_start(0, 0), (4 + 1) * 12);
        assert_eq!(l.index(2, 1, 1, 2), (3 * 4 + 2) * 12 + 9);
        for (ix, iy) in [(-1, -1), (0, 1), (2, 2), (3, -1)] {
            assert_eq!(l.cell_of_start(l.cell_start(ix, iy)), (ix, iy));
        }
    }

    #[test]
    fn state_order_is_the_grid_index() {
        let g = grid();
        let l = Layout::new(&g);
        let mut padded = vec![usize::MAX; l.len()];
        for s in 0..g.len() {
            let [ix, iy, ipsi, irate] = g.cell(s);
            padded[l.index(ix as i64, iy as i64, ipsi, irate)] = s;
        }
        let ordered = l.to_state_order(&padded);
        assert_eq!(ordered, (0..g.len()).collect::<Vec<_>>());
        let mut lanes = vec![usize::MAX; g.len()];
        for s in 0..g.len() {
            let [ix, iy, ipsi, irate] = g.cell(s);
            lanes[(ix * g.y.n + iy) * l.block() + l.lane(ipsi, irate)] = s;
        }
        assert_eq!(l.lanes_to_state_order(&lanes), ordered);
    }
}
