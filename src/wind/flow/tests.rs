use super::initial::log_profile;
use super::mesh::tests::grid;
use super::*;
use crate::grid::Axis;
use crate::terrain::AnalyticTerrain;

fn settings() -> FlowSettings {
    FlowSettings {
        roughness_m: DEFAULT_ROUGHNESS_M,
        reference_agl: 5.0,
        cruise_agl: 5.0,
        profile_datum: ProfileDatum::Local,
    }
}

/// A round Gaussian hill of `height` m and standard deviation `sigma` m at the origin.
struct Gaussian {
    height: f64,
    sigma: f64,
}
impl HeightMap for Gaussian {
    fn height(&self, x: f64, y: f64) -> f64 {
        self.height * (-(x * x + y * y) / (2.0 * self.sigma * self.sigma)).exp()
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn hill_flow() -> FlowField {
    let hill = Gaussian {
        height: 20.0,
        sigma: 30.0,
    };
    let spec = MeshSpec::for_area(&grid(), &hill, 5.0);
    solve_flow(spec, &hill, [1.0, 0.0], &settings()).unwrap()
}

#[test]
fn flat_ground_gives_back_the_log_profile_level_and_divergence_free() {
    let flat = AnalyticTerrain::flat(12.0);
    let d = crate::wind::unit_towards(30.0);
    let spec = MeshSpec::for_area(&grid(), &flat, 5.0);
    let f = solve_flow(spec, &flat, [0.8 * d[0], 0.8 * d[1]], &settings()).unwrap();
    assert_eq!(f.iterations, 0, "nothing to adjust");
    let m = &f.mesh;
    for (i, j) in [(0, 0), (7, 30), (m.nx() - 1, m.ny() - 1)] {
        let c = m.col(i, j);
        for k in 0..m.nz() {
            let v = f.velocity[m.cell(i, j, k)];
            let want = 0.8 * log_profile(m.centre_agl(c, k), 0.01, 5.0);
            assert!((v[0] - want * d[0]).abs() < 1e-12, "u {v:?} vs {want}");
            assert!((v[1] - want * d[1]).abs() < 1e-12, "v {v:?} vs {want}");
            assert!(v[2].abs() < 1e-12, "w {v:?}");
        }
    }
    assert!(f.fluxes.divergence().iter().all(|d| d.abs() < 1e-12));
    // At the reference height the speed is the free stream's.
    let at = f.at(3.0, -41.0, 5.0);
    assert!(((at[0].hypot(at[1])) - 0.8).abs() < 0.01, "{at:?}");
}

#[test]
fn over_a_gaussian_hill_the_flow_is_divergence_free_and_follows_the_ground() {
    let f = hill_flow();
    let hill = Gaussian {
        height: 20.0,
        sigma: 30.0,
    };
    let profile = initial::Profile {
        z0: 0.01,
        z_ref: 5.0,
        lift: vec![0.0; f.mesh.ground.len()],
    };
    let q0 = initial::initial_fluxes(&f.mesh, [1.0, 0.0], &profile);
    let before = norm(&q0.divergence());
    let after = norm(&f.fluxes.divergence());
    // The initial wind runs into the hill; the adjusted one does not, to the solver's
    // tolerance (recomputed from the fluxes, not CG's own residual).
    assert!(before > 1.0, "{before}");
    assert!(after <= 10.0 * TOLERANCE * before, "{after} vs {before}");
    assert!(f.iterations > 0 && f.relative_residual <= TOLERANCE);
    let speed = |x: f64| {
        let v = f.at(x, 0.0, 5.0);
        v[0].hypot(v[1])
    };
    let upstream = speed(-100.0);
    let crest = speed(0.0);
    assert!(
        crest > 1.15 * upstream,
        "crest {crest} vs upstream {upstream}"
    );
    // Up the windward (south, -x) slope, down the lee; the ground's slope is steepest at
    // one sigma from the top.
    let w = |x: f64| f.at(x, 0.0, 5.0)[2];
    assert!(w(-30.0) > 0.05, "windward w {}", w(-30.0));
    assert!(w(30.0) < -0.05, "lee w {}", w(30.0));
    // Near the ground the flow runs along it: w ≈ u · slope.
    let v = f.at(-30.0, 0.0, 1.0);
    let slope = crate::terrain::gradient(&hill, -30.0, 0.0);
    let along = v[0] * slope[0] + v[1] * slope[1];
    assert!((v[2] - along).abs() < 0.3 * along.abs(), "{v:?} vs {along}");
}

#[test]
fn a_mesh_beyond_the_memory_limit_is_refused_naming_the_keys() {
    let big = Grid {
        x: Axis::new(0.0, 20_000.0, 2000),
        y: Axis::new(0.0, 20_000.0, 2000),
        ..grid()
    };
    let flat = AnalyticTerrain::flat(0.0);
    let spec = MeshSpec::for_area(&big, &flat, 5.0);
    let e = solve_flow(spec, &flat, [1.0, 0.0], &settings()).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, FlowError::TooLarge { .. }), "{text}");
    for key in ["grid.x", "grid.y", "relief", "MiB"] {
        assert!(text.contains(key), "{text}");
    }
    assert!(mesh_bytes(spec.nx, spec.ny, mesh::LAYERS) > MEMORY_LIMIT_BYTES);
}

#[test]
fn mesh_bytes_grows_with_the_mesh_and_counts_every_array() {
    assert_eq!(
        mesh_bytes(1, 1, 1),
        VALUES_PER_CELL * 8 + 27 * PADDED_VECTORS * 8 + 8
    );
    assert_eq!(
        mesh_bytes(10, 10, 20),
        2000 * VALUES_PER_CELL * 8 + 12 * 12 * 22 * PADDED_VECTORS * 8 + 800
    );
    assert_eq!(mesh_bytes(usize::MAX, 2, 2), usize::MAX);
}

#[test]
fn a_solve_that_does_not_converge_says_its_residual_and_iterations() {
    let hill = Gaussian {
        height: 20.0,
        sigma: 30.0,
    };
    let spec = MeshSpec::for_area(&grid(), &hill, 5.0);
    let e = solve_flow_with(spec, &hill, [1.0, 0.0], &settings(), 3).unwrap_err();
    match e {
        FlowError::NotConverged {
            iterations,
            residual,
        } => {
            assert_eq!(iterations, 3);
            assert!(residual > TOLERANCE, "{residual}");
        }
        other => panic!("{other}"),
    }
    let text = solve_flow_with(spec, &hill, [1.0, 0.0], &settings(), 3)
        .unwrap_err()
        .to_string();
    assert!(text.contains("3 conjugate-gradient iterations"), "{text}");
    assert!(text.contains("relative residual"), "{text}");
}

#[test]
fn bad_settings_name_the_key() {
    let flat = AnalyticTerrain::flat(0.0);
    let bad = FlowSettings {
        roughness_m: 0.0,
        ..settings()
    };
    let e = designate_flow(0.4, 0.0, &grid(), &flat, &bad).unwrap_err();
    assert!(e.to_string().contains("wind.roughness_m"), "{e}");
    let bad = FlowSettings {
        reference_agl: 0.001,
        ..settings()
    };
    let e = designate_flow(0.4, 0.0, &grid(), &flat, &bad).unwrap_err();
    assert!(e.to_string().contains("wind.reference_agl"), "{e}");
}

#[test]
fn designated_flow_fills_every_planning_cell_with_its_vertical_part() {
    let hill = Gaussian {
        height: 20.0,
        sigma: 30.0,
    };
    let g = grid();
    let f = designate_flow(0.4, 0.0, &g, &hill, &settings()).unwrap();
    assert_eq!(f.cells().len(), 400);
    assert_eq!(f.vertical().len(), 400);
    // South (upwind) of the top the air rises, north of it it sinks.
    let cell = |x: f64, y: f64| g.xy_index(g.x.index_of(x).unwrap(), g.y.index_of(y).unwrap());
    assert!(f.vertical()[cell(-25.0, 5.0)] > 0.0);
    assert!(f.vertical()[cell(25.0, 5.0)] < 0.0);
    assert_eq!(f.calm_cells(), 0);
}

#[test]
fn the_inflow_datum_lifts_each_column_by_its_height_over_the_upwind_edges_lowest_ground() {
    // Ground rising 0.1 m per metre northwards: for a wind towards north the inlet is the south
    // edge, so each column is lifted by its height over it; towards south the inlet is the
    // north (highest) edge and every lift clamps to 0.
    struct Ramp;
    impl HeightMap for Ramp {
        fn height(&self, x: f64, _y: f64) -> f64 {
            10.0 + 0.1 * x
        }
    }
    let spec = MeshSpec::for_area(&grid(), &Ramp, 5.0);
    let mesh = mesh::Mesh::new(spec, &Ramp).unwrap();
    let south = mesh.ground[mesh.col(0, 0)];
    let north = initial::profile_lift(&mesh, [1.0, 0.0], ProfileDatum::Inflow);
    for (c, g) in mesh.ground.iter().enumerate() {
        assert!((north[c] - (g - south)).abs() < 1e-12, "column {c}");
    }
    assert!(
        initial::profile_lift(&mesh, [-1.0, 0.0], ProfileDatum::Inflow)
            .iter()
            .all(|&l| l == 0.0)
    );
    assert!(
        initial::profile_lift(&mesh, [1.0, 0.0], ProfileDatum::Local)
            .iter()
            .all(|&l| l == 0.0)
    );
    // A wind along y does not make the south edge an inlet: its lift is from the west edge.
    let east = initial::profile_lift(&mesh, [0.0, 1.0], ProfileDatum::Inflow);
    assert_eq!(east.iter().cloned().fold(f64::INFINITY, f64::min), 0.0);
    assert!(east.iter().any(|&l| l > 1.0));
}

#[test]
fn over_a_hill_the_inflow_datum_is_faster_above_the_crest_and_equal_on_flat_ground() {
    let hill = Gaussian {
        height: 20.0,
        sigma: 30.0,
    };
    let inflow = FlowSettings {
        profile_datum: ProfileDatum::Inflow,
        ..settings()
    };
    let solve = |s: &FlowSettings, t: &dyn HeightMap| {
        solve_flow(MeshSpec::for_area(&grid(), t, 5.0), t, [1.0, 0.0], s).unwrap()
    };
    let (local, lifted) = (solve(&settings(), &hill), solve(&inflow, &hill));
    let speed = |f: &FlowField| {
        let v = f.at(0.0, 0.0, 5.0);
        v[0].hypot(v[1])
    };
    // 5 m over a 20 m crest is 25 m over the inlet's ground: ln(2500)/ln(500) = 1.26 times the
    // local profile's start, before the adjustment.
    assert!(
        speed(&lifted) > 1.1 * speed(&local),
        "{} vs {}",
        speed(&lifted),
        speed(&local)
    );
    assert!(lifted.relative_residual <= TOLERANCE);
    let flat = AnalyticTerrain::flat(3.0);
    assert_eq!(
        solve(&settings(), &flat).velocity,
        solve(&inflow, &flat).velocity
    );
}
