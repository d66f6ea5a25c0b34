//! `leeway export MISSION [--policy P] [--track FILE] [--psi DEG] [--rate DEG_S] -o F.geojson`:
//! the mission area, its designated wind, the policy's greedy action arrows and a flown track
//! as GeoJSON in WGS84 ([`super::geojson`]), for QGIS or Google Earth.
//!
//! The track is read from a `.tlog` (the daemon's `--tlog` or the SITL's) or a `.csv` (the
//! SITL's `--log`, columns `x_m`, `y_m`, or a CSV with `x` and `y` as `leeway plot track`
//! reads; taken in the mission's frame, as the SITL writes it).
//!
//! A tlog's positions are the flight controller's, in ITS local frame: `LOCAL_POSITION_NED`
//! is about the FC's EKF origin, which need not be the mission's anchor. So, as the daemon
//! does in flight ([`crate::pilot::frames::FrameMap`]), [`tlog_positions`] places them on the
//! mission's site through the tlog's own `GPS_GLOBAL_ORIGIN` (the FC's flat-earth offset,
//! then the site's tangent plane); a tlog without it but with `GLOBAL_POSITION_INT` gives
//! those latitudes and longitudes instead; a tlog with neither cannot be placed, and is
//! refused. A mission without a site takes `LOCAL_POSITION_NED` as its own frame (the daemon's
//! reading there too).

use super::geojson::{document, ActionSlice, Track};
use crate::link::dialect::MavMessage;
use crate::link::frame::{parse_datagram, Content};
use crate::link::tlog::read_tlog;
use crate::mission::{Mission, Site};
use crate::pilot::frames::{FrameMap, Geodetic};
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
    #[error(transparent)]
    Flow(#[from] crate::wind::FlowError),
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// A flown track: local points in the mission's frame, in order, and how they were placed.
#[derive(Debug, Clone, PartialEq)]
pub struct FlownTrack {
    pub points: Vec<[f64; 2]>,
    /// Which messages gave the points and through what (for the GeoJSON's `frame`).
    pub frame: String,
}

/// PURE: the flown positions of a tlog's bytes in the mission's frame ([`FrameMap`] of the
/// mission's `site`, module doc): every `LOCAL_POSITION_NED` through the `GPS_GLOBAL_ORIGIN`
/// in effect when it was sent (before the first origin, the first origin: an EKF origin is
/// set once), else every `GLOBAL_POSITION_INT` (without the (0, 0) of a vehicle with no
/// position), else an error. Without a site, every `LOCAL_POSITION_NED` as it is.
pub fn tlog_positions(bytes: &[u8], site: Option<&Site>) -> Result<FlownTrack, String> {
    let records = read_tlog(bytes)?;
    let fixes = TlogFixes::read(&records)?;
    let Some(site) = site else {
        return match fixes.locals.is_empty() {
            true => Err(no_positions(records.len())),
            false => Ok(FlownTrack {
                points: fixes.locals.iter().map(|(_, p)| [p[0], p[1]]).collect(),
                frame: "LOCAL_POSITION_NED, the mission's own frame (no [site])".into(),
            }),
        };
    };
    if !fixes.origins.is_empty() && !fixes.locals.is_empty() {
        return Ok(fixes.through_origins(site));
    }
    if !fixes.globals.is_empty() {
        return Ok(FlownTrack {
            points: fixes
                .globals
                .iter()
                .map(|g| site.to_local(g.lat_deg, g.lon_deg))
                .collect(),
            frame: "GLOBAL_POSITION_INT (the tlog has no GPS_GLOBAL_ORIGIN)".into(),
        });
    }
    if fixes.locals.is_empty() {
        return Err(no_positions(records.len()));
    }
    Err(format!(
        "{} LOCAL_POSITION_NED and no GPS_GLOBAL_ORIGIN or GLOBAL_POSITION_INT: expected the \
         flight controller's EKF origin (or its global positions) to place its local frame on \
         the mission's [site]",
        fixes.locals.len()
    ))
}

/// The position messages of a tlog, in order, before they are placed on a site.
struct TlogFixes {
    /// Each finite `LOCAL_POSITION_NED` with the index of the origin in effect when it was
    /// sent (`None`: before the first).
    locals: Vec<(Option<usize>, [f64; 3])>,
    /// Each new `GPS_GLOBAL_ORIGIN` (a repeat of the last one is not new).
    origins: Vec<Geodetic>,
    /// Each valid `GLOBAL_POSITION_INT` but the (0, 0) of a vehicle with no position.
    globals: Vec<Geodetic>,
}

impl TlogFixes {
    /// The fixes of a tlog's records; an origin outside WGS84's ranges is an error.
    fn read(records: &[(u64, Vec<u8>)]) -> Result<TlogFixes, String> {
        let mut fixes = TlogFixes {
            locals: Vec::new(),
            origins: Vec::new(),
            globals: Vec::new(),
        };
        for (_, frame) in records {
            for f in parse_datagram(frame, None).0 {
                match f.content {
                    Content::Message(MavMessage::LOCAL_POSITION_NED(p)) => {
                        let at = [p.x as f64, p.y as f64, p.z as f64];
                        if at.iter().all(|v| v.is_finite()) {
                            fixes.locals.push((fixes.origins.len().checked_sub(1), at));
                        }
                    }
                    Content::Message(MavMessage::GPS_GLOBAL_ORIGIN(o)) => {
                        let g = Geodetic::from_mavlink(o.latitude, o.longitude, o.altitude);
                        if !g.is_valid() {
                            return Err(format!(
                                "GPS_GLOBAL_ORIGIN latitude {} longitude {} (1e-7 deg): \
                                 expected a position within WGS84's ranges",
                                o.latitude, o.longitude
                            ));
                        }
                        if fixes.origins.last() != Some(&g) {
                            fixes.origins.push(g);
                        }
                    }
                    Content::Message(MavMessage::GLOBAL_POSITION_INT(p)) => {
                        let g = Geodetic::from_mavlink(p.lat, p.lon, p.alt);
                        if g.is_valid() && (p.lat, p.lon) != (0, 0) {
                            fixes.globals.push(g);
                        }
                    }
                    _ => {}
                }
            }
        }
        Ok(fixes)
    }

    /// The local positions on `site` through the origin each was sent under (before the
    /// first origin, the first: an EKF origin is set once). Needs an origin and a position.
    fn through_origins(&self, site: &Site) -> FlownTrack {
        let points = self
            .locals
            .iter()
            .map(|&(k, p)| {
                let origin = self.origins[k.unwrap_or(0)];
                let m = FrameMap::Site {
                    site: *site,
                    origin,
                }
                .to_mission(p);
                [m[0], m[1]]
            })
            .collect();
        let o = self.origins[0];
        FlownTrack {
            points,
            frame: format!(
                "LOCAL_POSITION_NED about the tlog's GPS_GLOBAL_ORIGIN {:.7}, {:.7}, {:.2} m{}",
                o.lat_deg,
                o.lon_deg,
                o.alt_m,
                match self.origins.len() {
                    1 => String::new(),
                    n => format!(" (and {} later origins)", n - 1),
                }
            ),
        }
    }
}

fn no_positions(records: usize) -> String {
    format!(
        "{records} records and no LOCAL_POSITION_NED or GLOBAL_POSITION_INT, expected the \
         flight controller's positions"
    )
}

/// The track of a `.tlog` (placed on `site`, [`tlog_positions`]) or a `.csv` file.
pub fn read_track(path: &Path, site: Option<&Site>) -> Result<FlownTrack, ExportError> {
    let err = |why: String| ExportError::Track {
        path: path.to_path_buf(),
        why,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("tlog") => tlog_positions(&bytes, site).map_err(err),
        Some("csv") => {
            let text = String::from_utf8(bytes).map_err(|_| err("not UTF-8 text".into()))?;
            Ok(FlownTrack {
                points: super::plot_track::parse(&text).map_err(err)?,
                frame: "CSV x, y: the mission's frame".into(),
            })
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
    track: Option<(&Path, &FlownTrack)>,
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
        None => (mission.designated_wind(None)?, mission.wind.to_string()),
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
        Some((path, t)) => {
            source = path.display().to_string();
            Some(Track {
                points: &t.points,
                source: &source,
                frame: &t.frame,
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
    fn sited_paper(dir: &Path, lat: f64, lon: f64) -> (Mission, PathBuf) {
        let text = std::fs::read_to_string(repo("mission/paper-hills.toml")).unwrap();
        let text = crate::mission::tests::without_site(&text);
        let text = text.replacen(
            "[grid]",
            &format!("[site]\nlat_deg = {lat}\nlon_deg = {lon}\n\n[grid]"),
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
    /// paper mission through the SITL, recorded before the SITL sent GPS_GLOBAL_ORIGIN; its
    /// GLOBAL_POSITION_INT is about 35 N 136 E at the mission's (0, 0)): with the mission
    /// anchored there, the exported track is every GLOBAL_POSITION_INT, in order, and lies on
    /// the tlog's LOCAL_POSITION_NED within the two flat earths' difference (0.34 %).
    #[test]
    fn the_tlogs_positions_line_up_with_the_exported_track() {
        let dir = tempfile::tempdir().unwrap();
        let (m, path) = sited_paper(dir.path(), 35.0, 136.0);
        let tlog = repo("tests/gcs/data/flight-I.tlog");
        let flown = read_track(&tlog, m.site.as_ref()).unwrap();
        assert!(
            flown.frame.starts_with("GLOBAL_POSITION_INT"),
            "{}",
            flown.frame
        );
        let locals = read_track(&tlog, None).unwrap().points;
        assert!(locals.len() > 100, "{} positions", locals.len());
        assert_eq!(flown.points.len(), locals.len());
        let text = export(&m, &path, None, None, 0.0, Some((&tlog, &flown))).unwrap();
        let out = dir.path().join("flight.geojson");
        write(&out, &text).unwrap();
        let doc: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        let track = features(&doc, "track");
        assert_eq!(track.len(), 1);
        assert_eq!(track[0]["properties"]["frame"], flown.frame.as_str());
        let coords = track[0]["geometry"]["coordinates"].as_array().unwrap();
        assert_eq!(coords.len(), flown.points.len());
        let site = m.site.unwrap();
        let (mut worst, mut worst_local) = (0.0f64, 0.0f64);
        for ((c, p), l) in coords.iter().zip(&flown.points).zip(&locals) {
            let (lon, lat) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
            let q = site.to_local(lat, lon);
            worst = worst.max((q[0] - p[0]).abs()).max((q[1] - p[1]).abs());
            // GLOBAL_POSITION_INT is sent 30 ms after its LOCAL_POSITION_NED: at most 4 cm.
            worst_local = worst_local.max((q[0] - l[0]).hypot(q[1] - l[1]));
        }
        assert!(worst < 2e-3, "worst {worst} m");
        assert!(
            worst_local < 0.5,
            "worst against LOCAL_POSITION_NED {worst_local} m"
        );
        // The flight starts at start I.
        let i = m.start("I").unwrap();
        assert!((flown.points[0][0] - i.x).hypot(flown.points[0][1] - i.y) < 3.0);
    }

    fn frame(msg: &MavMessage, seq: u8) -> Vec<u8> {
        let header = crate::link::MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: seq,
        };
        crate::link::frame::encode(header, msg, None)
    }

    /// A tlog of `msgs` (one frame per record) at `path`.
    fn write_tlog(path: &Path, msgs: &[MavMessage]) {
        let mut w = crate::link::tlog::TlogWriter::create(path).unwrap();
        for (k, m) in msgs.iter().enumerate() {
            w.write_frame(1_000_000 + k as u64 * 100_000, &frame(m, k as u8))
                .unwrap();
        }
        w.finish().unwrap();
    }

    fn local_msg(ms: u32, p: [f64; 3]) -> MavMessage {
        MavMessage::LOCAL_POSITION_NED(crate::link::dialect::LOCAL_POSITION_NED_DATA {
            time_boot_ms: ms,
            x: p[0] as f32,
            y: p[1] as f32,
            z: p[2] as f32,
            vx: 0.0,
            vy: 0.0,
            vz: 0.0,
        })
    }

    fn origin_msg(o: &Geodetic) -> MavMessage {
        let (latitude, longitude, altitude) = o.to_mavlink();
        MavMessage::GPS_GLOBAL_ORIGIN(crate::link::dialect::GPS_GLOBAL_ORIGIN_DATA {
            latitude,
            longitude,
            altitude,
            time_usec: 0,
        })
    }

    fn global_msg(ms: u32, g: &Geodetic) -> MavMessage {
        let (lat, lon, alt) = g.to_mavlink();
        MavMessage::GLOBAL_POSITION_INT(crate::link::dialect::GLOBAL_POSITION_INT_DATA {
            time_boot_ms: ms,
            lat,
            lon,
            alt,
            relative_alt: 0,
            vx: 0,
            vy: 0,
            vz: 0,
            hdg: 0,
        })
    }

    /// A flight whose flight controller's EKF origin is 300 m north, 200 m east and 30 m
    /// below the mission's anchor (as `leeway-sitl --origin` flies it, tests/daemon/origin.rs):
    /// the tlog's LOCAL_POSITION_NED are about that origin (the first two sent before the
    /// FC answered with its GPS_GLOBAL_ORIGIN). The exported track is the flown mission
    /// points, within 2 mm; the old reading (local taken as the mission's) is 360 m off.
    #[test]
    fn a_flight_about_another_ekf_origin_is_placed_through_it() {
        let dir = tempfile::tempdir().unwrap();
        let (m, path) = sited_paper(dir.path(), 36.33, -84.18);
        let site = m.site.unwrap();
        let (lat, lon) = site.to_geodetic([300.0, 200.0]);
        // As the wire carries it (1e-7 deg, mm), so the test sees only the export's error.
        let (lat, lon, alt) = Geodetic {
            lat_deg: lat,
            lon_deg: lon,
            alt_m: 370.0,
        }
        .to_mavlink();
        let origin = Geodetic::from_mavlink(lat, lon, alt);
        let map = FrameMap::Site { site, origin };
        // Start I to the destination, 400 m above mean sea level.
        let flown: Vec<[f64; 3]> = (0..=20)
            .map(|k| {
                let f = k as f64 / 20.0;
                [95.0 - 190.0 * f, 5.0 - 10.0 * f, -400.0]
            })
            .collect();
        let mut msgs = Vec::new();
        for (k, p) in flown.iter().enumerate() {
            if k == 2 {
                msgs.push(origin_msg(&origin));
            }
            msgs.push(local_msg(1000 * k as u32, map.to_fc(*p)));
        }
        let tlog = dir.path().join("offset.tlog");
        write_tlog(&tlog, &msgs);
        let t = read_track(&tlog, Some(&site)).unwrap();
        assert!(
            t.frame.contains("GPS_GLOBAL_ORIGIN") && t.frame.contains("370.00 m"),
            "{}",
            t.frame
        );
        assert_eq!(t.points.len(), flown.len());
        let text = export(&m, &path, None, None, 0.0, Some((&tlog, &t))).unwrap();
        let doc: Value = serde_json::from_str(&text).unwrap();
        let coords = features(&doc, "track")[0]["geometry"]["coordinates"].clone();
        let coords = coords.as_array().unwrap();
        let mut worst = 0.0f64;
        for (c, p) in coords.iter().zip(&flown) {
            let q = site.to_local(c[1].as_f64().unwrap(), c[0].as_f64().unwrap());
            worst = worst.max((q[0] - p[0]).hypot(q[1] - p[1]));
        }
        assert!(worst < 2e-3, "worst {worst} m");
        // The FC's own numbers, taken as the mission's, are the offset away.
        let raw = read_track(&tlog, None).unwrap().points;
        let off = (raw[0][0] - flown[0][0]).hypot(raw[0][1] - flown[0][1]);
        assert!(
            (off - 300f64.hypot(200.0)).abs() < 2.0,
            "raw reading {off} m off"
        );
    }

    /// A tlog with GLOBAL_POSITION_INT and no GPS_GLOBAL_ORIGIN gives the global positions
    /// (the (0, 0) of a vehicle without a position skipped); one with neither is refused,
    /// naming what it expected; an origin out of WGS84's ranges is refused.
    #[test]
    fn global_positions_without_an_origin_and_a_tlog_that_cannot_be_placed() {
        let dir = tempfile::tempdir().unwrap();
        let site = Site {
            lat_deg: 36.33,
            lon_deg: -84.18,
        };
        let here = |p: [f64; 2]| {
            let (lat_deg, lon_deg) = site.to_geodetic(p);
            Geodetic {
                lat_deg,
                lon_deg,
                alt_m: 400.0,
            }
        };
        let nowhere = Geodetic {
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
        };
        let tlog = dir.path().join("g.tlog");
        write_tlog(
            &tlog,
            &[
                global_msg(0, &nowhere),
                local_msg(0, [1000.0, 0.0, 0.0]),
                global_msg(100, &here([50.0, -20.0])),
                global_msg(200, &here([40.0, -25.0])),
            ],
        );
        let t = read_track(&tlog, Some(&site)).unwrap();
        assert!(t.frame.starts_with("GLOBAL_POSITION_INT"), "{}", t.frame);
        assert_eq!(t.points.len(), 2);
        assert!(
            (t.points[1][0] - 40.0).hypot(t.points[1][1] + 25.0) < 0.02,
            "{:?}",
            t.points
        );

        let only_local = dir.path().join("l.tlog");
        write_tlog(&only_local, &[local_msg(0, [1.0, 2.0, 3.0])]);
        let e = read_track(&only_local, Some(&site))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("l.tlog") && e.contains("no GPS_GLOBAL_ORIGIN or GLOBAL_POSITION_INT"),
            "{e}"
        );
        // Without a site the same tlog is the mission's own frame.
        assert_eq!(
            read_track(&only_local, None).unwrap().points,
            vec![[1.0, 2.0]]
        );

        let bad = dir.path().join("b.tlog");
        let mut o = here([0.0, 0.0]);
        o.lat_deg = 91.0;
        write_tlog(&bad, &[origin_msg(&o), local_msg(0, [1.0, 2.0, 3.0])]);
        let e = read_track(&bad, Some(&site)).unwrap_err().to_string();
        assert!(e.contains("GPS_GLOBAL_ORIGIN latitude 910000000"), "{e}");
    }

    /// RFC 7946's shape, checked as a generic reader would: a FeatureCollection of Features
    /// with Point / LineString / Polygon geometries of [lon, lat] positions inside WGS84's
    /// ranges, closed counter-clockwise rings, no `crs` member; and the known anchor lands
    /// where it should.
    #[test]
    fn the_document_is_rfc_7946_geojson() {
        let dir = tempfile::tempdir().unwrap();
        let (m, path) = sited_paper(dir.path(), 36.33, -84.18);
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
        let path = repo("mission/ridge.toml");
        let m = crate::mission::load(&path).unwrap();
        let e = export(&m, &path, None, None, 0.0, None).unwrap_err();
        assert!(e.to_string().contains("no [site]") && e.is_input(), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("t.tlog");
        std::fs::write(&bad, [0u8; 12]).unwrap();
        let e = read_track(&bad, None).unwrap_err().to_string();
        assert!(
            e.contains("t.tlog") && e.contains("not a frame start"),
            "{e}"
        );
        let e = read_track(&dir.path().join("t.gpx"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.gpx"), "{e}");
    }
}
