//! PURE: a gridded wind field (a CFD run, ours or the user's, or a WindNinja output written as
//! VTK) as the planning wind `field:FILE`: its `u`, `v` and `w` at cruise height above the
//! ground at every planning cell's centre, as the SITL flies in it.
//!
//! The field must cover the mission area at cruise height: a cell centre with no data is an
//! error naming the point (the planner does not invent a wind where the file has none).
//! Sampling follows the terrain near the ground ([`WindGrid::follow_terrain`]), as the SITL
//! does, so a field whose lowest nodes lie in the ground is not read low.

use super::{WindError, WindGrid};
use crate::grid::Grid;
use crate::terrain::HeightMap;
use crate::wind::{CellWind, WindRule, WindRuleError};
use std::path::PathBuf;
use std::str::FromStr;

/// What `leeway plan --wind` takes: a designation rule, or `field:FILE`, a wind field file
/// (VTK) sampled as it is. The policy of a field records a given per-cell field (wind kind 0)
/// and carries its `w`.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanningWind {
    Rule(WindRule),
    Field(PathBuf),
}

impl FromStr for PlanningWind {
    type Err = WindRuleError;

    /// `field:PATH` (the path as written, relative to the working directory), else a
    /// [`WindRule`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().split_once(':') {
            Some((kind, path)) if kind.trim().eq_ignore_ascii_case("field") => {
                if path.trim().is_empty() {
                    return Err(WindRuleError::Shape(s.to_string()));
                }
                Ok(PlanningWind::Field(PathBuf::from(path.trim())))
            }
            _ => s.parse().map(PlanningWind::Rule),
        }
    }
}

impl PlanningWind {
    /// The designation rule, if this is one.
    pub fn rule(&self) -> Option<&WindRule> {
        match self {
            PlanningWind::Rule(r) => Some(r),
            PlanningWind::Field(_) => None,
        }
    }

    /// The file-name form (the policy files and figures of `leeway eval`): a rule's
    /// [`WindRule::slug`], `field_STEM` for a field file (`field_maunga-whau-cfd`).
    pub fn slug(&self) -> String {
        match self {
            PlanningWind::Rule(r) => r.slug(),
            PlanningWind::Field(path) => format!(
                "field_{}",
                path.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            ),
        }
    }
}

impl std::fmt::Display for PlanningWind {
    /// The form [`FromStr`] reads: a rule's `kind:speed:towards_deg`, `field:PATH` as given.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlanningWind::Rule(r) => write!(f, "{r}"),
            PlanningWind::Field(path) => write!(f, "field:{}", path.display()),
        }
    }
}

/// The planning wind of `field` (read from `name`, which the errors name) over `grid`: each
/// cell centre's `(u, v)` and `w` at `agl` metres above `terrain`.
pub fn cell_wind_from_field(
    mut field: WindGrid,
    name: &str,
    grid: &Grid,
    terrain: &dyn HeightMap,
    agl: f64,
) -> Result<CellWind, WindError> {
    let area = [grid.x.lo, grid.x.hi, grid.y.lo, grid.y.hi];
    field.check_covers(name, terrain, area, [agl, agl])?;
    field.follow_terrain(terrain);
    let mut f = Vec::with_capacity(grid.xy_len());
    let mut w = Vec::with_capacity(grid.xy_len());
    for ix in 0..grid.x.n {
        for iy in 0..grid.y.n {
            let (x, y) = (grid.x.centre(ix), grid.y.centre(iy));
            let h = terrain.height(x, y) + agl;
            let v = field.sample(x, y, h).ok_or_else(|| WindError::NotCovered {
                path: name.to_string(),
                x,
                y,
                h,
                x_range: field.range(0),
                y_range: field.range(1),
                h_range: field.range(2),
            })?;
            f.push([v[0], v[1]]);
            w.push(v[2]);
        }
    }
    Ok(CellWind::with_vertical(grid, f, w).expect("one value per planning cell"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;

    struct Ramp;
    impl HeightMap for Ramp {
        fn height(&self, x: f64, _: f64) -> f64 {
            10.0 + 0.1 * x
        }
    }

    fn grid() -> Grid {
        Grid {
            x: Axis::new(-20.0, 20.0, 4),
            y: Axis::new(-10.0, 10.0, 2),
            psi: Axis::new(0.0, 360.0, 4),
            rate: Axis::new(-1.0, 1.0, 1),
        }
    }

    /// A field linear in position and height (trilinear sampling is exact for it), with air
    /// at every node.
    fn linear(origin: [f64; 3], dims: [usize; 3]) -> WindGrid {
        WindGrid::from_fn(origin, [2.0, 2.0, 1.0], dims, |x, y, h| {
            [0.4 + 0.01 * x, 0.002 * y, -0.01 * h]
        })
    }

    #[test]
    fn a_planning_wind_is_a_field_file_or_a_rule() {
        assert_eq!(
            "field:mission/maunga-whau-cfd.vtk".parse::<PlanningWind>(),
            Ok(PlanningWind::Field("mission/maunga-whau-cfd.vtk".into()))
        );
        assert_eq!(
            "flow:0.4".parse::<PlanningWind>(),
            Ok(PlanningWind::Rule("flow:0.4".parse().unwrap()))
        );
        assert!("field:".parse::<PlanningWind>().is_err());
        for w in ["field:mission/maunga-whau-cfd.vtk", "flow:0.4:30"] {
            let p: PlanningWind = w.parse().unwrap();
            assert_eq!(p.to_string().parse::<PlanningWind>(), Ok(p));
        }
        let field: PlanningWind = "field:mission/maunga-whau-cfd.vtk".parse().unwrap();
        assert_eq!(field.slug(), "field_maunga-whau-cfd");
        assert_eq!(field.rule(), None);
        assert!("breeze:0.4".parse::<PlanningWind>().is_err());
    }

    #[test]
    fn each_cell_holds_the_field_at_cruise_height_above_its_ground() {
        let g = grid();
        let field = linear([-30.0, -20.0, 0.0], [31, 21, 31]);
        let wind = cell_wind_from_field(field, "f.vtk", &g, &Ramp, 5.0).unwrap();
        for ix in 0..4 {
            for iy in 0..2 {
                let (x, y) = (g.x.centre(ix), g.y.centre(iy));
                let h = Ramp.height(x, y) + 5.0;
                let f = wind.at_cell(ix, iy);
                assert!((f[0] - (0.4 + 0.01 * x)).abs() < 1e-12, "({ix}, {iy})");
                assert!((f[1] - 0.002 * y).abs() < 1e-12);
                let w = wind.vertical()[g.xy_index(ix, iy)];
                assert!((w + 0.01 * h).abs() < 1e-12, "{w} at {h}");
            }
        }
    }

    #[test]
    fn a_field_that_does_not_cover_the_area_at_cruise_height_is_refused_naming_the_point() {
        let g = grid();
        // Ends at x = 14, 6 m short of the area's north edge.
        let short = linear([-30.0, -20.0, 0.0], [23, 21, 31]);
        let e = cell_wind_from_field(short, "cfd.vtk", &g, &Ramp, 5.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("wind field cfd.vtk does not cover the flight volume")
                && e.contains("x = 16.0"),
            "{e}"
        );
        // Too low: the top is below cruise height over the high end of the ramp.
        let low = linear([-30.0, -20.0, 0.0], [31, 21, 15]);
        let e = cell_wind_from_field(low, "cfd.vtk", &g, &Ramp, 5.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not cover") && e.contains("height"), "{e}");
    }
}
