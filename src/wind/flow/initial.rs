//! The initial wind of the adjustment: the free stream on a logarithmic profile above the
//! ground (the local ground, or the inflow's: [`super::ProfileDatum`]), horizontal
//! everywhere, written as the fluxes through the mesh's faces.

use super::faces::Faces;
use super::mesh::Mesh;
use super::settings::ProfileDatum;

/// The initial profile: roughness, reference height and, per column, how far above the
/// profile's datum the local ground lies (0 everywhere for the local datum).
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Roughness length `z0`, metres.
    pub z0: f64,
    /// Height above the datum of the free stream's speed, metres.
    pub z_ref: f64,
    /// Per column (`Mesh::col`), the local ground's height above the datum, metres, ≥ 0.
    pub lift: Vec<f64>,
}

impl Profile {
    /// The profile's shape at `agl` above the ground of column `c`.
    fn at(&self, c: usize, agl: f64) -> f64 {
        log_profile(agl + self.lift[c], self.z0, self.z_ref)
    }
}

/// Per column, the local ground's height above the datum of `datum` for the free stream
/// `free`: 0 for [`ProfileDatum::Local`]; for [`ProfileDatum::Inflow`] the ground less the
/// lowest ground of the columns on the edges the free stream enters through (the south edge
/// for a wind towards north, and so on; both edges of an oblique wind), clamped at 0 so no
/// column starts slower than over its own ground.
pub fn profile_lift(mesh: &Mesh, free: [f64; 2], datum: ProfileDatum) -> Vec<f64> {
    let (nx, ny) = (mesh.nx(), mesh.ny());
    let speed = free[0].hypot(free[1]);
    if datum == ProfileDatum::Local || speed == 0.0 {
        return vec![0.0; nx * ny];
    }
    // A component under a millionth of the speed does not make an edge an inlet.
    let enters = |v: f64| v.abs() > 1e-6 * speed;
    let mut lowest = f64::INFINITY;
    let mut take = |i: usize, j: usize| lowest = lowest.min(mesh.ground[mesh.col(i, j)]);
    if enters(free[0]) {
        let i = if free[0] > 0.0 { 0 } else { nx - 1 };
        (0..ny).for_each(|j| take(i, j));
    }
    if enters(free[1]) {
        let j = if free[1] > 0.0 { 0 } else { ny - 1 };
        (0..nx).for_each(|i| take(i, j));
    }
    mesh.ground.iter().map(|g| (g - lowest).max(0.0)).collect()
}

/// The neutral log law's shape `ln(agl / z0) / ln(z_ref / z0)`: 1 at the reference height,
/// 0 at and below the roughness length (the air there is taken as still).
pub fn log_profile(agl: f64, z0: f64, z_ref: f64) -> f64 {
    if agl <= z0 {
        0.0
    } else {
        (agl / z0).ln() / (z_ref / z0).ln()
    }
}

/// The fluxes (m³/s) of the initial wind `free · log_profile(agl + lift)` through every face.
///
/// - A side face carries `u0 · n A` with `u0` at the face centre's height above ground (the
///   mean of the two columns' cell centres) and `A = h Δz`, `Δz` the mean of the two layers.
/// - A layer interface (a σ surface, sloping with the ground) carries the initial wind's flux
///   through it, `-h² u0 · ∇z_k`, where `∇z_k = (1 - s_k) ∇g`: a horizontal wind crosses the
///   tilted surfaces of a terrain-following mesh. The ground (impermeable) and the flat top
///   carry none.
pub fn initial_fluxes(mesh: &Mesh, free: [f64; 2], profile: &Profile) -> Faces {
    let (nx, ny, nz) = (mesh.nx(), mesh.ny(), mesh.nz());
    let h = mesh.spec.h;
    let mut q = Faces::zeros(nx, ny, nz);
    let (z0, z_ref) = (profile.z0, profile.z_ref);
    let side = |a: Option<usize>, b: Option<usize>, k: usize| -> (f64, f64) {
        // (mean layer thickness, mean centre height above the datum) over the columns present.
        let cols: Vec<usize> = [a, b].into_iter().flatten().collect();
        let n = cols.len() as f64;
        let dz = cols.iter().map(|&c| mesh.dz(c, k)).sum::<f64>() / n;
        let agl = cols
            .iter()
            .map(|&c| mesh.centre_agl(c, k) + profile.lift[c])
            .sum::<f64>()
            / n;
        (dz, agl)
    };
    for i in 0..=nx {
        for j in 0..ny {
            let a = (i > 0).then(|| mesh.col(i - 1, j));
            let b = (i < nx).then(|| mesh.col(i, j));
            for k in 0..nz {
                let (dz, agl) = side(a, b, k);
                *q.x_mut(i, j, k) = free[0] * log_profile(agl, z0, z_ref) * h * dz;
            }
        }
    }
    for i in 0..nx {
        for j in 0..=ny {
            let a = (j > 0).then(|| mesh.col(i, j - 1));
            let b = (j < ny).then(|| mesh.col(i, j));
            for k in 0..nz {
                let (dz, agl) = side(a, b, k);
                *q.y_mut(i, j, k) = free[1] * log_profile(agl, z0, z_ref) * h * dz;
            }
        }
    }
    for i in 0..nx {
        for j in 0..ny {
            let c = mesh.col(i, j);
            let slope = mesh.ground_slope(i, j);
            for k in 1..nz {
                let p = profile.at(c, mesh.level_agl(c, k));
                let tilt = 1.0 - mesh.sigma[k];
                let u_dot_grad = p * (free[0] * slope[0] + free[1] * slope[1]) * tilt;
                *q.z_mut(i, j, k) = -h * h * u_dot_grad;
            }
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_is_one_at_the_reference_and_zero_at_the_roughness() {
        assert!((log_profile(5.0, 0.01, 5.0) - 1.0).abs() < 1e-15);
        assert_eq!(log_profile(0.01, 0.01, 5.0), 0.0);
        assert_eq!(log_profile(0.0, 0.01, 5.0), 0.0);
        // ln(1000)/ln(500) at 10 m for a 5 m reference.
        let p = log_profile(10.0, 0.01, 5.0);
        assert!((p - 1000f64.ln() / 500f64.ln()).abs() < 1e-15);
    }
}
