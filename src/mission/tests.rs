//! Mission files end to end: the shipped files, every refusal a mission file can earn (on real files
//! in a temporary directory), and the digest in both directions.

use super::*;
use crate::terrain::{HeightMap, Terrain};
use crate::wind::WindRule;
use std::path::PathBuf;

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("mission")
        .join(name)
}

/// The shipped paper mission's text without its `[site]` (the last table), for the tests of
/// a mission in its local frame alone and of the site's own forms.
pub(crate) fn paper_text() -> String {
    without_site(&std::fs::read_to_string(shipped("paper-hills.toml")).unwrap())
}

/// `text` (the paper mission's) without its trailing `[site]` table.
pub(crate) fn without_site(text: &str) -> String {
    let at = text
        .find("\n[site]\n")
        .expect("the paper mission ends with its [site]");
    assert!(
        !text[at + 1..].trim_end().contains("\n["),
        "the [site] is the paper mission's last table"
    );
    format!("{}\n", text[..at].trim_end())
}

/// Writes `text` as `dir/name` and loads it.
fn load_text(dir: &Path, name: &str, text: &str) -> Result<Mission, MissionError> {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    load(&p)
}

/// The paper text with one substring replaced (which must occur).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "`{from}` not in the text");
    text.replacen(from, to, 1)
}

fn err_of(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    load_text(dir.path(), "m.toml", text)
        .unwrap_err()
        .to_string()
}

#[test]
fn paper_hills_is_the_spec_scenario() {
    let m = load(&shipped("paper-hills.toml")).unwrap();
    assert_eq!(m.name, "paper-hills");
    assert_eq!(m.grid.len(), 56_000);
    assert_eq!((m.grid.x.lo, m.grid.x.hi, m.grid.x.n), (-100.0, 100.0, 20));
    assert_eq!((m.grid.y.lo, m.grid.y.hi, m.grid.y.n), (-100.0, 100.0, 20));
    assert_eq!(
        (m.grid.psi.lo, m.grid.psi.hi, m.grid.psi.n),
        (90.0, 270.0, 20)
    );
    assert_eq!(
        (m.grid.rate.lo, m.grid.rate.hi, m.grid.rate.n),
        (-3.0, 3.0, 7)
    );
    assert_eq!(m.grid, crate::grid::Grid::PAPER);
    assert_eq!(m.vehicle, Vehicle::PAPER);
    // Zg = 0.03 (x + 100) + hill(0, 0, 50, 30) + hill(-20, 20, 15, 40).
    assert!((m.terrain.height(0.0, 0.0) - 33.0).abs() < 1e-12);
    assert!((m.terrain.height(95.0, -95.0) - 5.85).abs() < 1e-12);
    assert!(
        (m.terrain.height(-20.0, 20.0)
            - (2.4
                + 40.0
                + 30.0 * (1.0 + (std::f64::consts::PI * 800f64.sqrt() / 50.0).cos()) / 2.0))
            .abs()
            < 1e-9
    );
    assert_eq!(
        m.wind,
        WindRule::Terrain {
            speed: 0.4,
            towards_deg: 0.0
        }
    );
    assert_eq!(m.destination, [-95.0, -5.0]);
    assert_eq!(m.goal_cell(), (0, 9));
    let i = m.start("I").unwrap();
    assert_eq!((i.x, i.y, i.heading_deg), (95.0, 5.0, 180.0));
    let ii = m.start("II").unwrap();
    assert_eq!((ii.x, ii.y, ii.heading_deg), (95.0, -15.0, 180.0));
    assert!(m.start("III").is_none());
    assert!(m.obstacles.is_empty());
    assert!(m.obstacle_cells().iter().all(|c| !c));
    assert_eq!(m.rewards, Rewards::default());
    assert_eq!(m.designated_wind(None).unwrap().calm_cells(), 88);
    let u = "uniform:0.2".parse().unwrap();
    assert_eq!(m.designated_wind(Some(&u)).unwrap().calm_cells(), 0);
}

#[test]
fn ridge_raster_example_loads_and_designates() {
    let m = load(&shipped("ridge.toml")).unwrap();
    let Terrain::Raster(r) = &m.terrain else {
        panic!("ridge.toml has a raster terrain")
    };
    assert_eq!(r.shape(), (45, 45));
    assert_eq!(r.resolution(), Some(5.0));
    // The crest near x = -10 on y = 0 is about 25 m above a slope of 0.02 (x + 112.5).
    let crest = m.terrain.height(-10.0, 0.0);
    assert!((crest - (25.0 + 0.02 * 102.5)).abs() < 0.5, "{crest}");
    assert!(m.grid.psi_wraps());
    let w = m.designated_wind(None).unwrap();
    // The lee of the ridge is calm, the windward side is not.
    let (lee, windward) = (
        m.grid.x.index_of(15.0).unwrap(),
        m.grid.x.index_of(-45.0).unwrap(),
    );
    let iy = m.grid.y.index_of(0.0).unwrap();
    assert!(w.is_calm(lee, iy));
    assert!(!w.is_calm(windward, iy));
    assert!(
        w.calm_cells() > 20 && w.calm_cells() < 300,
        "{}",
        w.calm_cells()
    );
    // Both obstacles mark some cells; the mast (r = 8 at (40, -20)) overlaps the 4 cells
    // around the corner (40, -20).
    let cells = m.obstacle_cells();
    for (x, y) in [
        (35.0, -25.0),
        (45.0, -25.0),
        (35.0, -15.0),
        (45.0, -15.0),
        (60.0, 65.0),
    ] {
        let c = m
            .grid
            .xy_index(m.grid.x.index_of(x).unwrap(), m.grid.y.index_of(y).unwrap());
        assert!(cells[c], "({x}, {y})");
    }
    assert!(!cells[m.grid.xy_index(0, 0)]);
    let n = cells.iter().filter(|c| **c).count();
    assert!((8..=14).contains(&n), "{n}");
}

#[test]
fn psi_n_zero_names_key_line_and_expectation() {
    let e = err_of(&edit(&paper_text(), "n = 20 }   # yaw", "n = 0 }   # yaw"));
    assert!(e.contains("m.toml:8:36:"), "{e}");
    assert!(
        e.contains("`grid.psi.n` is 0, expected a number of cells >= 1"),
        "{e}"
    );
}

#[test]
fn lo_not_below_hi_is_refused() {
    let e = err_of(&edit(
        &paper_text(),
        "lo = -3.0, hi = 3.0",
        "lo = 3.0, hi = 3.0",
    ));
    assert!(
        e.contains("`grid.rate.hi` is 3 with lo = 3, expected hi > lo"),
        "{e}"
    );
    assert!(e.contains("m.toml:9:25:"), "{e}");
}

#[test]
fn non_positive_period_is_refused() {
    for t in ["0.0", "-20.0"] {
        let e = err_of(&edit(
            &paper_text(),
            "period_s = 20.0",
            &format!("period_s = {t}"),
        ));
        assert!(e.contains("`vehicle.period_s` is"), "{e}");
        assert!(e.contains("expected a number > 0 (seconds)"), "{e}");
        assert!(e.contains("m.toml:14:12:"), "{e}");
    }
}

#[test]
fn climb_rate_defaults_and_is_range_checked() {
    let m = load(&shipped("paper-hills.toml")).unwrap();
    assert_eq!(m.vehicle.climb_mps, Vehicle::DEFAULT_CLIMB_MPS);
    assert_eq!(m.rewards.steep_rule, SteepRule::Paper);
    let dir = tempfile::tempdir().unwrap();
    let with = |v: &str| {
        edit(
            &paper_text(),
            "cruise_agl = 5.0",
            &format!("cruise_agl = 5.0\nclimb_mps = {v}"),
        )
    };
    let m = load_text(dir.path(), "m.toml", &with("0.31")).unwrap();
    assert_eq!(m.vehicle.climb_mps, 0.31);
    assert_eq!(
        load_text(dir.path(), "m.toml", &with("10.0"))
            .unwrap()
            .vehicle
            .climb_mps,
        10.0
    );
    for (v, expected) in [
        ("0.0", "expected a number > 0 (m/s)"),
        ("-0.2", "expected a number > 0 (m/s)"),
        ("nan", "expected a number > 0 (m/s)"),
        ("25.0", "expected a climb rate of at most 10 m/s"),
    ] {
        let e = err_of(&with(v));
        assert!(e.contains("`vehicle.climb_mps` is"), "{e}");
        assert!(e.contains(expected), "{v}: {e}");
        assert!(e.contains("m.toml:17:13:"), "{v}: {e}");
    }
    let e = err_of(&with("\"fast\""));
    assert!(
        e.contains("m.toml:17:13: invalid type: string \"fast\", expected f64"),
        "{e}"
    );
}

/// `[vehicle] yaw_lag_s` selects the lagged displacement model for planning and flying
/// alike: absent it is the paper's eqs. (and the paper's digest); given it is range-checked,
/// named on error, and enters the digest exactly as `leeway plan --vehicle F --yaw-lag` puts
/// it there, so a policy planned either way flies with a mission giving the key.
#[test]
fn yaw_lag_key_is_absent_by_default_checked_and_in_the_digest() {
    let plain = load(&shipped("paper-hills.toml")).unwrap();
    assert_eq!(plain.vehicle.yaw_lag_s, None);
    let dir = tempfile::tempdir().unwrap();
    let with = |v: &str| {
        edit(
            &paper_text(),
            "cruise_agl = 5.0",
            &format!("cruise_agl = 5.0\nyaw_lag_s = {v}"),
        )
    };
    let lagged = load_text(dir.path(), "m.toml", &with("4.1")).unwrap();
    assert_eq!(lagged.vehicle.yaw_lag_s, Some(4.1));
    assert_ne!(lagged.canonical_digest(), plain.canonical_digest());
    let other = load_text(dir.path(), "m.toml", &with("4.2")).unwrap();
    assert_ne!(lagged.canonical_digest(), other.canonical_digest());
    let file =
        crate::mission::vehicle_file::parse("[vehicle]\nyaw_lag_s = 4.1\n", Path::new("v.toml"))
            .unwrap();
    let selected = file
        .apply_with(plain.clone(), Path::new("v.toml"), true)
        .unwrap();
    assert_eq!(selected.canonical_digest(), lagged.canonical_digest());
    for (v, expected) in [
        ("0.0", "expected a number > 0 (seconds)"),
        ("-4.1", "expected a number > 0 (seconds)"),
        ("inf", "expected a number > 0 (seconds)"),
        ("4100.0", "expected a yaw-rate lag of at most 600 s"),
    ] {
        let e = err_of(&with(v));
        assert!(e.contains("`vehicle.yaw_lag_s` is"), "{e}");
        assert!(e.contains(expected), "{v}: {e}");
        assert!(e.contains("m.toml:17:13:"), "{v}: {e}");
    }
}

/// `[vehicle] sway_per_yaw_rate`, like the lag: absent the paper's eqs.; given it is checked,
/// named on error, and in the digest as `leeway plan --vehicle F --sway` puts it there.
#[test]
fn sway_key_is_absent_by_default_checked_and_in_the_digest() {
    let plain = load(&shipped("paper-hills.toml")).unwrap();
    assert_eq!(plain.vehicle.sway_per_yaw_rate, None);
    let dir = tempfile::tempdir().unwrap();
    let with = |v: &str| {
        edit(
            &paper_text(),
            "cruise_agl = 5.0",
            &format!("cruise_agl = 5.0\nsway_per_yaw_rate = {v}"),
        )
    };
    let swaying = load_text(dir.path(), "m.toml", &with("-0.065")).unwrap();
    assert_eq!(swaying.vehicle.sway_per_yaw_rate, Some(-0.065));
    assert_ne!(swaying.canonical_digest(), plain.canonical_digest());
    let file = crate::mission::vehicle_file::parse(
        "[vehicle]\nsway_per_yaw_rate = -0.065\n",
        Path::new("v.toml"),
    )
    .unwrap();
    let selected = file
        .select_sway(plain.clone(), Path::new("v.toml"))
        .unwrap();
    assert_eq!(selected.canonical_digest(), swaying.canonical_digest());
    let none = crate::mission::vehicle_file::VehicleFile::default();
    let e = none.select_sway(plain, Path::new("v.toml")).unwrap_err();
    assert!(e.to_string().contains("vehicle.sway_per_yaw_rate"), "{e}");
    for v in ["3.7", "-1.5", "nan"] {
        let e = err_of(&with(v));
        assert!(e.contains("`vehicle.sway_per_yaw_rate` is"), "{e}");
        assert!(e.contains("expected a number from -1 to 1"), "{v}: {e}");
        assert!(e.contains("m.toml:17:21:"), "{v}: {e}");
    }
}

#[test]
fn steep_rule_is_one_of_three_names() {
    let dir = tempfile::tempdir().unwrap();
    let with = |v: &str| {
        edit(
            &paper_text(),
            "# [rewards]",
            &format!("[rewards]\nsteep_rule = {v}\n#"),
        )
    };
    for (name, rule) in [
        ("paper", SteepRule::Paper),
        ("climb", SteepRule::Climb),
        ("both", SteepRule::Both),
    ] {
        let m = load_text(dir.path(), "m.toml", &with(&format!("\"{name}\""))).unwrap();
        assert_eq!(m.rewards.steep_rule, rule);
        assert_eq!(rule.to_string(), name);
    }
    let e = err_of(&with("\"steep\""));
    assert!(
        e.contains(
            "`rewards.steep_rule` is \"steep\", expected \"paper\" (eqs. 12-13), \"climb\" \
             (against vehicle.climb_mps) or \"both\""
        ),
        "{e}"
    );
    let e = err_of(&with("1"));
    assert!(
        e.contains("invalid type: integer `1`, expected a string"),
        "{e}"
    );
}

#[test]
fn destination_outside_the_area_is_refused() {
    let e = err_of(&edit(
        &paper_text(),
        "x = -95.0\ny = -5.0",
        "x = -100.5\ny = -5.0",
    ));
    assert!(
        e.contains("`destination.x` is -100.5, outside the area"),
        "{e}"
    );
    assert!(
        e.contains("expected a value in the grid's x range [-100, 100)"),
        "{e}"
    );
    // The upper bound is outside too: the area is [lo, hi).
    let e = err_of(&edit(
        &paper_text(),
        "x = -95.0\ny = -5.0",
        "x = -95.0\ny = 100.0",
    ));
    assert!(
        e.contains("`destination.y` is 100, outside the area"),
        "{e}"
    );
}

#[test]
fn start_inside_an_obstacle_is_refused() {
    let text = format!(
        "{}\n[[obstacles]]\nkind = \"circle\"\nx = 90.0\ny = 0.0\nradius = 8.0\n",
        paper_text()
    );
    let e = err_of(&text);
    assert!(
        e.contains("`starts[0]` (95, 5) is inside obstacles[0]"),
        "{e}"
    );
    assert!(e.contains("expected a point outside every obstacle"), "{e}");
    // Outside the circle but in a cell it overlaps: refused as well.
    let text = format!(
        "{}\n[[obstacles]]\nkind = \"polygon\"\nvertices = [[91.0, -20.0], [92.0, -20.0], [92.0, -19.0]]\n",
        paper_text()
    );
    let e = err_of(&text);
    assert!(
        e.contains("`starts[1]` (95, -15) is in grid cell x [90, 100) y [-20, -10)"),
        "{e}"
    );
}

#[test]
fn unknown_key_is_an_error_with_line_and_column() {
    let e = err_of(&edit(
        &paper_text(),
        "a_h = 0.02",
        "a_h = 0.02\ncolour = \"red\"",
    ));
    assert!(e.contains("m.toml:14:1: unknown field `colour`"), "{e}");
    let e = err_of(&format!("{}\n[extras]\nx = 1\n", paper_text()));
    assert!(e.contains("unknown field `extras`"), "{e}");
}

#[test]
fn wrong_types_and_missing_keys_are_errors() {
    let e = err_of(&edit(&paper_text(), "v_x0 = 1.0", "v_x0 = \"fast\""));
    assert!(e.contains("m.toml:15:8:"), "{e}");
    assert!(e.contains("invalid type"), "{e}");
    let e = err_of(&edit(&paper_text(), "cruise_agl = 5.0", ""));
    assert!(e.contains("missing field `cruise_agl`"), "{e}");
    let e = err_of(&edit(
        &paper_text(),
        "rule = \"terrain\"",
        "rule = \"gusty\"",
    ));
    assert!(
        e.contains(
            "`wind.rule` is \"gusty\", expected \"uniform\", \"terrain\", \"flow\" or \"field\""
        ),
        "{e}"
    );
    let e = err_of(&edit(
        &paper_text(),
        "kind = \"analytic\"",
        "kind = \"analytic\"\nfile = \"x.asc\"",
    ));
    assert!(
        e.contains("`terrain.file` is given, expected it only with kind = \"raster\""),
        "{e}"
    );
}

/// Serde would read a struct from an array of its values in source order; a mission file
/// takes every table as a table only (`table_only`), and says where and what was expected.
#[test]
fn a_table_written_as_an_array_is_refused_where_it_is() {
    let paper = paper_text();
    // `key = value` on line 4, above every section, and the text it replaces gone: from
    // `from` up to (not including) the first `until` after it.
    let above = |line: &str, cut: Option<(&str, &str)>| {
        let mut text = paper.clone();
        if let Some((from, until)) = cut {
            let a = text
                .find(from)
                .expect("the cut's start in the paper mission");
            let b = a + text[a..]
                .find(until)
                .expect("the cut's end after its start");
            text.replace_range(a..b, "");
        }
        edit(&text, "\n\n[grid]", &format!("\n{line}\n\n[grid]"))
    };
    let cases = [
        (
            above(
                "vehicle = [0.05, 0.02, 20.0, 1.0, 5.0]",
                Some(("[vehicle]", "\n\n")),
            ),
            "m.toml:4:11: invalid type: sequence, expected a table with alpha_deg_s2, a_h, \
             period_s, v_x0, cruise_agl and climb_mps",
        ),
        (
            edit(
                &paper,
                "x = { lo = -100.0, hi = 100.0, n = 20 }",
                "x = [-100.0, 100.0, 20]",
            ),
            "m.toml:6:5: invalid type: sequence, expected an axis table { lo, hi, n }",
        ),
        (
            above(
                "destination = [-95.0, -5.0]",
                Some(("[destination]", "\n\n")),
            ),
            "m.toml:4:15: invalid type: sequence, expected a point table { x, y } or \
             { lat_deg, lon_deg }",
        ),
        (
            above("rewards = [1.0, -1.0, -1.0, -1.0]", None),
            "m.toml:4:11: invalid type: sequence, expected a rewards table",
        ),
        (
            above("site = [-36.8, 174.7]", None),
            "m.toml:4:8: invalid type: sequence, expected a site table",
        ),
        (
            // The terrain and its hills, from the comment above them to `[wind]`.
            above(
                "terrain = { kind = \"analytic\", hills = [[\"A\", 0.0, 0.0, 5.0, 3.0]] }",
                Some(("# Zg", "[wind]")),
            ),
            "m.toml:4:41: invalid type: sequence, expected a hill table { x, y, radius, height }",
        ),
        (
            above("obstacles = [[\"circle\", 0.0, 0.0, 5.0]]", None),
            "m.toml:4:14: invalid type: sequence, expected an obstacle table",
        ),
    ];
    for (text, want) in cases {
        let e = err_of(&text);
        assert!(e.contains(want), "want {want:?}, got {e}");
    }
}

/// The forms a table may take: a `[table]`, an inline table, dotted keys, mixed.
#[test]
fn tables_may_be_sections_inline_or_dotted_keys() {
    let sections = load(&shipped("paper-hills.toml")).unwrap();
    let inline = "name = \"paper-hills\"\n\
        grid = { x = { lo = -100.0, hi = 100.0, n = 20 }, y.lo = -100.0, y.hi = 100.0, y.n = 20, \
        psi = { lo = 90.0, hi = 270.0, n = 20 }, rate = { lo = -3.0, hi = 3.0, n = 7 } }\n\
        vehicle = { alpha_deg_s2 = 0.05, a_h = 0.02, period_s = 20.0, v_x0 = 1.0, cruise_agl = 5.0 }\n\
        terrain = { kind = \"analytic\", slope_x = 0.03, x0 = -100.0, hills = [\
        { name = \"A\", x = 0.0, y = 0.0, radius = 50.0, height = 30.0 }, \
        { name = \"B\", x = -20.0, y = 20.0, radius = 15.0, height = 40.0 }] }\n\
        wind.rule = \"terrain\"\nwind.speed = 0.4\nwind.towards_deg = 0.0\n\
        destination = { x = -95.0, y = -5.0 }\n\
        starts = [{ name = \"I\", x = 95.0, y = 5.0, heading_deg = 180.0 }, \
        { name = \"II\", x = 95.0, y = -15.0, heading_deg = 180.0 }]\n\
        rewards = {}\nsolver.gamma = 0.95\nsite = { lat_deg = 35.0, lon_deg = 136.0 }\n";
    let dir = tempfile::tempdir().unwrap();
    let m = load_text(dir.path(), "paper-hills.toml", inline).unwrap();
    assert_eq!(m, sections);
}

#[test]
fn missing_raster_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let ridge = std::fs::read_to_string(shipped("ridge.toml")).unwrap();
    let e = load_text(dir.path(), "r.toml", &ridge)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("r.toml:21:8: `terrain.file`: cannot read raster"),
        "{e}"
    );
    assert!(e.contains("ridge.asc"), "{e}");
}

#[test]
fn raster_naming_an_endless_or_huge_file_is_refused_without_reading_it() {
    // `terrain.file` names (through a symlink, as any name could) /dev/zero, which a plain
    // read would read until memory ran out; and a file larger than any terrain (sparse: it
    // costs no disk).
    let dir = tempfile::tempdir().unwrap();
    let ridge = std::fs::read_to_string(shipped("ridge.toml")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", dir.path().join("ridge.asc")).unwrap();
    let e = load_text(dir.path(), "r.toml", &ridge)
        .unwrap_err()
        .to_string();
    assert!(e.contains("r.toml:21:8: `terrain.file`: raster"), "{e}");
    assert!(
        e.contains("ridge.asc is a device, expected a regular file"),
        "{e}"
    );
    // A FIFO with no writer: opening it must not wait for one.
    std::fs::remove_file(dir.path().join("ridge.asc")).unwrap();
    crate::bounded_file::testing::fifo(dir.path(), "ridge.asc");
    let (d, text) = (dir.path().to_path_buf(), ridge.clone());
    let e = crate::bounded_file::testing::within_deadline(move || {
        load_text(&d, "r.toml", &text).unwrap_err().to_string()
    })
    .expect("a FIFO as terrain.file blocked the mission check");
    assert!(
        e.contains("ridge.asc is a FIFO, expected a regular file"),
        "{e}"
    );
    std::fs::remove_file(dir.path().join("ridge.asc")).unwrap();
    let big = std::fs::File::create(dir.path().join("ridge.asc")).unwrap();
    big.set_len(crate::terrain::bounded::MAX_RASTER_BYTES + 1)
        .unwrap();
    let e = load_text(dir.path(), "r.toml", &ridge)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`terrain.file`: raster"), "{e}");
    assert!(e.contains("expected at most 1073741824 bytes"), "{e}");
    // The same for a GeoTIFF name.
    let tif = ridge.replace("ridge.asc", "zero.tif");
    std::os::unix::fs::symlink("/dev/zero", dir.path().join("zero.tif")).unwrap();
    let e = load_text(dir.path(), "t.toml", &tif)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`terrain.file`: raster"), "{e}");
    assert!(e.contains("expected a regular file"), "{e}");
}

/// Copies the ridge mission into `dir` with the raster text changed by `f`.
fn ridge_with(dir: &Path, f: impl Fn(&str) -> String) -> Result<Mission, MissionError> {
    let asc = std::fs::read_to_string(shipped("ridge.asc")).unwrap();
    std::fs::write(dir.join("ridge.asc"), f(&asc)).unwrap();
    load_text(
        dir,
        "r.toml",
        &std::fs::read_to_string(shipped("ridge.toml")).unwrap(),
    )
}

/// Replaces the `k`-th data value (0-based, file order) of an ESRI grid.
fn replace_value(asc: &str, k: usize, with: &str) -> String {
    let mut out = String::new();
    let mut seen = 0;
    for line in asc.lines() {
        if line.starts_with(|c: char| c.is_ascii_alphabetic()) {
            out.push_str(line);
        } else {
            let words: Vec<String> = line
                .split_whitespace()
                .map(|w| {
                    seen += 1;
                    if seen - 1 == k {
                        with.to_string()
                    } else {
                        w.to_string()
                    }
                })
                .collect();
            out.push_str(&words.join(" "));
        }
        out.push('\n');
    }
    out
}

#[test]
fn raster_with_nodata_or_nan_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Value 47 in file order is row 2, column 3 (45 columns).
    let e = ridge_with(dir.path(), |a| replace_value(a, 47, "-9999"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("`terrain.file`"), "{e}");
    assert!(
        e.contains("line 8: row 2, column 3 has no data (NODATA_value -9999)"),
        "{e}"
    );
    let e = ridge_with(dir.path(), |a| replace_value(a, 0, "nan"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("row 1, column 1 has no data (`nan`)"), "{e}");
}

#[test]
fn raster_that_does_not_cover_the_area_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // The raster's local y extent is [-112.5, 112.5]; moved 12.5 m west it misses the east
    // edge of the area plus margin (100.5).
    let e = ridge_with(dir.path(), |a| {
        a.replace("xllcorner 2887.5", "xllcorner 2875")
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("`terrain.file`: raster"), "{e}");
    assert!(
        e.contains("covers x [-112.5, 112.5] m, y [-125, 100] m"),
        "{e}"
    );
    assert!(
        e.contains("0.5 m margin: x [-100.5, 100.5] m, y [-100.5, 100.5] m"),
        "{e}"
    );
    // Moved 12 m either way it still just covers it: accepted.
    ridge_with(dir.path(), |a| {
        a.replace("xllcorner 2887.5", "xllcorner 2875.5")
    })
    .unwrap();
    ridge_with(dir.path(), |a| {
        a.replace("xllcorner 2887.5", "xllcorner 2899.5")
    })
    .unwrap();
    ridge_with(dir.path(), |a| {
        a.replace("yllcorner 4887.5", "yllcorner 4900")
    })
    .unwrap_err();
}

#[test]
fn polygon_and_circle_fields_are_checked() {
    let base = paper_text();
    let e = err_of(&format!(
        "{base}\n[[obstacles]]\nkind = \"polygon\"\nvertices = [[0.0, 0.0], [1.0, 1.0]]\n"
    ));
    assert!(
        e.contains("`obstacles[0].vertices` has 2 vertices, expected at least 3"),
        "{e}"
    );
    let e = err_of(&format!(
        "{base}\n[[obstacles]]\nkind = \"circle\"\nx = 0.0\ny = 0.0\n"
    ));
    assert!(e.contains("`obstacles[0]` has no `radius`"), "{e}");
    let e = err_of(&format!("{base}\n[[obstacles]]\nkind = \"circle\"\nx = 0.0\ny = 0.0\nradius = 1.0\nvertices = [[0.0, 0.0]]\n"));
    assert!(
        e.contains("`obstacles[0].vertices` is given, expected it only with kind = \"polygon\""),
        "{e}"
    );
    let e = err_of(&format!("{base}\n[[obstacles]]\nkind = \"square\"\n"));
    assert!(e.contains("`obstacles[0].kind` is \"square\""), "{e}");
}

#[test]
fn solver_and_reward_defaults_and_limits() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{}\n[rewards]\nsteep = -0.5\n[solver]\ngamma = 0.9\n",
        paper_text()
    );
    let m = load_text(dir.path(), "m.toml", &text).unwrap();
    assert_eq!(m.rewards.steep, -0.5);
    assert_eq!(m.rewards.goal, 1.0);
    assert_eq!(m.rewards.gamma, 0.9);
    assert_eq!(m.rewards.epsilon, 1e-6);
    let e = err_of(&format!("{}\n[solver]\ngamma = 1.0\n", paper_text()));
    assert!(
        e.contains("`solver.gamma` is 1, expected a discount 0 <= gamma < 1"),
        "{e}"
    );
    let e = err_of(&format!("{}\n[solver]\nepsilon = 0.0\n", paper_text()));
    assert!(e.contains("`solver.epsilon` is 0"), "{e}");
}

#[test]
fn start_heading_outside_a_non_wrapping_psi_axis_is_refused() {
    let e = err_of(&edit(
        &paper_text(),
        "heading_deg = 180.0",
        "heading_deg = 0.0",
    ));
    assert!(
        e.contains(
            "`starts[0].heading_deg` is 0, expected a heading inside the grid's psi axis [90, 270)"
        ),
        "{e}"
    );
    let e = err_of(&edit(&paper_text(), "name = \"II\"", "name = \"I\""));
    assert!(e.contains("`starts[1].name` is \"I\" again"), "{e}");
}

#[test]
fn missing_mission_file_is_an_io_error() {
    let e = load(Path::new("/nonexistent/m.toml")).unwrap_err();
    assert!(matches!(e, MissionError::Io { .. }));
    assert!(e
        .to_string()
        .contains("cannot read mission /nonexistent/m.toml"));
}

/// The paper mission written differently: other key order, inline tables as sections,
/// comments gone, integers for floats, the wind changed.
const PAPER_REFORMATTED: &str = r#"
[[starts]]
heading_deg = 180
y = 5
x = 95
name = "I"

[wind]
towards_deg = 0
speed = 0.2
rule = "uniform"

[destination]
y = -5
x = -95

[terrain]
x0 = -100
slope_x = 3e-2
kind = "analytic"
hills = [
  { name = "hill-a", x = 0, y = 0, radius = 50, height = 30 },
  { x = -20, y = 20, radius = 15, height = 40 },
]

[vehicle]
cruise_agl = 7
v_x0 = 1
period_s = 20
a_h = 0.02
alpha_deg_s2 = 0.05

[grid.rate]
n = 7
hi = 3
lo = -3
[grid.psi]
n = 20
lo = 90
hi = 270
[grid.y]
lo = -100
hi = 100
n = 20
[grid.x]
lo = -100
hi = 100
n = 20

[solver]
gamma = 0.95
"#;

#[test]
fn digest_ignores_formatting_order_wind_name_starts_and_cruise_height() {
    let a = load(&shipped("paper-hills.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let b = load_text(dir.path(), "other-name.toml", PAPER_REFORMATTED).unwrap();
    assert_ne!(a, b);
    assert_eq!(a.canonical_digest(), b.canonical_digest());
    assert_eq!(
        digest::hex(&a.canonical_digest()).len(),
        64,
        "hex digest is 64 digits"
    );
}

#[test]
fn digest_changes_with_every_plan_value() {
    let base = paper_text();
    let d0 = {
        let dir = tempfile::tempdir().unwrap();
        load_text(dir.path(), "m.toml", &base)
            .unwrap()
            .canonical_digest()
    };
    let edits = [
        ("n = 20 }   # metres north", "n = 21 }   # metres north"),
        ("lo = 90.0, hi = 270.0", "lo = 90.0, hi = 271.0"),
        ("lo = -3.0, hi = 3.0", "lo = -3.0, hi = 3.5"),
        ("alpha_deg_s2 = 0.05", "alpha_deg_s2 = 0.06"),
        ("a_h = 0.02", "a_h = 0.021"),
        ("period_s = 20.0", "period_s = 19.0"),
        ("v_x0 = 1.0", "v_x0 = 1.1"),
        ("slope_x = 0.03", "slope_x = 0.031"),
        ("x0 = -100.0", "x0 = -99.0"),
        ("height = 40.0", "height = 40.5"),
        ("radius = 50.0", "radius = 49.0"),
        ("x = -95.0\ny = -5.0", "x = -94.0\ny = -5.0"),
        ("# [rewards]", "[rewards]\ngoal = 2.0\n#"),
        ("# [rewards]", "[rewards]\nsteep = -2.0\n#"),
        ("# [rewards]", "[rewards]\nsteep_rule = \"climb\"\n#"),
        ("# [rewards]", "[rewards]\nsteep_rule = \"both\"\n#"),
        ("# [rewards]", "[solver]\ngamma = 0.9\n#"),
        ("# [rewards]", "[solver]\nepsilon = 1e-7\n#"),
        (
            "# [rewards]",
            "[[obstacles]]\nkind = \"circle\"\nx = 0.0\ny = -60.0\nradius = 3.0\n#",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (from, to) in edits {
        let m = load_text(dir.path(), "m.toml", &edit(&base, from, to)).unwrap();
        assert_ne!(
            m.canonical_digest(),
            d0,
            "edit `{from}` -> `{to}` kept the digest"
        );
    }
}

/// Under the paper's rule value iteration reads neither `steep_rule` nor `climb_mps`: the
/// digest is the one every paper-rule mission had before the keys existed (pinned below),
/// written out or not. Under the climb rule both count.
#[test]
fn digest_reads_the_climb_rate_only_under_a_rule_that_uses_it() {
    let dir = tempfile::tempdir().unwrap();
    let digest = |climb: &str, rule: &str| {
        let mut t = edit(
            &paper_text(),
            "cruise_agl = 5.0",
            &format!("cruise_agl = 5.0\n{climb}"),
        );
        t = edit(&t, "# [rewards]", &format!("[rewards]\n{rule}\n#"));
        load_text(dir.path(), "m.toml", &t)
            .unwrap()
            .canonical_digest()
    };
    let plain = load(&shipped("paper-hills.toml"))
        .unwrap()
        .canonical_digest();
    assert_eq!(digest("", ""), plain);
    assert_eq!(digest("climb_mps = 0.25", "steep_rule = \"paper\""), plain);
    assert_eq!(digest("climb_mps = 0.4", ""), plain);
    let climb = digest("", "steep_rule = \"climb\"");
    assert_ne!(climb, plain);
    assert_eq!(digest("climb_mps = 0.25", "steep_rule = \"climb\""), climb);
    assert_ne!(digest("climb_mps = 0.4", "steep_rule = \"climb\""), climb);
    assert_ne!(digest("", "steep_rule = \"both\""), climb);
}

#[test]
fn digest_of_a_raster_follows_its_values_not_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let shipped_m = load(&shipped("ridge.toml")).unwrap();
    // Same values under another file name: same digest.
    let asc = std::fs::read_to_string(shipped("ridge.asc")).unwrap();
    std::fs::write(dir.path().join("renamed.asc"), &asc).unwrap();
    let toml = std::fs::read_to_string(shipped("ridge.toml"))
        .unwrap()
        .replace("file = \"ridge.asc\"", "file = \"renamed.asc\"");
    let renamed = load_text(dir.path(), "r.toml", &toml).unwrap();
    assert_eq!(renamed.canonical_digest(), shipped_m.canonical_digest());
    // One height changed by a centimetre: another digest.
    let changed = ridge_with(dir.path(), |a| replace_value(a, 1000, "3.21")).unwrap();
    assert_ne!(changed.canonical_digest(), shipped_m.canonical_digest());
}

#[test]
fn geotiff_terrain_loads_like_the_ascii_grid() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(shipped("ridge.tif"), dir.path().join("ridge.tif")).unwrap();
    let toml = std::fs::read_to_string(shipped("ridge.toml"))
        .unwrap()
        .replace("file = \"ridge.asc\"", "file = \"ridge.tif\"");
    let tif = load_text(dir.path(), "r.toml", &toml).unwrap();
    let asc = load(&shipped("ridge.toml")).unwrap();
    assert_eq!(
        tif.designated_wind(None).unwrap().cells(),
        asc.designated_wind(None).unwrap().cells()
    );
    let e = load_text(
        dir.path(),
        "r.toml",
        &toml.replace("ridge.tif", "ridge.png"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains(
            "`terrain.file` is \"ridge.png\", expected an ESRI ASCII grid (.asc) or a GeoTIFF"
        ),
        "{e}"
    );
}

/// The encoding of `digest.rs` is a contract with stored policies: this pins it for the
/// shipped paper mission. Change it only together with `DIGEST_TAG`'s version.
#[test]
fn digest_of_paper_hills_is_pinned() {
    let m = load(&shipped("paper-hills.toml")).unwrap();
    assert_eq!(
        digest::hex(&m.canonical_digest()),
        "4895497d6f0711629b9e2131e970c534790fbfeaa325378e76af3006add14688"
    );
}

#[test]
fn too_many_states_are_refused_before_anything_is_allocated() {
    let e = err_of(&edit(
        &paper_text(),
        "n = 20 }   # yaw",
        "n = 1000000 }   # yaw",
    ));
    assert!(
        e.contains("`grid` has 20 x 20 x 1000000 x 7 states, expected at most 100000000 states"),
        "{e}"
    );
}

mod never_panics {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Any edit of a valid mission file gives a mission or an error, never a panic.
        #[test]
        fn mutated_mission_text(at in 0usize..1600, len in 0usize..8, with in "[ -~\n]{0,8}") {
            let t = paper_text();
            let at = at.min(t.len());
            let mut end = (at + len).min(t.len());
            let mut start = at;
            while !t.is_char_boundary(start) { start -= 1; }
            while !t.is_char_boundary(end) { end += 1; }
            let mutated = format!("{}{}{}", &t[..start], with, &t[end..]);
            let _ = parse(&mutated, Path::new("m.toml"));
        }

        /// Any edit of an ESRI ASCII grid gives a raster or an error, never a panic.
        #[test]
        fn mutated_raster_text(at in 0usize..200, len in 0usize..6, with in "[ -~\n]{0,6}") {
            let t = "ncols 3\nnrows 2\nxllcorner 100\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n1 2 3\n4 5 6\n";
            let at = at.min(t.len());
            let end = (at + len).min(t.len());
            let mutated = format!("{}{}{}", &t[..at], with, &t[end..]);
            let _ = crate::terrain::Raster::parse_asc(&mutated, Path::new("t.asc"), [0.0; 2]);
        }
    }
}

/// The paper mission anchored at ArduPilot's default SITL home, with start II given as a
/// latitude and longitude.
fn sited(site: &str, start_ii: &str) -> String {
    let t = edit(
        &paper_text(),
        "name = \"paper-hills\"\n",
        &format!("name = \"paper-hills\"\n\n[site]\n{site}\n"),
    );
    edit(&t, "x = 95.0\ny = -15.0", start_ii)
}

#[test]
fn a_site_anchors_the_frame_and_takes_latitude_and_longitude() {
    let dir = tempfile::tempdir().unwrap();
    let site = "lat_deg = -35.363261\nlon_deg = 149.165230\ndatum = \"amsl\"\nframe = \"ltp-ned\"";
    // 95 m north and 15 m west of the anchor (PROJ topocentric: these are within 1 mm).
    let start = Site {
        lat_deg: -35.363261,
        lon_deg: 149.165230,
    }
    .to_geodetic([95.0, -15.0]);
    let m = load_text(
        dir.path(),
        "m.toml",
        &sited(
            site,
            &format!("lat_deg = {}\nlon_deg = {}", start.0, start.1),
        ),
    )
    .unwrap();
    let s = m.site.expect("site");
    assert_eq!((s.lat_deg, s.lon_deg), (-35.363261, 149.165230));
    let ii = m.start("II").unwrap();
    assert!(
        (ii.x - 95.0).abs() < 1e-6 && (ii.y + 15.0).abs() < 1e-6,
        "{ii:?}"
    );
    // The site changes nothing value iteration reads.
    let plain = load_text(dir.path(), "plain.toml", &paper_text()).unwrap();
    assert_eq!(
        load(&shipped("paper-hills.toml"))
            .unwrap()
            .canonical_digest(),
        plain.canonical_digest()
    );
    assert_eq!(m.canonical_digest(), plain.canonical_digest());
    assert!(plain.site.is_none());
    // `leeway check` names the site and the points' latitudes and longitudes.
    let text = crate::cli::check::summary(&m, Path::new("m.toml"), None);
    assert!(
        text.contains("site         -35.3632610, 149.1652300 (WGS84)"),
        "{text}"
    );
    assert!(
        text.contains(&format!("= {:.7}, {:.7}", start.0, start.1)),
        "{text}"
    );
    let text = crate::cli::check::summary(&plain, Path::new("p.toml"), None);
    assert!(text.contains("site         none"), "{text}");
}

#[test]
fn site_and_geodetic_points_are_checked() {
    let site = "lat_deg = -35.363261\nlon_deg = 149.165230";
    let ll = "lat_deg = -35.3624\nlon_deg = 149.1651";
    let e = err_of(&sited("lat_deg = 95.0\nlon_deg = 149.0", ll));
    assert!(
        e.contains("`site.lat_deg` is 95") && e.contains("[-90, 90]"),
        "{e}"
    );
    let e = err_of(&sited("lat_deg = 0.0\nlon_deg = 181.0", ll));
    assert!(e.contains("`site.lon_deg` is 181"), "{e}");
    let e = err_of(&sited(&format!("{site}\ndatum = \"wgs84\""), ll));
    assert!(
        e.contains("`site.datum` is \"wgs84\"") && e.contains("\"amsl\""),
        "{e}"
    );
    let e = err_of(&sited(&format!("{site}\nframe = \"utm\""), ll));
    assert!(e.contains("`site.frame` is \"utm\""), "{e}");
    // Latitude and longitude need a site.
    let e = err_of(&edit(&paper_text(), "x = 95.0\ny = -15.0", ll));
    assert!(
        e.contains("`starts[1].lat_deg`") && e.contains("no [site]"),
        "{e}"
    );
    // Both forms, or half of one, are refused.
    let e = err_of(&sited(site, &format!("x = 95.0\ny = -15.0\n{ll}")));
    assert!(e.contains("not both"), "{e}");
    let e = err_of(&sited(site, "lat_deg = -35.3624"));
    assert!(e.contains("`starts[1]` has no complete point"), "{e}");
    // A geodetic point outside the area is outside like any other (1 km north).
    let e = err_of(&sited(site, "lat_deg = -35.354\nlon_deg = 149.1651"));
    assert!(
        e.contains("`starts[1].x`") && e.contains("outside the area"),
        "{e}"
    );
}

/// The ridge mission over a georeferenced fixture (`mission/fixtures/geo/`, made by
/// `scripts/make-geo-fixtures.py`), by absolute path; with `[site]` at the fixtures' site
/// when `sited`, and `extra` added to `[terrain]`.
fn geo_mission(file: &str, sited: bool, extra: &str) -> String {
    let path = shipped("fixtures/geo").join(file);
    let ridge = std::fs::read_to_string(shipped("ridge.toml")).unwrap();
    let ridge = edit(
        &ridge,
        "file = \"ridge.asc\"      # relative to this file\norigin_north = 5000.0   # map northing of local x = 0\norigin_east = 3000.0    # map easting of local y = 0\n",
        &format!("file = {:?}\n{extra}\n", path.to_str().unwrap()),
    );
    if sited {
        edit(
            &ridge,
            "[grid]",
            "[site]\nlat_deg = 36.33\nlon_deg = -84.18\n\n[grid]",
        )
    } else {
        ridge
    }
}

#[test]
fn a_georeferenced_raster_is_resampled_by_the_site() {
    for file in ["utm16n.tif", "utm16n.asc", "wgs84.tif", "nad83.asc"] {
        let dir = tempfile::tempdir().unwrap();
        let m = load_text(dir.path(), "geo.toml", &geo_mission(file, true, ""))
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        let Terrain::Raster(r) = &m.terrain else {
            panic!("a raster")
        };
        assert!(r.georef().is_some(), "{file}");
        // The fixtures' ground (see terrain::resample's tests) under the start `south`.
        let (x, y) = (-85.0f64, -40.0f64);
        let want = 300.0 + 0.08 * x - 0.05 * y
            + 20.0 * (-((x - 30.0).powi(2) + (y + 20.0).powi(2)) / 7200.0).exp();
        assert!((m.terrain.height(x, y) - want).abs() < 0.2, "{file}");
    }
}

#[test]
fn a_georeferenced_raster_needs_a_site_and_no_origin() {
    let e = err_of(&geo_mission("utm16n.tif", false, ""));
    assert!(
        e.contains("`terrain.file` is a georeferenced raster (EPSG:32616 (WGS 84 / UTM zone 16N), read from")
            && e.contains("but the mission has no [site], expected a [site] table"),
        "{e}"
    );
    let e = err_of(&geo_mission("utm16n.asc", true, "origin_north = 5.0"));
    assert!(
        e.contains("`terrain.origin_north` is given, but the raster is georeferenced")
            && e.contains("utm16n.prj"),
        "{e}"
    );
    // A CRS we do not read, a .prj we do not read, and an area leaving the raster: each
    // names the mission's key and the raster file.
    let e = err_of(&geo_mission("webmercator.tif", true, ""));
    assert!(
        e.contains("`terrain.file`: raster") && e.contains("ProjectedCSTypeGeoKey is EPSG:3857"),
        "{e}"
    );
    let dir = tempfile::tempdir().unwrap();
    let asc = dir.path().join("lcc.asc");
    std::fs::copy(shipped("fixtures/geo/utm16n.asc"), &asc).unwrap();
    let prj = std::fs::read_to_string(shipped("fixtures/geo/utm16n.prj")).unwrap();
    std::fs::write(
        dir.path().join("lcc.prj"),
        prj.replace("Transverse_Mercator", "Lambert_Conformal_Conic"),
    )
    .unwrap();
    let text = geo_mission("utm16n.asc", true, "").replace(
        shipped("fixtures/geo/utm16n.asc").to_str().unwrap(),
        asc.to_str().unwrap(),
    );
    let e = load_text(dir.path(), "m.toml", &text)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("lcc.prj: coordinate system: PROJCS[\"WGS_1984_UTM_Zone_16N\"] with PROJECTION[\"Lambert_Conformal_Conic\"]"),
        "{e}"
    );
    let wide = geo_mission("utm16n.tif", true, "").replace(
        "x = { lo = -100.0, hi = 100.0, n = 20 }",
        "x = { lo = -200.0, hi = 200.0, n = 40 }",
    );
    let e = err_of(&wide);
    assert!(e.contains("the mission area leaves the raster"), "{e}");
}

#[test]
fn the_flow_rule_and_its_ground_keys() {
    let dir = tempfile::tempdir().unwrap();
    let m = load(&shipped("paper-hills.toml")).unwrap();
    // Unset: grass, the free stream's speed at the cruise height.
    let s = m.flow_settings();
    assert_eq!(s.roughness_m, crate::wind::flow::DEFAULT_ROUGHNESS_M);
    assert_eq!((s.reference_agl, s.cruise_agl), (5.0, 5.0));
    let text = edit(
        &edit(&paper_text(), "rule = \"terrain\"", "rule = \"flow\""),
        "towards_deg = 0.0",
        "towards_deg = 0.0\nroughness_m = 0.05\nreference_agl = 10.0",
    );
    let f = load_text(dir.path(), "f.toml", &text).unwrap();
    assert_eq!(
        f.wind,
        WindRule::Flow {
            speed: 0.4,
            towards_deg: 0.0
        }
    );
    let s = f.flow_settings();
    assert_eq!((s.roughness_m, s.reference_agl), (0.05, 10.0));
    let w = f.designated_wind(None).unwrap();
    assert_eq!(w.calm_cells(), 0);
    assert!(w.vertical().iter().any(|v| *v < 0.0));
    let e = err_of(&edit(
        &paper_text(),
        "towards_deg = 0.0",
        "towards_deg = 0.0\nroughness_m = -1",
    ));
    assert!(e.contains("`wind.roughness_m`"), "{e}");
    let e = err_of(&edit(
        &paper_text(),
        "towards_deg = 0.0",
        "towards_deg = 0.0\nreference_agl = 0.001",
    ));
    assert!(e.contains("`wind.reference_agl`"), "{e}");
    assert_eq!(
        s.profile_datum,
        crate::wind::flow::ProfileDatum::Local,
        "the default datum"
    );
    let lifted = edit(
        &text,
        "reference_agl = 10.0",
        "reference_agl = 10.0\nprofile_datum = \"inflow\"",
    );
    let lifted = load_text(dir.path(), "g.toml", &lifted).unwrap();
    assert_eq!(
        lifted.flow_settings().profile_datum,
        crate::wind::flow::ProfileDatum::Inflow
    );
    let e = err_of(&edit(
        &paper_text(),
        "towards_deg = 0.0",
        "towards_deg = 0.0\nprofile_datum = \"sea\"",
    ));
    assert!(
        e.contains("`wind.profile_datum`") && e.contains("\"inflow\""),
        "{e}"
    );
    let e = err_of(&edit(
        &paper_text(),
        "rule = \"terrain\"",
        "rule = \"breeze\"",
    ));
    assert!(e.contains("\"flow\""), "{e}");
}

/// `[wind] rule = "field"`: the file is resolved against the mission's directory and is the
/// mission's own planning wind; its `speed` and `towards_deg` are its free stream (a uniform
/// rule for what reads one). A field without a file, or a file with another rule, is refused
/// naming the key.
#[test]
fn the_field_rule_names_a_file_beside_the_mission() {
    let dir = tempfile::tempdir().unwrap();
    let text = edit(
        &edit(&paper_text(), "rule = \"terrain\"", "rule = \"field\""),
        "towards_deg = 0.0",
        "towards_deg = 0.0\nfile = \"cfd/paper-hills-cfd.vtk\"",
    );
    let f = load_text(dir.path(), "f.toml", &text).unwrap();
    let file = dir.path().join("cfd/paper-hills-cfd.vtk");
    assert_eq!(f.wind_field.as_deref(), Some(file.as_path()));
    assert_eq!(
        f.planning_wind(),
        crate::wind::gridded::PlanningWind::Field(file)
    );
    assert_eq!(
        f.wind,
        WindRule::Uniform {
            speed: 0.4,
            towards_deg: 0.0
        }
    );
    let paper = load(&shipped("paper-hills.toml")).unwrap();
    assert_eq!(paper.wind_field, None);
    assert_eq!(
        paper.planning_wind(),
        crate::wind::gridded::PlanningWind::Rule(paper.wind)
    );
    let e = err_of(&edit(
        &paper_text(),
        "rule = \"terrain\"",
        "rule = \"field\"",
    ));
    assert!(e.contains("`wind.rule`") && e.contains("`file`"), "{e}");
    let e = err_of(&edit(
        &paper_text(),
        "towards_deg = 0.0",
        "towards_deg = 0.0\nfile = \"cfd.vtk\"",
    ));
    assert!(
        e.contains("`wind.file`") && e.contains("\"terrain\""),
        "{e}"
    );
}
