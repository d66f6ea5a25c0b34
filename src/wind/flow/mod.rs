//! The flow wind (`flow:SPEED[:TOWARDS_DEG]`): a mass-consistent wind over the terrain, the
//! diagnostic method of WindNinja (Forthofer et al., US Forest Service): an initial wind, the
//! free stream on a log profile above the local ground ([`initial`]), adjusted to the
//! smallest weighted change that makes it divergence free over the terrain ([`solve`]) on a
//! terrain-following mesh ([`mesh`]). u, v and w are sampled at cruise height above the
//! ground for every planning cell ([`designate_flow`]).
//!
//! What it knows and what it does not (docs/flow-wind.md): the speed-up over crests, the
//! flow following the ground up the windward and down the lee slopes (the sinking air the
//! climb check reads); not the lee's recirculation (no momentum: the method's known
//! weakness), nor thermals.

pub mod faces;
pub mod initial;
pub mod mesh;
mod settings;
pub mod solve;

use super::CellWind;
use crate::grid::Grid;
use crate::terrain::HeightMap;
use faces::Faces;
use mesh::{Mesh, MeshSpec};
pub use settings::{
    FlowError, FlowSettings, ProfileDatum, DEFAULT_ROUGHNESS_M, MAX_ITERATIONS, MEMORY_LIMIT_BYTES,
    STABILITY_ALPHA, TOLERANCE,
};

/// `f64` values the solve holds per mesh cell at its peak, besides the padded vectors:
/// initial-then-adjusted fluxes and conductances (3 faces each), the right-hand side, the
/// column preconditioner's three factors and the cell-centre velocity.
const VALUES_PER_CELL: usize = 2 * Faces::PER_CELL + 1 + 3 + 3;

/// The conjugate-gradient vectors (λ, r, z, p, Aλ), each over the cells and a ring of ghosts.
const PADDED_VECTORS: usize = 5;

/// The memory (bytes) a flow solve on an `nx × ny × nz` mesh needs at its peak: the estimate
/// the limit [`MEMORY_LIMIT_BYTES`] is checked against, a pure function of the mesh's shape.
pub fn mesh_bytes(nx: usize, ny: usize, nz: usize) -> usize {
    let cells = nx.saturating_mul(ny).saturating_mul(nz);
    let padded = (nx.saturating_add(2))
        .saturating_mul(ny.saturating_add(2))
        .saturating_mul(nz.saturating_add(2));
    let columns = nx.saturating_mul(ny);
    cells
        .saturating_mul(VALUES_PER_CELL * 8)
        .saturating_add(padded.saturating_mul(PADDED_VECTORS * 8))
        .saturating_add(columns.saturating_mul(8))
}

/// A solved flow: the mesh, the wind at every cell centre and how the solve went.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowField {
    pub mesh: Mesh,
    /// `[u, v, w]` (m/s, north, east, up) at each cell centre, layout `Mesh::cell`.
    pub velocity: Vec<[f64; 3]>,
    /// The adjusted fluxes through every face (m³/s).
    pub fluxes: Faces,
    /// Conjugate-gradient iterations taken.
    pub iterations: usize,
    /// `‖D Q0 - A λ‖₂ / ‖D Q0‖₂` at the end.
    pub relative_residual: f64,
}

impl FlowField {
    /// The wind `[u, v, w]` at `(x, y)` and `agl` metres above the ground: bilinear between
    /// the four nearest columns (the edge columns held outside the mesh), linear in height
    /// between their cell centres (to 0 at the ground below the first, held above the last).
    pub fn at(&self, x: f64, y: f64, agl: f64) -> [f64; 3] {
        let s = &self.mesh.spec;
        let locate = |v: f64, v0: f64, n: usize| -> (usize, f64) {
            let u = ((v - v0) / s.h).clamp(0.0, (n - 1) as f64);
            let u = if u.is_nan() { 0.0 } else { u };
            let i = (u.floor() as usize).min(n.saturating_sub(2));
            (i, (u - i as f64).min(1.0))
        };
        let (i, fx) = locate(x, s.x0, s.nx);
        let (j, fy) = locate(y, s.y0, s.ny);
        let mut out = [0.0; 3];
        for (di, wx) in [(0, 1.0 - fx), (1, fx)] {
            for (dj, wy) in [(0, 1.0 - fy), (1, fy)] {
                let w = wx * wy;
                if w == 0.0 {
                    continue;
                }
                let (ii, jj) = ((i + di).min(s.nx - 1), (j + dj).min(s.ny - 1));
                let v = self.column_at(self.mesh.col(ii, jj), agl);
                for a in 0..3 {
                    out[a] += w * v[a];
                }
            }
        }
        out
    }

    /// The wind at `agl` in column `c` (linear between cell centres).
    fn column_at(&self, c: usize, agl: f64) -> [f64; 3] {
        let nz = self.mesh.nz();
        let v = |k: usize| self.velocity[c * nz + k];
        let lerp = |a: [f64; 3], b: [f64; 3], t: f64| {
            [
                a[0] + (b[0] - a[0]) * t,
                a[1] + (b[1] - a[1]) * t,
                a[2] + (b[2] - a[2]) * t,
            ]
        };
        let first = self.mesh.centre_agl(c, 0);
        if agl <= first {
            return lerp([0.0; 3], v(0), (agl / first).max(0.0));
        }
        for k in 1..nz {
            let hi = self.mesh.centre_agl(c, k);
            if agl <= hi {
                let lo = self.mesh.centre_agl(c, k - 1);
                return lerp(v(k - 1), v(k), (agl - lo) / (hi - lo));
            }
        }
        v(nz - 1)
    }
}

/// Checks the settings: a finite roughness > 0 below both heights.
fn check(settings: &FlowSettings) -> Result<(), FlowError> {
    let bad = |name, expected, found| {
        Err(FlowError::Setting {
            name,
            expected,
            found,
        })
    };
    let z0 = settings.roughness_m;
    if !(z0.is_finite() && z0 > 0.0) {
        return bad("wind.roughness_m", "finite and > 0 (metres)", z0);
    }
    if !(settings.reference_agl.is_finite() && settings.reference_agl > z0) {
        return bad(
            "wind.reference_agl",
            "finite and above wind.roughness_m (metres)",
            settings.reference_agl,
        );
    }
    if !(settings.cruise_agl.is_finite() && settings.cruise_agl > 0.0) {
        return bad(
            "vehicle.cruise_agl",
            "finite and > 0 (metres)",
            settings.cruise_agl,
        );
    }
    Ok(())
}

/// Solves the flow of the free stream `free` (m/s north, east, at the reference height) over
/// `terrain` on the mesh `spec`. Refuses a mesh beyond [`MEMORY_LIMIT_BYTES`] before
/// allocating it; a solve that does not reach [`TOLERANCE`] in [`MAX_ITERATIONS`] is an
/// error that says its residual and iterations.
pub fn solve_flow(
    spec: MeshSpec,
    terrain: &dyn HeightMap,
    free: [f64; 2],
    settings: &FlowSettings,
) -> Result<FlowField, FlowError> {
    solve_flow_with(spec, terrain, free, settings, MAX_ITERATIONS)
}

/// [`solve_flow`] with another iteration cap (tests of the not-converged error).
pub fn solve_flow_with(
    spec: MeshSpec,
    terrain: &dyn HeightMap,
    free: [f64; 2],
    settings: &FlowSettings,
    max_iterations: usize,
) -> Result<FlowField, FlowError> {
    check(settings)?;
    let nz = mesh::LAYERS;
    let bytes = mesh_bytes(spec.nx, spec.ny, nz);
    if bytes > MEMORY_LIMIT_BYTES {
        return Err(FlowError::TooLarge {
            nx: spec.nx,
            ny: spec.ny,
            nz,
            h: spec.h,
            bytes,
        });
    }
    let mesh = Mesh::new(spec, terrain)?;
    let profile = initial::Profile {
        z0: settings.roughness_m,
        z_ref: settings.reference_agl,
        lift: initial::profile_lift(&mesh, free, settings.profile_datum),
    };
    let q0 = initial::initial_fluxes(&mesh, free, &profile);
    let g = solve::conductances(&mesh, STABILITY_ALPHA);
    let b = q0.divergence();
    let (lambda, report) = solve::pcg(&g, &b, TOLERANCE, max_iterations);
    if !report.converged {
        return Err(FlowError::NotConverged {
            iterations: report.iterations,
            residual: report.relative_residual,
        });
    }
    let fluxes = solve::corrected(q0, &g, &lambda);
    let velocity = velocities(&mesh, &fluxes);
    Ok(FlowField {
        mesh,
        velocity,
        fluxes,
        iterations: report.iterations,
        relative_residual: report.relative_residual,
    })
}

/// The wind at every cell centre from the face fluxes: `u`, `v` the mean of the two side
/// faces' flux over area; `w` the mean over the cell's two interfaces of the flux through
/// the σ surface over `h²` plus the horizontal wind along its slope (`w = ω + u·∇z_k`, the
/// terrain-following part), 0 at the ground.
pub fn velocities(mesh: &Mesh, q: &Faces) -> Vec<[f64; 3]> {
    let (nx, ny, nz) = (mesh.nx(), mesh.ny(), mesh.nz());
    let h = mesh.spec.h;
    let mut out = vec![[0.0; 3]; nx * ny * nz];
    let side_dz = |a: Option<usize>, b: Option<usize>, k: usize| match (a, b) {
        (Some(a), Some(b)) => 0.5 * (mesh.dz(a, k) + mesh.dz(b, k)),
        (Some(c), None) | (None, Some(c)) => mesh.dz(c, k),
        (None, None) => f64::NAN,
    };
    for i in 0..nx {
        for j in 0..ny {
            let c = mesh.col(i, j);
            let west = (i > 0).then(|| mesh.col(i - 1, j));
            let east = (i + 1 < nx).then(|| mesh.col(i + 1, j));
            let south = (j > 0).then(|| mesh.col(i, j - 1));
            let north = (j + 1 < ny).then(|| mesh.col(i, j + 1));
            for k in 0..nz {
                let uw = q.x[q.xi(i, j, k)] / (h * side_dz(west, Some(c), k));
                let ue = q.x[q.xi(i + 1, j, k)] / (h * side_dz(Some(c), east, k));
                let vs = q.y[q.yi(i, j, k)] / (h * side_dz(south, Some(c), k));
                let vn = q.y[q.yi(i, j + 1, k)] / (h * side_dz(Some(c), north, k));
                out[c * nz + k] = [0.5 * (uw + ue), 0.5 * (vs + vn), 0.0];
            }
            // w at the interfaces, then the cell centres.
            let slope = mesh.ground_slope(i, j);
            let mut below = 0.0; // w at the ground
            for k in 0..nz {
                // Interface k + 1 (the top one, k + 1 = nz, is flat: no tilt).
                let omega = q.z[q.zi(i, j, k + 1)] / (h * h);
                let tilt = 1.0 - mesh.sigma[k + 1];
                let lower = out[c * nz + k];
                let upper = if k + 1 < nz {
                    out[c * nz + k + 1]
                } else {
                    lower
                };
                let u = 0.5 * (lower[0] + upper[0]);
                let v = 0.5 * (lower[1] + upper[1]);
                let above = omega + tilt * (u * slope[0] + v * slope[1]);
                out[c * nz + k][2] = 0.5 * (below + above);
                below = above;
            }
        }
    }
    out
}

/// The flow wind of free stream `speed` towards `towards_deg` over a planning grid: the mesh
/// of [`MeshSpec::for_area`], solved, sampled at `settings.cruise_agl` above the ground at
/// every planning cell centre (horizontal part in the cell's `[fx, fy]`, vertical in its `w`).
pub fn designate_flow(
    speed: f64,
    towards_deg: f64,
    grid: &Grid,
    terrain: &dyn HeightMap,
    settings: &FlowSettings,
) -> Result<CellWind, FlowError> {
    check(settings)?;
    let d = super::unit_towards(towards_deg);
    let free = [speed * d[0], speed * d[1]];
    let spec = MeshSpec::for_area(grid, terrain, settings.cruise_agl);
    let field = solve_flow(spec, terrain, free, settings)?;
    let mut f = Vec::with_capacity(grid.xy_len());
    let mut w = Vec::with_capacity(grid.xy_len());
    for ix in 0..grid.x.n {
        for iy in 0..grid.y.n {
            let v = field.at(grid.x.centre(ix), grid.y.centre(iy), settings.cruise_agl);
            f.push([v[0], v[1]]);
            w.push(v[2]);
        }
    }
    Ok(CellWind::with_vertical(grid, f, w).expect("one value per planning cell"))
}

#[cfg(test)]
mod tests;
