//! PURE: the policy as people read it: `leeway policy info`'s summary and its CSV export.

use super::table::{action_name, hex, Policy, VERSION};
use crate::wind::WindRule;
use std::fmt::Write as _;
use std::io::Write;

/// A point to report in [`info`]: name, x, y (m), heading (°), yaw rate (°/s).
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub name: String,
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
    pub rate_deg_s: f64,
}

/// A human-readable summary: grid, parameters, convergence, digest, values at `probes`.
pub fn info(p: &Policy, probes: &[Probe]) -> String {
    let m = &p.meta;
    let g = &m.grid;
    let mut s = String::new();
    let _ = writeln!(s, "format version   {}", version_note(p));
    let _ = writeln!(s, "mission digest   {}", hex(&m.mission_digest));
    grid_lines(&mut s, g);
    let v = &m.vehicle;
    let _ = writeln!(
        s,
        "vehicle          alpha {} deg/s^2, a_h {} m/s^2, T {} s, v_x0 {} m/s, cruise {} m agl, \
         climb {} m/s",
        v.alpha_deg_s2, v.a_h, v.period_s, v.v_x0, v.cruise_agl, v.climb_mps
    );
    let r = &m.rewards;
    let _ = writeln!(
        s,
        "rewards          goal {}, out {}, obstacle {}, steep {} (rule {}); gamma {}, epsilon {}",
        r.goal, r.out, r.obstacle, r.steep, r.steep_rule, r.gamma, r.epsilon
    );
    wind_lines(&mut s, p);
    let _ = writeln!(
        s,
        "goal cell        ({}, {}); {} obstacle cells",
        m.goal_xy.0,
        m.goal_xy.1,
        p.blocked.iter().filter(|&&b| b).count()
    );
    let _ = writeln!(
        s,
        "solver           {:?}, values {}, sweep order {}, epsilon {}, max {} sweeps",
        m.solver.scheme, m.solver.values, m.solver.order, m.solver.epsilon, m.solver.max_sweeps
    );
    let _ = writeln!(
        s,
        "convergence      {} sweeps, final residual {:.3e}",
        m.sweeps, m.residual
    );
    probe_lines(&mut s, p, probes);
    s
}

/// The grid's state count and its four axes.
fn grid_lines(s: &mut String, g: &crate::grid::Grid) {
    let _ = writeln!(
        s,
        "states           {} ({} x {} x {} x {})",
        g.len(),
        g.x.n,
        g.y.n,
        g.psi.n,
        g.rate.n
    );
    for (name, a, unit) in [
        ("x", g.x, "m"),
        ("y", g.y, "m"),
        ("psi", g.psi, "deg"),
        ("rate", g.rate, "deg/s"),
    ] {
        let _ = writeln!(
            s,
            "  {name:<5} [{}, {}) {unit} in {} cells of {}",
            a.lo,
            a.hi,
            a.n,
            a.width()
        );
    }
    if g.psi_wraps() {
        let _ = writeln!(s, "  psi wraps around (spans 360 deg)");
    }
}

/// The planning wind: its rule, its calm cells and, for the flow wind, the vertical part.
fn wind_lines(s: &mut String, p: &Policy) {
    let m = &p.meta;
    let rule = match m.wind_rule {
        None => "given per-cell field".to_string(),
        Some(WindRule::Uniform { speed, towards_deg }) => {
            format!("uniform {speed} m/s towards {towards_deg} deg")
        }
        Some(WindRule::Terrain { speed, towards_deg }) => {
            format!("terrain {speed} m/s towards {towards_deg} deg")
        }
        Some(WindRule::Flow { speed, towards_deg }) => {
            format!("flow {speed} m/s towards {towards_deg} deg")
        }
    };
    let calm = p.wind.iter().filter(|f| f[0] == 0.0 && f[1] == 0.0).count();
    let _ = writeln!(
        s,
        "wind             {rule} ({calm} of {} x-y cells calm)",
        p.wind.len()
    );
    if !p.vertical.is_empty() {
        let sinking = p.vertical.iter().filter(|w| **w < 0.0).count();
        let (lo, hi) = p
            .vertical
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &w| {
                (lo.min(w), hi.max(w))
            });
        let _ = writeln!(
            s,
            "vertical wind    w from {lo:.3} to {hi:.3} m/s; the air sinks in {sinking} cells"
        );
    }
}

/// The value and action at each probe, or that it is outside the grid.
fn probe_lines(s: &mut String, p: &Policy, probes: &[Probe]) {
    let g = &p.meta.grid;
    for pr in probes {
        match g.locate(pr.x, pr.y, pr.heading_deg, pr.rate_deg_s) {
            Some(c) => {
                let _ = writeln!(
                    s,
                    "start {:<10} ({}, {}, {} deg, {} deg/s) -> cell {:?}: V = {:.6}, action {}",
                    pr.name,
                    pr.x,
                    pr.y,
                    pr.heading_deg,
                    pr.rate_deg_s,
                    c,
                    p.value(c),
                    action_name(p.action(c))
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "start {:<10} ({}, {}, {} deg, {} deg/s) is outside the grid",
                    pr.name, pr.x, pr.y, pr.heading_deg, pr.rate_deg_s
                );
            }
        }
    }
}

/// The format version and, for an older one, what it was read with ([`super::format`]).
fn version_note(p: &Policy) -> String {
    let m = &p.meta;
    let v = m.format_version;
    let newest = VERSION;
    if v == newest {
        v.to_string()
    } else if v == 1 {
        format!(
            "1 (older than this build's {newest}: planned with steep rule {}, read with the \
             default climb {} m/s, which that rule does not use)",
            m.rewards.steep_rule, m.vehicle.climb_mps
        )
    } else if p.lost_its_vertical_wind() {
        format!(
            "{v} (older than this build's {newest}: a flow wind planned with a vertical wind \
             the file does not hold; flown with w = 0: re-plan to carry it)"
        )
    } else if v == 2 {
        format!("{v} (older than this build's {newest}: a horizontal wind, as planned)")
    } else {
        format!(
            "{v} (older than this build's {newest}: values f64 in the alternating sweep order, \
             as planned)"
        )
    }
}

/// Write `ix,iy,ipsi,irate,value,action`, one row per state in state-index order. Values are
/// printed with Rust's shortest round-trip formatting, so parsing them gives the same `f64`.
pub fn export_csv(p: &Policy, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(out);
    writeln!(w, "ix,iy,ipsi,irate,value,action")?;
    let g = p.grid();
    for (s, (v, a)) in p.values.iter().zip(&p.actions).enumerate() {
        let [ix, iy, ipsi, irate] = g.cell(s);
        writeln!(w, "{ix},{iy},{ipsi},{irate},{v},{a}")?;
    }
    w.flush()
}
