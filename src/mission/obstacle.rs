//! An [`Obstacle`] and its geometry in the x-y plane: point containment (for starts and the destination) and
//! rectangle overlap (spec: "a cell whose x-y rectangle intersects an obstacle is absorbing").
//!
//! "Intersects" is read as "overlaps with positive area": a cell that only touches a circle
//! at a point or shares an edge with a polygon is free, which is what a user drawing an
//! obstacle along cell lines expects.

use serde::{Deserialize, Serialize};

/// An obstacle in the x-y plane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Obstacle {
    Circle {
        x: f64,
        y: f64,
        radius: f64,
    },
    /// A simple polygon, vertices in order (either orientation), at least three.
    Polygon {
        vertices: Vec<[f64; 2]>,
    },
}

/// Relative area below which a clipped polygon counts as a mere touch.
const TOUCH: f64 = 1e-12;

impl Obstacle {
    /// Whether the point lies strictly inside the obstacle.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Obstacle::Circle {
                x: cx,
                y: cy,
                radius,
            } => (x - cx).powi(2) + (y - cy).powi(2) < radius * radius,
            Obstacle::Polygon { vertices } => {
                // Even-odd ray casting towards +x.
                let mut inside = false;
                let n = vertices.len();
                for i in 0..n {
                    let [xi, yi] = vertices[i];
                    let [xj, yj] = vertices[(i + n - 1) % n];
                    if (yi > y) != (yj > y) {
                        let cross = xi + (y - yi) / (yj - yi) * (xj - xi);
                        if x < cross {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }

    /// Whether the rectangle `[x0, x1] x [y0, y1]` overlaps the obstacle with positive area.
    pub fn overlaps_rect(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> bool {
        match self {
            Obstacle::Circle { x, y, radius } => {
                let dx = x - x.clamp(x0, x1);
                let dy = y - y.clamp(y0, y1);
                dx * dx + dy * dy < radius * radius
            }
            Obstacle::Polygon { vertices } => {
                let clipped = clip_to_rect(vertices, x0, x1, y0, y1);
                polygon_area(&clipped).abs() > TOUCH * (x1 - x0) * (y1 - y0)
            }
        }
    }
}

/// Signed area of a polygon (shoelace), positive when counter-clockwise in (x, y).
pub fn polygon_area(v: &[[f64; 2]]) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| {
            let [a, b] = v[i];
            let [c, d] = v[(i + 1) % n];
            a * d - c * b
        })
        .sum::<f64>()
        / 2.0
}

/// Sutherland-Hodgman clipping of any simple polygon against an axis-aligned rectangle (a
/// convex window, for which the clipped area is exact even when the polygon is concave).
fn clip_to_rect(poly: &[[f64; 2]], x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<[f64; 2]> {
    // Each edge: (axis, bound, keep points with coordinate >= bound if true).
    let edges = [(0, x0, true), (0, x1, false), (1, y0, true), (1, y1, false)];
    let mut out: Vec<[f64; 2]> = poly.to_vec();
    for (axis, bound, keep_above) in edges {
        let input = std::mem::take(&mut out);
        if input.is_empty() {
            break;
        }
        let inside = |p: &[f64; 2]| {
            if keep_above {
                p[axis] >= bound
            } else {
                p[axis] <= bound
            }
        };
        let cut = |p: &[f64; 2], q: &[f64; 2]| {
            let t = (bound - p[axis]) / (q[axis] - p[axis]);
            let mut r = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
            r[axis] = bound;
            r
        };
        for i in 0..input.len() {
            let cur = input[i];
            let prev = input[(i + input.len() - 1) % input.len()];
            match (inside(&prev), inside(&cur)) {
                (true, true) => out.push(cur),
                (true, false) => out.push(cut(&prev, &cur)),
                (false, true) => {
                    out.push(cut(&prev, &cur));
                    out.push(cur);
                }
                (false, false) => {}
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Obstacle {
        Obstacle::Polygon {
            vertices: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]],
        }
    }

    /// An L shape: the unit square [0,10]^2 without its upper-right quarter [5,10]^2.
    fn ell() -> Obstacle {
        Obstacle::Polygon {
            vertices: vec![
                [0.0, 0.0],
                [10.0, 0.0],
                [10.0, 5.0],
                [5.0, 5.0],
                [5.0, 10.0],
                [0.0, 10.0],
            ],
        }
    }

    #[test]
    fn circle_containment_and_overlap() {
        let c = Obstacle::Circle {
            x: 0.0,
            y: 0.0,
            radius: 5.0,
        };
        assert!(c.contains(3.0, 3.9));
        assert!(!c.contains(3.0, 4.0)); // on the rim
        assert!(c.overlaps_rect(4.0, 10.0, -1.0, 1.0));
        assert!(!c.overlaps_rect(5.0, 10.0, -1.0, 1.0)); // touches at (5, 0)
        assert!(!c.overlaps_rect(4.0, 10.0, 4.0, 10.0)); // corner (4,4) is 5.66 away
        assert!(c.overlaps_rect(-100.0, 100.0, -100.0, 100.0)); // rect contains the circle
    }

    #[test]
    fn polygon_containment_either_orientation() {
        assert!(square().contains(5.0, 5.0));
        assert!(!square().contains(15.0, 5.0));
        let mut cw = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        cw.reverse();
        assert!(Obstacle::Polygon { vertices: cw }.contains(5.0, 5.0));
        assert!(ell().contains(2.0, 8.0));
        assert!(!ell().contains(8.0, 8.0));
    }

    #[test]
    fn polygon_overlap_needs_positive_area() {
        assert!(square().overlaps_rect(9.0, 12.0, 9.0, 12.0));
        assert!(!square().overlaps_rect(10.0, 12.0, 0.0, 10.0)); // shares an edge
        assert!(square().overlaps_rect(-100.0, 100.0, -100.0, 100.0)); // contains it
        assert!(square().overlaps_rect(4.0, 6.0, 4.0, 6.0)); // inside it
                                                             // The L's notch: a rectangle inside the missing quarter is free, even though its
                                                             // bounding boxes overlap.
        assert!(!ell().overlaps_rect(6.0, 9.0, 6.0, 9.0));
        assert!(ell().overlaps_rect(4.0, 9.0, 6.0, 9.0));
        // A thin diagonal sliver crossing a cell without any vertex inside it.
        let sliver = Obstacle::Polygon {
            vertices: vec![[-10.0, -10.5], [20.0, 19.5], [20.0, 20.5], [-10.0, -9.5]],
        };
        assert!(sliver.overlaps_rect(0.0, 1.0, 0.0, 1.0));
        assert!(!sliver.overlaps_rect(0.0, 1.0, 5.0, 6.0));
    }

    #[test]
    fn shoelace_area() {
        assert_eq!(polygon_area(&[[0.0, 0.0], [2.0, 0.0], [2.0, 3.0]]), 3.0);
        assert_eq!(polygon_area(&[[0.0, 0.0], [2.0, 3.0], [2.0, 0.0]]), -3.0);
    }
}
