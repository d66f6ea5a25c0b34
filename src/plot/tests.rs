//! Every figure rendered to real PNG and SVG files, decoded back and checked to be drawn.

use super::*;
use crate::mission::{self, Mission};
use std::path::Path;

fn shipped(name: &str) -> Mission {
    mission::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("mission")
            .join(name),
    )
    .unwrap()
}

/// Where figures go: a fresh temporary directory, or `LEEWAY_PLOT_DIR` when set (to look
/// at them).
fn out_dir() -> (Option<tempfile::TempDir>, std::path::PathBuf) {
    match std::env::var_os("LEEWAY_PLOT_DIR") {
        Some(d) => {
            std::fs::create_dir_all(&d).unwrap();
            (None, d.into())
        }
        None => {
            let t = tempfile::tempdir().unwrap();
            let p = t.path().to_path_buf();
            (Some(t), p)
        }
    }
}

/// Decodes a PNG and returns (width, height, fraction of non-white pixels, distinct colours).
fn inspect_png(path: &Path) -> (u32, u32, f64, usize) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let px: Vec<[u8; 3]> = buf[..info.buffer_size()]
        .chunks(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let drawn = px.iter().filter(|p| **p != [255, 255, 255]).count();
    let mut colours: Vec<[u8; 3]> = px.clone();
    colours.sort_unstable();
    colours.dedup();
    (
        info.width,
        info.height,
        drawn as f64 / px.len() as f64,
        colours.len(),
    )
}

fn assert_drawn(path: &Path) {
    let (w, h, drawn, colours) = inspect_png(path);
    assert!(w >= 600 && h >= 600, "{w} x {h}");
    assert!(drawn > 0.5, "only {drawn} of the pixels drawn");
    assert!(colours > 50, "only {colours} colours");
}

#[test]
fn wind_figure_of_the_paper_scenario() {
    let m = shipped("paper-hills.toml");
    let (_keep, dir) = out_dir();
    let w = m.designated_wind(None).unwrap();
    let png = dir.join("wind-paper.png");
    plot_wind(&m, &w, &png).unwrap();
    assert_drawn(&png);
    // The calm-cell blue is present.
    let svg = dir.join("wind-paper.svg");
    plot_wind(&m, &w, &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg"), "{}", &text[..40]);
    assert!(text.contains("88 of 400 cells calm"));
    assert!(text.contains("destination"));
}

#[test]
fn wind_figure_of_the_raster_mission_with_obstacles() {
    let m = shipped("ridge.toml");
    let (_keep, dir) = out_dir();
    let png = dir.join("wind-ridge.png");
    plot_wind_titled(
        &m,
        &m.designated_wind(None).unwrap(),
        Some("ridge: terrain:0.4:0"),
        &png,
    )
    .unwrap();
    assert_drawn(&png);
}

#[test]
fn policy_figure_renders_a_slice() {
    let m = shipped("paper-hills.toml");
    let g = &m.grid;
    let goal = m.goal_cell();
    // A synthetic value: closer to the goal is better; actions in stripes of all three.
    let mut values = vec![0.0; g.len()];
    let mut actions = vec![0i8; g.len()];
    for s in 0..g.len() {
        let [ix, iy, _, _] = g.cell(s);
        let d = ((ix as f64 - goal.0 as f64).powi(2) + (iy as f64 - goal.1 as f64).powi(2)).sqrt();
        values[s] = 0.95f64.powf(d);
        actions[s] = ((ix + iy) % 3) as i8 - 1;
    }
    let (_keep, dir) = out_dir();
    let png = dir.join("policy.png");
    plot_policy(g, &m.terrain, &values, &actions, 10, 3, goal, &png).unwrap();
    assert_drawn(&png);
    let svg = dir.join("policy.svg");
    plot_policy(g, &m.terrain, &values, &actions, 10, 3, goal, &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains('↺') && text.contains('↻'));
    // Bad input is refused, not drawn.
    let e = plot_policy(g, &m.terrain, &values[1..], &actions, 10, 3, goal, &png).unwrap_err();
    assert!(
        e.to_string().contains("expected 56000 values and actions"),
        "{e}"
    );
    let e = plot_policy(g, &m.terrain, &values, &actions, 20, 3, goal, &png).unwrap_err();
    assert!(e.to_string().contains("cell psi 20"), "{e}");
    actions[5] = 2;
    let e = plot_policy(g, &m.terrain, &values, &actions, 10, 3, goal, &png).unwrap_err();
    assert!(e.to_string().contains("action 2"), "{e}");
}

#[test]
fn trajectory_figure_renders_tracks() {
    let m = shipped("paper-hills.toml");
    let arc = |y0: f64, bend: f64| -> Vec<[f64; 2]> {
        (0..=40)
            .map(|k| {
                let t = k as f64 / 40.0;
                [
                    95.0 - 190.0 * t,
                    y0 + (-5.0 - y0) * t + bend * (std::f64::consts::PI * t).sin(),
                ]
            })
            .collect()
    };
    let tracks = vec![
        ("I, terrain:0.4".to_string(), arc(5.0, -40.0)),
        ("II, uniform:0".to_string(), arc(-15.0, 25.0)),
    ];
    let (_keep, dir) = out_dir();
    let png = dir.join("tracks.png");
    plot_trajectory(&m, &tracks, &png).unwrap();
    assert_drawn(&png);
    let bad = vec![("nan", vec![[0.0, f64::NAN]])];
    assert!(plot_trajectory(&m, &bad, &png)
        .unwrap_err()
        .to_string()
        .contains("non-finite"));
}

#[test]
fn unknown_extension_is_refused_and_nothing_is_written() {
    let m = shipped("paper-hills.toml");
    let dir = tempfile::tempdir().unwrap();
    for name in ["wind.jpg", "wind"] {
        let p = dir.path().join(name);
        let e = plot_wind(&m, &m.designated_wind(None).unwrap(), &p).unwrap_err();
        assert!(matches!(e, PlotError::Extension { .. }));
        assert!(e.to_string().contains("expected .png or .svg"), "{e}");
        assert!(!p.exists());
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    // Upper-case extensions are fine.
    assert_eq!(Format::of_path(Path::new("a/B.PNG")).unwrap(), Format::Png);
}

#[test]
fn writing_into_a_missing_directory_is_an_io_error() {
    let m = shipped("paper-hills.toml");
    let e = plot_wind(
        &m,
        &m.designated_wind(None).unwrap(),
        Path::new("/nonexistent-dir/wind.png"),
    )
    .unwrap_err();
    assert!(matches!(e, PlotError::Io { .. }), "{e}");
}

#[test]
fn wind_pair_draws_both_fields_side_by_side() {
    let m = shipped("paper-hills.toml");
    let (_keep, dir) = out_dir();
    let designated = m.designated_wind(None).unwrap();
    let actual = crate::wind::CellWind::uniform(&m.grid, [0.55, 0.1]);
    let path = dir.join("wind-pair.png");
    plot_wind_pair(&m, (&designated, "designated"), (&actual, "actual"), &path).unwrap();
    assert_drawn(&path);
    let (w, h, _, _) = inspect_png(&path);
    let (w1, h1) = map::figure_size(&m.grid);
    assert_eq!((w, h), (2 * w1, h1));
    // A field on another grid is refused, naming both sizes.
    let small = crate::grid::Grid {
        x: crate::grid::Axis::new(-100.0, 100.0, 4),
        ..m.grid
    };
    let wrong = crate::wind::CellWind::uniform(&small, [0.4, 0.0]);
    let e = plot_wind_pair(&m, (&designated, "d"), (&wrong, "a"), &dir.join("x.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("4 x 20") && e.contains("20 x 20"), "{e}");
}
