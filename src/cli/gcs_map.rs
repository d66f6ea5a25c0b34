//! `leeway policy map POLICY --mission M [-o F.json]`: everything a ground-station map needs
//! from a mission and its policy, as one JSON document, so that a ground station (`gcs/`,
//! `leeway-gcs`) draws leeway's terrain, designated wind and predictions without a second
//! implementation of the terrain or the displacement model.
//!
//! The document (`"format": "leeway-map"`, `"version": 1`): the grid's axes; the decision
//! period; destination, goal cell, starts and obstacle outlines; the policy's designated wind
//! and obstacle flags per x-y cell (`xy_index = ix * ny + iy`, the daemon's `f_designated`);
//! the terrain sampled on a lattice of [`LATTICE`] × [`LATTICE`] points over the area
//! (`z[i * ny + j]` at `x.lo + i * dx`, `y.lo + j * dy`; a ground station interpolates it
//! for heights above ground and contours it); and per state (state-index order)
//! the x-y displacement `D_c` of each action in [`ACTIONS`] order from the cell centre with
//! the designated wind (paper eqs. 7-10), to which a ground station adds `df T` (eqs. 15-16)
//! and the measured point to show where the active action is predicted to end.

use crate::mdp::displacement::{displacement, ACTIONS};
use crate::mission::{Mission, Obstacle};
use crate::policy::Policy;
use crate::terrain::HeightMap;
use serde_json::{json, Value};

/// Terrain samples per axis: over the paper mission's 200 m, 0.5 m apart; Catmull-Rom
/// interpolation of them (as `leeway-gcs` does) is within 1 cm of the terrain model there,
/// bilinear within about 5 cm (the steep hill B bends most).
pub const LATTICE: usize = 401;

/// Round to a millimetre (keeps the document a few megabytes for a paper-sized grid).
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The outline of an obstacle as a closed ring (a circle as 72 chords).
pub fn outline(o: &Obstacle) -> Vec<[f64; 2]> {
    match o {
        Obstacle::Circle { x, y, radius } => (0..=72)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 72.0;
                [x + radius * a.cos(), y + radius * a.sin()]
            })
            .collect(),
        Obstacle::Polygon { vertices } => {
            let mut v = vertices.clone();
            v.extend(vertices.first().copied());
            v
        }
    }
}

/// The map document of `mission` flown with `policy` (whose digest the caller has checked).
pub fn map_document(mission: &Mission, policy: &Policy) -> Value {
    let g = policy.meta.grid;
    let wind = |x: f64, y: f64| policy.wind[g.xy_index(g.x.clamped_index(x), g.y.clamped_index(y))];
    let dxy: Vec<Vec<f64>> = (0..g.len())
        .map(|s| {
            let q = g.centre(g.cell(s));
            ACTIONS
                .iter()
                .flat_map(|&a| {
                    let d = displacement(&policy.meta.vehicle, &g.rate, &wind, q, a);
                    [mm(d[0]), mm(d[1])]
                })
                .collect()
        })
        .collect();
    let step = |lo: f64, hi: f64| (hi - lo) / (LATTICE - 1) as f64;
    let (dx, dy) = (step(g.x.lo, g.x.hi), step(g.y.lo, g.y.hi));
    let z: Vec<f64> = (0..LATTICE * LATTICE)
        .map(|k| {
            let (i, j) = (k / LATTICE, k % LATTICE);
            mm(mission
                .terrain
                .height(g.x.lo + i as f64 * dx, g.y.lo + j as f64 * dy))
        })
        .collect();
    let digest: String = policy
        .meta
        .mission_digest
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let mut doc = json!({
        "format": "leeway-map",
        "version": 1,
        "mission": mission.name,
        "mission_digest": digest,
        "wind_rule": policy.meta.wind_rule.map(|r| r.to_string()),
        "grid": g,
        "period_s": policy.meta.vehicle.period_s,
        "destination": mission.destination,
        "site": mission.site.map(|s| json!({"lat_deg": s.lat_deg, "lon_deg": s.lon_deg})),
        "goal_cell": [policy.meta.goal_xy.0, policy.meta.goal_xy.1],
        "starts": mission.starts.iter().map(|s| json!({
            "name": s.name, "x": s.x, "y": s.y, "heading_deg": s.heading_deg,
        })).collect::<Vec<_>>(),
        "obstacles": mission.obstacles.iter().map(outline).collect::<Vec<_>>(),
        "blocked": policy.blocked,
        "wind": policy.wind.iter().map(|f| [mm(f[0]), mm(f[1])]).collect::<Vec<_>>(),
        "terrain": {
            "x": {"lo": g.x.lo, "hi": g.x.hi, "n": LATTICE},
            "y": {"lo": g.y.lo, "hi": g.y.hi, "n": LATTICE},
            "z": z,
        },
        "displacement": {"actions": ACTIONS, "dxy": dxy},
    });
    // The vertical wind of a `flow` or `field` plan (m/s, up, per x-y cell as `wind`), which
    // the climb check reads; the paper's rules have none and their documents no such key.
    if !policy.vertical.is_empty() {
        doc["vertical"] = policy
            .vertical
            .iter()
            .map(|w| mm(*w))
            .collect::<Vec<_>>()
            .into();
    }
    doc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_document_holds_the_policy_and_the_model() {
        let p = crate::policy::tests::small_policy();
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("mission/paper-hills.toml");
        let m = crate::mission::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let doc = map_document(&m, &p);
        let g = p.meta.grid;
        assert_eq!(doc["format"], "leeway-map");
        assert_eq!(doc["grid"]["x"]["n"], g.x.n);
        assert_eq!(doc["wind"].as_array().unwrap().len(), g.xy_len());
        assert!(
            doc.get("vertical").is_none(),
            "a horizontal plan has no vertical key"
        );
        let mut sinking = p.clone();
        sinking.vertical = (0..g.xy_len()).map(|k| -0.001 * k as f64).collect();
        let w = map_document(&m, &sinking)["vertical"].clone();
        assert_eq!(w.as_array().unwrap().len(), g.xy_len());
        assert_eq!(w[3], -0.003);
        assert_eq!(
            doc["terrain"]["z"].as_array().unwrap().len(),
            LATTICE * LATTICE
        );
        let dxy = doc["displacement"]["dxy"].as_array().unwrap();
        assert_eq!(dxy.len(), g.len());
        // Each row is the model's displacement, to the millimetre.
        let s = g.len() / 2;
        let c = g.centre(g.cell(s));
        let wind = |x: f64, y: f64| p.wind[g.xy_index(g.x.clamped_index(x), g.y.clamped_index(y))];
        let d = displacement(&p.meta.vehicle, &g.rate, &wind, c, ACTIONS[1]);
        assert!((dxy[s][2].as_f64().unwrap() - d[0]).abs() <= 5e-4);
        assert!((dxy[s][3].as_f64().unwrap() - d[1]).abs() <= 5e-4);
        let z0 = doc["terrain"]["z"][0].as_f64().unwrap();
        assert!((z0 - m.terrain.height(g.x.lo, g.y.lo)).abs() <= 5e-4);
    }
}
