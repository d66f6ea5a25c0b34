//! Building the per-(state, action) tables of the MDP from a [`Problem`].
//!
//! The transition of a state factorises per axis (paper eq. 11), and the ψ, ψ̇ part of the
//! displacement (eqs. 9-10) depends only on (ψ̇ cell, action). So the model stores:
//! - per (ψ cell, ψ̇ cell, action), a [`YawMove`]: the four ψ-ψ̇ targets and weights, for
//!   rewards and `mdp inspect`; per (action, ψ̇ cell), the same as a [`YawStencil`] shifted
//!   along ψ, which the sweep applies ([`super::stencil`]);
//! - per (state, action), an x-y move: where the lower target x-y cell's values start in the
//!   solver's padded array relative to the state's own, the two upper fractions (`f32`)
//!   ([`XyShape`]), and the expected immediate reward `Σ P R` (`f32`), which folds in the
//!   goal, OUT, obstacle and steepness rewards (eqs. 12-13). They are kept in the sweep's
//!   order, each distinct x-y cell's worth once ([`Model::moves`], [`MoveTable`]): with a
//!   uniform or terrain wind most cells share their shapes, and most cells of gentle terrain
//!   their (zero) rewards. [`XyMove`] is one of them with its absolute target.
//!
//! The displacement integral runs on the displacement itself, so in a constant wind it does
//! not depend on the start cell: each wind that several x-y cells share is walked once per
//! (ψ cell, ψ̇ cell, action) (`ConstantWalk`), and a cell uses that walk whenever every
//! lookup of it lands in cells of that wind (bitwise the same result); the others walk with
//! lookups. A terrain-designated field has two winds (calm and `U w`), a uniform one one.
//!
//! Values live in a zero-padded array ([`Layout`]: one border x-y cell on each side): mass
//! leaving x or y lands on the border, whose value stays 0 as OUT's does, and goal and
//! obstacle cells keep value 0 as absorbing outcomes. A sweep then needs no branch
//! ([`super::solve`]).
//!
//! `f32` fractions and rewards round by at most 6e-8 relative, which moves values by far less
//! than the stop threshold's effect (the error bound of value iteration at `ε = 1e-6` is
//! `ε γ / (1 - γ) ≈ 2e-5`); values themselves stay `f64`.

use super::climb_demand::{demand, exceeds};
use super::displacement::{advance, Steps, ACTIONS};
use super::layout::Layout;
use super::move_table::{hash_block, MoveTable, XyShape};
use super::problem::Problem;
use super::reward::{climb_angle, ground_speed, is_steep, max_climb_change};
use super::stencil::YawStencil;
use super::transition::{axis_rules, axis_targets, split, AxisRule, AxisSplit};
use crate::grid::{floor_i64, Cell, Grid, INDEX_EPS};
use crate::mission::{Rewards, Vehicle};
use crate::terrain::gradient;
use rayon::prelude::*;
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// What an x-y cell is to the MDP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    Free,
    /// The destination's cell: absorbing, entering it gives `r_goal`.
    Goal,
    /// An obstacle cell: absorbing, entering it gives `r_obstacle`. A goal cell that touches
    /// an obstacle stays the goal (the destination wins).
    Obstacle,
}

/// Where one piece of the moved cell box lands, for rewards and for `mdp inspect`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// An in-grid, non-terminal cell; `steep` when the climb-angle change exceeds the limit.
    Cell {
        cell: Cell,
        steep: bool,
    },
    Goal(Cell),
    Obstacle(Cell),
    Out,
}

impl Outcome {
    /// `R(s, a, s')` of this outcome (spec "Rewards").
    pub fn reward(&self, r: &Rewards) -> f64 {
        match self {
            Outcome::Cell { steep: true, .. } => r.steep,
            Outcome::Cell { steep: false, .. } => 0.0,
            Outcome::Goal(_) => r.goal,
            Outcome::Obstacle(_) => r.obstacle,
            Outcome::Out => r.out,
        }
    }
}

/// The ψ-ψ̇ part of one (ψ cell, ψ̇ cell, action).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YawMove {
    /// `(D_ψ, D_ψ̇)`, degrees and degrees per second (eqs. 9-10).
    pub d: [f64; 2],
    /// The four pieces: target ψ cell (`None`: leaves a non-wrapping ψ axis), target ψ̇ cell,
    /// weight (ψ fraction × ψ̇ fraction; zero-weight pieces are kept, with weight 0).
    pub pieces: [(Option<usize>, usize, f64); 4],
}

/// The x-y part and the expected reward of one (state, action), with the absolute start of
/// its lower target cell (as [`Model::move_of`] gives it; the model stores it as an
/// [`XyShape`] relative to the state's cell and a reward).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct XyMove {
    /// Where the values of the lower target x-y cell `(bx, by)` start in the padded array
    /// ([`Layout::cell_start`]), with `bx` in `-1..=nx-1` and `by` in `-1..=ny-1`. When all
    /// the mass leaves x: `bx = -1` with `fx = 0` below the axis, `nx - 1` with `fx = 1` above
    /// it (the border cell beside the grid); the same for y.
    pub base: u32,
    /// Fraction that lands in x cell `bx + 1` (the rest lands in `bx`).
    pub fx: f32,
    /// Fraction that lands in y cell `by + 1`.
    pub fy: f32,
    /// Expected immediate reward `Σ_s' P(s'|s,a) R(s,a,s')`.
    pub reward: f32,
}

/// Everything about a problem that is cheap to precompute: per-cell kinds, climb angles and
/// limits, the yaw moves and the air-relative sub-step advances. Enough to analyse a single
/// (state, action) without building the whole model (`mdp inspect`).
#[derive(Debug, Clone)]
pub struct Tables {
    pub grid: Grid,
    pub vehicle: Vehicle,
    pub rewards: Rewards,
    pub wind: Vec<[f64; 2]>,
    /// Per x-y cell: every cell within reach of one action has the same wind, so the walk
    /// needs no lookups (same arithmetic, same result).
    steady: Vec<bool>,
    /// Per x-y cell whose wind (bitwise) at least one other cell shares: the index of that
    /// wind's walks in `walks`.
    walk_of: Vec<Option<u32>>,
    /// Per shared wind, per ψ-ψ̇ lane (`ipsi * nrate + irate`), the three actions' walks in
    /// that constant wind, computed once (see [`ConstantWalk`]).
    walks: Vec<Vec<[ConstantWalk; 3]>>,
    /// Per shared wind, the summed-area table of the x-y cells with another wind:
    /// `[ix * (ny + 1) + iy]` counts them in cells `[0, ix) × [0, iy)`.
    other_winds: Vec<Vec<u32>>,
    /// Per x-y cell: the faces, in index units (`(v - lo) / w`), of the largest box of cells
    /// around it that all have its wind (bitwise), `[x lo, x hi, y lo, y hi]`; infinite on a
    /// side where the box reaches the grid's edge (clamped lookups beyond it land in the box).
    /// A walk inside the box looks up the same wind, so it need not look it up.
    same_wind: Vec<[f64; 4]>,
    pub kind: Vec<CellKind>,
    /// `θ` per (x-y cell, ψ cell), radians.
    pub theta: Vec<f64>,
    /// `dθ_max` per (x-y cell, ψ cell), radians, `None` for no limit.
    pub max_change: Vec<Option<f64>>,
    /// The climb demand ([`super::climb_demand::demand`], m/s) per state (state-index order)
    /// of the three actions in [`ACTIONS`] order, `-∞` in absorbing cells; empty unless the
    /// steep rule uses the climb check (the paper's rule never reads it).
    pub climb: Vec<[f64; 3]>,
    pub yaw: Vec<YawMove>,
    /// [`YawMass`] of each entry of `yaw`.
    yaw_mass: Vec<YawMass>,
    steps: [Steps; 3],
    air: Vec<[f64; 2]>,
    ix: IndexAxis,
    iy: IndexAxis,
    layout: Layout,
}

/// One action's walk (eqs. 7-8) from a zero displacement in a constant wind: the result and
/// the box of the displacements at which it looked the wind up (before each sub-step).
///
/// The integration runs on the displacement, so in a constant wind it does not depend on the
/// start point: a walk from a cell centre `c` that looks up only cells of that wind is
/// bitwise this one, and it does whenever every cell that the box `c + [lo, hi]` touches has
/// that wind (`Tables::other_winds`; by induction over the sub-steps: same wind, same
/// displacement, same next lookup).
#[derive(Debug, Clone, Copy, PartialEq)]
struct ConstantWalk {
    d: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
    /// `split` of `d` on the x and y axes.
    split: [AxisSplit; 2],
    /// The cells, relative to a cell's own, that a walk from its centre may look the wind up
    /// in: x from `cells[0]` to `cells[1]`, y from `cells[2]` to `cells[3]` (see
    /// [`Tables::walk_sees_one_wind`]).
    cells: [i64; 4],
}

/// Bytes of one shared walk and of one yaw move's mass summary, for the resource budget
/// ([`crate::mission::budget`]) to count what [`Tables`] holds without seeing its private types.
pub const CONSTANT_WALK_BYTES: usize = std::mem::size_of::<ConstantWalk>();
/// See [`CONSTANT_WALK_BYTES`].
pub const YAW_MASS_BYTES: usize = std::mem::size_of::<YawMass>();

/// How far, in cells, a lookup may fall from where the rounded box of a walk says:
/// far more than the 1e-12 by which rounding can move a position in index units.
const LOOKUP_MARGIN: f64 = 1e-6;

/// [`crate::grid::Axis::clamped_index`] computed with a multiplication by `1/w`, falling back
/// to the exact division `(v - lo)/w` whenever the result is within 1e-6 of a cell boundary:
/// the two differ by far less than that (1e-12 for any position within reach of the grid),
/// so the cell is always the spec's `floor((v - lo)/w + 1e-9)`, clamped.
#[derive(Debug, Clone, Copy)]
struct IndexAxis {
    lo: f64,
    w: f64,
    inv: f64,
    last: i64,
}

impl IndexAxis {
    fn new(a: &crate::grid::Axis) -> Self {
        IndexAxis {
            lo: a.lo,
            w: a.width(),
            inv: 1.0 / a.width(),
            last: a.n as i64 - 1,
        }
    }

    #[cfg(test)]
    fn clamped(&self, v: f64) -> usize {
        self.locate(v).0
    }

    /// The clamped cell of `v` and `v` in index units, `u = (v - lo)/w + 1e-9` (computed with
    /// the multiplication: within 1e-12 of the spec's division).
    #[inline]
    fn locate(&self, v: f64) -> (usize, f64) {
        let u = (v - self.lo) * self.inv + INDEX_EPS;
        let mut k = floor_i64(u);
        let frac = u - k as f64;
        if !(1e-6..=1.0 - 1e-6).contains(&frac) {
            k = floor_i64((v - self.lo) / self.w + INDEX_EPS);
        }
        (k.clamp(0, self.last) as usize, u)
    }
}

/// The displacement `D`, the climb angle and its limit at the source, and every successor
/// of one (state, action), for `mdp inspect`.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub cell: Cell,
    pub action: i8,
    pub d: [f64; 4],
    pub theta: f64,
    pub max_change: Option<f64>,
    /// Outcomes with their probability and reward, merged (saturation can send two pieces to
    /// one cell), cells in state-index order, terminal outcomes after them.
    pub outcomes: Vec<(Outcome, f64, f64)>,
}

/// The index of action `a` in [`ACTIONS`] (0 → 0, -1 → 1, +1 → 2).
pub fn action_index(a: i8) -> Option<usize> {
    ACTIONS.iter().position(|&b| b == a)
}

impl Tables {
    /// Precompute the tables of a problem (O(nx·ny·nψ) work).
    pub fn new(p: &Problem) -> Self {
        let g = p.grid;
        let (npsi, nrate) = (g.psi.n, g.rate.n);
        let mut kind = vec![CellKind::Free; g.xy_len()];
        for (k, b) in kind.iter_mut().zip(p.blocked_xy) {
            if *b {
                *k = CellKind::Obstacle;
            }
        }
        kind[g.xy_index(p.goal_xy.0, p.goal_xy.1)] = CellKind::Goal;

        let mut theta = vec![0.0; g.xy_len() * npsi];
        let mut max_change = vec![None; g.xy_len() * npsi];
        theta
            .par_chunks_mut(npsi)
            .zip(max_change.par_chunks_mut(npsi))
            .enumerate()
            .for_each(|(xy, (th, mc))| {
                let (ix, iy) = (xy / g.y.n, xy % g.y.n);
                let (x, y) = (g.x.centre(ix), g.y.centre(iy));
                let grad = gradient(p.terrain, x, y);
                let f = p.wind[xy];
                for ipsi in 0..npsi {
                    let psi = g.psi.centre(ipsi);
                    th[ipsi] = climb_angle(grad, psi);
                    let speed = ground_speed(p.vehicle.v_x0, f, psi);
                    mc[ipsi] = max_climb_change(p.vehicle.a_h, p.vehicle.period_s, speed);
                }
            });

        let steps = ACTIONS.map(|a| Steps::new(&p.vehicle, &g.rate, a));
        let rules = axis_rules(&g);
        let n = steps[0].n;
        let mut yaw = Vec::with_capacity(npsi * nrate * 3);
        // The sub-step advances, `[ipsi][irate][action][k]`: a sine and cosine each, the
        // bulk of the tables' work, so in parallel over ψ cells.
        let mut air = vec![[0.0; 2]; npsi * nrate * 3 * n];
        air.par_chunks_mut(nrate * 3 * n)
            .enumerate()
            .for_each(|(ipsi, chunk)| {
                let psi0 = g.psi.centre(ipsi);
                for (i, slot) in chunk.iter_mut().enumerate() {
                    let (irate, ai, k) = (i / (3 * n), i / n % 3, i % n);
                    *slot = steps[ai].air_advance(p.vehicle.v_x0, psi0, g.rate.centre(irate), k);
                }
            });
        for ipsi in 0..npsi {
            for irate in 0..nrate {
                let r0 = g.rate.centre(irate);
                for st in &steps {
                    let d = st.yaw_displacement(r0);
                    let tp = axis_targets(ipsi, npsi, split(d[0], g.psi.width()), rules[2]);
                    let tr = axis_targets(irate, nrate, split(d[1], g.rate.width()), rules[3]);
                    let pieces = std::array::from_fn(|j| {
                        let (tpsi, wp) = tp[j / 2];
                        let (trate, wr) = tr[j % 2];
                        let trate = trate.expect("the rate axis saturates");
                        (tpsi, trate, wp * wr)
                    });
                    yaw.push(YawMove { d, pieces });
                }
            }
        }
        let climb = if p.rewards.steep_rule.uses_climb() {
            (0..g.len())
                .into_par_iter()
                .map(|s| {
                    let c = g.cell(s);
                    if kind[g.xy_index(c[0], c[1])] == CellKind::Free {
                        ACTIONS.map(|a| demand(p, c, a))
                    } else {
                        [f64::NEG_INFINITY; 3]
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        let steady = steady_cells(p);
        let same_wind = same_wind_boxes(p);
        let mut t = Tables {
            grid: g,
            vehicle: p.vehicle,
            rewards: p.rewards,
            wind: p.wind.to_vec(),
            walk_of: Vec::new(),
            walks: Vec::new(),
            other_winds: Vec::new(),
            steady,
            same_wind,
            kind,
            theta,
            max_change,
            climb,
            yaw_mass: yaw.iter().map(YawMass::new).collect(),
            yaw,
            steps,
            air,
            ix: IndexAxis::new(&g.x),
            iy: IndexAxis::new(&g.y),
            layout: Layout::new(&g),
        };
        t.share_constant_walks();
        t
    }

    /// Fill `walks`, `other_winds` and `walk_of`: one set of walks per wind that at least two
    /// x-y cells share (bitwise), in parallel over the winds. A terrain-designated field has two
    /// values (calm and `U w`), a uniform one one.
    fn share_constant_walks(&mut self) {
        let mut count: HashMap<[u64; 2], u32> = HashMap::new();
        for f in &self.wind {
            *count.entry(f.map(f64::to_bits)).or_default() += 1;
        }
        let mut shared: Vec<[u64; 2]> = count
            .into_iter()
            .filter(|&(_, n)| n >= 2)
            .map(|(f, _)| f)
            .collect();
        shared.sort_unstable();
        let lanes = self.grid.psi.n * self.grid.rate.n;
        self.walks = shared
            .par_iter()
            .map(|f| {
                let f = f.map(f64::from_bits);
                (0..lanes).map(|l| self.constant_walks(f, l)).collect()
            })
            .collect();
        let (nx, ny) = (self.grid.x.n, self.grid.y.n);
        self.other_winds = shared
            .iter()
            .map(|key| {
                let mut sat = vec![0u32; (nx + 1) * (ny + 1)];
                for ix in 0..nx {
                    for iy in 0..ny {
                        let other = self.wind[ix * ny + iy].map(f64::to_bits) != *key;
                        sat[(ix + 1) * (ny + 1) + iy + 1] = u32::from(other)
                            + sat[ix * (ny + 1) + iy + 1]
                            + sat[(ix + 1) * (ny + 1) + iy]
                            - sat[ix * (ny + 1) + iy];
                    }
                }
                sat
            })
            .collect();
        self.walk_of = self
            .wind
            .iter()
            .map(|f| {
                let key = f.map(f64::to_bits);
                shared.binary_search(&key).ok().map(|i| i as u32)
            })
            .collect();
    }

    fn yaw_index(&self, ipsi: usize, irate: usize, ai: usize) -> usize {
        (ipsi * self.grid.rate.n + irate) * 3 + ai
    }

    /// `(D_x, D_y)` of action `ACTIONS[ai]` from the centre of `c`: the same arithmetic as
    /// [`super::displacement::displacement`] with the per-cell wind, from precomputed headings.
    pub fn xy_displacement(&self, c: Cell, ai: usize) -> [f64; 2] {
        self.xy_displacements(c)[ai]
    }

    /// `(D_x, D_y)` of the three actions (in [`ACTIONS`] order) from the centre of `c`: the
    /// same arithmetic as [`super::displacement::displacement`], bit for bit. A walk that
    /// looks up only its own cell's wind is the shared walk of that wind (`ConstantWalk`);
    /// the others look the wind up along the way.
    pub fn xy_displacements(&self, c: Cell) -> [[f64; 2]; 3] {
        self.xy_walks(c).map(|(d, _)| d)
    }

    /// [`Tables::xy_displacements`] with, for a shared walk, its per-axis splits (eq. 11,
    /// computed once with the walk).
    fn xy_walks(&self, c: Cell) -> [([f64; 2], Option<[AxisSplit; 2]>); 3] {
        let g = &self.grid;
        let xy = g.xy_index(c[0], c[1]);
        let lane = self.yaw_index(c[2], c[3], 0) / 3;
        let origin = [g.x.centre(c[0]), g.y.centre(c[1])];
        match self.walk_of[xy] {
            Some(w_index) => {
                let w_index = w_index as usize;
                let shared = &self.walks[w_index][lane];
                let mut d = shared.map(|w| (w.d, Some(w.split)));
                if !self.steady[xy] {
                    let need = std::array::from_fn(|ai| {
                        !self.walk_sees_one_wind(w_index, c[0], c[1], &shared[ai])
                    });
                    if need.contains(&true) {
                        let walked = self.walks_with_lookups(origin, lane, need);
                        for ai in (0..3).filter(|&ai| need[ai]) {
                            d[ai] = (walked[ai], None);
                        }
                    }
                }
                d
            }
            None if self.steady[xy] => self
                .constant_walks(self.wind[xy], lane)
                .map(|w| (w.d, Some(w.split))),
            None => self
                .walks_with_lookups(origin, lane, [true; 3])
                .map(|d| (d, None)),
        }
    }

    /// Whether every lookup of the constant walk `w` from the centre of x-y cell `(ix, iy)`
    /// finds the wind `wi` of `walks`: the cells between the lookups' extremes, widened by a
    /// margin (rounding is monotone, so the box of the walk's displacements bounds every
    /// rounded lookup position), all have that wind (`other_winds`).
    ///
    /// From a centre `lo + (i + ½) w`, a displacement `d` lands at `i + ½ + d/w` in index
    /// units (up to rounding), so the box's cells are the walk's own offsets
    /// (`ConstantWalk::cells`, with twice the margin) added to the cell's indices.
    #[inline]
    fn walk_sees_one_wind(&self, wi: usize, ix: usize, iy: usize, w: &ConstantWalk) -> bool {
        let span = |i: usize, lo: i64, hi: i64, a: &IndexAxis| {
            let cell = |k: i64| (i as i64 + k).clamp(0, a.last) as usize;
            (cell(lo), cell(hi) + 1)
        };
        let (x0, x1) = span(ix, w.cells[0], w.cells[1], &self.ix);
        let (y0, y1) = span(iy, w.cells[2], w.cells[3], &self.iy);
        let sat = &self.other_winds[wi];
        let at = |i: usize, j: usize| sat[i * (self.grid.y.n + 1) + j];
        at(x1, y1) + at(x0, y0) == at(x0, y1) + at(x1, y0)
    }

    /// The walks of the actions `ACTIONS[ai]` with `need[ai]` in lane `lane` from `origin`,
    /// looking the wind up along the way (`[0, 0]` for the others). The walks are independent
    /// chains of additions, stepped together so that the processor overlaps them; each does
    /// exactly the arithmetic of a walk on its own.
    fn walks_with_lookups(&self, origin: [f64; 2], lane: usize, need: [bool; 3]) -> [[f64; 2]; 3] {
        let n = self.steps[0].n;
        let dt = self.steps[0].dt;
        let air = &self.air[lane * 3 * n..(lane + 1) * 3 * n];
        // Per walk: the displacement, the wind of its last lookup, and the faces of that
        // cell's same-wind box less the margin: while the position stays strictly inside
        // them, a lookup would find the same wind (see `Tables::box_of`), so the walk looks
        // the wind up only when it leaves.
        let (f, faces) = self.box_of(origin);
        let mut walks = [([0.0; 2], f, faces); 3];
        for k in 0..n {
            for (ai, (d, f, faces)) in walks.iter_mut().enumerate() {
                if !need[ai] {
                    continue;
                }
                let ux = (origin[0] + d[0] - self.ix.lo) * self.ix.inv + INDEX_EPS;
                let uy = (origin[1] + d[1] - self.iy.lo) * self.iy.inv + INDEX_EPS;
                if !(ux > faces[0] && ux < faces[1] && uy > faces[2] && uy < faces[3]) {
                    (*f, *faces) = self.box_of([origin[0] + d[0], origin[1] + d[1]]);
                }
                advance(d, air[ai * n + k], *f, dt);
            }
        }
        walks.map(|(d, _, _)| d)
    }

    /// The three walks of ψ-ψ̇ lane `lane` (`ipsi * nrate + irate`) in the constant wind `f`
    /// from a zero displacement, with the box of their lookups ([`ConstantWalk`]), interleaved
    /// as three independent dependency chains.
    fn constant_walks(&self, f: [f64; 2], lane: usize) -> [ConstantWalk; 3] {
        let n = self.steps[0].n;
        let dt = self.steps[0].dt;
        let air = &self.air[lane * 3 * n..(lane + 1) * 3 * n];
        let (a0, rest) = air.split_at(n);
        let (a1, a2) = rest.split_at(n);
        let zero = ConstantWalk {
            d: [0.0; 2],
            lo: [0.0; 2],
            hi: [0.0; 2],
            split: [AxisSplit { k: 0, f: 0.0 }; 2],
            cells: [0; 4],
        };
        let mut w = [zero; 3];
        for k in 0..n {
            for (w, a) in w.iter_mut().zip([a0[k], a1[k], a2[k]]) {
                // The lookup of sub-step k is at the displacement before its update.
                for i in 0..2 {
                    w.lo[i] = w.lo[i].min(w.d[i]);
                    w.hi[i] = w.hi[i].max(w.d[i]);
                }
                advance(&mut w.d, a, f, dt);
            }
        }
        let m = 2.0 * LOOKUP_MARGIN;
        let offsets = |lo: f64, hi: f64, a: &IndexAxis| {
            [
                floor_i64(0.5 + lo * a.inv + INDEX_EPS - m),
                floor_i64(0.5 + hi * a.inv + INDEX_EPS + m),
            ]
        };
        for w in &mut w {
            w.split = [split(w.d[0], self.ix.w), split(w.d[1], self.iy.w)];
            let [x0, x1] = offsets(w.lo[0], w.hi[0], &self.ix);
            let [y0, y1] = offsets(w.lo[1], w.hi[1], &self.iy);
            w.cells = [x0, x1, y0, y1];
        }
        w
    }

    /// [`super::problem::wind_at`] at `q` (with a multiplication instead of a division, see
    /// [`IndexAxis`]), and the faces of that cell's same-wind box (`same_wind`), in index
    /// units, moved inwards by a 1e-6 cell margin (far more than the 1e-12 between the `u` of
    /// a multiplication and the spec's division): a point whose `u` lies strictly inside them
    /// is in a cell of the box, whose wind is bitwise this one.
    #[inline]
    fn box_of(&self, q: [f64; 2]) -> ([f64; 2], [f64; 4]) {
        const MARGIN: f64 = LOOKUP_MARGIN;
        let (kx, _) = self.ix.locate(q[0]);
        let (ky, _) = self.iy.locate(q[1]);
        let xy = kx * self.grid.y.n + ky;
        let b = &self.same_wind[xy];
        (
            self.wind[xy],
            [b[0] + MARGIN, b[1] - MARGIN, b[2] + MARGIN, b[3] - MARGIN],
        )
    }

    /// Whether action `ACTIONS[ai]` from `c` fails the climb check (`false` when the steep
    /// rule does not use it).
    fn climb_steep(&self, c: Cell, ai: usize) -> bool {
        !self.climb.is_empty()
            && exceeds(self.climb[self.grid.index(c)][ai], self.vehicle.climb_mps)
    }

    /// Visit every piece of the moved box of `c` (up to 16) with its outcome and weight.
    /// Zero-weight pieces are skipped.
    fn for_each_piece(
        &self,
        c: Cell,
        ai: usize,
        sx: AxisSplit,
        sy: AxisSplit,
        mut visit: impl FnMut(Outcome, f64),
    ) {
        let g = &self.grid;
        let npsi = g.psi.n;
        let tx = axis_targets(c[0], g.x.n, sx, AxisRule::Bounded);
        let ty = axis_targets(c[1], g.y.n, sy, AxisRule::Bounded);
        let ym = &self.yaw[self.yaw_index(c[2], c[3], ai)];
        let src = g.xy_index(c[0], c[1]) * npsi + c[2];
        let (theta, limit) = (self.theta[src], self.max_change[src]);
        let (rule, climb) = (self.rewards.steep_rule, self.climb_steep(c, ai));
        for &(x, px) in &tx {
            if px <= 0.0 {
                continue;
            }
            for &(y, py) in &ty {
                if py <= 0.0 {
                    continue;
                }
                let pxy = px * py;
                for &(tpsi, trate, pw) in &ym.pieces {
                    if pw <= 0.0 {
                        continue;
                    }
                    let outcome = match (x, y, tpsi) {
                        (Some(x), Some(y), Some(q)) => {
                            let xy = g.xy_index(x, y);
                            let cell = [x, y, q, trate];
                            match self.kind[xy] {
                                CellKind::Goal => Outcome::Goal(cell),
                                CellKind::Obstacle => Outcome::Obstacle(cell),
                                CellKind::Free => Outcome::Cell {
                                    cell,
                                    steep: rule.judge(
                                        is_steep(theta, self.theta[xy * npsi + q], limit),
                                        climb,
                                    ),
                                },
                            }
                        }
                        _ => Outcome::Out,
                    };
                    visit(outcome, pxy * pw);
                }
            }
        }
    }

    /// Everything about one (state, action): `D`, `θ(s)`, `dθ_max(s)`, and each successor
    /// with its probability and reward. `None` for an action other than -1, 0, +1.
    pub fn analyse(&self, c: Cell, action: i8) -> Option<Analysis> {
        let ai = action_index(action)?;
        let g = &self.grid;
        let [dx, dy] = self.xy_displacement(c, ai);
        let ym = &self.yaw[self.yaw_index(c[2], c[3], ai)];
        let (sx, sy) = (split(dx, g.x.width()), split(dy, g.y.width()));
        let mut outcomes: Vec<(Outcome, f64, f64)> = Vec::with_capacity(16);
        self.for_each_piece(c, ai, sx, sy, |o, w| {
            match outcomes.iter_mut().find(|e| e.0 == o) {
                Some(e) => e.1 += w,
                None => outcomes.push((o, w, o.reward(&self.rewards))),
            }
        });
        let order = |o: &Outcome| match o {
            Outcome::Cell { cell, .. } | Outcome::Goal(cell) | Outcome::Obstacle(cell) => {
                g.index(*cell)
            }
            Outcome::Out => usize::MAX,
        };
        outcomes.sort_by_key(|e| order(&e.0));
        let src = g.xy_index(c[0], c[1]) * g.psi.n + c[2];
        Some(Analysis {
            cell: c,
            action,
            d: [dx, dy, ym.d[0], ym.d[1]],
            theta: self.theta[src],
            max_change: self.max_change[src],
            outcomes,
        })
    }

    /// The compact move of one (state, action).
    #[cfg(test)]
    fn xy_move(&self, c: Cell, ai: usize) -> XyMove {
        let [dx, dy] = self.xy_displacement(c, ai);
        self.move_from(c, ai, [split(dx, self.ix.w), split(dy, self.iy.w)])
            .0
    }

    /// The compact moves of a state's three actions, each with its lower target x cell.
    pub(super) fn xy_moves(&self, c: Cell) -> [(XyMove, i64); 3] {
        let walks = self.xy_walks(c);
        std::array::from_fn(|ai| {
            let ([dx, dy], shared) = walks[ai];
            let s = shared.unwrap_or_else(|| [split(dx, self.ix.w), split(dy, self.iy.w)]);
            self.move_from(c, ai, s)
        })
    }

    /// The compact move of one (state, action) with the x and y splits of its displacement,
    /// and its lower target x cell `bx`.
    fn move_from(&self, c: Cell, ai: usize, [sx, sy]: [AxisSplit; 2]) -> (XyMove, i64) {
        let g = &self.grid;
        let reward = self.expected_reward(c, ai, sx, sy);
        let (bx, fx) = compact(c[0], g.x.n, sx);
        let (by, fy) = compact(c[1], g.y.n, sy);
        let m = XyMove {
            base: self.layout.cell_start(bx, by) as u32,
            fx,
            fy,
            reward: reward as f32,
        };
        (m, bx)
    }
}

impl Tables {
    /// `Σ P R` over the pieces of [`Tables::for_each_piece`], grouped: per x-y piece, the
    /// ψ-ψ̇ mass leaving a non-wrapping ψ axis is OUT, the rest lands in the x-y cell (goal,
    /// obstacle, or free with a steepness check per distinct ψ target, [`YawMass`]). Same
    /// sum, a quarter of the work (tested against the explicit box intersection).
    fn expected_reward(&self, c: Cell, ai: usize, sx: AxisSplit, sy: AxisSplit) -> f64 {
        let g = &self.grid;
        let r = &self.rewards;
        let (nx, ny, npsi) = (g.x.n, g.y.n, g.psi.n);
        let ym = &self.yaw_mass[self.yaw_index(c[2], c[3], ai)];
        let src = (c[0] * ny + c[1]) * npsi + c[2];
        let (theta, limit) = (self.theta[src], self.max_change[src]);
        let (rule, climb) = (self.rewards.steep_rule, self.climb_steep(c, ai));
        let pieces = |i: usize, s: AxisSplit| {
            let lo = i as i64 + s.k;
            [(lo, 1.0 - s.f), (lo + 1, s.f)]
        };
        let inside = |j: i64, n: usize| (0..n as i64).contains(&j);
        let mut total = 0.0;
        for (x, px) in pieces(c[0], sx) {
            if px <= 0.0 {
                continue;
            }
            for (y, py) in pieces(c[1], sy) {
                if py <= 0.0 {
                    continue;
                }
                if !(inside(x, nx) && inside(y, ny)) {
                    total += px * py * (ym.inside + ym.out) * r.out;
                    continue;
                }
                let xy = x as usize * ny + y as usize;
                let landed = match self.kind[xy] {
                    CellKind::Goal => ym.inside * r.goal,
                    CellKind::Obstacle => ym.inside * r.obstacle,
                    CellKind::Free => {
                        let mut steep = 0.0;
                        for &(q, m) in &ym.psi {
                            let paper = is_steep(theta, self.theta[xy * npsi + q], limit);
                            if m > 0.0 && rule.judge(paper, climb) {
                                steep += m * r.steep;
                            }
                        }
                        steep
                    }
                };
                total += px * py * (landed + ym.out * r.out);
            }
        }
        total
    }
}

/// The ψ-ψ̇ mass of one (ψ cell, ψ̇ cell, action) as the rewards need it: per target ψ
/// cell (two at most; saturation can send two ψ̇ pieces to one), and leaving a non-wrapping
/// ψ axis (OUT).
#[derive(Debug, Clone, Copy, PartialEq)]
struct YawMass {
    psi: [(usize, f64); 2],
    out: f64,
    /// `psi[0].1 + psi[1].1`.
    inside: f64,
}

impl YawMass {
    fn new(y: &YawMove) -> Self {
        let mut psi: [(usize, f64); 2] = [(0, 0.0); 2];
        let mut out = 0.0;
        for &(tpsi, _, pw) in &y.pieces {
            match tpsi {
                Some(q) if psi[0].1 == 0.0 || psi[0].0 == q => psi[0] = (q, psi[0].1 + pw),
                Some(q) => psi[1] = (q, psi[1].1 + pw),
                None => out += pw,
            }
        }
        YawMass {
            psi,
            out,
            inside: psi[0].1 + psi[1].1,
        }
    }
}

/// Per x-y cell: whether every cell a walk from its centre can look up (a box of the
/// largest possible displacement `T (|v_x0| + max |fx| + |fy|)`, plus one cell for rounding)
/// has exactly the centre cell's wind.
fn steady_cells(p: &Problem) -> Vec<bool> {
    let g = &p.grid;
    let fmax = p
        .wind
        .iter()
        .map(|f| f[0].abs() + f[1].abs())
        .fold(0.0, f64::max);
    let reach = p.vehicle.period_s * (p.vehicle.v_x0.abs() + fmax);
    let span = |a: &crate::grid::Axis, i: usize| {
        let c = a.centre(i);
        // Saturating: a reach of 1e300 m saturates the index (it covers the grid either way).
        let lo = (a.raw_index(c - reach).saturating_sub(1)).clamp(0, a.n as i64 - 1) as usize;
        let hi = (a.raw_index(c + reach).saturating_add(1)).clamp(0, a.n as i64 - 1) as usize;
        lo..=hi
    };
    let mut steady = vec![false; g.xy_len()];
    steady.par_iter_mut().enumerate().for_each(|(xy, out)| {
        let (ix, iy) = (xy / g.y.n, xy % g.y.n);
        let f = p.wind[xy];
        *out = span(&g.x, ix).all(|jx| span(&g.y, iy).all(|jy| p.wind[g.xy_index(jx, jy)] == f));
    });
    steady
}

/// Per x-y cell, the faces of its same-wind box (see `Tables::same_wind`): the largest
/// Chebyshev radius `h` (up to a walk's reach plus two cells, beyond which a larger box saves
/// nothing) such that every in-grid cell within `h` cells has bitwise the same wind.
fn same_wind_boxes(p: &Problem) -> Vec<[f64; 4]> {
    let g = &p.grid;
    let (nx, ny) = (g.x.n as i64, g.y.n as i64);
    let fmax = p
        .wind
        .iter()
        .map(|f| f[0].abs() + f[1].abs())
        .fold(0.0, f64::max);
    let reach = p.vehicle.period_s * (p.vehicle.v_x0.abs() + fmax);
    let cells = (reach / g.x.width().min(g.y.width())).ceil();
    let cap = if cells.is_finite() {
        // Saturating: 1e300 cells (a valid period over valid cells) is more than any grid.
        (cells as i64).saturating_add(2)
    } else {
        2
    }
    .min(nx.max(ny));
    let bits = |ix: i64, iy: i64| p.wind[g.xy_index(ix as usize, iy as usize)].map(f64::to_bits);
    let mut boxes = vec![[0.0; 4]; g.xy_len()];
    boxes.par_iter_mut().enumerate().for_each(|(xy, out)| {
        let (ix, iy) = ((xy / g.y.n) as i64, (xy % g.y.n) as i64);
        let own = bits(ix, iy);
        let mut h = 0;
        // Once the box covers the grid, a larger one holds no more cells and has the same
        // (infinite) faces.
        let covers = |h: i64| ix - h <= 0 && ix + h >= nx - 1 && iy - h <= 0 && iy + h >= ny - 1;
        while h < cap && !covers(h) {
            let r = h + 1;
            if !ring_cells(ix, iy, r, nx, ny).all(|(jx, jy)| bits(jx, jy) == own) {
                break;
            }
            h = r;
        }
        *out = box_faces(ix, iy, h, nx, ny);
    });
    boxes
}

/// The faces `[x lo, x hi, y lo, y hi]`, in index units, of the box of Chebyshev radius `h`
/// round `(ix, iy)` on an `nx` x `ny` grid: infinite on a side where it reaches the edge.
fn box_faces(ix: i64, iy: i64, h: i64, nx: i64, ny: i64) -> [f64; 4] {
    let face = |k: i64, n: i64, lo: bool| match lo {
        true if k - h <= 0 => f64::NEG_INFINITY,
        true => (k - h) as f64,
        false if k + h >= n - 1 => f64::INFINITY,
        false => (k + h + 1) as f64,
    };
    [
        face(ix, nx, true),
        face(ix, nx, false),
        face(iy, ny, true),
        face(iy, ny, false),
    ]
}

/// The in-grid cells at Chebyshev distance exactly `r >= 1` from `(ix, iy)` on an `nx` x `ny`
/// grid: its two rows `ix ± r` (y clipped to the grid) and its two columns `iy ± r` (x
/// between the rows, clipped), each cell once. Walking only the ring, not its whole square,
/// makes growing a same-wind box to radius `h` cost O(h²) rather than O(h³) (see
/// [`crate::mission::budget`], which counts it).
fn ring_cells(ix: i64, iy: i64, r: i64, nx: i64, ny: i64) -> impl Iterator<Item = (i64, i64)> {
    let (y0, y1) = ((iy - r).max(0), (iy + r).min(ny - 1));
    let (x0, x1) = ((ix - r + 1).max(0), (ix + r - 1).min(nx - 1));
    let rows = [ix - r, ix + r]
        .into_iter()
        .filter(move |&jx| (0..nx).contains(&jx))
        .flat_map(move |jx| (y0..=y1).map(move |jy| (jx, jy)));
    let cols = [iy - r, iy + r]
        .into_iter()
        .filter(move |&jy| (0..ny).contains(&jy))
        .flat_map(move |jy| (x0..=x1).map(move |jx| (jx, jy)));
    rows.chain(cols)
}

/// Lower target cell and upper fraction of one bounded axis, normalised so that both pieces
/// index the padded value array: `-1` (the border) with fraction 0 when all the mass leaves.
fn compact(i: usize, n: usize, s: AxisSplit) -> (i64, f32) {
    let lo = i as i64 + s.k;
    if (-1..n as i64).contains(&lo) {
        (lo, s.f as f32)
    } else if lo < -1 {
        (-1, 0.0)
    } else {
        // All the mass beyond the upper end: the upper border cell `n` with weight 1, so that
        // the backup reads next to the state's own row, as every other move does (the
        // Gauss-Seidel blocks rely on it, see `Model::reach_rows`).
        (n as i64 - 1, 1.0)
    }
}

mod goal_moved;
pub use goal_moved::Rebuilt;

/// x-y cells whose moves the build holds at once before storing them ([`MoveTable`]): enough
/// tasks to keep the cores busy, a few megabytes on any grid.
const BUILD_CHUNK_CELLS: usize = 1024;

/// How long the model build took.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BuildTimings {
    /// Per-cell climb angles, limits, yaw moves, sub-step headings.
    pub tables: Duration,
    /// Displacements (eqs. 6-10), transitions (eq. 11) and expected rewards (eqs. 12-13) of
    /// every (state, action), fused in one parallel pass.
    pub moves: Duration,
}

/// The MDP ready for value iteration.
///
/// Only [`Model::build`] makes one, and nothing changes it after: so every move's reads stay
/// inside the padded value array and within [`Model::reach_rows`] of its state's x row
/// ([`Model::moves_in_bounds`], checked on every build in debug builds), which the
/// Gauss-Seidel sweep relies on to read without bounds checks.
#[derive(Debug, Clone)]
pub struct Model {
    pub tables: Tables,
    /// The solver's value array: a copy of the tables' own, private to the model because
    /// `tables` is public (a model whose tables were swapped keeps a layout that matches its
    /// moves).
    layout: Layout,
    /// Per (x-y cell, action, lane), in the sweep's order, each distinct cell's worth once.
    moves: MoveTable,
    reach_rows: usize,
    /// Per (action, yaw-rate cell).
    stencils: Vec<YawStencil>,
    pub timings: BuildTimings,
}

impl Model {
    /// Build the model of a problem, using all cores (on rayon's pool: see
    /// [`super::team::on_pool`]).
    pub fn build(p: &Problem) -> Self {
        super::team::on_pool(|| Self::build_here(p))
    }

    fn build_here(p: &Problem) -> Self {
        let t0 = Instant::now();
        let tables = Tables::new(p);
        Self::from_tables(tables, t0, cell_moves)
    }

    /// The model of `tables` (made from `t0` on), each x-y cell's moves, rewards, hashes and
    /// reach from `moves_of(tables, xy)` ([`cell_moves`], or a copy known to equal it).
    fn from_tables(
        tables: Tables,
        t0: Instant,
        moves_of: impl Fn(&Tables, usize) -> CellMoves + Sync,
    ) -> Self {
        let t1 = Instant::now();
        let g = tables.grid;
        let layout = tables.layout;
        let (ny, nrate) = (g.y.n, g.rate.n);
        let mut moves = MoveTable::new(3 * layout.block());
        // Cells in chunks of rows: each chunk's moves in parallel (one task per x-y cell: rows
        // differ much in cost, walks with wind lookups gather near a wind's edge), then
        // stored once per distinct block, in x-y order. A chunk's own copies are all that is
        // ever held per cell.
        let rows_per_chunk = (BUILD_CHUNK_CELLS / ny.max(1)).max(1);
        let mut reach_rows = 0;
        for rows in (0..g.x.n).step_by(rows_per_chunk) {
            let cells = rows * ny..(rows + rows_per_chunk).min(g.x.n) * ny;
            let built: Vec<_> = cells
                .into_par_iter()
                .map(|xy| moves_of(&tables, xy))
                .collect();
            for (shapes, rewards, [hs, hr], reach) in built {
                moves.push(&shapes, hs, &rewards, hr);
                reach_rows = reach_rows.max(reach);
            }
        }
        moves.freeze();
        let t2 = Instant::now();
        let stencils = tables
            .steps
            .iter()
            .flat_map(|st| {
                (0..nrate).map(move |irate| {
                    YawStencil::new(&g, st.yaw_displacement(g.rate.centre(irate)), irate)
                })
            })
            .collect();
        let model = Model {
            reach_rows,
            stencils,
            layout,
            tables,
            moves,
            timings: BuildTimings {
                tables: t1 - t0,
                moves: t2 - t1,
            },
        };
        debug_assert!(model.moves_in_bounds(), "a built move outside its bounds");
        model
    }

    /// The solver's value array ([`Layout`]).
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The x-y moves and expected rewards per (x-y cell, action, lane), in the sweep's order:
    /// [`MoveTable::cell`] of x-y cell `xy` holds action `action_index(a)`'s lane `lane` at
    /// `action_index(a) · block + lane`, so that one action's moves of one x-y cell are
    /// contiguous.
    pub fn moves(&self) -> &MoveTable {
        &self.moves
    }

    /// The largest distance in x rows between a state and a row its backup reads with a
    /// non-zero weight, border rows included (0 when no move leaves its own row). A backup
    /// reads two neighbouring rows, so every row it reads is within `reach_rows + 1`;
    /// Gauss-Seidel blocks are taller than `reach_rows`, so a block never reads a block of its
    /// own colour, even with a zero weight.
    pub fn reach_rows(&self) -> usize {
        self.reach_rows
    }

    /// The ψ-ψ̇ mixing per (action, yaw-rate cell): index `action_index(a) · nψ̇ + irate`.
    pub fn stencils(&self) -> &[YawStencil] {
        &self.stencils
    }

    /// Whether there is a move per (state, action), and every move's lower target x-y cell
    /// is in `-1..=nx - 1` × `-1..=ny - 1` (so its four reads are inside the padded array)
    /// and at most `reach_rows + 1` x rows from its state's (so a Gauss-Seidel block reads no
    /// block of its own colour): the invariant the sweep's unchecked reads rely on.
    pub fn moves_in_bounds(&self) -> bool {
        let l = self.layout;
        let block = l.block();
        let reach = self.reach_rows as i64;
        let (nx, ny) = (l.nx as i64, l.ny as i64);
        self.moves.cells() == l.nx * l.ny
            && (0..l.nx * l.ny).into_par_iter().all(|xy| {
                let (ix, iy) = ((xy / l.ny) as i64, (xy % l.ny) as i64);
                let own = l.cell_start(ix, iy) as i64;
                let (shapes, rewards) = self.moves.cell(xy);
                shapes.len() == 3 * block
                    && rewards.len() == 3 * block
                    && shapes.iter().all(|m| {
                        let base = own + i64::from(m.rel);
                        let in_array = (0..l.len() as i64).contains(&base);
                        let (bx, by) = l.cell_of_start(base.max(0) as usize);
                        in_array
                            && (base as usize).is_multiple_of(block)
                            && (-1..nx).contains(&bx)
                            && (-1..ny).contains(&by)
                            && (-(reach + 1)..=reach).contains(&(bx - ix))
                    })
            })
    }

    pub fn grid(&self) -> &Grid {
        &self.tables.grid
    }

    /// States per x-y cell, `nψ · nψ̇`.
    pub fn block_len(&self) -> usize {
        self.layout.block()
    }

    /// The move of state `s` (state-index order) and action `ai`, with its lower target
    /// cell's absolute start.
    pub fn move_of(&self, s: usize, ai: usize) -> XyMove {
        let [ix, iy, ipsi, irate] = self.grid().cell(s);
        let xy = self.grid().xy_index(ix, iy);
        let k = ai * self.layout.block() + self.layout.lane(ipsi, irate);
        let (shapes, rewards) = self.moves.cell(xy);
        let own = self.layout.cell_start(ix as i64, iy as i64) as i64;
        XyMove {
            base: (own + i64::from(shapes[k].rel)) as u32,
            fx: shapes[k].fx,
            fy: shapes[k].fy,
            reward: rewards[k],
        }
    }

    /// The lower target x and y cells `(bx, by)` of a move.
    pub fn move_cells(&self, m: &XyMove) -> (i64, i64) {
        self.layout.cell_of_start(m.base as usize)
    }

    /// Approximate heap bytes held by the model.
    pub fn heap_bytes(&self) -> usize {
        let t = &self.tables;
        self.moves.heap_bytes()
            + t.theta.len() * 8
            + t.max_change.len() * std::mem::size_of::<Option<f64>>()
            + t.climb.len() * 24
            + t.air.len() * 16
            + t.yaw.len() * std::mem::size_of::<YawMove>()
            + self.stencils.len() * std::mem::size_of::<YawStencil>()
            + t.wind.len() * 16
            + t.kind.len()
            + t.steady.len()
            + t.same_wind.len() * 32
            + t.walk_of.len() * std::mem::size_of::<Option<u32>>()
            + t.walks
                .iter()
                .map(|w| w.len() * 3 * std::mem::size_of::<ConstantWalk>())
                .sum::<usize>()
            + t.other_winds.iter().map(|w| w.len() * 4).sum::<usize>()
    }
}

/// One x-y cell's moves and rewards for every (ψ, ψ̇) lane and action (`3 · block` each),
/// their hashes (for [`MoveTable::push`]) and the most rows away that a backup of it reads.
type CellMoves = (Vec<XyShape>, Vec<f32>, [u64; 2], usize);

/// [`CellMoves`] of x-y cell `xy`.
fn cell_moves(tables: &Tables, xy: usize) -> CellMoves {
    let (g, layout) = (tables.grid, tables.layout);
    let (ny, npsi, nrate, block) = (g.y.n, g.psi.n, g.rate.n, layout.block());
    let nx = g.x.n as i64;
    let per_cell = 3 * block;
    let (ix, iy) = (xy / ny, xy % ny);
    let mut reach = 0;
    let free = tables.kind[xy] == CellKind::Free;
    let own_start = layout.cell_start(ix as i64, iy as i64);
    // Absorbing: never backed up; point at itself so it adds no reach.
    let own = XyMove {
        base: own_start as u32,
        ..XyMove::default()
    };
    let mut shapes = vec![XyShape::default(); per_cell];
    let mut rewards = vec![0.0f32; per_cell];
    for ipsi in 0..npsi {
        for irate in 0..nrate {
            let three = if free {
                tables.xy_moves([ix, iy, ipsi, irate])
            } else {
                [(own, ix as i64); 3]
            };
            let lane = layout.lane(ipsi, irate);
            for (ai, (mv, bx)) in three.into_iter().enumerate() {
                reach = reach.max(move_reach(ix, bx, mv.fx, nx));
                shapes[ai * block + lane] = XyShape {
                    rel: (i64::from(mv.base) - own_start as i64) as i32,
                    fx: mv.fx,
                    fy: mv.fy,
                };
                rewards[ai * block + lane] = mv.reward;
            }
        }
    }
    let hashes = [hash_block(&shapes), hash_block(&rewards)];
    (shapes, rewards, hashes, reach)
}

/// How many x rows from its state's row `ix` a move with lower target row `bx` and upper
/// fraction `fx` reads, on a grid of `nx` rows. Rows read with weight 0 do not count (see
/// [`Model::reach_rows`]): a backup multiplies them by 0.
fn move_reach(ix: usize, bx: i64, fx: f32, nx: i64) -> usize {
    let mut reach = 0;
    for (r, read) in [(bx, fx < 1.0), (bx + 1, fx > 0.0)] {
        if read && (-1..=nx).contains(&r) {
            reach = reach.max((r - ix as i64).unsigned_abs() as usize);
        }
    }
    reach
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;
    use crate::mdp::displacement::displacement;
    use crate::mdp::transition::{successors, Landing};
    use crate::terrain::{AnalyticTerrain, Hill};

    pub(crate) fn hilly() -> AnalyticTerrain {
        AnalyticTerrain {
            base: 0.0,
            slope_x: 0.03,
            slope_y: 0.0,
            x0: -100.0,
            y0: 0.0,
            hills: vec![Hill {
                name: "A".into(),
                x: 0.0,
                y: 0.0,
                radius: 50.0,
                height: 30.0,
            }],
        }
    }

    fn vehicle() -> Vehicle {
        Vehicle::PAPER
    }

    #[test]
    fn fast_cell_lookup_is_the_spec_index_even_on_boundaries() {
        for a in [
            Axis::new(-100.0, 100.0, 20),
            Axis::new(-1000.0, 1000.0, 200),
            Axis::new(0.3, 7.1, 17),
        ] {
            let f = IndexAxis::new(&a);
            for i in 0..=a.n + 1 {
                let b = a.lo + i as f64 * a.width();
                for v in [
                    b,
                    b - 1e-7,
                    b + 1e-7,
                    b - 1e-12,
                    b + 1e-12,
                    b.next_up(),
                    b.next_down(),
                ] {
                    assert_eq!(f.clamped(v), a.clamped_index(v), "{a:?} {v}");
                }
            }
            for k in 0..10_000 {
                let v = a.lo - 50.0 + (a.span() + 100.0) * (k as f64 / 9999.0);
                assert_eq!(f.clamped(v), a.clamped_index(v), "{a:?} {v}");
            }
        }
    }

    #[test]
    fn fast_displacement_is_bitwise_the_reference_one() {
        let grid = Grid {
            x: Axis::new(-100.0, 100.0, 10),
            y: Axis::new(-100.0, 100.0, 10),
            psi: Axis::new(0.0, 360.0, 12),
            rate: Axis::new(-3.0, 3.0, 5),
        };
        let wind: Vec<[f64; 2]> = (0..100).map(|i| [0.04 * (i % 7) as f64, -0.1]).collect();
        let blocked = vec![false; 100];
        let t = hilly();
        let p = Problem::new(
            grid,
            vehicle(),
            Rewards::default(),
            &t,
            &wind,
            (0, 0),
            &blocked,
        )
        .unwrap();
        let tables = Tables::new(&p);
        for s in (0..grid.len()).step_by(7) {
            let c = grid.cell(s);
            for (ai, a) in ACTIONS.iter().enumerate() {
                let d = displacement(
                    &p.vehicle,
                    &grid.rate,
                    &|x, y| p.wind_at(x, y),
                    grid.centre(c),
                    *a,
                );
                let an = tables.analyse(c, *a).unwrap();
                assert_eq!(an.d, d);
                assert_eq!(tables.xy_displacement(c, ai), [d[0], d[1]]);
            }
        }
    }

    #[test]
    fn a_ring_is_the_cells_at_that_distance_once_each() {
        for (nx, ny) in [(1, 1), (3, 7), (6, 2), (9, 9)] {
            for ix in 0..nx {
                for iy in 0..ny {
                    for r in 1..12 {
                        let mut got: Vec<_> = ring_cells(ix, iy, r, nx, ny).collect();
                        got.sort_unstable();
                        let mut want = Vec::new();
                        for jx in 0..nx {
                            for jy in 0..ny {
                                if (jx - ix).abs().max((jy - iy).abs()) == r {
                                    want.push((jx, jy));
                                }
                            }
                        }
                        assert_eq!(got, want, "{nx} x {ny} at ({ix}, {iy}), r {r}");
                    }
                }
            }
        }
    }

    #[test]
    fn same_wind_boxes_are_those_of_the_whole_square_scan() {
        // The boxes as they were grown before rings were walked alone: every square scanned.
        fn by_squares(p: &Problem) -> Vec<[f64; 4]> {
            let g = &p.grid;
            let (nx, ny) = (g.x.n as i64, g.y.n as i64);
            let fmax = p
                .wind
                .iter()
                .map(|f| f[0].abs() + f[1].abs())
                .fold(0.0, f64::max);
            let reach = p.vehicle.period_s * (p.vehicle.v_x0.abs() + fmax);
            let cap = ((reach / g.x.width().min(g.y.width())).ceil() as i64 + 2).min(nx.max(ny));
            let bits =
                |ix: i64, iy: i64| p.wind[g.xy_index(ix as usize, iy as usize)].map(f64::to_bits);
            (0..g.xy_len())
                .map(|xy| {
                    let (ix, iy) = ((xy / g.y.n) as i64, (xy % g.y.n) as i64);
                    let mut h = 0;
                    while h < cap {
                        let r = h + 1;
                        let (x0, x1) = ((ix - r).max(0), (ix + r).min(nx - 1));
                        let (y0, y1) = ((iy - r).max(0), (iy + r).min(ny - 1));
                        let same = (x0..=x1).all(|jx| {
                            (y0..=y1)
                                .filter(|&jy| (jx - ix).abs() == r || (jy - iy).abs() == r)
                                .all(|jy| bits(jx, jy) == bits(ix, iy))
                        });
                        if !same {
                            break;
                        }
                        h = r;
                    }
                    box_faces(ix, iy, h, nx, ny)
                })
                .collect()
        }
        let grid = Grid {
            x: Axis::new(0.0, 130.0, 13),
            y: Axis::new(0.0, 45.0, 9),
            psi: Axis::new(0.0, 360.0, 4),
            rate: Axis::new(-3.0, 3.0, 3),
        };
        let t = hilly();
        let blocked = vec![false; grid.xy_len()];
        for seed in 0..6u64 {
            // Patches of three winds, different per seed; one uniform field.
            let wind: Vec<[f64; 2]> = (0..grid.xy_len() as u64)
                .map(|k| {
                    let v = if seed == 0 {
                        0
                    } else {
                        (k / (seed + 1) * 7 + seed) % 3
                    };
                    [0.2 * v as f64, 0.0]
                })
                .collect();
            let p = Problem::new(
                grid,
                vehicle(),
                Rewards::default(),
                &t,
                &wind,
                (0, 0),
                &blocked,
            )
            .unwrap();
            assert_eq!(same_wind_boxes(&p), by_squares(&p), "seed {seed}");
        }
    }

    #[test]
    fn same_wind_boxes_skip_lookups_without_changing_a_bit() {
        // Large uniform regions with a calm patch, a single odd cell on the edge and a -0.0
        // (== 0.0 but not the same bits): every walk must equal the reference bit for bit.
        let grid = Grid {
            x: Axis::new(-150.0, 150.0, 30),
            y: Axis::new(-150.0, 150.0, 30),
            psi: Axis::new(0.0, 360.0, 12),
            rate: Axis::new(-3.0, 3.0, 5),
        };
        let mut wind = vec![[0.4, 0.0]; grid.xy_len()];
        for ix in 12..17 {
            for iy in 10..14 {
                wind[grid.xy_index(ix, iy)] = [0.0, 0.0];
            }
        }
        wind[grid.xy_index(13, 12)] = [-0.0, 0.0];
        wind[grid.xy_index(0, 20)] = [0.1, -0.3];
        let blocked = vec![false; grid.xy_len()];
        let t = hilly();
        let p = Problem::new(
            grid,
            vehicle(),
            Rewards::default(),
            &t,
            &wind,
            (0, 0),
            &blocked,
        )
        .unwrap();
        let tables = Tables::new(&p);
        // The box of a cell next to the patch stops before it; far cells reach the edge.
        let b = tables.same_wind[grid.xy_index(10, 11)];
        assert_eq!(b[1], 12.0, "{b:?}");
        // Shared walks for 0.4 and the calm patch; the -0.0 cell and the odd one walk alone.
        assert_eq!(tables.walks.len(), 2);
        let far = tables.same_wind[grid.xy_index(25, 25)];
        assert_eq!(far[1], f64::INFINITY, "{far:?}");
        assert_eq!(far[3], f64::INFINITY, "{far:?}");
        for s in 0..grid.len() {
            let c = grid.cell(s);
            let d = tables.xy_displacements(c);
            for (ai, a) in ACTIONS.iter().enumerate() {
                let r = displacement(
                    &p.vehicle,
                    &grid.rate,
                    &|x, y| p.wind_at(x, y),
                    grid.centre(c),
                    *a,
                );
                assert_eq!(d[ai][0].to_bits(), r[0].to_bits(), "{c:?} {a}");
                assert_eq!(d[ai][1].to_bits(), r[1].to_bits(), "{c:?} {a}");
            }
        }
    }

    #[test]
    fn analysis_matches_the_generic_successors_and_rewards() {
        let grid = Grid {
            x: Axis::new(-100.0, 100.0, 20),
            y: Axis::new(-100.0, 100.0, 20),
            psi: Axis::new(90.0, 270.0, 20),
            rate: Axis::new(-3.0, 3.0, 7),
        };
        let wind = vec![[0.4, 0.0]; 400];
        let mut blocked = vec![false; 400];
        blocked[grid.xy_index(17, 10)] = true;
        let t = hilly();
        let p = Problem::new(
            grid,
            vehicle(),
            Rewards::default(),
            &t,
            &wind,
            (0, 9),
            &blocked,
        )
        .unwrap();
        let tables = Tables::new(&p);
        let c = [19, 10, 10, 3];
        let an = tables.analyse(c, 0).unwrap();
        let reference = successors(&grid, c, an.d);
        assert_eq!(an.outcomes.len(), reference.len());
        for ((o, w, _), (l, q)) in an.outcomes.iter().zip(&reference) {
            assert!((w - q).abs() < 1e-12);
            match (o, l) {
                (Outcome::Out, Landing::Out) => {}
                (Outcome::Cell { cell, .. } | Outcome::Obstacle(cell), Landing::Cell(c2)) => {
                    assert_eq!(cell, c2)
                }
                other => panic!("mismatch {other:?}"),
            }
        }
        // Heading 184.5° at 1 m/s against 0.4 m/s: D_x = 20 cos(184.5°) + 8 ≈ -11.94, so
        // some mass lands in the obstacle cell (17, 10).
        assert!(an
            .outcomes
            .iter()
            .any(|o| matches!(o.0, Outcome::Obstacle([17, 10, ..]))));
        let expected: f64 = an.outcomes.iter().map(|(_, w, r)| w * r).sum();
        let m = tables.xy_move(c, 0);
        assert!((m.reward as f64 - expected).abs() < 1e-6);
    }

    /// The sweep reads without bounds checks, relying on every built move's targets being
    /// in the padded array and within reach; the check of that invariant (which debug builds
    /// run on every build) must hold for a built model and fail for a broken one.
    #[test]
    fn built_moves_keep_the_sweep_invariant_and_broken_ones_fail_it() {
        let grid = Grid {
            x: Axis::new(0.0, 60.0, 6),
            y: Axis::new(0.0, 30.0, 3),
            psi: Axis::new(-45.0, 45.0, 3),
            rate: Axis::new(-1.0, 1.0, 2),
        };
        let wind = vec![[0.3, 0.1]; 18];
        let blocked = vec![false; 18];
        let t = hilly();
        let p = Problem::new(
            grid,
            vehicle(),
            Rewards::default(),
            &t,
            &wind,
            (0, 1),
            &blocked,
        )
        .unwrap();
        let model = Model::build(&p);
        assert!(model.moves_in_bounds());
        assert!(model.reach_rows() >= 1, "20 m moves over 10 m rows");
        let l = model.layout;
        // Lower target x cell 6 (beyond the border beside x cell 5), y cell 3 (beyond the
        // border beside y cell 2), an index past the array, and one inside a cell's block.
        let own = l.cell_start(0, 0) as i64;
        for base in [l.cell_start(6, 0), l.cell_start(0, 3), u32::MAX as usize, 1] {
            let mut bad = model.clone();
            bad.moves.shapes_mut(0)[5].rel = (base as i64 - own) as i32;
            assert!(
                !bad.moves_in_bounds(),
                "move to {:?} accepted",
                l.cell_of_start(base)
            );
        }
        // A move longer than the reach would let Gauss-Seidel blocks race.
        let mut bad = model.clone();
        bad.reach_rows = 0;
        assert!(!bad.moves_in_bounds());
    }
}
