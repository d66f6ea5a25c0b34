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
//! - [`Scheme::GaussSeidel`]: in place; a cell's `U_a` is refreshed as soon as its values
//!   change. The x rows are cut into blocks taller than the longest move
//!   ([`Model::reach_rows`]); even blocks update in parallel, then odd ones, so a block only
//!   reads itself (in place) and blocks of the other colour, which are not being written
//!   (even with a zero weight: no access races, and `U_a` is plain `f64`). The sweep
//!   direction alternates (forward, backward) so values flow both ways. Same fixed point,
//!   fewer sweeps (tested against Jacobi).
//!
//! Ties: Q values within 1e-12 of the best are ties, preferring 0, then -1, then +1.

use super::displacement::ACTIONS;
use super::layout::Layout;
use super::model::{CellKind, Model, XyMove};
use super::stencil::Scratch;
use super::team::{PoisonOnPanic, SpinBarrier};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};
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
    /// Padded values in lane order ([`Layout`]), updated by the sweeps.
    v: Vec<f64>,
    /// Jacobi: the previous sweep's padded values (after a sweep, the latest). Empty for
    /// Gauss-Seidel.
    prev: Vec<f64>,
    /// `U_a` per action, padded like `v`. Gauss-Seidel blocks of one colour write their own
    /// rows of it in parallel through [`SharedRows`]; no block reads a row that another block
    /// writes in the same phase (see `sweep_gauss_seidel`).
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
        debug_assert!(i < self.len);
        unsafe { *self.ptr.add(i) }
    }

    /// Indices `start..start + n` as a slice.
    ///
    /// # Panics
    /// If they are not inside the array.
    ///
    /// # Safety
    /// No other thread reads or writes them during the phase, and this thread accesses them
    /// only through the slice while it lives.
    #[inline(always)]
    unsafe fn slice_mut<'a>(self, start: usize, n: usize) -> &'a mut [f64] {
        assert!(start + n <= self.len);
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), n) }
    }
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
            Scheme::GaussSeidel { blocks } => self.sweep_gauss_seidel(blocks),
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

    /// One separable red-black block Gauss-Seidel sweep (see the module documentation), its
    /// blocks of each colour in parallel through rayon.
    fn sweep_gauss_seidel(&mut self, max_blocks: u32) -> f64 {
        let model = self.model;
        let l = *model.layout();
        let rpb = block_rows(model, max_blocks);
        let reverse = self.sweeps % 2 == 1;
        let u = self.u.each_mut().map(|u| SharedRows::new(u));
        let scratch = &self.scratch;
        let mut blocks = gauss_seidel_blocks(&l, rpb, &mut self.v, &mut self.actions);
        let mut residual = 0.0_f64;
        for phase in phase_order(reverse) {
            let res = blocks
                .par_iter_mut()
                .filter(|b| b.index % 2 == phase)
                .map(|b| {
                    let mut scratch = scratch.clone();
                    // SAFETY: red-black order, one phase at a time (`gauss_seidel_block`).
                    unsafe { gauss_seidel_block(model, u, &mut scratch, b, rpb, reverse) }
                })
                .reduce(|| 0.0, f64::max);
            residual = residual.max(res);
        }
        residual
    }

    /// Gauss-Seidel sweeps until [`ValueIteration::terminate`] by a [`team`] of threads (one
    /// per thread of rayon's current pool, at most one per block pair), calling
    /// `on_sweep(sweep, residual)` after each on the calling thread. Thread `t` keeps the
    /// block pairs `t, t + threads, ...` for the whole solve and meets the others at a
    /// barrier after each phase, so the blocks and their order are those of
    /// [`ValueIteration::step`]: the same result, whatever the number of threads.
    fn run_gauss_seidel(
        &mut self,
        max_blocks: u32,
        on_sweep: &mut dyn FnMut(u32, f64),
    ) -> Termination {
        let model = self.model;
        let l = *model.layout();
        let rpb = block_rows(model, max_blocks);
        let u = self.u.each_mut().map(|u| SharedRows::new(u));
        let blocks = gauss_seidel_blocks(&l, rpb, &mut self.v, &mut self.actions);
        let pairs = blocks.len().div_ceil(2);
        let threads = rayon::current_num_threads().clamp(1, pairs.max(1));
        let mut mine: Vec<Vec<Block>> = (0..threads).map(|_| Vec::new()).collect();
        for b in blocks {
            mine[(b.index / 2) % threads].push(b);
        }
        let barrier = SpinBarrier::new(threads);
        // Each member's residual of the sweep, as `f64` bits, read by all after the barrier.
        let residuals: Vec<AtomicU64> = (0..threads).map(|_| AtomicU64::new(0)).collect();
        let start = Progress {
            sweeps: self.sweeps,
            residual: self.residual,
            sweep_time: self.sweep_time,
        };
        let settings = self.settings;
        let scratch = &self.scratch;
        let member = |t: usize,
                      mut blocks: Vec<Block>,
                      mut on_sweep: Option<&mut dyn FnMut(u32, f64)>| {
            let _guard = PoisonOnPanic(&barrier);
            let mut scratch = scratch.clone();
            let mut p = start;
            loop {
                if let Some(end) = terminate(&settings, p.sweeps, p.residual) {
                    return (end, p);
                }
                let t0 = Instant::now();
                let reverse = p.sweeps % 2 == 1;
                let mut res = 0.0_f64;
                for (i, phase) in phase_order(reverse).into_iter().enumerate() {
                    for b in blocks.iter_mut().filter(|b| b.index % 2 == phase) {
                        // SAFETY: red-black order: every member finishes the phase before any
                        // starts the next (the barrier below).
                        let r =
                            unsafe { gauss_seidel_block(model, u, &mut scratch, b, rpb, reverse) };
                        res = res.max(r);
                    }
                    if i == 1 {
                        residuals[t].store(res.to_bits(), Ordering::Relaxed);
                    }
                    barrier.wait();
                }
                p.residual = residuals
                    .iter()
                    .map(|r| f64::from_bits(r.load(Ordering::Relaxed)))
                    .fold(0.0, f64::max);
                p.sweeps += 1;
                p.sweep_time += t0.elapsed();
                if let Some(f) = on_sweep.as_mut() {
                    f(p.sweeps, p.residual);
                }
            }
        };
        let mut parts = mine.into_iter();
        let first = parts.next().unwrap_or_default();
        let (end, p) = std::thread::scope(|s| {
            let helpers: Vec<_> = parts
                .enumerate()
                .map(|(i, blocks)| s.spawn(move || member(i + 1, blocks, None)))
                .collect();
            let lead = member(0, first, Some(on_sweep));
            for h in helpers {
                // A helper that panicked poisoned the barrier, so the lead panicked too.
                let _ = h.join();
            }
            lead
        });
        self.sweeps = p.sweeps;
        self.residual = p.residual;
        self.sweep_time = p.sweep_time;
        end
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
            Scheme::GaussSeidel { blocks } => self.run_gauss_seidel(blocks, &mut on_sweep),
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
struct Progress {
    sweeps: u32,
    residual: f64,
    sweep_time: Duration,
}

/// `Some` once `residual` is below ε or `sweeps` reaches the limit.
fn terminate(settings: &SolverSettings, sweeps: u32, residual: f64) -> Option<Termination> {
    if residual < settings.epsilon {
        Some(Termination::Converged)
    } else if sweeps >= settings.max_sweeps {
        Some(Termination::MaxSweeps)
    } else {
        None
    }
}

/// The colours in a sweep's order: even blocks first going forward, odd first going back.
fn phase_order(reverse: bool) -> [usize; 2] {
    if reverse {
        [1, 0]
    } else {
        [0, 1]
    }
}

/// Rows per Gauss-Seidel block: at most `max_blocks` blocks, each taller than the model's
/// reach, so that a block never reads a block of its own colour; one block when the grid is
/// too short for two.
fn block_rows(model: &Model, max_blocks: u32) -> usize {
    let nx = model.layout().nx;
    let reach = model.reach_rows().max(1);
    let rpb = nx
        .div_ceil((max_blocks.max(1) as usize).min(nx))
        .max(reach + 1);
    if rpb * 2 > nx {
        nx
    } else {
        rpb
    }
}

/// One Gauss-Seidel block of x rows: its number, its own padded values and its actions.
struct Block<'a> {
    index: usize,
    v: &'a mut [f64],
    actions: &'a mut [i8],
}

/// The blocks of `rpb` rows of the padded values `v` (interior rows) and the actions.
fn gauss_seidel_blocks<'a>(
    l: &Layout,
    rpb: usize,
    v: &'a mut [f64],
    actions: &'a mut [i8],
) -> Vec<Block<'a>> {
    let (prow, arow) = (l.row(), l.ny * l.block());
    v[prow..(l.nx + 1) * prow]
        .chunks_mut(rpb * prow)
        .zip(actions.chunks_mut(rpb * arow))
        .enumerate()
        .map(|(index, (v, actions))| Block { index, v, actions })
        .collect()
}

/// Back up every free state of block `b` in place (rows and cells in sweep order), refresh
/// its cells' `U_a` as it goes, and return the largest change of a value.
///
/// # Safety
/// `u` points into the model's padded `U_a` arrays, and while this runs no other thread
/// accesses the rows of `b` nor writes rows of `b`'s colour: blocks of one colour at a time
/// (`b.index % 2`), which read only their own rows and the other colour's, being taller than
/// the model's reach ([`block_rows`]).
unsafe fn gauss_seidel_block(
    model: &Model,
    u: [SharedRows; 3],
    scratch: &mut Scratch,
    b: &mut Block,
    rpb: usize,
    reverse: bool,
) -> f64 {
    let l = *model.layout();
    let gamma = model.tables.rewards.gamma;
    let (block, prow, ny, nrate) = (l.block(), l.row(), l.ny, l.nrate);
    let first_row = b.index * rpb;
    let nrows = b.v.len() / prow;
    let mut res = 0.0_f64;
    // Q values of one cell, `[action][lane]`.
    let mut q = vec![0.0; 3 * block];
    for r in 0..nrows {
        let r = if reverse { nrows - 1 - r } else { r };
        let ix = first_row + r;
        for j in 0..ny {
            let iy = if reverse { ny - 1 - j } else { j };
            let xy = ix * ny + iy;
            if model.tables.kind[xy] != CellKind::Free {
                continue;
            }
            // This cell's values inside the block, and inside the padded array.
            let out0 = (r * (ny + 2) + iy + 1) * block;
            let pad0 = out0 + (first_row + 1) * prow;
            let cell_moves = &model.moves()[xy * 3 * block..][..3 * block];
            let cell_acts = &mut b.actions[(xy - first_row * ny) * block..][..block];
            let cell_v = &mut b.v[out0..out0 + block];
            // The backups of this cell read only `U_a`, which changes after them, so their
            // order inside the cell does not matter: one action at a time, lanes in pairs
            // (SIMD), then the choice.
            let per_action = q
                .chunks_exact_mut(block)
                .zip(cell_moves.chunks_exact(block));
            for ((qa, moves), ua) in per_action.zip(u) {
                // SAFETY: every move keeps the model's invariant (`Model::moves_in_bounds`):
                // the four reads are inside the padded `U_a` array, in rows that no other
                // thread writes now (the contract above).
                let get = |j: usize| unsafe { ua.get(j) };
                const W: usize = 2;
                let groups = qa.chunks_exact_mut(W).zip(moves.chunks_exact(W));
                for (g, (slots, ms)) in groups.enumerate() {
                    let ms: &[XyMove; W] = ms.try_into().expect("W moves");
                    slots.copy_from_slice(&backup_lanes(ms, W * g, gamma, block, prow, get));
                }
                for lane in block - block % W..block {
                    qa[lane] = backup(&moves[lane], lane, gamma, block, prow, get);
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
            scratch.load(cell_v);
            for (ua, st) in u.iter().zip(model.stencils().chunks_exact(nrate)) {
                // SAFETY: this cell is in `b`'s own rows, which no other thread accesses now,
                // and this one only through `out` while it lives.
                let out = unsafe { ua.slice_mut(pad0, block) };
                scratch.mix_cell(st, out);
            }
        }
    }
    res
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
