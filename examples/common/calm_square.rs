//! The flat, calm square 4 km across that the in-process SITL examples fly
//! (`identify_sitl`, `displacement_sitl`): nothing but the vehicle's own response, no terrain
//! and no wind.

/// The mission: the paper's vehicle over a flat, calm square 4 km across.
pub const MISSION: &str = r#"
name = "identification"
[grid]
x = { lo = -2000.0, hi = 2000.0, n = 20 }
y = { lo = -2000.0, hi = 2000.0, n = 20 }
psi = { lo = 0.0, hi = 360.0, n = 20 }
rate = { lo = -3.0, hi = 3.0, n = 7 }
[vehicle]
alpha_deg_s2 = 0.05
a_h = 0.02
period_s = 20.0
v_x0 = 1.0
cruise_agl = 10.0
[terrain]
kind = "analytic"
[wind]
rule = "uniform"
speed = 0.0
[destination]
x = 1500.0
y = 0.0
"#;
