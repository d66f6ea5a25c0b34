//! Value iteration (spec "Value iteration"), as an init / step / terminate solver (the shape
//! of argmin's `Solver`): `V(s) = max_a Σ_s' P(s'|s,a) [R(s,a,s') + γ V(s')]` from `V = 0`,
//! until `max_s |V_new - V_old| < ε`. `V = 0` at absorbing outcomes; goal and obstacle states
//! have value 0 and action 0.
//!
//! With the model's folded rewards a backup is `r(s,a) + γ Σ P V`, 16 multiply-adds
//! ([`backup`]). Two schemes, both parallel over x rows with rayon and both deterministic
//! (the result does not depend on the number of threads):
//! - [`Scheme::Jacobi`]: plain value iteration, every backup reads the previous sweep;
//! - [`Scheme::GaussSeidel`]: the x rows are cut into a fixed number of blocks; inside a block
//!   backups read values already updated in this sweep (in place), across blocks the previous
//!   sweep's; the sweep direction alternates (forward, backward) so that values flow both
//!   ways. Same fixed point, fewer sweeps (tested against Jacobi).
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
    /// Gauss-Seidel inside each of `blocks` blocks of x rows.
    GaussSeidel { blocks: u32 },
}

impl Default for Scheme {
    /// Gauss-Seidel in 4 blocks: enough parallel work for a few cores, few sweeps.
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
    /// Padded values at the start of the sweep.
    prev: Vec<f64>,
    actions: Vec<i8>,
    sweeps: u32,
    residual: f64,
    sweep_time: Duration,
}

/// `Σ P (R + γ V)` of one (state, action) with folded rewards: the x-y pieces from `m`, the
/// ψ-ψ̇ pieces from `y`; `lo_row` and `hi_row` are the padded value rows of x cells `bx` and
/// `bx + 1`, `block` the states per x-y cell.
#[inline(always)]
pub fn backup(m: &XyMove, y: &YawMove, gamma: f64, block: usize, lo_row: &[f64], hi_row: &[f64]) -> f64 {
    let col = (m.by as i64 + 1) as usize * block;
    let o = y.offsets.map(|o| o as usize);
    let w = &y.weights;
    let inner = |r: &[f64]| {
        let r = &r[col..col + 2 * block];
        let a = w[0] * r[o[0]] + w[1] * r[o[1]] + w[2] * r[o[2]] + w[3] * r[o[3]];
        let b = w[0] * r[o[0] + block] + w[1] * r[o[1] + block] + w[2] * r[o[2] + block] + w[3] * r[o[3] + block];
        (a, b)
    };
    let (fx, fy) = (f64::from(m.fx), f64::from(m.fy));
    let (l0, l1) = inner(lo_row);
    let (h0, h1) = inner(hi_row);
    let e = (1.0 - fx) * ((1.0 - fy) * l0 + fy * l1) + fx * ((1.0 - fy) * h0 + fy * h1);
    f64::from(m.reward) + gamma * e
}

/// The best of three Q values (in [`ACTIONS`] order) with the tie rule: its value and action.
pub fn choose(q: [f64; 3]) -> (f64, i8) {
    let best = q[0].max(q[1]).max(q[2]);
    let i = q.iter().position(|&v| v >= best - TIE_TOLERANCE).unwrap_or(0);
    (best, ACTIONS[i])
}

impl<'m> ValueIteration<'m> {
    /// Start from `V = 0`.
    pub fn init(model: &'m Model, settings: SolverSettings) -> Self {
        let n = model.padded_len();
        ValueIteration {
            model,
            settings,
            v: vec![0.0; n],
            prev: vec![0.0; n],
            actions: vec![0; model.grid().len()],
            sweeps: 0,
            residual: f64::INFINITY,
            sweep_time: Duration::ZERO,
        }
    }

    /// One sweep over all states; returns its residual `max |ΔV|`.
    pub fn step(&mut self) -> f64 {
        let t0 = Instant::now();
        let model = self.model;
        let g = *model.grid();
        let gamma = model.tables.rewards.gamma;
        let block = model.block_len();
        let prow = model.padded_row_len();
        let ny = g.y.n;
        let (blocks, in_place) = match self.settings.scheme {
            Scheme::Jacobi => (g.x.n, false),
            Scheme::GaussSeidel { blocks } => ((blocks.max(1) as usize).min(g.x.n), true),
        };
        let rows_per_block = g.x.n.div_ceil(blocks);
        let reverse = in_place && self.sweeps % 2 == 1;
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
        if in_place {
            self.prev.copy_from_slice(&self.v);
        } else {
            std::mem::swap(&mut self.v, &mut self.prev);
        }
        self.sweeps += 1;
        self.residual = residual;
        self.sweep_time += t0.elapsed();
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
        // After a sweep `prev` holds the latest values (swapped or copied).
        let mut values = Vec::with_capacity(g.len());
        for ix in 0..g.x.n {
            for iy in 0..g.y.n {
                let start = self.model.padded_index(ix as i64, iy as i64, 0, 0);
                values.extend_from_slice(&self.prev[start..start + block]);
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
