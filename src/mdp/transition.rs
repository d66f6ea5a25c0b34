//! Transition probabilities (paper eq. 11, spec "Transition probabilities").
//!
//! `P(s'|s,a)` is the volume of the cell box of `s` moved by `D`, intersected with the box of
//! `s'`, over the box's volume. The box is axis-aligned, so the volume factorises: per axis the
//! moved interval covers two neighbouring cells with fractions `1-f` and `f` ([`split`]), and a
//! 4-D successor's probability is the product of its four 1-D fractions (at most 16
//! successors). What happens to mass beyond an axis depends on the axis ([`AxisRule`]).

use crate::grid::{floor_i64, Cell, Grid, INDEX_EPS};

/// How a moved 1-D interval overlaps the cells: offset `k` cells with fraction `1 - f`, and
/// offset `k + 1` with fraction `f`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisSplit {
    pub k: i64,
    pub f: f64,
}

/// Split a displacement `d` along an axis of cell width `w`: `k = floor(d/w)`, `f = d/w - k`.
///
/// As for cell indices (spec "State grid"), `1e-9` cell is added before flooring and a
/// fraction below `1e-9` is zero, so a move of a whole number of cells lands in exactly one
/// cell whatever the floating-point path (no successor with probability 1e-16).
///
/// A move of more than [`MAX_SPLIT_CELLS`] cells (a period of 10⁹ s over cells of 1e-9 deg/s:
/// valid values) is that many cells with no fraction: whole cells at that distance (and
/// the float's own spacing there is more than a cell), and far enough that any target is off a
/// bounded axis, so a cell index plus `k + 1` never overflows.
pub fn split(d: f64, w: f64) -> AxisSplit {
    let u = d / w;
    let limit = MAX_SPLIT_CELLS as f64;
    if u.abs() > limit {
        return AxisSplit {
            k: if u < 0.0 {
                -MAX_SPLIT_CELLS
            } else {
                MAX_SPLIT_CELLS
            },
            f: 0.0,
        };
    }
    let k = floor_i64(u + INDEX_EPS);
    let f = u - k as f64;
    AxisSplit {
        k,
        f: if f < INDEX_EPS { 0.0 } else { f },
    }
}

/// The largest move [`split`] counts in cells, 2⁵³: beyond it a float has no fraction left.
pub const MAX_SPLIT_CELLS: i64 = 1 << 53;

/// What an axis does with mass beyond its ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisRule {
    /// x, y, and a ψ axis that does not span 360°: the mass goes to OUT.
    Bounded,
    /// ψ̇: the mass goes to the nearest edge cell (the yaw rate saturates).
    Saturating,
    /// A ψ axis spanning 360°: the mass wraps around.
    Wrapping,
}

/// The (at most two) target cells of cell `i` on an axis of `n` cells: `(Some(cell), fraction)`
/// or `(None, fraction)` for mass that leaves a bounded axis. Zero fractions are `None` with
/// weight 0 and must be skipped by the caller.
pub fn axis_targets(i: usize, n: usize, s: AxisSplit, rule: AxisRule) -> [(Option<usize>, f64); 2] {
    let place = |off: i64| -> Option<usize> {
        let j = i as i64 + off;
        let n = n as i64;
        match rule {
            AxisRule::Bounded => (0..n).contains(&j).then_some(j as usize),
            AxisRule::Saturating => Some(j.clamp(0, n - 1) as usize),
            AxisRule::Wrapping => Some(j.rem_euclid(n) as usize),
        }
    };
    [(place(s.k), 1.0 - s.f), (place(s.k + 1), s.f)]
}

/// The four axis rules of a grid (x, y, ψ, ψ̇).
pub fn axis_rules(grid: &Grid) -> [AxisRule; 4] {
    let psi = if grid.psi_wraps() {
        AxisRule::Wrapping
    } else {
        AxisRule::Bounded
    };
    [
        AxisRule::Bounded,
        AxisRule::Bounded,
        psi,
        AxisRule::Saturating,
    ]
}

/// Where a piece of the moved box lands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Landing {
    Cell(Cell),
    Out,
}

/// Every successor of cell `c` moved by `D` (paper eq. 11): distinct landings with their
/// probability (summing to 1 up to rounding), cells in state-index order, OUT last if any.
pub fn successors(grid: &Grid, c: Cell, d: [f64; 4]) -> Vec<(Landing, f64)> {
    let axes = [grid.x, grid.y, grid.psi, grid.rate];
    let rules = axis_rules(grid);
    let t: [[(Option<usize>, f64); 2]; 4] = std::array::from_fn(|i| {
        axis_targets(c[i], axes[i].n, split(d[i], axes[i].width()), rules[i])
    });
    let mut cells: Vec<(Cell, f64)> = Vec::with_capacity(16);
    let mut out = 0.0;
    for &(x, px) in &t[0] {
        for &(y, py) in &t[1] {
            for &(p, pp) in &t[2] {
                for &(r, pr) in &t[3] {
                    let w = px * py * pp * pr;
                    if w <= 0.0 {
                        continue;
                    }
                    match (x, y, p, r) {
                        (Some(x), Some(y), Some(p), Some(r)) => {
                            let cell = [x, y, p, r];
                            match cells.iter_mut().find(|(q, _)| *q == cell) {
                                Some(e) => e.1 += w,
                                None => cells.push((cell, w)),
                            }
                        }
                        _ => out += w,
                    }
                }
            }
        }
    }
    cells.sort_by_key(|(q, _)| grid.index(*q));
    let mut v: Vec<(Landing, f64)> = cells
        .into_iter()
        .map(|(q, w)| (Landing::Cell(q), w))
        .collect();
    if out > 0.0 {
        v.push((Landing::Out, out));
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;

    fn grid() -> Grid {
        Grid {
            x: Axis::new(-100.0, 100.0, 20),
            y: Axis::new(-100.0, 100.0, 20),
            psi: Axis::new(90.0, 270.0, 20),
            rate: Axis::new(-3.0, 3.0, 7),
        }
    }

    #[test]
    fn split_of_a_known_shift() {
        let s = split(-23.0, 10.0);
        assert_eq!(s.k, -3);
        assert!((s.f - 0.7).abs() < 1e-12);
        assert_eq!(split(20.0, 10.0), AxisSplit { k: 2, f: 0.0 });
        // A whole number of cells up to rounding is exactly one cell.
        assert_eq!(split(-20.000000000001, 10.0), AxisSplit { k: -2, f: 0.0 });
        assert_eq!(split(19.999999999999, 10.0), AxisSplit { k: 2, f: 0.0 });
        assert_eq!(split(0.0, 10.0), AxisSplit { k: 0, f: 0.0 });
    }

    #[test]
    fn an_immense_move_is_whole_cells_far_off_and_never_overflows() {
        for d in [1e300, -1e300, 1e17, -1e17] {
            let s = split(d, 1e-9);
            assert_eq!(s.k.abs(), MAX_SPLIT_CELLS);
            assert_eq!(s.f, 0.0);
            for rule in [AxisRule::Bounded, AxisRule::Saturating, AxisRule::Wrapping] {
                let t = axis_targets(usize::MAX >> 12, 7, s, rule);
                assert!(t[0].1 == 1.0 && t[1].1 == 0.0, "{t:?}");
            }
        }
    }

    #[test]
    fn shift_of_a_quarter_cell_in_x_and_y() {
        let g = grid();
        let v = successors(&g, [10, 10, 5, 3], [2.5, -7.5, 0.0, 0.0]);
        let expect = [
            ([10, 9, 5, 3], 0.75 * 0.75),
            ([10, 10, 5, 3], 0.75 * 0.25),
            ([11, 9, 5, 3], 0.25 * 0.75),
            ([11, 10, 5, 3], 0.25 * 0.25),
        ];
        assert_eq!(v.len(), 4);
        for ((l, p), (c, q)) in v.iter().zip(expect) {
            assert_eq!(*l, Landing::Cell(c));
            assert!((p - q).abs() < 1e-12);
        }
    }

    #[test]
    fn mass_beyond_x_is_out_and_beyond_rate_saturates() {
        let g = grid();
        // x cell 19 moved by +5 m: half stays, half leaves. ψ̇ cell 6 moved by +0.5 cell
        // saturates into cell 6.
        let w_rate = g.rate.width();
        let v = successors(&g, [19, 0, 0, 6], [5.0, 0.0, 0.0, 0.5 * w_rate]);
        assert_eq!(v.len(), 2);
        assert_eq!(v[0].0, Landing::Cell([19, 0, 0, 6]));
        assert!((v[0].1 - 0.5).abs() < 1e-12);
        assert_eq!(v[1].0, Landing::Out);
        assert!((v[1].1 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn psi_wraps_only_on_a_full_circle() {
        let mut g = grid();
        // Non-wrapping: ψ cell 19 moved by half a cell: half OUT.
        let v = successors(&g, [5, 5, 19, 3], [0.0, 0.0, 4.5, 0.0]);
        assert_eq!(v.last().unwrap().0, Landing::Out);
        g.psi = Axis::new(0.0, 360.0, 36);
        let v = successors(&g, [5, 5, 35, 3], [0.0, 0.0, 5.0, 0.0]);
        assert_eq!(v.len(), 2);
        assert_eq!(v[0].0, Landing::Cell([5, 5, 0, 3]));
        assert_eq!(v[1].0, Landing::Cell([5, 5, 35, 3]));
        assert!((v[0].1 - 0.5).abs() < 1e-12);
    }
}
