//! PURE: the resources `leeway plan` will need, computed from a mission's values alone,
//! before anything is allocated: the bytes of every table the planner holds ([`Item`]) and the
//! steps of every loop whose length the mission's values set ([`Work`]), each with the mission
//! keys that make it. `leeway check` prints it; `check`, `plan` and the daemon refuse a mission
//! beyond the memory budget (`--max-memory`, [`DEFAULT_MAX_MEMORY`]) or [`MAX_WORK`], naming
//! the keys and what would fit ([`Refusal`]).
//!
//! A mission that parses may still ask for absurd amounts: a period of 10⁹ s is 2·10⁹
//! sub-steps per state and action, an area 10⁷ m wide is 10⁷ wind samples per cell, a grid of
//! 10⁸ states is 5 GB of transitions. None of that is in the syntax; all of it is in what the
//! values imply, so it is counted here from the values.
//!
//! The budget is an open list: each table is an [`Item`] `{ what, keys, bytes }`, and a new
//! source of memory (a wind mesh, a finer terrain) is one more item. Bytes are counted as the
//! planner allocates them ([`crate::mdp::model`], [`crate::mdp::solve`], [`crate::policy`]),
//! and summed: the sum bounds the peak (some tables are freed before others are made).

use super::{Mission, Obstacle, Rewards, Vehicle};
use crate::grid::Grid;
use crate::mdp::displacement::MAX_SUBSTEP_S;
use crate::mdp::model::{CONSTANT_WALK_BYTES, YAW_MASS_BYTES};
use crate::mdp::move_table::XyShape;
use crate::mdp::stencil::YawStencil;
use crate::mdp::{model::YawMove, SolverSettings};
use crate::terrain::Terrain;
use crate::wind::WindRule;
use std::fmt::Write;
use std::mem::size_of;

/// The memory budget unless one is given (`--max-memory`, the daemon's `max_memory`): 4 GiB,
/// what a companion computer (a 4 GB Raspberry Pi) or a laptop can give one process. The
/// paper's mission needs 6 MB.
pub const DEFAULT_MAX_MEMORY: u64 = 4 << 30;

/// The most loop steps a plan may take (sub-step walks, backups, wind scans, samples), in
/// total: 10¹⁰, a minute or so of two cores (a step is a few nanoseconds), about what a grid
/// of 10⁷ states takes. The paper's mission takes 5·10⁷. Beyond it a mission is refused as
/// one that would not finish in reasonable time.
pub const MAX_WORK: u64 = 10_000_000_000;

/// One table the plan holds: what it is, the mission keys whose values size it, its bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub what: String,
    pub keys: Vec<String>,
    pub bytes: u64,
}

/// One loop the plan runs: what it is, the mission keys whose values set its length, its
/// steps.
#[derive(Debug, Clone, PartialEq)]
pub struct Work {
    pub what: String,
    pub keys: Vec<String>,
    pub steps: u64,
}

/// Everything a plan needs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Budget {
    pub items: Vec<Item>,
    pub work: Vec<Work>,
}

/// What planning is asked to do: the mission's values the budget reads.
#[derive(Debug, Clone, Copy)]
pub struct Plan<'a> {
    pub grid: Grid,
    pub vehicle: Vehicle,
    pub rewards: Rewards,
    /// The planning wind's rule (the mission's, or `--wind`).
    pub wind: WindRule,
    pub obstacles: &'a [Obstacle],
    /// Hills of an analytic terrain (each height sums them); 0 for a raster.
    pub hills: usize,
    /// The terrain's sample spacing (a raster's cell), which the terrain wind rule samples at
    /// when finer than 1 m.
    pub resolution: Option<f64>,
    pub max_sweeps: u32,
    /// Jacobi sweeps keep one more value array.
    pub jacobi: bool,
    /// The number type of the solver's value arrays.
    pub values: crate::mdp::solve::Values,
}

/// Why a plan is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error(
        "planning needs {} of memory, more than the budget of {} (--max-memory, or \
         `max_memory` in the daemon's config); most of it: {}; {}",
        human(*needs), human(*max), largest_items(items), fit_or_keys(fit.as_deref(), items)
    )]
    Memory {
        needs: u64,
        max: u64,
        items: Vec<Item>,
        fit: Option<String>,
    },
    #[error(
        "planning takes {} loop steps, more than the {} a plan may take (more would not \
         finish in reasonable time); most of them: {}; {}",
        count(*steps), count(*max), largest_work(work), fit_or_work_keys(fit.as_deref(), work)
    )]
    Work {
        steps: u64,
        max: u64,
        work: Vec<Work>,
        fit: Option<String>,
    },
}

/// `v` as a whole count, saturating at `u64::MAX` (and 0 for NaN).
fn sat(v: f64) -> u64 {
    if v >= u64::MAX as f64 {
        u64::MAX
    } else if v > 0.0 {
        v.ceil() as u64
    } else {
        0
    }
}

fn keys(k: &[&str]) -> Vec<String> {
    k.iter().map(|s| s.to_string()).collect()
}

const GRID_N: [&str; 4] = ["grid.x.n", "grid.y.n", "grid.psi.n", "grid.rate.n"];

/// Value iteration's sweeps to reach ε, bounded: after sweep `k ≥ 1` from `V = 0` the residual
/// is at most `γ^(k-1) R` (`R` the largest reward magnitude: a contraction by γ in the sup
/// norm, Jacobi or Gauss-Seidel), so `k = 2 + ln(ε/R)/ln γ` sweeps reach it; never more than
/// the sweep limit.
pub fn sweeps_needed(r: &Rewards, max_sweeps: u32) -> f64 {
    let big = [r.goal, r.out, r.obstacle, r.steep]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let limit = f64::from(max_sweeps.max(1));
    if big == 0.0 || r.gamma <= 0.0 || big <= r.epsilon {
        return 2.0f64.min(limit);
    }
    let k = 2.0 + ((r.epsilon / big).ln() / r.gamma.ln()).max(0.0).floor();
    if k.is_finite() {
        k.min(limit)
    } else {
        limit
    }
}

impl Budget {
    /// The planner's tables and loops for `plan` (the terrain's own heights are not here:
    /// [`terrain_items`]).
    pub fn planner(p: &Plan) -> Budget {
        let s = Shape::of(p);
        let mut items = planner_items(p, &s);
        let mut work = planner_work(p, &s);
        let Shape {
            xy, states, hills, ..
        } = s;
        let f = size_of::<f64>() as f64;
        if p.rewards.steep_rule.uses_climb() {
            items.push(Item {
                what: "climb demand per state and action".into(),
                keys: keys(&[
                    "rewards.steep_rule",
                    "grid.x.n",
                    "grid.y.n",
                    "grid.psi.n",
                    "grid.rate.n",
                ]),
                bytes: sat(states * 3.0 * f),
            });
        }
        if let WindRule::Terrain { .. } = p.wind {
            let samples = line_samples(p);
            items.push(Item {
                what: "terrain wind rule: heights along one wind line".into(),
                keys: keys(&[
                    "wind.rule",
                    "grid.x.lo",
                    "grid.x.hi",
                    "grid.y.lo",
                    "grid.y.hi",
                ]),
                bytes: sat(samples * f),
            });
            work.push(Work {
                what: "terrain wind rule: heights along the wind through each x-y cell".into(),
                keys: keys(&["wind.rule", "grid.x", "grid.y", "terrain.hills"]),
                steps: sat(xy * samples * hills),
            });
        }
        Budget { items, work }
    }

    /// The budget of planning `m` under `rule` (its own wind when `None`) with `settings`:
    /// the planner's tables and the terrain's heights.
    pub fn of_mission(m: &Mission, rule: Option<&WindRule>, settings: &SolverSettings) -> Budget {
        let mut b = Budget::planner(&Plan::of(m, rule, settings));
        b.items.extend(terrain_items(&m.terrain));
        b
    }

    /// Bytes of all items (saturating).
    pub fn bytes(&self) -> u64 {
        self.items
            .iter()
            .fold(0u64, |s, i| s.saturating_add(i.bytes))
    }

    /// Steps of all loops (saturating).
    pub fn steps(&self) -> u64 {
        self.work
            .iter()
            .fold(0u64, |s, w| s.saturating_add(w.steps))
    }

    /// Whether it is within `max_memory` bytes and [`MAX_WORK`] steps.
    pub fn fits(&self, max_memory: u64) -> bool {
        self.bytes() <= max_memory && self.steps() <= MAX_WORK
    }

    /// `Ok` within `max_memory` and [`MAX_WORK`], else the refusal with its largest items
    /// and, when `plan` is given, a grid that would fit.
    pub fn check(&self, max_memory: u64, plan: Option<&Plan>) -> Result<(), Refusal> {
        self.check_within(max_memory, MAX_WORK, plan)
    }

    /// [`Budget::check`] with a step limit of `max_steps` instead of [`MAX_WORK`] (tests and
    /// fuzzing plan within far less).
    pub fn check_within(
        &self,
        max_memory: u64,
        max_steps: u64,
        plan: Option<&Plan>,
    ) -> Result<(), Refusal> {
        let extra = self.bytes().saturating_sub(self.planner_bytes(plan));
        let fit = || plan.and_then(|p| what_fits(p, extra, max_memory, max_steps));
        if self.bytes() > max_memory {
            return Err(Refusal::Memory {
                needs: self.bytes(),
                max: max_memory,
                items: sorted(&self.items, |i| i.bytes),
                fit: fit(),
            });
        }
        if self.steps() > max_steps {
            return Err(Refusal::Work {
                steps: self.steps(),
                max: max_steps,
                work: sorted(&self.work, |w| w.steps),
                fit: fit(),
            });
        }
        Ok(())
    }

    /// Bytes of the planner's own items (those [`Budget::planner`] makes from `plan`).
    fn planner_bytes(&self, plan: Option<&Plan>) -> u64 {
        plan.map_or(0, |p| Budget::planner(p).bytes())
    }

    /// The table `leeway check` prints: every item and loop with its size and keys, the
    /// totals against the limits.
    pub fn table(&self, max_memory: u64) -> String {
        let mut s = String::from("  memory\n");
        for i in &self.items {
            let _ = writeln!(
                s,
                "  {:>10}  {}  [{}]",
                human(i.bytes),
                i.what,
                i.keys.join(", ")
            );
        }
        let _ = writeln!(
            s,
            "  {:>10}  in all, of a budget of {} (--max-memory)",
            human(self.bytes()),
            human(max_memory)
        );
        s.push_str("  loop steps\n");
        for w in &self.work {
            let _ = writeln!(
                s,
                "  {:>10}  {}  [{}]",
                count(w.steps),
                w.what,
                w.keys.join(", ")
            );
        }
        let _ = writeln!(
            s,
            "  {:>10}  in all, of at most {}",
            count(self.steps()),
            count(MAX_WORK)
        );
        s
    }
}

impl<'a> Plan<'a> {
    /// What planning `m` under `rule` (its own when `None`) with `settings` is asked to do.
    pub fn of(m: &'a Mission, rule: Option<&WindRule>, settings: &SolverSettings) -> Self {
        let (hills, resolution) = match &m.terrain {
            Terrain::Analytic(t) => (t.hills.len(), None),
            Terrain::Raster(r) => (0, Some(r.cell_size())),
        };
        Plan {
            grid: m.grid,
            vehicle: m.vehicle,
            rewards: m.rewards,
            wind: *rule.unwrap_or(&m.wind),
            obstacles: &m.obstacles,
            hills,
            resolution,
            max_sweeps: settings.max_sweeps,
            jacobi: matches!(settings.scheme, crate::mdp::Scheme::Jacobi),
            values: settings.values,
        }
    }
}

/// The counts the planner's tables and loops grow with, from a plan's grid and vehicle.
#[derive(Debug, Clone, Copy)]
struct Shape {
    nx: f64,
    ny: f64,
    npsi: f64,
    nrate: f64,
    /// x-y cells.
    xy: f64,
    states: f64,
    /// (psi, rate) pairs.
    lanes: f64,
    /// States with a ring of ghost cells round the x-y plane.
    padded: f64,
    /// Sub-steps of one period's walk.
    substeps: f64,
    /// Hills summed per terrain height (at least one).
    hills: f64,
}

impl Shape {
    fn of(p: &Plan) -> Shape {
        let g = &p.grid;
        let (nx, ny, npsi, nrate) = (g.x.n as f64, g.y.n as f64, g.psi.n as f64, g.rate.n as f64);
        let xy = nx * ny;
        let lanes = npsi * nrate;
        Shape {
            nx,
            ny,
            npsi,
            nrate,
            xy,
            states: xy * npsi * nrate,
            lanes,
            padded: (nx + 2.0) * (ny + 2.0) * lanes,
            substeps: (p.vehicle.period_s / MAX_SUBSTEP_S).ceil().max(1.0),
            hills: (p.hills as f64).max(1.0),
        }
    }
}

/// The planner's tables that every plan has, in the order it builds them.
fn planner_items(p: &Plan, s: &Shape) -> Vec<Item> {
    let Shape {
        nx,
        ny,
        npsi,
        nrate,
        xy,
        states,
        lanes,
        padded,
        substeps,
        ..
    } = *s;
    let f = size_of::<f64>() as f64;
    vec![
        Item {
            // At most one block per x-y cell (a wind where every cell differs shares
            // none), and two block indices per cell.
            what: "transitions: x-y targets and expected reward per state and action".into(),
            keys: keys(&GRID_N),
            bytes: sat(states * 3.0 * (size_of::<XyShape>() + size_of::<f32>()) as f64 + xy * 8.0),
        },
        Item {
            what: format!(
                "value iteration: V and U per action{}, padded, in {}, and the actions",
                if p.jacobi { " and the previous V" } else { "" },
                p.values
            ),
            keys: keys(&GRID_N),
            bytes: sat(
                padded * p.values.bytes() as f64 * if p.jacobi { 5.0 } else { 4.0 } + states,
            ),
        },
        Item {
            what: "policy: values and actions, then the encoded file".into(),
            keys: keys(&GRID_N),
            bytes: sat(2.0 * (states * 9.0 + xy * 17.0)),
        },
        Item {
            what: "sub-step advances per (psi, rate, action) over the period".into(),
            keys: keys(&["grid.psi.n", "grid.rate.n", "vehicle.period_s"]),
            bytes: sat(lanes * 3.0 * substeps * 2.0 * f),
        },
        Item {
            what: "yaw moves and stencils per (psi, rate, action)".into(),
            keys: keys(&["grid.psi.n", "grid.rate.n"]),
            bytes: sat(lanes * 3.0 * (size_of::<YawMove>() + YAW_MASS_BYTES) as f64
                + nrate * 3.0 * size_of::<YawStencil>() as f64),
        },
        Item {
            what: "climb angles and limits per (x-y cell, psi)".into(),
            keys: keys(&["grid.x.n", "grid.y.n", "grid.psi.n"]),
            bytes: sat(xy * npsi * (f + size_of::<Option<f64>>() as f64)),
        },
        Item {
            // The designated wind three times (designation, the mission's tables, the
            // model's), obstacles, kinds, steadiness, same-wind boxes, shared walks
            // index; per shared wind (a rule gives two at most) a summed-area table and
            // the walks of every lane.
            what: "per x-y cell: designated wind, obstacles, same-wind boxes, shared walks".into(),
            keys: keys(&GRID_N),
            bytes: sat(xy * (3.0 * 2.0 * f + 3.0 + 4.0 * f + 8.0)
                + 2.0 * ((nx + 1.0) * (ny + 1.0) * 4.0 + lanes * 3.0 * CONSTANT_WALK_BYTES as f64)),
        },
    ]
}

/// The planner's loops, in the order it runs them; the climb demand's when the steep rule
/// reads it.
fn planner_work(p: &Plan, s: &Shape) -> Vec<Work> {
    let Shape {
        npsi,
        xy,
        states,
        substeps,
        hills,
        ..
    } = *s;
    let mut work = vec![
        Work {
            what: "transitions: sub-step walks per state and action".into(),
            keys: keys(&[
                "grid.x.n",
                "grid.y.n",
                "grid.psi.n",
                "grid.rate.n",
                "vehicle.period_s",
            ]),
            steps: sat(states * 3.0 * substeps),
        },
        Work {
            what: "value iteration: backups per state and action until epsilon".into(),
            keys: keys(&[
                "grid.x.n",
                "grid.y.n",
                "grid.psi.n",
                "grid.rate.n",
                "solver.gamma",
                "solver.epsilon",
                "rewards",
            ]),
            steps: sat(states * 3.0 * sweeps_needed(&p.rewards, p.max_sweeps)),
        },
        Work {
            what: "wind scans round each x-y cell within one action's reach".into(),
            keys: keys(&[
                "grid.x",
                "grid.y",
                "vehicle.period_s",
                "vehicle.v_x0",
                "wind.speed",
            ]),
            steps: sat(xy * reach_scans(p)),
        },
        Work {
            what: "climb angles: terrain gradients per x-y cell".into(),
            keys: keys(&["grid.x.n", "grid.y.n", "grid.psi.n", "terrain.hills"]),
            steps: sat(xy * (4.0 * hills + npsi)),
        },
        Work {
            what: "obstacles against every x-y cell".into(),
            keys: keys(&["obstacles", "grid.x.n", "grid.y.n"]),
            steps: sat(xy * obstacle_edges(p.obstacles)),
        },
    ];
    if p.rewards.steep_rule.uses_climb() {
        work.push(Work {
            what: "climb demand: ground heights along every walk".into(),
            keys: keys(&[
                "rewards.steep_rule",
                "grid",
                "vehicle.period_s",
                "terrain.hills",
            ]),
            steps: sat(states * 3.0 * (substeps + 1.0) * 2.0 * hills),
        });
    }
    work
}

/// The terrain's heights as the planner holds them: a raster's lattice (and, read from a
/// georeferenced file, the window of pixels decoded to resample it).
pub fn terrain_items(t: &Terrain) -> Vec<Item> {
    let Terrain::Raster(r) = t else {
        return Vec::new();
    };
    let (rows, cols) = r.shape();
    let mut v = vec![Item {
        what: format!("terrain heights: {rows} x {cols} lattice"),
        keys: keys(&["terrain.file", "grid.x", "grid.y"]),
        bytes: sat(rows as f64 * cols as f64 * 8.0),
    }];
    if let Some(g) = r.georef() {
        v.push(Item {
            what: format!("raster pixels decoded to resample ({} pixels)", g.read),
            keys: keys(&["terrain.file", "site", "grid.x", "grid.y"]),
            bytes: sat(g.read as f64 * 8.0),
        });
    }
    v
}

/// The wind cells scanned round one x-y cell (`mdp::model`): the steadiness check (the box of
/// one action's reach `T (|v_x0| + |fx| + |fy|)`, a cell more each side) and the same-wind
/// box grown ring by ring up to that reach plus two cells, or until it covers the grid: ring
/// `r` has two rows of at most `min(2r + 1, ny)` cells (while `r < nx`) and two columns of at
/// most `min(2r + 1, nx)` (while `r < ny`).
fn reach_scans(p: &Plan) -> f64 {
    let g = &p.grid;
    let d = crate::wind::unit_towards(p.wind.towards_deg());
    let fmax = p.wind.speed() * (d[0].abs() + d[1].abs());
    let reach = p.vehicle.period_s * (p.vehicle.v_x0.abs() + fmax);
    let (nx, ny) = (g.x.n as f64, g.y.n as f64);
    let side = |w: f64, n: f64| (2.0 * reach / w + 3.0).min(n);
    let steady = side(g.x.width(), nx) * side(g.y.width(), ny);
    let cap = ((reach / g.x.width().min(g.y.width())).ceil() + 2.0).min(nx.max(ny));
    let across = (2.0 * cap + 1.0).min(nx.max(ny));
    let rings = 2.0 * cap.min(nx) * across.min(ny) + 2.0 * cap.min(ny) * across.min(nx);
    steady + rings
}

/// Samples along one wind line through the area: at most its diagonal over the sample step
/// (1 m, or a finer raster's cell), and the ends.
fn line_samples(p: &Plan) -> f64 {
    let step = match p.resolution {
        Some(r) if r > 0.0 && r < crate::wind::designated::SAMPLE_STEP => r,
        _ => crate::wind::designated::SAMPLE_STEP,
    };
    p.grid.x.span().hypot(p.grid.y.span()) / step + 2.0
}

/// The cost of testing one cell against every obstacle: one per circle, an edge per
/// polygon vertex.
fn obstacle_edges(obstacles: &[Obstacle]) -> f64 {
    obstacles
        .iter()
        .map(|o| match o {
            Obstacle::Circle { .. } => 1.0,
            Obstacle::Polygon { vertices } => vertices.len() as f64,
        })
        .sum()
}

/// A copy of `v`, largest first by `key`.
fn sorted<T: Clone>(v: &[T], key: impl Fn(&T) -> u64) -> Vec<T> {
    let mut v = v.to_vec();
    v.sort_by_key(|t| std::cmp::Reverse(key(t)));
    v
}

/// The grid that would fit: the x-y cells scaled down together (then the ψ and ψ̇ cells
/// too, then the period) until the planner's items plus `extra` bytes fit `max_memory` and
/// `max_steps`; `None` when nothing this search tries fits.
fn what_fits<'a>(p: &Plan<'a>, extra: u64, max_memory: u64, max_steps: u64) -> Option<String> {
    let fits = |q: &Plan| {
        let b = Budget::planner(q);
        b.bytes().saturating_add(extra) <= max_memory && b.steps() <= max_steps
    };
    let scaled = |n: usize, s: f64| ((n as f64 * s).floor() as usize).clamp(1, n);
    let with = |s: f64, all: bool| {
        let mut q = *p;
        q.grid.x.n = scaled(p.grid.x.n, s);
        q.grid.y.n = scaled(p.grid.y.n, s);
        if all {
            q.grid.psi.n = scaled(p.grid.psi.n, s);
            q.grid.rate.n = scaled(p.grid.rate.n, s);
        }
        q
    };
    // The largest scale in (0, 1] that fits, by bisection (fits is monotone in the scale).
    let largest = |make: &dyn Fn(f64) -> Plan<'a>| -> Option<Plan<'a>> {
        if !fits(&make(0.0)) {
            return None;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if fits(&make(mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(make(lo))
    };
    let g = &p.grid;
    if let Some(q) = largest(&|s| with(s, false)) {
        return Some(format!(
            "would fit with grid.x.n = {} and grid.y.n = {} (now {} and {})",
            q.grid.x.n, q.grid.y.n, g.x.n, g.y.n
        ));
    }
    if let Some(q) = largest(&|s| with(s, true)) {
        return Some(format!(
            "would fit with grid.x.n, y.n, psi.n, rate.n = {}, {}, {}, {} (now {}, {}, {}, {})",
            q.grid.x.n, q.grid.y.n, q.grid.psi.n, q.grid.rate.n, g.x.n, g.y.n, g.psi.n, g.rate.n
        ));
    }
    let period = |s: f64| {
        let mut q = with(0.0, true);
        q.vehicle.period_s = p.vehicle.period_s * s.max(1e-300);
        q
    };
    largest(&period).map(|q| {
        format!(
            "would fit only with a 1 x 1 x 1 x 1 grid and vehicle.period_s <= {} (now {})",
            q.vehicle.period_s, p.vehicle.period_s
        )
    })
}

fn largest_items(items: &[Item]) -> String {
    listed(items.iter().map(|i| (human(i.bytes), &i.what, &i.keys)))
}

fn largest_work(work: &[Work]) -> String {
    listed(work.iter().map(|w| (count(w.steps), &w.what, &w.keys)))
}

/// The first three `(size, what, keys)` rows, `; `-separated.
fn listed<'a>(rows: impl Iterator<Item = (String, &'a String, &'a Vec<String>)>) -> String {
    rows.take(3)
        .map(|(size, what, keys)| format!("{size} {what} [{}]", keys.join(", ")))
        .collect::<Vec<_>>()
        .join("; ")
}

fn fit_or_keys(fit: Option<&str>, items: &[Item]) -> String {
    fit_or(fit, items.first().map(|i| &i.keys))
}

fn fit_or_work_keys(fit: Option<&str>, work: &[Work]) -> String {
    fit_or(fit, work.first().map(|w| &w.keys))
}

/// What would fit, or the keys of the largest row when no smaller grid does.
fn fit_or(fit: Option<&str>, keys: Option<&Vec<String>>) -> String {
    match fit {
        Some(f) => f.to_string(),
        None => format!(
            "no smaller grid fits: change {}",
            keys.map_or(String::new(), |k| k.join(", "))
        ),
    }
}

/// Bytes as a person reads them: `812 B`, `6.1 MiB`, `4 GiB`.
pub fn human(bytes: u64) -> String {
    const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else if v.fract() == 0.0 {
        format!("{v} {}", UNITS[u])
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// A count: `56000`, or `6.7e7` when large.
fn count(n: u64) -> String {
    if n < 1_000_000 {
        n.to_string()
    } else {
        format!("{:.1e}", n as f64)
    }
}

/// A byte size as given to `--max-memory` or `max_memory`: a whole number of bytes, or with a
/// suffix K, M, G, T (powers of 1024; `KiB`, `MB` and the like read the same).
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let digits = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(digits);
    let v: f64 = num.parse().map_err(|_| {
        format!("{s:?} is not a size: expected bytes, or a number and K, M, G or T")
    })?;
    let shift = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 0,
        "K" | "KB" | "KIB" => 10,
        "M" | "MB" | "MIB" => 20,
        "G" | "GB" | "GIB" => 30,
        "T" | "TB" | "TIB" => 40,
        _ => {
            return Err(format!(
                "{s:?} has unit {unit:?}: expected K, M, G or T (powers of 1024)"
            ))
        }
    };
    let bytes = v * (1u64 << shift) as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("{s:?} is not a size between 1 byte and 16 EiB"));
    }
    Ok(bytes as u64)
}

#[cfg(test)]
mod tests;
