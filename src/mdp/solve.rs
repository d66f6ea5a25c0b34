//! Value iteration (spec "Value iteration"), as an init / step / terminate solver (the shape
//! of argmin's `Solver`): `V(s) = max_a Σ_s' P(s'|s,a) [R(s,a,s') + γ V(s')]` from `V = 0`,
//! until `max_s |V_new - V_old| < ε`. `V = 0` at absorbing outcomes; goal and obstacle states
//! have value 0 and action 0.
//!
//! With the model's folded rewards a backup is `r(s,a) + γ Σ P V`. Two schemes, both parallel
//! with rayon and both deterministic (the result does not depend on the number of threads):
//! - [`Scheme::Jacobi`]: plain value iteration; every backup reads the previous sweep's values,
//!   16 multiply-adds ([`backup`]).
//! - [`Scheme::GaussSeidel`]: in place, and separable. The ψ-ψ̇ part of a move is the same for
//!   every x-y cell, so per action the model keeps `U_a(c, k) = Σ_j w_j V(c, o_j(k))` (the
//!   ψ-ψ̇ mixing of x-y cell `c`), refreshed as soon as a cell's values change; a backup is then
//!   4 multiply-adds over the 2 × 2 x-y pieces ([`backup_separable`]). The x rows are cut into
//!   blocks taller than the longest move ([`Model::reach_rows`]); even blocks update in
//!   parallel, then odd ones, so a block only reads itself (in place) and blocks of the other
//!   colour, which are not being written (even with a zero weight: no access races, and `U_a`
//!   is plain `f64`). The sweep direction alternates (forward, backward)
//!   so values flow both ways. Same fixed point, fewer sweeps (tested against Jacobi).
//!
//! Ties: Q values within 1e-12 of the best are ties, preferring 0, then -1, then +1.

use super::displacement::ACTIONS;
use super::model::{CellKind, Model, XyMove, YawMove};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// Q values this close to the best are ties (spec).
pub const TIE_TOLERANCE: f64 = 1e-12;

/// The update scheme of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scheme {
    Jacobi,
    /// Separable, red-black block Gauss-Seidel with at most `blocks` blocks of x rows (fewer
    /// when the moves are long: a block is at least [`Model::reach_rows`] tall).
    GaussSeidel {
        blocks: u32,
    },
}

impl Default for Scheme {
    /// Gauss-Seidel in up to 4 blocks: two per phase keep two cores busy; more blocks mean
    /// more sweeps (values cross one block boundary per phase).
    fn default() -> Self {
        Scheme::GaussSeidel { blocks: 4 }
    }
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    /// Stop when `max |ΔV| < epsilon` over a sweep.
    pub epsilon: f64,
    /// Give up after this many sweeps.
    pub max_sweeps: u32,
    pub scheme: Scheme,
}

impl SolverSettings {
    /// The default scheme with the mission's ε and a generous sweep limit.
    pub fn new(epsilon: f64) -> Self {
        SolverSettings {
            epsilon,
            max_sweeps: 100_000,
            scheme: Scheme::default(),
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    Converged,
    MaxSweeps,
}

/// The result of value iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// `V(s)` in state-index order.
    pub values: Vec<f64>,
    /// The chosen action (-1, 0, +1) in state-index order.
    pub actions: Vec<i8>,
    pub sweeps: u32,
    /// `max |ΔV|` of the last sweep.
    pub residual: f64,
    pub termination: Termination,
    /// Time spent in sweeps.
    pub sweep_time: Duration,
}

/// Value iteration over a built [`Model`].
pub struct ValueIteration<'m> {
    model: &'m Model,
    settings: SolverSettings,
    /// Padded values, updated by the sweeps.
    v: Vec<f64>,
    /// Jacobi: the previous sweep's padded values (after a sweep, the latest). Empty for
    /// Gauss-Seidel.
    prev: Vec<f64>,
    /// Gauss-Seidel: `U_a` per action, padded like `v`; empty for Jacobi. Blocks of one
    /// colour write their own rows of it in parallel through [`SharedRows`]; no block reads a
    /// row that another block writes in the same phase (see `sweep_gauss_seidel`).
    u: [Vec<f64>; 3],
    actions: Vec<i8>,
    sweeps: u32,
    residual: f64,
    sweep_time: Duration,
}

/// `Σ P (R + γ V)` of one (state, action) with folded rewards: the x-y pieces from `m`, the
/// ψ-ψ̇ pieces from `y`; `lo_row` and `hi_row` are the padded value rows of x cells `bx` and
/// `bx + 1`, `block` the states per x-y cell.
#[inline(always)]
pub fn backup(
    m: &XyMove,
    y: &YawMove,
    gamma: f64,
    block: usize,
    lo_row: &[f64],
    hi_row: &[f64],
) -> f64 {
    let col = (m.by as i64 + 1) as usize * block;
    let o = y.offsets.map(|o| o as usize);
    let w = &y.weights;
    let inner = |r: &[f64]| {
        let r = &r[col..col + 2 * block];
        let a = w[0] * r[o[0]] + w[1] * r[o[1]] + w[2] * r[o[2]] + w[3] * r[o[3]];
        let b = w[0] * r[o[0] + block]
            + w[1] * r[o[1] + block]
            + w[2] * r[o[2] + block]
            + w[3] * r[o[3] + block];
        (a, b)
    };
    let (fx, fy) = (f64::from(m.fx), f64::from(m.fy));
    let (l0, l1) = inner(lo_row);
    let (h0, h1) = inner(hi_row);
    let e = (1.0 - fx) * ((1.0 - fy) * l0 + fy * l1) + fx * ((1.0 - fy) * h0 + fy * h1);
    f64::from(m.reward) + gamma * e
}

/// [`backup`] from the ψ-ψ̇ mixings `U_a`: `rows` are the padded `U_a` rows of x cells `bx`
/// and `bx + 1` (`2 * prow` values), `k` is the state's index inside its x-y cell.
#[inline(always)]
pub fn backup_separable(
    m: &XyMove,
    k: usize,
    gamma: f64,
    block: usize,
    rows: &[f64],
    prow: usize,
) -> f64 {
    let i = (m.by as i64 + 1) as usize * block + k;
    let get = |j: usize| rows[j];
    let (fx, fy) = (f64::from(m.fx), f64::from(m.fy));
    let e = (1.0 - fx) * ((1.0 - fy) * get(i) + fy * get(i + block))
        + fx * ((1.0 - fy) * get(prow + i) + fy * get(prow + i + block));
    f64::from(m.reward) + gamma * e
}

/// [`backup_separable`] without bounds checks, reading `U_a` (`u`, the whole padded array)
/// directly: the inner loop of the Gauss-Seidel sweep.
///
/// # Safety
/// `m.bx` must be in `-1..=nx - 1` and `m.by` in `-1..=ny - 1`, `k < block`, `prow` the
/// padded row length `(ny + 2) block` and `u` the padded array of `(nx + 2) prow` values.
/// Then the largest index read, `(bx + 2) prow + (by + 2) block + k - prow`, is below
/// `(nx + 2) prow`. [`ValueIteration::init`] checks these bounds for every move of the model.
#[inline(always)]
unsafe fn backup_unchecked(
    m: &XyMove,
    k: usize,
    gamma: f64,
    block: usize,
    prow: usize,
    u: SharedRows,
) -> f64 {
    let i = (m.bx as i64 + 1) as usize * prow + (m.by as i64 + 1) as usize * block + k;
    debug_assert!(i + prow + block < u.len);
    // SAFETY: in bounds by the contract above; no other block writes these rows now.
    let get = |j: usize| unsafe { u.get(j) };
    let (fx, fy) = (f64::from(m.fx), f64::from(m.fy));
    let e = (1.0 - fx) * ((1.0 - fy) * get(i) + fy * get(i + block))
        + fx * ((1.0 - fy) * get(i + prow) + fy * get(i + prow + block));
    f64::from(m.reward) + gamma * e
}

/// One `U_a` array shared by the blocks of a phase: each block writes only its own rows and
/// reads only rows that no block writes in that phase, which the red-black order with blocks
/// taller than the longest move guarantees (see `ValueIteration::sweep_gauss_seidel`), so no
/// access races. Plain `f64` loads let the compiler fold them into the arithmetic.
#[derive(Clone, Copy)]
struct SharedRows {
    ptr: *mut f64,
    len: usize,
}

// SAFETY: the pointer is only dereferenced under the discipline above, while the array it
// points into is borrowed mutably by the sweep.
unsafe impl Send for SharedRows {}
unsafe impl Sync for SharedRows {}

impl SharedRows {
    fn new(v: &mut [f64]) -> Self {
        SharedRows {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }

    /// # Safety
    /// `i < len`, and no other thread writes index `i` during the phase.
    #[inline(always)]
    unsafe fn get(self, i: usize) -> f64 {
        unsafe { *self.ptr.add(i) }
    }

    /// # Safety
    /// `i < len`, and no other thread reads or writes index `i` during the phase.
    #[inline(always)]
    unsafe fn set(self, i: usize, x: f64) {
        unsafe { *self.ptr.add(i) = x }
    }
}

/// Whether every move of the model targets x cells `-1..=nx - 1` and y cells `-1..=ny - 1`
/// (the padded value array's range), the precondition of [`backup_unchecked`].
fn moves_in_bounds(model: &Model) -> bool {
    let g = model.grid();
    let (nx, ny) = (g.x.n as i64, g.y.n as i64);
    model
        .moves
        .par_iter()
        .all(|m| (-1..nx).contains(&i64::from(m.bx)) && (-1..ny).contains(&i64::from(m.by)))
}

/// Whether the yaw mixings are one block per action, each offset inside a block.
fn mixes_in_bounds(model: &Model) -> bool {
    let block = model.block_len();
    model.mixes.len() == 3 * block
        && model
            .mixes
            .iter()
            .all(|(o, _)| o.iter().all(|&o| (o as usize) < block))
}

/// `n` copies of `x`, written now (in parallel, so that each core takes the page faults of
/// its part) rather than left to the allocator's zeroed pages.
///
/// `vec![0.0; n]` asks for zeroed memory, which the OS maps lazily to its shared zero page;
/// the first sweep then reads a page (mapping the zero page) and writes it (copy-on-write,
/// whose TLB flush interrupts every core running the process): on a 2-core VM that cost the
/// paper MDP's first sweep about 3 ms. Writing up front takes one cheap fault per page.
fn written<T: Copy + Send + Sync>(n: usize, x: T) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    v.spare_capacity_mut()[..n]
        .par_chunks_mut(1 << 14)
        .for_each(|part| {
            for slot in part {
                slot.write(x);
            }
        });
    // SAFETY: the first `n` slots were all written above.
    unsafe { v.set_len(n) };
    v
}

/// The best of three Q values (in [`ACTIONS`] order) with the tie rule: its value and action.
///
/// Q values are finite (the model's inputs are checked), so plain comparisons pick the
/// maximum (`f64::max` would also guard against NaN, at four times the instructions in the
/// sweep's inner loop).
#[inline(always)]
pub fn choose(q: [f64; 3]) -> (f64, i8) {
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
    (best, ACTIONS[i])
}

impl<'m> ValueIteration<'m> {
    /// Start from `V = 0`.
    ///
    /// # Panics
    /// If the model's moves or yaw mixings point outside the padded value array (never for a
    /// model from [`Model::build`]; the Gauss-Seidel sweep relies on it to skip bounds checks).
    pub fn init(model: &'m Model, settings: SolverSettings) -> Self {
        assert!(
            model.moves.len() == 3 * model.grid().len() && moves_in_bounds(model),
            "model moves outside the grid's padded range"
        );
        assert!(mixes_in_bounds(model), "yaw mixing offsets outside a block");
        let n = model.padded_len();
        let gs = matches!(settings.scheme, Scheme::GaussSeidel { .. });
        let u = if gs {
            [written(n, 0.0), written(n, 0.0), written(n, 0.0)]
        } else {
            Default::default()
        };
        ValueIteration {
            model,
            settings,
            v: written(n, 0.0),
            prev: if gs { Vec::new() } else { written(n, 0.0) },
            u,
            actions: written(model.grid().len(), 0),
            sweeps: 0,
            residual: f64::INFINITY,
            sweep_time: Duration::ZERO,
        }
    }

    /// One sweep over all states; returns its residual `max |ΔV|`.
    pub fn step(&mut self) -> f64 {
        let t0 = Instant::now();
        let residual = match self.settings.scheme {
            Scheme::Jacobi => self.sweep_jacobi(),
            Scheme::GaussSeidel { blocks } => self.sweep_gauss_seidel(blocks),
        };
        self.sweeps += 1;
        self.residual = residual;
        self.sweep_time += t0.elapsed();
        residual
    }

    fn sweep_jacobi(&mut self) -> f64 {
        let model = self.model;
        let g = *model.grid();
        let gamma = model.tables.rewards.gamma;
        let block = model.block_len();
        let prow = model.padded_row_len();
        let ny = g.y.n;
        let rows_per_block = 1;
        let (in_place, reverse) = (false, false);
        let prev = &self.prev;
        let arow = ny * block;
        let interior = &mut self.v[prow..(g.x.n + 1) * prow];
        let residual = interior
            .par_chunks_mut(rows_per_block * prow)
            .zip(self.actions.par_chunks_mut(rows_per_block * arow))
            .enumerate()
            .map(|(b, (cur, acts))| {
                let first_row = b * rows_per_block;
                let nrows = cur.len() / prow;
                // Padded rows of this block.
                let own = first_row + 1..first_row + 1 + nrows;
                let mut res = 0.0_f64;
                for r in 0..nrows {
                    let r = if reverse { nrows - 1 - r } else { r };
                    let ix = first_row + r;
                    for j in 0..ny {
                        let iy = if reverse { ny - 1 - j } else { j };
                        if model.tables.kind[g.xy_index(ix, iy)] != CellKind::Free {
                            continue;
                        }
                        let cell0 = (ix * ny + iy) * block;
                        let out0 = (r * (ny + 2) + iy + 1) * block;
                        let old0 = out0 + (first_row + 1) * prow;
                        for k in 0..block {
                            let k = if reverse { block - 1 - k } else { k };
                            let s = cell0 + k;
                            let q: [f64; 3] = {
                                let cur_ro: &[f64] = cur;
                                let row = |pr: usize| -> &[f64] {
                                    if in_place && own.contains(&pr) {
                                        let at = (pr - own.start) * prow;
                                        &cur_ro[at..at + prow]
                                    } else {
                                        &prev[pr * prow..(pr + 1) * prow]
                                    }
                                };
                                std::array::from_fn(|ai| {
                                    let m = &model.moves[s * 3 + ai];
                                    let y = &model.tables.yaw[k * 3 + ai];
                                    let pr = (m.bx as i64 + 1) as usize;
                                    backup(m, y, gamma, block, row(pr), row(pr + 1))
                                })
                            };
                            let (v, a) = choose(q);
                            res = res.max((v - prev[old0 + k]).abs());
                            cur[out0 + k] = v;
                            acts[s - first_row * arow] = a;
                        }
                    }
                }
                res
            })
            .reduce(|| 0.0, f64::max);
        // The next sweep starts from these values.
        std::mem::swap(&mut self.v, &mut self.prev);
        residual
    }

    /// One separable red-black block Gauss-Seidel sweep (see the module documentation).
    fn sweep_gauss_seidel(&mut self, max_blocks: u32) -> f64 {
        let model = self.model;
        let g = *model.grid();
        let gamma = model.tables.rewards.gamma;
        let block = model.block_len();
        let prow = model.padded_row_len();
        let (nx, ny) = (g.x.n, g.y.n);
        let arow = ny * block;
        // Blocks taller than `reach` rows, so that a block never reads a block of its own
        // colour; one block when the grid is too short for two.
        let reach = model.reach_rows.max(1);
        let mut rpb = nx
            .div_ceil((max_blocks.max(1) as usize).min(nx))
            .max(reach + 1);
        if rpb * 2 > nx {
            rpb = nx;
        }
        let reverse = self.sweeps % 2 == 1;
        let u = self.u.each_mut().map(|u| SharedRows::new(u));
        // Actions whose every yaw move keeps the yaw rate's cell (a = 0: `D_ψ̇ = 0`) mix two
        // pieces: the other two have weight 0, and dropping them changes at most the sign of
        // a zero `U_a`, which no value sees (a backup adds `γ e` to its reward, never -0).
        let two_terms: [bool; 3] = std::array::from_fn(|ai| {
            model.mixes[ai * block..(ai + 1) * block]
                .iter()
                .all(|(_, w)| w[1] == 0.0 && w[3] == 0.0)
        });
        let mut vb: Vec<&mut [f64]> = self.v[prow..(nx + 1) * prow]
            .chunks_mut(rpb * prow)
            .collect();
        let mut ab: Vec<&mut [i8]> = self.actions.chunks_mut(rpb * arow).collect();

        let mut residual = 0.0_f64;
        let phases = if reverse { [1, 0] } else { [0, 1] };
        for phase in phases {
            let writers: Vec<(usize, &mut [f64], &mut [i8])> = vb
                .iter_mut()
                .zip(ab.iter_mut())
                .enumerate()
                .filter(|(b, _)| b % 2 == phase)
                .map(|(b, (v, a))| (b, &mut **v, &mut **a))
                .collect();
            let res = writers
                .into_par_iter()
                .map(|(b, v, acts)| {
                    let first_row = b * rpb;
                    let nrows = v.len() / prow;
                    let mut res = 0.0_f64;
                    // Q values of one cell, `[action][k]`.
                    let mut q = vec![0.0; 3 * block];
                    for r in 0..nrows {
                        let r = if reverse { nrows - 1 - r } else { r };
                        let ix = first_row + r;
                        for j in 0..ny {
                            let iy = if reverse { ny - 1 - j } else { j };
                            if model.tables.kind[g.xy_index(ix, iy)] != CellKind::Free {
                                continue;
                            }
                            let cell0 = (ix * ny + iy) * block;
                            // This cell's values inside the block, and inside the padded array.
                            let out0 = (r * (ny + 2) + iy + 1) * block;
                            let pad0 = out0 + (first_row + 1) * prow;
                            let cell_moves = &model.moves[cell0 * 3..(cell0 + block) * 3];
                            let cell_acts = &mut acts[cell0 - first_row * arow..][..block];
                            let cell_v = &mut v[out0..out0 + block];
                            // The backups of this cell read only `U_a`, which changes after
                            // them, so their order inside the cell does not matter: one
                            // action at a time (fewer live registers), then the choice.
                            for (ai, (qa, ua)) in q.chunks_exact_mut(block).zip(u).enumerate() {
                                for (k, slot) in qa.iter_mut().enumerate() {
                                    // SAFETY: `init` checked every move (`moves_in_bounds`):
                                    // the four reads are inside the padded `U_a` array.
                                    *slot = unsafe {
                                        let m = cell_moves.get_unchecked(k * 3 + ai);
                                        backup_unchecked(m, k, gamma, block, prow, ua)
                                    };
                                }
                            }
                            let (q0, rest) = q.split_at(block);
                            let (q1, q2) = rest.split_at(block);
                            for k in 0..block {
                                let (val, a) = choose([q0[k], q1[k], q2[k]]);
                                let change = (val - cell_v[k]).abs();
                                if change > res {
                                    res = change;
                                }
                                cell_v[k] = val;
                                cell_acts[k] = a;
                            }
                            // Refresh this cell's ψ-ψ̇ mixing for every action.
                            let cell: &[f64] = cell_v;
                            let actions = u.iter().zip(model.mixes.chunks_exact(block));
                            for ((ua, mixes), &two) in actions.zip(&two_terms) {
                                assert!(pad0 + block <= ua.len);
                                for (j, (o, w)) in mixes.iter().enumerate() {
                                    // SAFETY: `init` checked every offset against the block
                                    // length (`mixes_in_bounds`), and `cell` is one block;
                                    // `pad0 + j` is inside `ua` (asserted) and in this
                                    // block's own rows, which only this block accesses now.
                                    unsafe {
                                        let at = |j: usize| *cell.get_unchecked(o[j] as usize);
                                        debug_assert!(o.iter().all(|&o| (o as usize) < cell.len()));
                                        let mix = if two {
                                            w[0] * at(0) + w[2] * at(2)
                                        } else {
                                            w[0] * at(0)
                                                + w[1] * at(1)
                                                + w[2] * at(2)
                                                + w[3] * at(3)
                                        };
                                        ua.set(pad0 + j, mix);
                                    }
                                }
                            }
                        }
                    }
                    res
                })
                .reduce(|| 0.0, f64::max);
            residual = residual.max(res);
        }
        residual
    }

    /// `Some` once the residual is below ε or the sweep limit is reached.
    pub fn terminate(&self) -> Option<Termination> {
        if self.residual < self.settings.epsilon {
            Some(Termination::Converged)
        } else if self.sweeps >= self.settings.max_sweeps {
            Some(Termination::MaxSweeps)
        } else {
            None
        }
    }

    pub fn sweeps(&self) -> u32 {
        self.sweeps
    }

    pub fn residual(&self) -> f64 {
        self.residual
    }

    /// Sweep until [`ValueIteration::terminate`], calling `on_sweep(sweep, residual)` after each.
    pub fn run(mut self, mut on_sweep: impl FnMut(u32, f64)) -> Solution {
        let termination = loop {
            if let Some(t) = self.terminate() {
                break t;
            }
            let r = self.step();
            on_sweep(self.sweeps, r);
        };
        self.finish(termination)
    }

    /// The values (unpadded, state-index order) and the actions of the last sweep.
    pub fn finish(self, termination: Termination) -> Solution {
        let g = *self.model.grid();
        let block = self.model.block_len();
        // Jacobi swaps after a sweep, so `prev` holds its latest values.
        let latest = match self.settings.scheme {
            Scheme::Jacobi => &self.prev,
            Scheme::GaussSeidel { .. } => &self.v,
        };
        let mut values = Vec::with_capacity(g.len());
        for ix in 0..g.x.n {
            for iy in 0..g.y.n {
                let start = self.model.padded_index(ix as i64, iy as i64, 0, 0);
                values.extend_from_slice(&latest[start..start + block]);
            }
        }
        Solution {
            values,
            actions: self.actions,
            sweeps: self.sweeps,
            residual: self.residual,
            termination,
            sweep_time: self.sweep_time,
        }
    }
}

/// Build nothing, just solve: value iteration to convergence.
pub fn solve(model: &Model, settings: SolverSettings) -> Solution {
    ValueIteration::init(model, settings).run(|_, _| {})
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
