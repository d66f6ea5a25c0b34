//! A georeferenced mission's terrain over the whole mesh box, not only its planning area.
//!
//! A mission resamples its raster onto the planning area (plus half a metre); outside it the
//! edge heights are held ([`leeway::terrain::raster`]). That is right for flying, but the CFD
//! box reaches 60-120 m beyond the area, and held edges there would give the inflow a plateau
//! instead of the real approach to the hills. When the mission's raster is georeferenced and
//! covers the box, the case is made on the raster resampled over the whole box (same
//! bilinear resampling, same site); a local raster or an analytic terrain is used as it is.

use super::case::{bounds, CaseSpec};
use leeway::mission::Mission;
use leeway::terrain::extent::Extent;
use leeway::terrain::resample::resample;
use leeway::terrain::source::{open, Format, Opened};
use leeway::terrain::RasterError;
use leeway::terrain::Terrain;

/// Beyond the box on every side, m (the terrain-following mesh and the inlet's lowest-ground
/// search sample the terrain on the box's edges).
const MARGIN: f64 = 10.0;

/// The box of `spec` as a north/east extent in the mission's frame, plus [`MARGIN`].
pub fn box_extent(spec: &CaseSpec) -> Extent {
    let [a_lo, a_hi, c_lo, c_hi] = spec.domain;
    let corners = [(a_lo, c_lo), (a_lo, c_hi), (a_hi, c_lo), (a_hi, c_hi)]
        .map(|(a, c)| spec.frame.to_mission(a, c));
    let [x_lo, x_hi, y_lo, y_hi] = bounds(&corners);
    Extent {
        x_lo: x_lo - MARGIN,
        x_hi: x_hi + MARGIN,
        y_lo: y_lo - MARGIN,
        y_hi: y_hi + MARGIN,
    }
}

/// `mission`'s georeferenced raster resampled over `spec`'s box, or `None` when the terrain
/// is not a georeferenced raster. An error when the raster does not cover the box (it names
/// the first point outside).
pub fn over_box(mission: &Mission, spec: &CaseSpec) -> Result<Option<Terrain>, RasterError> {
    let (Terrain::Raster(r), Some(site)) = (&mission.terrain, mission.site) else {
        return Ok(None);
    };
    let Some(g) = r.georef() else {
        return Ok(None);
    };
    let Some(format) = Format::of(&g.file) else {
        return Ok(None);
    };
    let Opened::Georeferenced { grid, crs, .. } = open(&g.file, format)? else {
        return Ok(None);
    };
    let to_wgs84 = |p: [f64; 2]| site.to_geodetic(p);
    let wide = resample(&grid, crs, box_extent(spec), &to_wgs84, &g.file)?;
    Ok(Some(Terrain::Raster(wide)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cfd::case::Resolution;
    use leeway::terrain::HeightMap;
    use std::path::Path;

    fn mission(name: &str) -> Mission {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../mission")
            .join(name);
        leeway::mission::load(&p).unwrap()
    }

    /// The bundled site: upstream of its area (120 m south of its south edge, on the cone's
    /// south-east foot) the box's terrain is the raster's real ground, far below the held
    /// edge of the mission's own terrain; inside the area the two agree.
    #[test]
    fn the_box_of_a_georeferenced_mission_has_the_real_ground() {
        let m = mission("maunga-whau.toml");
        let spec = CaseSpec::for_mission(&m, Resolution::Full).unwrap();
        let e = box_extent(&spec);
        assert!(
            e.x_lo < m.grid.x.lo - 80.0 && e.x_hi > m.grid.x.hi + 120.0,
            "{e:?}"
        );
        let wide = over_box(&m, &spec)
            .unwrap()
            .expect("a georeferenced raster");
        let (held, real) = (m.terrain.height(-170.0, 120.0), wide.height(-170.0, 120.0));
        assert!(
            held - real > 10.0,
            "held edge {held} m, real ground {real} m"
        );
        for (x, y) in [(0.0, 100.0), (-80.0, 185.0), (100.0, 205.0)] {
            let (a, b) = (m.terrain.height(x, y), wide.height(x, y));
            assert!((a - b).abs() < 0.3, "({x}, {y}): {a} m vs {b} m");
        }
    }

    /// An analytic mission keeps its terrain.
    #[test]
    fn an_analytic_mission_is_used_as_it_is() {
        let m = mission("paper-hills.toml");
        let spec = CaseSpec::for_mission(&m, Resolution::Full).unwrap();
        assert!(over_box(&m, &spec).unwrap().is_none());
    }
}
