//! The `leeway` command line: plan, inspect, plot (and later fly).

use clap::{Parser, Subcommand};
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
enum Command {}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {}
}
