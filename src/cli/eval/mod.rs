//! `leeway eval MISSION --starts I,II --winds W1,W2 --truth WIND [--rule paper,expected]
//! [--seeds N] [--jitter M] [--jobs J] [--via inprocess|udp] [--vehicle V] [--vary VARIANT]...
//! -o DIR`: the paper's experiment
//! (its Figs. 8-10) for any mission. It plans each planning wind once, flies every (start ×
//! planning wind × rule × seed) in the SITL, and writes into DIR:
//! - `table.md` and `table.csv`: one row per (start, planning wind, rule), mean ± spread over
//!   the seeds, how the flights ended;
//! - `flights.csv` (one line per flight) and `flights.jsonl` (the same with the 1 Hz track);
//! - `tracks-START-RULE.png`: the first seed's track of every planning wind over the terrain
//!   (the paper's Figs. 9 and 10);
//! - `wind-WIND-vs-actual.png`: each terrain-designated planning wind beside the actual (truth)
//!   wind at cruise height, on one arrow scale (the paper's Fig. 8);
//! - `command.txt`: the exact command line; `policies/`: the planned policies (reused when
//!   their mission digest and wind match);
//! - `timing.txt`: how long the flying took on how many workers (kept out of `table.md`, so
//!   that the table is the same wherever and however fast it was flown).
//!
//! With `--shard K/N` it flies only shard K of N of the matrix ([`crate::eval::shard`]) and
//! writes DIR as a shard directory instead, renamed into place only when complete
//! ([`crate::eval::shard_dir`]); `leeway eval merge DIR... -o OUT` ([`merge`]) joins the N of them into
//! the files above, byte for byte those of the run without `--shard`.
//!
//! How it flies (the table says which):
//! - `--via inprocess` (default): `--jobs` `leeway-sitl batch` worker processes run leeway's
//!   pilot (the daemon's own guidance state machine, `pilot::guidance`: decision cadence,
//!   eq. 6 setpoints, goal / area / obstacle holds) joined in-process to the SITL's
//!   simulator: thousands of flights per minute.
//! - `--via udp`: each flight is the real thing, the daemon in this process and a
//!   `leeway-sitl` child in lockstep over loopback UDP, one flight at a time (the SITL holds
//!   when setpoints stop; flights side by side on a loaded machine would measure the machine).
//!
//! The vehicle: `--vehicle` names the SITL's base vehicle (a preset, `default` or `realistic`,
//! or a parameter file). Each `--vary [LABEL:]KEY=VALUE[;KEY=VALUE...]` adds a variant of it
//! (`LABEL:` alone is the base vehicle) and the whole matrix is flown once per variant, with
//! the same seeds: a one-factor-at-a-time sensitivity study. Keys are the parameter file's
//! dotted paths (`tail.force_max_n`, `hull.heaviness_n`, `air.lapse`, ...), and `vehicle=NAME`
//! starts a variant from another preset or file; the SITL checks them and a bad one fails the
//! run naming it. The table then leads with a `vehicle` column
//! and `table.md` opens with the variants side by side.
//!
//! Seeds: see [`crate::eval::matrix`] (`--seeds 0`: one nominal flight without turbulence;
//! `--seeds N`: seeds 1..=N with Dryden turbulence and the start jittered by up to
//! `--jitter` metres).
//!
//! This module is the command's arguments ([`EvalArgs`]) and their check ([`settings`]);
//! the planning, the worker processes, the UDP flights, the files and the shards are
//! [`crate::eval`]'s.

pub mod merge;

pub use crate::eval::error::EvalError;
pub use crate::eval::pool::{Answer, Pool, PoolError};
pub use crate::eval::report::{EvalReport, FlownCase};
pub use crate::eval::settings::{Settings, Via};
pub use crate::eval::shard::CommandLine;
pub use merge::MergeArgs;

use crate::eval::matrix::{Matrix, Variant};
use crate::eval::shard::Shard;
use crate::fc::FcProfile;
use crate::mission::Mission;
use crate::pilot::decision::Rule;
use crate::pilot::settings::RateSource;
use crate::wind::gridded::PlanningWind;
use crate::wind::truth::TruthWind;
use crate::wind::weight::AirDataUse;
use std::path::PathBuf;

/// `leeway eval` arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// The mission file (TOML).
    pub mission: PathBuf,
    /// Start points to fly from, comma-separated names (default: all of the mission's).
    #[arg(long, value_delimiter = ',')]
    pub starts: Vec<String>,
    /// Planning winds, comma-separated: rules KIND:SPEED[:TOWARDS_DEG] with KIND `uniform`,
    /// `terrain` or `flow`, or `field:PATH`, a VTK wind field (a CFD run) sampled as it is
    /// (default: the mission's own); one policy each.
    #[arg(long, value_delimiter = ',')]
    pub winds: Vec<PlanningWind>,
    /// The SITL's actual wind: `uniform:SPEED[:TOWARDS]`, `analytic:SPEED[:TOWARDS]` or
    /// `field:PATH` (a VTK file, e.g. the CFD wind) or `field*SCALE:PATH` (its velocities times
    /// SCALE).
    #[arg(long)]
    pub truth: TruthWind,
    /// Decision rules, comma-separated: `paper`, `expected`.
    #[arg(long, value_delimiter = ',', default_value = "paper", value_parser = trimmed::<Rule>)]
    pub rule: Vec<Rule>,
    /// 0: one nominal flight per row without turbulence; N: seeds 1..=N with Dryden
    /// turbulence (and --jitter).
    #[arg(long, default_value_t = 0)]
    pub seeds: u32,
    /// With seeds, move each start by up to this many metres (uniform over the disc).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub jitter: f64,
    /// Worker processes (default: the available cores). `--via udp` flies one at a time.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output directory.
    #[arg(short, long)]
    pub output: PathBuf,
    /// A flight gives up after this many seconds of simulated time.
    #[arg(long, default_value_t = crate::eval::job::DEFAULT_MAX_TIME_S)]
    pub max_time: f64,
    /// `inprocess` (fast, for Monte Carlo) or `udp` (the daemon over loopback MAVLink).
    #[arg(long, value_enum, default_value = "inprocess")]
    pub via: Via,
    /// Where an action's starting yaw rate comes from: `target` (default, as `leeway fly`'s
    /// for either profile: the spec's) or `measured`.
    #[arg(long)]
    pub rate_source: Option<RateSource>,
    /// The flight controller's interface: `leeway` (setpoints; the measured wind) or
    /// `ardupilot-blimp` (ArduPilot Blimp's RC overrides in VELOCITY, which the SITL holds as
    /// a ground velocity; no wind measurement, the decisions fly the designated wind).
    #[arg(long, default_value = "leeway")]
    pub fc_profile: FcProfile,
    /// The flight controller reports no wind (`leeway-sitl --no-wind-report`): the
    /// decisions fly the companion's estimate (designated until it is ready) instead of the
    /// measured wind. `--fc-profile leeway`, fixed plans only.
    #[arg(long)]
    pub no_wind_report: bool,
    /// `--fc-profile ardupilot-blimp`: command the surge alone (pitch = surge, roll 0)
    /// instead of the ground velocity the paper's airship would have in the decisions' wind
    /// (`leeway fly`'s default, `wind_feed_forward`).
    #[arg(long)]
    pub no_wind_feed_forward: bool,
    /// Fly without the terrain look-ahead and clearance guard (`leeway fly
    /// --no-terrain-guard`): the paper's pilot, for reproducing its results.
    #[arg(long)]
    pub no_terrain_guard: bool,
    /// How the measured wind reaches the decisions (`leeway fly`'s config key `air_data`):
    /// `off` (default, the paper's: trusted whole), `calibrate` (the in-flight air-data
    /// calibration's wind, the surge setpoints corrected by its surge bias) or `weigh`
    /// (calibrated, the difference to the designated wind trusted only beyond its
    /// uncertainty). `--fc-profile leeway` with the wind reported only.
    #[arg(long, default_value = "off")]
    pub air_data: AirDataUse,
    /// Each flight first flies the calibration manoeuvre (`leeway fly --calibrate`: squares
    /// of reciprocal legs near the start until the air-data bias is known, then back to the
    /// start); its time limit (420 s) is added to --max-time, so the mission has the same.
    /// Needs --air-data calibrate or weigh.
    #[arg(long)]
    pub calibrate: bool,
    /// The leeway-sitl binary (default: beside this one, or $LEEWAY_SITL).
    #[arg(long)]
    pub sitl: Option<PathBuf>,
    /// The SITL's base vehicle: a preset (`default`, `realistic`) or a parameter file.
    #[arg(long, default_value = crate::eval::job::DEFAULT_VEHICLE)]
    pub vehicle: String,
    /// Learning modes, comma-separated: `fixed` (the policy as planned), `learning` (the
    /// same policy learning the free-stream wind in exposed cells and replanning with it,
    /// `wind::learning`'s default settings; in-process only).
    #[arg(long, value_delimiter = ',', default_value = "fixed", value_parser = learning_word)]
    pub learn: Vec<bool>,
    /// A vehicle variant (repeatable; each flies the whole matrix):
    /// `[LABEL:]KEY=VALUE[;KEY=VALUE...]` overrides of the base vehicle's parameters, or
    /// `LABEL:` for the base vehicle itself.
    #[arg(long)]
    pub vary: Vec<Variant>,
    /// Fly only shard K of N (K from 0) of the matrix, the cases whose number is K modulo N,
    /// and write `-o DIR` as a shard directory for `leeway eval merge` (docs/campaigns.md).
    /// In-process only.
    #[arg(long)]
    pub shard: Option<Shard>,
}

/// Run an evaluation ([`crate::eval::run::run`]) of the checked `args`; `line` is the
/// command line that `command.txt` and the table hold.
pub fn run(args: &EvalArgs, line: &CommandLine) -> Result<EvalReport, EvalError> {
    crate::eval::run::run(settings(args)?, line)
}

/// Check everything that can be checked before planning or flying. The flags' own values are
/// typed by clap already; what is left are the rules that involve the mission, the file
/// system or several flags.
pub fn settings(args: &EvalArgs) -> Result<Settings, EvalError> {
    let mission = crate::mission::load(&args.mission).map_err(|source| EvalError::Mission {
        path: args.mission.clone(),
        source: Box::new(source),
    })?;
    let starts = starts(args, &mission)?;
    let winds: Vec<PlanningWind> = if args.winds.is_empty() {
        vec![mission.planning_wind()]
    } else {
        args.winds.clone()
    };
    no_repeats(&starts, &winds, &args.rule)?;
    check_learning(args)?;
    check_interface(args)?;
    check_truth(&args.truth)?;
    check_numbers(args)?;
    let variants = variants(args)?;
    if args.shard.is_some() && args.via == Via::Udp {
        return Err(EvalError::Value {
            name: "shard",
            why: "shards are flown only --via inprocess (the UDP flights are one at a time, to measure the daemon)".into(),
        });
    }
    Ok(Settings {
        mission_path: args.mission.clone(),
        mission,
        matrix: Matrix {
            starts,
            winds,
            rules: args.rule.clone(),
            learning: args.learn.clone(),
            seeds: args.seeds,
            jitter_m: args.jitter,
            variants,
        },
        truth: args.truth.clone(),
        rate_source: args.rate_source.unwrap_or(RateSource::Target),
        fc_profile: args.fc_profile,
        wind_report: !args.no_wind_report,
        wind_feed_forward: !args.no_wind_feed_forward,
        terrain_guard: !args.no_terrain_guard,
        air_data: args.air_data,
        calibrate: args.calibrate,
        max_time_s: args.max_time,
        jobs: args
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        out: args.output.clone(),
        via: args.via,
        sitl: args
            .sitl
            .clone()
            .unwrap_or_else(crate::harness::default_sitl),
        vehicle: args.vehicle.clone(),
        shard: args.shard,
    })
}

/// `--learn`'s words: `fixed` (false) or `learning` (true), spaces around them ignored.
fn learning_word(word: &str) -> Result<bool, String> {
    match word.trim() {
        "fixed" => Ok(false),
        "learning" => Ok(true),
        _ => Err("expected `fixed` or `learning`".into()),
    }
}

/// A comma-separated list's item parsed by its type, spaces around it ignored.
fn trimmed<T: std::str::FromStr>(word: &str) -> Result<T, T::Err> {
    word.trim().parse()
}

/// The start points flown: `--starts` (each one the mission's) or all of the mission's.
fn starts(args: &EvalArgs, mission: &Mission) -> Result<Vec<String>, EvalError> {
    let starts: Vec<String> = if args.starts.is_empty() {
        mission.starts.iter().map(|s| s.name.clone()).collect()
    } else {
        args.starts.iter().map(|s| s.trim().to_string()).collect()
    };
    if let Some(s) = starts.iter().find(|s| mission.start(s).is_none()) {
        let known: Vec<&str> = mission.starts.iter().map(|s| s.name.as_str()).collect();
        return Err(EvalError::Start {
            given: s.clone(),
            known: if known.is_empty() {
                "none".into()
            } else {
                known.join(", ")
            },
        });
    }
    if starts.is_empty() {
        return Err(EvalError::Value {
            name: "starts",
            why: "the mission has no start points".into(),
        });
    }
    Ok(starts)
}

/// No start, planning wind or rule listed twice (its rows would be flown twice).
fn no_repeats(starts: &[String], winds: &[PlanningWind], rules: &[Rule]) -> Result<(), EvalError> {
    for (name, list) in [
        ("starts", starts.to_vec()),
        ("winds", winds.iter().map(|w| w.to_string()).collect()),
        ("rule", rules.iter().map(|r| r.to_string()).collect()),
    ] {
        let mut sorted = list.clone();
        sorted.sort();
        sorted.dedup();
        if sorted.len() != list.len() {
            return Err(EvalError::Value {
                name,
                why: format!("lists a value twice: {}", list.join(", ")),
            });
        }
    }
    Ok(())
}

/// `--learn`: each mode at most once, learning flights in-process with the leeway profile.
fn check_learning(args: &EvalArgs) -> Result<(), EvalError> {
    let learning = &args.learn;
    if learning.is_empty()
        || learning.iter().filter(|l| **l).count() > 1
        || learning.iter().filter(|l| !**l).count() > 1
    {
        let words: Vec<&str> = learning
            .iter()
            .map(|&l| if l { "learning" } else { "fixed" })
            .collect();
        return Err(EvalError::Value {
            name: "learn",
            why: format!(
                "expected `fixed`, `learning` or both, once each: {}",
                words.join(",")
            ),
        });
    }
    if learning.contains(&true) && args.via == Via::Udp {
        return Err(EvalError::Value {
            name: "learn",
            why: "learning flights are flown only --via inprocess (the daemon learns on its own: `leeway fly`, LW_LEARN)".into(),
        });
    }
    if learning.contains(&true) && args.fc_profile != FcProfile::Leeway {
        return Err(EvalError::Value {
            name: "learn",
            why: "learning flights fly only --fc-profile leeway".into(),
        });
    }
    Ok(())
}

/// The flight-controller interface's flags: each only with the profile and the wind that
/// give it a meaning.
fn check_interface(args: &EvalArgs) -> Result<(), EvalError> {
    let leeway = args.fc_profile == FcProfile::Leeway;
    if args.no_wind_report && (args.learn.contains(&true) || !leeway) {
        return Err(EvalError::Value {
            name: "no-wind-report",
            why: "the companion's estimate is flown only by --fc-profile leeway with fixed plans (learning needs the measured wind; ardupilot-blimp flies the designated wind anyway)".into(),
        });
    }
    if args.air_data.calibrates() && (!leeway || args.no_wind_report) {
        return Err(EvalError::Value {
            name: "air-data",
            why: "the air-data calibration needs the wind measured against the air: --fc-profile leeway with the wind reported (ardupilot-blimp flies the designated wind, --no-wind-report the companion's filtered estimate)".into(),
        });
    }
    if args.calibrate && !args.air_data.calibrates() {
        return Err(EvalError::Value {
            name: "calibrate",
            why: "the manoeuvre feeds the air-data calibration, which --air-data off does not use: give --air-data calibrate or weigh".into(),
        });
    }
    if args.no_wind_feed_forward && args.fc_profile != FcProfile::ArdupilotBlimp {
        return Err(EvalError::Value {
            name: "no-wind-feed-forward",
            why: "the wind is fed forward only by --fc-profile ardupilot-blimp (leeway's interface commands an airspeed)".into(),
        });
    }
    Ok(())
}

/// The numbers and names whose range clap does not know: the jitter, the time limit, the
/// worker count, the vehicle.
fn check_numbers(args: &EvalArgs) -> Result<(), EvalError> {
    if !(args.jitter.is_finite() && args.jitter >= 0.0) {
        return Err(EvalError::Value {
            name: "jitter",
            why: format!(
                "expected a non-negative number of metres, got {}",
                args.jitter
            ),
        });
    }
    if !(args.max_time.is_finite() && args.max_time > 0.0) {
        return Err(EvalError::Value {
            name: "max-time",
            why: format!(
                "expected a positive number of seconds, got {}",
                args.max_time
            ),
        });
    }
    if args.vehicle.trim().is_empty() {
        return Err(EvalError::Value {
            name: "vehicle",
            why: "expected a preset name (`default`, `realistic`) or a parameter file".into(),
        });
    }
    if args.jobs == Some(0) {
        return Err(EvalError::Value {
            name: "jobs",
            why: "expected at least 1".into(),
        });
    }
    Ok(())
}

/// The vehicle variants flown (`--vary`, or the base vehicle alone), each label once, and
/// in-process only unless it is the default vehicle alone.
fn variants(args: &EvalArgs) -> Result<Vec<Variant>, EvalError> {
    let variants: Vec<Variant> = if args.vary.is_empty() {
        vec![Variant {
            label: args.vehicle.clone(),
            vary: Vec::new(),
        }]
    } else {
        args.vary.clone()
    };
    let mut labels: Vec<&str> = variants.iter().map(|v| v.label.as_str()).collect();
    labels.sort_unstable();
    if let Some(w) = labels.windows(2).find(|w| w[0] == w[1]) {
        return Err(EvalError::Value {
            name: "vary",
            why: format!("the label `{}` is used twice", w[0]),
        });
    }
    let varied = args.vehicle != crate::eval::job::DEFAULT_VEHICLE
        || variants.iter().any(|v| !v.vary.is_empty())
        || variants.len() > 1;
    if varied && args.via == Via::Udp {
        return Err(EvalError::Value {
            name: "vary",
            why: "vehicle variants (--vehicle, --vary) are flown only --via inprocess".into(),
        });
    }
    Ok(variants)
}

/// The truth wind's field file, for `field:`, one that exists (the SITL reads it in full
/// when it loads it).
fn check_truth(truth: &TruthWind) -> Result<(), EvalError> {
    match truth.field_path() {
        Some(path) if !path.is_file() => Err(EvalError::Truth {
            given: truth.to_string(),
            why: format!("no such wind field file `{}`", path.display()),
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        eval: EvalArgs,
    }

    fn settings_of(extra: &[&str]) -> Result<Settings, EvalError> {
        let mission = concat!(env!("CARGO_MANIFEST_DIR"), "/mission/paper-hills.toml");
        let mut argv = vec![
            "eval",
            mission,
            "--winds",
            "uniform:0",
            "--truth",
            "uniform:0",
            "-o",
            "unused",
        ];
        argv.extend_from_slice(extra);
        settings(&Cli::try_parse_from(argv).expect("arguments").eval)
    }

    /// clap's error for arguments it refuses.
    fn refused(extra: &[&str]) -> String {
        let mut argv = vec!["eval", "m", "--truth", "uniform:0", "-o", "o"];
        argv.extend_from_slice(extra);
        Cli::try_parse_from(argv).err().unwrap().to_string()
    }

    /// Without `--rate-source` a table flies the decision yaw rate `leeway fly` would for the
    /// profile (before this, `ardupilot-blimp` tables flew `target` while the daemon flies
    /// `measured`); the flag still wins, and a bad word is named.
    #[test]
    fn the_decision_yaw_rate_is_the_daemons_unless_given() {
        let rate = |extra: &[&str]| settings_of(extra).map(|s| s.rate_source);
        assert_eq!(rate(&[]).unwrap(), RateSource::Target);
        assert_eq!(
            rate(&["--fc-profile", "ardupilot-blimp"]).unwrap(),
            RateSource::Target
        );
        assert_eq!(
            rate(&[
                "--fc-profile",
                "ardupilot-blimp",
                "--rate-source",
                "measured"
            ])
            .unwrap(),
            RateSource::Measured
        );
        assert_eq!(
            rate(&["--rate-source", "measured"]).unwrap(),
            RateSource::Measured
        );
        let e = refused(&["--rate-source", "guess"]);
        assert!(e.contains("'guess' for '--rate-source"), "{e}");
        assert!(e.contains("\"target\" or \"measured\""), "{e}");
    }

    /// A field file is a planning wind of the matrix beside the rules (its row named as
    /// given, its policy file by the file's stem); `field:` without a path is refused.
    #[test]
    fn a_field_file_is_a_planning_wind_row() {
        let s = settings_of(&["--winds", "field:mission/paper-hills-cfd.vtk"]).unwrap();
        let names: Vec<String> = s.matrix.winds.iter().map(|w| w.to_string()).collect();
        assert_eq!(names, ["uniform:0:0", "field:mission/paper-hills-cfd.vtk"]);
        assert_eq!(s.matrix.winds[1].slug(), "field_paper-hills-cfd");
        let e = refused(&["--winds", "field:"]);
        assert!(e.contains("'field:' for '--winds"), "{e}");
    }
}
