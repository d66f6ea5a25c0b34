//! PURE: the kernel of a value-iteration sweep (spec "Value iteration"): the backup
//! `r(s,a) + γ Σ P V` of one state and action from the ψ-ψ̇ mixings `U_a`, and the tie rule
//! that picks the action. Both schemes ([`super::solve`], [`super::gauss_seidel`]) and the
//! onboard decision's tie rule ([`crate::pilot::decision`]) agree with these.
//!
//! Ties: Q values within [`TIE_TOLERANCE`] of the best are ties, preferring 0, then -1, then
//! +1.

use super::displacement::ACTIONS;
use super::move_table::XyShape;

/// Q values this close to the best are ties (spec).
pub const TIE_TOLERANCE: f64 = 1e-12;

/// `Σ P (R + γ V)` of one (state, action) with folded rewards, from the ψ-ψ̇ mixings `U_a`:
/// `get(j)` reads `U_a` at padded index `j`; `at` is the state's own padded index (its x-y
/// cell's start plus its lane), `block` and `row` the [`Layout`]'s cell and row lengths,
/// `reward` the expected immediate reward. The four x-y pieces are the target cells
/// `(bx, by)`, `(bx, by + 1)`, `(bx + 1, by)` and `(bx + 1, by + 1)`, the first at `at + m.rel`.
///
/// [`Layout`]: super::layout::Layout
#[inline(always)]
pub fn backup(
    m: &XyShape,
    reward: f32,
    at: usize,
    gamma: f64,
    block: usize,
    row: usize,
    get: impl Fn(usize) -> f64,
) -> f64 {
    let i = at.wrapping_add_signed(m.rel as isize);
    let (fx, fy) = (f64::from(m.fx), f64::from(m.fy));
    let e = (1.0 - fx) * ((1.0 - fy) * get(i) + fy * get(i + block))
        + fx * ((1.0 - fy) * get(i + row) + fy * get(i + row + block));
    f64::from(reward) + gamma * e
}

/// [`backup`] of `N` neighbouring lanes from padded index `at` on, element by element (the
/// same operations, so the same results) in groups that the compiler packs into SIMD
/// registers.
#[inline(always)]
pub fn backup_lanes<const N: usize>(
    m: &[XyShape; N],
    reward: &[f32; N],
    at: usize,
    gamma: f64,
    block: usize,
    row: usize,
    get: impl Fn(usize) -> f64,
) -> [f64; N] {
    let i: [usize; N] = std::array::from_fn(|k| (at + k).wrapping_add_signed(m[k].rel as isize));
    let fx: [f64; N] = std::array::from_fn(|k| f64::from(m[k].fx));
    let fy: [f64; N] = std::array::from_fn(|k| f64::from(m[k].fy));
    let r: [f64; N] = std::array::from_fn(|k| f64::from(reward[k]));
    let v00: [f64; N] = std::array::from_fn(|k| get(i[k]));
    let v01: [f64; N] = std::array::from_fn(|k| get(i[k] + block));
    let v10: [f64; N] = std::array::from_fn(|k| get(i[k] + row));
    let v11: [f64; N] = std::array::from_fn(|k| get(i[k] + row + block));
    std::array::from_fn(|k| {
        let e = (1.0 - fx[k]) * ((1.0 - fy[k]) * v00[k] + fy[k] * v01[k])
            + fx[k] * ((1.0 - fy[k]) * v10[k] + fy[k] * v11[k]);
        r[k] + gamma * e
    })
}

/// The best of three Q values (in [`ACTIONS`] order) with the tie rule: the best value and
/// the index of the first Q within [`TIE_TOLERANCE`] of it, in the order 0, -1, +1. One rule
/// for the planner's sweeps ([`choose`]) and the onboard decision
/// ([`crate::pilot::decision::best_action`]).
///
/// Q values are finite (the model's inputs are checked), so plain comparisons pick the
/// maximum (`f64::max` would also guard against NaN, at four times the instructions in the
/// sweep's inner loop).
#[inline(always)]
pub fn best(q: [f64; 3]) -> (f64, usize) {
    let mut best = q[0];
    if q[1] > best {
        best = q[1];
    }
    if q[2] > best {
        best = q[2];
    }
    let floor = best - TIE_TOLERANCE;
    let i = if q[0] >= floor {
        0
    } else if q[1] >= floor {
        1
    } else {
        2
    };
    (best, i)
}

/// [`best`] as the value and the action.
#[inline(always)]
pub fn choose(q: [f64; 3]) -> (f64, i8) {
    let (v, i) = best(q);
    (v, ACTIONS[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_prefer_hold_then_decrease_then_increase() {
        // Q in ACTIONS order: [a = 0, a = -1, a = +1].
        assert_eq!(choose([0.5, 0.7, 0.7]), (0.7, -1));
        assert_eq!(choose([0.7 - 1e-13, 0.7, 0.6]), (0.7, 0));
        assert_eq!(choose([0.1, 0.2, 0.3]), (0.3, 1));
        assert_eq!(choose([0.3, 0.3 - 1e-13, 0.3]), (0.3, 0));
        assert_eq!(choose([0.3 - 1e-11, 0.3 - 1e-13, 0.3]), (0.3, -1));
    }
}
