//! `leeway export MISSION [--policy P] [--track FILE] [--psi DEG] [--rate DEG_S] -o F.geojson`:
//! the mission area, its designated wind, the policy's greedy action arrows and a flown track
//! as GeoJSON in WGS84 ([`super::geojson`]), for QGIS or Google Earth.
//!
//! The track is read from a `.tlog` (the daemon's `--tlog` or the SITL's: every
//! `LOCAL_POSITION_NED` from the flight controller, in order) or a `.csv` (the SITL's
//! `--log`, columns `x_m`, `y_m`, or a CSV with `x` and `y` as `leeway plot track` reads).
//! Local positions are taken in the mission's frame (the daemon's reading of
//! `LOCAL_POSITION_NED` for a mission whose flight controller's origin is its anchor).

use super::geojson::{document, ActionSlice, Track};
use crate::link::dialect::MavMessage;
use crate::link::frame::{parse_datagram, Content};
use crate::link::tlog::read_tlog;
use crate::mission::Mission;
use crate::policy::Policy;
use std::path::{Path, PathBuf};

/// Why an export cannot be written. All are bad input (exit code 2) but `Write`.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(
        "{mission}: no [site]: expected a [site] table (lat_deg, lon_deg) to place the map on \
         the Earth"
    )]
    NoSite { mission: PathBuf },
    #[error("track {path}: {why}")]
    Track { path: PathBuf, why: String },
    #[error("--psi {psi}: outside the policy's heading axis [{lo}, {hi}) deg")]
    HeadingOutside { psi: f64, lo: f64, hi: f64 },
    #[error("policy: {0}")]
    Policy(String),
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// PURE: every `LOCAL_POSITION_NED` `[x, y]` in a tlog's bytes, in order.
pub fn tlog_positions(bytes: &[u8]) -> Result<Vec<[f64; 2]>, String> {
    let records = read_tlog(bytes)?;
    let mut points = Vec::new();
    for (_, frame) in &records {
        for f in parse_datagram(frame, None).0 {
            if let Content::Message(MavMessage::LOCAL_POSITION_NED(p)) = f.content {
                points.push([p.x as f64, p.y as f64]);
            }
        }
    }
    if points.is_empty() {
        return Err(format!(
            "{} records and no LOCAL_POSITION_NED, expected the flight controller's positions",
            records.len()
        ));
    }
    Ok(points)
}

/// The track's local points from a `.tlog` or a `.csv` file.
pub fn read_track(path: &Path) -> Result<Vec<[f64; 2]>, ExportError> {
    let err = |why: String| ExportError::Track {
        path: path.to_path_buf(),
        why,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("tlog") => tlog_positions(&bytes).map_err(err),
        Some("csv") => {
            let text = String::from_utf8(bytes).map_err(|_| err("not UTF-8 text".into()))?;
            super::plot_track::parse(&text).map_err(err)
        }
        _ => Err(err(
            "expected a .tlog (MAVLink telemetry log) or a .csv (x, y columns)".into(),
        )),
    }
}

/// The GeoJSON text of `mission` (read from `mission_path`), with the policy's wind and the
/// greedy actions of its (`psi_deg`, `rate_deg_s`) slice when a policy is given (else the
/// mission's own designated wind), and the track when given.
pub fn export(
    mission: &Mission,
    mission_path: &Path,
    policy: Option<&Policy>,
    psi_deg: Option<f64>,
    rate_deg_s: f64,
    track: Option<(&Path, &[[f64; 2]])>,
) -> Result<String, ExportError> {
    let site = mission.site.ok_or_else(|| ExportError::NoSite {
        mission: mission_path.to_path_buf(),
    })?;
    let (wind, rule) = match policy {
        Some(p) => (
            crate::wind::CellWind::from_cells(&p.meta.grid, p.wind.clone()).ok_or_else(|| {
                ExportError::Policy(format!(
                    "{} wind vectors for {} x-y cells",
                    p.wind.len(),
                    p.meta.grid.xy_len()
                ))
            })?,
            p.meta
                .wind_rule
                .map_or_else(|| "policy".to_string(), |r| r.to_string()),
        ),
        None => (mission.designated_wind(None), mission.wind.to_string()),
    };
    let slice = match policy {
        Some(p) => {
            let g = &p.meta.grid;
            let psi = psi_deg
                .or_else(|| mission.starts.first().map(|s| s.heading_deg))
                .unwrap_or(g.psi.centre(0));
            if g.psi_index(psi).is_none() {
                return Err(ExportError::HeadingOutside {
                    psi,
                    lo: g.psi.lo,
                    hi: g.psi.hi,
                });
            }
            Some(ActionSlice {
                policy: p,
                psi_deg: psi,
                rate_deg_s,
            })
        }
        None => None,
    };
    let source;
    let track = match track {
        Some((path, points)) => {
            source = path.display().to_string();
            Some(Track {
                points,
                source: &source,
            })
        }
        None => None,
    };
    let doc = document(mission, &site, &wind, &rule, slice.as_ref(), track.as_ref());
    Ok(serde_json::to_string(&doc).expect("a JSON value serialises"))
}

impl ExportError {
    /// Whether the error is the input's (exit code 2), not the machine's.
    pub fn is_input(&self) -> bool {
        !matches!(self, ExportError::Write { .. })
    }
}

/// Writes `text` to `path` atomically.
pub fn write(path: &Path, text: &str) -> Result<(), ExportError> {
    crate::atomic_file::write(path, text.as_bytes()).map_err(|source| ExportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::Site;
    use serde_json::Value;

    fn repo(p: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
    }

    /// The paper mission anchored at a site (a temporary copy of the shipped file).
    fn sited_paper(dir: &Path) -> (Mission, PathBuf) {
        let text = std::fs::read_to_string(repo("mission/paper-hills.toml")).unwrap();
        let text = text.replacen(
            "[grid]",
            "[site]\nlat_deg = 36.33\nlon_deg = -84.18\n\n[grid]",
            1,
        );
        let path = dir.join("paper-sited.toml");
        std::fs::write(&path, text).unwrap();
        (crate::mission::load(&path).unwrap(), path)
    }

    fn features<'a>(doc: &'a Value, kind: &str) -> Vec<&'a Value> {
        doc["features"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["properties"]["kind"] == kind)
            .collect()
    }

    /// A recorded flight (`tests/gcs/data/flight-I.tlog`: the daemon flying start I of the
    /// paper mission through the SITL): the exported track is every LOCAL_POSITION_NED of the
    /// tlog, in order, each within 2 mm once converted back to the local frame.
    #[test]
    fn the_tlogs_positions_line_up_with_the_exported_track() {
        let dir = tempfile::tempdir().unwrap();
        let (m, path) = sited_paper(dir.path());
        let tlog = repo("tests/gcs/data/flight-I.tlog");
        let points = read_track(&tlog).unwrap();
        assert!(points.len() > 100, "{} positions", points.len());
        let text = export(&m, &path, None, None, 0.0, Some((&tlog, &points))).unwrap();
        let out = dir.path().join("flight.geojson");
        write(&out, &text).unwrap();
        let doc: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        let track = features(&doc, "track");
        assert_eq!(track.len(), 1);
        let coords = track[0]["geometry"]["coordinates"].as_array().unwrap();
        assert_eq!(coords.len(), points.len());
        let site = m.site.unwrap();
        let mut worst = 0.0f64;
        for (c, p) in coords.iter().zip(&points) {
            let (lon, lat) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
            let q = site.to_local(lat, lon);
            worst = worst.max((q[0] - p[0]).abs()).max((q[1] - p[1]).abs());
        }
        assert!(worst < 2e-3, "worst {worst} m");
        // The flight starts at start I and ends near the destination, in the area.
        let i = m.start("I").unwrap();
        assert!((points[0][0] - i.x).hypot(points[0][1] - i.y) < 3.0);
    }

    /// RFC 7946's shape, checked as a generic reader would: a FeatureCollection of Features
    /// with Point / LineString / Polygon geometries of [lon, lat] positions inside WGS84's
    /// ranges, closed counter-clockwise rings, no `crs` member; and the known anchor lands
    /// where it should.
    #[test]
    fn the_document_is_rfc_7946_geojson() {
        let dir = tempfile::tempdir().unwrap();
        let (m, path) = sited_paper(dir.path());
        let p = crate::policy::tests::small_policy();
        let m_small = Mission {
            grid: p.meta.grid,
            ..m.clone()
        };
        let text = export(&m_small, &path, Some(&p), None, 0.0, None).unwrap();
        let doc: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(doc["type"], "FeatureCollection");
        assert!(doc.get("crs").is_none());
        let position = |c: &Value| {
            let c = c.as_array().unwrap();
            assert_eq!(c.len(), 2);
            let (lon, lat) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
            assert!((-180.0..=180.0).contains(&lon) && (-90.0..=90.0).contains(&lat));
            [lon, lat]
        };
        let mut kinds = std::collections::BTreeMap::new();
        for f in doc["features"].as_array().unwrap() {
            assert_eq!(f["type"], "Feature");
            assert!(f.get("crs").is_none());
            *kinds
                .entry(f["properties"]["kind"].as_str().unwrap().to_string())
                .or_insert(0) += 1;
            let g = &f["geometry"];
            match g["type"].as_str().unwrap() {
                "Point" => {
                    position(&g["coordinates"]);
                }
                "LineString" => {
                    let c = g["coordinates"].as_array().unwrap();
                    assert!(c.len() >= 2);
                    c.iter().for_each(|c| {
                        position(c);
                    });
                }
                "Polygon" => {
                    for ring in g["coordinates"].as_array().unwrap() {
                        let r: Vec<[f64; 2]> =
                            ring.as_array().unwrap().iter().map(position).collect();
                        assert!(r.len() >= 4 && r.first() == r.last());
                        let area: f64 = r
                            .windows(2)
                            .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
                            .sum();
                        assert!(area > 0.0, "exterior ring not counter-clockwise");
                    }
                }
                other => panic!("geometry {other}"),
            }
        }
        let g = p.meta.grid;
        assert_eq!(kinds["area"], 1);
        assert_eq!(kinds["wind"], g.xy_len());
        assert_eq!(kinds["start"], m.starts.len());
        assert!(kinds["action"] > 0 && kinds["action"] < g.xy_len());
        // The destination converts back to the mission's.
        let d = features(&doc, "destination")[0]["geometry"]["coordinates"].clone();
        let site: Site = m.site.unwrap();
        let q = site.to_local(d[1].as_f64().unwrap(), d[0].as_f64().unwrap());
        assert!((q[0] - m.destination[0]).abs() < 2e-3 && (q[1] - m.destination[1]).abs() < 2e-3);
    }

    #[test]
    fn a_mission_without_a_site_and_bad_tracks_are_refused() {
        let path = repo("mission/paper-hills.toml");
        let m = crate::mission::load(&path).unwrap();
        let e = export(&m, &path, None, None, 0.0, None).unwrap_err();
        assert!(e.to_string().contains("no [site]") && e.is_input(), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("t.tlog");
        std::fs::write(&bad, [0u8; 12]).unwrap();
        let e = read_track(&bad).unwrap_err().to_string();
        assert!(
            e.contains("t.tlog") && e.contains("not a frame start"),
            "{e}"
        );
        let e = read_track(&dir.path().join("t.gpx"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.gpx"), "{e}");
    }
}
