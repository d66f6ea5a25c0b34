//! Analytic terrain: a plane plus cosine-bell hills (the spec's paper scenario).

use super::HeightMap;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A cosine-bell hill: `H (1 + cos(π ρ / R)) / 2` for `ρ < R` (ρ the distance to the centre),
/// else 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hill {
    /// Optional label ("A", "B") for plots and messages.
    #[serde(default)]
    pub name: String,
    pub x: f64,
    pub y: f64,
    /// Radius `R` at which the bell meets the plane, metres.
    pub radius: f64,
    /// Height `H` of the top above the plane, metres.
    pub height: f64,
}

impl Hill {
    /// Height this hill adds at `(x, y)`.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let rho = ((x - self.x).powi(2) + (y - self.y).powi(2)).sqrt();
        if rho < self.radius {
            self.height * (1.0 + (PI * rho / self.radius).cos()) / 2.0
        } else {
            0.0
        }
    }
}

/// `Zg = base + slope_x (x - x0) + slope_y (y - y0) + Σ hills`. The paper's terrain is
/// `0.03 (x + 100) + hill(0, 0, 50, 30) + hill(-20, 20, 15, 40)`, i.e. `slope_x = 0.03`,
/// `x0 = -100`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalyticTerrain {
    pub base: f64,
    pub slope_x: f64,
    pub slope_y: f64,
    pub x0: f64,
    pub y0: f64,
    pub hills: Vec<Hill>,
}

impl AnalyticTerrain {
    /// Level ground at `base` m: no slope, no hills (tests and synthetic missions).
    pub fn flat(base: f64) -> AnalyticTerrain {
        AnalyticTerrain {
            base,
            slope_x: 0.0,
            slope_y: 0.0,
            x0: 0.0,
            y0: 0.0,
            hills: vec![],
        }
    }
}

impl HeightMap for AnalyticTerrain {
    fn height(&self, x: f64, y: f64) -> f64 {
        self.base
            + self.slope_x * (x - self.x0)
            + self.slope_y * (y - self.y0)
            + self.hills.iter().map(|h| h.height_at(x, y)).sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> AnalyticTerrain {
        AnalyticTerrain {
            base: 0.0,
            slope_x: 0.03,
            slope_y: 0.0,
            x0: -100.0,
            y0: 0.0,
            hills: vec![
                Hill {
                    name: "A".into(),
                    x: 0.0,
                    y: 0.0,
                    radius: 50.0,
                    height: 30.0,
                },
                Hill {
                    name: "B".into(),
                    x: -20.0,
                    y: 20.0,
                    radius: 15.0,
                    height: 40.0,
                },
            ],
        }
    }

    #[test]
    fn paper_terrain_by_hand() {
        let t = paper();
        // Top of hill A: plane 0.03*100 = 3, plus 30.
        assert!((t.height(0.0, 0.0) - 33.0).abs() < 1e-12);
        // Top of hill B: plane 0.03*80 = 2.4, plus 40, plus hill A at rho = sqrt(800):
        // 30 (1 + cos(pi*28.2843/50))/2.
        let rho: f64 = 800f64.sqrt();
        let a = 30.0 * (1.0 + (PI * rho / 50.0).cos()) / 2.0;
        assert!((t.height(-20.0, 20.0) - (2.4 + 40.0 + a)).abs() < 1e-12);
        // Far corner: plane only.
        assert!((t.height(95.0, -95.0) - 0.03 * 195.0).abs() < 1e-12);
        // Half way down hill A: H/2.
        assert!((t.height(25.0, 0.0) - (0.03 * 125.0 + 15.0)).abs() < 1e-12);
    }
}
