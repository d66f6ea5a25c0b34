//! The displacement evidence of results/identification/displacement.md: how far the planner's
//! predicted end point of each decision lands from where the bundled SITL flew it, with the
//! mission's vehicle (the paper's α 0.05 deg/s², v_x0 1 m/s, the ±3 deg/s axis), with the
//! identified vehicle file (results/identification/VARIANT.vehicle.toml) on the paper's eqs.
//! 6-10, with it and its identified yaw-rate lag (`leeway plan --yaw-lag`), its sway
//! (`--sway`), and both.
//!
//! In calm air (so no wind difference enters), the SITL flies a fixed sequence of decisions
//! as the daemon flies them with `--rate-source target`: each period T the yaw-rate command
//! ramps from the planned rate by a α (eq. 6, clamped to the axis) and the surge is v_x0;
//! the next decision starts from the planned end rate. Each model predicts the decision's end
//! point from the flown start (x, y, ψ) and the planned start rate
//! ([`leeway::mdp::displacement`]); the error is the distance to the flown end point. Each
//! decision's 10 Hz flight is kept, and the paper model's error split into the terms that
//! carry it (heading, surge, sway: `common/displacement_terms.rs`).
//!
//! Run from the repository root:
//! `cargo run --example displacement_sitl -- results/identification` (writes
//! displacement-table.md, the tables that displacement.md quotes, and
//! displacement-decisions.csv, one line a decision, there).

use leeway::grid::Axis;
use leeway::mdp::displacement::{displacement, walk, yaw_change, yaw_rate_at};
use leeway::mission::vehicle_file::VehicleFile;
use leeway::mission::Vehicle;
use leeway_sitl::sim::{Mode, Setpoint, SimConfig, Simulator, StartPose};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[path = "common/calm_square.rs"]
mod calm_square;
use calm_square::MISSION;
#[path = "common/displacement_terms.rs"]
mod displacement_terms;
use displacement_terms::{norm, terms, Prediction, Sample, Terms};

/// The actions flown, one a decision: turns building up to the axis's bound each way, holds
/// and reversals (the mix a plan flies).
const ACTIONS: [i8; 30] = [
    0, 1, 1, 0, -1, -1, -1, 0, 1, 1, 1, 1, 0, 0, -1, -1, -1, -1, -1, -1, 0, 1, 1, 1, 0, -1, 0, 1,
    0, 0,
];

struct Errors {
    /// Per model ([`MODELS`]): the end-point errors of every decision, metres.
    per_model: [Vec<f64>; 5],
    /// What each decision flew (10 Hz, its start first) and its action.
    flights: Vec<(i8, Vec<Sample>)>,
    /// The paper model's prediction of each decision: its displacement after each sub-step.
    paths: Vec<Vec<[f64; 2]>>,
    /// Each decision's planned start rate.
    r0: Vec<f64>,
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

/// The sample of the simulator's state `t` seconds into a decision commanding `r_cmd`.
fn sample(o: &leeway_sitl::sim::Observation, t: f64, r_cmd: f64) -> Sample {
    Sample {
        t,
        xy: [o.position_ned[0], o.position_ned[1]],
        psi_deg: o.attitude_rpy[2].to_degrees(),
        u: o.airspeed_body[0],
        v: o.airspeed_body[1],
        r_deg_s: o.body_rates[2].to_degrees(),
        r_cmd_deg_s: r_cmd,
    }
}

/// One decision of action `a` from the planned rate `r0`, as the daemon flies it with
/// `--rate-source target` at 10 Hz: the samples, its start first.
fn fly_decision(
    sim: &mut Simulator,
    v: &Vehicle,
    axis: &Axis,
    z0: f64,
    r0: f64,
    a: i8,
) -> Vec<Sample> {
    let command = |t: f64| yaw_rate_at(r0, f64::from(a) * v.alpha_deg_s2, t, axis.lo, axis.hi);
    let mut samples = vec![sample(&sim.observe(), 0.0, command(0.0))];
    let steps = (v.period_s * 10.0).round() as usize;
    for j in 0..steps {
        let now = sim.time_s();
        let t = j as f64 * 0.1;
        sim.set_setpoint(
            Setpoint {
                surge_mps: v.v_x0,
                yaw_rate_rad_s: command(t).to_radians(),
                z_ned_m: z0,
            },
            now,
        );
        sim.step_for(0.1);
        // The command held over the step just flown.
        samples.push(sample(&sim.observe(), (j + 1) as f64 * 0.1, command(t)));
    }
    samples
}

fn fly(preset: &str, file: &VehicleFile, origin: &Path) -> Errors {
    let mission = leeway::mission::parse(MISSION, Path::new("displacement.toml")).unwrap();
    let paper = mission.clone();
    let identified = file.apply(mission.clone(), origin).unwrap();
    let lagged = file.apply_with(mission.clone(), origin, true).ok();
    let swaying = file.select_sway(identified.clone(), origin).ok();
    let both = lagged
        .clone()
        .and_then(|m| file.select_sway(m, origin).ok());
    let v = paper.vehicle;
    let axis: Axis = paper.grid.rate;
    let (mut sim, z0) = settled(&mission, preset, v.v_x0);
    let calm = |_: f64, _: f64| [0.0, 0.0];
    let mut errors = Errors {
        per_model: Default::default(),
        flights: Vec::new(),
        paths: Vec::new(),
        r0: Vec::new(),
    };
    let mut planned_rate = 0.0f64;
    for &a in &ACTIONS {
        let flown = fly_decision(&mut sim, &v, &axis, z0, planned_rate, a);
        let s0 = flown[0];
        // Local NED: x north, y east; the planner's x, y are the same local metres.
        let start = [s0.xy[0], s0.xy[1], s0.psi_deg, planned_rate];
        let end = flown[flown.len() - 1].xy;
        let models = [
            Some(&paper),
            Some(&identified),
            lagged.as_ref(),
            swaying.as_ref(),
            both.as_ref(),
        ];
        for (m, out) in models.iter().zip(errors.per_model.iter_mut()) {
            let Some(m) = m else { continue };
            let d = displacement(&m.vehicle, &m.grid.rate, &calm, start, a);
            let (px, py) = (start[0] + d[0], start[1] + d[1]);
            out.push(((px - end[0]).powi(2) + (py - end[1]).powi(2)).sqrt());
        }
        let mut path = Vec::new();
        walk(&paper.vehicle, &axis, &calm, start, a, |d| path.push(d));
        errors.paths.push(path);
        errors.r0.push(planned_rate);
        errors.flights.push((a, flown));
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

/// The paper model's terms of every decision flown ([`displacement_terms`]).
fn decision_terms(e: &Errors, v: &Vehicle, axis: &Axis) -> Vec<Terms> {
    let dt = v.period_s / leeway::mdp::displacement::substeps(v.period_s) as f64;
    e.flights
        .iter()
        .zip(&e.paths)
        .zip(&e.r0)
        .map(|(((a, flown), path), &r0)| {
            let aa = f64::from(*a) * v.alpha_deg_s2;
            let turned = |t: f64| yaw_change(r0, aa, t, axis.lo, axis.hi);
            let p = Prediction {
                end: path[path.len() - 1],
                path,
                dt,
                heading_change: &turned,
                r0,
                v_x0: v.v_x0,
            };
            terms(flown, &p, *a)
        })
        .collect()
}

fn avg(t: &[Terms], f: impl Fn(&Terms) -> f64) -> f64 {
    t.iter().map(f).sum::<f64>() / t.len() as f64
}

/// One row of the decomposition table: the mean size of the error and of each term, and
/// the mean error left when one term is taken out of it.
fn terms_row(preset: &str, t: &[Terms]) -> String {
    let without = |f: fn(&Terms) -> [f64; 2]| {
        avg(t, |x| {
            let d = f(x);
            norm([x.error[0] - d[0], x.error[1] - d[1]])
        })
    };
    format!(
        "| {preset} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
        avg(t, |x| norm(x.error)),
        avg(t, |x| x.along.abs()),
        avg(t, |x| x.cross.abs()),
        avg(t, |x| norm(x.heading)),
        avg(t, |x| norm(x.surge)),
        avg(t, |x| norm(x.sway)),
        avg(t, |x| norm(x.rest)),
        without(|x| x.heading),
        without(|x| x.surge),
        without(|x| x.sway),
        without(|x| [x.heading[0] + x.sway[0], x.heading[1] + x.sway[1]]),
    )
}

/// One row of the yaw and sway table: how the flown rate and sway behave.
fn yaw_row(preset: &str, flights: &[(i8, Vec<Sample>)], t: &[Terms]) -> String {
    let samples: Vec<Vec<Sample>> = flights.iter().map(|(_, s)| s.clone()).collect();
    let turning: Vec<&Terms> = t.iter().filter(|x| x.mean_rate.abs() > 0.5).collect();
    let n = turning.len().max(1) as f64;
    format!(
        "| {preset} | {:.2} / {:.2} / {:.2} / {:.2} | {:.3} | {:.3} | {:.2} | {} | {:.3} | {:.4} | {:.3} |",
        avg(t, |x| x.growth[0]),
        avg(t, |x| x.growth[1]),
        avg(t, |x| x.growth[2]),
        avg(t, |x| x.growth[3]),
        avg(t, |x| x.start_rate_error.abs()),
        avg(t, |x| x.rate_lag),
        avg(t, |x| x.heading_error_end.abs()),
        turning.len(),
        turning.iter().map(|x| x.mean_sway.abs()).sum::<f64>() / n,
        displacement_terms::sway_gain(&samples),
        avg(t, |x| x.mean_surge),
    )
}

/// Every decision's terms, one CSV line each.
fn decisions_csv(preset: &str, flights: &[(i8, Vec<Sample>)], t: &[Terms]) -> String {
    let mut s = String::new();
    for (k, ((a, _), x)) in flights.iter().zip(t).enumerate() {
        let _ = writeln!(
            s,
            "{preset},{k},{a},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
            norm(x.error),
            x.along,
            x.cross,
            norm(x.heading),
            norm(x.surge),
            norm(x.sway),
            norm(x.rest),
            x.growth[0],
            x.growth[1],
            x.growth[2],
            x.growth[3],
            x.start_rate_error,
            x.rate_lag,
            x.heading_error_end,
            x.mean_rate,
            x.mean_sway,
            x.mean_surge,
        );
    }
    s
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
    let (mut decomposition, mut yaw, mut csv) =
        (String::new(), String::new(), CSV_HEAD.to_string());
    for preset in ["default", "realistic"] {
        let path = dir.join(format!("{preset}.vehicle.toml"));
        let file = leeway::mission::vehicle_file::load(&path).unwrap();
        let e = fly(preset, &file, &path);
        for (name, errs) in MODELS.iter().zip(&e.per_model) {
            let _ = writeln!(
                table,
                "| {preset} | {name} | {} {}",
                errs.len(),
                stats(errs)
            );
        }
        let m = leeway::mission::parse(MISSION, Path::new("displacement.toml")).unwrap();
        let t = decision_terms(&e, &m.vehicle, &m.grid.rate);
        decomposition.push_str(&terms_row(preset, &t));
        decomposition.push('\n');
        yaw.push_str(&yaw_row(preset, &e.flights, &t));
        yaw.push('\n');
        csv.push_str(&decisions_csv(preset, &e.flights, &t));
        println!("{preset}: done");
    }
    table.push_str(DECOMPOSITION_HEAD);
    table.push_str(&decomposition);
    table.push_str(YAW_HEAD);
    table.push_str(&yaw);
    let out = dir.join("displacement-table.md");
    std::fs::write(&out, &table).unwrap();
    std::fs::write(dir.join("displacement-decisions.csv"), &csv).unwrap();
    print!("{table}");
    println!("wrote {} and displacement-decisions.csv", out.display());
}

/// The displacement models compared, in the order of [`Errors::per_model`].
const MODELS: [&str; 5] = [
    "mission's vehicle (paper eqs. 6-10)",
    "identified file, paper eqs.",
    "identified file, with its yaw lag",
    "identified file, with its sway",
    "identified file, with its yaw lag and sway",
];

/// The head of the decomposition table (the paper model's error, [`displacement_terms`]).
const DECOMPOSITION_HEAD: &str = "\n| preset | error m | along | cross | heading term | surge term | sway term | rest | without heading | without surge | without sway | without heading and sway |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";

/// The head of the yaw and sway table.
const YAW_HEAD: &str = "\n| preset | error at T/4 / T/2 / 3T/4 / T m | start rate error deg/s | rate lag deg/s | end heading error deg | turning decisions | sway in turns m/s | sway per yaw rate m/s per deg/s | mean surge m/s |\n|---|---|---|---|---|---|---|---|---|\n";

/// The head of `displacement-decisions.csv`.
const CSV_HEAD: &str = "preset,decision,action,error_m,along_m,cross_m,heading_term_m,surge_term_m,sway_term_m,rest_m,error_t4_m,error_t2_m,error_3t4_m,error_t_m,start_rate_error_deg_s,rate_lag_deg_s,end_heading_error_deg,mean_rate_deg_s,mean_sway_mps,mean_surge_mps\n";
