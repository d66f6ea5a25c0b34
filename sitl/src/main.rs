//! `leeway-sitl`: the simulated blimp behind a MAVLink UDP link. Everything but the plant's
//! construction too lives in the library (`leeway_sitl::cli`), where it is tested.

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
            println!("{}{addr}", leeway::cli::demo::SITL_LISTENING);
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

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = SitlArgs::parse();
    let rt = match tokio::runtime::Runtime::new() {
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
