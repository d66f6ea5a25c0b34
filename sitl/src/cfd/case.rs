//! The OpenFOAM case of a mission: what it contains ([`CaseSpec`]) and writing it
//! ([`write_case`]) from the templates under `sitl/cfd/templates`.

use super::ground::{ground_range_in, WindFrame};
use super::sample::SampleGrid;
use super::CfdError;
use crate::wind::profile::{friction_velocity, KARMAN};
use leeway::mission::Mission;
use leeway::terrain::HeightMap;
use std::io::Write;
use std::path::Path;

/// The templates, compiled in so the binary runs from anywhere: (path in the case, text).
const TEMPLATES: &[(&str, &str)] = &[
    (
        "system/controlDict",
        include_str!("../../cfd/templates/system/controlDict"),
    ),
    (
        "system/fvSchemes",
        include_str!("../../cfd/templates/system/fvSchemes"),
    ),
    (
        "system/fvSolution",
        include_str!("../../cfd/templates/system/fvSolution"),
    ),
    (
        "system/blockMeshDict",
        include_str!("../../cfd/templates/system/blockMeshDict"),
    ),
    (
        "system/sampleDict",
        include_str!("../../cfd/templates/system/sampleDict"),
    ),
    (
        "constant/transportProperties",
        include_str!("../../cfd/templates/constant/transportProperties"),
    ),
    (
        "constant/turbulenceProperties",
        include_str!("../../cfd/templates/constant/turbulenceProperties"),
    ),
    (
        "0/include/ABLConditions",
        include_str!("../../cfd/templates/0/include/ABLConditions"),
    ),
    ("0/U", include_str!("../../cfd/templates/0/U")),
    ("0/k", include_str!("../../cfd/templates/0/k")),
    ("0/epsilon", include_str!("../../cfd/templates/0/epsilon")),
    ("0/nut", include_str!("../../cfd/templates/0/nut")),
    ("0/p", include_str!("../../cfd/templates/0/p")),
];

/// How fine the case is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resolution {
    /// The bundled field: 4 m columns, 40 graded layers (first ≈ 0.8 m).
    Full,
    /// A tiny case for the smoke test: 25 m columns, 6 layers, 5 iterations.
    Smoke,
}

/// Everything the case needs, in the mission's frame (x north, y east, heights absolute).
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSpec {
    /// The mesh box's frame (along and across the mission's wind).
    pub frame: WindFrame,
    /// Mesh box `[a_lo, a_hi, c_lo, c_hi]` in [`WindFrame`] coordinates, m; the inlet is the
    /// face `a = a_lo`.
    pub domain: [f64; 4],
    /// Flat top of the mesh, absolute m.
    pub top: f64,
    /// Cells along the wind, across it, up.
    pub cells: [usize; 3],
    /// blockMesh expansion ratio along z (last cell height / first).
    pub z_grading: f64,
    /// Reference speed of the inflow at `z_ref` above ground, m/s (the mission's wind speed).
    pub u_ref: f64,
    /// Height above ground of `u_ref`, m.
    pub z_ref: f64,
    /// Aerodynamic roughness length, m.
    pub z0: f64,
    /// Lowest ground along the inlet (the `zGround` of the log-law inflow), absolute m.
    pub z_ground_inlet: f64,
    /// Kinematic viscosity of air, m²/s.
    pub nu: f64,
    /// Maximum simpleFoam iterations, and the initial residuals of p and of U, k, ε that end
    /// the run earlier (all must be reached).
    pub iterations: usize,
    pub p_residual: f64,
    pub uk_residual: f64,
    /// Non-orthogonal correctors (the steep hill skews the terrain-following cells).
    pub non_orth: usize,
    /// Where the velocity is sampled.
    pub sample: SampleGrid,
}

/// Margins of the mesh beyond the mission area, m: upstream, downstream, each side. The
/// upstream fetch lets the inflow settle on the terrain; the downstream one keeps the outlet
/// out of the wake of the hills near the area's edge.
pub const MARGINS: [f64; 3] = [80.0, 120.0, 60.0];

/// Height of the mesh top above the highest ground of the domain, m (several hill heights,
/// so the slip top does not squeeze the flow over the hills).
pub const TOP_ABOVE_GROUND: f64 = 150.0;

impl CaseSpec {
    /// The case of `mission`'s scenario: the inflow is the mission's wind speed at 10 m above
    /// ground over a roughness of 0.05 m (short grass, the analytic model's values, so the two
    /// can be compared); sampling covers the mission area every 2 m horizontally and every 1 m
    /// vertically from the lowest ground to 30 m above the highest.
    pub fn for_mission(mission: &Mission, resolution: Resolution) -> Result<CaseSpec, CfdError> {
        let towards_deg = mission.wind.towards_deg();
        if !towards_deg.is_finite() {
            return Err(CfdError::Direction { towards_deg });
        }
        // Snap the cardinal directions so their boxes have exact corners.
        let q = (towards_deg / 90.0).round() * 90.0;
        let frame = WindFrame {
            towards_deg: if (towards_deg - q).abs() < 1e-9 {
                q
            } else {
                towards_deg
            },
        };
        let u_ref = mission.wind.speed();
        if !(u_ref > 0.0 && u_ref.is_finite()) {
            return Err(CfdError::Speed(u_ref));
        }
        let terrain = &mission.terrain;
        let (gx, gy) = (&mission.grid.x, &mission.grid.y);
        // The box around the area's corners in the wind frame, plus the margins.
        let corners = [
            (gx.lo, gy.lo),
            (gx.lo, gy.hi),
            (gx.hi, gy.lo),
            (gx.hi, gy.hi),
        ]
        .map(|(x, y)| frame.from_mission(x, y));
        let [lo0, hi0, lo1, hi1] = bounds(&corners).map(|v| (v * 1e6).round() / 1e6);
        let domain = [
            lo0 - MARGINS[0],
            hi0 + MARGINS[1],
            lo1 - MARGINS[2],
            hi1 + MARGINS[2],
        ];
        let (column, layers, first, iterations) = match resolution {
            Resolution::Full => (4.0, 40, 0.8, 1500),
            Resolution::Smoke => (25.0, 6, 5.0, 5),
        };
        let (g_lo, g_hi) = ground_range_in(terrain, frame, domain, 2.0);
        let top = (g_hi + TOP_ABOVE_GROUND).ceil();
        let cells = [
            ((domain[1] - domain[0]) / column).ceil() as usize,
            ((domain[3] - domain[2]) / column).ceil() as usize,
            layers,
        ];
        let z_grading = expansion_ratio(top - g_lo, first, layers);
        let sample = SampleGrid::over_area(terrain, [gx.lo, gx.hi, gy.lo, gy.hi], 2.0, 1.0, 30.0);
        Ok(CaseSpec {
            frame,
            domain,
            top,
            cells,
            z_grading,
            u_ref,
            z_ref: 10.0,
            z0: 0.05,
            z_ground_inlet: lowest_along_inlet(terrain, frame, domain),
            nu: 1.5e-5,
            iterations,
            // The convergence criterion is p < 1e-3; U, k and ε to the same level (they fall
            // below it within a few dozen iterations of p on this case).
            p_residual: 1e-3,
            uk_residual: 1e-3,
            non_orth: 1,
            sample,
        })
    }

    /// The `@NAME@` substitutions of the templates.
    pub fn substitutions(&self) -> Vec<(&'static str, String)> {
        let u_star = friction_velocity(self.z0, self.z_ref, self.u_ref);
        // Richards & Hoxey: k = u*²/√Cμ, ε = u*³/(κ (z + z0)), at the reference height.
        let k = u_star * u_star / 0.09f64.sqrt();
        let eps = u_star.powi(3) / (KARMAN * (self.z_ref + self.z0));
        let mut subs = vec![
            ("END_TIME", self.iterations.to_string()),
            ("WRITE_INTERVAL", 50.min(self.iterations).to_string()),
            ("NON_ORTH", self.non_orth.to_string()),
            ("P_RESIDUAL", format!("{:e}", self.p_residual)),
            ("UK_RESIDUAL", format!("{:e}", self.uk_residual)),
            ("NX", self.cells[1].to_string()),
            ("NY", self.cells[0].to_string()),
            ("NZ", self.cells[2].to_string()),
            ("Z_GRADING", fmt(self.z_grading)),
            ("NU", format!("{:e}", self.nu)),
            ("UREF", fmt(self.u_ref)),
            ("ZREF", fmt(self.z_ref)),
            ("FLOW_X", fmt(snap_zero(self.frame.flow_enu()[0]))),
            ("FLOW_Y", fmt(snap_zero(self.frame.flow_enu()[1]))),
            ("Z0", fmt(self.z0)),
            ("Z_GROUND", fmt(self.z_ground_inlet)),
            (
                "U_INIT_X",
                fmt(snap_zero(self.u_ref * self.frame.flow_enu()[0])),
            ),
            (
                "U_INIT_Y",
                fmt(snap_zero(self.u_ref * self.frame.flow_enu()[1])),
            ),
            ("K_INIT", format!("{k:e}")),
            ("EPS_INIT", format!("{eps:e}")),
        ];
        // The box's corners in ENU, bottom (z 0) then top (z 1), counter-clockwise seen from
        // above starting upstream-left: (c_lo, a_lo), (c_hi, a_lo), (c_hi, a_hi), (c_lo, a_hi).
        let d = self.domain;
        let names = [
            ("V0", d[0], d[2]),
            ("V1", d[0], d[3]),
            ("V2", d[1], d[3]),
            ("V3", d[1], d[2]),
        ];
        for (name, a, c) in names {
            let [n, e] = self.frame.to_mission(a, c);
            subs.push((name, format!("{} {}", fmt(snap_zero(e)), fmt(snap_zero(n)))));
        }
        subs
    }
}

/// `[lo, hi]` of the first coordinate, then of the second, over `points`.
pub fn bounds(points: &[[f64; 2]]) -> [f64; 4] {
    let lo = |k: usize| points.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| {
        points
            .iter()
            .map(|p| p[k])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    [lo(0), hi(0), lo(1), hi(1)]
}

/// Round-off of the rotation to zero (so a north box has exact corners).
fn snap_zero(v: f64) -> f64 {
    let r = (v * 1e6).round() / 1e6;
    if r == 0.0 {
        0.0
    } else if (v - r).abs() < 1e-9 {
        r
    } else {
        v
    }
}

/// Numbers for OpenFOAM: shortest round-trip decimal.
fn fmt(v: f64) -> String {
    format!("{v}")
}

/// Lowest ground along the inlet (the upstream face `a = domain[0]`): OpenFOAM 1912's log-law
/// inflow takes one `zGround` per patch and needs every face above it (it takes the log of
/// the height above it). Exact for a level inlet (the paper's, across a slope along the
/// wind); over an inlet that rises across the wind the profile starts a little low where the
/// ground is higher.
fn lowest_along_inlet(terrain: &dyn HeightMap, frame: WindFrame, domain: [f64; 4]) -> f64 {
    let n = 400;
    (0..=n)
        .map(|j| {
            let c = domain[2] + (domain[3] - domain[2]) * j as f64 / n as f64;
            let [x, y] = frame.to_mission(domain[0], c);
            terrain.height(x, y)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The blockMesh expansion ratio (last / first cell) of `n` geometric layers whose first one
/// is `first` thick in a column of `height`.
pub fn expansion_ratio(height: f64, first: f64, n: usize) -> f64 {
    if n < 2 || first * n as f64 >= height {
        return 1.0;
    }
    let total = |r: f64| (r.powi(n as i32) - 1.0) / (r - 1.0) * first;
    let (mut lo, mut hi) = (1.0 + 1e-12, 2.0);
    while total(hi) < height {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if total(mid) < height {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let r = 0.5 * (lo + hi);
    r.powi(n as i32 - 1)
}

/// Replace every `@NAME@` of `template`; an unknown or unreplaced name is a bug in the
/// templates, reported with its name.
pub fn render(template: &str, subs: &[(&str, String)]) -> Result<String, String> {
    let mut out = template.to_string();
    for (k, v) in subs {
        out = out.replace(&format!("@{k}@"), v);
    }
    if let Some(start) = out.find('@') {
        let rest = &out[start + 1..];
        let name = rest.split('@').next().unwrap_or(rest);
        return Err(format!("template placeholder `@{name}@` has no value"));
    }
    Ok(out)
}

/// Write `bytes` to `path` atomically (a temporary file in the same directory, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CfdError> {
    let err = |source| CfdError::Write {
        path: path.display().to_string(),
        source,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(err)?;
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(err)?;
    tmp.write_all(bytes).map_err(err)?;
    tmp.persist(path).map_err(|e| err(e.error))?;
    Ok(())
}

/// Write the case's dictionaries under `dir` (created if needed); the sampling points go
/// inline into `system/sampleDict` (OpenFOAM 1912 does not expand `#include` inside the list
/// of sets).
/// Returns the files written, relative to `dir`.
pub fn write_case(
    dir: &Path,
    spec: &CaseSpec,
    terrain: &dyn HeightMap,
) -> Result<Vec<String>, CfdError> {
    let mut subs = spec.substitutions();
    subs.push((
        "SAMPLE_POINTS",
        super::sample::format_points(&spec.sample.points(terrain)),
    ));
    let mut written = Vec::new();
    for (rel, template) in TEMPLATES {
        let text = render(template, &subs).map_err(|message| CfdError::Parse {
            path: format!("sitl/cfd/templates/{rel}"),
            line: 0,
            message,
        })?;
        write_atomic(&dir.join(rel), text.as_bytes())?;
        written.push(rel.to_string());
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expansion_ratio_fills_the_column() {
        let e = expansion_ratio(200.0, 0.8, 40);
        let r = e.powf(1.0 / 39.0);
        let total = 0.8 * (r.powi(40) - 1.0) / (r - 1.0);
        assert!((total - 200.0).abs() < 1e-6, "{total}");
        assert!(e > 10.0 && e < 100.0, "{e}");
        assert_eq!(expansion_ratio(10.0, 5.0, 4), 1.0);
    }

    #[test]
    fn render_replaces_and_names_a_missing_placeholder() {
        let subs = vec![("A", "1".to_string())];
        assert_eq!(render("x @A@ y @A@", &subs).unwrap(), "x 1 y 1");
        let e = render("x @A@ @B@", &subs).unwrap_err();
        assert!(e.contains("@B@"), "{e}");
    }
}
