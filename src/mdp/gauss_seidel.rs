//! The Gauss-Seidel scheme of [`super::solve`]: in place and separable. A cell's ψ-ψ̇
//! mixings `U_a` are refreshed as soon as its values change. The x rows are cut into blocks
//! taller than the longest move ([`Model::reach_rows`]); even blocks update in parallel, then
//! odd ones, so a block only reads itself (in place) and blocks of the other colour, which
//! are not being written (even with a zero weight: no access races, and `U_a` is plain
//! numbers). Inside a block the cells are visited in the sweep's [`Visit`] order: by default
//! the direction alternates (forward, backward) so values flow both ways; from the goal, they
//! flow outward from it every sweep ([`super::sweep_order`]).
//!
//! `sweep` runs one sweep through rayon ([`super::solve::ValueIteration::step`]); `run`
//! runs them all on a [`team`](super::team) of threads that meet at a spinning barrier
//! ([`super::solve::ValueIteration::run`]).

use super::backup::{backup, backup_lanes, choose};
use super::layout::{Arrays, Layout};
use super::model::{CellKind, Model};
use super::move_table::XyShape;
use super::settings::SweepOrder;
use super::settings::{terminate, Progress, SolverSettings, Termination};
use super::stencil::Scratch;
use super::sweep_order::Visit;
use super::team::{PoisonOnPanic, SpinBarrier};
use super::values::Value;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// One `U_a` array shared by the blocks of a phase: each block writes only its own rows and
/// reads only rows that no block writes in that phase, which the red-black order with blocks
/// taller than the longest move guarantees (see `gauss_seidel_block`), so no
/// access races. Plain loads let the compiler fold them into the arithmetic.
struct SharedRows<T> {
    ptr: *mut T,
    len: usize,
}

// Not derived: a derive would ask `T: Clone`, and the rows are a pointer whatever `T` is.
impl<T> Clone for SharedRows<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for SharedRows<T> {}

// SAFETY: the pointer is only dereferenced under the discipline above, while the array it
// points into is borrowed mutably by the sweep.
unsafe impl<T: Send> Send for SharedRows<T> {}
unsafe impl<T: Sync> Sync for SharedRows<T> {}

impl<T: Value> SharedRows<T> {
    fn new(v: &mut [T]) -> Self {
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
        unsafe { *self.ptr.add(i) }.to_f64()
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
    unsafe fn slice_mut<'a>(self, start: usize, n: usize) -> &'a mut [T] {
        assert!(start + n <= self.len);
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), n) }
    }
}

/// One sweep (see the module documentation), the blocks of each colour in parallel through
/// rayon; returns its residual.
pub(super) fn sweep<T: Value>(
    model: &Model,
    max_blocks: u32,
    (order, sweep): (SweepOrder, u32),
    scratch: &Scratch,
    (v, u, actions): Arrays<T>,
) -> f64 {
    let l = *model.layout();
    let rpb = block_rows(model, max_blocks);
    let visit = Visit::of(order, sweep, goal_cell(model));
    let u = u.each_mut().map(|u| SharedRows::new(u));
    let mut blocks = gauss_seidel_blocks(&l, rpb, v, actions);
    let mut residual = 0.0_f64;
    for phase in visit.phases(rpb) {
        let res = blocks
            .par_iter_mut()
            .filter(|b| b.index % 2 == phase)
            .map(|b| {
                let mut scratch = scratch.clone();
                // SAFETY: red-black order, one phase at a time (`gauss_seidel_block`).
                unsafe { gauss_seidel_block(model, u, &mut scratch, b, rpb, visit) }
            })
            .reduce(|| 0.0, f64::max);
        residual = residual.max(res);
    }
    residual
}

/// Sweeps until [`terminate`] by a [`team`](super::team) of threads (one per thread of
/// rayon's current pool, at most one per block pair), calling `on_sweep(sweep, residual)`
/// after each on the calling thread. Thread `t` keeps the block pairs `t, t + threads, ...`
/// for the whole solve and meets the others at a barrier after each phase, so the blocks and
/// their order are those of [`sweep`]: the same result, whatever the number of threads.
pub(super) fn run<T: Value>(
    model: &Model,
    settings: SolverSettings,
    max_blocks: u32,
    start: Progress,
    scratch: &Scratch,
    (v, u, actions): Arrays<T>,
    on_sweep: &mut dyn FnMut(u32, f64),
) -> (Termination, Progress) {
    let l = *model.layout();
    let rpb = block_rows(model, max_blocks);
    let goal = goal_cell(model);
    let u = u.each_mut().map(|u| SharedRows::new(u));
    let blocks = gauss_seidel_blocks(&l, rpb, v, actions);
    let pairs = blocks.len().div_ceil(2);
    let threads = rayon::current_num_threads().clamp(1, pairs.max(1));
    let mut mine: Vec<Vec<Block<T>>> = (0..threads).map(|_| Vec::new()).collect();
    for b in blocks {
        mine[(b.index / 2) % threads].push(b);
    }
    let barrier = SpinBarrier::new(threads);
    // Each member's residual of the sweep, as `f64` bits, read by all after the barrier.
    let residuals: Vec<AtomicU64> = (0..threads).map(|_| AtomicU64::new(0)).collect();
    let member = |t: usize,
                  mut blocks: Vec<Block<T>>,
                  mut on_sweep: Option<&mut dyn FnMut(u32, f64)>| {
        let _guard = PoisonOnPanic(&barrier);
        let mut scratch = scratch.clone();
        let mut p = start;
        loop {
            if let Some(end) = terminate(&settings, p.sweeps, p.residual) {
                return (end, p);
            }
            let t0 = Instant::now();
            let visit = Visit::of(settings.order, p.sweeps, goal);
            let mut res = 0.0_f64;
            for (i, phase) in visit.phases(rpb).into_iter().enumerate() {
                for b in blocks.iter_mut().filter(|b| b.index % 2 == phase) {
                    // SAFETY: red-black order: every member finishes the phase before any
                    // starts the next (the barrier below).
                    let r = unsafe { gauss_seidel_block(model, u, &mut scratch, b, rpb, visit) };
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
    std::thread::scope(|s| {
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
    })
}

/// The goal's x-y cell `(ix, iy)`, if the model has one.
fn goal_cell(model: &Model) -> Option<(usize, usize)> {
    let ny = model.layout().ny;
    let xy = model
        .tables
        .kind
        .iter()
        .position(|&k| k == CellKind::Goal)?;
    Some((xy / ny, xy % ny))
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
struct Block<'a, T> {
    index: usize,
    v: &'a mut [T],
    actions: &'a mut [i8],
}

/// The blocks of `rpb` rows of the padded values `v` (interior rows) and the actions.
fn gauss_seidel_blocks<'a, T>(
    l: &Layout,
    rpb: usize,
    v: &'a mut [T],
    actions: &'a mut [i8],
) -> Vec<Block<'a, T>> {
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
unsafe fn gauss_seidel_block<T: Value>(
    model: &Model,
    u: [SharedRows<T>; 3],
    scratch: &mut Scratch,
    b: &mut Block<T>,
    rpb: usize,
    visit: Visit,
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
        let r = visit.row(r, first_row, nrows);
        let ix = first_row + r;
        for j in 0..ny {
            let iy = visit.column(j, ny);
            let xy = ix * ny + iy;
            if model.tables.kind[xy] != CellKind::Free {
                continue;
            }
            // This cell's values inside the block, and inside the padded array.
            let out0 = (r * (ny + 2) + iy + 1) * block;
            let pad0 = out0 + (first_row + 1) * prow;
            let (cell_shapes, cell_rewards) = model.moves().cell(xy);
            let cell_acts = &mut b.actions[(xy - first_row * ny) * block..][..block];
            let cell_v = &mut b.v[out0..out0 + block];
            // SAFETY: as this function's contract.
            unsafe { cell_backups(&mut q, (cell_shapes, cell_rewards), u, pad0, gamma, &l) };
            let (q0, rest) = q.split_at(block);
            let (q1, q2) = rest.split_at(block);
            for k in 0..block {
                let (val, a) = choose([q0[k], q1[k], q2[k]]);
                // Stored as `T`; the change is that of the stored value.
                let val = T::from_f64(val);
                let change = (val.to_f64() - cell_v[k].to_f64()).abs();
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

/// The Q values `q[action][lane]` of the cell whose values sit at `pad0` in the padded `U_a`
/// arrays, from its moves and rewards `(shapes, rewards)` (`Model::moves().cell`).
///
/// # Safety
/// As [`gauss_seidel_block`]'s: no other thread writes the rows the cell's moves read.
unsafe fn cell_backups<T: Value>(
    q: &mut [f64],
    (cell_shapes, cell_rewards): (&[XyShape], &[f32]),
    u: [SharedRows<T>; 3],
    pad0: usize,
    gamma: f64,
    l: &Layout,
) {
    let (block, prow) = (l.block(), l.row());
    // The backups of this cell read only `U_a`, which changes after them, so their
    // order inside the cell does not matter: one action at a time, lanes in pairs
    // (SIMD), then the choice.
    let per_action = q.chunks_exact_mut(block).zip(
        cell_shapes
            .chunks_exact(block)
            .zip(cell_rewards.chunks_exact(block)),
    );
    for ((qa, (shapes, rewards)), ua) in per_action.zip(u) {
        // SAFETY: every move keeps the model's invariant (`Model::moves_in_bounds`):
        // the four reads are inside the padded `U_a` array, in rows that no other
        // thread writes now (the contract above).
        let get = |j: usize| unsafe { ua.get(j) };
        const W: usize = 2;
        let groups = qa
            .chunks_exact_mut(W)
            .zip(shapes.chunks_exact(W).zip(rewards.chunks_exact(W)));
        for (g, (slots, (ms, rs))) in groups.enumerate() {
            let ms: &[XyShape; W] = ms.try_into().expect("W moves");
            let rs: &[f32; W] = rs.try_into().expect("W rewards");
            let at = pad0 + W * g;
            slots.copy_from_slice(&backup_lanes(ms, rs, at, gamma, block, prow, get));
        }
        for lane in block - block % W..block {
            let (m, r) = (&shapes[lane], rewards[lane]);
            qa[lane] = backup(m, r, pad0 + lane, gamma, block, prow, get);
        }
    }
}
