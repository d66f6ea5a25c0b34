//! The ψ-ψ̇ part of a transition (paper eq. 11 on the ψ and ψ̇ axes) as the sweep applies
//! it: per action and yaw-rate cell, one [`YawStencil`].
//!
//! The yaw displacement `(D_ψ, D_ψ̇)` of eqs. 9-10 depends on the yaw-rate cell and the action,
//! not on ψ. So for every ψ cell of one rate cell the moved box covers the ψ cells
//! `ipsi + shift` and `ipsi + shift + 1` with the same fractions `1 - f` and `f`, and the same
//! two (saturated) rate cells: a stencil shifted along ψ. Mass beyond a bounded ψ axis is OUT
//! (value 0); on a wrapping axis it comes round.
//!
//! [`Scratch`] holds one x-y cell's values in rows of ψ, one per rate cell (the lane order of
//! [`super::layout`]), padded along ψ: with zeros on a bounded axis, so pieces that leave it
//! read 0, and with the wrapped-round values on a wrapping one. The mixing
//! `U_a(k) = Σ_j w_j V(o_j(k))` of a whole rate row is then four shifted slices, weighed and
//! summed ([`Scratch::mix_cell`]): no per-state offsets, and vectorised by the compiler.
//!
//! The sum runs over the pieces in the order (ψ lo, ψ̇ lo), (ψ lo, ψ̇ hi), (ψ hi, ψ̇ lo),
//! (ψ hi, ψ̇ hi), left to right, skipping zero weights (which add ±0, so the sum is the same
//! up to the sign of a zero, which no value sees: a backup adds `γ e` to its reward).

use super::layout::Layout;
use super::transition::{axis_targets, split, AxisRule};
use super::values::Value;
use crate::grid::Grid;

/// The ψ-ψ̇ mixing of one (action, yaw-rate cell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YawStencil {
    /// ψ cells from a state's to its lower target (the `k` of the ψ split), normalised:
    /// into `0..nψ` on a wrapping axis; into `-(nψ + 1)..=nψ` on a bounded one (beyond that,
    /// every target is outside the axis either way).
    pub shift: i32,
    /// The target yaw-rate cells of the lower and upper ψ̇ pieces (saturated).
    pub rates: [u32; 2],
    /// The weights (ψ fraction × ψ̇ fraction) of the pieces (ψ lo, ψ̇ lo), (ψ lo, ψ̇ hi),
    /// (ψ hi, ψ̇ lo), (ψ hi, ψ̇ hi).
    pub weights: [f64; 4],
}

impl YawStencil {
    /// The stencil of yaw displacement `d = (D_ψ, D_ψ̇)` from yaw-rate cell `irate`.
    pub fn new(g: &Grid, d: [f64; 2], irate: usize) -> Self {
        let sp = split(d[0], g.psi.width());
        let tr = axis_targets(
            irate,
            g.rate.n,
            split(d[1], g.rate.width()),
            AxisRule::Saturating,
        );
        let n = g.psi.n as i64;
        let shift = if g.psi_wraps() {
            sp.k.rem_euclid(n)
        } else {
            sp.k.clamp(-(n + 1), n)
        };
        let wp = [1.0 - sp.f, sp.f];
        let rate = |j: usize| tr[j].0.expect("the rate axis saturates") as u32;
        YawStencil {
            shift: shift as i32,
            rates: [rate(0), rate(1)],
            weights: std::array::from_fn(|j| wp[j / 2] * tr[j % 2].1),
        }
    }

    /// The ψ padding this stencil reads on each side of a row.
    fn reach(&self) -> usize {
        (i64::from(self.shift) + 1).max(-i64::from(self.shift)) as usize
    }
}

/// One x-y cell's values, padded along ψ, and the stencils that mix them.
#[derive(Debug, Clone)]
pub struct Scratch {
    npsi: usize,
    wraps: bool,
    /// Padding on each side of a row.
    pad: usize,
    /// `nrate` rows of `pad + npsi + pad` values.
    rows: Vec<f64>,
}

impl Scratch {
    /// A scratch for the stencils of a grid, zero-padded (or wrapped when `wraps`).
    ///
    /// # Panics
    /// If a stencil's rate cells are outside the grid or its shift outside the normalised
    /// range (never for stencils from [`YawStencil::new`]).
    pub fn new(layout: &Layout, wraps: bool, stencils: &[YawStencil]) -> Self {
        let n = layout.npsi as i64;
        let range = if wraps { 0..=n - 1 } else { -(n + 1)..=n };
        assert!(
            stencils.iter().all(|s| range.contains(&i64::from(s.shift))
                && s.rates.iter().all(|&r| (r as usize) < layout.nrate)),
            "yaw stencil outside the ψ-ψ̇ block"
        );
        let pad = stencils.iter().map(YawStencil::reach).max().unwrap_or(1);
        Scratch {
            npsi: layout.npsi,
            wraps,
            pad,
            rows: vec![0.0; layout.nrate * (layout.npsi + 2 * pad)],
        }
    }

    fn width(&self) -> usize {
        self.npsi + 2 * self.pad
    }

    /// Take the values `v` of one x-y cell (lane order).
    /// Stored values are widened to `f64` here ([`Value`]).
    #[inline]
    pub fn load<T: Value>(&mut self, v: &[T]) {
        let (npsi, pad, w) = (self.npsi, self.pad, self.width());
        for (row, src) in self.rows.chunks_exact_mut(w).zip(v.chunks_exact(npsi)) {
            T::widen_into(src, &mut row[pad..pad + npsi]);
            if self.wraps {
                for (i, slot) in row[..pad].iter_mut().enumerate() {
                    *slot = src[(i as i64 - pad as i64).rem_euclid(npsi as i64) as usize].to_f64();
                }
                for (i, slot) in row[pad + npsi..].iter_mut().enumerate() {
                    *slot = src[i % npsi].to_f64();
                }
            }
        }
    }

    /// `U_a` of the loaded cell for one action: `out` (one block, lane order) from that
    /// action's stencils (one per rate cell), computed in `f64` and rounded once to `T`.
    ///
    /// Never inlined: as a generic it is instantiated in, and was inlined into, the sweep's
    /// block loop, which then took 6 % more instructions (callgrind, docs/performance.md) than
    /// with the call, the shape the sweep had before values could be `f32`.
    #[inline(never)]
    pub fn mix_cell<T: Value>(&self, stencils: &[YawStencil], out: &mut [T]) {
        let (npsi, pad, w) = (self.npsi, self.pad, self.width());
        for (st, out) in stencils.iter().zip(out.chunks_exact_mut(npsi)) {
            let at = |j: usize| {
                let row = st.rates[j % 2] as usize * w;
                let start = (row + pad) as i64 + i64::from(st.shift) + (j / 2) as i64;
                &self.rows[start as usize..start as usize + npsi]
            };
            let mut terms = [(0.0, &self.rows[..npsi]); 4];
            let mut n = 0;
            for j in 0..4 {
                if st.weights[j] != 0.0 {
                    terms[n] = (st.weights[j], at(j));
                    n += 1;
                }
            }
            mix_row(&terms[..n], out);
        }
    }
}

/// `out[i] = Σ_j w_j src_j[i]`, summed left to right; one loop per number of terms so each
/// vectorises.
#[inline(always)]
fn mix_row<T: Value>(terms: &[(f64, &[f64])], out: &mut [T]) {
    match *terms {
        [(w0, a)] => {
            for (o, a) in out.iter_mut().zip(a) {
                *o = T::from_f64(w0 * a);
            }
        }
        [(w0, a), (w1, b)] => {
            for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
                *o = T::from_f64(w0 * a + w1 * b);
            }
        }
        [(w0, a), (w1, b), (w2, c)] => {
            for (((o, a), b), c) in out.iter_mut().zip(a).zip(b).zip(c) {
                *o = T::from_f64(w0 * a + w1 * b + w2 * c);
            }
        }
        [(w0, a), (w1, b), (w2, c), (w3, d)] => {
            for ((((o, a), b), c), d) in out.iter_mut().zip(a).zip(b).zip(c).zip(d) {
                *o = T::from_f64(w0 * a + w1 * b + w2 * c + w3 * d);
            }
        }
        _ => unreachable!("a stencil has one to four pieces of non-zero weight"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;
    use proptest::prelude::*;

    /// The mixing of lane `(ipsi, irate)` straight from eq. 11's per-axis targets.
    fn direct(g: &Grid, d: [f64; 2], v: &[f64], ipsi: usize, irate: usize) -> f64 {
        let l = Layout::new(g);
        let rule = if g.psi_wraps() {
            AxisRule::Wrapping
        } else {
            AxisRule::Bounded
        };
        let tp = axis_targets(ipsi, g.psi.n, split(d[0], g.psi.width()), rule);
        let tr = axis_targets(
            irate,
            g.rate.n,
            split(d[1], g.rate.width()),
            AxisRule::Saturating,
        );
        let mut sum = 0.0;
        for (p, wp) in tp {
            for (r, wr) in tr {
                if let Some(p) = p {
                    sum += wp * wr * v[l.lane(p, r.unwrap())];
                }
            }
        }
        sum
    }

    fn grid(npsi: usize, wraps: bool, nrate: usize) -> Grid {
        let hi = if wraps { 360.0 } else { 200.0 };
        Grid {
            x: Axis::new(0.0, 1.0, 1),
            y: Axis::new(0.0, 1.0, 1),
            psi: Axis::new(0.0, hi, npsi),
            rate: Axis::new(-3.0, 3.0, nrate),
        }
    }

    proptest! {
        #[test]
        fn stencil_mixing_equals_the_per_axis_targets(
            npsi in 1usize..12,
            nrate in 1usize..6,
            wraps: bool,
            dpsi in -900.0f64..900.0,
            drate in -8.0f64..8.0,
            seed in 0u64..1000,
        ) {
            let g = grid(npsi, wraps, nrate);
            let l = Layout::new(&g);
            let d = [dpsi, drate];
            let stencils: Vec<_> = (0..nrate).map(|r| YawStencil::new(&g, d, r)).collect();
            let mut scratch = Scratch::new(&l, g.psi_wraps(), &stencils);
            let v: Vec<f64> = (0..l.block())
                .map(|k| ((k as u64 * 7919 + seed * 104_729) % 1000) as f64 / 97.0 - 5.0)
                .collect();
            scratch.load(&v);
            let mut out = vec![f64::NAN; l.block()];
            scratch.mix_cell(&stencils, &mut out);
            for ipsi in 0..npsi {
                for irate in 0..nrate {
                    let want = direct(&g, d, &v, ipsi, irate);
                    let got = out[l.lane(ipsi, irate)];
                    prop_assert!((got - want).abs() <= 1e-12 * (1.0 + want.abs()),
                        "lane ({ipsi}, {irate}): stencil {got}, direct {want}");
                }
            }
        }
    }

    #[test]
    fn whole_cell_moves_copy_values_and_leave_a_bounded_axis_as_zero() {
        // 4 ψ cells of 50°, 2 rate cells of 3°/s: D_ψ = 100° (2 cells), D_ψ̇ = 0.
        let g = grid(4, false, 2);
        let l = Layout::new(&g);
        let st: Vec<_> = (0..2)
            .map(|r| YawStencil::new(&g, [100.0, 0.0], r))
            .collect();
        assert_eq!(st[0].shift, 2);
        assert_eq!(st[0].weights, [1.0, 0.0, 0.0, 0.0]);
        let mut s = Scratch::new(&l, false, &st);
        let v: Vec<f64> = (1..=8).map(f64::from).collect();
        s.load(&v);
        let mut out = vec![f64::NAN; 8];
        s.mix_cell(&st, &mut out);
        assert_eq!(out, [3.0, 4.0, 0.0, 0.0, 7.0, 8.0, 0.0, 0.0]);
        // The same move on a wrapping axis of 4 cells of 90° (D_ψ = 180°) comes round.
        let g = grid(4, true, 2);
        let st: Vec<_> = (0..2)
            .map(|r| YawStencil::new(&g, [180.0, 0.0], r))
            .collect();
        let mut s = Scratch::new(&l, true, &st);
        s.load(&v);
        s.mix_cell(&st, &mut out);
        assert_eq!(out, [3.0, 4.0, 1.0, 2.0, 7.0, 8.0, 5.0, 6.0]);
    }

    #[test]
    fn a_stencil_outside_the_block_is_refused() {
        let g = grid(4, false, 2);
        let l = Layout::new(&g);
        let mut st = YawStencil::new(&g, [0.0, 0.0], 0);
        st.rates[1] = 2;
        assert!(std::panic::catch_unwind(|| Scratch::new(&l, false, &[st])).is_err());
        let mut st = YawStencil::new(&g, [0.0, 0.0], 0);
        st.shift = 6;
        assert!(std::panic::catch_unwind(|| Scratch::new(&l, false, &[st])).is_err());
    }
}
