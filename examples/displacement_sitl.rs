//! The displacement evidence of results/identification/displacement.md: how far the planner's
//! predicted end point of each decision lands from where the bundled SITL flew it, with the
//! mission's vehicle (the paper's α 0.05 deg/s², v_x0 1 m/s, the ±3 deg/s axis), with the
//! identified vehicle file (results/identification/VARIANT.vehicle.toml) on the paper's eqs.
//! 6-10, and with it and its identified yaw-rate lag (`leeway plan --yaw-lag`).
//!
//! In calm air (so no wind difference enters), the SITL flies a fixed sequence of decisions
//! as the daemon flies them with `--rate-source target`: each period T the yaw-rate command
//! ramps from the planned rate by a α (eq. 6, clamped to the axis) and the surge is v_x0;
//! the next decision starts from the planned end rate. Each model predicts the decision's end
//! point from the flown start (x, y, ψ) and the planned start rate
//! ([`leeway::mdp::displacement`]); the error is the distance to the flown end point.
//!
//! Run from the repository root:
//! `cargo run --example displacement_sitl -- results/identification` (writes
//! displacement.md there).

use leeway::grid::Axis;
use leeway::mdp::displacement::{displacement, yaw_rate_at};
use leeway::mission::vehicle_file::VehicleFile;
use leeway_sitl::sim::{Mode, Setpoint, SimConfig, Simulator, StartPose};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[path = "common/calm_square.rs"]
mod calm_square;
use calm_square::MISSION;

/// The actions flown, one a decision: turns building up to the axis's bound each way, holds
/// and reversals (the mix a plan flies).
const ACTIONS: [i8; 30] = [
    0, 1, 1, 0, -1, -1, -1, 0, 1, 1, 1, 1, 0, 0, -1, -1, -1, -1, -1, -1, 0, 1, 1, 1, 0, -1, 0, 1,
    0, 0,
];

struct Errors {
    /// Per model: the end-point errors of every decision, metres.
    per_model: [Vec<f64>; 3],
}

/// The SITL airship of `preset` armed in guided mode at the origin, flown straight at
/// `surge` for 30 s to settle at cruise; with the height it holds.
fn settled(mission: &leeway::mission::Mission, preset: &str, surge: f64) -> (Simulator, f64) {
    let mut cfg = SimConfig::new(
        mission.clone(),
        StartPose {
            x: 0.0,
            y: 0.0,
            heading_deg: 0.0,
        },
    );
    cfg.params = leeway_sitl::dynamics::Params::vehicle(preset).unwrap();
    let mut sim = Simulator::new(cfg).unwrap();
    sim.set_armed(true).unwrap();
    sim.set_mode(Mode::Guided);
    let z0 = sim.observe().position_ned[2];
    for _ in 0..300 {
        let now = sim.time_s();
        sim.set_setpoint(
            Setpoint {
                surge_mps: surge,
                yaw_rate_rad_s: 0.0,
                z_ned_m: z0,
            },
            now,
        );
        sim.step_for(0.1);
    }
    (sim, z0)
}

fn fly(preset: &str, file: &VehicleFile, origin: &Path) -> Errors {
    let mission = leeway::mission::parse(MISSION, Path::new("displacement.toml")).unwrap();
    let paper = mission.clone();
    let identified = file.apply(mission.clone(), origin).unwrap();
    let lagged = file.apply_with(mission.clone(), origin, true).ok();
    let v = paper.vehicle;
    let axis: Axis = paper.grid.rate;
    let (mut sim, z0) = settled(&mission, preset, v.v_x0);
    let calm = |_: f64, _: f64| [0.0, 0.0];
    let mut errors = Errors {
        per_model: [Vec::new(), Vec::new(), Vec::new()],
    };
    let mut planned_rate = 0.0f64;
    for &a in &ACTIONS {
        let o = sim.observe();
        // Local NED: x north, y east; the planner's x, y are the same local metres.
        let start = [
            o.position_ned[0],
            o.position_ned[1],
            o.attitude_rpy[2].to_degrees(),
            planned_rate,
        ];
        let steps = (v.period_s * 10.0).round() as usize;
        for j in 0..steps {
            let now = sim.time_s();
            let t = j as f64 * 0.1;
            let r = yaw_rate_at(
                planned_rate,
                f64::from(a) * v.alpha_deg_s2,
                t,
                axis.lo,
                axis.hi,
            );
            sim.set_setpoint(
                Setpoint {
                    surge_mps: v.v_x0,
                    yaw_rate_rad_s: r.to_radians(),
                    z_ned_m: z0,
                },
                now,
            );
            sim.step_for(0.1);
        }
        let end = sim.observe().position_ned;
        let models = [Some(&paper), Some(&identified), lagged.as_ref()];
        for (m, out) in models.iter().zip(errors.per_model.iter_mut()) {
            let Some(m) = m else { continue };
            let d = displacement(&m.vehicle, &m.grid.rate, &calm, start, a);
            let (px, py) = (start[0] + d[0], start[1] + d[1]);
            out.push(((px - end[0]).powi(2) + (py - end[1]).powi(2)).sqrt());
        }
        planned_rate = yaw_rate_at(
            planned_rate,
            f64::from(a) * v.alpha_deg_s2,
            v.period_s,
            axis.lo,
            axis.hi,
        );
    }
    errors
}

fn stats(e: &[f64]) -> String {
    if e.is_empty() {
        return "| - | - | - |".into();
    }
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    let max = e.iter().copied().fold(0.0, f64::max);
    format!("| {mean:.2} | {rms:.2} | {max:.2} |")
}

fn main() {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "results/identification".into()),
    );
    let mut table = String::from(
        "| preset | model | decisions | mean error m | rms m | max m |\n|---|---|---|---|---|---|\n",
    );
    for preset in ["default", "realistic"] {
        let path = dir.join(format!("{preset}.vehicle.toml"));
        let file = leeway::mission::vehicle_file::load(&path).unwrap();
        let e = fly(preset, &file, &path);
        for (name, errs) in [
            "mission's vehicle (paper eqs. 6-10)",
            "identified file, paper eqs.",
            "identified file, with its yaw lag",
        ]
        .iter()
        .zip(&e.per_model)
        {
            let _ = writeln!(
                table,
                "| {preset} | {name} | {} {}",
                errs.len(),
                stats(errs)
            );
        }
        println!("{preset}: done");
    }
    let out = dir.join("displacement.md");
    std::fs::write(&out, &table).unwrap();
    print!("{table}");
    println!("wrote {}", out.display());
}
