//! PURE: a mission, its planning wind, a policy's greedy actions and a flown track as one
//! GeoJSON `FeatureCollection` (RFC 7946): WGS84 longitude, latitude in that order, no `crs`
//! member, polygons closed with their exterior rings counter-clockwise, so QGIS, Google Earth
//! and any GeoJSON reader open it without a plugin.
//!
//! Every feature has a `kind` property: `area` (the planning area's outline), `goal` (the
//! goal cell), `destination`, `start`, `obstacle`, `wind` (per x-y cell, an arrow from the
//! cell centre to where the designated wind alone carries the airship in one decision
//! period), `action` (per x-y cell, an arrow from the cell centre along the greedy action's
//! displacement with the designated wind, paper eqs. 7-10, for one heading and yaw rate), and
//! `track` (the flown positions in order). Local points become latitude and longitude through
//! the mission's [`Site`] (the local tangent plane at its anchor).

use crate::cli::gcs_map::outline;
use crate::mdp::displacement::displacement;
use crate::mission::{Mission, Site};
use crate::policy::{action_name, Policy};
use crate::wind::CellWind;
use serde_json::{json, Value};

/// Coordinates are rounded to 1e-8 degrees (at most 0.6 mm on the ground).
fn deg(v: f64) -> f64 {
    (v * 1e8).round() / 1e8
}

/// `[lon, lat]` of a local point.
fn position(site: &Site, p: [f64; 2]) -> Value {
    let (lat, lon) = site.to_geodetic(p);
    json!([deg(lon), deg(lat)])
}

fn feature(geometry: Value, properties: Value) -> Value {
    json!({"type": "Feature", "geometry": geometry, "properties": properties})
}

fn line(site: &Site, points: &[[f64; 2]]) -> Value {
    json!({"type": "LineString", "coordinates": points.iter().map(|p| position(site, *p)).collect::<Vec<_>>()})
}

/// A closed ring, counter-clockwise seen from above (local x north, y east: counter-clockwise
/// is a negative shoelace sum in (x, y), since (y, x) is (east, north)).
fn polygon(site: &Site, ring: &[[f64; 2]]) -> Value {
    let mut r: Vec<[f64; 2]> = ring.to_vec();
    if r.first() != r.last() {
        r.extend(r.first().copied());
    }
    let shoelace: f64 = r
        .windows(2)
        .map(|w| w[0][1] * w[1][0] - w[1][1] * w[0][0])
        .sum();
    if shoelace < 0.0 {
        r.reverse();
    }
    json!({"type": "Polygon", "coordinates": [r.iter().map(|p| position(site, *p)).collect::<Vec<_>>()]})
}

/// The outline of `[x0, x1] × [y0, y1]`, each side split in `k` pieces (a straight local edge
/// is very slightly curved in latitude and longitude).
fn rectangle(x0: f64, x1: f64, y0: f64, y1: f64, k: usize) -> Vec<[f64; 2]> {
    let corners = [[x0, y0], [x0, y1], [x1, y1], [x1, y0], [x0, y0]];
    let mut ring = Vec::with_capacity(4 * k + 1);
    for w in corners.windows(2) {
        for s in 0..k {
            let t = s as f64 / k as f64;
            ring.push([
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ]);
        }
    }
    ring.push([x0, y0]);
    ring
}

/// The greedy actions of `policy` on the slice holding heading `psi_deg` and yaw rate
/// `rate_deg_s`.
pub struct ActionSlice<'a> {
    pub policy: &'a Policy,
    pub psi_deg: f64,
    pub rate_deg_s: f64,
}

/// A flown track: its local points in order and where they came from.
pub struct Track<'a> {
    pub points: &'a [[f64; 2]],
    pub source: &'a str,
    /// How the points were placed in the mission's frame (which messages, which origin).
    pub frame: &'a str,
}

/// The document. `wind` is the designated wind per x-y cell (the policy's, or the mission's
/// rule's); `site` places the local frame.
pub fn document(
    mission: &Mission,
    site: &Site,
    wind: &CellWind,
    wind_rule: &str,
    actions: Option<&ActionSlice>,
    track: Option<&Track>,
) -> Value {
    let mut features = mission_features(mission, site);
    features.extend(wind_features(mission, site, wind, wind_rule));
    if let Some(a) = actions {
        features.extend(action_features(site, a));
    }
    if let Some(t) = track {
        features.push(feature(
            line(site, t.points),
            json!({"kind": "track", "source": t.source, "frame": t.frame, "points": t.points.len()}),
        ));
    }
    json!({
        "type": "FeatureCollection",
        "name": mission.name,
        "features": features,
    })
}

/// The mission's area, goal cell, destination, starts and obstacles, in that order.
fn mission_features(mission: &Mission, site: &Site) -> Vec<Value> {
    let g = &mission.grid;
    let mut features = vec![feature(
        polygon(site, &rectangle(g.x.lo, g.x.hi, g.y.lo, g.y.hi, 8)),
        json!({"kind": "area", "mission": mission.name, "cells": [g.x.n, g.y.n]}),
    )];
    let (gx, gy) = mission.goal_cell();
    let (x0, y0) = (g.x.cell_lo(gx), g.y.cell_lo(gy));
    features.push(feature(
        polygon(
            site,
            &rectangle(x0, x0 + g.x.width(), y0, y0 + g.y.width(), 1),
        ),
        json!({"kind": "goal", "cell": [gx, gy]}),
    ));
    features.push(feature(
        json!({"type": "Point", "coordinates": position(site, mission.destination)}),
        json!({"kind": "destination", "x": mission.destination[0], "y": mission.destination[1]}),
    ));
    for s in &mission.starts {
        features.push(feature(
            json!({"type": "Point", "coordinates": position(site, [s.x, s.y])}),
            json!({"kind": "start", "name": s.name, "heading_deg": s.heading_deg, "x": s.x, "y": s.y}),
        ));
    }
    for (i, o) in mission.obstacles.iter().enumerate() {
        features.push(feature(
            polygon(site, &outline(o)),
            json!({"kind": "obstacle", "index": i}),
        ));
    }
    features
}

/// One arrow per x-y cell: the designated wind's drift over one decision period.
fn wind_features(mission: &Mission, site: &Site, wind: &CellWind, wind_rule: &str) -> Vec<Value> {
    let g = &mission.grid;
    let mut features = Vec::with_capacity(g.x.n * g.y.n);
    let period = mission.vehicle.period_s;
    for ix in 0..g.x.n {
        for iy in 0..g.y.n {
            let c = [g.x.centre(ix), g.y.centre(iy)];
            let f = wind.at_cell(ix, iy);
            let speed = f[0].hypot(f[1]);
            features.push(feature(
                line(site, &[c, [c[0] + f[0] * period, c[1] + f[1] * period]]),
                json!({
                    "kind": "wind", "rule": wind_rule, "cell": [ix, iy],
                    "speed_m_s": (speed * 1e3).round() / 1e3,
                    "towards_deg": (f[1].atan2(f[0]).to_degrees().rem_euclid(360.0) * 10.0).round() / 10.0,
                    "calm": speed == 0.0, "arrow_s": period,
                }),
            ));
        }
    }
    features
}

/// One arrow per free cell of the slice: the displacement of the policy's greedy action.
fn action_features(site: &Site, a: &ActionSlice) -> Vec<Value> {
    let mut features = Vec::new();
    let p = a.policy;
    let pg = &p.meta.grid;
    let (ipsi, irate) = (
        pg.psi.clamped_index(a.psi_deg),
        pg.rate.clamped_index(a.rate_deg_s),
    );
    let wind_at = |x: f64, y: f64| p.wind_at(x, y);
    for ix in 0..pg.x.n {
        for iy in 0..pg.y.n {
            if p.is_goal(ix, iy) || p.is_blocked(ix, iy) {
                continue;
            }
            let cell = [ix, iy, ipsi, irate];
            let q = pg.centre(cell);
            let act = p.action(cell);
            let d = displacement(&p.meta.vehicle, &pg.rate, &wind_at, q, act);
            let c = [q[0], q[1]];
            features.push(feature(
                line(site, &[c, [c[0] + d[0], c[1] + d[1]]]),
                json!({
                    "kind": "action", "cell": [ix, iy], "action": action_name(act),
                    "value": (p.value(cell) * 1e6).round() / 1e6,
                    "psi_deg": pg.psi.centre(ipsi), "rate_deg_s": pg.rate.centre(irate),
                }),
            ));
        }
    }
    features
}
