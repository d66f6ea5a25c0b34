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
//!   or outward from the goal ([`SweepOrder`], [`super::gauss_seidel`]). Same fixed point,
//!   fewer sweeps (tested against Jacobi).
//!
//! The kernel of a sweep (the backup of one state and the tie rule) is [`super::backup`];
//! the settings and the stop rule are [`super::settings`].

use super::backup::{backup, choose};
use super::gauss_seidel;
use super::layout::Layout;
use super::model::{CellKind, Model};
use super::settings::{terminate, Progress};
pub use super::settings::{Scheme, SolverSettings, SweepOrder, Termination, DEFAULT_MAX_SWEEPS};
use super::stencil::Scratch;
use super::team::on_pool;
use super::values::Value;
pub use super::values::Values;
use rayon::prelude::*;
use std::time::{Duration, Instant};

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

/// Value iteration over a built [`Model`], storing values as `T` ([`super::values`]: `f64`,
/// the default, or `f32`).
pub struct ValueIteration<'m, T: Value = f64> {
    model: &'m Model,
    settings: SolverSettings,
    /// Padded values in lane order ([`Layout`]), updated by the sweeps.
    v: Vec<T>,
    /// Jacobi: the previous sweep's padded values (after a sweep, the latest). Empty for
    /// Gauss-Seidel.
    prev: Vec<T>,
    /// `U_a` per action, padded like `v`. Gauss-Seidel blocks of one colour write their own
    /// rows of it in parallel; no block reads a row that another block writes in the same
    /// phase ([`gauss_seidel`]).
    u: [Vec<T>; 3],
    /// The chosen action per (x-y cell, lane), unpadded.
    actions: Vec<i8>,
    /// A cell's padded ψ rows, cloned by each parallel task (checked against the model's
    /// stencils by [`Scratch::new`]).
    scratch: Scratch,
    sweeps: u32,
    residual: f64,
    sweep_time: Duration,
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

impl<'m> ValueIteration<'m, f64> {
    /// Start from `V = 0`, values stored as `f64` (the default and the reference) whatever
    /// `settings.values` says: [`solve`] and [`solve_reporting`] follow it.
    ///
    /// # Panics
    /// As [`ValueIteration::init_as`].
    pub fn init(model: &'m Model, settings: SolverSettings) -> Self {
        Self::init_as(model, settings)
    }
}

impl<'m, T: Value> ValueIteration<'m, T> {
    /// Start from `V = 0`, values stored as `T` (which overrides `settings.values`).
    ///
    /// # Panics
    /// If a yaw stencil points outside a cell's block (never for a model from
    /// [`Model::build`]).
    pub fn init_as(model: &'m Model, settings: SolverSettings) -> Self {
        let settings = SolverSettings {
            values: T::KIND,
            ..settings
        };
        let l = *model.layout();
        // The moves keep the model's invariant (`Model::moves_in_bounds`): only
        // `Model::build` makes a model, and nothing changes it after.
        assert_eq!(model.moves().cells(), l.nx * l.ny);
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
            v: written(n, T::default()),
            prev: if jacobi {
                written(n, T::default())
            } else {
                Vec::new()
            },
            u: [
                written(n, T::default()),
                written(n, T::default()),
                written(n, T::default()),
            ],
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
                let at = (self.settings.order, self.sweeps);
                let arrays = (&mut self.v, &mut self.u, &mut self.actions);
                gauss_seidel::sweep(self.model, blocks, at, &self.scratch, arrays)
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
                    let (shapes, rewards) = model.moves().cell(ix * ny + iy);
                    let at = (iy + 1) * block;
                    let own = (ix + 1) * prow + at;
                    for lane in 0..block {
                        let q: [f64; 3] = std::array::from_fn(|ai| {
                            let (m, r) = (&shapes[ai * block + lane], rewards[ai * block + lane]);
                            backup(m, r, own + lane, gamma, block, prow, |j| u[ai][j].to_f64())
                        });
                        let (v, a) = choose(q);
                        // Stored as `T`; the change is that of the stored value.
                        let v = T::from_f64(v);
                        let old = prev[(ix + 1) * prow + at + lane];
                        res = res.max((v.to_f64() - old.to_f64()).abs());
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
    ///
    /// The mixings `U_a` (three of the solver's four numbers per state) are freed first, so
    /// the solution's arrays take their place rather than adding to the peak.
    pub fn finish(self, termination: Termination) -> Solution {
        let l: Layout = *self.model.layout();
        let ValueIteration {
            settings,
            v,
            prev,
            u,
            actions,
            ..
        } = self;
        drop(u);
        // Jacobi swaps after a sweep, so `prev` holds its latest values.
        let latest = match settings.scheme {
            Scheme::Jacobi => prev,
            Scheme::GaussSeidel { .. } => v,
        };
        Solution {
            values: l.to_state_order_as(&latest, T::to_f64),
            actions: l.lanes_to_state_order(&actions),
            sweeps: self.sweeps,
            residual: self.residual,
            termination,
            sweep_time: self.sweep_time,
        }
    }
}

/// Build nothing, just solve: value iteration to convergence, values stored as
/// `settings.values` says (`f64` by default).
pub fn solve(model: &Model, settings: SolverSettings) -> Solution {
    solve_reporting(model, settings, |_, _| {})
}

/// [`solve`], calling `on_sweep(sweep, residual)` after each sweep ([`ValueIteration::run`]).
pub fn solve_reporting(
    model: &Model,
    settings: SolverSettings,
    on_sweep: impl FnMut(u32, f64) + Send,
) -> Solution {
    match settings.values {
        Values::F64 => ValueIteration::<f64>::init_as(model, settings).run(on_sweep),
        Values::F32 => ValueIteration::<f32>::init_as(model, settings).run(on_sweep),
    }
}

/// [`solve`] with the values stored as `values` says, whatever `settings.values` is.
pub fn solve_with(model: &Model, settings: SolverSettings, values: Values) -> Solution {
    solve(model, SolverSettings { values, ..settings })
}
