//! PURE: the order in which one Gauss-Seidel sweep visits the x-y cells of a block, and which
//! colour of blocks goes first ([`super::gauss_seidel`]).
//!
//! Inside a block any order is a valid Gauss-Seidel sweep (the block is one thread's alone),
//! so the order only decides how far new values travel in one sweep: a state backed up after
//! its successors sees their new values. [`SweepOrder::Alternating`] (the default) goes
//! forward on even sweeps and backward on odd ones, so values travel down-index one sweep and
//! up-index the next. [`SweepOrder::FromGoal`] goes outward from the goal's cell on both axes
//! every sweep: the successors of a state on its way to the goal are mostly nearer the goal,
//! so values flow out of the goal in all four quadrants in one sweep.

use super::settings::SweepOrder;

/// How one sweep visits the cells along both x-y axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Visit {
    /// Index order.
    Forward,
    /// Reverse index order.
    Backward,
    /// Outward from the x-y cell `(x, y)` (the goal's), alternately on its two sides, then on
    /// the longer side alone.
    Outward { x: usize, y: usize },
}

impl Visit {
    /// The visit of sweep `sweep` (counted from 0) in `order`, for a grid whose goal is the
    /// x-y cell `goal` (`None`: no goal cell, so from-goal goes forward).
    pub(super) fn of(order: SweepOrder, sweep: u32, goal: Option<(usize, usize)>) -> Visit {
        match (order, goal) {
            (SweepOrder::FromGoal, Some((x, y))) => Visit::Outward { x, y },
            _ if sweep % 2 == 1 => Visit::Backward,
            _ => Visit::Forward,
        }
    }

    /// The colours (block index mod 2) in a sweep's order, for blocks of `rows_per_block`
    /// rows: even first going forward, odd first going back, and from the goal the goal's
    /// block's colour first.
    pub(super) fn phases(self, rows_per_block: usize) -> [usize; 2] {
        let first = match self {
            Visit::Forward => 0,
            Visit::Backward => 1,
            Visit::Outward { x, .. } => (x / rows_per_block.max(1)) % 2,
        };
        [first, 1 - first]
    }

    /// The `k`-th x row to visit of the `n` rows `lo..lo + n` of a block, as an offset from
    /// `lo`.
    #[inline]
    pub(super) fn row(self, k: usize, lo: usize, n: usize) -> usize {
        match self {
            Visit::Outward { x, .. } => outward(k, x.saturating_sub(lo).min(n - 1), n),
            _ => self.along(k, n),
        }
    }

    /// The `k`-th y cell to visit of a row of `n`.
    #[inline]
    pub(super) fn column(self, k: usize, n: usize) -> usize {
        match self {
            Visit::Outward { y, .. } => outward(k, y.min(n - 1), n),
            _ => self.along(k, n),
        }
    }

    #[inline(always)]
    fn along(self, k: usize, n: usize) -> usize {
        match self {
            Visit::Backward => n - 1 - k,
            _ => k,
        }
    }
}

/// The `k`-th of `0..n` outward from `c` (`c < n`): `c`, `c + 1`, `c - 1`, `c + 2`, `c - 2`,
/// ... while both sides last, then the rest of the longer side, moving away.
#[inline]
fn outward(k: usize, c: usize, n: usize) -> usize {
    let (left, right) = (c, n - 1 - c);
    let both = left.min(right);
    if k <= 2 * both {
        let j = k.div_ceil(2);
        if k % 2 == 1 {
            c + j
        } else {
            c - j
        }
    } else if right > left {
        c + (k - both)
    } else {
        c - (k - both)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(n: usize, f: impl Fn(usize) -> usize) -> Vec<usize> {
        (0..n).map(f).collect()
    }

    #[test]
    fn outward_visits_every_index_once_moving_away_from_the_centre() {
        assert_eq!(all(6, |k| outward(k, 2, 6)), [2, 3, 1, 4, 0, 5]);
        assert_eq!(all(6, |k| outward(k, 4, 6)), [4, 5, 3, 2, 1, 0]);
        assert_eq!(all(4, |k| outward(k, 0, 4)), [0, 1, 2, 3]);
        assert_eq!(all(4, |k| outward(k, 3, 4)), [3, 2, 1, 0]);
        assert_eq!(all(1, |k| outward(k, 0, 1)), [0]);
        for n in 1..12 {
            for c in 0..n {
                let mut seen = all(n, |k| outward(k, c, n));
                // Never nearer the centre than the visit before.
                let dist: Vec<usize> = seen.iter().map(|&i| i.abs_diff(c)).collect();
                assert!(dist.windows(2).all(|w| w[0] <= w[1]), "{n} {c}: {seen:?}");
                seen.sort_unstable();
                assert_eq!(seen, all(n, |i| i), "{n} {c}");
            }
        }
    }

    #[test]
    fn alternating_is_forward_then_backward_and_from_goal_starts_at_the_goal() {
        let goal = Some((5, 1));
        assert_eq!(Visit::of(SweepOrder::Alternating, 0, goal), Visit::Forward);
        assert_eq!(Visit::of(SweepOrder::Alternating, 1, goal), Visit::Backward);
        assert_eq!(Visit::of(SweepOrder::FromGoal, 0, None), Visit::Forward);
        let v = Visit::of(SweepOrder::FromGoal, 7, goal);
        assert_eq!(v, Visit::Outward { x: 5, y: 1 });
        assert_eq!(all(3, |k| Visit::Backward.column(k, 3)), [2, 1, 0]);
        assert_eq!(all(4, |k| v.column(k, 4)), [1, 2, 0, 3]);
        // Rows 4..8 hold the goal's row 5; rows 0..4 lie below it, rows 8..12 above.
        assert_eq!(all(4, |k| v.row(k, 4, 4)), [1, 2, 0, 3]);
        assert_eq!(all(4, |k| v.row(k, 0, 4)), [3, 2, 1, 0]);
        assert_eq!(all(4, |k| v.row(k, 8, 4)), [0, 1, 2, 3]);
        // Blocks of 4 rows: the goal's row 5 is in block 1, so odd blocks go first.
        assert_eq!(v.phases(4), [1, 0]);
        assert_eq!(v.phases(3), [1, 0]);
        assert_eq!(v.phases(6), [0, 1]);
        assert_eq!(Visit::Forward.phases(4), [0, 1]);
        assert_eq!(Visit::Backward.phases(4), [1, 0]);
    }
}
