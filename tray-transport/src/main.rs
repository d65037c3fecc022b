//! `tray-transport`: the non-sliding tray MPC in closed loop (`simulate`), the time-optimal
//! planner of a path (`plan`) and the animated replay of a run (`replay`).

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "tray-transport",
    version,
    about = "Non-sliding tray transport by MPC (Selvaggio et al.), following a path at any commanded speed"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate the closed loop along a path and write log.csv, summary.json and figures.
    Simulate(Box<cli::simulate::SimulateArgs>),
    /// Plan the time-optimal timing of a path (TOPP-RA) in every contact model.
    Plan(cli::plan::PlanArgs),
    /// Replay a simulated run from its log.csv as an animated GIF.
    Replay(cli::replay::ReplayArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(args) => cli::simulate::simulate(args),
        Command::Plan(args) => cli::plan::plan_command(args),
        Command::Replay(args) => cli::replay::replay(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
