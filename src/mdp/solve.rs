//! Value iteration (spec "Value iteration"), as an init / step / terminate solver (the shape
//! of argmin's `Solver`): `V(s) = max_a Σ_s' P(s'|s,a) [R(s,a,s') + γ V(s')]` from `V = 0`,
//! until `max_s |V_new - V_old| < ε`. `V = 0` at absorbing outcomes; goal and obstacle states
//! have value 0 and action 0.
//!
//! With the model's folded rewards a backup is `r(s,a) + γ Σ P V`, and the ψ-ψ̇ part of a
//! move is the same for every x-y cell: per action the solver keeps `U_a(c, k) = Σ_j w_j
//! V(c, o_j(k))`, the ψ-ψ̇ mixing of x-y cell `c` ([`super::stencil`]), and a backup is 4
//! multiply-adds over the 2 × 2 x-y pieces ([`backup`]). Two schemes, both parallel with rayon
//! and both deterministic (the result does not depend on the number of threads):
//! - [`Scheme::Jacobi`]: plain value iteration; a sweep mixes every cell's previous values,
//!   then backs every state up from those mixings.
//! - [`Scheme::GaussSeidel`]: in place, red-black blocks of x rows, alternating direction
//!   ([`super::gauss_seidel`]). Same fixed point, fewer sweeps (tested against Jacobi).
//!
//! Ties: Q values within 1e-12 of the best are ties, preferring 0, then -1, then +1.

use super::displacement::ACTIONS;
use super::gauss_seidel;
use super::layout::Layout;
use super::model::{CellKind, Model, XyMove};
use super::stencil::Scratch;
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

/// The solver's padded values, `U_a` arrays and actions, lent to a sweep.
pub(super) type Arrays<'a> = (&'a mut Vec<f64>, &'a mut [Vec<f64>; 3], &'a mut Vec<i8>);

/// Value iteration over a built [`Model`].
pub struct ValueIteration<'m> {
    model: &'m Model,
    settings: SolverSettings,
    /// Padded values in lane order ([`Layout`]), updated by the sweeps.
    v: Vec<f64>,
    /// Jacobi: the previous sweep's padded values (after a sweep, the latest). Empty for
    /// Gauss-Seidel.
    prev: Vec<f64>,
    /// `U_a` per action, padded like `v`. Gauss-Seidel blocks of one colour write their own
    /// rows of it in parallel; no block reads a row that another block writes in the same
    /// phase ([`gauss_seidel`]).
    u: [Vec<f64>; 3],
    /// The chosen action per (x-y cell, lane), unpadded.
    actions: Vec<i8>,
    /// A cell's padded ψ rows, cloned by each parallel task (checked against the model's
    /// stencils by [`Scratch::new`]).
    scratch: Scratch,
    sweeps: u32,
    residual: f64,
    sweep_time: Duration,
}

/// `Σ P (R + γ V)` of one (state, action) with folded rewards, from the ψ-ψ̇ mixings `U_a`:
/// `get(j)` reads `U_a` at padded index `j`; `lane` is the state's lane, `block` and `row`
/// the [`Layout`]'s cell and row lengths. The four x-y pieces are the target cells
/// `(bx, by)`, `(bx, by + 1)`, `(bx + 1, by)` and `(bx + 1, by + 1)`.
#[inline(always)]
pub fn backup(
    m: &XyMove,
    lane: usize,
    gamma: f64,
    block: usize,
    row: usize,
    get: impl Fn(usize) -> f64,
) -> f64 {
    let i = m.base as usize + lane;
    let (fx, fy) = (f64::from(m.fx), f64::from(m.fy));
    let e = (1.0 - fx) * ((1.0 - fy) * get(i) + fy * get(i + block))
        + fx * ((1.0 - fy) * get(i + row) + fy * get(i + row + block));
    f64::from(m.reward) + gamma * e
}

/// [`backup`] of `N` neighbouring lanes from `lane` on, element by element (the same
/// operations, so the same results) in groups that the compiler packs into SIMD registers.
#[inline(always)]
pub fn backup_lanes<const N: usize>(
    m: &[XyMove; N],
    lane: usize,
    gamma: f64,
    block: usize,
    row: usize,
    get: impl Fn(usize) -> f64,
) -> [f64; N] {
    let i: [usize; N] = std::array::from_fn(|k| m[k].base as usize + lane + k);
    let fx: [f64; N] = std::array::from_fn(|k| f64::from(m[k].fx));
    let fy: [f64; N] = std::array::from_fn(|k| f64::from(m[k].fy));
    let r: [f64; N] = std::array::from_fn(|k| f64::from(m[k].reward));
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
    /// If a yaw stencil points outside a cell's block (never for a model from
    /// [`Model::build`]).
    pub fn init(model: &'m Model, settings: SolverSettings) -> Self {
        let l = *model.layout();
        // The moves keep the model's invariant (`Model::moves_in_bounds`): only
        // `Model::build` makes a model, and nothing changes it after.
        assert_eq!(model.moves().len(), 3 * l.nx * l.ny * l.block());
        assert_eq!(
            model.stencils().len(),
            3 * l.nrate,
            "one yaw stencil per action, rate"
        );
        let scratch = Scratch::new(&l, model.grid().psi_wraps(), model.stencils());
        let n = l.len();
        let jacobi = matches!(settings.scheme, Scheme::Jacobi);
        ValueIteration {
            model,
            settings,
            v: written(n, 0.0),
            prev: if jacobi { written(n, 0.0) } else { Vec::new() },
            u: [written(n, 0.0), written(n, 0.0), written(n, 0.0)],
            actions: written(model.grid().len(), 0),
            scratch,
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
            Scheme::GaussSeidel { blocks } => {
                let reverse = self.sweeps % 2 == 1;
                let arrays = (&mut self.v, &mut self.u, &mut self.actions);
                gauss_seidel::sweep(self.model, blocks, reverse, &self.scratch, arrays)
            }
        };
        self.sweeps += 1;
        self.residual = residual;
        self.sweep_time += t0.elapsed();
        residual
    }

    /// One plain value-iteration sweep: every free cell's `U_a` from the previous values,
    /// then every free state's backups from those (rows in parallel).
    fn sweep_jacobi(&mut self) -> f64 {
        let model = self.model;
        let l = *model.layout();
        let gamma = model.tables.rewards.gamma;
        let (block, prow, nx, ny, nrate) = (l.block(), l.row(), l.nx, l.ny, l.nrate);
        let free = |ix: usize, iy: usize| model.tables.kind[ix * ny + iy] == CellKind::Free;
        let prev = &self.prev;
        let scratch = &self.scratch;
        let interior = prow..(nx + 1) * prow;
        let [u0, u1, u2] = &mut self.u;
        u0[interior.clone()]
            .par_chunks_mut(prow)
            .zip(u1[interior.clone()].par_chunks_mut(prow))
            .zip(u2[interior.clone()].par_chunks_mut(prow))
            .enumerate()
            .for_each(|(ix, ((a, b), c))| {
                let mut scratch = scratch.clone();
                for iy in (0..ny).filter(|&iy| free(ix, iy)) {
                    let at = (iy + 1) * block;
                    scratch.load(&prev[(ix + 1) * prow + at..][..block]);
                    let outs = [
                        &mut a[at..at + block],
                        &mut b[at..at + block],
                        &mut c[at..at + block],
                    ];
                    for (out, st) in outs.into_iter().zip(model.stencils().chunks_exact(nrate)) {
                        scratch.mix_cell(st, out);
                    }
                }
            });
        let u = &self.u;
        let residual = self.v[interior]
            .par_chunks_mut(prow)
            .zip(self.actions.par_chunks_mut(ny * block))
            .enumerate()
            .map(|(ix, (cur, acts))| {
                let mut res = 0.0_f64;
                for iy in (0..ny).filter(|&iy| free(ix, iy)) {
                    let cell_moves = &model.moves()[(ix * ny + iy) * 3 * block..][..3 * block];
                    let at = (iy + 1) * block;
                    for lane in 0..block {
                        let q: [f64; 3] = std::array::from_fn(|ai| {
                            let m = &cell_moves[ai * block + lane];
                            backup(m, lane, gamma, block, prow, |j| u[ai][j])
                        });
                        let (v, a) = choose(q);
                        res = res.max((v - prev[(ix + 1) * prow + at + lane]).abs());
                        cur[at + lane] = v;
                        acts[iy * block + lane] = a;
                    }
                }
                res
            })
            .reduce(|| 0.0, f64::max);
        // The next sweep starts from these values.
        std::mem::swap(&mut self.v, &mut self.prev);
        residual
    }

    /// `Some` once the residual is below ε or the sweep limit is reached.
    pub fn terminate(&self) -> Option<Termination> {
        terminate(&self.settings, self.sweeps, self.residual)
    }

    pub fn sweeps(&self) -> u32 {
        self.sweeps
    }

    pub fn residual(&self) -> f64 {
        self.residual
    }

    /// Sweep until [`ValueIteration::terminate`], calling `on_sweep(sweep, residual)` after each.
    ///
    /// Gauss-Seidel sweeps run on a team of threads that meet at a spinning barrier
    /// ([`super::team`]); Jacobi sweeps (the reference scheme) run through rayon on a thread
    /// of its pool ([`on_pool`]).
    pub fn run(mut self, mut on_sweep: impl FnMut(u32, f64) + Send) -> Solution {
        let termination = match self.settings.scheme {
            Scheme::GaussSeidel { blocks } => {
                let start = Progress {
                    sweeps: self.sweeps,
                    residual: self.residual,
                    sweep_time: self.sweep_time,
                };
                let arrays = (&mut self.v, &mut self.u, &mut self.actions);
                let (end, p) = gauss_seidel::run(
                    self.model,
                    self.settings,
                    blocks,
                    start,
                    &self.scratch,
                    arrays,
                    &mut on_sweep,
                );
                self.sweeps = p.sweeps;
                self.residual = p.residual;
                self.sweep_time = p.sweep_time;
                end
            }
            Scheme::Jacobi => on_pool(|| loop {
                if let Some(t) = self.terminate() {
                    break t;
                }
                let r = self.step();
                on_sweep(self.sweeps, r);
            }),
        };
        self.finish(termination)
    }

    /// The values and the actions of the last sweep, in state-index order.
    pub fn finish(self, termination: Termination) -> Solution {
        let l: Layout = *self.model.layout();
        // Jacobi swaps after a sweep, so `prev` holds its latest values.
        let latest = match self.settings.scheme {
            Scheme::Jacobi => &self.prev,
            Scheme::GaussSeidel { .. } => &self.v,
        };
        Solution {
            values: l.to_state_order(latest),
            actions: l.lanes_to_state_order(&self.actions),
            sweeps: self.sweeps,
            residual: self.residual,
            termination,
            sweep_time: self.sweep_time,
        }
    }
}

/// Where a solve stands after a sweep.
#[derive(Debug, Clone, Copy)]
pub(super) struct Progress {
    pub sweeps: u32,
    pub residual: f64,
    pub sweep_time: Duration,
}

/// `Some` once `residual` is below ε or `sweeps` reaches the limit.
pub(super) fn terminate(
    settings: &SolverSettings,
    sweeps: u32,
    residual: f64,
) -> Option<Termination> {
    if residual < settings.epsilon {
        Some(Termination::Converged)
    } else if sweeps >= settings.max_sweeps {
        Some(Termination::MaxSweeps)
    } else {
        None
    }
}

/// Run `f` on a thread of rayon's current pool (the calling thread when it is one).
///
/// From outside the pool every parallel section hands its work to the pool and sleeps until
/// the pool's threads, woken, have done it: a wake-up per section, tens of microseconds each
/// on a small VM, and a sweep has two sections. From inside, the calling thread works on the
/// section too and finishes alone whatever no other thread took.
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let mut out = None;
    rayon::scope(|_| out = Some(f()));
    out.expect("rayon::scope runs its closure")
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
