//! Where a decision's displacement error comes from: the flown path of one decision set
//! against the planner's prediction and split into the terms that carry it.
//!
//! In calm air the flown displacement is `∫ (u e(ψ) + v e⊥(ψ)) dt` (surge `u` along the
//! heading `e(ψ) = (cos ψ, sin ψ)`, sway `v` to starboard along `e⊥(ψ) = (−sin ψ, cos ψ)`),
//! and the prediction (eqs. 7-9) is `∫ v_x0 e(ψ_p) dt` with the planned heading `ψ_p`. Put
//! the flown quantities in one at a time and the difference splits exactly:
//!
//! - **heading**: `∫ v_x0 (e(ψ) − e(ψ_p))`: the yaw loop not flying the plan's ramp (its
//!   transient at the decision's start, its lag behind the ramp);
//! - **surge**: `∫ (u − v_x0) e(ψ)`: the surge loop off its setpoint (slowing in turns);
//! - **sway**: `∫ v e⊥(ψ)`: the hull crabbing sideways, mostly in turns;
//! - **rest**: the flown end point less the three (the point the position is of, the
//!   vertical motion, the integration of 10 Hz samples) and the model's own 0.5 s
//!   quadrature of eqs. 7-8.
//!
//! Plain functions on plain samples: the example flies, this module only adds up.

/// One sample of a decision's flight, at `t` seconds after the decision's start.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub t: f64,
    /// Position, local metres (north, east).
    pub xy: [f64; 2],
    /// Heading, degrees.
    pub psi_deg: f64,
    /// Air-relative body velocity: surge (forward) and sway (starboard), m/s.
    pub u: f64,
    pub v: f64,
    /// The yaw rate flown and the one commanded, deg/s.
    pub r_deg_s: f64,
    pub r_cmd_deg_s: f64,
}

/// What the plan predicts of the decision, from its flown start.
pub struct Prediction<'a> {
    /// The model's displacement at the end, metres.
    pub end: [f64; 2],
    /// The model's displacement after each of its sub-steps (the last is `end`).
    pub path: &'a [[f64; 2]],
    /// The model's sub-step, seconds.
    pub dt: f64,
    /// The planned heading change `ψ_p(t) − ψ0`, degrees.
    pub heading_change: &'a dyn Fn(f64) -> f64,
    /// The planned start rate, deg/s, and the surge the model flies, m/s.
    pub r0: f64,
    pub v_x0: f64,
}

/// The terms of one decision (vectors in metres, north and east).
#[derive(Debug, Clone, Copy, Default)]
pub struct Terms {
    /// Flown end − predicted end.
    pub error: [f64; 2],
    /// The error along and across (to the right of) the predicted chord.
    pub along: f64,
    pub cross: f64,
    pub heading: [f64; 2],
    pub surge: [f64; 2],
    pub sway: [f64; 2],
    pub rest: [f64; 2],
    /// `|flown − predicted|` a quarter, half, three quarters and all the way through.
    pub growth: [f64; 4],
    /// Flown − planned yaw rate at the start, deg/s.
    pub start_rate_error: f64,
    /// Mean of commanded − flown yaw rate over the decision, deg/s, signed so that a rate
    /// behind the command's direction of change is positive (`a` = the action).
    pub rate_lag: f64,
    /// Flown − planned heading change at the end, degrees.
    pub heading_error_end: f64,
    /// Means over the decision: flown yaw rate deg/s, sway and surge m/s.
    pub mean_rate: f64,
    pub mean_sway: f64,
    pub mean_surge: f64,
}

fn unit(psi_deg: f64) -> [f64; 2] {
    let p = psi_deg.to_radians();
    [p.cos(), p.sin()]
}

/// `∫ f` over the samples by the trapezoid rule.
fn integral(s: &[Sample], f: impl Fn(&Sample) -> [f64; 2]) -> [f64; 2] {
    let mut sum = [0.0, 0.0];
    for w in s.windows(2) {
        let (a, b) = (f(&w[0]), f(&w[1]));
        let h = w[1].t - w[0].t;
        sum[0] += 0.5 * h * (a[0] + b[0]);
        sum[1] += 0.5 * h * (a[1] + b[1]);
    }
    sum
}

fn mean(s: &[Sample], f: impl Fn(&Sample) -> f64) -> f64 {
    s.iter().map(f).sum::<f64>() / s.len() as f64
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

pub fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// The terms of one decision flown as `s` (its first sample at `t = 0`, the start the
/// prediction is made from) with action `action`.
pub fn terms(s: &[Sample], p: &Prediction, action: i8) -> Terms {
    let (start, psi0) = (s[0].xy, s[0].psi_deg);
    let flown = sub(s[s.len() - 1].xy, start);
    let planned = |x: &Sample| unit(psi0 + (p.heading_change)(x.t));
    let heading = integral(s, |x| {
        let d = sub(unit(x.psi_deg), planned(x));
        [p.v_x0 * d[0], p.v_x0 * d[1]]
    });
    let surge = integral(s, |x| {
        let e = unit(x.psi_deg);
        [(x.u - p.v_x0) * e[0], (x.u - p.v_x0) * e[1]]
    });
    let sway = integral(s, |x| {
        let e = unit(x.psi_deg);
        [-x.v * e[1], x.v * e[0]]
    });
    let error = sub(flown, p.end);
    let rest = sub(sub(sub(error, heading), surge), sway);
    let chord = p.end;
    let c = norm(chord).max(1e-9);
    let (ux, uy) = (chord[0] / c, chord[1] / c);
    let mut growth = [0.0; 4];
    for (q, g) in growth.iter_mut().enumerate() {
        let t = s[s.len() - 1].t * (q + 1) as f64 / 4.0;
        let k = ((t / p.dt).round() as usize).clamp(1, p.path.len()) - 1;
        let at = s
            .iter()
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
            .expect("samples");
        *g = norm(sub(sub(at.xy, start), p.path[k]));
    }
    let last = s[s.len() - 1];
    Terms {
        error,
        along: error[0] * ux + error[1] * uy,
        cross: -error[0] * uy + error[1] * ux,
        heading,
        surge,
        sway,
        rest,
        growth,
        start_rate_error: s[0].r_deg_s - p.r0,
        rate_lag: f64::from(action) * mean(s, |x| x.r_cmd_deg_s - x.r_deg_s),
        heading_error_end: wrap(last.psi_deg - psi0) - (p.heading_change)(last.t),
        mean_rate: mean(s, |x| x.r_deg_s),
        mean_sway: mean(s, |x| x.v),
        mean_surge: mean(s, |x| x.u),
    }
}

/// An angle difference into (−180, 180] degrees.
fn wrap(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// The least-squares gain `k` of `v ≈ k r` (sway per yaw rate, m/s per deg/s) over every
/// sample of every decision.
pub fn sway_gain(decisions: &[Vec<Sample>]) -> f64 {
    let (mut vr, mut rr) = (0.0, 0.0);
    for x in decisions.iter().flatten() {
        vr += x.v * x.r_deg_s;
        rr += x.r_deg_s * x.r_deg_s;
    }
    if rr > 0.0 {
        vr / rr
    } else {
        0.0
    }
}
