//! Raw → validated: turns a [`RawMission`] into a [`Mission`], refusing anything the planner
//! could not use, with an error that names the file, the key (with its line and column) and
//! what was expected.

use super::budget::{Budget, Item, Plan};
use super::checker::{num, Checker};
use super::error::MissionError;
use super::obstacle::polygon_area;
use super::raw::{RawAxis, RawMission, RawObstacle, RawPoint, RawSite, RawTerrain};
use super::vehicle::{MAX_CLIMB_MPS, MAX_YAW_LAG_S};
use super::{FlowGround, Mission, Obstacle, Rewards, Site, Start, SteepRule, Vehicle};
use crate::grid::{Axis, Grid};
use crate::mdp::settings::DEFAULT_MAX_SWEEPS;
use crate::terrain::crs::Crs;
use crate::terrain::extent::Extent;
use crate::terrain::resample::resample;
use crate::terrain::source::read_bound;
use crate::terrain::source::{open, Format, Opened};
use crate::terrain::RasterError;
use crate::terrain::{AnalyticTerrain, Hill, Terrain, GRADIENT_STEP};
use crate::wind::WindRule;
use std::path::{Path, PathBuf};

/// The largest state count a mission may ask for (10^8: one f64 per state is already 800 MB,
/// and the planner keeps several such tables).
pub const MAX_STATES: usize = 100_000_000;

/// Validates a parsed mission file. `text` is the file's text (for line/column lookups),
/// `path` the file's path (for messages and for resolving a relative raster path).
///
/// `max_memory` is the memory budget of planning it ([`super::budget`]): a mission whose
/// planner tables, or whose terrain file's size or header, would need more is refused
/// before the terrain is read.
pub fn check(
    raw: RawMission,
    text: &str,
    path: &Path,
    max_memory: u64,
) -> Result<Mission, MissionError> {
    let c = Checker { text, path };
    let grid = c.grid(&raw)?;
    let vehicle = c.vehicle(&raw)?;
    let site = raw.site.as_ref().map(|s| c.site(s)).transpose()?;
    let (wind, wind_field) = c.wind(&raw)?;
    let flow_ground = c.flow_ground(&raw)?;
    let obstacles = raw
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| c.obstacle(i, o))
        .collect::<Result<Vec<_>, _>>()?;
    let rewards = c.rewards(&raw)?;
    let plan = Plan {
        grid,
        vehicle,
        rewards,
        wind,
        obstacles: &obstacles,
        hills: raw.terrain.hills.as_ref().map_or(0, Vec::len),
        resolution: None,
        max_sweeps: DEFAULT_MAX_SWEEPS,
        jacobi: false,
        values: crate::mdp::solve::Values::F64,
    };
    let planned = Budget::planner(&plan);
    c.within_budget(&planned, max_memory, &plan)?;
    let terrain = c.terrain(
        &raw.terrain,
        &grid,
        site.as_ref(),
        (&planned, max_memory, &plan),
    )?;
    let destination = c.point("destination", &raw.destination, site.as_ref())?;
    c.inside_area(&grid, "destination", destination)?;
    c.clear_of(&grid, &obstacles, "destination", destination)?;
    let starts = c.starts(&raw, &grid, &obstacles, site.as_ref())?;
    let name = c.name(&raw)?;
    let mission = Mission {
        name,
        site,
        grid,
        vehicle,
        terrain,
        wind,
        wind_field,
        flow_ground,
        destination,
        starts,
        obstacles,
        rewards,
    };
    match &raw.vehicle.include {
        None => Ok(mission),
        Some(file) => {
            // An identified vehicle file, relative to the mission's directory: its keys
            // replace the mission's own, its held rates narrow the rate axis.
            if file.trim().is_empty() {
                return Err(c.invalid("vehicle.include", "is empty", "a vehicle file's path"));
            }
            let at = path.parent().unwrap_or(Path::new("")).join(file);
            super::vehicle_file::load(&at)?.apply(mission, &at)
        }
    }
}

impl Checker<'_> {
    /// `[[starts]]`: each a name used once, a point inside the area and clear of the
    /// obstacles, and a heading on the grid's psi axis.
    fn starts(
        &self,
        raw: &RawMission,
        grid: &Grid,
        obstacles: &[Obstacle],
        site: Option<&Site>,
    ) -> Result<Vec<Start>, MissionError> {
        let mut starts: Vec<Start> = Vec::with_capacity(raw.starts.len());
        for (i, s) in raw.starts.iter().enumerate() {
            let key = format!("starts[{i}]");
            if s.name.trim().is_empty() {
                return Err(self.invalid(
                    &format!("{key}.name"),
                    "is empty",
                    "a name such as \"I\"",
                ));
            }
            if starts.iter().any(|t| t.name == s.name) {
                return Err(self.invalid(
                    &format!("{key}.name"),
                    format!("is \"{}\" again", s.name),
                    "a name not used by an earlier start",
                ));
            }
            let p = self.point(&key, &s.point(), site)?;
            self.inside_area(grid, &key, p)?;
            self.clear_of(grid, obstacles, &key, p)?;
            let heading = self.finite(&format!("{key}.heading_deg"), s.heading_deg)?;
            if grid.psi_index(heading).is_none() {
                return Err(self.invalid(
                    &format!("{key}.heading_deg"),
                    format!("is {}", num(heading)),
                    &format!(
                        "a heading inside the grid's psi axis [{}, {}) degrees",
                        grid.psi.lo, grid.psi.hi
                    ),
                ));
            }
            starts.push(Start {
                name: s.name.clone(),
                x: p[0],
                y: p[1],
                heading_deg: heading,
            });
        }
        Ok(starts)
    }

    /// The mission's name: `name`, or the file's stem without one.
    fn name(&self, raw: &RawMission) -> Result<String, MissionError> {
        Ok(match &raw.name {
            Some(n) if n.trim().is_empty() => {
                return Err(self.invalid("name", "is empty", "a mission name or no `name` key"))
            }
            Some(n) => n.clone(),
            None => self
                .path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mission".to_string()),
        })
    }

    /// `Ok` when `budget` fits `max_memory` and the work limit, else the refusal.
    fn within_budget(
        &self,
        budget: &Budget,
        max_memory: u64,
        plan: &Plan,
    ) -> Result<(), MissionError> {
        budget
            .check(max_memory, Some(plan))
            .map_err(|r| MissionError::Budget {
                path: self.path.to_path_buf(),
                refusal: Box::new(r),
            })
    }

    /// `[site]`: the anchor inside WGS84's ranges; the datum and the frame, when given, the
    /// only ones read.
    fn site(&self, s: &RawSite) -> Result<Site, MissionError> {
        let lat = self.within(
            "site.lat_deg",
            s.lat_deg,
            90.0,
            "a WGS84 latitude in [-90, 90] degrees north",
        )?;
        let lon = self.within(
            "site.lon_deg",
            s.lon_deg,
            180.0,
            "a WGS84 longitude in [-180, 180] degrees east",
        )?;
        for (key, value, only, what) in [
            (
                "site.datum",
                &s.datum,
                "amsl",
                "\"amsl\" (terrain heights in metres above mean sea level)",
            ),
            (
                "site.frame",
                &s.frame,
                "ltp-ned",
                "\"ltp-ned\" (the local tangent plane at the anchor, x north, y east)",
            ),
        ] {
            if let Some(v) = value {
                if v != only {
                    return Err(self.invalid(key, format!("is \"{v}\""), what));
                }
            }
        }
        Ok(Site {
            lat_deg: lat,
            lon_deg: lon,
        })
    }

    /// A point given as local `x`, `y` metres, or as `lat_deg`, `lon_deg` on a mission with a
    /// site (converted into the site's local frame); never both, never half of one.
    fn point(
        &self,
        key: &str,
        p: &RawPoint,
        site: Option<&Site>,
    ) -> Result<[f64; 2], MissionError> {
        let k = |f: &str| format!("{key}.{f}");
        match (p.x, p.y, p.lat_deg, p.lon_deg) {
            (Some(x), Some(y), None, None) => {
                Ok([self.finite(&k("x"), x)?, self.finite(&k("y"), y)?])
            }
            (None, None, Some(lat), Some(lon)) => {
                let lat = self.finite(&k("lat_deg"), lat)?;
                let lon = self.finite(&k("lon_deg"), lon)?;
                let Some(site) = site else {
                    return Err(self.invalid(
                        &k("lat_deg"),
                        "is given, but the mission has no [site]",
                        "local x and y, or a [site] table that anchors the local frame",
                    ));
                };
                if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
                    return Err(self.invalid(
                        &k("lat_deg"),
                        format!("is ({}, {})", num(lat), num(lon)),
                        "a WGS84 latitude in [-90, 90] and longitude in [-180, 180]",
                    ));
                }
                Ok(site.to_local(lat, lon))
            }
            (Some(_), Some(_), _, _) => Err(self.invalid(
                &k("lat_deg"),
                "is given beside x and y",
                "either local x and y or lat_deg and lon_deg, not both",
            )),
            _ => Err(self.invalid(
                key,
                "has no complete point",
                "x and y (local metres), or lat_deg and lon_deg (with a [site])",
            )),
        }
    }

    fn axis(&self, key: &str, a: &RawAxis, unit: &str) -> Result<Axis, MissionError> {
        let lo = self.finite(&format!("{key}.lo"), a.lo)?;
        let hi = self.finite(&format!("{key}.hi"), a.hi)?;
        if lo >= hi {
            return Err(self.invalid(
                &format!("{key}.hi"),
                format!("is {} with lo = {}", num(hi), num(lo)),
                &format!("hi > lo ({unit})"),
            ));
        }
        if !(hi - lo).is_finite() {
            return Err(self.invalid(
                &format!("{key}.hi"),
                format!("is {} with lo = {}", num(hi), num(lo)),
                &format!("an axis whose span hi - lo is finite ({unit})"),
            ));
        }
        if a.n < 1 {
            return Err(self.invalid(
                &format!("{key}.n"),
                format!("is {}", a.n),
                "a number of cells >= 1",
            ));
        }
        Ok(Axis::new(lo, hi, a.n as usize))
    }

    fn grid(&self, raw: &RawMission) -> Result<Grid, MissionError> {
        let g = &raw.grid;
        let grid = Grid {
            x: self.axis("grid.x", &g.x, "metres north")?,
            y: self.axis("grid.y", &g.y, "metres east")?,
            psi: self.axis("grid.psi", &g.psi, "degrees")?,
            rate: self.axis("grid.rate", &g.rate, "degrees per second")?,
        };
        if grid.psi.span() > 360.0 + 1e-9 {
            return Err(self.invalid(
                "grid.psi.hi",
                format!("spans {} degrees", grid.psi.span()),
                "a psi axis spanning at most 360 degrees",
            ));
        }
        let states = [grid.y.n, grid.psi.n, grid.rate.n]
            .iter()
            .try_fold(grid.x.n, |acc, n| acc.checked_mul(*n));
        if states.is_none_or(|s| s > MAX_STATES) {
            return Err(self.invalid(
                "grid",
                format!(
                    "has {} x {} x {} x {} states",
                    grid.x.n, grid.y.n, grid.psi.n, grid.rate.n
                ),
                &format!("at most {MAX_STATES} states"),
            ));
        }
        Ok(grid)
    }

    fn vehicle(&self, raw: &RawMission) -> Result<Vehicle, MissionError> {
        let v = &raw.vehicle;
        Ok(Vehicle {
            alpha_deg_s2: self.positive("vehicle.alpha_deg_s2", v.alpha_deg_s2, "deg/s^2")?,
            a_h: self.positive("vehicle.a_h", v.a_h, "m/s^2")?,
            period_s: self.positive("vehicle.period_s", v.period_s, "seconds")?,
            v_x0: self.positive("vehicle.v_x0", v.v_x0, "m/s")?,
            cruise_agl: self.positive("vehicle.cruise_agl", v.cruise_agl, "metres")?,
            climb_mps: self.climb_rate(v.climb_mps.unwrap_or(Vehicle::DEFAULT_CLIMB_MPS))?,
            yaw_lag_s: v.yaw_lag_s.map(|t| self.yaw_lag(t)).transpose()?,
            sway_per_yaw_rate: v
                .sway_per_yaw_rate
                .map(|g| self.sway_gain("vehicle.sway_per_yaw_rate", g))
                .transpose()?,
        })
    }

    /// `vehicle.yaw_lag_s`: > 0, and at most [`MAX_YAW_LAG_S`].
    fn yaw_lag(&self, v: f64) -> Result<f64, MissionError> {
        let key = "vehicle.yaw_lag_s";
        let v = self.positive(key, v, "seconds")?;
        if v > MAX_YAW_LAG_S {
            return Err(self.invalid(
                key,
                format!("is {}", num(v)),
                &format!("a yaw-rate lag of at most {MAX_YAW_LAG_S} s"),
            ));
        }
        Ok(v)
    }

    /// `vehicle.climb_mps`: > 0, and at most [`MAX_CLIMB_MPS`].
    fn climb_rate(&self, v: f64) -> Result<f64, MissionError> {
        let key = "vehicle.climb_mps";
        let v = self.positive(key, v, "m/s")?;
        if v > MAX_CLIMB_MPS {
            return Err(self.invalid(
                key,
                format!("is {}", num(v)),
                &format!("a climb rate of at most {MAX_CLIMB_MPS} m/s"),
            ));
        }
        Ok(v)
    }

    /// `rewards.steep_rule`: one of the [`SteepRule`] names.
    fn steep_rule(&self, raw: &RawMission) -> Result<SteepRule, MissionError> {
        match &raw.rewards.steep_rule {
            None => Ok(SteepRule::default()),
            Some(name) => name.parse().map_err(|_| {
                self.invalid(
                    "rewards.steep_rule",
                    format!("is {name:?}"),
                    "\"paper\" (eqs. 12-13), \"climb\" (against vehicle.climb_mps) or \"both\"",
                )
            }),
        }
    }

    /// Refuses a key that belongs to the other kind of a kinded table.
    fn only_for(&self, key: &str, present: bool, kind: &str) -> Result<(), MissionError> {
        if present {
            Err(self.invalid(key, "is given", &format!("it only with kind = \"{kind}\"")))
        } else {
            Ok(())
        }
    }

    /// The terrain; a raster only after its size or header shows that reading it keeps the
    /// plan within the budget (`(planned, max_memory, plan)`: the planner's own budget).
    fn terrain(
        &self,
        t: &RawTerrain,
        grid: &Grid,
        site: Option<&Site>,
        budget: (&Budget, u64, &Plan),
    ) -> Result<Terrain, MissionError> {
        match t.kind.as_str() {
            "analytic" => self.analytic_terrain(t),
            "raster" => self.raster_terrain(t, grid, site, budget),
            other => Err(self.invalid(
                "terrain.kind",
                format!("is \"{other}\""),
                "\"analytic\" or \"raster\"",
            )),
        }
    }

    /// `kind = "analytic"`: the base, slopes and hills, none of a raster's keys.
    fn analytic_terrain(&self, t: &RawTerrain) -> Result<Terrain, MissionError> {
        self.only_for("terrain.file", t.file.is_some(), "raster")?;
        self.only_for("terrain.origin_north", t.origin_north.is_some(), "raster")?;
        self.only_for("terrain.origin_east", t.origin_east.is_some(), "raster")?;
        let mut hills = Vec::new();
        for (i, h) in t.hills.iter().flatten().enumerate() {
            let key = format!("terrain.hills[{i}]");
            hills.push(Hill {
                name: h.name.clone(),
                x: self.finite(&format!("{key}.x"), h.x)?,
                y: self.finite(&format!("{key}.y"), h.y)?,
                radius: self.positive(&format!("{key}.radius"), h.radius, "metres")?,
                height: self.finite(&format!("{key}.height"), h.height)?,
            });
        }
        Ok(Terrain::Analytic(AnalyticTerrain {
            base: self.finite("terrain.base", t.base.unwrap_or(0.0))?,
            slope_x: self.finite("terrain.slope_x", t.slope_x.unwrap_or(0.0))?,
            slope_y: self.finite("terrain.slope_y", t.slope_y.unwrap_or(0.0))?,
            x0: self.finite("terrain.x0", t.x0.unwrap_or(0.0))?,
            y0: self.finite("terrain.y0", t.y0.unwrap_or(0.0))?,
            hills,
        }))
    }

    /// `kind = "raster"`: the file, read only once its size or header shows that the plan
    /// stays within the budget, placed by its origin or (georeferenced) by the site, and
    /// covering the area with the gradient's margin.
    fn raster_terrain(
        &self,
        t: &RawTerrain,
        grid: &Grid,
        site: Option<&Site>,
        (planned, max_memory, plan): (&Budget, u64, &Plan),
    ) -> Result<Terrain, MissionError> {
        for (key, present) in [
            ("terrain.base", t.base.is_some()),
            ("terrain.slope_x", t.slope_x.is_some()),
            ("terrain.slope_y", t.slope_y.is_some()),
            ("terrain.x0", t.x0.is_some()),
            ("terrain.y0", t.y0.is_some()),
            ("terrain.hills", t.hills.is_some()),
        ] {
            self.only_for(key, present, "analytic")?;
        }
        let Some(file) = &t.file else {
            return Err(self.invalid(
                "terrain",
                "has no `file`",
                "file = \"NAME.asc\" or \"NAME.tif\" for kind = \"raster\"",
            ));
        };
        let raster_path = self.relative(file);
        let Some(format) = Format::of(&raster_path) else {
            return Err(self.invalid(
                "terrain.file",
                format!("is \"{file}\""),
                "an ESRI ASCII grid (.asc) or a GeoTIFF (.tif, .tiff)",
            ));
        };
        let raster_err = |source: RasterError| MissionError::Raster {
            path: self.path.to_path_buf(),
            location: self.locate("terrain.file"),
            key: "terrain.file".to_string(),
            source: Box::new(source),
        };
        let m = GRADIENT_STEP;
        let needed = Extent {
            x_lo: grid.x.lo - m,
            x_hi: grid.x.hi + m,
            y_lo: grid.y.lo - m,
            y_hi: grid.y.hi + m,
        };
        let mut with_read = planned.clone();
        with_read.items.push(Item {
            what: "terrain file read and decoded (bound from its size or header)".into(),
            keys: vec!["terrain.file".into()],
            bytes: read_bound(&raster_path, format).map_err(raster_err)?,
        });
        self.within_budget(&with_read, max_memory, plan)?;
        let raster = match open(&raster_path, format).map_err(raster_err)? {
            Opened::Local(local) => {
                let origin = [
                    self.finite("terrain.origin_north", t.origin_north.unwrap_or(0.0))?,
                    self.finite("terrain.origin_east", t.origin_east.unwrap_or(0.0))?,
                ];
                local.place(&raster_path, origin).map_err(raster_err)?
            }
            Opened::Georeferenced {
                grid: map,
                crs,
                crs_from,
            } => {
                let site = self.georeferenced_site(t, site, &crs, &crs_from)?;
                let to_wgs84 = |p: [f64; 2]| site.to_geodetic(p);
                resample(&map, crs, needed, &to_wgs84, &raster_path).map_err(raster_err)?
            }
        };
        if !raster.covers(needed.x_lo, needed.x_hi, needed.y_lo, needed.y_hi) {
            return Err(raster_err(RasterError::NotCovering {
                path: raster_path,
                extent: raster.extent(),
                needed,
                margin: m,
            }));
        }
        Ok(Terrain::Raster(raster))
    }

    /// The site that places a georeferenced raster: the mission's `[site]`, which must be
    /// there, with no `origin_north` / `origin_east` beside it (they place a local raster).
    fn georeferenced_site<'s>(
        &self,
        t: &RawTerrain,
        site: Option<&'s Site>,
        crs: &Crs,
        crs_from: &Path,
    ) -> Result<&'s Site, MissionError> {
        for (key, present) in [
            ("terrain.origin_north", t.origin_north.is_some()),
            ("terrain.origin_east", t.origin_east.is_some()),
        ] {
            if present {
                return Err(self.invalid(
                    key,
                    format!(
                        "is given, but the raster is georeferenced ({crs}, read \
                         from {})",
                        crs_from.display()
                    ),
                    "no origin_north/origin_east: the mission's [site] places \
                     a georeferenced raster",
                ));
            }
        }
        let Some(site) = site else {
            return Err(self.invalid(
                "terrain.file",
                format!(
                    "is a georeferenced raster ({crs}, read from {}), but the \
                     mission has no [site]",
                    crs_from.display()
                ),
                "a [site] table (lat_deg, lon_deg) that places the mission's \
                 local frame on the raster",
            ));
        };
        Ok(site)
    }

    /// A path from the mission file, relative to the mission file's directory.
    fn relative(&self, file: &str) -> PathBuf {
        let p = Path::new(file);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.path.parent().unwrap_or(Path::new("")).join(p)
        }
    }

    /// `[wind]`: the rule, and for `rule = "field"` the field file (`file`, relative to the
    /// mission file), whose free stream `speed` and `towards_deg` then give as a uniform rule
    /// (what reads a free stream of the plan: the wind pin's start values, the wind learning).
    fn wind(&self, raw: &RawMission) -> Result<(WindRule, Option<PathBuf>), MissionError> {
        let w = &raw.wind;
        let speed = w.speed;
        if !(speed.is_finite() && speed >= 0.0) {
            return Err(self.invalid(
                "wind.speed",
                format!("is {}", num(speed)),
                "a speed >= 0 (m/s)",
            ));
        }
        let towards_deg = self.finite("wind.towards_deg", w.towards_deg)?;
        let rule = match w.rule.as_str() {
            "uniform" | "field" => WindRule::Uniform { speed, towards_deg },
            "terrain" => WindRule::Terrain { speed, towards_deg },
            "flow" => WindRule::Flow { speed, towards_deg },
            other => {
                return Err(self.invalid(
                    "wind.rule",
                    format!("is \"{other}\""),
                    "\"uniform\", \"terrain\", \"flow\" or \"field\"",
                ))
            }
        };
        let file =
            match (w.rule.as_str(), &w.file) {
                ("field", None) => return Err(self.invalid(
                    "wind.rule",
                    "is \"field\" without a `file` key",
                    "`file = \"NAME.vtk\"`, the wind field (a VTK file) relative to the mission",
                )),
                ("field", Some(f)) if f.trim().is_empty() => {
                    return Err(self.invalid("wind.file", "is empty", "a VTK file name"))
                }
                ("field", Some(f)) => Some(self.relative(f.trim())),
                (_, Some(_)) => {
                    return Err(self.invalid(
                        "wind.file",
                        format!("is given with rule \"{}\"", w.rule),
                        "no `file` key, or `rule = \"field\"`",
                    ))
                }
                (_, None) => None,
            };
        Ok((rule, file))
    }

    /// `wind.roughness_m`, `wind.reference_agl` and `wind.profile_datum` (read by the `flow` rule; checked for
    /// every rule, because `--wind flow:...` may plan any mission with them).
    fn flow_ground(&self, raw: &RawMission) -> Result<FlowGround, MissionError> {
        let w = &raw.wind;
        let roughness_m = match w.roughness_m {
            None => FlowGround::default().roughness_m,
            Some(z0) => self.positive("wind.roughness_m", z0, "metres")?,
        };
        let reference_agl = match w.reference_agl {
            None => None,
            Some(z) if z.is_finite() && z > roughness_m => Some(z),
            Some(z) => {
                return Err(self.invalid(
                    "wind.reference_agl",
                    format!("is {}", num(z)),
                    "a height above ground above wind.roughness_m (metres)",
                ))
            }
        };
        let profile_datum = match w.profile_datum.as_deref() {
            None => FlowGround::default().profile_datum,
            Some(s) => crate::wind::flow::ProfileDatum::parse(s).ok_or_else(|| {
                self.invalid(
                    "wind.profile_datum",
                    format!("is {s:?}"),
                    "\"local\" (the local ground) or \"inflow\" (the inflow edge's lowest ground)",
                )
            })?,
        };
        Ok(FlowGround {
            roughness_m,
            reference_agl,
            profile_datum,
        })
    }

    fn obstacle(&self, i: usize, o: &RawObstacle) -> Result<Obstacle, MissionError> {
        let key = format!("obstacles[{i}]");
        let need = |field: &str, v: Option<f64>, kind: &str| {
            v.ok_or_else(|| {
                self.invalid(
                    &key,
                    format!("has no `{field}`"),
                    &format!("`{field}` for kind = \"{kind}\""),
                )
            })
        };
        match o.kind.as_str() {
            "circle" => {
                self.only_for(&format!("{key}.vertices"), o.vertices.is_some(), "polygon")?;
                Ok(Obstacle::Circle {
                    x: self.finite(&format!("{key}.x"), need("x", o.x, "circle")?)?,
                    y: self.finite(&format!("{key}.y"), need("y", o.y, "circle")?)?,
                    radius: self.positive(
                        &format!("{key}.radius"),
                        need("radius", o.radius, "circle")?,
                        "metres",
                    )?,
                })
            }
            "polygon" => {
                for (f, present) in [
                    ("x", o.x.is_some()),
                    ("y", o.y.is_some()),
                    ("radius", o.radius.is_some()),
                ] {
                    self.only_for(&format!("{key}.{f}"), present, "circle")?;
                }
                let vkey = format!("{key}.vertices");
                let Some(vertices) = &o.vertices else {
                    return Err(self.invalid(
                        &key,
                        "has no `vertices`",
                        "vertices = [[x, y], ...] for kind = \"polygon\"",
                    ));
                };
                if vertices.len() < 3 {
                    return Err(self.invalid(
                        &vkey,
                        format!("has {} vertices", vertices.len()),
                        "at least 3 [x, y] vertices",
                    ));
                }
                for (j, v) in vertices.iter().enumerate() {
                    self.finite(&format!("{vkey}[{j}][0]"), v[0])?;
                    self.finite(&format!("{vkey}[{j}][1]"), v[1])?;
                }
                if polygon_area(vertices).abs() <= 1e-9 {
                    return Err(self.invalid(
                        &vkey,
                        "encloses no area",
                        "vertices of a polygon with an area",
                    ));
                }
                Ok(Obstacle::Polygon {
                    vertices: vertices.clone(),
                })
            }
            other => Err(self.invalid(
                &format!("{key}.kind"),
                format!("is \"{other}\""),
                "\"circle\" or \"polygon\"",
            )),
        }
    }

    fn inside_area(&self, grid: &Grid, key: &str, p: [f64; 2]) -> Result<(), MissionError> {
        for (axis, v, name) in [(&grid.x, p[0], "x"), (&grid.y, p[1], "y")] {
            if axis.index_of(v).is_none() {
                return Err(self.invalid(
                    &format!("{key}.{name}"),
                    format!("is {}, outside the area", num(v)),
                    &format!(
                        "a value in the grid's {name} range [{}, {})",
                        axis.lo, axis.hi
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The point must be outside every obstacle, and so must its x-y cell (cells an obstacle
    /// overlaps are absorbing, so a start or destination there would be meaningless).
    fn clear_of(
        &self,
        grid: &Grid,
        obstacles: &[Obstacle],
        key: &str,
        p: [f64; 2],
    ) -> Result<(), MissionError> {
        if let Some(i) = obstacles.iter().position(|o| o.contains(p[0], p[1])) {
            return Err(self.invalid(
                key,
                format!("({}, {}) is inside obstacles[{i}]", p[0], p[1]),
                "a point outside every obstacle",
            ));
        }
        let (ix, iy) = (grid.x.clamped_index(p[0]), grid.y.clamped_index(p[1]));
        let (x0, y0) = (grid.x.cell_lo(ix), grid.y.cell_lo(iy));
        let (x1, y1) = (x0 + grid.x.width(), y0 + grid.y.width());
        if let Some(i) = obstacles
            .iter()
            .position(|o| o.overlaps_rect(x0, x1, y0, y1))
        {
            return Err(self.invalid(
                key,
                format!(
                    "({}, {}) is in grid cell x [{x0}, {x1}) y [{y0}, {y1}), which obstacles[{i}] overlaps",
                    p[0], p[1]
                ),
                "a point in a cell clear of every obstacle (such cells are absorbing)",
            ));
        }
        Ok(())
    }

    fn rewards(&self, raw: &RawMission) -> Result<Rewards, MissionError> {
        let d = Rewards::default();
        let r = &raw.rewards;
        let s = &raw.solver;
        let gamma = s.gamma.unwrap_or(d.gamma);
        if !(0.0..1.0).contains(&gamma) {
            return Err(self.invalid(
                "solver.gamma",
                format!("is {}", num(gamma)),
                "a discount 0 <= gamma < 1",
            ));
        }
        Ok(Rewards {
            goal: self.finite("rewards.goal", r.goal.unwrap_or(d.goal))?,
            out: self.finite("rewards.out", r.out.unwrap_or(d.out))?,
            obstacle: self.finite("rewards.obstacle", r.obstacle.unwrap_or(d.obstacle))?,
            steep: self.finite("rewards.steep", r.steep.unwrap_or(d.steep))?,
            gamma,
            epsilon: self.positive(
                "solver.epsilon",
                s.epsilon.unwrap_or(d.epsilon),
                "value units",
            )?,
            steep_rule: self.steep_rule(raw)?,
        })
    }
}
