//! The `leeway` command line: plan, inspect, plot (and later fly).
//!
//! Exit codes: 0 success, 1 runtime failure (bad file, no convergence), 2 bad usage (clap).

use anyhow::Context;
use clap::{Parser, Subcommand};
use leeway::cli;
use leeway::mdp::solve::{Scheme, SolverSettings};
use leeway::mdp::Problem;
use leeway::policy::Probe;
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

#[derive(Subcommand)]
enum Command {
    /// Build the MDP of a mission, solve it by value iteration, write the policy file.
    Plan {
        /// The mission file (TOML).
        mission: PathBuf,
        /// Override the mission's planning wind, e.g. `uniform:0.2` or `terrain:0.4`.
        #[arg(long)]
        wind: Option<String>,
        /// Where to write the policy (atomically).
        #[arg(short, long)]
        output: PathBuf,
        /// Use plain Jacobi sweeps instead of block Gauss-Seidel (same fixed point).
        #[arg(long)]
        jacobi: bool,
        /// At most this many Gauss-Seidel blocks of x rows (parallel work units).
        #[arg(long, default_value_t = 4)]
        blocks: u32,
        /// Give up after this many sweeps.
        #[arg(long, default_value_t = 100_000)]
        max_sweeps: u32,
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
}

#[derive(Subcommand)]
enum PolicyCommand {
    /// Grid, parameters, convergence, mission digest, and values at given points.
    Info {
        policy: PathBuf,
        /// A point `x,y,heading_deg[,rate_deg_s]` to report V and the action at (repeatable).
        #[arg(long = "at", allow_hyphen_values = true)]
        at: Vec<String>,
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
        /// Override the mission's planning wind.
        #[arg(long)]
        wind: Option<String>,
    },
}

/// A loaded mission as the planner needs it: owned data a [`Problem`] borrows.
// Constructed by `load_mission` once the mission reader is merged.
#[allow(dead_code)]
struct MissionParts {
    grid: leeway::mdp::grid::Grid,
    vehicle: leeway::mission::Vehicle,
    rewards: leeway::mission::Rewards,
    terrain: Box<dyn leeway::terrain::HeightMap>,
    wind_rule: Option<leeway::wind::WindRule>,
    wind: Vec<[f64; 2]>,
    goal_xy: (usize, usize),
    blocked_xy: Vec<bool>,
    digest: [u8; 32],
    starts: Vec<Probe>,
}

impl MissionParts {
    fn problem(&self) -> anyhow::Result<Problem<'_>> {
        Ok(Problem::new(
            self.grid,
            self.vehicle,
            self.rewards,
            self.terrain.as_ref(),
            &self.wind,
            self.goal_xy,
            &self.blocked_xy,
        )?)
    }
}

/// Load a mission file and designate its planning wind.
///
/// LEAD (merge with helper A): replace the body with
/// ```ignore
/// let mut m = leeway::mission::load(path)?;
/// if let Some(w) = wind { m.wind = w.parse().with_context(|| format!("--wind {w:?}"))?; }
/// let field = leeway::wind::designated::designate(&m.wind, &m.grid, &m.terrain);
/// let wind = (0..m.grid.x.n).flat_map(|ix| (0..m.grid.y.n).map(move |iy| (ix, iy)))
///     .map(|(ix, iy)| field.at_cell(ix, iy)).collect();
/// Ok(MissionParts { grid: m.grid, vehicle: m.vehicle, rewards: m.rewards,
///     terrain: Box::new(m.terrain.clone()), wind_rule: Some(m.wind), wind,
///     goal_xy: m.goal_cell(), blocked_xy: m.obstacle_cells(), digest: m.canonical_digest(),
///     starts: m.starts.iter().map(|s| Probe { name: s.name.clone(), x: s.x, y: s.y,
///         heading_deg: s.heading_deg, rate_deg_s: 0.0 }).collect() })
/// ```
fn load_mission(path: &Path, wind: Option<&str>) -> anyhow::Result<MissionParts> {
    let _ = wind;
    anyhow::bail!(
        "cannot load mission {}: the mission file reader is not part of this build",
        path.display()
    )
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Plan {
            mission,
            wind,
            output,
            jacobi,
            blocks,
            max_sweeps,
        } => {
            let parts = load_mission(&mission, wind.as_deref())?;
            let problem = parts.problem()?;
            let settings = SolverSettings {
                epsilon: parts.rewards.epsilon,
                max_sweeps,
                scheme: if jacobi {
                    Scheme::Jacobi
                } else {
                    Scheme::GaussSeidel { blocks }
                },
            };
            let (policy, report) = cli::plan::run(
                &problem,
                parts.digest,
                parts.wind_rule,
                settings,
                &output,
                cli::plan::Progress::Auto,
            )
            .with_context(|| format!("planning {}", mission.display()))?;
            println!("wrote {}", output.display());
            println!("{report}");
            print!("{}", leeway::policy::info(&policy, &parts.starts));
        }
        Command::Policy {
            command: PolicyCommand::Info { policy, at },
        } => {
            let probes = at
                .iter()
                .map(|a| cli::policy::parse_probe(a))
                .collect::<Result<Vec<_>, _>>()?;
            print!("{}", cli::policy::info(&policy, &probes)?);
        }
        Command::Policy {
            command:
                PolicyCommand::Export {
                    policy,
                    csv: _,
                    output,
                },
        } => {
            cli::policy::export_csv(&policy, output.as_deref(), &mut std::io::stdout().lock())?;
        }
        Command::Mdp {
            command:
                MdpCommand::Inspect {
                    mission,
                    state,
                    action,
                    wind,
                },
        } => {
            let parts = load_mission(&mission, wind.as_deref())?;
            let problem = parts.problem()?;
            let cell = cli::inspect::parse_state(&state, &problem.grid)?;
            let action = cli::inspect::parse_action(&action)?;
            print!("{}", cli::inspect::inspect(&problem, cell, action)?);
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
