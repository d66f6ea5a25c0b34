//! Contour lines by marching squares on a regular sample lattice (pure; the figures draw the
//! segments it returns).

/// Heights sampled on a lattice: `z[i*ny + j]` at `(x0 + i*dx, y0 + j*dy)`.
#[derive(Debug, Clone)]
pub struct Lattice {
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
    pub nx: usize,
    pub ny: usize,
    pub z: Vec<f64>,
}

impl Lattice {
    /// Samples `f` on `nx x ny` points spanning `[x_lo, x_hi] x [y_lo, y_hi]` (both ends
    /// included; `nx, ny >= 2`).
    pub fn sample(
        f: impl Fn(f64, f64) -> f64,
        (x_lo, x_hi, nx): (f64, f64, usize),
        (y_lo, y_hi, ny): (f64, f64, usize),
    ) -> Self {
        let (nx, ny) = (nx.max(2), ny.max(2));
        let dx = (x_hi - x_lo) / (nx - 1) as f64;
        let dy = (y_hi - y_lo) / (ny - 1) as f64;
        let mut z = Vec::with_capacity(nx * ny);
        for i in 0..nx {
            for j in 0..ny {
                z.push(f(x_lo + i as f64 * dx, y_lo + j as f64 * dy));
            }
        }
        Lattice {
            x0: x_lo,
            y0: y_lo,
            dx,
            dy,
            nx,
            ny,
            z,
        }
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        self.z[i * self.ny + j]
    }

    /// Smallest and largest sample.
    pub fn range(&self) -> (f64, f64) {
        self.z
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            })
    }

    /// Segments `[[x, y], [x, y]]` of the contour at `level`. Saddles are resolved by the
    /// mean of the four corners.
    pub fn contour(&self, level: f64) -> Vec<[[f64; 2]; 2]> {
        let mut out = Vec::new();
        for i in 0..self.nx - 1 {
            for j in 0..self.ny - 1 {
                // Corners counter-clockwise in (x, y): a (i,j), b (i+1,j), c (i+1,j+1), d (i,j+1).
                let za = self.at(i, j);
                let zb = self.at(i + 1, j);
                let zc = self.at(i + 1, j + 1);
                let zd = self.at(i, j + 1);
                let (x0, y0) = (self.x0 + i as f64 * self.dx, self.y0 + j as f64 * self.dy);
                let (x1, y1) = (x0 + self.dx, y0 + self.dy);
                let pa = [x0, y0];
                let pb = [x1, y0];
                let pc = [x1, y1];
                let pd = [x0, y1];
                let cut = |p: [f64; 2], zp: f64, q: [f64; 2], zq: f64| {
                    let t = (level - zp) / (zq - zp);
                    [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
                };
                let above = [za >= level, zb >= level, zc >= level, zd >= level];
                // Edge crossing points: ab, bc, cd, da.
                let ab = || cut(pa, za, pb, zb);
                let bc = || cut(pb, zb, pc, zc);
                let cd = || cut(pc, zc, pd, zd);
                let da = || cut(pd, zd, pa, za);
                let case = above
                    .iter()
                    .enumerate()
                    .fold(0u8, |k, (n, b)| k | ((*b as u8) << n));
                match case {
                    0 | 15 => {}
                    1 | 14 => out.push([da(), ab()]),
                    2 | 13 => out.push([ab(), bc()]),
                    3 | 12 => out.push([da(), bc()]),
                    4 | 11 => out.push([bc(), cd()]),
                    6 | 9 => out.push([ab(), cd()]),
                    7 | 8 => out.push([cd(), da()]),
                    5 | 10 => {
                        let centre_above = (za + zb + zc + zd) / 4.0 >= level;
                        // Case 5: a and c above. If the centre is above, a and c connect.
                        if (case == 5) == centre_above {
                            out.push([da(), cd()]);
                            out.push([ab(), bc()]);
                        } else {
                            out.push([da(), ab()]);
                            out.push([bc(), cd()]);
                        }
                    }
                    _ => unreachable!("a 4-bit case"),
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contour_of_a_cone_is_a_circle() {
        let cone = |x: f64, y: f64| 10.0 - (x * x + y * y).sqrt();
        let l = Lattice::sample(cone, (-10.0, 10.0, 81), (-10.0, 10.0, 81));
        let segs = l.contour(5.0); // the circle of radius 5
        assert!(segs.len() > 60, "{}", segs.len());
        for s in &segs {
            for p in s {
                let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
                assert!((r - 5.0).abs() < 0.05, "{p:?} at radius {r}");
            }
        }
        // Above the top and below the bottom: nothing.
        assert!(l.contour(11.0).is_empty());
        assert!(l.contour(-100.0).is_empty());
        assert_eq!(l.range().1, 10.0);
    }

    #[test]
    fn contour_of_a_plane_is_a_straight_line() {
        let l = Lattice::sample(|x, _y| x, (0.0, 4.0, 5), (0.0, 2.0, 3));
        let segs = l.contour(1.5);
        assert_eq!(segs.len(), 2);
        for s in segs {
            assert_eq!(s[0][0], 1.5);
            assert_eq!(s[1][0], 1.5);
        }
    }
}
