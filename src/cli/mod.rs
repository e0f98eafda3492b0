//! Command-line parsing and dispatch. Each subcommand lives in its own file and only turns
//! arguments into library calls and results into files and tables.

mod bench;
mod config_cmd;
mod detect;
mod features;
mod simulate;

use clap::{Parser, Subcommand};

/// Multi-object tracking for a spinning 3D LiDAR on a moving ground vehicle.
#[derive(Debug, Parser)]
#[command(name = "lidartrack", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print or check the configuration.
    Config(config_cmd::ConfigArgs),
    /// Detect object segments in one scan file (ground removal, RBNN-2, features).
    Detect(detect::DetectArgs),
    /// Learn feature normalisers or report feature separation from labelled segments.
    Features(features::FeaturesArgs),
    /// Time pipeline stages on real files (per-stage medians).
    Bench(bench::BenchArgs),
    /// Simulate an HDL-32E on a moving vehicle in a scenario; write scans, poses, ground truth.
    Simulate(simulate::SimulateArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Config(args) => config_cmd::run(args),
        Command::Detect(args) => detect::run(args),
        Command::Features(args) => features::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Simulate(args) => simulate::run(args),
    }
}
