//! The files of an evaluation: the table (Markdown with a header saying how it was made, and
//! CSV), the per-flight records, the figures, and the command line. Every file is written
//! atomically (a temporary file in the same directory, then renamed).

use super::error::EvalError;
use super::job::Sampled;
use super::report::{EvalReport, FlownCase};
use super::settings::Settings;
use super::table::{self, FlightSummary};
use crate::fc::FcProfile;
use crate::pilot::settings::RateSource;
use crate::wind::gridded::PlanningWind;
use crate::wind::{CellWind, WindRule};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` atomically ([`crate::atomic_file::write`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    crate::atomic_file::write(path, bytes).map_err(|source| EvalError::Io {
        what: "writing",
        path: path.to_path_buf(),
        source,
    })
}

/// A row's rule column: the decision rule, and `+ learning` for a learning flight.
pub fn rule_label(s: &Settings, rule: usize, learn: bool) -> String {
    let r = s.matrix.rules[rule].to_string();
    if learn {
        format!("{r} + learning")
    } else {
        r
    }
}

/// The table's view of a flight.
pub fn summary(s: &Settings, f: &FlownCase) -> FlightSummary {
    FlightSummary {
        variant: s.matrix.variants[f.case.variant].label.clone(),
        start: s.matrix.starts[f.case.start].clone(),
        wind: s.matrix.winds[f.case.wind].to_string(),
        rule: rule_label(s, f.case.rule, f.case.learn),
        seed: f.case.seed,
        ending: f.flown.ending,
        time_s: f.flown.time_s,
        closest_m: f.flown.closest_m,
        closest_at_s: f.flown.closest_at_s,
        min_agl_m: f.flown.min_agl_m,
        distance_m: f.flown.distance_m,
    }
}

/// Row keys in matrix order: variant, start, then planning wind, then rule.
fn keys(s: &Settings) -> Vec<table::RowKey> {
    let mut k = Vec::new();
    for v in &s.matrix.variants {
        for st in &s.matrix.starts {
            for w in &s.matrix.winds {
                for r in 0..s.matrix.rules.len() {
                    for &l in &s.matrix.learning {
                        k.push((
                            v.label.clone(),
                            st.clone(),
                            w.to_string(),
                            rule_label(s, r, l),
                        ));
                    }
                }
            }
        }
    }
    k
}

/// The vehicle lines of the Markdown header.
fn vehicle_lines(s: &Settings) -> String {
    let mut t = format!("- SITL vehicle: `{}`", s.vehicle);
    let listed: Vec<String> = s
        .matrix
        .variants
        .iter()
        .filter(|v| !v.vary.is_empty() || s.matrix.variants.len() > 1)
        .map(|v| {
            if v.vary.is_empty() {
                format!("  - `{}`: the base vehicle", v.label)
            } else {
                format!("  - `{}`: `{}`", v.label, v.vary.join("; "))
            }
        })
        .collect();
    if !listed.is_empty() {
        t.push_str(", flown as these variants (each the whole matrix, same seeds):\n");
        t.push_str(&listed.join("\n"));
    }
    t
}

fn seeds_line(s: &Settings) -> String {
    let m = &s.matrix;
    if m.seeds == 0 {
        "seeds: none (`--seeds 0`): one nominal flight per row, no turbulence, no jitter".into()
    } else {
        format!(
            "seeds: 1..={} per row, each with Dryden turbulence seeded by the seed{}",
            m.seeds,
            if m.jitter_m > 0.0 {
                format!(
                    " and the start moved by up to {} m (uniform over the disc)",
                    m.jitter_m
                )
            } else {
                String::new()
            }
        )
    }
}

/// `timing.txt`'s line for flights flown in one go: how many, in how long, on how many workers.
pub fn timing_line(r: &EvalReport) -> String {
    format!(
        "{} flights in {:.1} s of wall time on {} worker{}: {:.0} simulated flights per minute\n",
        r.flights.len(),
        r.fly_wall_s,
        r.workers,
        if r.workers == 1 { "" } else { "s" },
        r.flights_per_minute()
    )
}

/// The Markdown file: how it was made, the table, what the columns mean. Nothing in it
/// depends on the machine or the wall clock (that is `timing.txt`'s), so the same command
/// gives the same bytes on one machine or merged from shards.
fn table_md(s: &Settings, r: &EvalReport, command_line: &str) -> String {
    let mut t = String::new();
    let _ = writeln!(t, "# leeway eval: {}\n", s.mission.name);
    let _ = writeln!(t, "- command: `{command_line}`");
    let _ = writeln!(t, "- flown: {}", s.via.describe());
    let _ = writeln!(t, "- flight-controller interface: {}", s.fc_profile);
    let _ = writeln!(
        t,
        "- each action's starting yaw rate r0: `{}`, {}",
        s.rate_source,
        match s.rate_source {
            RateSource::Target => "the previous action's final target (the spec's)",
            RateSource::Measured => "the yaw rate measured at the decision",
        }
    );
    pilot_lines(s, &mut t);
    let _ = writeln!(t, "- truth (actual) wind: `{}`", s.truth);
    let winds: Vec<String> = s.matrix.winds.iter().map(|w| format!("`{w}`")).collect();
    let _ = writeln!(t, "- planning winds: {}", winds.join(", "));
    let _ = writeln!(t, "- {}", seeds_line(s));
    let _ = writeln!(t, "{}", vehicle_lines(s));
    let _ = writeln!(
        t,
        "- a flight ends on entering the goal cell, a crash, leaving the area, a terrain hold (the clearance guard stopped it above the ground, docs/terrain-safety.md), or after {} s of simulated time",
        s.max_time_s
    );
    t.push('\n');
    if s.matrix.variants.len() > 1 {
        let labels: Vec<String> = s.matrix.variants.iter().map(|v| v.label.clone()).collect();
        t.push_str("## Reached (crashes) per vehicle variant\n\n");
        t.push_str(&table::sensitivity_markdown(&r.rows, &labels));
        t.push_str("\n## Every row\n\n");
    }
    t.push_str(&table::markdown(&r.rows));
    t.push_str(
        "\nreached: entered the goal cell. closest: closest horizontal distance to the destination. \
time: to the goal, or to the closest approach when not reached. time to goal: over the flights \
that reached it. min AGL: lowest height of the centre of buoyancy above the ground (with seeds, \
the lowest of all in brackets). flown: horizontal distance over ground. With seeds, numbers are \
mean ± sample standard deviation over the seeds.\n",
    );
    t
}

/// The table's lines on how the pilot flew, where it differs from the paper's: the stick
/// interface, the terrain guard, the wind it flew on, the air data and its manoeuvre.
fn pilot_lines(s: &Settings, t: &mut String) {
    if s.fc_profile == FcProfile::ArdupilotBlimp {
        let _ = writeln!(
            t,
            "- sticks: {}",
            if s.wind_feed_forward {
                "the ground velocity the paper's airship would have, surge along the heading plus the decisions' (designated) wind (`wind_feed_forward`, the default)"
            } else {
                "the surge alone, roll 0 (`--no-wind-feed-forward`)"
            }
        );
    }
    if !s.terrain_guard {
        let _ = writeln!(
            t,
            "- pilot: the paper's, without the terrain look-ahead and clearance guard (`--no-terrain-guard`)"
        );
    }
    if !s.wind_report {
        let _ = writeln!(
            t,
            "- wind flown: the companion's estimate (`--no-wind-report`: no wind report; the designated wind until the estimate is ready)"
        );
    }
    if s.air_data.calibrates() {
        let _ = writeln!(
            t,
            "- wind flown: the air-data calibration's (`--air-data {}`{}), the surge setpoints corrected by its surge bias",
            s.air_data,
            if s.air_data == crate::wind::weight::AirDataUse::Weigh {
                ": the difference to the designated wind trusted only beyond its 1-σ"
            } else {
                ""
            }
        );
    }
    if s.calibrate {
        let _ = writeln!(
            t,
            "- before the mission: the calibration manoeuvre (`--calibrate`: squares near the start until the bias 1-σ is below {} m/s, at most {} s, then back to the start; the mission's time limit counts from its end)",
            crate::pilot::calibration_manoeuvre::DEFAULT_BIAS_SD_MPS,
            crate::pilot::calibration_manoeuvre::DEFAULT_MAX_S
        );
    }
}

/// One line per flight.
fn flights_csv(s: &Settings, flights: &[FlownCase]) -> String {
    let mut t = String::from("id,vehicle,start,planning_wind,rule,seed,turbulence,offset_north_m,offset_east_m,ending,time_s,closest_m,closest_at_s,min_agl_m,distance_m,decisions,replans,learned_speed_mps,learned_towards_deg,learned_se_mps\n");
    for f in flights {
        let sm = summary(s, f);
        let _ = writeln!(
            t,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            f.case.id,
            table::field(&sm.variant),
            table::field(&sm.start),
            table::field(&sm.wind),
            sm.rule,
            f.case.seed,
            f.case.turbulence,
            table::num(f.case.offset_m[0]),
            table::num(f.case.offset_m[1]),
            f.flown.ending.name(),
            table::num(f.flown.time_s),
            table::num(f.flown.closest_m),
            table::num(f.flown.closest_at_s),
            table::num(f.flown.min_agl_m),
            table::num(f.flown.distance_m),
            f.flown.decisions,
            f.flown
                .replans
                .iter()
                .filter(|r| r.flown_from_s.is_some())
                .count(),
            f.flown
                .learned
                .map_or(String::new(), |l| table::num(l.speed_mps)),
            f.flown
                .learned
                .map_or(String::new(), |l| table::num(l.towards_deg)),
            f.flown
                .learned
                .map_or(String::new(), |l| table::num(l.se_mps)),
        );
    }
    t
}

/// One JSON object per flight: the case and the worker's reply (with its 1 Hz track).
fn flights_jsonl(s: &Settings, flights: &[FlownCase]) -> String {
    let mut t = String::new();
    for f in flights {
        let v = serde_json::json!({
            "vehicle": s.matrix.variants[f.case.variant].label,
            "start": s.matrix.starts[f.case.start],
            "planning_wind": s.matrix.winds[f.case.wind].to_string(),
            "rule": s.matrix.rules[f.case.rule].to_string(),
            "learn": f.case.learn,
            "seed": f.case.seed,
            "turbulence": f.case.turbulence,
            "offset_m": f.case.offset_m,
            "flown": f.flown,
        });
        t.push_str(&v.to_string());
        t.push('\n');
    }
    t
}

/// The figures: tracks per (start, rule) of the first vehicle variant, the designated winds,
/// the truth wind.
fn plots(
    s: &Settings,
    r: &EvalReport,
    truth: &Sampled,
    files: &mut Vec<PathBuf>,
) -> Result<(), EvalError> {
    let m = &s.mission;
    let first_seed = s.matrix.seed_list()[0];
    for (si, start) in s.matrix.starts.iter().enumerate() {
        for (ri, rule) in s.matrix.rules.iter().enumerate() {
            let tracks: Vec<(String, Vec<[f64; 2]>)> = r
                .flights
                .iter()
                .filter(|f| {
                    f.case.start == si
                        && f.case.rule == ri
                        && f.case.seed == first_seed
                        && f.case.variant == 0
                })
                .map(|f| {
                    let label = format!(
                        "{}{}: {} at {:.0} s",
                        s.matrix.winds[f.case.wind],
                        if f.case.learn { " + learning" } else { "" },
                        f.flown.ending.name(),
                        f.flown.time_s
                    );
                    let pts = f.flown.track.iter().map(|p| [p[1], p[2]]).collect();
                    (label, pts)
                })
                .collect();
            let path = s.out.join(format!("tracks-{start}-{rule}.png"));
            crate::plot::plot_trajectory(m, &tracks, &path)?;
            files.push(path);
        }
    }
    // Fig. 8: each terrain-designated wind (or, with none, the first planning wind) beside
    // the actual wind at cruise height, on one arrow scale.
    let cells: Vec<[f64; 2]> = truth.cells.iter().map(|c| [c[0], c[1]]).collect();
    let actual = CellWind::from_cells(&m.grid, cells).ok_or_else(|| {
        crate::plot::PlotError::Input(format!(
            "the worker sampled {} cells, the grid has {}",
            truth.cells.len(),
            m.grid.xy_len()
        ))
    })?;
    let actual_title = format!(
        "actual wind {} at {} m above ground",
        s.truth, m.vehicle.cruise_agl
    );
    let mut designated: Vec<&PlanningWind> = s
        .matrix
        .winds
        .iter()
        .filter(|w| matches!(w.rule(), Some(WindRule::Terrain { .. })))
        .collect();
    if designated.is_empty() {
        designated.extend(s.matrix.winds.first());
    }
    for w in designated {
        let field = crate::planning::planning_cells(m, w)
            .map_err(|e| crate::plot::PlotError::Input(e.to_string()))?;
        let title = format!(
            "designated wind {w}, {} of {} cells calm",
            field.calm_cells(),
            m.grid.xy_len()
        );
        let path = s.out.join(format!("wind-{}-vs-actual.png", w.slug()));
        crate::plot::plot_wind_pair(m, (&field, &title), (&actual, &actual_title), &path)?;
        files.push(path);
    }
    Ok(())
}

/// Write every output file of `r` into the output directory (`timing.txt` holding `timing`)
/// and list them in `r.files`.
pub fn write_all(
    s: &Settings,
    truth: &Sampled,
    command_line: &str,
    timing: &str,
    r: &mut EvalReport,
) -> Result<(), EvalError> {
    let summaries: Vec<FlightSummary> = r.flights.iter().map(|f| summary(s, f)).collect();
    r.rows = table::aggregate(&keys(s), &summaries);
    let mut files = Vec::new();
    for (name, text) in [
        ("command.txt", format!("{command_line}\n")),
        ("table.md", table_md(s, r, command_line)),
        ("table.csv", table::csv(&r.rows)),
        ("flights.csv", flights_csv(s, &r.flights)),
        ("flights.jsonl", flights_jsonl(s, &r.flights)),
        ("timing.txt", timing.to_string()),
    ] {
        let path = s.out.join(name);
        write_atomic(&path, text.as_bytes())?;
        files.push(path);
    }
    plots(s, r, truth, &mut files)?;
    r.files = files;
    Ok(())
}
