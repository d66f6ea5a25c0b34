//! `leeway-sitl`: the simulated blimp behind a MAVLink UDP link. Everything but the plant's
//! construction too lives in the library (`leeway_sitl::cli`), where it is tested.
//!
//! `leeway-sitl batch` is the other mode: the flight worker of `leeway eval`, reading flight
//! jobs as JSON lines on stdin and answering each on stdout (`leeway_sitl::batch`). The word
//! `batch` cannot be confused with the vehicle's arguments, which are all `--options`.

use anyhow::Context;
use clap::Parser;
use leeway_sitl::cli::{serve, settings, shutdown_signal, simulator, SitlArgs};
use leeway_sitl::vehicle::Plant;
use std::process::ExitCode;

/// The bundled 6-DOF simulator, built from the arguments.
fn build_plant(args: &SitlArgs) -> anyhow::Result<Box<dyn Plant>> {
    Ok(Box::new(simulator(args)?))
}

async fn main_async(args: SitlArgs) -> anyhow::Result<()> {
    let settings = settings(&args)?;
    let plant = build_plant(&args).context("building the simulated vehicle")?;
    let listen = settings.listen.clone();
    let summary = serve(
        settings,
        plant,
        |addr| {
            tracing::info!(%addr, "serving MAVLink on {listen}");
            println!("{}", leeway::link::listening::listening_line(addr));
        },
        shutdown_signal(),
    )
    .await?;
    println!(
        "simulated {:.1} s: {} setpoints ({} refused), {} commands, rx {} frames ({} bad), tx {} frames",
        summary.sim_time_s,
        summary.autopilot.setpoints,
        summary.autopilot.setpoints_refused,
        summary.autopilot.commands,
        summary.link.rx_frames,
        summary.link.rx_bad,
        summary.link.tx_frames,
    );
    println!(
        "pacing: {:.1} s of simulation in {:.1} s of wall time ({:.1}x); {} catch-ups capped, {:.2} s of lag dropped (at most {:.2} s at once)",
        summary.sim_time_s,
        summary.wall_s,
        summary.sim_time_s / summary.wall_s.max(1e-9),
        summary.slips,
        summary.slipped_s,
        summary.max_slip_s,
    );
    Ok(())
}

/// `leeway-sitl batch`: serve flight jobs until stdin closes.
fn batch(args: &[String]) -> ExitCode {
    if let Some(a) = args.first() {
        let help = matches!(a.as_str(), "-h" | "--help");
        eprintln!(
            "usage: leeway-sitl batch   (flight jobs as JSON lines on stdin, one reply line each on stdout; see leeway::eval::job){}",
            if help { String::new() } else { format!("\nleeway-sitl batch: unexpected argument `{a}`") }
        );
        return if help {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(2)
        };
    }
    let stdin = std::io::stdin().lock();
    let stdout = std::io::stdout().lock();
    match leeway_sitl::batch::serve(stdin, std::io::BufWriter::new(stdout)) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader went away: nothing left to answer.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("leeway-sitl batch: {e}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    if argv.first().map(String::as_str) == Some("batch") {
        return batch(&argv[1..]);
    }
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = SitlArgs::parse();
    // One thread: the receive, simulate and send tasks hand each other every period's
    // frames, and on one thread a hand-over is a function call, not a wake-up of another
    // thread (in lockstep, where the wall time per period is mostly such wake-ups).
    let rt = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("leeway-sitl: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match rt.block_on(main_async(args)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("leeway-sitl: {e:#}");
            ExitCode::FAILURE
        }
    }
}
