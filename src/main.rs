//! The `leeway` command line: check, plan, inspect, plot, demo, eval.
//!
//! Exit codes: 0 success, 1 runtime failure (I/O, a corrupt policy, no convergence), 2 bad
//! input (a mission file, a wind rule, an option or an output name that cannot be used).
//! Errors print their whole chain. Command logic lives in `leeway::cli`; this file parses
//! arguments, loads files and prints.

use anyhow::Context;
use clap::{Parser, Subcommand};
use leeway::cli;
use leeway::mdp::solve::{Scheme, SolverSettings, SweepOrder, Values, DEFAULT_MAX_SWEEPS};
use leeway::mdp::{MissionTables, Problem};
use leeway::mission::budget::parse_bytes;
use leeway::mission::{self, Mission, MissionError};
use leeway::plot::{self, PlotError};
use leeway::policy::{self, Probe};
use leeway::wind::gridded::PlanningWind;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "leeway",
    version,
    about = "MDP guidance for an under-actuated blimp in terrain-disturbed wind"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// `--wind KIND:SPEED[:TOWARDS_DEG]`, shared by every command that designates a wind.
#[derive(clap::Args, Clone)]
struct WindArg {
    /// Designate this wind instead of the mission's, e.g. `uniform:0.2` or `terrain:0.4:90`
    /// (KIND:SPEED[:TOWARDS_DEG], direction the air moves towards, degrees from north), or
    /// `field:FILE`, a VTK wind field (a CFD run) sampled as it is.
    #[arg(long)]
    wind: Option<String>,
}

impl WindArg {
    /// A designation rule or a wind field file.
    fn planning(&self) -> anyhow::Result<Option<PlanningWind>> {
        self.wind
            .as_deref()
            .map(|w| {
                w.parse::<PlanningWind>()
                    .with_context(|| format!("--wind {w:?}"))
            })
            .transpose()
    }
}

#[derive(clap::Args)]
struct DemoArgs {
    /// Where to write the policy and the figures.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// The mission to plan and fly.
    #[arg(long, default_value = "mission/paper-hills.toml")]
    mission: PathBuf,
    /// The start point to fly from.
    #[arg(long, default_value = "I")]
    start: String,
    /// The SITL's actual wind: uniform:SPEED[:TOWARDS], analytic:SPEED[:TOWARDS] or field:PATH.
    #[arg(long, default_value = "analytic:0.4")]
    truth: leeway::wind::truth::TruthWind,
    /// How many times faster than real time the SITL runs.
    #[arg(long, default_value_t = 50.0)]
    speedup: f64,
    /// Give up after this many seconds of vehicle time.
    #[arg(long, default_value_t = 1200.0)]
    max_time: f64,
    /// The leeway-sitl binary (default: beside this one, or $LEEWAY_SITL).
    #[arg(long)]
    sitl: Option<PathBuf>,
    /// Plan and draw only; do not fly.
    #[arg(long)]
    no_fly: bool,
}

/// `leeway eval ARGS` or `leeway eval merge DIR... -o OUT`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct EvalCommand {
    #[command(subcommand)]
    then: Option<EvalThen>,
    #[command(flatten)]
    run: Option<cli::eval::EvalArgs>,
}

#[derive(Subcommand)]
enum EvalThen {
    /// Join the shard directories of one campaign (`leeway eval ... --shard K/N -o DIR`) into
    /// the files the run without `--shard` writes, byte for byte (docs/campaigns.md).
    Merge(cli::eval::MergeArgs),
}

#[derive(Subcommand)]
enum Command {
    /// The README's main job: plan the paper mission, fly it in the bundled SITL through the
    /// daemon over UDP, print the result and draw the track.
    Demo(DemoArgs),
    /// The paper's experiment: plan each planning wind, fly every (start x wind x rule x
    /// seed) in the SITL, write the table, per-flight results and figures.
    Eval(Box<EvalCommand>),
    /// Validate a mission file and print a one-screen summary.
    Check {
        /// The mission file (TOML, see mission/README.md), or a vehicle file (`leeway
        /// identify -o`, a file whose only table is `[vehicle]`).
        mission: PathBuf,
        #[command(flatten)]
        wind: WindArg,
        /// Instead of the summary, print the terrain's height at each point of this CSV (a
        /// header naming `x` and `y`, local metres) as CSV `x,y,height_m`, as the planner
        /// reads the ground (a raster resampled onto the local frame).
        #[arg(long, value_name = "POINTS.csv")]
        heights: Option<PathBuf>,
        /// The memory budget planning may use: bytes, or a number with K, M, G or T (powers
        /// of 1024). A mission whose plan needs more is refused (exit 2) naming the keys.
        #[arg(long, value_name = "BYTES", default_value = "4G", value_parser = parse_bytes)]
        max_memory: u64,
        /// The number type the plan would store its values in (as `plan --values`): the
        /// budget counts its bytes.
        #[arg(long, default_value = "f64", value_name = "f64|f32")]
        values: Values,
    },
    /// Build the MDP of a mission, solve it by value iteration, write the policy file.
    Plan {
        /// The mission file (TOML).
        mission: PathBuf,
        #[command(flatten)]
        wind: WindArg,
        /// Where to write the policy (atomically).
        #[arg(short, long)]
        output: PathBuf,
        /// A vehicle file (`leeway identify -o`): its keys replace the mission's `[vehicle]`
        /// keys and its held yaw rates narrow the rate axis.
        #[arg(long, value_name = "VEHICLE.toml")]
        vehicle: Option<PathBuf>,
        /// Plan with the vehicle file's identified yaw-rate lag (`yaw_lag_s`) in the
        /// displacement model: the yaw rate follows each action's ramp through a first-order
        /// lag instead of being the ramp (the paper's eqs. 6-10, the default).
        #[arg(long, requires = "vehicle")]
        yaw_lag: bool,
        /// Plan with the vehicle file's identified sway (`sway_per_yaw_rate`) in the
        /// displacement model: the hull slides sideways in proportion to its yaw rate
        /// instead of moving along its heading (the paper's eqs. 7-8, the default).
        #[arg(long, requires = "vehicle")]
        sway: bool,
        /// Use plain Jacobi sweeps instead of block Gauss-Seidel (same fixed point).
        #[arg(long)]
        jacobi: bool,
        /// At most this many Gauss-Seidel blocks of x rows (parallel work units).
        #[arg(long, default_value_t = 4)]
        blocks: u32,
        /// Give up after this many sweeps.
        #[arg(long, default_value_t = DEFAULT_MAX_SWEEPS)]
        max_sweeps: u32,
        /// The number type the sweeps store the values in: f64 (the default) or f32 (half
        /// the solver's memory, values within 1e-4 of f64's); the policy file records it.
        #[arg(long, default_value = "f64", value_name = "f64|f32")]
        values: Values,
        /// The order of a Gauss-Seidel sweep: alternating (forward, then backward; the
        /// default) or from-goal (outward from the goal every sweep: fewer sweeps to the same
        /// fixed point); the policy file records it.
        #[arg(
            long,
            default_value = "alternating",
            value_name = "alternating|from-goal",
            conflicts_with = "jacobi"
        )]
        sweep: SweepOrder,
        /// The memory budget planning may use (as for `check`): checked before anything is
        /// allocated.
        #[arg(long, value_name = "BYTES", default_value = "4G", value_parser = parse_bytes)]
        max_memory: u64,
    },
    /// Read policy files.
    Policy {
        #[command(subcommand)]
        command: PolicyCommand,
    },
    /// Look inside the MDP of a mission.
    Mdp {
        #[command(subcommand)]
        command: MdpCommand,
    },
    /// The companion daemon: fly a policy through a MAVLink flight controller.
    Fly(Box<cli::fly::FlyArgs>),
    /// Draw figures.
    Plot {
        #[command(subcommand)]
        figure: PlotCommand,
    },
    /// The planner's vehicle keys identified from tlogs of the airship's flights (α, the yaw
    /// rates it holds each way, the yaw and surge lags, v_x0, the climb it holds, a_h), each
    /// with its 95 % interval and residual, or why the logs do not show it.
    Identify {
        /// Tlogs of flights flown through `leeway fly` (its --tlog, or a ground station's).
        #[arg(required = true)]
        logs: Vec<PathBuf>,
        /// Write the identified keys as a vehicle file (atomically), for `leeway plan
        /// --vehicle` or a mission's `[vehicle] include`.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// A flight-controller parameter the log lacks, `NAME=VALUE` (repeatable): a log of
        /// the ardupilot-blimp profile is read through its sticks' scaling (`RCMAP_*`,
        /// `FLTMODE_CH`, `RCn_MIN/MAX/TRIM/DZ/REVERSED`, `MAX_VEL_YAW/XY/Z`), taken from
        /// the log's PARAM_VALUEs first.
        #[arg(long = "fc-param", value_name = "NAME=VALUE", value_parser = leeway::identify::sticks::parse_param)]
        fc_params: Vec<(String, f32)>,
    },
    /// The mission area, designated wind, greedy actions and a flown track as GeoJSON
    /// (WGS84 lon/lat, RFC 7946) for QGIS or Google Earth; the mission needs a [site].
    Export {
        /// The mission file.
        mission: PathBuf,
        /// A policy planned for it: its designated wind and greedy actions are exported
        /// (without: the mission's own designated wind, no actions).
        #[arg(long)]
        policy: Option<PathBuf>,
        /// A flown track: a .tlog (LOCAL_POSITION_NED) or a .csv (x, y or x_m, y_m columns).
        #[arg(long)]
        track: Option<PathBuf>,
        /// Heading of the action slice, degrees (default: the first start's heading).
        #[arg(long, allow_hyphen_values = true)]
        psi: Option<f64>,
        /// Yaw rate of the action slice, degrees per second.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        rate: f64,
        /// Output file (GeoJSON), written atomically.
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Subcommand)]
enum PolicyCommand {
    /// Grid, parameters, convergence, mission digest, and values at given points.
    Info {
        policy: PathBuf,
        /// A point `x,y,heading_deg[,rate_deg_s]` to report V and the action at (repeatable).
        #[arg(long = "at", allow_hyphen_values = true)]
        at: Vec<String>,
        /// Check the policy against this mission (digest) and report its start points too.
        #[arg(long)]
        mission: Option<PathBuf>,
    },
    /// Export the values and actions, one row per state in state-index order.
    Export {
        policy: PathBuf,
        /// CSV with header `ix,iy,ipsi,irate,value,action`.
        #[arg(long, required = true)]
        csv: bool,
        /// Write to this file (atomically) instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// What a ground-station map needs (terrain lattice, designated wind, displacements), as
    /// JSON (`leeway-gcs --map-data`).
    Map {
        policy: PathBuf,
        /// The mission the policy was planned for (its terrain; the digest is checked).
        #[arg(long)]
        mission: PathBuf,
        /// Write to this file (atomically) instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum MdpCommand {
    /// The displacement, climb angles and every successor of one (state, action).
    Inspect {
        mission: PathBuf,
        /// Cell indices `ix,iy,ipsi,irate`.
        #[arg(long)]
        state: String,
        /// -1, 0 or +1.
        #[arg(long, allow_hyphen_values = true)]
        action: String,
        #[command(flatten)]
        wind: WindArg,
    },
}

#[derive(Subcommand)]
enum PlotCommand {
    /// The designated planning wind over the terrain (the paper's Fig. 8).
    Wind {
        /// The mission file.
        mission: PathBuf,
        #[command(flatten)]
        wind: WindArg,
        /// Output file, `.png` or `.svg`.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Value heat map and greedy action per x-y cell for one heading and yaw rate.
    Policy {
        /// The policy file.
        policy: PathBuf,
        /// The mission it was planned for (its terrain is drawn; the digest is checked).
        #[arg(long)]
        mission: PathBuf,
        /// Heading, degrees (its ψ cell is drawn).
        #[arg(long, allow_hyphen_values = true)]
        psi: f64,
        /// Yaw rate, degrees per second (its ψ̇ cell is drawn).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        rate: f64,
        /// Output file, `.png` or `.svg`.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// A flown track (a CSV with `x` and `y` columns, local NED metres) over the mission.
    Track {
        /// The mission file.
        mission: PathBuf,
        /// The track: a header row naming its columns, then one row per point.
        #[arg(long)]
        csv: PathBuf,
        /// The track's label in the legend.
        #[arg(long, default_value = "flown")]
        label: String,
        /// Output file, `.png` or `.svg`.
        #[arg(short, long)]
        output: PathBuf,
    },
}

/// The log's hand-off to its stderr thread (`leeway::handoff`): a log line never blocks the
/// daemon's control loop, even when stderr is a pipe nobody reads.
static LOG: std::sync::OnceLock<leeway::handoff::Handoff> = std::sync::OnceLock::new();

/// Let the log thread write what is queued (bounded: a stuck stderr is given up on).
fn flush_log() {
    if let Some(h) = LOG.get() {
        h.flush(std::time::Duration::from_secs(2));
    }
}

fn log_writer() -> tracing_subscriber::fmt::writer::BoxMakeWriter {
    use tracing_subscriber::fmt::writer::BoxMakeWriter;
    match leeway::handoff::spawn(std::io::stderr(), 4096, "log") {
        Ok((h, _worker)) => {
            let _ = LOG.set(h.clone());
            BoxMakeWriter::new(leeway::handoff::LogWriter(h))
        }
        Err(_) => BoxMakeWriter::new(std::io::stderr),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let filter = || {
        tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"))
    };
    if log_json(&cli) {
        tracing_subscriber::fmt()
            .json()
            .with_env_filter(filter())
            .with_writer(log_writer())
            .init();
    } else {
        tracing_subscriber::fmt()
            .with_env_filter(filter())
            .with_writer(log_writer())
            .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
            .init();
    }
    let result = run(cli);
    flush_log();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            print_chain(&e);
            ExitCode::from(exit_code(&e))
        }
    }
}

/// `leeway fly --log-format json` (or `log_format = "json"` in its config file).
fn log_json(cli: &Cli) -> bool {
    let Command::Fly(args) = &cli.command else {
        return false;
    };
    let file = args
        .config
        .as_deref()
        .and_then(|p| leeway::daemon::config::read_file(p).ok())
        .and_then(|c| c.log_format);
    args.log_format.or(file) == Some(leeway::daemon::config::LogFormat::Json)
}

fn fly(args: &cli::fly::FlyArgs) -> anyhow::Result<()> {
    let config = args.config()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let summary = runtime
        .block_on(async { cli::fly::fly(&config, leeway::daemon::shutdown_signal()).await })?;
    flush_log();
    eprintln!(
        "leeway fly: stopped ({}); {} decisions, {} setpoints, {}, {} telemetry instants superseded",
        summary.phase,
        summary.decisions.len(),
        summary.setpoints_sent,
        summary.dropped,
        summary.telemetry_superseded
    );
    eprintln!("{}", leeway::daemon::stats_line("fc", &summary.fc_stats));
    eprintln!("{}", leeway::daemon::stats_line("gcs", &summary.gcs_stats));
    Ok(())
}

/// Hand the parsed command line to its subcommand.
fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Fly(args) => fly(&args),
        Command::Demo(args) => demo(&args),
        Command::Eval(args) => match (args.then, args.run) {
            (Some(EvalThen::Merge(m)), _) => eval_merge(&m),
            (None, Some(run)) => eval(&run),
            (None, None) => anyhow::bail!("leeway eval: give a mission, or `merge DIR... -o OUT`"),
        },
        Command::Identify {
            logs,
            output,
            fc_params,
        } => identify_command(&logs, output, fc_params),
        Command::Export {
            mission,
            policy,
            track,
            psi,
            rate,
            output,
        } => export_command(
            &mission,
            policy.as_deref(),
            track.as_deref(),
            (psi, rate),
            &output,
        ),
        Command::Check {
            mission,
            wind,
            heights,
            max_memory,
            values,
        } => check_command(&mission, &wind, heights, max_memory, values),
        Command::Plan {
            mission,
            wind,
            output,
            vehicle,
            yaw_lag,
            sway,
            jacobi,
            blocks,
            max_sweeps,
            values,
            sweep,
            max_memory,
        } => {
            let planning = wind.planning()?;
            let m = mission::load_within(&mission, max_memory)?;
            let m = match &vehicle {
                Some(v) => {
                    let file = mission::vehicle_file::load(v)?;
                    let m = file.apply_with(m, v, yaw_lag)?;
                    if sway {
                        file.select_sway(m, v)?
                    } else {
                        m
                    }
                }
                None => m,
            };
            let scheme = if jacobi {
                Scheme::Jacobi
            } else {
                Scheme::GaussSeidel { blocks }
            };
            let settings = plan_settings(m.rewards.epsilon, scheme, max_sweeps, (values, sweep));
            leeway::planning::budget(&m, &mission, planning.as_ref(), &settings, max_memory)?;
            let planned = plan(&m, planning.as_ref(), settings, &output);
            planned.with_context(|| format!("planning {}", mission.display()))?;
            Ok(())
        }
        Command::Policy { command } => policy_command(command),
        Command::Mdp { command } => mdp_command(command),
        Command::Plot { figure } => plot_command(figure),
    }
}

/// `leeway identify LOG...`: the vehicle identified from the flight logs, written as a
/// vehicle file with `-o`.
fn identify_command(
    logs: &[PathBuf],
    output: Option<PathBuf>,
    fc_params: Vec<(String, f32)>,
) -> anyhow::Result<()> {
    let stated = fc_params.into_iter().collect();
    let identified = cli::identify::identify(logs, &stated)?;
    println!("{identified}");
    if let Some(path) = output {
        cli::identify::write(&path, &identified.vehicle_file(), logs)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// `leeway export MISSION`: the mission (and a policy's slice at `(psi, rate)`, a flown
/// track) as GeoJSON.
fn export_command(
    mission: &Path,
    policy: Option<&Path>,
    track: Option<&Path>,
    (psi, rate): (Option<f64>, f64),
    output: &Path,
) -> anyhow::Result<()> {
    let m = mission::load(mission)?;
    let p = match policy {
        Some(path) => Some(
            policy::load(path, Some(&m.canonical_digest()))
                .with_context(|| format!("reading {}", path.display()))?,
        ),
        None => None,
    };
    let flown = track
        .map(|t| cli::export::read_track(t, m.site.as_ref()))
        .transpose()?;
    let track = track.zip(flown.as_ref());
    let text = cli::export::export(&m, mission, p.as_ref(), psi, rate, track)?;
    cli::export::write(output, &text)?;
    println!("wrote {}", output.display());
    Ok(())
}

/// `leeway check MISSION` (or a vehicle file): its summary and planning budget, or the
/// terrain's heights at `--heights` points.
fn check_command(
    mission: &Path,
    wind: &WindArg,
    heights: Option<PathBuf>,
    max_memory: u64,
    values: Values,
) -> anyhow::Result<()> {
    if mission::vehicle_file::is_vehicle_file(mission) {
        let v = mission::vehicle_file::load(mission)?;
        print!("{}", v.summary(mission));
        return Ok(());
    }
    let wind = wind.planning()?;
    let m = mission::load_within(mission, max_memory)?;
    let settings = SolverSettings {
        values,
        ..SolverSettings::new(m.rewards.epsilon)
    };
    let budget = leeway::planning::budget(&m, mission, wind.as_ref(), &settings, max_memory)?;
    match heights {
        Some(points) => print!("{}", cli::heights::heights(&m.terrain, &points)?),
        None => {
            print!("{}", cli::check::summary(&m, mission, wind.as_ref()));
            print!("budget\n{}", budget.table(max_memory));
        }
    }
    Ok(())
}

/// `leeway policy info | export | map`.
fn policy_command(command: PolicyCommand) -> anyhow::Result<()> {
    match command {
        PolicyCommand::Info {
            policy: path,
            at,
            mission,
        } => {
            let mut probes = at
                .iter()
                .map(|a| cli::policy::parse_probe(a))
                .collect::<Result<Vec<_>, _>>()?;
            let digest = match &mission {
                Some(m) => {
                    let m = mission::load(m)?;
                    probes.splice(0..0, start_probes(&m));
                    Some(m.canonical_digest())
                }
                None => None,
            };
            let p = policy::load(&path, digest.as_ref())
                .with_context(|| format!("reading {}", path.display()))?;
            print!("{}", policy::info(&p, &probes));
            Ok(())
        }
        PolicyCommand::Export {
            policy,
            csv: _,
            output,
        } => {
            cli::policy::export_csv(&policy, output.as_deref(), &mut std::io::stdout().lock())?;
            Ok(())
        }
        PolicyCommand::Map {
            policy: path,
            mission,
            output,
        } => {
            let m = mission::load(&mission)?;
            let p = policy::load(&path, Some(&m.canonical_digest()))
                .with_context(|| format!("reading {}", path.display()))?;
            let text = cli::gcs_map::map_document(&m, &p).to_string();
            match output {
                Some(o) => leeway::atomic_file::write(&o, text.as_bytes())
                    .with_context(|| format!("writing {}", o.display()))?,
                None => println!("{text}"),
            }
            Ok(())
        }
    }
}

/// `leeway mdp inspect`.
fn mdp_command(command: MdpCommand) -> anyhow::Result<()> {
    let MdpCommand::Inspect {
        mission,
        state,
        action,
        wind,
    } = command;
    let wind = wind.planning()?;
    let m = mission::load(&mission)?;
    let action = cli::inspect::parse_action(&action)?;
    let own = m.planning_wind();
    match wind.as_ref().unwrap_or(&own) {
        PlanningWind::Rule(rule) => {
            let tables = MissionTables::new(&m, Some(rule))?;
            let problem = Problem::from_mission(&m, &tables)?;
            let cell = cli::inspect::parse_state(&state, &problem.grid)?;
            print!("{}", cli::inspect::inspect(&problem, cell, action)?);
        }
        PlanningWind::Field(file) => {
            let cells = leeway::planning::read_field_wind(file, &m)?;
            let blocked = m.obstacle_cells();
            let problem = leeway::planning::field_problem(&m, &cells, &blocked)?;
            let cell = cli::inspect::parse_state(&state, &problem.grid)?;
            print!("{}", cli::inspect::inspect(&problem, cell, action)?);
        }
    }
    Ok(())
}

/// `leeway plot wind | policy | track`.
fn plot_command(figure: PlotCommand) -> anyhow::Result<()> {
    match figure {
        PlotCommand::Wind {
            mission,
            wind,
            output,
        } => {
            let wind = wind.planning()?;
            let m = mission::load(&mission)?;
            plot_wind(&m, wind.as_ref(), &output)
                .with_context(|| format!("plotting the wind of {}", mission.display()))
        }
        PlotCommand::Policy {
            policy: path,
            mission,
            psi,
            rate,
            output,
        } => {
            let m = mission::load(&mission)?;
            let p = policy::load(&path, Some(&m.canonical_digest()))
                .with_context(|| format!("reading {}", path.display()))?;
            cli::plot_policy::plot(&p, &m, psi, rate, &output)?;
            println!("wrote {}", output.display());
            Ok(())
        }
        PlotCommand::Track {
            mission,
            csv,
            label,
            output,
        } => {
            let m = mission::load(&mission)?;
            cli::plot_track::plot(&m, &csv, &label, &output)?;
            println!("wrote {}", output.display());
            Ok(())
        }
    }
}

/// The mission's start points as probes for `policy info`.
fn start_probes(m: &Mission) -> Vec<Probe> {
    m.starts
        .iter()
        .map(|s| Probe {
            name: s.name.clone(),
            x: s.x,
            y: s.y,
            heading_deg: s.heading_deg,
            rate_deg_s: 0.0,
        })
        .collect()
}

/// `leeway plan`'s solver settings: the mission's ε and the command line's solver.
fn plan_settings(
    epsilon: f64,
    scheme: Scheme,
    max_sweeps: u32,
    (values, order): (Values, SweepOrder),
) -> SolverSettings {
    SolverSettings {
        max_sweeps,
        scheme,
        values,
        order,
        ..SolverSettings::new(epsilon)
    }
}

/// Plan `m` under `wind` (its own planning wind when `None`: its rule or its field file)
/// with `settings`, write the policy, print the report and the start values.
fn plan(
    m: &Mission,
    wind: Option<&PlanningWind>,
    settings: SolverSettings,
    output: &Path,
) -> anyhow::Result<policy::Policy> {
    let own = m.planning_wind();
    let (p, report) = leeway::planning::plan_wind(
        m,
        wind.unwrap_or(&own),
        settings,
        output,
        leeway::planning::Progress::Auto,
    )?;
    println!("wrote {}", output.display());
    println!("{report}");
    print!("{}", policy::info(&p, &start_probes(m)));
    Ok(p)
}

fn plot_wind(m: &Mission, wind: Option<&PlanningWind>, output: &Path) -> anyhow::Result<()> {
    let own = m.planning_wind();
    let wind = wind.unwrap_or(&own);
    let field = leeway::planning::planning_cells(m, wind)?;
    let title = format!(
        "{}: designated wind {wind}, {} of {} cells calm",
        m.name,
        field.calm_cells(),
        m.grid.xy_len()
    );
    plot::plot_wind_titled(m, &field, Some(&title), output)?;
    println!("wrote {}", output.display());
    Ok(())
}

/// The main job on the bundled defaults: plan the mission's own wind (reusing a cached policy
/// whose digest and wind match), draw the designated wind and the policy at each start, then fly
/// one start in the SITL through the daemon and report what a ground station saw.
fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    let (out, mission_path) = (&args.out, &args.mission);
    let m = mission::load(mission_path)?;
    if m.start(&args.start).is_none() {
        anyhow::bail!(
            "--start {:?}: {} has no such start point",
            args.start,
            mission_path.display()
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let own = m.planning_wind();
    let policy_path = out.join(format!("{}-{}.policy", m.name, own.slug()));
    let p = match leeway::planning::cached(&policy_path, &m, &own) {
        Some(p) => {
            println!("using the cached policy {}", policy_path.display());
            print!("{}", policy::info(&p, &start_probes(&m)));
            p
        }
        None => plan(
            &m,
            None,
            SolverSettings::new(m.rewards.epsilon),
            &policy_path,
        )?,
    };
    plot_wind(&m, None, &out.join("wind.png"))?;
    for s in &m.starts {
        let path = out.join(format!("policy-{}.png", s.name));
        cli::plot_policy::plot(&p, &m, s.heading_deg, 0.0, &path)?;
        println!("wrote {}", path.display());
    }
    if args.no_fly {
        return Ok(());
    }
    let flight = leeway::harness::Flight {
        mission_path: mission_path.clone(),
        policy_path,
        start: args.start.clone(),
        truth: args.truth.clone(),
        speedup: args.speedup,
        max_time_s: args.max_time,
        sitl: args
            .sitl
            .clone()
            .unwrap_or_else(leeway::harness::default_sitl),
    };
    cli::demo::fly(&flight, &m, out)?;
    Ok(())
}

/// `leeway eval`: run, print the table and the throughput.
fn eval(args: &cli::eval::EvalArgs) -> anyhow::Result<()> {
    let argv: Vec<String> = std::env::args().collect();
    let r = cli::eval::run(args, &cli::eval::CommandLine::from_argv(&argv))?;
    if args.shard.is_some() {
        println!(
            "shard {}: {} flights in {:.1} s on {} worker(s), written to {}",
            args.shard.map_or_else(String::new, |s| s.to_string()),
            r.flights.len(),
            r.fly_wall_s,
            r.workers,
            args.output.display()
        );
        return Ok(());
    }
    print!("{}", leeway::eval::table::markdown(&r.rows));
    println!(
        "{} flights in {:.1} s on {} worker(s): {:.0} simulated flights per minute",
        r.flights.len(),
        r.fly_wall_s,
        r.workers,
        r.flights_per_minute()
    );
    println!("wrote {} files to {}", r.files.len(), args.output.display());
    Ok(())
}

/// `leeway eval merge`: join the shards, print the table.
fn eval_merge(args: &cli::eval::MergeArgs) -> anyhow::Result<()> {
    let r = cli::eval::merge::run(args)?;
    print!("{}", leeway::eval::table::markdown(&r.rows));
    println!(
        "merged {} shards, {} flights; wrote {} files to {}",
        args.shards.len(),
        r.flights.len(),
        r.files.len(),
        args.output.display()
    );
    Ok(())
}

/// Prints `error: ...` and each cause whose text the previous message does not already hold.
fn print_chain(e: &anyhow::Error) {
    let mut last = e.to_string();
    eprintln!("error: {last}");
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !last.contains(&text) {
            eprintln!("  caused by: {text}");
        }
        last = text;
    }
}

/// 2 for bad input anywhere in the chain, else 1.
fn exit_code(e: &anyhow::Error) -> u8 {
    let bad_input = e.chain().any(|c| {
        c.downcast_ref::<MissionError>().is_some()
            || c.downcast_ref::<leeway::wind::WindRuleError>().is_some()
            || c.downcast_ref::<leeway::wind::FlowError>().is_some()
            || matches!(
                c.downcast_ref::<leeway::planning::PlanError>(),
                Some(leeway::planning::PlanError::Flow(_) | leeway::planning::PlanError::Field(_))
            )
            || c.downcast_ref::<cli::policy::ProbeError>().is_some()
            || c.downcast_ref::<cli::inspect::InspectError>().is_some()
            || c.downcast_ref::<cli::heights::HeightsError>().is_some()
            || c.downcast_ref::<cli::identify::IdentifyError>()
                .is_some_and(cli::identify::IdentifyError::is_input)
            || c.downcast_ref::<leeway::daemon::ConfigError>().is_some()
            || c.downcast_ref::<cli::eval::EvalError>()
                .is_some_and(cli::eval::EvalError::is_input)
            || c.downcast_ref::<cli::plot_policy::PlotPolicyError>()
                .is_some()
            || c.downcast_ref::<cli::export::ExportError>()
                .is_some_and(cli::export::ExportError::is_input)
            || matches!(
                c.downcast_ref::<PlotError>(),
                Some(PlotError::Extension { .. } | PlotError::Input(_))
            )
    });
    if bad_input {
        2
    } else {
        1
    }
}
