//! Whole-MDP tests: tiny problems solvable by hand, the fast tables against an explicit 4-D box
//! intersection, the schemes against each other, and the paper's MDP.

use super::climb_demand::is_climb_steep;
use super::displacement::displacement;
use super::model::{CellKind, Model, Tables};
use super::problem::Problem;
use super::reward::{climb_angle, ground_speed, is_steep, max_climb_change};
use super::solve::{solve, Scheme, SolverSettings, Termination};
use super::ACTIONS;
use crate::grid::{Axis, Cell, Grid};
use crate::mission::{Rewards, SteepRule, Vehicle};
use crate::terrain::{gradient, AnalyticTerrain, HeightMap, Hill};
use proptest::prelude::*;
use std::collections::BTreeMap;

fn flat() -> AnalyticTerrain {
    AnalyticTerrain::flat(0.0)
}

/// `Zg = c x²`, a valley whose climb angle changes from cell to cell.
struct Bowl(f64);
impl HeightMap for Bowl {
    fn height(&self, x: f64, _: f64) -> f64 {
        self.0 * x * x
    }
}

/// A 1-D corridor of 4 cells of 10 m along x, goal in cell 0, one heading, one yaw rate.
fn corridor(heading: f64, v_x0: f64, a_h: f64) -> (Grid, Vehicle) {
    let grid = Grid {
        x: Axis::new(0.0, 40.0, 4),
        y: Axis::new(0.0, 10.0, 1),
        psi: Axis::new(heading - 5.0, heading + 5.0, 1),
        rate: Axis::new(-1.0, 1.0, 1),
    };
    let vehicle = Vehicle {
        alpha_deg_s2: 0.0,
        a_h,
        v_x0,
        ..Vehicle::PAPER
    };
    (grid, vehicle)
}

fn tight() -> Rewards {
    Rewards {
        epsilon: 1e-12,
        ..Rewards::default()
    }
}

fn solve_corridor(
    heading: f64,
    v_x0: f64,
    a_h: f64,
    terrain: &dyn HeightMap,
    blocked: &[bool],
    scheme: Scheme,
) -> Vec<f64> {
    let (grid, vehicle) = corridor(heading, v_x0, a_h);
    let wind = vec![[0.0, 0.0]; 4];
    let p = Problem::new(grid, vehicle, tight(), terrain, &wind, (0, 0), blocked).unwrap();
    let model = Model::build(&p);
    let settings = SolverSettings {
        max_sweeps: 10_000,
        scheme,
        ..SolverSettings::new(1e-12)
    };
    let sol = solve(&model, settings);
    assert_eq!(sol.termination, Termination::Converged);
    assert!(
        sol.actions.iter().all(|&a| a == 0),
        "all actions tie: prefer 0"
    );
    sol.values
}

const SCHEMES: [Scheme; 3] = [
    Scheme::Jacobi,
    Scheme::GaussSeidel { blocks: 1 },
    Scheme::GaussSeidel { blocks: 3 },
];

#[test]
fn corridor_of_whole_cell_moves_discounts_the_goal() {
    let g = 0.95;
    for scheme in SCHEMES {
        let v = solve_corridor(180.0, 0.5, 0.02, &flat(), &[false; 4], scheme);
        let expect = [0.0, 1.0, g, g * g];
        for (a, b) in v.iter().zip(expect) {
            assert!((a - b).abs() < 1e-10, "{scheme:?}: {v:?}");
        }
    }
}

#[test]
fn corridor_of_half_cell_moves_in_closed_form() {
    // D = -5 m: half the box enters the next cell, half stays.
    // V1 = 0.5 + 0.5 γ V1; V2 = 0.5 γ V1 + 0.5 γ V2; V3 likewise from V2.
    let g = 0.95;
    let v1 = 0.5 / (1.0 - 0.5 * g);
    let v2 = 0.5 * g * v1 / (1.0 - 0.5 * g);
    let v3 = 0.5 * g * v2 / (1.0 - 0.5 * g);
    for scheme in SCHEMES {
        let v = solve_corridor(180.0, 0.25, 0.02, &flat(), &[false; 4], scheme);
        for (a, b) in v.iter().zip([0.0, v1, v2, v3]) {
            assert!((a - b).abs() < 1e-9, "{scheme:?}: {v:?}");
        }
    }
}

#[test]
fn corridor_away_from_the_goal_ends_out() {
    let g = 0.95;
    let v = solve_corridor(0.0, 0.5, 0.02, &flat(), &[false; 4], Scheme::default());
    for (a, b) in v.iter().zip([0.0, -(g * g), -g, -1.0]) {
        assert!((a - b).abs() < 1e-10, "{v:?}");
    }
}

#[test]
fn corridor_with_an_obstacle_cell() {
    let g = 0.95;
    let v = solve_corridor(
        180.0,
        0.5,
        0.02,
        &flat(),
        &[false, true, false, false],
        Scheme::Jacobi,
    );
    for (a, b) in v.iter().zip([0.0, 0.0, -1.0, -g]) {
        assert!((a - b).abs() < 1e-10, "{v:?}");
    }
}

#[test]
fn corridor_down_a_bowl_is_steep_except_into_the_goal() {
    // Zg = 0.01 x², heading -x: θ(x) = atan(-0.02 x); dθ_max = a_h T / v = 0.001*20/0.5 = 0.04.
    // θ(15) = -0.291, θ(25) = -0.464, θ(35) = -0.611: both moves between free cells are steep.
    let g = 0.95;
    let v = solve_corridor(180.0, 0.5, 0.001, &Bowl(0.01), &[false; 4], Scheme::Jacobi);
    let v2 = -1.0 + g;
    for (a, b) in v.iter().zip([0.0, 1.0, v2, -1.0 + g * v2]) {
        assert!((a - b).abs() < 1e-10, "{v:?}");
    }
    // A generous a_h removes the penalty.
    let v = solve_corridor(180.0, 0.5, 0.02, &Bowl(0.01), &[false; 4], Scheme::Jacobi);
    assert!((v[3] - g * g).abs() < 1e-10, "{v:?}");
}

// ---------------------------------------------------------------------------------------
// The fast tables against an obviously-correct computation.

/// Length of `[a0, a1] ∩ [b0, b1]`.
fn overlap(a0: f64, a1: f64, b0: f64, b1: f64) -> f64 {
    (a1.min(b1) - a0.max(b0)).max(0.0)
}

/// Fraction of the moved interval `[c - w/2 + d, c + w/2 + d]` of cell `i` inside cell `j`,
/// with the axis rule applied: edge cells of a saturating axis reach to infinity; a wrapping
/// axis counts the cell at every multiple of its span.
fn axis_fraction(a: &Axis, i: usize, j: usize, d: f64, rule: &str) -> f64 {
    let w = a.width();
    let (m0, m1) = (a.cell_lo(i) + d, a.cell_lo(i) + w + d);
    let (mut c0, mut c1) = (a.cell_lo(j), a.cell_lo(j) + w);
    match rule {
        "saturate" => {
            if j == 0 {
                c0 = f64::NEG_INFINITY;
            }
            if j == a.n - 1 {
                c1 = f64::INFINITY;
            }
            overlap(m0, m1, c0, c1) / w
        }
        "wrap" => {
            (-3..=3)
                .map(|k| overlap(m0, m1, c0 + k as f64 * a.span(), c1 + k as f64 * a.span()))
                .sum::<f64>()
                / w
        }
        _ => overlap(m0, m1, c0, c1) / w,
    }
}

/// Explicit box intersection over every cell of the grid: `cell -> P`, and P(OUT).
fn reference_transition(p: &Problem, c: Cell, a: i8) -> (BTreeMap<usize, f64>, f64, [f64; 4]) {
    let g = &p.grid;
    let d = displacement(&p.vehicle, &g.rate, &|x, y| p.wind_at(x, y), g.centre(c), a);
    let psi_rule = if g.psi_wraps() { "wrap" } else { "bounded" };
    let mut cells = BTreeMap::new();
    let mut total = 0.0;
    for s in 0..g.len() {
        let t = g.cell(s);
        let v = axis_fraction(&g.x, c[0], t[0], d[0], "bounded")
            * axis_fraction(&g.y, c[1], t[1], d[1], "bounded")
            * axis_fraction(&g.psi, c[2], t[2], d[2], psi_rule)
            * axis_fraction(&g.rate, c[3], t[3], d[3], "saturate");
        if v > 0.0 {
            cells.insert(s, v);
            total += v;
        }
    }
    (cells, 1.0 - total, d)
}

/// Expected immediate reward from the reference transition, recomputing θ and dθ_max.
fn reference_reward(p: &Problem, c: Cell, a: i8, cells: &BTreeMap<usize, f64>, out: f64) -> f64 {
    let g = &p.grid;
    let theta = |t: Cell| {
        let grad = gradient(p.terrain, g.x.centre(t[0]), g.y.centre(t[1]));
        climb_angle(grad, g.psi.centre(t[2]))
    };
    let f = p.wind[g.xy_index(c[0], c[1])];
    let speed = ground_speed(p.vehicle.v_x0, f, g.psi.centre(c[2]));
    let limit = max_climb_change(p.vehicle.a_h, p.vehicle.period_s, speed);
    let rule = p.rewards.steep_rule;
    let climb = is_climb_steep(p, c, a);
    let mut r = out * p.rewards.out;
    for (&s, &w) in cells {
        let t = g.cell(s);
        let xy = g.xy_index(t[0], t[1]);
        r += w * if (t[0], t[1]) == p.goal_xy {
            p.rewards.goal
        } else if p.blocked_xy[xy] {
            p.rewards.obstacle
        } else if rule.judge(is_steep(theta(c), theta(t), limit), climb) {
            p.rewards.steep
        } else {
            0.0
        };
    }
    r
}

/// The distribution the compact model encodes for (s, a), as the sweep applies it (the x-y
/// move and the yaw stencil): cell -> P (absorbing cells included, as the sweep reads them
/// as value 0).
fn model_transition(model: &Model, c: Cell, ai: usize) -> BTreeMap<usize, f64> {
    let g = model.grid();
    let s = g.index(c);
    let m = model.move_of(s, ai);
    let (bx, by) = model.move_cells(&m);
    let st = &model.stencils()[ai * g.rate.n + c[3]];
    // The stencil's pieces: target ψ cell (`None` beyond a bounded axis), rate cell, weight.
    let npsi = g.psi.n as i64;
    let pieces: [(Option<usize>, usize, f64); 4] = std::array::from_fn(|j| {
        let q = c[2] as i64 + i64::from(st.shift) + (j / 2) as i64;
        let q = if g.psi_wraps() {
            Some(q.rem_euclid(npsi) as usize)
        } else {
            (0..npsi).contains(&q).then_some(q as usize)
        };
        (q, st.rates[j % 2] as usize, st.weights[j])
    });
    let mut cells = BTreeMap::new();
    let xs = [(bx, 1.0 - m.fx as f64), (bx + 1, m.fx as f64)];
    let ys = [(by, 1.0 - m.fy as f64), (by + 1, m.fy as f64)];
    for (x, px) in xs {
        for (yy, py) in ys {
            if x < 0 || yy < 0 || x >= g.x.n as i64 || yy >= g.y.n as i64 {
                continue;
            }
            for (q, rate, wq) in pieces {
                let w = px * py * wq;
                if let (Some(q), true) = (q, w > 0.0) {
                    let t = [x as usize, yy as usize, q, rate];
                    *cells.entry(g.index(t)).or_insert(0.0) += w;
                }
            }
        }
    }
    cells
}

fn axis_strategy(max_n: usize) -> impl Strategy<Value = Axis> {
    (-50.0..50.0f64, 1.0..30.0f64, 1..=max_n)
        .prop_map(|(lo, w, n)| Axis::new(lo, lo + w * n as f64, n))
}

#[derive(Debug, Clone)]
struct Case {
    grid: Grid,
    vehicle: Vehicle,
    wind: Vec<[f64; 2]>,
    blocked: Vec<bool>,
    goal: (usize, usize),
    terrain: AnalyticTerrain,
    steep_rule: SteepRule,
}

fn case_strategy() -> impl Strategy<Value = Case> {
    let grid = (
        axis_strategy(4),
        axis_strategy(4),
        (any::<bool>(), 1..7usize, 0.0..360.0f64, 5.0..60.0f64),
        (0.5..4.0f64, 1..5usize),
    )
        .prop_map(
            |(x, y, (wrap, npsi, psi_lo, psi_w), (rate_hi, nrate))| Grid {
                x,
                y,
                psi: if wrap {
                    Axis::new(psi_lo, psi_lo + 360.0, npsi)
                } else {
                    Axis::new(psi_lo, psi_lo + psi_w * npsi as f64, npsi)
                },
                rate: Axis::new(-rate_hi, rate_hi, nrate),
            },
        );
    let vehicle = (
        0.0..0.3f64,
        0.0..0.05f64,
        0.3..30.0f64,
        0.1..2.0f64,
        0.01..0.8f64,
    )
        .prop_map(|(al, ah, t, v, climb)| Vehicle {
            alpha_deg_s2: al,
            a_h: ah,
            period_s: t,
            v_x0: v,
            climb_mps: climb,
            ..Vehicle::PAPER
        });
    (
        grid,
        vehicle,
        any::<u64>(),
        (-40.0..40.0f64, -40.0..40.0f64, 5.0..40.0f64, 1.0..30.0f64),
    )
        .prop_map(|(grid, vehicle, seed, (hx, hy, hr, hh))| {
            use rand::{Rng, SeedableRng};
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            let n = grid.xy_len();
            let calm = rng.random_bool(0.3);
            let wind = (0..n)
                .map(|_| {
                    if calm {
                        [0.0, 0.0]
                    } else {
                        [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)]
                    }
                })
                .collect();
            let blocked = (0..n).map(|_| rng.random_bool(0.15)).collect();
            let goal = (rng.random_range(0..grid.x.n), rng.random_range(0..grid.y.n));
            let steep_rule =
                [SteepRule::Paper, SteepRule::Climb, SteepRule::Both][rng.random_range(0..3)];
            let terrain = AnalyticTerrain {
                base: 0.0,
                slope_x: 0.02,
                slope_y: -0.01,
                x0: 0.0,
                y0: 0.0,
                hills: vec![Hill {
                    name: String::new(),
                    x: hx,
                    y: hy,
                    radius: hr,
                    height: hh,
                }],
            };
            Case {
                grid,
                vehicle,
                wind,
                blocked,
                goal,
                terrain,
                steep_rule,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// The model's factorised tables and folded rewards equal an explicit 4-D box
    /// intersection over all cells (wrapping ψ, saturating ψ̇, OUT, goal, obstacles, steep).
    #[test]
    fn fast_tables_equal_explicit_box_intersection(case in case_strategy()) {
        let rewards = Rewards { steep_rule: case.steep_rule, ..Rewards::default() };
        let p = Problem::new(case.grid, case.vehicle, rewards, &case.terrain,
            &case.wind, case.goal, &case.blocked).unwrap();
        let model = Model::build(&p);
        let g = case.grid;
        for s in 0..g.len() {
            let c = g.cell(s);
            if model.tables.kind[g.xy_index(c[0], c[1])] != CellKind::Free {
                continue;
            }
            for (ai, &a) in ACTIONS.iter().enumerate() {
                let (reference, out, d) = reference_transition(&p, c, a);
                let fast = model_transition(&model, c, ai);
                let an = model.tables.analyse(c, a).unwrap();
                prop_assert_eq!(an.d, d);
                for (k, &w) in &reference {
                    let f = fast.get(k).copied().unwrap_or(0.0);
                    prop_assert!((f - w).abs() < 1e-6, "s {:?} a {} cell {:?}: fast {} reference {}", c, a, g.cell(*k), f, w);
                }
                for (k, &f) in &fast {
                    prop_assert!(reference.contains_key(k) || f < 1e-6, "extra cell {:?} {}", g.cell(*k), f);
                }
                let in_grid: f64 = fast.values().sum();
                prop_assert!((1.0 - in_grid - out).abs() < 1e-6);
                let r = reference_reward(&p, c, a, &reference, out);
                let fast = model.move_of(s, ai).reward;
                prop_assert!((fast as f64 - r).abs() < 1e-5, "reward fast {fast} reference {r}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The shared move table (each distinct x-y cell's worth stored once) gives every
    /// (state, action) bitwise the move its own cell computes, and the solves over it reach
    /// plain value iteration's values; on winds of two classes (as the terrain rule makes,
    /// shared) and of one per cell (shared by none).
    #[test]
    fn shared_move_tables_equal_the_per_state_moves_and_solve_alike(
        case in case_strategy(),
        two_classes: bool,
        seed in 0u64..1000,
    ) {
        let mut case = case;
        if two_classes {
            for (k, f) in case.wind.iter_mut().enumerate() {
                *f = if (k as u64 * 7 + seed).is_multiple_of(3) { [0.0, 0.0] } else { [0.4, 0.1] };
            }
        }
        let eps = 1e-9;
        let rewards = Rewards { steep_rule: case.steep_rule, epsilon: eps, ..Rewards::default() };
        let p = Problem::new(case.grid, case.vehicle, rewards, &case.terrain,
            &case.wind, case.goal, &case.blocked).unwrap();
        let model = Model::build(&p);
        prop_assert!(model.moves_in_bounds());
        let g = case.grid;
        for s in 0..g.len() {
            let c = g.cell(s);
            if model.tables.kind[g.xy_index(c[0], c[1])] != CellKind::Free {
                continue;
            }
            let own = model.tables.xy_moves(c);
            for (ai, (want, _)) in own.iter().enumerate() {
                let got = model.move_of(s, ai);
                prop_assert_eq!(got.base, want.base);
                prop_assert_eq!(got.fx.to_bits(), want.fx.to_bits());
                prop_assert_eq!(got.fy.to_bits(), want.fy.to_bits());
                prop_assert_eq!(got.reward.to_bits(), want.reward.to_bits());
            }
        }
        let naive = naive_values(&model.tables, eps);
        for scheme in SCHEMES {
            let sol = solve(&model, SolverSettings { max_sweeps: 100_000, scheme, ..SolverSettings::new(eps) });
            let worst = sol.values.iter().zip(&naive).map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            // f32 fractions and rewards: error ~1e-7 / (1 - γ).
            prop_assert!(worst < 1e-5, "{:?}: {}", scheme, worst);
        }
    }
}

/// Per action, the (state or terminal, probability, reward) of every outcome.
type OutcomeLists = Vec<Vec<(Option<usize>, f64, f64)>>;

/// Plain Jacobi value iteration over the f64 outcome lists of `Tables::analyse`.
fn naive_values(tables: &Tables, epsilon: f64) -> Vec<f64> {
    let g = tables.grid;
    let lists: Vec<OutcomeLists> = (0..g.len())
        .map(|s| {
            let c = g.cell(s);
            ACTIONS
                .iter()
                .map(|&a| {
                    tables
                        .analyse(c, a)
                        .unwrap()
                        .outcomes
                        .iter()
                        .map(|(o, w, r)| match o {
                            super::Outcome::Cell { cell, .. } => (Some(g.index(*cell)), *w, *r),
                            _ => (None, *w, *r),
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let mut v = vec![0.0; g.len()];
    loop {
        let mut next = vec![0.0; g.len()];
        for s in 0..g.len() {
            let c = g.cell(s);
            if tables.kind[g.xy_index(c[0], c[1])] != CellKind::Free {
                continue;
            }
            next[s] = lists[s]
                .iter()
                .map(|l| {
                    l.iter()
                        .map(|(t, w, r)| w * (r + tables.rewards.gamma * t.map_or(0.0, |t| v[t])))
                        .sum::<f64>()
                })
                .fold(f64::NEG_INFINITY, f64::max);
        }
        let res = next
            .iter()
            .zip(&v)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        v = next;
        if res < epsilon {
            return v;
        }
    }
}

/// The bundled paper scenario (`mission/paper-hills.toml`, the spec's numbers).
fn paper() -> crate::mission::Mission {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/mission/paper-hills.toml");
    crate::mission::load(std::path::Path::new(path)).unwrap()
}

fn paper_terrain() -> crate::terrain::Terrain {
    paper().terrain
}

fn paper_grid() -> Grid {
    paper().grid
}

fn paper_vehicle() -> Vehicle {
    paper().vehicle
}

#[test]
fn fast_solver_matches_naive_value_iteration_on_a_small_windy_grid() {
    let grid = Grid {
        x: Axis::new(-60.0, 60.0, 6),
        y: Axis::new(-60.0, 60.0, 6),
        psi: Axis::new(0.0, 360.0, 8),
        rate: Axis::new(-3.0, 3.0, 3),
    };
    let wind: Vec<[f64; 2]> = (0..36)
        .map(|i| if i % 5 == 0 { [0.0, 0.0] } else { [0.3, 0.1] })
        .collect();
    let mut blocked = vec![false; 36];
    blocked[grid.xy_index(3, 2)] = true;
    let terrain = paper_terrain();
    let eps = 1e-10;
    let r = Rewards {
        epsilon: eps,
        ..Rewards::default()
    };
    let p = Problem::new(grid, paper_vehicle(), r, &terrain, &wind, (0, 3), &blocked).unwrap();
    let model = Model::build(&p);
    let naive = naive_values(&model.tables, eps);
    for scheme in SCHEMES {
        let sol = solve(
            &model,
            SolverSettings {
                max_sweeps: 100_000,
                scheme,
                ..SolverSettings::new(eps)
            },
        );
        let worst = sol
            .values
            .iter()
            .zip(&naive)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // f32 fractions and rewards: error ~1e-7 / (1 - γ).
        assert!(worst < 1e-5, "{scheme:?}: {worst}");
    }
}

#[test]
fn paper_mdp_converges_and_gauss_seidel_reaches_the_jacobi_fixed_point() {
    let grid = paper_grid();
    let wind = vec![[0.4, 0.0]; 400];
    let blocked = vec![false; 400];
    let terrain = paper_terrain();
    let goal = (
        grid.x.index_of(-95.0).unwrap(),
        grid.y.index_of(-5.0).unwrap(),
    );
    let p = Problem::new(
        grid,
        paper_vehicle(),
        Rewards::default(),
        &terrain,
        &wind,
        goal,
        &blocked,
    )
    .unwrap();
    let model = Model::build(&p);
    let eps = Rewards::default().epsilon;
    let jacobi = solve(
        &model,
        SolverSettings {
            max_sweeps: 10_000,
            scheme: Scheme::Jacobi,
            ..SolverSettings::new(eps)
        },
    );
    let gs = solve(&model, SolverSettings::new(eps));
    assert_eq!(jacobi.termination, Termination::Converged);
    assert_eq!(gs.termination, Termination::Converged);
    assert!(
        gs.sweeps < jacobi.sweeps,
        "gs {} jacobi {}",
        gs.sweeps,
        jacobi.sweeps
    );
    let worst = gs
        .values
        .iter()
        .zip(&jacobi.values)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 10.0 * eps, "{worst}");
    let start = grid.index(grid.locate(95.0, 5.0, 180.0, 0.0).unwrap());
    eprintln!(
        "paper MDP, uniform 0.4 m/s: jacobi {} sweeps, gauss-seidel {} sweeps; start I: V = {:.6}, action {}",
        jacobi.sweeps, gs.sweeps, gs.values[start], gs.actions[start]
    );
    assert!(gs.values[start] > 0.0, "the goal is reachable from start I");
    assert!(gs
        .values
        .iter()
        .all(|v| (-1.0 / (1.0 - 0.95) - 1e-9..=1.0).contains(v)));
    // Goal-cell states: value 0, action 0.
    for k in 0..140 {
        let s = grid.index([goal.0, goal.1, k / 7, k % 7]);
        assert_eq!((gs.values[s], gs.actions[s]), (0.0, 0));
    }
}

#[test]
fn gauss_seidel_is_deterministic_whatever_the_thread_count() {
    let grid = Grid {
        x: Axis::new(-120.0, 120.0, 24),
        y: Axis::new(-60.0, 60.0, 6),
        psi: Axis::new(0.0, 360.0, 8),
        rate: Axis::new(-3.0, 3.0, 3),
    };
    let wind: Vec<[f64; 2]> = (0..grid.xy_len())
        .map(|i| if i % 4 == 0 { [0.0, 0.0] } else { [0.3, -0.1] })
        .collect();
    let blocked = vec![false; grid.xy_len()];
    let terrain = paper_terrain();
    let p = Problem::new(
        grid,
        paper_vehicle(),
        Rewards::default(),
        &terrain,
        &wind,
        (1, 2),
        &blocked,
    )
    .unwrap();
    let model = Model::build(&p);
    assert!(
        model.reach_rows() * 2 <= grid.x.n,
        "the grid must have room for several blocks (reach {})",
        model.reach_rows()
    );
    let settings = SolverSettings {
        max_sweeps: 10_000,
        scheme: Scheme::GaussSeidel { blocks: 6 },
        ..SolverSettings::new(1e-6)
    };
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| solve(&model, settings))
    };
    let (one, three) = (on(1), on(3));
    assert_eq!(one.sweeps, three.sweeps);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one.values), bits(&three.values));
    assert_eq!(one.actions, three.actions);
    let jacobi = solve(
        &model,
        SolverSettings {
            scheme: Scheme::Jacobi,
            ..settings
        },
    );
    let worst = one
        .values
        .iter()
        .zip(&jacobi.values)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-5, "{worst}");
}

/// The paper mission's policies under its four planning winds must not move when the planner
/// gets faster: the SHA-256 of the action bytes (`-1` as `0xff`, state-index order) as the
/// planner gave them before the shared constant-wind walks and the precomputed ψ masses (its
/// values were bit-identical too). Plain Jacobi, the reference scheme, gives the same actions
/// and values within 10 ε. If a deliberate change of the model (not of its speed) moves an
/// action, print the new digests here and say why in the commit.
#[test]
fn paper_mission_policies_are_unchanged_and_match_jacobi() {
    use sha2::{Digest, Sha256};
    let m = paper();
    let expected = [
        (
            "uniform:0",
            "4595d6be4547c934981675d1b9441f7f2a4a74652ccf75bdc742b1a7b2b06ec0",
        ),
        (
            "uniform:0.2",
            "fc78e453f1468992c68e611e0efeecfbc8566f63b0f22ac5bef71b019c65d720",
        ),
        (
            "uniform:0.4",
            "b3e334ff7b450dca7adc793973c7d37bf9ad3926f86a19ad4b91e1ae31b86ac5",
        ),
        (
            "terrain:0.4",
            "f341e163f4dbbb5b1ce194a722bae968db6e7be3c1ec2db83a89316dae7dcee3",
        ),
    ];
    for (rule, digest) in expected {
        let t = crate::mdp::MissionTables::new(&m, Some(&rule.parse().unwrap())).unwrap();
        let p = Problem::from_mission(&m, &t).unwrap();
        let model = Model::build(&p);
        let eps = m.rewards.epsilon;
        let gs = solve(&model, SolverSettings::new(eps));
        let bytes: Vec<u8> = gs.actions.iter().map(|&a| a as u8).collect();
        let hex: String = Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(hex, digest, "{rule}: the policy changed");
        let jacobi = solve(
            &model,
            SolverSettings {
                scheme: Scheme::Jacobi,
                ..SolverSettings::new(eps)
            },
        );
        assert_eq!(jacobi.termination, Termination::Converged, "{rule}");
        assert_eq!(gs.actions, jacobi.actions, "{rule}");
        let worst = gs
            .values
            .iter()
            .zip(&jacobi.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 10.0 * eps, "{rule}: {worst}");
    }
}

/// How many (state, action) pairs of free states have a steep successor, per steep rule
/// (paper, climb, both), on a bundled mission with `climb_mps` = 0.25 m/s (the default) and
/// its own planning wind.
fn steep_pairs(mission: &str) -> [usize; 3] {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(mission);
    let mut m = crate::mission::load(&path).unwrap();
    m.vehicle.climb_mps = Vehicle::DEFAULT_CLIMB_MPS;
    [SteepRule::Paper, SteepRule::Climb, SteepRule::Both].map(|rule| {
        m.rewards.steep_rule = rule;
        let t = crate::mdp::MissionTables::new(&m, None).unwrap();
        let p = Problem::from_mission(&m, &t).unwrap();
        let tables = Tables::new(&p);
        let g = tables.grid;
        (0..g.len())
            .filter(|&s| tables.kind[g.xy_index(g.cell(s)[0], g.cell(s)[1])] == CellKind::Free)
            .map(|s| {
                ACTIONS
                    .iter()
                    .filter(|&&a| {
                        tables
                            .analyse(g.cell(s), a)
                            .unwrap()
                            .outcomes
                            .iter()
                            .any(|o| {
                                matches!(o.0, super::Outcome::Cell { steep: true, .. }) && o.1 > 0.0
                            })
                    })
                    .count()
            })
            .sum()
    })
}

/// Of the 167 580 free (state, action) pairs of either mission: on paper-hills the climb
/// check flags about as many as eqs. 12-13 (not the same ones), on maunga-whau five times as
/// many (the cone's flank rises steadily, and eqs. 12-13 see a slope only where it changes).
/// A change of these numbers is a change of the plan: say why in the commit.
#[test]
fn steep_pairs_under_each_rule_on_the_bundled_missions() {
    let paper = steep_pairs("mission/paper-hills.toml");
    let volcano = steep_pairs("mission/maunga-whau.toml");
    assert_eq!(paper, [17_545, 16_470, 21_224], "paper-hills");
    assert_eq!(volcano, [7_118, 37_126, 39_873], "maunga-whau");
}

/// `max |V_f32 - V_f64|` and the number of states whose action differs, on the paper
/// mission's grid (or `grid`) under wind rule `rule`, Gauss-Seidel at the mission's ε.
fn f32_against_f64(rule: &str, grid: Option<Grid>) -> (f64, usize, usize) {
    use super::solve::{solve_with, Values};
    let mut m = paper();
    if let Some(g) = grid {
        m.grid = g;
    }
    let t = crate::mdp::MissionTables::new(&m, Some(&rule.parse().unwrap())).unwrap();
    let p = Problem::from_mission(&m, &t).unwrap();
    let model = Model::build(&p);
    let settings = SolverSettings::new(m.rewards.epsilon);
    let wide = solve_with(&model, settings, Values::F64);
    let narrow = solve_with(&model, settings, Values::F32);
    let default = solve(&model, settings);
    assert!(
        wide.values == default.values && wide.actions == default.actions,
        "F64 is the default solve"
    );
    assert_eq!(narrow.termination, Termination::Converged, "{rule}");
    let worst = wide
        .values
        .iter()
        .zip(&narrow.values)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let moved = wide
        .actions
        .iter()
        .zip(&narrow.actions)
        .filter(|(a, b)| a != b)
        .count();
    (worst, moved, wide.values.len())
}

#[test]
fn f32_values_agree_with_f64_within_1e4_on_the_paper_missions() {
    for rule in ["uniform:0", "uniform:0.4", "terrain:0.4"] {
        let (worst, moved, n) = f32_against_f64(rule, None);
        assert!(worst <= 1e-4, "{rule}: max |dV| {worst}");
        // The f32 values are not the f64 ones (else this test could not tell them apart).
        assert!(worst > 0.0, "{rule}: f32 values identical to f64");
        eprintln!("{rule}: max |dV| {worst:.2e}, {moved} of {n} actions differ");
    }
}

#[test]
fn f32_values_agree_with_f64_within_1e4_on_a_big_wrapping_grid() {
    // The paper mission over 600 m in 10 m cells, heading wrapping: 504 000 states.
    let grid = Grid {
        x: Axis::new(-300.0, 300.0, 60),
        y: Axis::new(-300.0, 300.0, 60),
        psi: Axis::new(0.0, 360.0, 20),
        rate: paper_grid().rate,
    };
    let (worst, moved, n) = f32_against_f64("terrain:0.4", Some(grid));
    assert!(worst <= 1e-4, "max |dV| {worst}");
    eprintln!("big: max |dV| {worst:.2e}, {moved} of {n} actions differ");
}

/// The from-goal sweep order against the default (alternating) on the paper mission under
/// `rule`: (sweeps alternating, sweeps from the goal, max |ΔV|, actions that differ).
fn from_goal_against_alternating(rule: &str) -> (u32, u32, f64, usize) {
    use super::solve::SweepOrder;
    let m = paper();
    let t = crate::mdp::MissionTables::new(&m, Some(&rule.parse().unwrap())).unwrap();
    let p = Problem::from_mission(&m, &t).unwrap();
    let model = Model::build(&p);
    let settings = SolverSettings::new(m.rewards.epsilon);
    let alternating = solve(&model, settings);
    let from_goal = solve(
        &model,
        SolverSettings {
            order: SweepOrder::FromGoal,
            ..settings
        },
    );
    assert_eq!(from_goal.termination, Termination::Converged, "{rule}");
    let worst = alternating
        .values
        .iter()
        .zip(&from_goal.values)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let moved = alternating
        .actions
        .iter()
        .zip(&from_goal.actions)
        .filter(|(a, b)| a != b)
        .count();
    (alternating.sweeps, from_goal.sweeps, worst, moved)
}

/// Sweeps from the goal converge to the default order's fixed point (within 10 ε, as
/// Gauss-Seidel against Jacobi). They are not fewer on this grid (printed: 30 against 20 on
/// `plan_big paper`), which is why the order is opt-in.
#[test]
fn sweeps_from_the_goal_reach_the_same_fixed_point() {
    for rule in ["uniform:0", "uniform:0.4", "terrain:0.4"] {
        let (alternating, from_goal, worst, moved) = from_goal_against_alternating(rule);
        eprintln!(
            "{rule}: {alternating} sweeps alternating, {from_goal} from the goal, max |dV| \
             {worst:.2e}, {moved} actions differ"
        );
        assert!(worst < 10.0 * paper().rewards.epsilon, "{rule}: {worst}");
    }
}
