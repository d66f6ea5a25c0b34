//! `leeway check MISSION`: validate a mission file and print a one-screen summary.

use crate::mission::{self, Mission};
use crate::terrain::{HeightMap, Terrain};
use crate::wind::gridded::PlanningWind;
use std::path::Path;

/// The one-screen summary `leeway check` prints.
pub fn summary(m: &Mission, path: &Path, wind: Option<&PlanningWind>) -> String {
    use std::fmt::Write;
    let g = &m.grid;
    let v = &m.vehicle;
    let r = &m.rewards;
    let mut s = String::new();
    let axis = |a: &crate::grid::Axis, unit: &str| {
        format!(
            "[{}, {}) {unit} in {} cells of {}",
            a.lo,
            a.hi,
            a.n,
            (a.width() * 1e4).round() / 1e4
        )
    };
    let _ = writeln!(s, "mission      {} ({})", m.name, path.display());
    let _ = writeln!(
        s,
        "digest       {}",
        mission::digest::hex(&m.canonical_digest())
    );
    let _ = writeln!(s, "site         {}", site_line(m));
    let _ = writeln!(s, "grid x       {}", axis(&g.x, "m"));
    let _ = writeln!(s, "     y       {}", axis(&g.y, "m"));
    let wraps = if g.psi_wraps() { ", wraps" } else { "" };
    let _ = writeln!(s, "     psi     {}{wraps}", axis(&g.psi, "deg"));
    let _ = writeln!(s, "     rate    {}", axis(&g.rate, "deg/s"));
    let _ = writeln!(s, "states       {}", g.len());
    let _ = writeln!(
        s,
        "vehicle      alpha {} deg/s^2, a_h {} m/s^2, T {} s, v_x0 {} m/s, cruise {} m AGL",
        v.alpha_deg_s2, v.a_h, v.period_s, v.v_x0, v.cruise_agl
    );
    let terrain = terrain_line(&m.terrain);
    let _ = writeln!(s, "terrain      {terrain}");
    let own = m.planning_wind();
    let wind = wind.unwrap_or(&own);
    match crate::planning::planning_cells(m, wind) {
        Ok(field) => {
            let _ = writeln!(
                s,
                "wind         {wind}: {} of {} cells calm{}",
                field.calm_cells(),
                g.xy_len(),
                sinking(&field)
            );
        }
        Err(e) => {
            let _ = writeln!(s, "wind         {wind}: {e}");
        }
    }
    place_lines(&mut s, m);
    let blocked = m.obstacle_cells().iter().filter(|c| **c).count();
    let _ = writeln!(
        s,
        "obstacles    {} ({blocked} of {} cells absorbing)",
        m.obstacles.len(),
        g.xy_len()
    );
    let _ = writeln!(
        s,
        "rewards      goal {}, out {}, obstacle {}, steep {}; gamma {}, epsilon {:e}",
        r.goal, r.out, r.obstacle, r.steep, r.gamma, r.epsilon
    );
    s
}

/// The terrain: an analytic plane with its hills, or a raster's lattice (and its CRS).
fn terrain_line(terrain: &Terrain) -> String {
    match terrain {
        Terrain::Analytic(t) => {
            let hills: Vec<String> = t
                .hills
                .iter()
                .map(|h| format!("{}({}, {}) R {} H {}", h.name, h.x, h.y, h.radius, h.height))
                .collect();
            format!(
                "analytic: plane {}, {} hill(s) {}",
                plane(t.base, t.slope_x, t.x0, t.slope_y, t.y0),
                hills.len(),
                hills.join(", ")
            )
        }
        Terrain::Raster(t) => {
            let (rows, cols) = t.shape();
            let local = format!(
                "{rows} x {cols} cells of {} m, covering {}",
                (t.cell_size() * 1e4).round() / 1e4,
                t.extent()
            );
            match t.georef() {
                None => format!("raster: {local} (local map metres, no CRS)"),
                Some(g) => georef_lines(g, &local),
            }
        }
    }
}

/// The destination and the starts: where each lies, in which cell, over which ground.
fn place_lines(s: &mut String, m: &Mission) {
    use std::fmt::Write;
    let datum = if m.site.is_some() { " AMSL" } else { "" };
    let (gx, gy) = m.goal_cell();
    let _ = writeln!(
        s,
        "destination  ({}, {}){} in cell ({gx}, {gy}), ground {:.2} m{datum}",
        m.destination[0],
        m.destination[1],
        geodetic(m, m.destination),
        m.terrain.height(m.destination[0], m.destination[1])
    );
    if m.starts.is_empty() {
        let _ = writeln!(s, "starts       none");
    }
    for (i, st) in m.starts.iter().enumerate() {
        let _ = writeln!(
            s,
            "{}{} at ({}, {}){}, heading {} deg, ground {:.2} m{datum}",
            if i == 0 {
                "starts       "
            } else {
                "             "
            },
            st.name,
            st.x,
            st.y,
            geodetic(m, [st.x, st.y]),
            st.heading_deg,
            m.terrain.height(st.x, st.y)
        );
    }
}

/// The georeferenced raster's lines: its CRS, extent and resolution in its own units, and
/// the local lattice it was resampled onto.
fn georef_lines(g: &crate::terrain::georef::Georef, local: &str) -> String {
    use crate::terrain::map_text::map_extent;
    let unit = g.crs.unit();
    format!(
        "raster {}\n\
         crs          {}\n\
         raster       {} x {} pixels of {} x {} {unit} ({:.2} x {:.2} m on the ground), \
         {} without data\n\
         extent       {}\n\
         resampled    bilinear in the raster's CRS onto {local}",
        g.file.display(),
        g.crs,
        g.cols,
        g.rows,
        g.pixel[0],
        g.pixel[1],
        g.ground[0],
        g.ground[1],
        g.nodata,
        map_extent(&g.crs, &g.extent),
    )
}

/// The `site` line: where the local frame lies on the Earth, or that nothing ties it there.
fn site_line(m: &Mission) -> String {
    match &m.site {
        Some(site) => format!(
            "{:.7}, {:.7} (WGS84): local tangent plane, x north, y east; heights AMSL",
            site.lat_deg, site.lon_deg
        ),
        None => "none: a local frame not tied to the Earth (the flight controller's local frame is taken as it)".to_string(),
    }
}

/// ` = lat, lon` of a local point on a mission with a site; empty without one.
fn geodetic(m: &Mission, p: [f64; 2]) -> String {
    m.site
        .map(|site| {
            let (lat, lon) = site.to_geodetic(p);
            format!(" = {lat:.7}, {lon:.7}")
        })
        .unwrap_or_default()
}

/// `base + sx (x - x0) + sy (y - y0)` with the zero terms left out, e.g. `0.03 (x + 100)`.
fn plane(base: f64, sx: f64, x0: f64, sy: f64, y0: f64) -> String {
    let shifted = |v: &str, o: f64| {
        if o == 0.0 {
            v.to_string()
        } else if o < 0.0 {
            format!("({v} + {})", -o)
        } else {
            format!("({v} - {o})")
        }
    };
    let mut terms = Vec::new();
    if base != 0.0 {
        terms.push(format!("{base}"));
    }
    if sx != 0.0 {
        terms.push(format!("{sx} {}", shifted("x", x0)));
    }
    if sy != 0.0 {
        terms.push(format!("{sy} {}", shifted("y", y0)));
    }
    if terms.is_empty() {
        "0".to_string()
    } else {
        terms.join(" + ")
    }
}

/// For a wind with a vertical part (`flow`, `field`), its fastest horizontal wind at cruise
/// height, its strongest sinking air and how many cells sink.
fn sinking(field: &crate::wind::CellWind) -> String {
    if field.vertical().iter().all(|w| *w == 0.0) {
        return String::new();
    }
    let w = field.vertical();
    let least = w.iter().copied().fold(0.0, f64::min);
    let sinking = w.iter().filter(|v| **v < 0.0).count();
    let fastest = field
        .cells()
        .iter()
        .map(|f| f[0].hypot(f[1]))
        .fold(0.0, f64::max);
    format!(
        "; fastest {fastest:.2} m/s, air sinks in {sinking} cells (at most {:.2} m/s)",
        -least
    )
}
