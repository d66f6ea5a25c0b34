//! `leeway check` and `leeway plot wind` run as a user runs them: the real binary, real
//! files, exit codes and messages.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn leeway(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_leeway"))
        .args(args)
        .output()
        .expect("run leeway")
}

fn shipped(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("mission")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn check_prints_the_summary_of_the_paper_mission() {
    let out = leeway(&["check", &shipped("paper-hills.toml")]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    for want in [
        "mission      paper-hills",
        "states       56000",
        "terrain:0.4:0: 88 of 400 cells calm",
        // The paper mission has a site: each point is also given in latitude, longitude.
        "destination  (-95, -5) = 34.9991437, 135.9999452 in cell (0, 9)",
        "I at (95, 5) = 35.0008563, 136.0000548, heading 180 deg",
        "II at (95, -15) = 35.0008563, 135.9998357, heading 180 deg",
        "gamma 0.95",
    ] {
        assert!(stdout.contains(want), "`{want}` missing from\n{stdout}");
    }
    let out = leeway(&[
        "check",
        &shipped("paper-hills.toml"),
        "--wind",
        "uniform:0.2",
    ]);
    assert!(text(&out.stdout).contains("uniform:0.2:0: 0 of 400 cells calm"));
}

/// `field:FILE` goes where a rule goes: `check` reads the CFD run at cruise height (its
/// fastest wind and sinking air on the wind line) and `plot wind` draws it; a file that does
/// not exist is named, with exit 2 from `plot`.
#[test]
fn check_and_plot_wind_take_a_field_file() {
    let cfd = shipped("paper-hills-cfd.vtk");
    let out = leeway(&[
        "check",
        &shipped("paper-hills.toml"),
        "--wind",
        &format!("field:{cfd}"),
    ]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    let line = stdout
        .lines()
        .find(|l| l.starts_with("wind "))
        .expect("a wind line");
    assert!(
        line.contains(&format!("field:{cfd}: "))
            && line.contains("cells calm; fastest")
            && line.contains("air sinks in"),
        "{line}"
    );
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("cfd.png");
    let out = leeway(&[
        "plot",
        "wind",
        &shipped("paper-hills.toml"),
        "--wind",
        &format!("field:{cfd}"),
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(png.metadata().unwrap().len() > 1000);
    let out = leeway(&[
        "plot",
        "wind",
        &shipped("paper-hills.toml"),
        "--wind",
        "field:/no/such.vtk",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("/no/such.vtk"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn check_of_the_raster_mission() {
    let out = leeway(&["check", &shipped("ridge.toml")]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(stdout.contains("raster: 45 x 45 cells of 5 m"), "{stdout}");
    assert!(stdout.contains("wraps"), "{stdout}");
}

/// A mission over a GeoTIFF in UTM: the site, the CRS, the raster's extent and resolution,
/// and the heights (AMSL) under the starts and the destination.
#[test]
fn check_of_a_georeferenced_raster_mission() {
    let out = leeway(&["check", &shipped("fixtures/geo/utm16n.toml")]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    for want in [
        "site         36.3300000, -84.1800000 (WGS84)",
        "crs          EPSG:32616 (WGS 84 / UTM zone 16N)",
        "raster       60 x 60 pixels of 5 x 5 m (5.00 x 5.00 m on the ground), 0 without data",
        "extent       E [752975.00, 753275.00] N [4024095.00, 4024395.00] m",
        "resampled    bilinear in the raster's CRS onto 82 x 82 cells of 2.5 m",
        "m AMSL",
    ] {
        assert!(stdout.contains(want), "`{want}` missing from\n{stdout}");
    }
    // The ground under start `south` (-85, -40): the fixture's known ground there is 296.84 m.
    assert!(stdout.contains("south at (-85, -40) = "), "{stdout}");
}

/// The bundled real site, so real ground is tested as well as the paper's hills: Maunga Whau from
/// R's `datasets::volcano`, an ESRI ASCII grid + .prj in UTM 60S written by
/// scripts/make-volcano-site.py. `leeway check` passes and prints the site, the CRS, the raster's
/// extent and the AMSL heights.
#[test]
fn check_of_the_bundled_site_maunga_whau() {
    let out = leeway(&["check", &shipped("maunga-whau.toml")]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    for want in [
        "site         -36.8766663, 174.7644447 (WGS84)",
        "crs          EPSG:32760 (WGS 84 / UTM zone 60S)",
        "raster       61 x 87 pixels of 10 x 10 m (10.00 x 10.00 m on the ground), 0 without data",
        "extent       E [300449.00, 301059.00] N [5916281.00, 5917151.00] m",
        "m AMSL",
    ] {
        assert!(stdout.contains(want), "`{want}` missing from\n{stdout}");
    }
}

/// The georeference is what the script printed: R's cells at their latitude and longitude
/// (converted by PROJ in the script, read back here through leeway's .prj reader and UTM),
/// and the mission's ground under its starts and destination is the raster's there.
#[test]
fn the_bundled_site_raster_is_where_the_script_put_it() {
    use leeway::terrain::map_grid::Sample;
    use leeway::terrain::source::{open, Format, GeoGrid, Opened};
    use leeway::terrain::HeightMap;
    let asc = PathBuf::from(shipped("maunga-whau.asc"));
    let Opened::Georeferenced { grid, crs, .. } = open(&asc, Format::EsriAscii).unwrap() else {
        panic!("maunga-whau.asc is not georeferenced");
    };
    let GeoGrid::Read(grid) = grid else {
        panic!("an ESRI ASCII grid is read whole");
    };
    // (latitude, longitude, R's volcano[row, column]) from the script's output.
    for (lat, lon, want) in [
        (-36.8766663, 174.7644447, 195.0), // row 20, column 31: the summit
        (-36.8784411, 174.7677586, 100.0), // row 1, column 1: the south-east corner
        (-36.8705678, 174.7612572, 94.0),  // row 87, column 61: the north-west corner
        (-36.8757761, 174.7650316, 176.0), // row 30, column 26: the crater's east wall
    ] {
        let [e, n] = crs.from_wgs84(lat, lon);
        match grid.sample(e, n) {
            Sample::Height(z) => {
                assert!((z - want).abs() < 0.05, "{lat}, {lon}: {z} m, want {want}")
            }
            other => panic!("{lat}, {lon} (E {e:.1} N {n:.1}): {other:?}"),
        }
    }
    // The mission's resampled ground under its starts and destination is the raster's at
    // their latitude and longitude (the site's tangent plane, then UTM), within the
    // resampling's bilinear-of-bilinear error.
    let m = leeway::mission::load(Path::new(&shipped("maunga-whau.toml"))).unwrap();
    let site = m.site.unwrap();
    let mut points: Vec<[f64; 2]> = m.starts.iter().map(|s| [s.x, s.y]).collect();
    points.push(m.destination);
    for p in points {
        let (lat, lon) = site.to_geodetic(p);
        let [e, n] = crs.from_wgs84(lat, lon);
        let Sample::Height(want) = grid.sample(e, n) else {
            panic!("{p:?} is not on the raster");
        };
        let z = m.terrain.height(p[0], p[1]);
        assert!(
            (z - want).abs() < 0.3,
            "{p:?}: mission {z} m, raster {want} m"
        );
    }
}

/// `leeway export` writes a GeoJSON file; a mission without a site is bad input (exit 2).
#[test]
fn export_writes_geojson_and_needs_a_site() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("m.geojson");
    let out = leeway(&[
        "export",
        &shipped("fixtures/geo/utm16n.toml"),
        "-o",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&out_path).unwrap()).unwrap();
    assert_eq!(doc["type"], "FeatureCollection");
    let out = leeway(&[
        "export",
        &shipped("ridge.toml"),
        "-o",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("no [site]"),
        "{}",
        text(&out.stderr)
    );
}

fn write_bad(dir: &Path, from: &str, to: &str) -> PathBuf {
    let t = std::fs::read_to_string(shipped("paper-hills.toml")).unwrap();
    assert!(t.contains(from));
    let p = dir.join("bad.toml");
    std::fs::write(&p, t.replacen(from, to, 1)).unwrap();
    p
}

#[test]
fn bad_input_exits_2_with_the_key_and_place() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_bad(dir.path(), "n = 20 }   # yaw", "n = 0 }   # yaw");
    let out = leeway(&["check", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("bad.toml:8:36: `grid.psi.n` is 0, expected a number of cells >= 1"),
        "{err}"
    );
    let p = write_bad(dir.path(), "a_h = 0.02", "a_h = 0.02\nspeed = 3");
    let out = leeway(&["check", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("unknown field `speed`"));
    let out = leeway(&["check", "/nonexistent/mission.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let out = leeway(&["check", &shipped("paper-hills.toml"), "--wind", "breeze:1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("unknown kind `breeze`"));
}

#[test]
fn plot_wind_writes_a_png_and_refuses_other_extensions() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("wind.png");
    let out = leeway(&[
        "plot",
        "wind",
        &shipped("paper-hills.toml"),
        "--wind",
        "terrain:0.4",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let reader = decoder.read_info().unwrap();
    assert!(reader.info().width > 600 && reader.info().height > 600);

    let jpg = dir.path().join("wind.jpg");
    let out = leeway(&[
        "plot",
        "wind",
        &shipped("paper-hills.toml"),
        "-o",
        jpg.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("expected .png or .svg"));
    assert!(!jpg.exists());
}

#[test]
fn check_with_the_flow_wind_reports_its_speed_up_and_sinking_air() {
    let out = leeway(&["check", &shipped("paper-hills.toml"), "--wind", "flow:0.4"]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    assert!(
        stdout.contains("flow:0.4:0: 0 of 400 cells calm; fastest"),
        "{stdout}"
    );
    assert!(stdout.contains("air sinks in"), "{stdout}");
}

/// A flow mesh beyond the memory limit: `plan` exits 2 naming the keys, writes nothing.
#[test]
fn plan_refuses_a_flow_mesh_too_large_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let t = std::fs::read_to_string(shipped("paper-hills.toml")).unwrap();
    let big = t
        .replacen(
            "x = { lo = -100.0, hi = 100.0, n = 20 }",
            "x = { lo = -1500.0, hi = 1500.0, n = 300 }",
            1,
        )
        .replacen(
            "y = { lo = -100.0, hi = 100.0, n = 20 }",
            "y = { lo = -1500.0, hi = 1500.0, n = 300 }",
            1,
        )
        // Few headings and rates: the planner's budget allows the grid, the mesh is too large.
        .replacen(
            "psi = { lo = 90.0, hi = 270.0, n = 20 }",
            "psi = { lo = 90.0, hi = 270.0, n = 4 }",
            1,
        )
        .replacen(
            "rate = { lo = -3.0, hi = 3.0, n = 7 }",
            "rate = { lo = -3.0, hi = 3.0, n = 3 }",
            1,
        );
    assert_ne!(big, t);
    let p = dir.path().join("big.toml");
    std::fs::write(&p, big).unwrap();
    let policy = dir.path().join("big.policy");
    let out = leeway(&[
        "plan",
        p.to_str().unwrap(),
        "--wind",
        "flow:0.4",
        "-o",
        policy.to_str().unwrap(),
    ]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("MiB limit"), "{err}");
    assert!(err.contains("grid.x and grid.y"), "{err}");
    assert!(!policy.exists());
}

#[test]
fn check_prints_the_budget_and_check_and_plan_refuse_beyond_max_memory() {
    let paper = shipped("paper-hills.toml");
    let out = leeway(&["check", &paper]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    for want in [
        "budget\n  memory\n",
        "2.6 MiB  transitions: x-y targets and expected reward per state and action  [grid.x.n, grid.y.n, grid.psi.n, grid.rate.n]",
        "in all, of a budget of 4 GiB (--max-memory)",
        "6.7e6  transitions: sub-step walks per state and action",
    ] {
        assert!(stdout.contains(want), "`{want}` missing from\n{stdout}");
    }
    // 1 MiB: refused with exit 2, naming the keys and a grid that fits.
    let out = leeway(&["check", &paper, "--max-memory", "1M"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("planning needs 6.3 MiB of memory, more than the budget of 1 MiB"),
        "{stderr}"
    );
    assert!(
        stderr.contains("would fit with grid.x.n = 5 and grid.y.n = 5 (now 20 and 20)"),
        "{stderr}"
    );
    // `plan` runs the same check before it allocates: nothing is written.
    let dir = tempfile::tempdir().unwrap();
    let policy = dir.path().join("p.policy");
    let out = leeway(&[
        "plan",
        &paper,
        "-o",
        policy.to_str().unwrap(),
        "--max-memory",
        "1M",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(!policy.exists());
    // A size that is not one is refused by the flag's parser.
    let out = leeway(&["check", &paper, "--max-memory", "lots"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("--max-memory"),
        "{}",
        text(&out.stderr)
    );
}
