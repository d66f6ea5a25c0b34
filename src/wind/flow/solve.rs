//! The mass-consistent adjustment on the mesh, in its discrete form.
//!
//! Unknowns are the fluxes `Q_f` through the faces. The adjusted wind is the one closest to
//! the initial fluxes `Q0` in the weighted sense `Σ_f c_f (Q_f - Q0_f)²` (the discrete form
//! of `∫ α_h²|u_h - u0_h|² + α_v²(w - w0)²`, with `c_f = α_f² / g_f`) subject to zero net
//! outflow from every cell (`D Q = 0`, `D` the divergence). The Lagrange conditions give
//!
//! - the correction along the gradient of a multiplier λ: `Q_f = Q0_f + g_f (λ_b - λ_a)` for
//!   the face from cell `a` to cell `b` (air moves towards higher λ), and
//! - the Poisson-type equation `A λ = D Q0` with `(A λ)_a = Σ_f g_f (λ_a - λ_nb)`,
//!
//! where the face's conductance is `g_f = area / distance` between the two cell centres
//! (horizontal faces) and `α² area / distance` for the layer interfaces, `α = α_h / α_v`. On
//! the open boundaries (the four sides and the top) the neighbour's λ is 0 at the face,
//! half a cell away; the ground is impermeable (its flux stays 0 and it has no conductance).
//! `A` is symmetric positive definite, and is applied without storing it.
//!
//! The solver is conjugate gradients preconditioned by exact solves of each column's
//! vertical couplings (a tridiagonal system per column, Thomas' algorithm): the thin layers
//! near the ground couple a cell to the ones above and below it hundreds of times more
//! strongly than to its horizontal neighbours, which plain diagonal (Jacobi) scaling leaves
//! to the iteration. It stops when `‖D Q0 - A λ‖₂ ≤ tolerance · ‖D Q0‖₂`.

use super::faces::Faces;
use super::mesh::Mesh;

/// The conductances `g_f` of every face (module doc).
pub fn conductances(mesh: &Mesh, alpha: f64) -> Faces {
    let (nx, ny, nz) = (mesh.nx(), mesh.ny(), mesh.nz());
    let h = mesh.spec.h;
    let mut g = Faces::zeros(nx, ny, nz);
    // A side face between two columns: area h Δz (mean thickness), distance h, so g = Δz;
    // on the boundary the face is half a cell from the one column's centre: g = 2 Δz.
    for i in 0..=nx {
        for j in 0..ny {
            for k in 0..nz {
                *g.x_mut(i, j, k) = match (i > 0, i < nx) {
                    (true, true) => {
                        0.5 * (mesh.dz(mesh.col(i - 1, j), k) + mesh.dz(mesh.col(i, j), k))
                    }
                    (false, _) => 2.0 * mesh.dz(mesh.col(i, j), k),
                    (true, false) => 2.0 * mesh.dz(mesh.col(i - 1, j), k),
                };
            }
        }
    }
    for i in 0..nx {
        for j in 0..=ny {
            for k in 0..nz {
                *g.y_mut(i, j, k) = match (j > 0, j < ny) {
                    (true, true) => {
                        0.5 * (mesh.dz(mesh.col(i, j - 1), k) + mesh.dz(mesh.col(i, j), k))
                    }
                    (false, _) => 2.0 * mesh.dz(mesh.col(i, j), k),
                    (true, false) => 2.0 * mesh.dz(mesh.col(i, j - 1), k),
                };
            }
        }
    }
    let a2 = alpha * alpha;
    for i in 0..nx {
        for j in 0..ny {
            let c = mesh.col(i, j);
            for k in 1..=nz {
                let d = if k < nz {
                    0.5 * (mesh.dz(c, k - 1) + mesh.dz(c, k))
                } else {
                    0.5 * mesh.dz(c, nz - 1)
                };
                *g.z_mut(i, j, k) = a2 * h * h / d;
            }
        }
    }
    g
}

/// The layout of the solver's vectors: the mesh's cells with a ring of ghost cells (λ = 0:
/// the open boundaries, and a ground ghost that no conductance reaches), so that applying
/// `A` needs no branch per neighbour. Cell `(i, j, k)` is at
/// `(i + 1) sx + (j + 1) sy + k + 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Padded {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
}

impl Padded {
    /// Stride between neighbouring columns along y.
    #[inline]
    pub fn sy(&self) -> usize {
        self.nz + 2
    }
    /// Stride between neighbouring columns along x.
    #[inline]
    pub fn sx(&self) -> usize {
        (self.ny + 2) * (self.nz + 2)
    }
    /// Length of a padded vector.
    pub fn len(&self) -> usize {
        (self.nx + 2) * self.sx()
    }
    /// Whether the mesh has no cell (never for a built mesh).
    pub fn is_empty(&self) -> bool {
        self.nx == 0 || self.ny == 0 || self.nz == 0
    }
    /// Index of the bottom cell of column `(i, j)`.
    #[inline]
    pub fn column(&self, i: usize, j: usize) -> usize {
        (i + 1) * self.sx() + (j + 1) * self.sy() + 1
    }
    /// A cell-layout vector (`(i ny + j) nz + k`) written into a padded one.
    pub fn pad(&self, v: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.len()];
        for i in 0..self.nx {
            for j in 0..self.ny {
                let (a, b) = (self.column(i, j), (i * self.ny + j) * self.nz);
                out[a..a + self.nz].copy_from_slice(&v[b..b + self.nz]);
            }
        }
        out
    }
    /// The cells of a padded vector, in cell layout.
    pub fn unpad(&self, v: &[f64]) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.nx * self.ny * self.nz);
        for i in 0..self.nx {
            for j in 0..self.ny {
                let a = self.column(i, j);
                out.extend_from_slice(&v[a..a + self.nz]);
            }
        }
        out
    }
}

/// The operator `A` of the module doc, applied on padded vectors: `out = A λ` (the ghosts
/// of `lambda` must be 0; those of `out` are left alone).
pub fn apply(g: &Faces, pad: Padded, lambda: &[f64], out: &mut [f64]) {
    let (nx, ny, nz) = (g.nx, g.ny, g.nz);
    let (sx, sy) = (pad.sx(), pad.sy());
    for i in 0..nx {
        for j in 0..ny {
            let n = pad.column(i, j);
            let (fx, fy, fz) = (g.xi(i, j, 0), g.yi(i, j, 0), g.zi(i, j, 0));
            let gw = &g.x[fx..fx + nz];
            let ge = &g.x[fx + ny * nz..fx + ny * nz + nz];
            let gs = &g.y[fy..fy + nz];
            let gn = &g.y[fy + nz..fy + 2 * nz];
            let gz = &g.z[fz..fz + nz + 1];
            let lw = &lambda[n - sx..n - sx + nz];
            let le = &lambda[n + sx..n + sx + nz];
            let ls = &lambda[n - sy..n - sy + nz];
            let ln = &lambda[n + sy..n + sy + nz];
            let lc = &lambda[n - 1..n + nz + 1];
            let o = &mut out[n..n + nz];
            for k in 0..nz {
                let l = lc[k + 1];
                o[k] = gw[k] * (l - lw[k])
                    + ge[k] * (l - le[k])
                    + gs[k] * (l - ls[k])
                    + gn[k] * (l - ln[k])
                    + gz[k] * (l - lc[k])
                    + gz[k + 1] * (l - lc[k + 2]);
            }
        }
    }
}

/// Thomas' factors of each column's tridiagonal block of `A` (the diagonal and the vertical
/// couplings): the preconditioner of the module doc.
pub struct ColumnPreconditioner {
    pad: Padded,
    /// Per cell (cell layout): `1 / (d_k - l_k c'_{k-1})`, the eliminated pivot's inverse.
    inv_pivot: Vec<f64>,
    /// Per cell: the eliminated super-diagonal `c'_k`.
    upper: Vec<f64>,
    /// Per cell: the sub-diagonal `-g_z(k)` (coupling to the layer below).
    lower: Vec<f64>,
}

impl ColumnPreconditioner {
    pub fn new(g: &Faces) -> Self {
        let (nx, ny, nz) = (g.nx, g.ny, g.nz);
        let n = nx * ny * nz;
        let (mut inv_pivot, mut upper, mut lower) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..nx {
            for j in 0..ny {
                let c = (i * ny + j) * nz;
                let (gw, ge) = (g.xi(i, j, 0), g.xi(i + 1, j, 0));
                let (gs, gn) = (g.yi(i, j, 0), g.yi(i, j + 1, 0));
                let gz = g.zi(i, j, 0);
                let mut prev_upper = 0.0;
                for k in 0..nz {
                    let diag = g.x[gw + k]
                        + g.x[ge + k]
                        + g.y[gs + k]
                        + g.y[gn + k]
                        + g.z[gz + k]
                        + g.z[gz + k + 1];
                    let l = if k > 0 { -g.z[gz + k] } else { 0.0 };
                    let u = if k + 1 < nz { -g.z[gz + k + 1] } else { 0.0 };
                    let pivot = diag - l * prev_upper;
                    inv_pivot[c + k] = 1.0 / pivot;
                    upper[c + k] = u / pivot;
                    lower[c + k] = l;
                    prev_upper = upper[c + k];
                }
            }
        }
        ColumnPreconditioner {
            pad: Padded { nx, ny, nz },
            inv_pivot,
            upper,
            lower,
        }
    }

    /// `z = M⁻¹ r` on padded vectors, column by column (ghosts untouched).
    pub fn solve(&self, r: &[f64], z: &mut [f64]) {
        let Padded { nx, ny, nz } = self.pad;
        for i in 0..nx {
            for j in 0..ny {
                let n = self.pad.column(i, j);
                let c = (i * ny + j) * nz;
                let (r, z) = (&r[n..n + nz], &mut z[n..n + nz]);
                let (p, u, l) = (
                    &self.inv_pivot[c..c + nz],
                    &self.upper[c..c + nz],
                    &self.lower[c..c + nz],
                );
                let mut prev = 0.0;
                for k in 0..nz {
                    prev = (r[k] - l[k] * prev) * p[k];
                    z[k] = prev;
                }
                for k in (0..nz - 1).rev() {
                    z[k] -= u[k] * z[k + 1];
                }
            }
        }
    }
}

/// How a conjugate-gradient solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgReport {
    pub iterations: usize,
    /// `‖b - A λ‖₂ / ‖b‖₂` at the end (0 when `b = 0`).
    pub relative_residual: f64,
    pub converged: bool,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Preconditioned conjugate gradients for `A λ = b` (cell layout) from `λ = 0`, stopping at
/// `‖r‖ ≤ tolerance ‖b‖` or after `max_iterations`; λ in cell layout.
pub fn pcg(g: &Faces, b: &[f64], tolerance: f64, max_iterations: usize) -> (Vec<f64>, CgReport) {
    let pad = Padded {
        nx: g.nx,
        ny: g.ny,
        nz: g.nz,
    };
    let b_norm = dot(b, b).sqrt();
    if b_norm == 0.0 {
        let report = CgReport {
            iterations: 0,
            relative_residual: 0.0,
            converged: true,
        };
        return (vec![0.0; b.len()], report);
    }
    let n = pad.len();
    let m = ColumnPreconditioner::new(g);
    let mut lambda = vec![0.0; n];
    let mut r = pad.pad(b);
    let mut z = vec![0.0; n];
    m.solve(&r, &mut z);
    let mut p = z.clone();
    let mut ap = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut rel = 1.0;
    for it in 1..=max_iterations {
        apply(g, pad, &p, &mut ap);
        let step = rz / dot(&p, &ap);
        for ((l, r), (p, ap)) in lambda.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(&ap)) {
            *l += step * p;
            *r -= step * ap;
        }
        rel = dot(&r, &r).sqrt() / b_norm;
        if rel <= tolerance {
            let report = CgReport {
                iterations: it,
                relative_residual: rel,
                converged: true,
            };
            return (pad.unpad(&lambda), report);
        }
        m.solve(&r, &mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for (p, z) in p.iter_mut().zip(&z) {
            *p = z + beta * *p;
        }
    }
    let report = CgReport {
        iterations: max_iterations,
        relative_residual: rel,
        converged: false,
    };
    (pad.unpad(&lambda), report)
}

/// The adjusted fluxes `Q = Q0 + g (λ_b - λ_a)` on every face, λ = 0 outside.
pub fn corrected(q0: Faces, g: &Faces, lambda: &[f64]) -> Faces {
    let (nx, ny, nz) = (q0.nx, q0.ny, q0.nz);
    let at = |i: usize, j: usize, k: usize| lambda[(i * ny + j) * nz + k];
    let mut q = q0;
    for i in 0..=nx {
        for j in 0..ny {
            for k in 0..nz {
                let a = if i > 0 { at(i - 1, j, k) } else { 0.0 };
                let b = if i < nx { at(i, j, k) } else { 0.0 };
                let n = q.xi(i, j, k);
                q.x[n] += g.x[n] * (b - a);
            }
        }
    }
    for i in 0..nx {
        for j in 0..=ny {
            for k in 0..nz {
                let a = if j > 0 { at(i, j - 1, k) } else { 0.0 };
                let b = if j < ny { at(i, j, k) } else { 0.0 };
                let n = q.yi(i, j, k);
                q.y[n] += g.y[n] * (b - a);
            }
        }
    }
    for i in 0..nx {
        for j in 0..ny {
            for k in 1..=nz {
                let a = at(i, j, k - 1);
                let b = if k < nz { at(i, j, k) } else { 0.0 };
                let n = q.zi(i, j, k);
                q.z[n] += g.z[n] * (b - a);
            }
        }
    }
    q
}
