//! The CFD wind: the case generator's smoke test (writes the OpenFOAM case of the paper
//! mission on a tiny mesh and checks it, without running OpenFOAM), and checks of the bundled
//! field `mission/paper-hills-cfd.vtk` that `leeway-cfd` made with OpenFOAM.

use leeway::terrain::HeightMap;
use leeway_sitl::cfd::case::{write_case, CaseSpec, Resolution};
use leeway_sitl::cfd::{points, sample};
use leeway_sitl::sim::{Mode, Setpoint, SimConfig, Simulator, StartPose};
use leeway_sitl::wind::{vtk, TruthWind, WindGrid};
use std::path::PathBuf;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn paper() -> leeway::mission::Mission {
    leeway::mission::load(&repo().join("mission/paper-hills.toml")).unwrap()
}

fn field_path() -> PathBuf {
    repo().join("mission/paper-hills-cfd.vtk")
}

fn field() -> WindGrid {
    vtk::read(&field_path()).expect("the bundled CFD field loads")
}

/// Horizontal speed at `agl` m above the ground.
fn speed_agl(w: &WindGrid, t: &dyn HeightMap, x: f64, y: f64, agl: f64) -> [f64; 3] {
    w.sample(x, y, t.height(x, y) + agl)
        .unwrap_or_else(|| panic!("no data at ({x}, {y}, {agl} m AGL)"))
}

#[test]
fn smoke_case_of_the_paper_mission_is_complete_and_consistent() {
    let m = paper();
    let spec = CaseSpec::for_mission(&m, Resolution::Smoke).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let files = write_case(dir.path(), &spec, &m.terrain).unwrap();
    for f in [
        "system/controlDict",
        "system/fvSchemes",
        "system/fvSolution",
        "system/blockMeshDict",
        "system/sampleDict",
        "constant/transportProperties",
        "constant/turbulenceProperties",
        "0/include/ABLConditions",
        "0/U",
        "0/k",
        "0/epsilon",
        "0/nut",
        "0/p",
    ] {
        assert!(files.iter().any(|w| w == f), "{f} not written");
        let text = std::fs::read_to_string(dir.path().join(f)).unwrap();
        assert!(text.starts_with("FoamFile"), "{f}");
        assert!(!text.contains('@'), "{f}: unfilled placeholder");
        // Balanced braces and parentheses: a dictionary OpenFOAM can read.
        for (o, c) in [('{', '}'), ('(', ')')] {
            let (a, b) = (text.matches(o).count(), text.matches(c).count());
            assert_eq!(a, b, "{f}: {a} `{o}` vs {b} `{c}`");
        }
    }
    let read = |f: &str| std::fs::read_to_string(dir.path().join(f)).unwrap();
    // The box in ENU: east -160..160 over 13 columns, north -180..220 over 16, 6 layers.
    let bm = read("system/blockMeshDict");
    assert!(
        bm.contains("(-160 -180 0) (160 -180 0) (160 220 0) (-160 220 0)"),
        "{bm}"
    );
    assert!(bm.contains("(13 16 6)"), "{bm}");
    assert!(read("system/controlDict").contains("endTime         5;"));
    let abl = read("0/include/ABLConditions");
    for s in [
        "Uref                 0.4;",
        "flowDir              (0 1 0);",
        "z0                   uniform 0.05;",
    ] {
        assert!(abl.contains(s), "{s} missing in\n{abl}");
    }
    let zg: f64 = abl
        .lines()
        .find_map(|l| l.strip_prefix("zGround              uniform "))
        .and_then(|v| v.trim_end_matches(';').parse().ok())
        .unwrap();
    assert!(
        (zg + 2.4).abs() < 1e-6,
        "zGround {zg}: the slope 0.03 (x + 100) at x = -180"
    );
    // One sample point per grid point above the ground, inside the mesh box and below its top.
    let sd = read("system/sampleDict");
    let n = spec.sample.points(&m.terrain).len();
    assert_eq!(
        sd.lines()
            .filter(|l| l.starts_with('(') && l.ends_with(')'))
            .count(),
        n
    );
    assert!(n > 500_000, "{n}");
    assert!(spec.top > 54.0 + 100.0, "top {}", spec.top);
    // The point move puts the bottom on the terrain at hill B's top and keeps the top flat.
    let mut p = vec![[20.0, -20.0, 0.0], [20.0, -20.0, 1.0]];
    points::follow_terrain(&mut p, &m.terrain, spec.top);
    assert!((p[0][2] - m.terrain.height(-20.0, 20.0)).abs() < 1e-12);
    assert_eq!(p[1][2], spec.top);
}

#[test]
fn a_wind_towards_east_turns_the_box() {
    let mut m = paper();
    m.wind = "terrain:0.4:90".parse().unwrap();
    let spec = CaseSpec::for_mission(&m, Resolution::Smoke).unwrap();
    // Along the wind = east: upstream margin 80 m west of the area, 60 m to each side.
    assert_eq!(spec.domain, [-180.0, 220.0, -160.0, 160.0]);
    let dir = tempfile::tempdir().unwrap();
    write_case(dir.path(), &spec, &m.terrain).unwrap();
    let bm = std::fs::read_to_string(dir.path().join("system/blockMeshDict")).unwrap();
    // Vertex 0 upstream-left: west edge, north side (ENU east -180, north 160).
    assert!(
        bm.contains("(-180 160 0) (-180 -160 0) (220 -160 0) (220 160 0)"),
        "{bm}"
    );
    let abl = std::fs::read_to_string(dir.path().join("0/include/ABLConditions")).unwrap();
    assert!(abl.contains("flowDir              (1 0 0);"), "{abl}");
    // Inlet ground: lowest along the west edge x in [-160, 160] at y = -180: 0.03 (x + 100).
    assert!((spec.z_ground_inlet + 1.8).abs() < 1e-6, "{abl}");
}

#[test]
fn bundled_field_covers_the_mission_area_up_to_30_m_above_ground() {
    let m = paper();
    let w = field();
    let (x, y) = (&m.grid.x, &m.grid.y);
    w.check_covers("cfd", &m.terrain, [x.lo, x.hi, y.lo, y.hi], [0.0, 30.0])
        .unwrap();
    assert_eq!(w.spacing, [2.0, 2.0, 1.0]);
    // The grid is the one the generator samples.
    let g = sample::SampleGrid::over_area(&m.terrain, [x.lo, x.hi, y.lo, y.hi], 2.0, 1.0, 30.0);
    assert_eq!((w.origin, w.dims), (g.origin, g.dims));
    assert!(w
        .data
        .iter()
        .all(|v| v.iter().all(|c| c.is_finite() && c.abs() < 2.0)));
}

#[test]
fn bundled_field_has_a_boundary_layer_upstream() {
    let m = paper();
    let w = field();
    // South-west corner, far from both hills: speed grows with height, log-law like.
    let s: Vec<f64> = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0]
        .iter()
        .map(|&z| speed_agl(&w, &m.terrain, -95.0, -80.0, z)[0])
        .collect();
    for k in 1..s.len() {
        assert!(s[k] > s[k - 1], "profile not increasing: {s:?}");
    }
    assert!(s[4] > 0.3 && s[4] < 0.5, "10 m: {s:?}");
    assert!(s[1] < 0.75 * s[4], "1 m vs 10 m: {s:?}");
    // At the ground itself the air is at rest.
    let g = m.terrain.height(-95.0, -80.0);
    assert_eq!(w.sample(-96.0, -80.0, g.floor()).unwrap()[0], 0.0);
}

#[test]
fn bundled_field_speeds_up_over_hill_a_and_is_calm_in_its_lee() {
    let m = paper();
    let w = field();
    let up = speed_agl(&w, &m.terrain, -95.0, -80.0, 5.0)[0];
    let top = speed_agl(&w, &m.terrain, 0.0, 0.0, 5.0)[0];
    assert!(top > 1.2 * up, "top of A {top} vs upstream {up}");
    // Lee of hill A, on the line of the wind through its top, 5 m above ground.
    let lee: Vec<f64> = (0..=5)
        .map(|k| speed_agl(&w, &m.terrain, 50.0 + 5.0 * k as f64, 0.0, 5.0)[0])
        .collect();
    let min = lee.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(min < 0.1, "lee of A at 5 m AGL: {lee:?}");
}

#[test]
fn the_sitl_flies_through_the_bundled_field() {
    let m = paper();
    let t = m.terrain.clone();
    let mut cfg = SimConfig::new(
        m,
        StartPose {
            x: 95.0,
            y: 5.0,
            heading_deg: 180.0,
        },
    );
    cfg.wind = TruthWind::Field { path: field_path() };
    let mut s = Simulator::new(cfg).expect("the field covers the paper mission");
    s.set_armed(true).unwrap();
    s.set_mode(Mode::Guided);
    for _ in 0..120 {
        let o = s.observe();
        let sp = Setpoint {
            surge_mps: 1.0,
            yaw_rate_rad_s: 0.0,
            z_ned_m: -(t.height(o.position_ned[0], o.position_ned[1]) + 5.0),
        };
        s.set_setpoint(sp, s.time_s());
        s.step_for(0.5);
    }
    let o = s.observe();
    assert!(!o.crashed, "{o:?}");
    assert!(o.position_ned[0] < 80.0, "made no way south: {o:?}");
    // The wind it feels is the field's at its position.
    let h = -o.position_ned[2];
    let f = field()
        .sample(o.position_ned[0], o.position_ned[1], h)
        .unwrap();
    // (The observation's position and wind are a hair apart in time; NED down = −up.)
    let ned = [f[0], f[1], -f[2]];
    for c in 0..3 {
        assert!(
            (o.wind_ned[c] - ned[c]).abs() < 1e-3,
            "{:?} vs {ned:?}",
            o.wind_ned
        );
    }
}

#[test]
fn figures_of_the_bundled_field_are_drawn() {
    let m = paper();
    let w = field();
    let sec = leeway_sitl::cfd::figures::section_at_east(&w, &m.terrain, 15.0, "fig 1").unwrap();
    assert_eq!(sec.values.len(), sec.s.2 * sec.h.2);
    // No air under hill B's flank (x = -20, ground above 40 m) and air above it.
    let idx = |x: f64, h: f64| {
        let i = ((x - sec.s.0) / sec.s.1).round() as usize;
        let k = ((h - sec.h.0) / sec.h.1).round() as usize;
        k * sec.s.2 + i
    };
    assert!(sec.values[idx(-20.0, 30.0)].is_none());
    assert!(sec.values[idx(-20.0, 70.0)].is_some());
    assert!(leeway_sitl::cfd::figures::section_at_east(&w, &m.terrain, 500.0, "x").is_none());
    let cells = leeway_sitl::cfd::figures::cell_wind_above_ground(&w, &m, 5.0).unwrap();
    assert_eq!(cells.nx() * cells.ny(), m.grid.xy_len());
    let dir = tempfile::tempdir().unwrap();
    leeway::plot::plot_section(&sec, &dir.path().join("s.png")).unwrap();
    leeway::plot::plot_wind(&m, &cells, &dir.path().join("c.png")).unwrap();
}

#[test]
fn the_binary_writes_a_smoke_case_and_refuses_a_foreign_directory() {
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case");
    let run = |case: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_leeway-cfd"))
            .arg("--mission")
            .arg(repo().join("mission/paper-hills.toml"))
            .arg("--case")
            .arg(case)
            .args(["--smoke", "--write-only"])
            .output()
            .unwrap()
    };
    let out = run(&case);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("16 x 13 x 6 cells"));
    assert!(case.join("system/blockMeshDict").is_file());
    // Its own case is replaced on a second run.
    assert!(run(&case).status.success());
    // Any other existing directory is left alone.
    let foreign = dir.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("keep.txt"), "mine").unwrap();
    let out = run(&foreign);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a case written by leeway-cfd"));
    assert_eq!(
        std::fs::read_to_string(foreign.join("keep.txt")).unwrap(),
        "mine"
    );
}
