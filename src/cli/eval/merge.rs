//! `leeway eval merge DIR... -o OUT`: join the shard directories of one campaign (`leeway eval
//! --shard K/N`, flown on any machines) into the files the one-machine run of the same command
//! writes, byte for byte (`table.md`, `table.csv`, `flights.csv`, `flights.jsonl`, the
//! figures, `command.txt`, `policies/`), and a `timing.txt` of each shard's own timing.
//!
//! It refuses, naming the directory and the field: a directory that is not a finished shard,
//! shards of different commands or of different inputs or binaries (their fingerprints), a
//! shard given twice or missing, a shard lacking one of its flights or holding another's, and
//! inputs (mission, wind and vehicle files) changed since the shards were flown. Each flight
//! comes from exactly one shard, so none is counted twice.

use super::EvalArgs;
use crate::eval::error::EvalError;
use crate::eval::merge::{self, ShardDir};
use crate::eval::report::EvalReport;
use crate::eval::settings::Settings;
use crate::eval::shard::CommandLine;
use crate::eval::shard_dir;
use clap::Parser as _;
use std::path::PathBuf;

/// `leeway eval merge` arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// The shard directories (`leeway eval ... --shard K/N -o DIR`), every shard of one
    /// campaign once, in any order.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Output directory: the name the one-machine run's `-o` would give (the command line in
    /// `table.md` names it).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// The evaluation's own arguments, parsed as `leeway eval` parses them.
#[derive(clap::Parser)]
struct Reparse {
    #[command(flatten)]
    eval: EvalArgs,
}

/// Merge the shards into `args.output` ([`crate::eval::merge`]).
pub fn run(args: &MergeArgs) -> Result<EvalReport, EvalError> {
    let shards = merge::read_all(&args.shards)?;
    let first = &shards[0];
    let line = first
        .manifest
        .command
        .with_output(&args.output.display().to_string());
    let s = settings_of(first, &line)?;
    merge::check_inputs(first, &s)?;
    merge::merge(&shards, &s, &line)
}

/// The settings of the shards' command, checked as `leeway eval` checks them.
fn settings_of(first: &ShardDir, line: &CommandLine) -> Result<Settings, EvalError> {
    let argv = std::iter::once("leeway-eval".to_string()).chain(line.args.iter().cloned());
    let eval = Reparse::try_parse_from(argv)
        .map_err(|e| EvalError::Shard {
            path: first.dir.join(shard_dir::MANIFEST),
            why: format!("field `command` is not a `leeway eval` command: {e}"),
        })?
        .eval;
    let mut s = super::settings(&eval)?;
    s.shard = None;
    Ok(s)
}
