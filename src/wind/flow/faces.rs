//! Per-face values of the mesh (fluxes, conductances): one array per face orientation.
//!
//! - x faces: `(nx + 1) · ny · nz`, face `i` the lower-x side of column `i` (face `nx` the
//!   upper-x side of the last column);
//! - y faces: `nx · (ny + 1) · nz`, likewise along y;
//! - z faces (layer interfaces): `nx · ny · (nz + 1)`, interface `k` the bottom of layer `k`
//!   (0 the ground, `nz` the top).

/// Values on every face of an `nx · ny · nz` mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Faces {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

impl Faces {
    /// All zero.
    pub fn zeros(nx: usize, ny: usize, nz: usize) -> Faces {
        Faces {
            nx,
            ny,
            nz,
            x: vec![0.0; (nx + 1) * ny * nz],
            y: vec![0.0; nx * (ny + 1) * nz],
            z: vec![0.0; nx * ny * (nz + 1)],
        }
    }

    /// Values per cell of the three face arrays together, for the memory estimate.
    pub const PER_CELL: usize = 3;

    #[inline]
    pub fn xi(&self, i: usize, j: usize, k: usize) -> usize {
        (i * self.ny + j) * self.nz + k
    }
    #[inline]
    pub fn yi(&self, i: usize, j: usize, k: usize) -> usize {
        (i * (self.ny + 1) + j) * self.nz + k
    }
    #[inline]
    pub fn zi(&self, i: usize, j: usize, k: usize) -> usize {
        (i * self.ny + j) * (self.nz + 1) + k
    }
    pub fn x_mut(&mut self, i: usize, j: usize, k: usize) -> &mut f64 {
        let n = self.xi(i, j, k);
        &mut self.x[n]
    }
    pub fn y_mut(&mut self, i: usize, j: usize, k: usize) -> &mut f64 {
        let n = self.yi(i, j, k);
        &mut self.y[n]
    }
    pub fn z_mut(&mut self, i: usize, j: usize, k: usize) -> &mut f64 {
        let n = self.zi(i, j, k);
        &mut self.z[n]
    }

    /// The net outflow of every cell (`Σ` flux out through its six faces), cell layout
    /// `(i · ny + j) · nz + k`: the discrete divergence times the cell volume.
    pub fn divergence(&self) -> Vec<f64> {
        let (nx, ny, nz) = (self.nx, self.ny, self.nz);
        let mut d = vec![0.0; nx * ny * nz];
        for i in 0..nx {
            for j in 0..ny {
                for k in 0..nz {
                    d[(i * ny + j) * nz + k] = self.x[self.xi(i + 1, j, k)]
                        - self.x[self.xi(i, j, k)]
                        + self.y[self.yi(i, j + 1, k)]
                        - self.y[self.yi(i, j, k)]
                        + self.z[self.zi(i, j, k + 1)]
                        - self.z[self.zi(i, j, k)];
                }
            }
        }
        d
    }
}
