use super::*;
use crate::mdp::solve::SolverSettings;
use std::path::Path;

fn paper() -> Mission {
    crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap()
}

fn settings() -> SolverSettings {
    SolverSettings::new(1e-6)
}

#[test]
fn the_paper_mission_fits_and_its_items_are_the_planners_tables() {
    let m = paper();
    let b = Budget::of_mission(&m, None, &settings());
    let moves = &b.items[0];
    assert_eq!(moves.bytes, 56_000 * 3 * 16 + 400 * 8);
    assert_eq!(moves.keys, GRID_N.map(String::from).to_vec());
    assert!(b.check(DEFAULT_MAX_MEMORY, None).is_ok());
    assert!(b.bytes() < 16 << 20, "{}", human(b.bytes()));
    // The paper's T = 20 s is 40 sub-steps.
    assert_eq!(b.work[0].steps, 56_000 * 3 * 40);
    let table = b.table(DEFAULT_MAX_MEMORY);
    assert!(table.contains("in all, of a budget of 4 GiB"), "{table}");
}

#[test]
fn the_budget_bounds_what_the_built_model_holds() {
    let m = paper();
    let b = Budget::of_mission(&m, None, &settings());
    let model_items: u64 = b
        .items
        .iter()
        .filter(|i| !i.what.starts_with("value iteration") && !i.what.starts_with("policy"))
        .map(|i| i.bytes)
        .sum();
    let mut tables = crate::mdp::MissionTables::new(&m, None).unwrap();
    let heap = |tables: &crate::mdp::MissionTables| {
        let p = crate::mdp::Problem::from_mission(&m, tables).unwrap();
        crate::mdp::Model::build(&p).heap_bytes()
    };
    // The mission's own (terrain) wind shares most cells' moves, so it holds far less.
    let shared = heap(&tables);
    assert!(
        model_items as usize >= shared,
        "budget {model_items} < model {shared}"
    );
    // A wind that differs in every cell shares none: the most a model of this grid holds,
    // and the budget is not wildly more, within a factor of two.
    for (k, f) in tables.wind.iter_mut().enumerate() {
        *f = [0.4 + 1e-4 * k as f64, 0.0];
    }
    let unshared = heap(&tables);
    assert!(unshared > shared);
    assert!(
        model_items as usize >= unshared,
        "budget {model_items} < model {unshared}"
    );
    assert!((model_items as usize) < 2 * unshared);
}

#[test]
fn the_sweep_bound_holds_for_a_solve() {
    let m = paper();
    let r = m.rewards;
    // 2 + floor(ln(1e-6) / ln(0.95)) = 2 + 269.
    assert_eq!(sweeps_needed(&r, 100_000), 271.0);
    assert_eq!(sweeps_needed(&r, 50), 50.0);
    let tables = crate::mdp::MissionTables::new(&m, None).unwrap();
    let p = crate::mdp::Problem::from_mission(&m, &tables).unwrap();
    let model = crate::mdp::Model::build(&p);
    let jacobi = SolverSettings {
        scheme: crate::mdp::Scheme::Jacobi,
        ..settings()
    };
    let s = crate::mdp::ValueIteration::init(&model, jacobi).run(|_, _| {});
    assert!(
        f64::from(s.sweeps) <= sweeps_needed(&r, 100_000),
        "{}",
        s.sweeps
    );
    let zero = Rewards {
        goal: 0.0,
        out: 0.0,
        obstacle: 0.0,
        steep: 0.0,
        ..r
    };
    assert_eq!(sweeps_needed(&zero, 100_000), 2.0);
}

#[test]
fn a_huge_period_is_refused_naming_it_and_what_fits() {
    let mut m = paper();
    m.vehicle.period_s = 1e9;
    let b = Budget::of_mission(&m, None, &settings());
    let plan = Plan::of(&m, None, &settings());
    let e = b.check(DEFAULT_MAX_MEMORY, Some(&plan)).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, Refusal::Memory { .. }), "{text}");
    assert!(
        text.contains("sub-step advances per (psi, rate, action) over the period [grid.psi.n, grid.rate.n, vehicle.period_s]"),
        "{text}"
    );
    assert!(text.contains("vehicle.period_s <= "), "{text}");
    // 1e300 s: counts saturate, nothing overflows.
    m.vehicle.period_s = 1e300;
    let b = Budget::of_mission(&m, None, &settings());
    assert_eq!(b.bytes(), u64::MAX);
    assert!(b.check(u64::MAX - 1, None).is_err());
}

#[test]
fn a_grid_too_big_is_refused_with_a_grid_that_fits() {
    let mut m = paper();
    m.grid.x.n = 3000;
    m.grid.y.n = 3000;
    let plan = Plan::of(&m, None, &settings());
    let b = Budget::planner(&plan);
    let e = b.check(DEFAULT_MAX_MEMORY, Some(&plan)).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("more than the budget of 4 GiB"), "{text}");
    assert!(
        text.contains("transitions: x-y targets and expected reward per state and action [grid.x.n, grid.y.n, grid.psi.n, grid.rate.n]"),
        "{text}"
    );
    let Refusal::Memory { fit: Some(fit), .. } = &e else {
        panic!("{text}")
    };
    // "would fit with grid.x.n = N and grid.y.n = N (now 3000 and 3000)": N fits, N + 1 not.
    let n: usize = fit
        .split("grid.x.n = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{fit}"));
    let with = |k: usize| {
        let mut q = plan;
        q.grid.x.n = k;
        q.grid.y.n = k;
        Budget::planner(&q).fits(DEFAULT_MAX_MEMORY)
    };
    assert!(with(n) && !with(n + 2), "{fit}");
}

#[test]
fn a_terrain_wind_over_an_immense_area_is_refused_by_its_samples() {
    let mut m = paper();
    m.grid.x = crate::grid::Axis::new(-1e300, 1e300, 20);
    m.grid.y = crate::grid::Axis::new(-1e300, 1e300, 20);
    let rule = WindRule::Terrain {
        speed: 0.4,
        towards_deg: 0.0,
    };
    let plan = Plan::of(&m, Some(&rule), &settings());
    let e = Budget::planner(&plan)
        .check(DEFAULT_MAX_MEMORY, Some(&plan))
        .unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("terrain wind rule: heights along one wind line [wind.rule, grid.x.lo"),
        "{text}"
    );
    assert!(
        text.contains("no smaller grid fits: change wind.rule"),
        "{text}"
    );
    // The same area with a uniform wind needs no samples: within memory, but a period that
    // reaches across 1e300 m scans nothing more than the grid.
    let uniform = WindRule::Uniform {
        speed: 0.4,
        towards_deg: 0.0,
    };
    let plan = Plan::of(&m, Some(&uniform), &settings());
    assert!(Budget::planner(&plan)
        .check(DEFAULT_MAX_MEMORY, Some(&plan))
        .is_ok());
}

#[test]
fn sizes_parse_in_powers_of_1024_and_bad_ones_are_named() {
    assert_eq!(parse_bytes("4G"), Ok(4 << 30));
    assert_eq!(parse_bytes("512MiB"), Ok(512 << 20));
    assert_eq!(parse_bytes("1.5k"), Ok(1536));
    assert_eq!(parse_bytes("1000"), Ok(1000));
    assert!(parse_bytes("4X").unwrap_err().contains("unit \"X\""));
    assert!(parse_bytes("lots").is_err());
    assert!(parse_bytes("0").is_err());
    assert_eq!(human(4 << 30), "4 GiB");
    assert_eq!(human(1536), "1.5 KiB");
    assert_eq!(human(812), "812 B");
}
